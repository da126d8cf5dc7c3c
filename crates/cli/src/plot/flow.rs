//! The paper's flow curves (Figures 2, 4 and 5) from sweep summaries read
//! through cg-analysis: viscosity, friction, temperature and the
//! structure's measures against the rate or the inertial number, with the
//! dense-rheology model's curves, and the tensor measures.

use std::path::{Path, PathBuf};

use super::chart::*;
use crate::error::CliError;
use cg_analysis::fit::{Model, SHI_PAPER};
use cg_format::status::Phase;

/// The dense-rheology curve across one volume fraction's runs: 60 points
/// evenly spaced in log I, with p* interpolated (log-log) between the runs.
fn model_curve(rows: &[usize], x: &[f64], p_star: &[f64]) -> Vec<(f64, f64)> {
    let mut pts: Vec<(f64, f64)> = rows
        .iter()
        .map(|&k| (x[k].ln(), p_star[k].max(1e-300).ln()))
        .filter(|p| p.0.is_finite())
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    if pts.is_empty() {
        return Vec::new();
    }
    let (lo, hi) = (pts[0].0, pts[pts.len() - 1].0);
    (0..60)
        .map(|k| {
            let li = if hi > lo {
                lo + (hi - lo) * k as f64 / 59.0
            } else {
                lo
            };
            let j = pts
                .partition_point(|p| p.0 < li)
                .clamp(1, pts.len().max(2) - 1);
            let lps = if pts.len() < 2 {
                pts[0].1
            } else {
                let (a, b) = (pts[j - 1], pts[j.min(pts.len() - 1)]);
                if b.0 > a.0 {
                    a.1 + (b.1 - a.1) * (li - a.0) / (b.0 - a.0)
                } else {
                    a.1
                }
            };
            (
                li.exp(),
                Model::Shi.value(&SHI_PAPER, [li.exp(), lps.exp()]),
            )
        })
        .filter(|m| m.1 > 0.0)
        .collect()
}

/// Figures 2, 4 and 5 of the paper from one or more sweeps'
/// `summary.parquet` (their rows drawn together), into `out` (created),
/// and the volume fraction against the inertial number (`phi(I)`, where
/// runs at fixed volume and at imposed pressure meet). Colour is the
/// curve (a volume fraction, or an imposed pressure), line style the
/// model (drive, dashpot, drag); layered (along y, or along tilted planes:
/// `Summary::tilted_layers`) or banded runs are open circles. Where several runs of
/// one model share a volume fraction and shear rate (seeds, or a run
/// repeated longer), the longest is drawn (to rounding; of equals the one
/// at the paper's smaller time step, then the first listed).
pub fn flow_curves(summaries: &[PathBuf], out: &Path) -> Result<Vec<PathBuf>, CliError> {
    if summaries.is_empty() {
        return Err(CliError::Usage("no summary to plot".into()));
    }
    // a run given twice is drawn once
    let (rows, _) = cg_analysis::table::read_all(summaries)?;
    if out.is_file() {
        return Err(CliError::Usage(format!(
            "{}: is a file; give --out a folder for the figures (new or existing)",
            out.display()
        )));
    }
    std::fs::create_dir_all(out).map_err(|e| CliError::io(out, e))?;
    let t = FlowTable::of(&rows, false);
    let dense_note = if t.models.len() > 1 {
        "dashed: μ(I, p*),\nShi et al. 2020,\nat the p* of the\nsolid-line runs"
    } else {
        "dashed: μ(I, p*),\nShi et al. 2020,\nat the runs' p*"
    };
    let no_error = vec![f64::NAN; rows.len()];
    let charts = [
        (
            "viscosity",
            "",
            "shear rate γ̇  (1/tᵤ)",
            "viscosity η = τ / γ̇  (mᵤ / (xᵤ tᵤ))",
            true,
            t.series(&t.eta, &t.eta_err, &t.rate, false, true),
            "",
        ),
        (
            "friction",
            "",
            "inertial number I = γ̇ d / √(p/ρ)",
            "bulk friction μ = τ / p",
            false,
            t.series(&t.mu, &t.mu_err, &t.inertial, true, false),
            dense_note,
        ),
        (
            "temperature",
            "",
            "inertial number I",
            "T* = T ρ d / k",
            true,
            t.series(&t.t_star, &t.t_err, &t.inertial, false, true),
            "",
        ),
        (
            "softness",
            "",
            "shear rate γ̇  (1/tᵤ)",
            "p* = p d / k",
            true,
            t.series(&t.p_star, &no_error, &t.rate, false, true),
            "",
        ),
        (
            "volume_fraction",
            "",
            "inertial number I",
            "volume fraction φ",
            false,
            t.series(&t.phi, &t.phi_err, &t.inertial, false, false),
            "bars: imposed\npressure's φ",
        ),
        (
            "rate_against_stress",
            "",
            "shear stress τ  (mᵤ / (xᵤ tᵤ²))",
            "shear rate γ̇  (1/tᵤ)",
            true,
            t.series(&t.rate, &t.rate_err, &t.tau, false, true),
            "bars: imposed\nstress's rate",
        ),
    ];
    let mut files = Vec::new();
    for (name, title, x_label, y_label, log_y, series, note) in charts {
        files.extend(write_both(
            &out.join(name),
            &Chart {
                title,
                x_label,
                y_label,
                log_x: true,
                log_y,
                series,
                note,
                levels: &[],
                band: None,
                styles: &t.models,
                open: &["layered or", "banded"],
                inset: None,
            },
        )?);
    }
    files.extend(tensor_charts(&t, out)?);
    Ok(files)
}

