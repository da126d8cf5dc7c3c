//! The figure of `cg fit`: each group's data against its fitted model,
//! beside the normalised residuals.

use std::path::{Path, PathBuf};

use cg_analysis::fit::{FitPoint, GroupFit, Model};

use super::chart::{Chart, Mark, Pt, Series, write_panels};
use crate::error::CliError;

/// Points of a smooth model curve across a group's range.
const CURVE_POINTS: usize = 80;

/// Data against model (left) and `(y - model) / sigma` (right) for every
/// group of `fits`, coloured by volume fraction, as `stem.png` and
/// `stem.svg`. Groups without a fit are drawn as open circles, without a
/// curve.
pub fn fit_figure(model: Model, fits: &[GroupFit], stem: &Path) -> Result<Vec<PathBuf>, CliError> {
    let mut phis: Vec<f64> = fits
        .iter()
        .flat_map(|g| g.data.iter().map(|p| p.phi))
        .collect();
    phis.sort_by(f64::total_cmp);
    phis.dedup();
    let colour = |phi: f64| phis.iter().position(|&f| f == phi).unwrap_or(0);
    let (mut data, mut residuals) = (Vec::new(), Vec::new());
    for g in fits {
        // the jamming fit runs across volume fractions, one point each:
        // one series, so that its curve spans them
        let groups = if model == Model::Jamming {
            vec![(None, g.data.clone())]
        } else {
            by_phi(&g.data)
                .into_iter()
                .map(|(phi, points)| (Some(phi), points))
                .collect()
        };
        for (phi, points) in groups {
            let fitted = g.fit.as_ref().ok();
            // data against a curve: the points stand alone
            let series = |pts: Vec<Pt>, curve: Vec<(f64, f64)>| Series {
                label: phi.map_or("lowest rate of each φ".into(), |f| format!("φ = {f:.2}")),
                points: pts,
                model: curve,
                colour: phi.map_or(0, colour),
                style: 0,
                joined: false,
                faded: false,
            };
            data.push(series(
                points
                    .iter()
                    .map(|p| shown(model, p, fitted.is_some()))
                    .collect(),
                match fitted {
                    Some(f) => curve(model, &f.values, &points),
                    None => Vec::new(),
                },
            ));
            if fitted.is_some() {
                residuals.push(series(
                    points
                        .iter()
                        .map(|p| Pt {
                            x: p.x,
                            y: p.residual(),
                            err: f64::NAN,
                            mark: Mark::Filled,
                        })
                        .collect(),
                    Vec::new(),
                ));
            }
        }
    }
    let (x_label, y_label, log_x, log_y) = axes(model);
    let note = note(model, fits);
    let title = format!("{} fit: data and model", name(model));
    let residual_title = format!("{} fit: normalised residuals", name(model));
    let no_styles: [String; 0] = [];
    write_panels(
        stem,
        &[
            Chart {
                title: &title,
                x_label,
                y_label,
                log_x,
                log_y,
                series: data,
                note: &note,
                levels: &[],
                band: None,
                styles: &no_styles,
                open: &["no fit", "(cg fit", "says why)"],
                inset: None,
            },
            Chart {
                title: &residual_title,
                x_label,
                y_label: "(data − model) / standard error",
                log_x,
                log_y: false,
                series: residuals,
                note: "dashed: 0 and ±2",
                levels: &[-2.0, 0.0, 2.0],
                band: None,
                styles: &no_styles,
                open: &[],
                inset: None,
            },
        ],
        2,
    )
}

