//! Weighted nonlinear least squares and the constitutive models `cg fit`
//! tests on a sweep's flow curves.
//!
//! [`least_squares`] is Levenberg-Marquardt: each step solves the damped
//! linear problem `[J; sqrt(lambda) D] step = [r; 0]` (`r` the residuals
//! over their error bars, `J` their Jacobian, `D` Marquardt's scaling) by
//! faer's QR. The parameters' covariance is `(J^T J)^-1` scaled by the
//! reduced chi-square (the points' own error bars set the weights, the
//! residual variance their overall scale: scipy's `curve_fit` with
//! `absolute_sigma=False`). A fit is refused, with the reason, when it
//! cannot be made: no more points than parameters, data that do not
//! determine the parameters (a near-singular `J^T J`), no convergence.
//! Where the residuals lie far beyond the error bars (chi-square above its
//! 0.1 % tail) the fit is still given, its errors scaled as above, with the
//! verdict that the model does not describe the data within their errors
//! ([`Fitted::misfit`]).

use serde::Serialize;

use crate::error::AnalysisError;
use crate::summary::Summary;

/// A fitted model.
#[derive(Debug, Clone, Serialize)]
pub struct Fitted {
    /// The parameters' names.
    pub names: Vec<String>,
    /// Their values.
    pub values: Vec<f64>,
    /// Their standard errors.
    pub errors: Vec<f64>,
    /// Sum of the squared normalised residuals.
    pub chi2: f64,
    /// Degrees of freedom, points less parameters.
    pub dof: usize,
    /// Residuals `(y - f) / sigma` of each point, in order.
    pub residuals: Vec<f64>,
    /// `None` where the model describes the data within their errors; else
    /// the verdict that it does not (chi-square above its 0.1 % tail, the
    /// largest residual), beside parameters that are then a description
    /// of the data's trend, not of a law they follow.
    pub misfit: Option<String>,
}

impl Fitted {
    /// The reduced chi-square `chi2 / dof`.
    pub fn reduced_chi2(&self) -> f64 {
        self.chi2 / self.dof as f64
    }
}