/// The paper's Figures 2, 4 and 5 from summaries of runs under two
/// models, `labels` the paper's model's and ours (as `Params::model_label`
/// names them; rows of other models, and of volume fractions not in
/// Table 2, are left out): the paper's model solid
/// in full colour, ours dotted and faded behind it. Of several runs of one
/// point the largest N is drawn, then the longest (to rounding), then the
/// one at the smaller time step (the paper's t_c/50); error bars only where
/// the errors are reliable; Figure 2 carries the paper's inset over the
/// rates 0.1 to 10. Each figure at a journal's single-column (85 mm) and
/// double-column (178 mm) width, PNG at 300 dpi and SVG.
pub fn paper_flow(
    summaries: &[PathBuf],
    labels: &[String; 2],
    out: &Path,
) -> Result<Vec<PathBuf>, CliError> {
    let (mut rows, _) = cg_analysis::table::read_all(summaries)?;
    rows.retain(|r| labels.contains(&r.model));
    // the paper's figures draw its own volume fractions: a layering study's
    // runs at 0.56 and 0.57 in the same summaries are not among them
    rows.retain(|r| {
        cg_sweep::paper::PHI
            .iter()
            .any(|&f| (f - r.phi).abs() < 1e-9)
    });
    // the paper's model at rate 10 measures a negative shear stress (its
    // kinetic stress does no work without a SLLOD term, docs/physics.md):
    // no point of a flow curve
    let before = rows.len();
    rows.retain(|r| r.tau > 0.0);
    if rows.is_empty() {
        return Err(CliError::Usage(format!(
            "every one of the {before} runs of the two models in the {} summaries has a negative shear \
             stress (the paper's model at rate 10): nothing to draw",
            summaries.len()
        )));
    }
    if rows.len() < before {
        eprintln!(
            "paper: {} runs with a negative shear stress left out of the figures (the paper's model at \
             rate 10; docs/reproduction.md)",
            before - rows.len()
        );
    }
    if rows.is_empty() {
        return Err(CliError::Usage(format!(
            "no run of the paper's model ({}) or ours ({}) in the {} summaries given",
            labels[0],
            labels[1],
            summaries.len()
        )));
    }
    // the paper's model first: its line style is the solid one
    rows.sort_by_key(|r| r.model != labels[0]);
    cg_format::atomic::create_dir(out)?;
    let t = FlowTable::of(&rows, true);
    let names: Vec<String> = t
        .models
        .iter()
        .map(|m| {
            if *m == labels[0] {
                "paper's model".into()
            } else {
                "ours (faded)".into()
            }
        })
        .collect();
    let fade = |mut series: Vec<Series>| {
        for s in &mut series {
            s.faded = t.models[s.style] == labels[1];
        }
        series
    };
    let figures = [
        (
            "fig2",
            "shear rate γ̇  (1/tᵤ)",
            "viscosity η = τ / γ̇",
            true,
            fade(t.series(&t.eta, &t.eta_err, &t.rate, false, true)),
            "bars: reliable\nerrors only",
            Some((0.1, 10.0)),
        ),
        (
            "fig4",
            "inertial number I",
            "bulk friction μ = τ / p",
            false,
            fade(t.series(&t.mu, &t.mu_err, &t.inertial, true, false)),
            "dashed: Shi\net al. 2020",
            None,
        ),
        (
            "fig5",
            "inertial number I",
            "T* = T ρ d / k",
            true,
            fade(t.series(&t.t_star, &t.t_err, &t.inertial, false, true)),
            "bars: reliable\nerrors only",
            None,
        ),
    ];
    let mut files = Vec::new();
    for (name, x_label, y_label, log_y, series, note, inset) in figures {
        let chart = Chart {
            title: "",
            x_label,
            y_label,
            log_x: true,
            log_y,
            series,
            note,
            levels: &[],
            band: None,
            styles: &names,
            open: &["layered"],
            inset,
        };
        register_font();
        for (size, layout, scale, mm) in [
            ("single", (560, 420), (1.8, 0.6), 85.0),
            ("double", (1000, 600), (2.1, 0.75), 178.0),
        ] {
            files.extend(save_scaled(
                &out.join(format!("{name}_{size}")),
                layout,
                scale,
                Some(mm),
                &Panels {
                    charts: std::slice::from_ref(&chart),
                    cols: 1,
                },
            )?);
        }
    }
    Ok(files)
}

