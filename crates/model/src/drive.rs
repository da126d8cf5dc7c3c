//! Shear drives: how the imposed velocity profile enters the dynamics.
//!
//! Two drives implement [`Drive`]:
//!
//! - [`BoundaryDrive`] (the default): particles carry their full velocity and
//!   feel the shear only through the moving Lees-Edwards images. A particle
//!   crossing `y = ly` upwards loses `shear_rate * ly` of x velocity (it
//!   re-enters at the bottom, where the flow is slower by that much). Nothing
//!   forces the profile to stay linear, so bands and layers can form.
//! - [`AffineDrive`]: the stored velocity is the fluctuation `c` about the
//!   streaming profile, and every particle is advected by `shear_rate * (y -
//!   ly/2)` each step, as in MercuryDPM's simple-shear drivers (no SLLOD term
//!   acts on `c`). The dashpot sees either the true relative velocity (`c_i -
//!   c_j + shear_rate * b_y`, [`AffineDashpot::Full`], the default) or only
//!   the fluctuating part ([`AffineDashpot::Fluctuating`], MercuryDPM's
//!   choice): see docs/physics.md for why both are offered.
//!
//! Either drive may carry a background [`Drag`] on the fluctuating velocity
//! (the velocity relative to the imposed profile, whatever the drive), so
//! drive and drag can be varied separately.

use glam::DVec3;

use crate::boundary::LeesEdwardsBox;
use crate::drag::Drag;
use crate::params::{AffineDashpot, Params};

/// Evaluate `$body` with `$drive` bound to the drive (and drag) that the
/// parameters `$params` name: the one dispatch from
/// [`crate::params::DriveKind`] to a [`Drive`], each arm its own
/// monomorphised copy of `$body`.
#[macro_export]
macro_rules! with_drive {
    ($params:expr, |$drive:ident| $body:expr) => {
        match $params.shear.drive {
            $crate::params::DriveKind::Boundary => {
                let $drive = $crate::drive::BoundaryDrive::from_params($params);
                $body
            }
            $crate::params::DriveKind::Affine => {
                let $drive = $crate::drive::AffineDrive::from_params($params);
                $body
            }
        }
    };
}

/// How the imposed shear acts on the particles.
pub trait Drive: Sync + Send {
    /// Extra x velocity with which a particle at height `y` is moved besides
    /// its stored velocity.
    fn advection(&self, b: &LeesEdwardsBox, y: f64) -> f64;

    /// Change of the stored x velocity of a particle that crossed the top of
    /// the box `crossed` times (negative: the bottom).
    fn crossing_kick(&self, b: &LeesEdwardsBox, crossed: i32) -> f64;

    /// The velocity the dashpot uses for a particle with stored velocity `v`
    /// at height `y`.
    fn contact_velocity(&self, b: &LeesEdwardsBox, y: f64, v: DVec3) -> DVec3;

    /// The x velocity the dashpot adds to a partner seen through the image
    /// one box up (multiplied by the image's shift).
    fn dashpot_image_velocity(&self, b: &LeesEdwardsBox) -> f64;

    /// The velocity in the laboratory frame (what the files record).
    fn lab_velocity(&self, b: &LeesEdwardsBox, y: f64, v: DVec3) -> DVec3;

    /// The velocity fluctuation about the imposed profile.
    fn fluctuation(&self, b: &LeesEdwardsBox, y: f64, v: DVec3) -> DVec3 {
        self.lab_velocity(b, y, v) - DVec3::new(b.stream_velocity(y), 0.0, 0.0)
    }

    /// The background drag on the fluctuating velocity.
    fn drag(&self) -> Drag;

    /// How much of the kinetic stress the imposed shear works against: 1
    /// when the fluctuation about the profile feels `-shear_rate c_y e_x`
    /// from particles moving across the streamlines (the boundary drive,
    /// where particles carry their whole velocity), 0 when the stored
    /// fluctuation is advected without it (the affine drive, no SLLOD
    /// term). The energy account needs it: the shear puts in `shear_rate V
    /// (tau_contact + this * tau_kinetic)`.
    fn kinetic_work(&self) -> f64;

    /// The mean-shear part of the relative velocity the dashpot does not
    /// see, as a multiple of `shear_rate b_y e_x`: 1 for the affine drive's
    /// fluctuating dashpot, 0 otherwise. The energy account needs it to
    /// find the dashpot's true power.
    fn dashpot_misses_shear(&self) -> f64;

    /// The stored velocity that puts a particle at height `y` on the
    /// imposed profile.
    fn on_profile(&self, b: &LeesEdwardsBox, y: f64) -> DVec3;
}

/// Shear enters through the moving images only.
#[derive(Debug, Clone, Copy, Default)]
pub struct BoundaryDrive {
    /// Background drag on the velocity relative to the imposed profile.
    pub drag: Drag,
}

impl BoundaryDrive {
    /// The boundary drive a run's parameters describe.
    pub fn from_params(p: &Params) -> Self {
        Self { drag: p.drag() }
    }
}

impl Drive for BoundaryDrive {
    #[inline(always)]
    fn advection(&self, _: &LeesEdwardsBox, _: f64) -> f64 {
        0.0
    }

