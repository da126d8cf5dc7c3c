//! A head-on collision of two particles, simulated with the real stepper,
//! against the contact law's analytic contact time and restitution. This is
//! `cg contact` and the first physics test of the integrator.

use glam::DVec3;
use serde::Serialize;

use crate::error::EngineError;
use crate::integrate::Stepper;
use cg_model::ModelError;
use cg_model::boundary::LeesEdwardsBox;
use cg_model::drive::BoundaryDrive;
use cg_model::params::Params;
use cg_model::state::{Particles, State};

/// Analytic and measured properties of one binary collision.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Collision {
    /// Normal stiffness, mass/time^2.
    pub k_n: f64,
    /// Normal damping, mass/time.
    pub gamma_n: f64,
    /// Radii of the two particles, length units.
    pub r1: f64,
    /// Second radius.
    pub r2: f64,
    /// Reduced mass, mass units.
    pub reduced_mass: f64,
    /// Approach speed, length/time.
    pub speed: f64,
    /// Time step used, time units.
    pub dt: f64,
    /// Analytic contact duration, time units.
    pub t_c: f64,
    /// Analytic restitution coefficient.
    pub e_n: f64,
    /// Contact duration measured in the simulation (overlap sign changes,
    /// interpolated linearly between steps).
    pub t_c_measured: f64,
    /// Restitution measured: separation speed over approach speed.
    pub e_n_measured: f64,
    /// Largest overlap reached, length units.
    pub max_overlap: f64,
}

