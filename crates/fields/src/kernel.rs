//! Coarse-graining kernels, each normalised exactly in the dimension used.
//!
//! A kernel is set by its **width** `w` and has a compact **cutoff** `c`:
//!
//! | kernel | shape | cutoff | standard deviation (1D) |
//! |---|---|---|---|
//! | `gauss` | `exp(-u^2 / 2w^2)`, truncated | `c = 3w` | `0.986 w` (w before truncation) |
//! | `lucy` | `(1 + 3|u|/c)(1 - |u|/c)^3` | `c = 2w` | `0.617 w` |
//! | `heaviside` | constant | `c = w` | `0.577 w` |
//!
//! These are MercuryCG's conventions: `w` is the Gaussian's standard deviation
//! and the cutoff of the polynomial kernels scales with it. In 1D (profiles
//! along y) the kernel integrates to one over the line; in 3D to one over
//! space. For exact bin averages and line integrals the 1D kernels also
//! provide their first and second antiderivatives `C1(u) = int W` and
//! `C2(u) = int C1` (both from `-c`), in closed form: polynomials for Lucy and
//! Heaviside, the error function for the Gaussian.

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

/// The kernel families.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum KernelKind {
    /// Lucy polynomial (default: smooth, compact, cheap).
    Lucy,
    /// Gaussian truncated at three standard deviations.
    Gauss,
    /// Box (Heaviside) function.
    Heaviside,
}

impl std::str::FromStr for KernelKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "lucy" => Ok(Self::Lucy),
            "gauss" | "gaussian" => Ok(Self::Gauss),
            "heaviside" | "box" => Ok(Self::Heaviside),
            _ => Err(format!("unknown kernel '{s}' (lucy, gauss, heaviside)")),
        }
    }
}

/// A kernel of a given family and width.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Kernel {
    /// Family.
    pub kind: KernelKind,
    /// Width `w`, length units.
    pub width: f64,
    /// Cutoff `c`, length units.
    pub cutoff: f64,
    /// 1D normalisation of the truncated Gaussian (`Phi(3) - Phi(-3)`).
    gauss_mass: f64,
}

/// Standard normal cumulative distribution.
fn phi_cdf(x: f64) -> f64 {
    0.5 * libm::erfc(-x / std::f64::consts::SQRT_2)
}

/// Standard normal density.
fn phi_pdf(x: f64) -> f64 {
    (-0.5 * x * x).exp() / (2.0 * PI).sqrt()
}

impl Kernel {
    /// A kernel of family `kind` and width `w` (length units).
    pub fn new(kind: KernelKind, width: f64) -> Self {
        let cutoff = match kind {
            KernelKind::Gauss => 3.0 * width,
            KernelKind::Lucy => 2.0 * width,
            KernelKind::Heaviside => width,
        };
        Self {
            kind,
            width,
            cutoff,
            gauss_mass: phi_cdf(3.0) - phi_cdf(-3.0),
        }
    }

    /// 1D kernel `W(u)`, with `int W du = 1`, 1/length.
    pub fn w1(&self, u: f64) -> f64 {
        let c = self.cutoff;
        let a = u.abs();
        if a >= c {
            return 0.0;
        }
        match self.kind {
            KernelKind::Lucy => {
                let t = a / c;
                1.25 / c * (1.0 + 3.0 * t) * (1.0 - t).powi(3)
            }
            KernelKind::Gauss => phi_pdf(u / self.width) / (self.width * self.gauss_mass),
            KernelKind::Heaviside => 0.5 / c,
        }
    }

    /// `C1(u) = int_{-c}^{u} W`, rising from 0 to 1 across `[-c, c]`.
    pub fn c1(&self, u: f64) -> f64 {
        let c = self.cutoff;
        if u <= -c {
            return 0.0;
        }
        if u >= c {
            return 1.0;
        }
        match self.kind {
            KernelKind::Lucy => {
                // int_0^t (5/4)(1 - 6s^2 + 8s^3 - 3s^4) ds for t = |u|/c
                let t = u.abs() / c;
                let f = 1.25 * t * (1.0 - t * t * (2.0 - t * (2.0 - 0.6 * t)));
                0.5 + f.copysign(u)
            }
            KernelKind::Gauss => (phi_cdf(u / self.width) - phi_cdf(-3.0)) / self.gauss_mass,
            KernelKind::Heaviside => (u + c) / (2.0 * c),
        }
    }

