//! The contact fabric: `R = <n n>` over a set of contacts (`n` the unit
//! branch vector, so `tr R = 1`), its deviatoric anisotropy and the
//! direction along which contacts gather. A snapshot's or a window's
//! fabric is `cg_structure::fabric`'s; a coarse-grained bin's is
//! [`crate::Profile::fabric`].
//!
//! The anisotropy is the norm of the deviator, `|R'| = sqrt(R' : R')`
//! (0 for an isotropic network; for M contacts drawn isotropically its
//! mean square is `2 / (3 M)`), with `J2 = R' : R' / 2`; the angle is that
//! of `R`'s major principal direction in the flow-gradient plane, in the
//! convention of [`crate::tensor`] (45 degrees along the compressive axis
//! of simple shear).

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::tensor::Sym3;

/// The fabric of one set of contacts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Fabric {
    /// Contacts it is made of.
    pub contacts: usize,
    /// `R = <n n>`, dimensionless, trace 1.
    pub tensor: Sym3,
    /// `|R'|`, dimensionless.
    pub anisotropy: f64,
    /// `J2 = R' : R' / 2`, dimensionless.
    pub j2: f64,
    /// The major principal direction's angle in the flow-gradient plane,
    /// degrees ([`crate::tensor`]'s convention).
    pub angle: f64,
}

impl Fabric {
    /// The fabric of the contacts with branch vectors `branches` (any
    /// lengths; zero-length ones are left out). None without contacts.
    pub fn of_branches(branches: &[DVec3]) -> Option<Self> {
        let normals: Vec<DVec3> = branches.iter().filter_map(|b| b.try_normalize()).collect();
        let outer: Vec<Sym3> = normals.iter().map(|n| Sym3::outer(*n)).collect();
        let tensor = Sym3::mean(&outer)?;
        Self::of_tensor(tensor, normals.len())
    }

    /// The measures of a fabric tensor `tensor` made of `contacts`.
    pub fn of_tensor(tensor: Sym3, contacts: usize) -> Option<Self> {
        let principal = tensor.principal()?;
        Some(Self {
            contacts,
            tensor,
            anisotropy: tensor.deviator().norm(),
            j2: tensor.j2(),
            angle: principal.flow_angle(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cg_model::rng::Rng;

    /// A unit vector drawn uniformly on the sphere.
    fn isotropic(rng: &mut Rng) -> DVec3 {
        loop {
            let v = rng.point(DVec3::splat(-1.0), DVec3::splat(1.0));
            let l = v.length();
            if l > 1e-3 && l <= 1.0 {
                return v / l;
            }
        }
    }

    #[test]
    fn contacts_along_the_axes() {
        // one contact along each axis: R = I/3, no anisotropy; all along x:
        // R = e_x e_x, |R'| = sqrt((2/3)^2 + 2 (1/3)^2) = sqrt(2/3), angle 0
        let f = Fabric::of_branches(&[DVec3::X * 2.0, DVec3::Y, -DVec3::Z]).unwrap();
        assert!(f.anisotropy < 1e-15 && (f.tensor.trace() - 1.0).abs() < 1e-15);
        let f = Fabric::of_branches(&[DVec3::X, -DVec3::X * 3.0]).unwrap();
        assert!((f.anisotropy - (2.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert!((f.j2 - 1.0 / 3.0).abs() < 1e-12);
        assert!(f.angle.abs() < 1e-9, "{}", f.angle);
        assert!(Fabric::of_branches(&[]).is_none());
        assert!(Fabric::of_branches(&[DVec3::ZERO]).is_none());
    }

    #[test]
    fn an_isotropic_set_has_anisotropy_of_one_over_root_m() {
        // E|R'|^2 = 2/(3M) for M isotropic normals (each element's variance
        // summed: 3 x 4/45 + 6 x 1/15, over M). Over 400 sets the mean of
        // M |R'|^2 has a relative standard error near 0.04 for these sizes,
        // so 0.15 is well over three of them and still tells 2/3 from 1 or
        // 1/2.
        let mut rng = Rng::new(11);
        for m in [1usize, 2, 3, 255, 256, 257] {
            let sets = 400;
            let mean = (0..sets)
                .map(|_| {
                    let b: Vec<DVec3> = (0..m).map(|_| isotropic(&mut rng)).collect();
                    let a = Fabric::of_branches(&b).unwrap().anisotropy;
                    m as f64 * a * a
                })
                .sum::<f64>()
                / sets as f64;
            // the law is exact at every M (a sum of variances of independent
            // terms): one normal's |R'|^2 is 2/3 whatever its direction
            assert!(
                (mean / (2.0 / 3.0) - 1.0).abs() < 0.15,
                "M = {m}: M |R'|^2 = {mean}"
            );
        }
    }

    #[test]
    fn a_rotated_set_gives_back_its_angle() {
        // contacts gathered along the direction at -theta from +x (towards
        // -y is positive in the convention) with some spread in the plane
        // and out of it: the major direction comes back to 0.5 degrees
        // (the spread is symmetric about it, so only sampling moves it).
        let mut rng = Rng::new(5);
        for deg in [-80.0f64, -45.0, -10.0, 0.0, 30.0, 45.0, 60.0, 89.0] {
            let t = (-deg).to_radians();
            let b: Vec<DVec3> = (0..4000)
                .map(|_| {
                    let d = rng.range(-0.4, 0.4) + t;
                    let sign = if rng.range(0.0, 1.0) < 0.5 { 1.0 } else { -1.0 };
                    sign * DVec3::new(d.cos(), d.sin(), rng.range(-0.3, 0.3))
                })
                .collect();
            let a = Fabric::of_branches(&b).unwrap().angle;
            let diff = (a - deg).abs();
            assert!(diff < 0.5 || (diff - 180.0).abs() < 0.5, "{deg}: {a}");
        }
    }
}