/// The tensor measures of the summaries (`cg_structure::tensor`), each
/// against the shear rate and the inertial number side by side: the fabric
/// anisotropy, the principal angles of stress and fabric (45 degrees for a
/// Newtonian fluid), and the normal-stress differences over the pressure.
/// Summaries without them (written before them, or runs without contact
/// snapshots for the fabric) give empty panels.
fn tensor_charts(t: &FlowTable, out: &Path) -> Result<Vec<PathBuf>, CliError> {
    let no_error = vec![f64::NAN; t.curve.len()];
    let measures = [
        (
            "fabric_anisotropy",
            "Contact-fabric anisotropy",
            "anisotropy |R′| of the fabric R = ⟨n n⟩",
            true,
            &t.anisotropy,
            &t.anisotropy_err,
            &[][..],
        ),
        (
            "stress_angle",
            "Major principal stress direction",
            "angle from +x toward −y  (degrees)",
            false,
            &t.stress_angle,
            &no_error,
            &[45.0][..],
        ),
        (
            "fabric_angle",
            "Major principal fabric direction",
            "angle from +x toward −y  (degrees)",
            false,
            &t.fabric_angle,
            &no_error,
            &[45.0][..],
        ),
        (
            "n1",
            "First normal-stress difference",
            "N1 / p = (σxx − σyy) / p,  compression positive",
            false,
            &t.n1_p,
            &t.n1_p_err,
            &[0.0][..],
        ),
        (
            "n2",
            "Second normal-stress difference",
            "N2 / p = (σyy − σzz) / p,  compression positive",
            false,
            &t.n2_p,
            &t.n2_p_err,
            &[0.0][..],
        ),
    ];
    let mut files = Vec::new();
    for (name, what, y_label, log_y, y, e, levels) in measures {
        let (by_rate, by_i) = (
            format!("{what} against shear rate"),
            format!("{what} against inertial number"),
        );
        let panel = |title, x_label, x: &[f64]| Chart {
            title,
            x_label,
            y_label,
            log_x: true,
            log_y,
            series: t.series(y, e, x, false, log_y),
            note: if levels == [45.0] {
                "dashed: 45°,\na Newtonian\nfluid's"
            } else {
                ""
            },
            levels,
            band: None,
            styles: &t.models,
            open: &["layered or", "banded"],
            inset: None,
        };
        files.extend(write_panels(
            &out.join(name),
            &[
                panel(&by_rate, "shear rate γ̇  (1/tᵤ)", &t.rate),
                panel(&by_i, "inertial number I", &t.inertial),
            ],
            2,
        )?);
    }
    Ok(files)
}

