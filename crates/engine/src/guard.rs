//! The stability guard: the three ways a packing leaves the range where
//! the method is valid, judged one way for `cg run`, `cg bench`, the
//! time-step study and the preparation (which words its own remedy).
//!
//! - **Non-finite numbers**: a NaN or infinite overlap, temperature or
//!   pressure. The time
//!   step was too large for the contact (or the input was broken).
//! - **An overlap past `numerics.max_overlap`** (a fraction of the smallest
//!   radius): the soft-sphere regime is left, because the shear is too fast
//!   for the stiffness or the time step resolves the contact too coarsely.
//! - **A granular temperature without bound**: a hundred times the energy
//!   scale of the box (the image speed squared, plus the elastic energy per
//!   unit mass of the largest allowed overlap). Energy that grows past it is
//!   made by the integrator, not by the shear.

use cg_model::observe::SeriesRow;
use cg_model::params::{Derived, Params, Valid};

/// The limits of one run, computed once from its parameters and box.
#[derive(Debug, Clone, Copy)]
pub struct Guard {
    /// Largest overlap allowed, length units.
    overlap_limit: f64,
    /// Largest granular temperature allowed, velocity^2 units.
    temperature_limit: f64,
    /// The elastic energy per unit mass of the largest allowed overlap,
    /// velocity^2 units: the part of the temperature limit the flow does
    /// not set.
    elastic: f64,
    /// Smallest radius, length units (to quote an overlap as a fraction).
    r_min: f64,
    /// `numerics.max_overlap`: the limit as a fraction of `r_min`.
    max_overlap_fraction: f64,
    /// `numerics.steps_per_contact`, for the messages.
    steps_per_contact: f64,
    /// The shear rate, 1/time units, for the messages.
    rate: f64,
    /// `contact.stiffness`, mass/time^2, for the messages.
    stiffness: f64,
}

impl Guard {
    /// The guard for the run of `params` in a box of height `ly` (length
    /// units).
    pub fn new(params: &Valid, ly: f64) -> Self {
        Self::with(params, params.derived(), ly)
    }

    /// The guard for parameters that need not pass [`Params::validate`]:
    /// for the time-step study, which shears below the stable time step on
    /// purpose to find where the method breaks.
    pub fn unvalidated(params: &Params, ly: f64) -> Self {
        Self::with(params, &params.derived(), ly)
    }

    fn with(params: &Params, d: &Derived, ly: f64) -> Self {
        let overlap_limit = params.numerics.max_overlap * d.r_min;
        let mut g = Self {
            overlap_limit,
            temperature_limit: 0.0,
            elastic: params.contact.stiffness * overlap_limit * overlap_limit / d.min_mass,
            r_min: d.r_min,
            max_overlap_fraction: params.numerics.max_overlap,
            steps_per_contact: params.numerics.steps_per_contact,
            rate: 0.0,
            stiffness: params.contact.stiffness,
        };
        g.follow(params.shear.rate, ly);
        g
    }

    /// Set the temperature limit for a flow at shear rate `rate` (1/time)
    /// in a box of height `ly` (length units): for the servos, which move
    /// them during a run.
    pub fn follow(&mut self, rate: f64, ly: f64) {
        let wall_speed = rate * ly;
        self.rate = rate;
        self.temperature_limit = 100.0 * (wall_speed * wall_speed + self.elastic);
    }

    /// Judge a step by its largest overlap (length units) and, on steps that
    /// measure one, its series row: which limit it broke, if any.
    pub fn breach(&self, max_overlap: f64, row: Option<&SeriesRow>) -> Option<Breach> {
        if !max_overlap.is_finite()
            || row.is_some_and(|r| !(r.temperature.is_finite() && r.pressure().is_finite()))
        {
            Some(Breach::NonFinite)
        } else if max_overlap > self.overlap_limit {
            Some(Breach::Overlap(max_overlap))
        } else {
            row.filter(|r| r.temperature > self.temperature_limit)
                .map(|r| Breach::Temperature(r.temperature))
        }
    }