    /// `C2(u) = int_{-c}^{u} C1`, length units: 0 below `-c` and exactly
    /// `u` above `c` (the kernel has zero mean).
    pub fn c2(&self, u: f64) -> f64 {
        let c = self.cutoff;
        if u <= -c {
            return 0.0;
        }
        if u >= c {
            return u;
        }
        match self.kind {
            KernelKind::Lucy => {
                // for t = |u|/c >= 0: C2(u) = c (1/8 + t/2 + G(t)) with
                // G(t) = (5/4)(t^2/2 - t^4/2 + 2t^5/5 - t^6/10); for u < 0 by
                // the symmetry C1(-u) = 1 - C1(u): C2(-v) = C2(v) - v
                let t = u.abs() / c;
                let t2 = t * t;
                let g = 1.25 * t2 * (0.5 - t2 * (0.5 - t * (0.4 - 0.1 * t)));
                let pos = c * (0.125 + 0.5 * t + g);
                if u >= 0.0 { pos } else { pos + u }
            }
            KernelKind::Gauss => {
                // int (Phi(x) - Phi(-3)) dx = x Phi(x) + phi(x) - x Phi(-3)
                let w = self.width;
                let prim = |x: f64| x * phi_cdf(x) + phi_pdf(x) - x * phi_cdf(-3.0);
                w * (prim(u / w) - prim(-3.0)) / self.gauss_mass
            }
            KernelKind::Heaviside => (u + c).powi(2) / (4.0 * c),
        }
    }

    /// 3D kernel `W(r)` at distance `r`, with `int W dV = 1`, 1/length^3.
    pub fn w3(&self, r: f64) -> f64 {
        let c = self.cutoff;
        if r >= c {
            return 0.0;
        }
        match self.kind {
            KernelKind::Lucy => {
                let t = r / c;
                105.0 / (16.0 * PI * c.powi(3)) * (1.0 + 3.0 * t) * (1.0 - t).powi(3)
            }
            KernelKind::Gauss => {
                let w = self.width;
                // int_0^{3w} 4 pi r^2 exp(-r^2/2w^2) dr
                let norm = (2.0 * PI).powf(1.5)
                    * w.powi(3)
                    * ((phi_cdf(3.0) - phi_cdf(-3.0)) - 2.0 * 3.0 * phi_pdf(3.0));
                (-0.5 * (r / w).powi(2)).exp() / norm
            }
            KernelKind::Heaviside => 3.0 / (4.0 * PI * c.powi(3)),
        }
    }

    /// The average of the 1D kernel centred at `x` over the bin `[lo, hi]`.
    pub fn bin_average(&self, x: f64, lo: f64, hi: f64) -> f64 {
        (self.c1(hi - x) - self.c1(lo - x)) / (hi - lo)
    }

