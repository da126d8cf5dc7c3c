//! Symmetric 3x3 tensors (the stress, the contact fabric): deviator,
//! contraction, principal values and directions (faer's self-adjoint
//! eigendecomposition), and the angle of the major principal direction in
//! the flow-gradient plane.
//!
//! The angle convention, written once (docs/structure.md): measured in the
//! x-y plane from the flow direction +x towards -y, in degrees, folded into
//! (-90, 90]. Under simple shear at a positive rate (`v_x` growing with y)
//! the compressive axis of the strain rate lies along (1, -1, 0), so a
//! Newtonian fluid's major compressive stress, and an affinely deformed
//! contact network's major fabric direction, sit at +45.

use glam::DVec3;
use serde::{Deserialize, Serialize};

/// A symmetric 3x3 tensor, components `[xx, yy, zz, xy, xz, yz]` in the
/// units of what it holds.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Sym3(pub [f64; 6]);

/// Principal values, largest first, and their unit directions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Principal {
    /// The eigenvalues, largest first.
    pub values: [f64; 3],
    /// The unit eigenvector of each value (sign arbitrary).
    pub directions: [DVec3; 3],
}

impl Sym3 {
    /// The outer product `a a` of a vector with itself.
    pub fn outer(a: DVec3) -> Self {
        Self(cg_model::observe::outer(a, a))
    }

    /// The component-wise mean of `tensors` (None for none).
    pub fn mean<'a>(tensors: impl IntoIterator<Item = &'a Sym3>) -> Option<Self> {
        let mut sum = [0.0; 6];
        let mut n = 0usize;
        for t in tensors {
            for k in 0..6 {
                sum[k] += t.0[k];
            }
            n += 1;
        }
        (n > 0).then(|| Self(sum.map(|s| s / n as f64)))
    }

    /// The trace `xx + yy + zz`.
    pub fn trace(&self) -> f64 {
        self.0[0] + self.0[1] + self.0[2]
    }

    /// The deviator `A - tr(A) I / 3`.
    pub fn deviator(&self) -> Self {
        let m = self.trace() / 3.0;
        let a = self.0;
        Self([a[0] - m, a[1] - m, a[2] - m, a[3], a[4], a[5]])
    }

    /// The double contraction `A : B = sum_ij A_ij B_ij`.
    pub fn contract(&self, other: &Self) -> f64 {
        let (a, b) = (self.0, other.0);
        a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + 2.0 * (a[3] * b[3] + a[4] * b[4] + a[5] * b[5])
    }

    /// The Frobenius norm `sqrt(A : A)`.
    pub fn norm(&self) -> f64 {
        self.contract(self).sqrt()
    }

    /// The second invariant of the deviator, `J2 = A' : A' / 2`.
    pub fn j2(&self) -> f64 {
        let d = self.deviator();
        0.5 * d.contract(&d)
    }

    /// The cosine of the angle between the two deviators, `A' : B' / (|A'|
    /// |B'|)`: 1 when they are coaxial and proportional (NaN when either
    /// is isotropic).
    pub fn alignment(&self, other: &Self) -> f64 {
        let (a, b) = (self.deviator(), other.deviator());
        a.contract(&b) / (a.norm() * b.norm())
    }

    /// Principal values and directions, by faer's self-adjoint
    /// eigendecomposition. None when a component is not finite.
    pub fn principal(&self) -> Option<Principal> {
        if !self.0.iter().all(|v| v.is_finite()) {
            return None;
        }
        let a = self.0;
        let m = [[a[0], a[3], a[4]], [a[3], a[1], a[5]], [a[4], a[5], a[2]]];
        let mat = faer::Mat::<f64>::from_fn(3, 3, |i, j| m[i][j]);
        let eig = mat.self_adjoint_eigen(faer::Side::Lower).ok()?;
        let (s, u) = (eig.S().column_vector(), eig.U());
        // faer gives them smallest first
        let pick = |k: usize| {
            (
                s[2 - k],
                DVec3::new(u[(0, 2 - k)], u[(1, 2 - k)], u[(2, 2 - k)]),
            )
        };
        let [(v0, d0), (v1, d1), (v2, d2)] = [pick(0), pick(1), pick(2)];
        Some(Principal {
            values: [v0, v1, v2],
            directions: [d0, d1, d2],
        })
    }
}