/// Fit `model(params, k)` (the model's value at point `k`) to the values
/// `y` with standard errors `sigma`, from `start`. `names` name the
/// parameters in messages, `point(k)` the point `k`. A model value that is not finite (a parameter
/// out of the model's domain) rejects the step that led there.
pub fn least_squares(
    model: &dyn Fn(&[f64], usize) -> f64,
    y: &[f64],
    sigma: &[f64],
    start: &[f64],
    names: &[&str],
    point: &dyn Fn(usize) -> String,
) -> Result<Fitted, AnalysisError> {
    let (n, k) = (y.len(), start.len());
    if n <= k {
        return Err(AnalysisError::NoFit(format!(
            "{n} points for {k} parameters ({}): a fit needs more points than parameters",
            names.join(", ")
        )));
    }
    if let Some(bad) = sigma.iter().position(|s| !(*s > 0.0 && s.is_finite())) {
        return Err(AnalysisError::NoFit(format!(
            "{} has the error bar {}: every point needs a positive, finite one",
            point(bad),
            sigma[bad]
        )));
    }
    let residuals = |p: &[f64]| -> Option<Vec<f64>> {
        let r: Vec<f64> = (0..n).map(|i| (y[i] - model(p, i)) / sigma[i]).collect();
        r.iter().all(|v| v.is_finite()).then_some(r)
    };
    let chi2 = |r: &[f64]| r.iter().map(|v| v * v).sum::<f64>();
    let mut p = start.to_vec();
    let Some(mut r) = residuals(&p) else {
        return Err(AnalysisError::NoFit(format!(
            "the model is not finite at the starting parameters {p:?}"
        )));
    };
    let mut c = chi2(&r);
    let mut lambda = 1e-3;
    let mut converged = false;
    for _ in 0..500 {
        let j = jacobian(model, &p, sigma);
        let scale: Vec<f64> = (0..k)
            .map(|a| {
                (0..n)
                    .map(|i| j[i][a] * j[i][a])
                    .sum::<f64>()
                    .sqrt()
                    .max(1e-300)
            })
            .collect();
        let mut accepted = false;
        while lambda < 1e16 {
            let step = damped_step(&j, &r, &scale, lambda);
            let trial: Vec<f64> = p.iter().zip(&step).map(|(a, b)| a + b).collect();
            if let Some(rt) = residuals(&trial) {
                let ct = chi2(&rt);
                if ct <= c {
                    let small = step
                        .iter()
                        .zip(&p)
                        .all(|(s, v)| s.abs() <= 1e-10 * (v.abs() + 1e-12));
                    converged = (c - ct) <= 1e-14 * c.max(1e-300) || small;
                    (p, r, c) = (trial, rt, ct);
                    lambda = (lambda / 3.0).max(1e-12);
                    accepted = true;
                    break;
                }
            }
            lambda *= 4.0;
        }
        if !accepted || converged {
            converged = true;
            break;
        }
    }
    if !converged {
        return Err(AnalysisError::NoFit(format!(
            "no convergence in 500 steps from {start:?} (at {p:?})"
        )));
    }
    let j = jacobian(model, &p, sigma);
    let cov = covariance(&j, names)?;
    let dof = n - k;
    let red = c / dof as f64;
    let misfit = (chi2_tail_z(c, dof) > 3.09).then(|| {
        format!(
            "the model does not describe the data within their errors: chi-square {c:.4e} for {dof} degrees \
             of freedom (reduced {red:.3e}; above its 0.1 % tail), the largest residual {:.3e} error bars at {}",
            r.iter().fold(0.0f64, |m, v| m.max(v.abs())),
            point(
                r.iter()
                    .enumerate()
                    .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
                    .map_or(0, |(i, _)| i)
            )
        )
    });
    Ok(Fitted {
        names: names.iter().map(|s| s.to_string()).collect(),
        errors: (0..k).map(|a| (cov[a][a] * red).sqrt()).collect(),
        values: p,
        chi2: c,
        dof,
        residuals: r,
        misfit,
    })
}

/// `d f(p, i) / d p_a / sigma_i` by central differences, a relative step
/// of 1e-6 (the models are smooth; their curvature's error is 1e-12 of
/// the derivative, far below what the fits resolve).
fn jacobian(model: &dyn Fn(&[f64], usize) -> f64, p: &[f64], sigma: &[f64]) -> Vec<Vec<f64>> {
    let mut j = vec![vec![0.0; p.len()]; sigma.len()];
    for a in 0..p.len() {
        let h = 1e-6 * p[a].abs().max(1e-6);
        let (mut up, mut down) = (p.to_vec(), p.to_vec());
        up[a] += h;
        down[a] -= h;
        for i in 0..sigma.len() {
            j[i][a] = (model(&up, i) - model(&down, i)) / (2.0 * h) / sigma[i];
        }
    }
    j
}

/// The Levenberg-Marquardt step: the least-squares solution of `[J;
/// sqrt(lambda) diag(scale)] step = [r; 0]`, by faer's QR.
fn damped_step(j: &[Vec<f64>], r: &[f64], scale: &[f64], lambda: f64) -> Vec<f64> {
    use faer::linalg::solvers::SolveLstsq;
    let (n, k) = (j.len(), scale.len());
    let a = faer::Mat::<f64>::from_fn(n + k, k, |i, c| {
        if i < n {
            j[i][c]
        } else if i - n == c {
            lambda.sqrt() * scale[c]
        } else {
            0.0
        }
    });
    let b = faer::Mat::<f64>::from_fn(n + k, 1, |i, _| if i < n { r[i] } else { 0.0 });
    let x = a.qr().solve_lstsq(&b);
    (0..k).map(|c| x[(c, 0)]).collect()
}