/// A group's points split by volume fraction (one colour each), in order.
fn by_phi(points: &[FitPoint]) -> Vec<(f64, Vec<FitPoint>)> {
    let mut out: Vec<(f64, Vec<FitPoint>)> = Vec::new();
    for p in points {
        match out.iter_mut().find(|(phi, _)| *phi == p.phi) {
            Some((_, v)) => v.push(*p),
            None => out.push((p.phi, vec![*p])),
        }
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out
}

/// A point as drawn: the jamming fit's ln eta as eta, on a log axis.
fn shown(model: Model, p: &FitPoint, fitted: bool) -> Pt {
    let (y, err) = match model {
        Model::Jamming => (p.y.exp(), p.y.exp() * p.sigma),
        _ => (p.y, p.sigma),
    };
    Pt {
        x: p.x,
        y,
        err,
        mark: if fitted { Mark::Filled } else { Mark::Open },
    }
}

/// The fitted model across the points' range: a smooth curve where the
/// model is a function of x alone, else (Shi et al. and the dilatancy,
/// which also depend on each run's p*) the model at the points, joined in
/// order of x.
fn curve(model: Model, values: &[f64], points: &[FitPoint]) -> Vec<(f64, f64)> {
    if matches!(model, Model::Shi | Model::Dilatancy) {
        let mut at: Vec<(f64, f64)> = points.iter().map(|p| (p.x, p.model)).collect();
        at.sort_by(|a, b| a.0.total_cmp(&b.0));
        return at;
    }
    let (lo, hi) = points
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.x), b.max(p.x))
        });
    let log = model != Model::Jamming;
    (0..CURVE_POINTS)
        .map(|k| {
            let t = k as f64 / (CURVE_POINTS - 1) as f64;
            let x = if log {
                (lo.ln() + (hi.ln() - lo.ln()) * t).exp()
            } else {
                lo + (hi - lo) * t
            };
            let y = model.value(values, [x, 0.0]);
            (x, if model == Model::Jamming { y.exp() } else { y })
        })
        .filter(|(_, y)| y.is_finite())
        .collect()
}

/// The axes' labels and scales.
fn axes(model: Model) -> (&'static str, &'static str, bool, bool) {
    match model {
        Model::Bagnold => (
            "shear rate γ̇  (1/tᵤ)",
            "shear stress τ  (mᵤ / (xᵤ tᵤ²))",
            true,
            true,
        ),
        Model::Shi => ("inertial number I", "bulk friction μ = τ / p", true, false),
        Model::Jamming => (
            "volume fraction φ",
            "η at each φ's lowest rate  (mᵤ / (xᵤ tᵤ))",
            false,
            true,
        ),
        Model::DragPlateau => (
            "drag coefficient C  (mᵤ / tᵤ)",
            "viscosity η  (mᵤ / (xᵤ tᵤ))",
            true,
            true,
        ),
        Model::Dilatancy => ("inertial number I", "volume fraction φ", true, false),
    }
}

fn name(model: Model) -> &'static str {
    match model {
        Model::Bagnold => "Bagnold",
        Model::Shi => "Shi et al.",
        Model::Jamming => "Jamming",
        Model::DragPlateau => "Drag plateau",
        Model::Dilatancy => "Dilatancy",
    }
}

/// The fitted values of a single fit, a line each; for fits per volume
/// fraction, where to read them.
fn note(model: Model, fits: &[GroupFit]) -> String {
    match fits {
        [g] => match &g.fit {
            Ok(f) => {
                let mut lines: Vec<String> = f
                    .names
                    .iter()
                    .zip(f.values.iter().zip(&f.errors))
                    .map(|(n, (v, e))| format!("{n} = {}", with_error(*v, *e)))
                    .collect();
                lines.push(format!("χ²/dof = {:.2}", f.reduced_chi2()));
                lines.join("\n")
            }
            Err(_) => "no fit:\nsee cg fit".into(),
        },
        _ => format!(
            "one fit per φ\n({}): values\nin cg fit's text",
            model.names().join(", ")
        ),
    }
}

/// `v ± e` with the error to two significant digits and the value to the
/// same decimal place.
fn with_error(v: f64, e: f64) -> String {
    if !(e.is_finite() && e > 0.0) {
        return format!("{v:.4e} ± {e}");
    }
    let place = 1 - e.log10().floor() as i32;
    if (0..=8).contains(&place) {
        let d = place as usize;
        format!("{v:.d$} ± {e:.d$}")
    } else {
        format!("{v:.3e} ± {e:.1e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_carry_the_digits_their_errors_allow() {
        assert_eq!(with_error(0.642864, 0.00125), "0.6429 ± 0.0013");
        assert_eq!(with_error(2.507, 0.116), "2.51 ± 0.12");
        assert_eq!(with_error(23789.6, 272.0), "2.379e4 ± 2.7e2");
        assert_eq!(with_error(1.5, 0.0), "1.5000e0 ± 0");
    }
}