/// The columns of the sweep summaries that the flow curves draw, with
/// which rows are points of a curve.
struct FlowTable {
    /// The volume fraction, imposed or (under the pressure control)
    /// measured, and its error (NaN where imposed).
    phi: Vec<f64>,
    phi_err: Vec<f64>,
    /// What each row's curve holds fixed.
    curve: Vec<Curve>,
    rate: Vec<f64>,
    /// The rate's error (NaN where imposed).
    rate_err: Vec<f64>,
    tau: Vec<f64>,
    eta: Vec<f64>,
    eta_err: Vec<f64>,
    mu: Vec<f64>,
    mu_err: Vec<f64>,
    inertial: Vec<f64>,
    t_star: Vec<f64>,
    t_err: Vec<f64>,
    p_star: Vec<f64>,
    /// `N1 / p`, `N2 / p` and their errors (the error of p left out: it is
    /// the smaller by far).
    n1_p: Vec<f64>,
    n1_p_err: Vec<f64>,
    n2_p: Vec<f64>,
    n2_p_err: Vec<f64>,
    anisotropy: Vec<f64>,
    anisotropy_err: Vec<f64>,
    stress_angle: Vec<f64>,
    fabric_angle: Vec<f64>,
    /// Layered or banded: drawn open.
    structured: Vec<bool>,
    steady: Vec<bool>,
    /// Whether a row's errors rest on enough independent blocks.
    reliable: Vec<bool>,
    model: Vec<String>,
    /// Whether the row is a point of a flow curve (see [`Self::of`]).
    finished: Vec<bool>,
    /// The models, in order of first appearance: one line style each.
    models: Vec<String>,
    /// The curves, sorted (fixed volume fractions, then imposed
    /// pressures): one colour each.
    curves: Vec<Curve>,
}

/// What a flow curve holds fixed.
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd)]
enum Curve {
    /// The volume fraction.
    Phi(f64),
    /// The imposed pressure, stress units.
    Pressure(f64),
}

impl Curve {
    fn of(r: &cg_analysis::Summary) -> Self {
        match r.pressure_target {
            Some(p) => Self::Pressure(p),
            None => Self::Phi(r.phi),
        }
    }

    fn label(&self) -> String {
        match self {
            Self::Phi(f) => format!("φ = {f:.2}"),
            Self::Pressure(p) => format!("p = {p:.3}"),
        }
    }
}