/// `(J^T J)^-1`, refused when the data do not determine the parameters:
/// the correlation form of `J^T J` (unit diagonal) with an eigenvalue
/// below 1e-10, which names the parameters that trade off.
fn covariance(j: &[Vec<f64>], names: &[&str]) -> Result<Vec<Vec<f64>>, AnalysisError> {
    let k = names.len();
    let jtj = |a: usize, b: usize| j.iter().map(|row| row[a] * row[b]).sum::<f64>();
    let d: Vec<f64> = (0..k).map(|a| jtj(a, a).sqrt()).collect();
    if let Some(a) = d.iter().position(|v| !(*v > 0.0 && v.is_finite())) {
        return Err(AnalysisError::NoFit(format!(
            "the data do not constrain {}: the model does not change with it at these points",
            names[a]
        )));
    }
    let corr = faer::Mat::<f64>::from_fn(k, k, |a, b| jtj(a, b) / (d[a] * d[b]));
    let eig = corr
        .self_adjoint_eigen(faer::Side::Lower)
        .map_err(|_| AnalysisError::NoFit("the normal matrix has no eigendecomposition".into()))?;
    let (s, u) = (eig.S().column_vector(), eig.U());
    if s[0] < 1e-10 {
        let mut trade: Vec<&str> = (0..k)
            .filter(|&a| u[(a, 0)].abs() > 0.3)
            .map(|a| names[a])
            .collect();
        trade.sort_unstable();
        return Err(AnalysisError::NoFit(format!(
            "the data do not determine the parameters: {} trade off against each other at these points \
             (give points over a wider range)",
            trade.join(" and ")
        )));
    }
    Ok((0..k)
        .map(|a| {
            (0..k)
                .map(|b| (0..k).map(|m| u[(a, m)] * u[(b, m)] / s[m]).sum::<f64>() / (d[a] * d[b]))
                .collect()
        })
        .collect())
}

/// How many standard deviations a chi-square `c` with `dof` degrees of
/// freedom lies above its mean, by the Wilson-Hilferty cube-root normal
/// approximation (good to a few per cent in the tail from dof 1).
fn chi2_tail_z(c: f64, dof: usize) -> f64 {
    let v = dof as f64;
    let q = 2.0 / (9.0 * v);
    ((c / v).cbrt() - (1.0 - q)) / q.sqrt()
}

/// The constitutive models of `cg fit`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Model {
    /// Bagnold's inertial scaling `tau = B gdot^2`, per volume fraction.
    Bagnold,
    /// The dense rheology of Shi et al. (docs/analysis.md), `mu = [mu_0 +
    /// (mu_inf - mu_0) / (1 + I_0 / I)] [1 - (p* / p*_0)^(1/2)]`, over all
    /// points given.
    Shi,
    /// The viscosity's divergence at jamming, `eta = A (phi_J -
    /// phi)^-beta`, at each volume fraction's lowest shear rate.
    Jamming,
    /// The drag-set plateau `eta = a C` at low rates, per volume fraction:
    /// the viscosity in units of the drag coefficient.
    DragPlateau,
    /// The volume fraction of a flow at imposed pressure,
    /// `phi = phi_c (1 - I / I_phi) (1 + p* / p*_phi)`: the first-order dilatancy with the
    /// inertial number (the linear `phi_max - b I` of da Cruz et al., PRE
    /// 72, 021309 (2005)) and compaction with the softness, over the
    /// pressure-controlled runs given (their phi has an error bar).
    Dilatancy,
}

/// The constants Shi et al. fitted (docs/analysis.md), in [`Model::Shi`]'s
/// parameter order.
pub const SHI_PAPER: [f64; 4] = [0.15, 0.42, 0.06, 0.9];