impl Principal {
    /// The angle of the major (largest-value) direction in the x-y plane,
    /// degrees from +x towards -y, folded into (-90, 90] (the module's
    /// convention). NaN when that direction is along z.
    pub fn flow_angle(&self) -> f64 {
        let d = self.directions[0];
        if d.x.hypot(d.y) < 1e-12 {
            return f64::NAN;
        }
        let mut deg = (-d.y).atan2(d.x).to_degrees();
        if deg <= -90.0 {
            deg += 180.0;
        } else if deg > 90.0 {
            deg -= 180.0;
        }
        deg
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cg_model::rng::Rng;

    /// The tensor `R diag(l) R^T` with `R` the rotation by `theta`
    /// (radians) about z, from +x towards +y.
    fn rotated(l: [f64; 3], theta: f64) -> Sym3 {
        let (c, s) = (theta.cos(), theta.sin());
        let e1 = DVec3::new(c, s, 0.0);
        let e2 = DVec3::new(-s, c, 0.0);
        let mut t = [0.0; 6];
        for (w, e) in [(l[0], e1), (l[1], e2), (l[2], DVec3::Z)] {
            for (k, v) in Sym3::outer(e).0.iter().enumerate() {
                t[k] += w * v;
            }
        }
        Sym3(t)
    }

    #[test]
    fn principal_values_and_the_angle_of_a_rotated_tensor() {
        // A known spectrum turned by theta about z comes back, with the
        // major direction at -theta in the (+x towards -y) convention, for
        // angles on both sides of the fold. 1e-12: round-off of a 3x3
        // eigensolver on O(1) values.
        let mut rng = Rng::new(3);
        for _ in 0..200 {
            let theta = rng.range(-3.0, 3.0);
            let l = [
                rng.range(2.0, 3.0),
                rng.range(0.5, 1.5),
                rng.range(-1.0, 0.4),
            ];
            let p = rotated(l, theta).principal().unwrap();
            for k in 0..3 {
                assert!(
                    (p.values[k] - l[k]).abs() < 1e-12,
                    "{:?} vs {l:?}",
                    p.values
                );
                assert!((p.directions[k].length() - 1.0).abs() < 1e-12);
            }
            let mut want = (-theta).to_degrees();
            while want <= -90.0 {
                want += 180.0;
            }
            while want > 90.0 {
                want -= 180.0;
            }
            let got = p.flow_angle();
            let diff = (got - want).abs();
            assert!(
                diff < 1e-9 || (diff - 180.0).abs() < 1e-9,
                "{got} vs {want}"
            );
        }
    }

    #[test]
    fn simple_shear_stress_sits_at_45_degrees() {
        // A Newtonian fluid sheared at a positive rate: compression-positive
        // stress p I - eta gdot (e_x e_y + e_y e_x), so sxy = -tau < 0 and the
        // major compressive axis is along (1, -1): +45.
        let s = Sym3([1.0, 1.0, 1.0, -0.3, 0.0, 0.0]);
        let p = s.principal().unwrap();
        assert!((p.flow_angle() - 45.0).abs() < 1e-9, "{}", p.flow_angle());
        assert!((p.values[0] - 1.3).abs() < 1e-12 && (p.values[2] - 0.7).abs() < 1e-12);
        // the invariants by hand: deviator has only xy = yx = -0.3
        assert!((s.deviator().norm() - (2.0f64 * 0.09).sqrt()).abs() < 1e-15);
        assert!((s.j2() - 0.09).abs() < 1e-15);
        assert!((s.alignment(&Sym3([2.0, 2.0, 2.0, -0.6, 0.0, 0.0])) - 1.0).abs() < 1e-15);
        assert!(
            Sym3([1.0, f64::NAN, 1.0, 0.0, 0.0, 0.0])
                .principal()
                .is_none()
        );
    }
}
