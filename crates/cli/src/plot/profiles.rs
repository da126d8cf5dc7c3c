//! Profiles across the gradient direction: the coarse-grained fields of
//! a `cg profile` table, and the layers of a layered window.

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
    let y_top = y.last().copied().unwrap_or(1.0) + y.first().copied().unwrap_or(0.0);
    save(out, (1400, 900), &Profiles { y, y_top, panels })
}

/// The layers of a layered window against height: how far their mean `v_x`
/// lies off the imposed profile (over the velocity difference across the
/// box), their temperature over the layers' mean, their mean diameter over
/// the bulk's (size segregation) and their particle count. `rate` is the
/// imposed shear rate (1/time units); `ly` the box height (length units);
/// `window` the strains the layers were averaged over, in the legend.
pub fn layer_profiles(
    m: &cg_structure::layers::LayerMeasures,
    rate: f64,
    ly: f64,
    window: (f64, f64),
    out: &Path,
) -> Result<Vec<PathBuf>, CliError> {
    register_font();
    let l = &m.layers;
    let y: Vec<f64> = l.iter().map(|l| l.y).collect();
    let round = |s: f64| (s * 1e4).round() / 1e4;
    let label = format!("strain {} to {}", round(window.0), round(window.1));
    let panels: Vec<Panel<'_>> = vec![
        (
            "layer vₓ − γ̇ (y − L_y/2), over γ̇ L_y",
            vec![(
                &label,
                l.iter()
                    .map(|l| (l.vx - rate * (l.y - ly / 2.0)) / (rate * ly))
                    .collect(),
            )],
        ),
        (
            "layer temperature / the layers' mean",
            vec![("T / ⟨T⟩", relative(l.iter().map(|l| l.temperature)))],
        ),
        (
            "layer mean diameter / bulk mean",
            vec![("d / ⟨d⟩", relative_diameters(l))],
        ),
        (
            "particles in the layer",
            vec![("count", l.iter().map(|l| l.particles).collect())],
        ),
    ];
    save(
        out,
        (1400, 900),
        &Profiles {
            y,
            y_top: ly,
            panels,
        },
    )
}

/// Values over their mean.
fn relative(v: impl Iterator<Item = f64>) -> Vec<f64> {
    let v: Vec<f64> = v.collect();
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    v.iter().map(|x| x / mean).collect()
}

/// Each layer's mean diameter over the bulk's (the mean over all the
/// layers' particles).
fn relative_diameters(l: &[cg_structure::layers::LayerStats]) -> Vec<f64> {
    let count: f64 = l.iter().map(|l| l.particles).sum();
    let bulk = l.iter().map(|l| l.particles * l.diameter).sum::<f64>() / count;
    l.iter().map(|l| l.diameter / bulk).collect()
}

type Panel<'a> = (&'a str, Vec<(&'a str, Vec<f64>)>);

/// Profiles against height, one panel a quantity.
struct Profiles<'a> {
    y: Vec<f64>,
    /// The top of the height axis (its bottom is 0), length units.
    y_top: f64,
    panels: Vec<Panel<'a>>,
}

impl Figure for Profiles<'_> {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), CliError>
    where
        DB::ErrorType: 'static,
    {
        draw_profiles(root, &self.y, self.y_top, &self.panels)
    }
}

fn draw_profiles<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    y: &[f64],
    y_top: f64,
    panels: &[Panel<'_>],
) -> Result<(), CliError>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(plot_err)?;
    let areas = root.split_evenly((2, 2));
    for (area, (label, curves)) in areas.iter().zip(panels) {
        let (x0, x1) = range_of(curves.iter().flat_map(|c| c.1.iter().copied()), false);
        let (y0, y1) = (0.0, y_top);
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
            // a tick at zero comes out of the axis's arithmetic as 1e-17 or so
            .x_label_formatter(&|v| format_tick(if v.abs() < 1e-9 * (x1 - x0) { 0.0 } else { *v }))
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

#[cfg(test)]
mod tests {
    use super::*;
    use cg_structure::layers::{LayerMeasures, LayerStats};

    fn layer(y: f64, particles: f64, diameter: f64) -> LayerStats {
        LayerStats {
            y,
            particles,
            diameter,
            vx: 0.1 * (y - 1.5),
            temperature: 1e-4,
        }
    }

    #[test]
    fn layer_diameters_are_read_against_the_particle_weighted_bulk() {
        // 100 particles of 1.0 and 300 of 1.2: the bulk mean is 1.15
        let l = [layer(0.5, 100.0, 1.0), layer(1.5, 300.0, 1.2)];
        let r = relative_diameters(&l);
        assert!((r[0] - 1.0 / 1.15).abs() < 1e-12 && (r[1] - 1.2 / 1.15).abs() < 1e-12);
        // weighted by the counts, the ratios average to one exactly
        let mean = (100.0 * r[0] + 300.0 * r[1]) / 400.0;
        assert!((mean - 1.0).abs() < 1e-12, "{mean}");
    }

    #[test]
    fn a_layered_window_draws_to_png_and_svg() {
        let tmp = tempfile::tempdir().unwrap();
        let m = LayerMeasures {
            layers: vec![
                layer(0.5, 10.0, 1.0),
                layer(1.5, 12.0, 1.1),
                layer(2.5, 11.0, 0.9),
            ],
            slip: vec![1.2, 0.8],
            slip_mean: 1.0,
            in_layer_rate: 0.8,
            crossings_small: None,
            crossings_large: None,
            segregation: None,
        };
        let out = tmp.path().join("layers");
        let files = layer_profiles(&m, 0.1, 3.0, (1.0, 2.0), &out).unwrap();
        assert_eq!(files.len(), 2);
        assert!(
            files
                .iter()
                .all(|f| f.is_file() && f.metadata().unwrap().len() > 1000)
        );
    }
}