    /// [`Self::breach`] for a sheared packing, as an error that says what
    /// happened and which parameter to change.
    pub fn check(&self, max_overlap: f64, row: Option<&SeriesRow>) -> Result<(), String> {
        match self.breach(max_overlap, row) {
            None => Ok(()),
            Some(Breach::NonFinite) => Err(format!(
                "non-finite forces or velocities: the time step is too large to be stable; raise \
                 numerics.steps_per_contact (now {})",
                self.steps_per_contact
            )),
            Some(Breach::Overlap(overlap)) => Err(format!(
                "an overlap reached {overlap:.4}, {:.0} % of the smallest radius, beyond numerics.max_overlap = {}: \
                 shear rate {} is too fast for stiffness {} (soft-sphere regime left), or dt = t_c/{} resolves the \
                 contact too coarsely. Lower shear.rate, raise contact.stiffness or numerics.steps_per_contact, or \
                 raise numerics.max_overlap to accept such overlaps",
                100.0 * overlap / self.r_min,
                self.max_overlap_fraction,
                self.rate,
                self.stiffness,
                self.steps_per_contact
            )),
            Some(Breach::Temperature(t)) => Err(format!(
                "granular temperature {t:.3e} blew past {:.3e} (energy is not bounded): the time step is too large to be \
                 stable; raise numerics.steps_per_contact (now {})",
                self.temperature_limit, self.steps_per_contact
            )),
        }
    }
}

/// Which limit of the [`Guard`] a step broke.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Breach {
    /// A NaN or infinite overlap, temperature or pressure.
    NonFinite,
    /// The largest overlap, length units, past `numerics.max_overlap`.
    Overlap(f64),
    /// The granular temperature, velocity^2, past the energy bound.
    Temperature(f64),
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A series row at rest but for its temperature.
    fn row(temperature: f64) -> SeriesRow {
        SeriesRow {
            step: 0,
            time: 0.0,
            strain: 0.0,
            kinetic: [0.0; 6],
            contact: [0.0; 6],
            temperature,
            coordination: 0.0,
            kinetic_energy: 0.0,
            elastic_energy: 0.0,
            max_overlap: 0.0,
            phi: 0.5,
            box_y: 20.0,
            shear_rate: 0.1,
            energy: Default::default(),
        }
    }

    #[test]
    fn each_breach_names_the_parameter_to_change() {
        let p = Params::default();
        let g = Guard::unvalidated(&p, 20.0);
        let limit = p.numerics.max_overlap * p.derived().r_min;
        assert!(g.check(0.0, None).is_ok());
        assert!(g.check(0.999 * limit, Some(&row(1.0))).is_ok());
        for (overlap, r, needle) in [
            (f64::NAN, None, "non-finite"),
            (f64::INFINITY, None, "non-finite"),
            (0.0, Some(row(f64::NAN)), "non-finite"),
            (1.001 * limit, None, "numerics.max_overlap"),
            (0.0, Some(row(1e300)), "granular temperature"),
        ] {
            let e = g.check(overlap, r.as_ref()).unwrap_err();
            assert!(e.contains(needle), "{overlap}: {e}");
            assert!(e.contains("numerics."), "{e}");
        }
    }

    #[test]
    fn a_breach_is_named_by_the_first_limit_broken() {
        let p = Params::default();
        let g = Guard::unvalidated(&p, 20.0);
        let limit = p.numerics.max_overlap * p.derived().r_min;
        assert_eq!(g.breach(0.5 * limit, None), None);
        assert_eq!(
            g.breach(2.0 * limit, None),
            Some(Breach::Overlap(2.0 * limit))
        );
        // non-finite numbers come first: they make every other test moot
        assert_eq!(
            g.breach(2.0 * limit, Some(&row(f64::NAN))),
            Some(Breach::NonFinite)
        );
        assert_eq!(
            g.breach(0.0, Some(&row(1e300))),
            Some(Breach::Temperature(1e300))
        );
    }

    #[test]
    fn the_temperature_limit_grows_with_the_image_speed() {
        // twice the box height at the same rate: four times the wall speed
        // squared, so a temperature between the two limits is refused in
        // the small box only
        let mut p = Params::default();
        p.shear.rate = 10.0;
        let (small, large) = (Guard::unvalidated(&p, 10.0), Guard::unvalidated(&p, 20.0));
        let t = 0.5 * (small.temperature_limit + large.temperature_limit);
        assert!(small.check(0.0, Some(&row(t))).is_err());
        assert!(large.check(0.0, Some(&row(t))).is_ok());
    }
}