/// One fit of a model to a group of a summary's runs.
#[derive(Debug, Clone, Serialize)]
pub struct GroupFit {
    /// The volume fraction of the group (None for a fit over all).
    pub phi: Option<f64>,
    /// The points used.
    pub points: usize,
    /// The fit, or why there is none.
    pub fit: Result<Fitted, String>,
    /// The points, with the model at each (NaN without a fit).
    pub data: Vec<FitPoint>,
}

/// One run of a fit: what was fitted and the model there.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FitPoint {
    /// The run's volume fraction.
    pub phi: f64,
    /// The run's shear rate, 1/time.
    pub shear_rate: f64,
    /// What the model is drawn against: the shear rate (Bagnold), I
    /// (Shi), the volume fraction (jamming) or the drag coefficient
    /// (drag plateau), in its units.
    pub x: f64,
    /// What is fitted: tau (Bagnold, stress units), mu (Shi), ln eta
    /// (jamming, eta in mass / (length time)) or eta (drag plateau).
    pub y: f64,
    /// The standard error of `y`, its weight in the fit.
    pub sigma: f64,
    /// The fitted model at the point.
    pub model: f64,
    /// What the model takes at the point ([`Model::value`]): `[gdot, 0]`,
    /// `[I, p*]`, `[phi, 0]` or `[C, 0]`, so that another tool can refit
    /// the same data.
    pub features: [f64; 2],
}

impl FitPoint {
    /// The normalised residual `(y - model) / sigma`.
    pub fn residual(&self) -> f64 {
        (self.y - self.model) / self.sigma
    }
}