    /// The average over the bin `[lo, hi]` of the line integral of the 1D
    /// kernel along the segment from `a` to `b` (parametrised uniformly on
    /// [0, 1]): what a contact whose branch spans `a..b` in y contributes.
    pub fn bin_average_segment(&self, a: f64, b: f64, lo: f64, hi: f64) -> f64 {
        let len = b - a;
        // below 1e-6 of the cutoff the segment is a point to within
        // (len/c)^2 / 24 ~ 4e-14 relative, and the C2 difference would
        // cancel catastrophically
        if len.abs() < 1e-6 * self.cutoff {
            return self.bin_average(0.5 * (a + b), lo, hi);
        }
        let c2 = |u: f64| self.c2(u);
        (c2(hi - a) - c2(lo - a) - c2(hi - b) + c2(lo - b)) / (len * (hi - lo))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kernels() -> Vec<Kernel> {
        [KernelKind::Lucy, KernelKind::Gauss, KernelKind::Heaviside]
            .iter()
            .flat_map(|&k| [0.3, 1.0, 2.7].map(|w| Kernel::new(k, w)))
            .collect()
    }

    /// Composite Gauss-Legendre quadrature of `f` on `[a, b]` with `m`
    /// panels of 5 points: exact for degree-9 polynomials per panel.
    fn quad(f: impl Fn(f64) -> f64, a: f64, b: f64, m: usize) -> f64 {
        let x = [
            0.0,
            0.538_469_310_105_683_1,
            -0.538_469_310_105_683_1,
            0.906_179_845_938_664,
            -0.906_179_845_938_664,
        ];
        let w = [
            0.568_888_888_888_888_9,
            0.478_628_670_499_366_5,
            0.478_628_670_499_366_5,
            0.236_926_885_056_189_1,
            0.236_926_885_056_189_1,
        ];
        let h = (b - a) / m as f64;
        (0..m)
            .map(|k| {
                let mid = a + (k as f64 + 0.5) * h;
                (0..5).map(|j| w[j] * f(mid + 0.5 * h * x[j])).sum::<f64>() * 0.5 * h
            })
            .sum()
    }

    #[test]
    fn kernels_are_normalised_in_1d_and_3d() {
        for k in kernels() {
            let c = k.cutoff;
            // Lucy and Heaviside are polynomials on each side of 0, so panel
            // boundaries at 0 make the quadrature exact; the Gaussian is
            // smooth, so 400 panels of degree 9 are exact to round-off.
            let one = quad(|u| k.w1(u), -c, 0.0, 400) + quad(|u| k.w1(u), 0.0, c, 400);
            assert!((one - 1.0).abs() < 1e-12, "{k:?}: 1D integral {one}");
            let one3 = quad(|r| 4.0 * PI * r * r * k.w3(r), 0.0, c, 400);
            assert!((one3 - 1.0).abs() < 1e-12, "{k:?}: 3D integral {one3}");
        }
    }

    #[test]
    fn antiderivatives_match_quadrature() {
        for k in kernels() {
            let c = k.cutoff;
            for &u in &[
                -c,
                -0.7 * c,
                -0.2 * c,
                0.0,
                0.1 * c,
                0.55 * c,
                0.999 * c,
                c,
                1.5 * c,
            ] {
                // W vanishes past the cutoff (and the truncated Gaussian jumps
                // there), so integrate only where it is smooth
                let uc = u.min(c);
                let c1 = if u <= 0.0 {
                    quad(|v| k.w1(v), -c, u, 400)
                } else {
                    quad(|v| k.w1(v), -c, 0.0, 400) + quad(|v| k.w1(v), 0.0, uc, 400)
                };
                assert!(
                    (k.c1(u) - c1).abs() < 1e-12,
                    "{k:?} C1({u}): {} vs {c1}",
                    k.c1(u)
                );
                let c2 = if u <= 0.0 {
                    quad(|v| k.c1(v), -c, u, 400)
                } else {
                    quad(|v| k.c1(v), -c, 0.0, 400) + quad(|v| k.c1(v), 0.0, uc, 400) + (u - uc)
                };
                assert!(
                    (k.c2(u) - c2).abs() < 1e-12 * c.max(u.abs()),
                    "{k:?} C2({u}): {} vs {c2}",
                    k.c2(u)
                );
            }
        }
    }

    #[test]
    fn segment_average_matches_double_quadrature() {
        // The exact double integral against a brute-force one: average over
        // the bin of the average along the segment, 200 x 200 Gauss points.
        for k in kernels() {
            let c = k.cutoff;
            for &(a, b, lo, hi) in &[
                (0.0, 0.8 * c, -0.1 * c, 0.2 * c),
                (-0.3 * c, 0.3 * c, 0.5 * c, 0.9 * c),
                (1e-9, 0.0, -0.05, 0.05),
            ] {
                let exact = k.bin_average_segment(a, b, lo, hi);
                let brute = quad(
                    |y| quad(|s| k.w1(y - (a + s * (b - a))), 0.0, 1.0, 40),
                    lo,
                    hi,
                    40,
                ) / (hi - lo);
                // The brute force is the approximation here: across the
                // jumps of the box and truncated Gaussian at the cutoff its
                // error is of order (panel width / range) ~ 1e-5; across the
                // Lucy kernel's C2 kink at zero, far smaller.
                let tol = if k.kind == KernelKind::Lucy {
                    1e-7
                } else {
                    1e-4
                };
                assert!(
                    (exact - brute).abs() < tol * brute.abs().max(1.0 / c),
                    "{k:?} ({a},{b}) in [{lo},{hi}]: {exact} vs {brute}"
                );
            }
        }
    }

    #[test]
    fn standard_deviations_are_as_documented() {
        for (kind, sd) in [
            (KernelKind::Gauss, 0.986),
            (KernelKind::Lucy, 0.617),
            (KernelKind::Heaviside, 0.577),
        ] {
            let k = Kernel::new(kind, 1.0);
            let var = quad(|u| u * u * k.w1(u), -k.cutoff, 0.0, 400) * 2.0;
            assert!((var.sqrt() - sd).abs() < 1e-3, "{kind:?}: {}", var.sqrt());
        }
    }
}