impl FlowTable {
    /// The table of `rows`; with `by_size`, of several runs of one point
    /// the largest N is drawn before the longest. Strains within rounding
    /// of each other are one length; of equals the run at the smaller time
    /// step is drawn (the paper's t_c/50 before t_c/20), then the first.
    fn of(rows: &[cg_analysis::Summary], by_size: bool) -> Self {
        let col =
            |get: fn(&cg_analysis::Summary) -> f64| -> Vec<f64> { rows.iter().map(get).collect() };
        // null in summaries written before the tensor measures
        let opt = |get: fn(&cg_analysis::Summary) -> Option<f64>| -> Vec<f64> {
            rows.iter().map(|r| get(r).unwrap_or(f64::NAN)).collect()
        };
        let (curve, rate): (Vec<Curve>, _) =
            (rows.iter().map(Curve::of).collect(), col(|r| r.shear_rate));
        let model: Vec<String> = rows.iter().map(|r| r.model.clone()).collect();
        // only finished runs are points of a flow curve, and of several runs
        // of one point (a run repeated longer in another sweep) the longest,
        // of equals the finer step, then the first
        let size: Vec<i64> = rows.iter().map(|r| if by_size { r.n } else { 0 }).collect();
        // a summary older than version 4 does not record the step: its runs
        // had the default
        let default_step = cg_model::params::Params::default()
            .numerics
            .steps_per_contact;
        let steps: Vec<f64> = rows
            .iter()
            .map(|r| r.steps_per_contact.unwrap_or(default_step))
            .collect();
        let status: Vec<Phase> = rows.iter().map(|r| r.status).collect();
        let beats = |j: usize, k: usize| {
            let (a, b) = (&rows[j], &rows[k]);
            size[j] > size[k]
                || size[j] == size[k]
                    && (a.longer_than(b)
                        || !b.longer_than(a)
                            && (steps[j] > steps[k] || steps[j] == steps[k] && j < k))
        };
        let finished: Vec<bool> = (0..curve.len())
            .map(|k| {
                status[k] == Phase::Finished
                    && !(0..curve.len()).any(|j| {
                        j != k
                            && status[j] == Phase::Finished
                            && model[j] == model[k]
                            && curve[j] == curve[k]
                            && rate[j] == rate[k]
                            && beats(j, k)
                    })
            })
            .collect();
        let mut models: Vec<String> = Vec::new();
        for m in &model {
            if !models.contains(m) {
                models.push(m.clone());
            }
        }
        let mut curves = curve.clone();
        curves.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
        curves.dedup();
        Self {
            rate_err: opt(|r| r.shear_rate_err),
            tau: col(|r| r.tau),
            eta: col(|r| r.eta),
            eta_err: col(|r| r.eta_err),
            mu: col(|r| r.mu),
            mu_err: col(|r| r.mu_err),
            inertial: col(|r| r.I),
            t_star: col(|r| r.T_star),
            t_err: col(|r| r.T_star_err),
            p_star: col(|r| r.p_star),
            n1_p: opt(|r| r.n1.map(|n| n / r.p)),
            n1_p_err: opt(|r| r.n1_err.map(|n| n / r.p)),
            n2_p: opt(|r| r.n2.map(|n| n / r.p)),
            n2_p_err: opt(|r| r.n2_err.map(|n| n / r.p)),
            anisotropy: opt(|r| r.fabric_anisotropy),
            anisotropy_err: opt(|r| r.fabric_anisotropy_err),
            stress_angle: opt(|r| r.stress_angle),
            fabric_angle: opt(|r| r.fabric_angle),
            structured: rows
                .iter()
                .map(|r| {
                    r.layered.unwrap_or(false) || r.tilted_layers() || r.shear_band.unwrap_or(false)
                })
                .collect(),
            steady: rows.iter().map(|r| r.steady).collect(),
            reliable: rows.iter().map(|r| r.errors_reliable).collect(),
            phi: col(|r| r.phi),
            phi_err: opt(|r| r.phi_err),
            curve,
            rate,
            model,
            finished,
            models,
            curves,
        }
    }

    /// One series per model and volume fraction of `y` (error `e`)
    /// against `x`, over the rows that are points of a curve with `x`
    /// positive, and `y` too for a logarithmic axis (`log_y`). With `dense`, the first model's series carry the
    /// dense-rheology curve at their p*.
    fn series(&self, y: &[f64], e: &[f64], x: &[f64], dense: bool, log_y: bool) -> Vec<Series> {
        let mut out = Vec::new();
        for (style, m) in self.models.iter().enumerate() {
            for (colour, &c) in self.curves.iter().enumerate() {
                let rows: Vec<usize> = (0..self.curve.len())
                    .filter(|&k| {
                        self.finished[k]
                            && self.model[k] == *m
                            && self.curve[k] == c
                            && y[k].is_finite()
                            && (!log_y || y[k] > 0.0)
                            && x[k] > 0.0
                    })
                    .collect();
                if rows.is_empty() {
                    continue;
                }
                out.push(Series {
                    label: c.label(),
                    points: rows.iter().map(|&k| self.point(k, x, y, e)).collect(),
                    model: if dense && style == 0 {
                        model_curve(&rows, x, &self.p_star)
                    } else {
                        Vec::new()
                    },
                    colour,
                    style,
                    joined: true,
                    faded: false,
                });
            }
        }
        out
    }

