//! Coarse-grained profiles across the gradient direction, from the table
//! `cg profile` writes.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use super::chart::*;
use crate::error::CliError;

/// Profiles of a `cg profile` file (its first window): volume fraction,
/// velocity, stresses and temperature against height.
pub fn profiles(file: &Path, out: &Path) -> Result<Vec<PathBuf>, CliError> {
    register_font();
    let table = cg_format::read::read_table(file)?;
    let window = table.numbers("window")?;
    let keep: Vec<usize> = (0..window.len()).filter(|&k| window[k] == 0.0).collect();
    let get = |n: &str| -> Result<Vec<f64>, CliError> {
        let c = table.numbers(n)?;
        Ok(keep.iter().map(|&k| c[k]).collect())
    };
    let y = get("y")?;
    let panels: Vec<Panel<'_>> = vec![
        ("volume fraction", vec![("φ", get("volume_fraction")?)]),
        ("velocity vₓ (xᵤ/tᵤ)", vec![("v_x", get("vx")?)]),
        (
            "stress (mᵤ/(xᵤ tᵤ²))",
            vec![("p", get("p")?), ("τ", get("tau")?)],
        ),
        (
            "granular temperature ((xᵤ/tᵤ)²)",
            vec![("T", get("temperature")?)],
        ),
    ];
    save(out, (1400, 900), &Profiles { y, panels })
}

type Panel<'a> = (&'a str, Vec<(&'a str, Vec<f64>)>);

/// Profiles against height, one panel a quantity.
struct Profiles<'a> {
    y: Vec<f64>,
    panels: Vec<Panel<'a>>,
}

impl Figure for Profiles<'_> {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), CliError>
    where
        DB::ErrorType: 'static,
    {
        draw_profiles(root, &self.y, &self.panels)
    }
}

fn draw_profiles<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    y: &[f64],
    panels: &[Panel<'_>],
) -> Result<(), CliError>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(plot_err)?;
    let areas = root.split_evenly((2, 2));
    for (area, (label, curves)) in areas.iter().zip(panels) {
        let (x0, x1) = range_of(curves.iter().flat_map(|c| c.1.iter().copied()), false);
        let (y0, y1) = (
            0.0,
            y.last().copied().unwrap_or(1.0) + y.first().copied().unwrap_or(0.0),
        );
        let mut chart = ChartBuilder::on(area)
            .margin(16)
            .x_label_area_size(48)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc(*label)
            .y_desc("height y (xᵤ)")
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 18))
            .x_label_formatter(&|v| format_tick(*v))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(plot_err)?;
        for (k, (name, v)) in curves.iter().enumerate() {
            let col = PALETTE[k];
            chart
                .draw_series(LineSeries::new(
                    v.iter().zip(y).map(|(a, b)| (*a, *b)),
                    col.stroke_width(2),
                ))
                .map_err(plot_err)?
                .label(*name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .border_style(BLACK)
            .background_style(WHITE.mix(0.9))
            .label_font(("sans-serif", 15))
            .draw()
            .map_err(plot_err)?;
    }
    root.present().map_err(plot_err)?;
    Ok(())
}