    #[inline(always)]
    fn crossing_kick(&self, b: &LeesEdwardsBox, crossed: i32) -> f64 {
        -b.image_velocity(crossed)
    }

    #[inline(always)]
    fn contact_velocity(&self, _: &LeesEdwardsBox, _: f64, v: DVec3) -> DVec3 {
        v
    }

    #[inline(always)]
    fn dashpot_image_velocity(&self, b: &LeesEdwardsBox) -> f64 {
        b.image_velocity(1)
    }

    #[inline(always)]
    fn lab_velocity(&self, _: &LeesEdwardsBox, _: f64, v: DVec3) -> DVec3 {
        v
    }

    fn drag(&self) -> Drag {
        self.drag
    }

    fn kinetic_work(&self) -> f64 {
        1.0
    }

    fn dashpot_misses_shear(&self) -> f64 {
        0.0
    }

    fn on_profile(&self, b: &LeesEdwardsBox, y: f64) -> DVec3 {
        DVec3::new(b.stream_velocity(y), 0.0, 0.0)
    }
}

/// Every particle is advected by the mean profile.
#[derive(Debug, Clone, Copy)]
pub struct AffineDrive {
    /// What the dashpot sees.
    pub dashpot: AffineDashpot,
    /// Background drag on the fluctuating (stored) velocity.
    pub drag: Drag,
}

impl AffineDrive {
    /// The affine drive a run's parameters describe.
    pub fn from_params(p: &Params) -> Self {
        Self {
            dashpot: p.shear.affine_dashpot,
            drag: p.drag(),
        }
    }
}

impl Drive for AffineDrive {
    #[inline(always)]
    fn advection(&self, b: &LeesEdwardsBox, y: f64) -> f64 {
        b.stream_velocity(y)
    }

    #[inline(always)]
    fn crossing_kick(&self, _: &LeesEdwardsBox, _: i32) -> f64 {
        0.0
    }

    #[inline(always)]
    fn contact_velocity(&self, b: &LeesEdwardsBox, y: f64, v: DVec3) -> DVec3 {
        match self.dashpot {
            AffineDashpot::Full => v + DVec3::new(b.stream_velocity(y), 0.0, 0.0),
            AffineDashpot::Fluctuating => v,
        }
    }

    #[inline(always)]
    fn dashpot_image_velocity(&self, b: &LeesEdwardsBox) -> f64 {
        match self.dashpot {
            AffineDashpot::Full => b.image_velocity(1),
            AffineDashpot::Fluctuating => 0.0,
        }
    }

    #[inline(always)]
    fn lab_velocity(&self, b: &LeesEdwardsBox, y: f64, v: DVec3) -> DVec3 {
        v + DVec3::new(b.stream_velocity(y), 0.0, 0.0)
    }

    fn drag(&self) -> Drag {
        self.drag
    }

    fn kinetic_work(&self) -> f64 {
        0.0
    }

    fn dashpot_misses_shear(&self) -> f64 {
        match self.dashpot {
            AffineDashpot::Full => 0.0,
            AffineDashpot::Fluctuating => 1.0,
        }
    }

    fn on_profile(&self, _: &LeesEdwardsBox, _: f64) -> DVec3 {
        DVec3::ZERO
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn b() -> LeesEdwardsBox {
        LeesEdwardsBox {
            lx: 10.0,
            ly: 10.0,
            lz: 10.0,
            offset: 1.0,
            shear_rate: 0.2,
        }
    }

    #[test]
    fn both_drives_agree_on_the_lab_frame() {
        let b = b();
        let y = 7.0;
        let bd = BoundaryDrive::default();
        let ad = AffineDrive {
            dashpot: AffineDashpot::Full,
            drag: Drag::None,
        };
        // a particle on the profile, in each drive's storage convention
        let vb = bd.on_profile(&b, y);
        let va = ad.on_profile(&b, y);
        assert_eq!(bd.lab_velocity(&b, y, vb), ad.lab_velocity(&b, y, va));
        assert_eq!(bd.fluctuation(&b, y, vb), DVec3::ZERO);
        assert_eq!(ad.fluctuation(&b, y, va), DVec3::ZERO);
        // and the full affine dashpot sees the same velocity as the boundary
        assert_eq!(
            ad.contact_velocity(&b, y, va),
            bd.contact_velocity(&b, y, vb)
        );
        assert_eq!(ad.dashpot_image_velocity(&b), bd.dashpot_image_velocity(&b));
    }

    #[test]
    fn crossing_the_top_slows_a_boundary_driven_particle() {
        let b = b();
        // crossing upward: re-enters at the bottom where the profile is
        // slower by shear_rate * ly = 2
        assert_eq!(BoundaryDrive::default().crossing_kick(&b, 1), -2.0);
        assert_eq!(BoundaryDrive::default().crossing_kick(&b, -1), 2.0);
        let ad = AffineDrive {
            dashpot: AffineDashpot::Fluctuating,
            drag: Drag::None,
        };
        assert_eq!(ad.crossing_kick(&b, 1), 0.0);
        assert_eq!(ad.dashpot_image_velocity(&b), 0.0);
    }
}