impl Model {
    /// The parameters' names.
    pub fn names(self) -> &'static [&'static str] {
        match self {
            Model::Bagnold => &["B"],
            Model::Shi => &["mu_0", "mu_inf", "I_0", "p*_0"],
            Model::Jamming => &["ln_A", "phi_J", "beta"],
            Model::DragPlateau => &["a"],
            Model::Dilatancy => &["phi_c", "I_phi", "p*_phi"],
        }
    }

    /// Fit the model to `rows` (finished, steady runs only), per volume
    /// fraction where the model is.
    pub fn fit(self, rows: &[Summary]) -> Vec<GroupFit> {
        let usable: Vec<&Summary> = rows
            .iter()
            .filter(|r| r.status == cg_format::status::Phase::Finished && r.steady)
            .collect();
        match self {
            Model::Shi | Model::Jamming | Model::Dilatancy => vec![self.fit_group(None, &usable)],
            Model::Bagnold | Model::DragPlateau => {
                let mut phis: Vec<f64> = usable.iter().map(|r| r.phi).collect();
                phis.sort_by(f64::total_cmp);
                phis.dedup();
                phis.iter()
                    .map(|&phi| {
                        let group: Vec<&Summary> =
                            usable.iter().copied().filter(|r| r.phi == phi).collect();
                        self.fit_group(Some(phi), &group)
                    })
                    .collect()
            }
        }
    }

    fn fit_group(self, phi: Option<f64>, rows: &[&Summary]) -> GroupFit {
        let rows: Vec<&Summary> = match self {
            Model::Jamming => lowest_rate_each_phi(rows),
            Model::DragPlateau => rows
                .iter()
                .copied()
                .filter(|r| r.background_drag > 0.0)
                .collect(),
            Model::Dilatancy => rows
                .iter()
                .copied()
                .filter(|r| r.phi_err.is_some())
                .collect(),
            _ => rows.to_vec(),
        };
        // (x for drawing, y, sigma) and the model at a point
        let (x, y, sigma): (Vec<f64>, Vec<f64>, Vec<f64>) = match self {
            Model::Bagnold => unzip3(rows.iter().map(|r| (r.shear_rate, r.tau, r.tau_err))),
            Model::Shi => unzip3(rows.iter().map(|r| (r.I, r.mu, r.mu_err))),
            Model::Jamming => unzip3(rows.iter().map(|r| (r.phi, r.eta.ln(), r.eta_err / r.eta))),
            Model::DragPlateau => {
                unzip3(rows.iter().map(|r| (r.background_drag, r.eta, r.eta_err)))
            }
            Model::Dilatancy => unzip3(
                rows.iter()
                    .map(|r| (r.I, r.phi, r.phi_err.unwrap_or(f64::NAN))),
            ),
        };
        let feature: Vec<[f64; 2]> = rows
            .iter()
            .map(|r| match self {
                Model::Bagnold => [r.shear_rate, 0.0],
                Model::Shi | Model::Dilatancy => [r.I, r.p_star],
                Model::Jamming => [r.phi, 0.0],
                Model::DragPlateau => [r.background_drag, 0.0],
            })
            .collect();
        let f = |p: &[f64], k: usize| self.value(p, feature[k]);
        let start = self.start(&x, &y);
        let point = |k: usize| {
            format!(
                "the run at phi {} and rate {:e}",
                rows[k].phi, rows[k].shear_rate
            )
        };
        let fit =
            least_squares(&f, &y, &sigma, &start, self.names(), &point).map_err(|e| e.to_string());
        let data = (0..y.len())
            .map(|k| FitPoint {
                phi: rows[k].phi,
                shear_rate: rows[k].shear_rate,
                x: x[k],
                y: y[k],
                sigma: sigma[k],
                model: fit.as_ref().map_or(f64::NAN, |ft| f(&ft.values, k)),
                features: feature[k],
            })
            .collect();
        GroupFit {
            phi,
            points: y.len(),
            fit,
            data,
        }
    }

    /// The model at parameters `p` and a point's features (`[gdot]`,
    /// `[I, p*]`, `[phi]` or `[C]`).
    pub fn value(self, p: &[f64], x: [f64; 2]) -> f64 {
        match self {
            Model::Bagnold => p[0] * x[0] * x[0],
            Model::Shi => {
                let (mu0, muinf, i0, ps0) = (p[0], p[1], p[2], p[3]);
                if !(i0 > 0.0 && ps0 > 0.0) {
                    return f64::NAN;
                }
                (mu0 + (muinf - mu0) / (1.0 + i0 / x[0])) * (1.0 - (x[1] / ps0).sqrt())
            }
            Model::Jamming => {
                let gap = p[1] - x[0];
                if gap > 0.0 {
                    p[0] - p[2] * gap.ln()
                } else {
                    f64::NAN
                }
            }
            Model::DragPlateau => p[0] * x[0],
            Model::Dilatancy => {
                if !(p[1] > 0.0 && p[2] > 0.0) {
                    return f64::NAN;
                }
                p[0] * (1.0 - x[0] / p[1]) * (1.0 + x[1] / p[2])
            }
        }
    }

    /// Where the iteration starts: the paper's constants for Shi et al.;
    /// otherwise values read off the data.
    fn start(self, x: &[f64], y: &[f64]) -> Vec<f64> {
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
        match self {
            Model::Bagnold => vec![mean(
                &y.iter()
                    .zip(x)
                    .map(|(t, g)| t / (g * g))
                    .collect::<Vec<_>>(),
            )],
            Model::Shi => SHI_PAPER.to_vec(),
            Model::Jamming => {
                let top = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                let phi_j = top + 0.02;
                let beta = 2.0;
                let ln_a = mean(
                    &y.iter()
                        .zip(x)
                        .map(|(l, p)| l + beta * (phi_j - p).ln())
                        .collect::<Vec<_>>(),
                );
                vec![ln_a, phi_j, beta]
            }
            Model::DragPlateau => vec![mean(
                &y.iter().zip(x).map(|(e, c)| e / c).collect::<Vec<_>>(),
            )],
            // near random close packing, dilating by half at I = 1,
            // compacting by a tenth at p* = 0.1
            Model::Dilatancy => vec![y.iter().copied().fold(0.0, f64::max), 2.0, 1.0],
        }
    }
}

