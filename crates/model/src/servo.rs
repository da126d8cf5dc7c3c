//! The servos: how the box height follows an imposed pressure
//! ([`PressureServo`]) and the shear rate an imposed shear stress
//! ([`RateServo`]).
//!
//! Under `shear.control = "pressure"` the box height `L_y` moves at the
//! rate
//!
//! `d ln L_y / dt = clamp((p - P) / P, -1, 1) / t_s`,  `t_s = servo_strain / rate`,
//!
//! with `p = tr(sigma)/3` the instantaneous pressure (kinetic plus contact)
//! of the last force evaluation and `P` the target; every y coordinate is
//! stretched with the box, so the Lees-Edwards images stay exact. The law
//! is first order in `ln L_y`: where the pressure follows the volume at
//! once it relaxes without overshoot, at the rate `G / t_s` for a packing
//! whose pressure changes by `G` times the relative volume change, and it
//! has no memory that could wind up and drift. docs/physics.md, "Imposed
//! pressure", gives the argument and the measured settling.
//!
//! Under a shear-stress target `T` the shear rate moves the same way, per
//! unit of strain:
//!
//! `d ln rate / d strain = clamp((T - tau) / T, -1, 1) / servo_strain`,
//!
//! so on a flow curve of local slope `n = d ln tau / d ln rate` the rate
//! settles in `servo_strain / n` strain units; where `n < 0` (an S-shaped
//! curve) no rate is stable and the rate runs to another branch, which is
//! how a discontinuous thickening shows at imposed stress.

use crate::params::{Control, Params};

/// The law of [`crate::servo`] for one run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PressureServo {
    /// Target pressure `P`, stress units.
    pub target: f64,
    /// Servo time `t_s`, time units.
    pub time: f64,
}

impl PressureServo {
    /// The servo the parameters ask for; `None` at fixed volume.
    pub fn of(params: &Params) -> Option<Self> {
        let sh = &params.shear;
        (sh.control == Control::Pressure).then(|| Self {
            target: sh.pressure,
            time: sh.servo_strain / sh.rate,
        })
    }

    /// The box's rate of extension `d ln L_y / dt`, 1/time, at pressure `p`
    /// (stress units): positive (the box grows) when `p` exceeds the
    /// target. A non-finite pressure holds the box still (the run's guard
    /// stops such a run).
    pub fn rate(&self, p: f64) -> f64 {
        let e = (p - self.target) / self.target;
        if e.is_finite() {
            e.clamp(-1.0, 1.0) / self.time
        } else {
            0.0
        }
    }

    /// The factor a box height is stretched by over a step of `dt` at the
    /// rate `rate` (1/time).
    pub fn stretch(rate: f64, dt: f64) -> f64 {
        (rate * dt).exp()
    }
}

/// The law of [`crate::servo`] for the shear rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateServo {
    /// Target shear stress `T`, stress units.
    pub target: f64,
    /// Strain over which the rate moves by a factor `e` at full error.
    pub strain: f64,
}

impl RateServo {
    /// The servo the parameters ask for; `None` at an imposed rate.
    pub fn of(params: &Params) -> Option<Self> {
        let sh = &params.shear;
        (sh.shear_stress > 0.0).then_some(Self {
            target: sh.shear_stress,
            strain: sh.servo_strain,
        })
    }

    /// The rate after a step of `dt` at rate `rate` (1/time) with shear
    /// stress `tau` (stress units): faster below the target. A
    /// non-finite stress keeps the rate (the run's guard stops such a
    /// run).
    pub fn next_rate(&self, rate: f64, tau: f64, dt: f64) -> f64 {
        let e = (self.target - tau) / self.target;
        if e.is_finite() {
            rate * (rate * dt * e.clamp(-1.0, 1.0) / self.strain).exp()
        } else {
            rate
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rate_rises_below_the_target_stress_and_falls_above_it() {
        let mut p = Params::default();
        p.shear.shear_stress = 2.0;
        p.shear.servo_strain = 4.0;
        let s = RateServo::of(&p).unwrap();
        assert_eq!(s.next_rate(0.1, 2.0, 0.5), 0.1);
        // half the target: e = 0.5, a strain of 0.05 at 0.1 for 0.5
        let up = s.next_rate(0.1, 1.0, 0.5);
        assert!(
            (up / 0.1 - (0.05 * 0.5 / 4.0f64).exp()).abs() < 1e-15,
            "{up}"
        );
        assert!(s.next_rate(0.1, 3.0, 0.5) < 0.1);
        // clamped: a stress far above the target slows at most at full error
        let down = s.next_rate(0.1, 1e9, 0.5);
        assert!((down / 0.1 - (-0.05 / 4.0f64).exp()).abs() < 1e-15);
        assert_eq!(s.next_rate(0.1, f64::NAN, 0.5), 0.1);
        assert_eq!(RateServo::of(&Params::default()), None);
    }

    #[test]
    fn the_box_grows_above_the_target_and_shrinks_below_it() {
        let mut p = Params::default();
        p.shear.control = Control::Pressure;
        p.shear.pressure = 4.0;
        p.shear.rate = 0.01;
        p.shear.servo_strain = 2.0;
        let s = PressureServo::of(&p).unwrap();
        assert_eq!(s.time, 200.0);
        assert_eq!(s.rate(4.0), 0.0);
        // 10 % over: 0.1 / 200
        assert!((s.rate(4.4) - 0.1 / 200.0).abs() < 1e-18);
        assert!((s.rate(3.6) + 0.1 / 200.0).abs() < 1e-18);
        // clamped both ways: an empty box shrinks, an overfull one grows,
        // at one servo rate at most
        assert_eq!(s.rate(0.0), -1.0 / 200.0);
        assert_eq!(s.rate(1e9), 1.0 / 200.0);
        assert_eq!(s.rate(f64::NAN), 0.0);
        assert_eq!(PressureServo::of(&Params::default()), None);
    }
}
