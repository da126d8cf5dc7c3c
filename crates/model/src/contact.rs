//! The contact law: the seam where a new interaction (friction, cohesion)
//! would plug in without touching the integrator or the neighbour search.

use glam::DVec3;

use serde::{Deserialize, Serialize};

/// A normal contact law between two spheres.
///
/// The narrow phase hands it the overlap and the normal relative velocity of
/// a touching pair and applies the returned force along the unit normal from
/// `j` to `i`. A frictional law would add a tangential method and per-contact
/// history; frictionless spheres need neither, so neither exists yet.
pub trait ContactModel: Sync + Send {
    /// Normal force magnitude on `i` along the normal from `j` to `i`
    /// (positive pushes the pair apart), force units, for an overlap
    /// `delta > 0` (length units) and a normal relative velocity `vn =
    /// (v_i - v_j) . n` (positive when the pair separates, so `d(delta)/dt =
    /// -vn`).
    fn normal_force(&self, delta: f64, vn: f64) -> f64;

    /// [`Self::normal_force`] in f32, for mixed precision
    /// (`numerics.precision = "mixed"`). A law that does not provide it is
    /// evaluated in f64 and rounded.
    fn normal_force_f32(&self, delta: f32, vn: f32) -> f32 {
        self.normal_force(delta.into(), vn.into()) as f32
    }

    /// The part of [`Self::normal_force`] that depends on `vn`, force units:
    /// its power `-dashpot_force * vn` is what the contact dissipates.
    fn dashpot_force(&self, delta: f64, vn: f64) -> f64 {
        self.normal_force(delta, vn) - self.normal_force(delta, 0.0)
    }

    /// Elastic energy stored at overlap `delta`, energy units.
    fn elastic_energy(&self, delta: f64) -> f64;
}

/// The linear spring-dashpot `f_n = k_n delta + gamma_n d(delta)/dt` of the
/// paper. The force is not clipped at zero: near the end of a contact the
/// dashpot may pull, which is what makes the textbook restitution and contact
/// time below exact for this law (and is what MercuryDPM and LAMMPS's default
/// granular hooke do).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LinearSpringDashpot {
    /// Normal stiffness `k_n`, mass/time^2.
    pub stiffness: f64,
    /// Normal damping `gamma_n`, mass/time.
    pub damping: f64,
}

impl LinearSpringDashpot {
    /// The damping that gives restitution `e` to a pair of two particles of
    /// mass `m_s` (reduced mass `m_s/2`):
    /// `gamma_n = sqrt(2 m_s k_n ln(e)^2 / (pi^2 + ln(e)^2))`.
    pub fn damping_for_restitution(stiffness: f64, e: f64, m_s: f64) -> f64 {
        let l2 = e.ln().powi(2);
        (2.0 * m_s * stiffness * l2 / (std::f64::consts::PI.powi(2) + l2)).sqrt()
    }

    /// Contact duration of a pair of reduced mass `m_red`:
    /// `pi / sqrt(k/m_red - (gamma/(2 m_red))^2)`; infinite when overdamped.
    pub fn contact_time(&self, m_red: f64) -> f64 {
        let w2 = self.stiffness / m_red - (self.damping / (2.0 * m_red)).powi(2);
        if w2 > 0.0 {
            std::f64::consts::PI / w2.sqrt()
        } else {
            f64::INFINITY
        }
    }

    /// Restitution coefficient of a pair of reduced mass `m_red`:
    /// `exp(-gamma t_c / (2 m_red))`; zero when overdamped.
    pub fn restitution(&self, m_red: f64) -> f64 {
        let tc = self.contact_time(m_red);
        if tc.is_finite() {
            (-self.damping * tc / (2.0 * m_red)).exp()
        } else {
            0.0
        }
    }
}

impl ContactModel for LinearSpringDashpot {
    #[inline(always)]
    fn normal_force(&self, delta: f64, vn: f64) -> f64 {
        self.stiffness * delta - self.damping * vn
    }

    #[inline(always)]
    fn normal_force_f32(&self, delta: f32, vn: f32) -> f32 {
        self.stiffness as f32 * delta - self.damping as f32 * vn
    }

    #[inline(always)]
    fn dashpot_force(&self, _: f64, vn: f64) -> f64 {
        -self.damping * vn
    }

    #[inline(always)]
    fn elastic_energy(&self, delta: f64) -> f64 {
        0.5 * self.stiffness * delta * delta
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn damping_gives_back_the_restitution() {
        // The two closed forms are inverses of each other for the pair they
        // were set for; 1e-12 is round-off.
        for e in [0.1, 0.5, 0.804, 0.99] {
            let m = 4848.0;
            let model = LinearSpringDashpot {
                stiffness: 1e5,
                damping: LinearSpringDashpot::damping_for_restitution(1e5, e, m),
            };
            assert!((model.restitution(m / 2.0) - e).abs() < 1e-12, "e = {e}");
        }
        let elastic = LinearSpringDashpot {
            stiffness: 1e5,
            damping: LinearSpringDashpot::damping_for_restitution(1e5, 1.0, 1.0),
        };
        assert_eq!(elastic.damping, 0.0);
        assert_eq!(elastic.restitution(1.0), 1.0);
    }

    #[test]
    fn heavier_pairs_rebound_more_elastically() {
        let model = LinearSpringDashpot {
            stiffness: 1e5,
            damping: 2159.0,
        };
        assert!(model.restitution(8000.0) > model.restitution(2424.0));
        assert!(model.contact_time(8000.0) > model.contact_time(2424.0));
    }

    #[test]
    fn overdamped_pairs_do_not_rebound() {
        let model = LinearSpringDashpot {
            stiffness: 1.0,
            damping: 10.0,
        };
        assert_eq!(model.restitution(1.0), 0.0);
        assert!(model.contact_time(1.0).is_infinite());
    }
}
/// One touching pair as the narrow phase sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairContact {
    /// Force on `i` by `j`, force units.
    pub force: DVec3,
    /// Branch vector from `j`'s image to `i`, length units.
    pub branch: DVec3,
    /// Overlap `r_i + r_j - |branch|`, length units.
    pub overlap: f64,
    /// Normal force magnitude (positive repulsive), force units.
    pub normal_force: f64,
    /// Normal relative velocity `(v_i - v_j) . n` the dashpot saw
    /// (positive when separating), velocity units.
    pub normal_velocity: f64,
}
/// What a force evaluation saw, summed over pairs (each pair once).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ForceSummary {
    /// Largest overlap, length units.
    pub max_overlap: f64,
    /// Contacts (touching pairs). Counted only when observing.
    pub contacts: u64,
    /// `sum f_ij (x) b_ij` over contacts, `[xx, yy, zz, xy, xz, yz]`, force
    /// length (divide by the volume for a stress). Only when observing, but
    /// for `xy`, which the energy account needs at every step.
    pub virial: [f64; 6],
    /// Elastic energy stored in the contacts. Only when observing.
    pub elastic_energy: f64,
    /// Power the dashpots dissipate, `-sum f_dashpot v_n` with the true
    /// normal relative velocity (the mean shear included where the dashpot
    /// does not see it), energy/time. Every step.
    pub dissipation: f64,
    /// Power the background drag dissipates, `sum zeta_i m_i |c_i|^2`,
    /// energy/time. Every step.
    pub drag_power: f64,
    /// `sum m_i c_ix c_iy` of the fluctuations the dashpot saw, the kinetic
    /// stress's `xy` times the volume, mass velocity^2. Every step, where
    /// the drive's [`crate::drive::Drive::kinetic_work`] is not zero.
    pub kinetic_xy: f64,
}
