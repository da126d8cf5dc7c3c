//! The fields in time: one column of a `cg profile --every S` table drawn
//! as a map over (strain, y), the way layers show as bands growing out of
//! a uniform packing.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use super::chart::*;
use super::snapshot::ramp;
use crate::error::CliError;

/// The map of `field` (a column of the table, e.g. `volume_fraction`,
/// `vx`, `temperature`, `tau`) over the table's windows in time (every
/// window but the first, which is the whole window's mean).
pub fn kymograph(file: &Path, field: &str, out: &Path) -> Result<Vec<PathBuf>, CliError> {
    register_font();
    let table = cg_format::read::read_table(file)?;
    let columns: Vec<String> = table
        .batches
        .first()
        .map(|b| {
            b.schema()
                .fields()
                .iter()
                .map(|f| f.name().clone())
                .collect()
        })
        .unwrap_or_default();
    if !columns.iter().any(|c| c == field)
        || ["window", "strain_from", "strain_to", "snapshots", "y"].contains(&field)
    {
        return Err(CliError::Usage(format!(
            "--field {field}: not a field of {}; give one of {}",
            file.display(),
            columns
                .iter()
                .filter(
                    |c| !["window", "strain_from", "strain_to", "snapshots", "y"]
                        .contains(&c.as_str())
                )
                .cloned()
                .collect::<Vec<_>>()
                .join(", ")
        )));
    }
    let (window, from, to, y, value) = (
        table.numbers("window")?,
        table.numbers("strain_from")?,
        table.numbers("strain_to")?,
        table.numbers("y")?,
        table.numbers(field)?,
    );
    // the windows in time, each with its strain span and its column
    let mut cols: Vec<Window> = Vec::new();
    for k in 0..window.len() {
        if window[k] == 0.0 {
            continue;
        }
        match cols.last_mut() {
            Some(c) if window[k - 1] == window[k] => c.2.push((y[k], value[k])),
            _ => cols.push((from[k], to[k], vec![(y[k], value[k])])),
        }
    }
    if cols.len() < 2 {
        return Err(CliError::Usage(format!(
            "{}: {} window(s) in time; a kymograph needs several: make the table with `cg profile RUN --every S`",
            file.display(),
            cols.len()
        )));
    }
    let title = table.params().map_or_else(
        || field.to_string(),
        |p| {
            // under the stress control the rate is an outcome: name what was imposed
            let flow = if p.shear.shear_stress > 0.0 {
                format!("τ = {}", p.shear.shear_stress)
            } else {
                format!("γ̇ = {:e}", p.shear.rate)
            };
            format!("{field}: φ = {}, {flow}, N = {}", p.system.phi, p.system.n)
        },
    );
    if let Some(parent) = out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|e| CliError::io(parent, e))?;
    }
    save(
        out,
        (1400, 700),
        &Kymograph {
            cols,
            title,
            label: field,
        },
    )
}

/// One window in time: `(strain_from, strain_to, [(y, value)])`.
type Window = (f64, f64, Vec<(f64, f64)>);

/// The windows in time, in order.
struct Kymograph<'a> {
    cols: Vec<Window>,
    title: String,
    label: &'a str,
}

impl Figure for Kymograph<'_> {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), CliError>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE).map_err(plot_err)?;
        let root = root
            .titled(&self.title, ("sans-serif", 24))
            .map_err(plot_err)?;
        let (map, bar) = root.split_horizontally(1240);
        let finite = || {
            self.cols
                .iter()
                .flat_map(|c| c.2.iter().map(|p| p.1))
                .filter(|v| v.is_finite())
        };
        let (lo, hi) = (
            finite().fold(f64::INFINITY, f64::min),
            finite().fold(f64::NEG_INFINITY, f64::max),
        );
        let span = if hi > lo { hi - lo } else { 1.0 };
        let (s0, s1) = (self.cols[0].0, self.cols[self.cols.len() - 1].1);
        let ys = || self.cols.iter().flat_map(|c| c.2.iter().map(|p| p.0));
        let (y0, y1) = (
            ys().fold(f64::INFINITY, f64::min),
            ys().fold(f64::NEG_INFINITY, f64::max),
        );
        let n_bins = self.cols[0].2.len().max(2);
        let half = 0.5 * (y1 - y0) / (n_bins - 1) as f64;
        let mut chart = ChartBuilder::on(&map)
            .margin(20)
            .x_label_area_size(50)
            .y_label_area_size(60)
            .build_cartesian_2d(s0..s1.max(s0 + 1e-12), (y0 - half)..(y1 + half))
            .map_err(plot_err)?;
        // each window spans its snapshots' strains, and on to the next
        // window's first, so the map has no gaps
        let cells = self.cols.iter().enumerate().flat_map(|(k, (a, b, col))| {
            let right = self.cols.get(k + 1).map_or(*b, |n| n.0);
            col.iter().map(move |&(y, v)| {
                let c = if v.is_finite() {
                    ramp((v - lo) / span)
                } else {
                    RGBColor(200, 200, 200)
                };
                Rectangle::new(
                    [(*a, y - half), (right.max(*a + 1e-9), y + half)],
                    c.filled(),
                )
            })
        });
        chart.draw_series(cells).map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc("strain")
            .y_desc("y (gradient)")
            .label_style(("sans-serif", 16))
            .axis_desc_style(("sans-serif", 18))
            .disable_mesh()
            .draw()
            .map_err(plot_err)?;
        let mut scale = ChartBuilder::on(&bar)
            .margin(20)
            .margin_top(40)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .caption(self.label, ("sans-serif", 16))
            .build_cartesian_2d(0.0..1.0, lo..(lo + span))
            .map_err(plot_err)?;
        scale
            .draw_series((0..100).map(|k| {
                let (a, b) = (
                    lo + span * k as f64 / 100.0,
                    lo + span * (k + 1) as f64 / 100.0,
                );
                Rectangle::new(
                    [(0.0, a), (1.0, b)],
                    ramp((k as f64 + 0.5) / 100.0).filled(),
                )
            }))
            .map_err(plot_err)?;
        scale
            .configure_mesh()
            .disable_x_axis()
            .disable_mesh()
            .y_labels(6)
            .y_label_formatter(&|v| format_tick(*v))
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(plot_err)?;
        root.present().map_err(plot_err)
    }
}