/// Each volume fraction's run at the lowest shear rate.
fn lowest_rate_each_phi<'a>(rows: &[&'a Summary]) -> Vec<&'a Summary> {
    let mut out: Vec<&Summary> = Vec::new();
    for r in rows {
        match out.iter_mut().find(|o| o.phi == r.phi) {
            Some(o) if r.shear_rate < o.shear_rate => *o = r,
            Some(_) => {}
            None => out.push(r),
        }
    }
    out.sort_by(|a, b| a.phi.total_cmp(&b.phi));
    out
}

fn unzip3(it: impl Iterator<Item = (f64, f64, f64)>) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let (mut a, mut b, mut c) = (Vec::new(), Vec::new(), Vec::new());
    for (x, y, z) in it {
        a.push(x);
        b.push(y);
        c.push(z);
    }
    (a, b, c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use cg_model::rng::Rng;

    #[test]
    fn shi_at_the_papers_constants_has_its_limits() {
        let mu = |i: f64, p: f64| Model::Shi.value(&SHI_PAPER, [i, p]);
        // mu -> mu_0 (1 - sqrt(p*/p*_0)) as I -> 0 and mu_inf (...) as I -> inf
        let soft = 1.0 - (0.01f64 / 0.9).sqrt();
        assert!((mu(1e-9, 0.01) - 0.15 * soft).abs() < 1e-6);
        assert!((mu(1e9, 0.01) - 0.42 * soft).abs() < 1e-6);
        // half-way at I = I_0
        assert!((mu(0.06, 0.0) - 0.285).abs() < 1e-12);
    }

    fn label(k: usize) -> String {
        format!("point {k}")
    }

    /// A standard normal deviate (Box-Muller).
    fn normal(rng: &mut Rng) -> f64 {
        let (u, v) = (rng.range(1e-12, 1.0), rng.range(0.0, 1.0));
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }

    /// Runs on `points` whose `mu` (Shi), `tau` (Bagnold) or `eta`
    /// (jamming) follow `model` at `truth`, with relative noise `noise`
    /// and error bars that say so.
    fn synthetic(model: Model, truth: &[f64], rng: &mut Rng, noise: f64) -> Vec<Summary> {
        let mut rows = Vec::new();
        for k in 0..24 {
            let mut r = Summary {
                status: cg_format::status::Phase::Finished,
                steady: true,
                ..Summary::default()
            };
            match model {
                Model::Bagnold => {
                    r.phi = 0.6;
                    r.shear_rate = 10f64.powf(-3.0 + 3.0 * k as f64 / 23.0);
                    let t = model.value(truth, [r.shear_rate, 0.0]);
                    r.tau_err = noise * t;
                    r.tau = t + r.tau_err * normal(rng);
                }
                Model::Shi => {
                    r.I = 10f64.powf(-3.0 + 3.5 * (k % 12) as f64 / 11.0);
                    r.p_star = if k < 12 { 0.01 } else { 0.1 };
                    let m = model.value(truth, [r.I, r.p_star]);
                    r.mu_err = noise * m;
                    r.mu = m + r.mu_err * normal(rng);
                }
                Model::Jamming => {
                    r.phi = 0.50 + 0.005 * k as f64;
                    r.shear_rate = 1e-4;
                    let l = model.value(truth, [r.phi, 0.0]);
                    r.eta = l.exp() * (1.0 + noise * normal(rng));
                    r.eta_err = noise * l.exp();
                }
                Model::DragPlateau => {
                    r.phi = 0.55;
                    r.background_drag = 10.0 * (k + 1) as f64;
                    let e = model.value(truth, [r.background_drag, 0.0]);
                    r.eta_err = noise * e;
                    r.eta = e + r.eta_err * normal(rng);
                }
                Model::Dilatancy => {
                    r.I = 10f64.powf(-3.0 + 3.0 * (k % 12) as f64 / 11.0);
                    r.p_star = if k < 12 { 1e-4 } else { 1e-2 };
                    let f = model.value(truth, [r.I, r.p_star]);
                    // a phi is known far better than a stress: a tenth of
                    // the relative noise
                    let err = 0.1 * noise * f;
                    r.phi = f + err * normal(rng);
                    r.phi_err = Some(err);
                }
            }
            rows.push(r);
        }
        rows
    }

    /// Point `i`'s squared normalised residual at the true parameters.
    fn truth_chi2(model: Model, truth: &[f64], rows: &[Summary], i: usize) -> f64 {
        let r = &rows[i];
        let (y, s, m) = match model {
            Model::Bagnold => (r.tau, r.tau_err, model.value(truth, [r.shear_rate, 0.0])),
            Model::Shi => (r.mu, r.mu_err, model.value(truth, [r.I, r.p_star])),
            Model::Jamming => (
                r.eta.ln(),
                r.eta_err / r.eta,
                model.value(truth, [r.phi, 0.0]),
            ),
            Model::DragPlateau => (
                r.eta,
                r.eta_err,
                model.value(truth, [r.background_drag, 0.0]),
            ),
            Model::Dilatancy => (
                r.phi,
                r.phi_err.unwrap(),
                model.value(truth, [r.I, r.p_star]),
            ),
        };
        ((y - m) / s).powi(2)
    }

    #[test]
    fn each_model_recovers_its_parameters_and_its_error_bars_cover() {
        // 200 noisy data sets per model: the truth must lie within one
        // standard error in about 68 % of them. With 20-odd degrees of
        // freedom the t-distribution puts it near 67 %; 200 draws have a
        // binomial spread of 3.3 points, so 57 % to 78 % is three of them.
        for (model, truth) in [
            (Model::Bagnold, vec![3.5e4]),
            (Model::Shi, vec![0.12, 0.45, 0.08, 0.8]),
            (Model::Jamming, vec![1.5, 0.64, 2.2]),
            (Model::DragPlateau, vec![0.7]),
            (Model::Dilatancy, vec![0.64, 2.5, 0.5]),
        ] {
            let mut rng = Rng::new(17);
            let k = truth.len();
            let mut inside = vec![0usize; k];
            let (seeds, mut fitted) = (200, 0);
            for _ in 0..seeds {
                let rows = synthetic(model, &truth, &mut rng, 0.03);
                let fits = model.fit(&rows);
                assert_eq!(fits.len(), 1);
                // every honest data set is fitted; the chi-square test
                // calls 0.1 % of them a misfit
                let f = fits[0].fit.as_ref().unwrap();
                if f.misfit.is_some() {
                    continue;
                }
                fitted += 1;
                // the minimum found is at least as good as the truth: the
                // iteration reached the right basin
                let at_truth: f64 = fits[0]
                    .data
                    .iter()
                    .enumerate()
                    .map(|(i, _)| truth_chi2(model, &truth, &rows, i))
                    .sum();
                assert!(
                    f.chi2 <= at_truth * (1.0 + 1e-9),
                    "{model:?}: {} against {at_truth}",
                    f.chi2
                );
                for a in 0..k {
                    if (f.values[a] - truth[a]).abs() <= f.errors[a] {
                        inside[a] += 1;
                    }
                }
            }
            assert!(
                seeds - fitted <= 3,
                "{model:?}: {} of {seeds} called misfits",
                seeds - fitted
            );
            for a in 0..k {
                let share = inside[a] as f64 / fitted as f64;
                assert!(
                    (0.57..=0.78).contains(&share),
                    "{model:?} {}: {share}",
                    model.names()[a]
                );
            }
        }
    }

    #[test]
    fn a_linear_fit_matches_the_closed_form() {
        // y = a x through the origin: a = sum(w x y) / sum(w x^2), its
        // variance 1 / sum(w x^2) times the reduced chi-square; the
        // iteration must land on both to round-off.
        let x = [1.0, 2.0, 3.0, 4.0, 5.0];
        let y = [2.1, 3.9, 6.2, 7.8, 10.3];
        let s = [0.1, 0.2, 0.1, 0.3, 0.2];
        let f = least_squares(&|p, k| p[0] * x[k], &y, &s, &[1.0], &["a"], &label).unwrap();
        let w: Vec<f64> = s.iter().map(|v| 1.0 / (v * v)).collect();
        let sxx: f64 = (0..5).map(|k| w[k] * x[k] * x[k]).sum();
        let a = (0..5).map(|k| w[k] * x[k] * y[k]).sum::<f64>() / sxx;
        let chi2: f64 = (0..5).map(|k| w[k] * (y[k] - a * x[k]).powi(2)).sum();
        assert!((f.values[0] / a - 1.0).abs() < 1e-9, "{} {a}", f.values[0]);
        assert!((f.errors[0] / (chi2 / 4.0 / sxx).sqrt() - 1.0).abs() < 1e-6);
        assert!((f.chi2 / chi2 - 1.0).abs() < 1e-9);
    }

    #[test]
    fn fits_the_data_cannot_support_are_refused_with_the_reason() {
        let x = [1.0, 2.0, 3.0];
        let ok_sigma = [0.1; 3];
        let cases: Vec<(Result<Fitted, AnalysisError>, &str)> = vec![
            (
                least_squares(
                    &|p, k| p[0] * x[k] + p[1],
                    &[1.0, 2.0],
                    &[0.1, 0.1],
                    &[1.0, 0.0],
                    &["a", "b"],
                    &label,
                ),
                "2 points for 2 parameters",
            ),
            (
                // a and b enter only as their product
                least_squares(
                    &|p, k| p[0] * p[1] * x[k],
                    &[1.0, 2.0, 3.0],
                    &ok_sigma,
                    &[1.0, 1.0],
                    &["a", "b"],
                    &label,
                ),
                "a and b trade off",
            ),
            (
                least_squares(
                    &|p, k| p[0] * x[k],
                    &[1.0, 2.0, 3.0],
                    &[0.1, 0.0, 0.1],
                    &[1.0],
                    &["a"],
                    &label,
                ),
                "point 1 has the error bar 0",
            ),
        ];
        for (result, needle) in cases {
            let e = result.unwrap_err().to_string();
            assert!(e.contains(needle), "expected '{needle}' in: {e}");
        }
    }

    #[test]
    fn a_misfit_is_fitted_and_called_one() {
        // a line through a parabola's points, with tight error bars: the
        // slope is the weighted least-squares one (36/14 for y = x^2 at
        // x = 1, 2, 3), its error scaled by the reduced chi-square as
        // curve_fit scales it, and the verdict says the line does not
        // describe the points
        let x = [1.0, 2.0, 3.0];
        let f = least_squares(
            &|p, k| p[0] * x[k],
            &[1.0, 4.0, 9.0],
            &[0.1; 3],
            &[1.0],
            &["a"],
            &label,
        )
        .unwrap();
        assert!((f.values[0] - 36.0 / 14.0).abs() < 1e-9, "{}", f.values[0]);
        let chi2: f64 = (0..3)
            .map(|k| ((x[k] * x[k] - f.values[0] * x[k]) / 0.1).powi(2))
            .sum();
        let sxx: f64 = x.iter().map(|v| v * v / 0.01).sum();
        assert!((f.errors[0] / (chi2 / 2.0 / sxx).sqrt() - 1.0).abs() < 1e-6);
        let verdict = f.misfit.unwrap();
        assert!(verdict.contains("does not describe the data"), "{verdict}");
        // data the model does describe get no verdict
        let f = least_squares(
            &|p, k| p[0] * x[k],
            &[1.02, 1.97, 3.05],
            &[0.1; 3],
            &[1.0],
            &["a"],
            &label,
        )
        .unwrap();
        assert!(f.misfit.is_none());
    }
}