    /// Row `k` as a point, marked by its state.
    fn point(&self, k: usize, x: &[f64], y: &[f64], e: &[f64]) -> Pt {
        Pt {
            x: x[k],
            y: y[k],
            // the error of a mean that drifts means nothing, and one from
            // too few independent blocks is not known
            err: if self.steady[k] && self.reliable[k] {
                e[k]
            } else {
                f64::NAN
            },
            mark: match (self.steady[k], self.structured[k]) {
                (false, true) => Mark::OpenCross,
                (false, false) => Mark::Cross,
                (true, true) => Mark::Open,
                (true, false) => Mark::Filled,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn signed_measures_keep_their_negative_points_on_a_linear_axis() {
        // N1 changes sign across a flow curve: a linear axis shows every
        // point, a logarithmic one only the positive
        let rows: Vec<cg_analysis::Summary> = [-0.02, 0.0, 0.03]
            .iter()
            .enumerate()
            .map(|(k, &n1)| cg_analysis::Summary {
                phi: 0.6,
                shear_rate: 10f64.powi(-(k as i32)),
                p: 2.0,
                n1: Some(n1),
                status: cg_format::status::Phase::Finished,
                steady: true,
                ..Default::default()
            })
            .collect();
        let t = FlowTable::of(&rows, false);
        let ys = |log_y| -> Vec<f64> {
            t.series(&t.n1_p, &t.n1_p_err, &t.rate, false, log_y)
                .iter()
                .flat_map(|s| s.points.iter().map(|p| p.y))
                .collect()
        };
        assert_eq!(ys(false), vec![-0.01, 0.0, 0.015]);
        assert_eq!(ys(true), vec![0.015]);
    }

    /// Of several runs of one point the largest N is drawn, then the
    /// longest (strains within rounding are one length), then the one at
    /// the finer time step, then the first listed.
    #[test]
    fn a_point_draws_its_largest_then_longest_then_finest_run() {
        let run = |n: i64, strain: f64, steps: Option<f64>| cg_analysis::Summary {
            phi: 0.59,
            shear_rate: 1e-4,
            n,
            strain_total: strain,
            steps_per_contact: steps,
            status: cg_format::status::Phase::Finished,
            ..Default::default()
        };
        let drawn = |rows: &[cg_analysis::Summary]| FlowTable::of(rows, true).finished;
        // t_c/20 a hair longer than t_c/50: one length, the finer step wins
        assert_eq!(
            drawn(&[
                run(1000, 20.000_001_2, Some(20.0)),
                run(1000, 19.999_999_7, Some(50.0))
            ]),
            vec![false, true]
        );
        // a summary without the step had the default, t_c/50
        assert_eq!(
            drawn(&[run(1000, 20.0, Some(20.0)), run(1000, 20.0, None)]),
            vec![false, true]
        );
        // really longer wins over finer, and larger over longer
        assert_eq!(
            drawn(&[run(1000, 40.0, Some(20.0)), run(1000, 20.0, Some(50.0))]),
            vec![true, false]
        );
        assert_eq!(
            drawn(&[run(1000, 40.0, Some(50.0)), run(4096, 20.0, Some(20.0))]),
            vec![false, true]
        );
        // equals: the first listed
        assert_eq!(
            drawn(&[run(1000, 20.0, Some(50.0)), run(1000, 20.0, Some(50.0))]),
            vec![true, false]
        );
    }
}
