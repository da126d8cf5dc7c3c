//! A snapshot coloured by height (the paper's Figure 3): the particles of
//! a thin slab, side and top views.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use super::chart::*;
use crate::error::CliError;

/// A snapshot figure: x-y projections of two snapshots (the first, the
/// transient; and the one nearest `strain`, default the last) coloured by
/// height y, the way the paper's Figure 3 shows layering.
pub fn snapshot(run: &Path, strain: Option<f64>, out: &Path) -> Result<Vec<PathBuf>, CliError> {
    register_font();
    let paths = cg_format::open::RunPaths::open(run)?;
    let (snaps, table) = cg_format::read::read_snapshots(&paths.particles)?;
    let first = &snaps[0];
    let last = match strain {
        Some(s) => cg_format::read::nearest_snapshot(&snaps, s, "--strain")?,
        None => snaps.last().expect("non-empty"),
    };
    let title = table.params().map_or_else(String::new, |p| {
        format!("φ = {}, γ̇ = {:e}", p.system.phi, p.shear.rate)
    });
    if let Some(parent) = out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|e| CliError::io(parent, e))?;
    }
    save(
        out,
        (1400, 760),
        &Snapshots {
            snaps: [first, last],
            title,
        },
    )
}

/// Two snapshots side by side, coloured by height.
struct Snapshots<'a> {
    snaps: [&'a cg_format::read::Snapshot; 2],
    title: String,
}

impl Figure for Snapshots<'_> {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), CliError>
    where
        DB::ErrorType: 'static,
    {
        draw_snapshots(root, &self.snaps, &self.title)
    }
}

/// Colour of height `t` in [0, 1] (a blue-green-yellow ramp).
pub(super) fn ramp(t: f64) -> RGBColor {
    let t = t.clamp(0.0, 1.0);
    let stops = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let x = t * (stops.len() - 1) as f64;
    let k = (x.floor() as usize).min(stops.len() - 2);
    let f = x - k as f64;
    let (a, b) = (stops[k], stops[k + 1]);
    RGBColor(
        (a.0 + f * (b.0 - a.0)) as u8,
        (a.1 + f * (b.1 - a.1)) as u8,
        (a.2 + f * (b.2 - a.2)) as u8,
    )
}

/// How much to widen each side of spans `span_x` and `span_y` (length
/// units) so that a plotting area of `plot_w` by `plot_h` pixels shows one
/// length per pixel along both axes, the larger span filling its axis.
fn widening(plot_w: f64, plot_h: f64, span_x: f64, span_y: f64) -> (f64, f64) {
    let unit = (span_x / plot_w).max(span_y / plot_h);
    (
        0.5 * (unit * plot_w - span_x),
        0.5 * (unit * plot_h - span_y),
    )
}

fn draw_snapshots<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    snaps: &[&cg_format::read::Snapshot],
    title: &str,
) -> Result<(), CliError>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(plot_err)?;
    let root = root.titled(title, ("sans-serif", 26)).map_err(plot_err)?;
    let panels = root.split_evenly((1, snaps.len()));
    for (area, s) in panels.iter().zip(snaps) {
        let b = s.sim_box;
        // room for the particles whose centres lie at the box edge, so no
        // circle reaches into the tick labels
        let pad = s.radius.iter().copied().fold(0.0, f64::max);
        let area = area
            .titled(
                &format!("strain {:.2} (slab one diameter thick in z)", s.strain),
                ("sans-serif", 20),
            )
            .map_err(plot_err)?;
        // one length per pixel along both axes, whatever the box's shape:
        // the plotting area is the panel less the margins and label areas
        // below, and the shorter span widens to fill it
        let (margin, top, x_labels, y_labels) = (30.0, 12.0, 44.0, 56.0);
        let (w, h) = area.dim_in_pixel();
        let plot_w = (f64::from(w) - 2.0 * margin - y_labels).max(1.0);
        let plot_h = (f64::from(h) - top - margin - x_labels).max(1.0);
        let (ex, ey) = widening(plot_w, plot_h, b.lx + 2.0 * pad, b.ly + 2.0 * pad);
        let mut chart = ChartBuilder::on(&area)
            .margin(margin as u32)
            .margin_top(top as u32)
            .x_label_area_size(x_labels as u32)
            .y_label_area_size(y_labels as u32)
            .build_cartesian_2d(-pad - ex..b.lx + pad + ex, -pad - ey..b.ly + pad + ey)
            .map_err(plot_err)?;
        let px_per_unit = {
            let (a, _) = chart.backend_coord(&(0.0, 0.0));
            let (c, _) = chart.backend_coord(&(1.0, 0.0));
            (c - a).abs() as f64
        };
        // a slab one diameter thick through the middle of the box in z,
        // back to front, so that layers show as rows rather than being
        // averaged away by the whole depth
        let mean_r = s.radius.iter().sum::<f64>() / s.radius.len().max(1) as f64;
        let mid = 0.5 * b.lz;
        let mut order: Vec<usize> = (0..s.pos.len())
            .filter(|&i| (s.pos[i].z - mid).abs() < mean_r)
            .collect();
        order.sort_by(|&i, &j| s.pos[i].z.total_cmp(&s.pos[j].z));
        chart
            .draw_series(order.iter().map(|&i| {
                let p = s.pos[i];
                let r = ((s.radius[i] * px_per_unit) as i32).max(1);
                Circle::new((p.x, p.y), r, ramp(p.y / b.ly).filled())
            }))
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc("x (flow)")
            .y_desc("y (gradient)")
            .x_labels(5)
            .y_labels(6)
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| format!("{v:.0}"))
            .label_style(("sans-serif", 16))
            .axis_desc_style(("sans-serif", 18))
            .disable_mesh()
            .draw()
            .map_err(plot_err)?;
    }
    root.present().map_err(plot_err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::widening;

    /// Tall, wide and square boxes in tall, wide and square panels: the
    /// widened spans give equal lengths per pixel on both axes, and the
    /// span that sets the scale is not widened.
    #[test]
    fn boxes_of_any_shape_are_drawn_to_scale() {
        for (w, h) in [(600.0, 640.0), (300.0, 900.0), (900.0, 300.0)] {
            for (sx, sy) in [(10.0, 10.0), (11.1, 22.3), (22.3, 11.1), (1.0, 100.0)] {
                let (ex, ey) = widening(w, h, sx, sy);
                let (ux, uy) = ((sx + 2.0 * ex) / w, (sy + 2.0 * ey) / h);
                assert!(
                    (ux / uy - 1.0).abs() < 1e-12,
                    "{w}x{h} {sx}x{sy}: {ux} {uy}"
                );
                assert!(ex >= 0.0 && ey >= 0.0 && (ex == 0.0 || ey.abs() < 1e-12));
            }
        }
    }
}