/// Collide particles of radii `r1` and `r2` head-on at relative speed
/// `speed`, with the contact law and time step of `params`.
pub fn collide(params: &Params, r1: f64, r2: f64, speed: f64) -> Result<Collision, EngineError> {
    for (key, v) in [("r1", r1), ("r2", r2), ("speed", speed)] {
        if !(v > 0.0 && v.is_finite()) {
            return Err(ModelError::InvalidParam {
                key: key.into(),
                value: v.to_string(),
                reason: "must be a finite number > 0".into(),
            }
            .into());
        }
    }
    let model = params.contact_model();
    let dt = params.derived().dt;
    let reach = r1 + r2;
    let side = 12.0 * reach.max(1.0);
    // start just apart, two steps before touching
    let gap = 2.0 * speed * dt;
    let c = 0.5 * side;
    let pos = vec![
        DVec3::new(c - 0.5 * (reach + gap), c, c),
        DVec3::new(c + 0.5 * (reach + gap), c, c),
    ];
    let mut particles = Particles::new(vec![r1, r2], params.system.density, pos);
    let (m1, m2) = (particles.mass[0], particles.mass[1]);
    let m_red = m1 * m2 / (m1 + m2);
    // zero total momentum
    particles.vel[0] = DVec3::new(speed * m2 / (m1 + m2), 0.0, 0.0);
    particles.vel[1] = DVec3::new(-speed * m1 / (m1 + m2), 0.0, 0.0);
    let mut state = State {
        particles,
        sim_box: LeesEdwardsBox::cubic(side),
        step: 0,
        dt,
        crossing_momentum: 0.0,
        clock: Default::default(),
    };
    let drive = BoundaryDrive::default();
    let mut stepper = Stepper::for_numerics(&mut state, &params.numerics);
    stepper.start_forces(&mut state, &model, &drive);
    let overlap = |s: &State| {
        let p = &s.particles;
        reach - s.sim_box.minimum_image(p.pos[0] - p.pos[1]).d.length()
    };
    let rel_speed = |s: &State| {
        // slot order may have changed with sorting: use ids
        let p = &s.particles;
        let (a, b) = if p.id[0] == 0 { (0, 1) } else { (1, 0) };
        (p.vel[b] - p.vel[a]).x
    };
    let (mut start, mut end, mut max_overlap) = (None, None, 0.0f64);
    let mut prev = overlap(&state);
    let limit = (100.0 * model.contact_time(m_red) / dt) as u64 + 100;
    for _ in 0..limit {
        stepper.step(&mut state, &model, &drive, false);
        let now = overlap(&state);
        max_overlap = max_overlap.max(now);
        let t = state.time();
        // the overlap is linear in time between steps to within O(dt^2)
        let crossing = t - dt * now / (now - prev);
        if prev <= 0.0 && now > 0.0 && start.is_none() {
            start = Some(crossing);
        }
        if prev > 0.0 && now <= 0.0 && start.is_some() {
            end = Some(crossing);
            break;
        }
        prev = now;
    }
    let (Some(start), Some(end)) = (start, end) else {
        return Err(EngineError::Unstable {
            step: state.step,
            strain: 0.0,
            reason: "the particles did not separate (overdamped contact?)".into(),
        });
    };
    // after separation the velocities are constant: (v2 - v1) / speed
    let e_measured = rel_speed(&state) / speed;
    Ok(Collision {
        k_n: model.stiffness,
        gamma_n: model.damping,
        r1,
        r2,
        reduced_mass: m_red,
        speed,
        dt,
        t_c: model.contact_time(m_red),
        e_n: model.restitution(m_red),
        t_c_measured: end - start,
        e_n_measured: e_measured,
        max_overlap,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with_steps(spc: f64) -> Params {
        let mut p = Params::default();
        p.numerics.steps_per_contact = spc;
        p
    }

    #[test]
    fn smallest_pair_matches_the_paper_and_converges() {
        let r = Params::default().derived().r_min;
        let mut single = Vec::new();
        for spc in [25.0, 50.0, 100.0] {
            let p = with_steps(spc);
            let c = collide(&p, r, r, 0.1).unwrap();
            // The smallest pair is the one gamma_n was set for.
            assert!((c.e_n - 0.804).abs() < 1e-12);
            // The linear spring-dashpot force jumps to -gamma vn at first and
            // last touch, so a step straddling either end misplaces an
            // impulse of up to gamma |vn| dt: a restitution error bounded by
            // gamma dt / m_red = 2 |ln e| / steps_per_contact, whose sign
            // depends on where the ends fall within a step.
            let bound = 2.0 * c.e_n.ln().abs() / spc;
            assert!((c.e_n_measured - c.e_n).abs() < bound, "spc {spc}: {c:?}");
            single.push((
                (c.e_n_measured - c.e_n).abs(),
                (c.t_c_measured - c.t_c).abs() / c.t_c,
            ));
        }
        // the contact time comes from interpolated sign changes of a smooth
        // overlap: second order, so halving dt cuts the error about 4x (3
        // leaves room for the interpolation's own error)
        for w in single.windows(2) {
            assert!(w[0].1 / w[1].1 > 3.0, "t_c errors {single:?}");
        }
        assert!(single[1].1 < 1e-3, "t_c errors {single:?}");
    }

    #[test]
    fn unequal_pairs_follow_their_reduced_mass() {
        let p = with_steps(50.0);
        let d = p.derived();
        let c = collide(&p, d.r_min, d.r_max, 0.3).unwrap();
        // heavier reduced mass: longer and more elastic than the smallest pair
        assert!(c.t_c > d.contact_time && c.e_n > 0.804);
        // the restitution bound of the test above, for this pair's mass
        let bound = c.gamma_n * c.dt / c.reduced_mass;
        assert!((c.e_n_measured - c.e_n).abs() < bound, "{c:?}");
        assert!((c.t_c_measured / c.t_c - 1.0).abs() < 1e-3, "{c:?}");
        // the largest overlap of an underdamped linear contact is below the
        // undamped v sqrt(m/k)
        assert!(c.max_overlap < 0.3 * (c.reduced_mass / c.k_n).sqrt());
    }

    #[test]
    fn bad_arguments_are_refused() {
        assert!(collide(&Params::default(), -1.0, 1.0, 0.1).is_err());
        assert!(collide(&Params::default(), 1.0, 1.0, f64::NAN).is_err());
    }
}
