//! The simulated system: particles (one array per quantity) and the box.

use glam::DVec3;

use serde::{Deserialize, Serialize};

use crate::boundary::LeesEdwardsBox;

/// Volume of a sphere of radius `r`, length^3.
#[inline]
pub fn sphere_volume(r: f64) -> f64 {
    4.0 / 3.0 * std::f64::consts::PI * r * r * r
}

/// The particles, one array per quantity, all in the same (spatially sorted)
/// order. `id` maps a slot back to the particle's permanent identity.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Particles {
    /// Permanent particle identity, stable across re-sorting.
    pub id: Vec<u32>,
    /// Radius, length units.
    pub radius: Vec<f64>,
    /// Mass, mass units.
    pub mass: Vec<f64>,
    /// 1 / mass.
    pub inv_mass: Vec<f64>,
    /// Position, length units, inside the box.
    pub pos: Vec<DVec3>,
    /// Velocity, length/time. Under the boundary drive the full (lab)
    /// velocity; under the affine drive the fluctuation about the streaming
    /// profile (see [`crate::drive`]).
    pub vel: Vec<DVec3>,
    /// Acceleration from the last force evaluation, length/time^2.
    pub acc: Vec<DVec3>,
}

impl Particles {
    /// Particles at rest at the given positions.
    pub fn new(radius: Vec<f64>, density: f64, pos: Vec<DVec3>) -> Self {
        assert_eq!(radius.len(), pos.len());
        let n = radius.len();
        let mass: Vec<f64> = radius.iter().map(|&r| density * sphere_volume(r)).collect();
        Self {
            id: (0..n as u32).collect(),
            inv_mass: mass.iter().map(|m| 1.0 / m).collect(),
            mass,
            radius,
            pos,
            vel: vec![DVec3::ZERO; n],
            acc: vec![DVec3::ZERO; n],
        }
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.id.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }

    /// Total particle volume, length^3.
    pub fn volume(&self) -> f64 {
        self.radius.iter().map(|&r| sphere_volume(r)).sum()
    }

    /// Reorder every array so that slot `k` holds what slot `order[k]` held.
    pub fn permute(&mut self, order: &[u32]) {
        fn apply<T: Copy>(v: &mut Vec<T>, order: &[u32]) {
            let permuted: Vec<T> = order.iter().map(|&k| v[k as usize]).collect();
            *v = permuted;
        }
        apply(&mut self.id, order);
        apply(&mut self.radius, order);
        apply(&mut self.mass, order);
        apply(&mut self.inv_mass, order);
        apply(&mut self.pos, order);
        apply(&mut self.vel, order);
        apply(&mut self.acc, order);
    }
}

/// Everything that evolves: the particles, the box, the clock.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    /// The particles.
    pub particles: Particles,
    /// The box at the current time (its offset follows `time`).
    pub sim_box: LeesEdwardsBox,
    /// Steps taken since the shear started.
    pub step: u64,
    /// Time step, time units.
    pub dt: f64,
    /// x momentum handed to particles by Lees-Edwards crossings under the
    /// boundary drive (each crossing changes `v_x` by `-+ shear_rate * ly`),
    /// mass length/time. Total momentum minus this is conserved.
    pub crossing_momentum: f64,
    /// When the shear rate last changed (the shear-stress control), so
    /// that the strain is `clock.strain + shear_rate (time - clock.time)`:
    /// zeros for a run at one rate.
    pub clock: ShearClock,
}

/// The time (time units) and strain at which the shear rate last changed.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ShearClock {
    /// Time since the shear started.
    pub time: f64,
    /// Strain accumulated by then.
    pub strain: f64,
}

impl State {
    /// Time since the shear started, `step * dt`.
    pub fn time(&self) -> f64 {
        self.step as f64 * self.dt
    }

    /// Accumulated shear strain: `shear_rate * time` at one rate, and the
    /// integral of the rate when it changes ([`ShearClock`]).
    pub fn strain(&self) -> f64 {
        self.clock.strain + self.sim_box.shear_rate * (self.time() - self.clock.time)
    }

    /// Change the shear rate to `rate` (1/time) from now on, keeping the
    /// strain accumulated so far.
    pub fn set_shear_rate(&mut self, rate: f64) {
        self.clock = ShearClock {
            time: self.time(),
            strain: self.strain(),
        };
        self.sim_box.shear_rate = rate;
    }

    /// Solid volume fraction.
    pub fn phi(&self) -> f64 {
        self.particles.volume() / self.sim_box.volume()
    }

    /// Root-mean-square distance between each particle here and the same
    /// particle (by [`Particles::id`]) in `other`, a state of the same
    /// particles in the same box at the same instant, length units. Each
    /// difference is taken through the box's minimum image, so a particle
    /// that crossed a boundary in one state and not the other counts by
    /// its true displacement. Panics when the two hold different particles.
    pub fn rms_distance(&self, other: &State) -> f64 {
        let (a, b) = (&self.particles, &other.particles);
        assert_eq!(a.len(), b.len(), "states of different particles");
        let mut slot = vec![usize::MAX; b.len()];
        let different = "states of different particles";
        for (k, &id) in b.id.iter().enumerate() {
            *slot.get_mut(id as usize).expect(different) = k;
        }
        let sum: f64 =
            a.id.iter()
                .zip(&a.pos)
                .map(|(&id, &x)| {
                    let k = slot.get(id as usize).copied();
                    let k = k.filter(|&k| k != usize::MAX).expect(different);
                    let d = x - b.pos[k];
                    self.sim_box.minimum_image(d).d.length_squared()
                })
                .sum();
        (sum / a.len().max(1) as f64).sqrt()
    }

    /// Total momentum, mass length/time, of the stored velocities.
    pub fn momentum(&self) -> DVec3 {
        let p = &self.particles;
        p.mass.iter().zip(&p.vel).map(|(m, v)| *m * *v).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `n` particles of radius 0.5 on a line through a sheared box of side
    /// 10, at one instant.
    fn line(n: usize) -> State {
        let pos = (0..n)
            .map(|k| DVec3::new(0.37 * k as f64 % 10.0, 0.61 * k as f64 % 10.0, 5.0))
            .collect();
        let mut sim_box = LeesEdwardsBox::cubic(10.0);
        sim_box.shear_rate = 0.1;
        sim_box.offset = 2.3;
        State {
            particles: Particles::new(vec![0.5; n], 1.0, pos),
            sim_box,
            step: 0,
            dt: 0.01,
            crossing_momentum: 0.0,
            clock: Default::default(),
        }
    }

    #[test]
    fn rms_distance_follows_identity_and_minimum_image() {
        for n in [1, 2, 3, 255, 256, 257] {
            let a = line(n);
            // the same particles in another order: no distance
            let mut b = a.clone();
            let order: Vec<u32> = (0..n as u32).rev().collect();
            b.particles.permute(&order);
            assert_eq!(a.rms_distance(&b), 0.0, "n = {n}");
            // one particle near the top moved by (0, 0.2, 0.3) in `b`, out
            // through the top and back in at the bottom (the box's own
            // wrap): it counts 0.36, not the box height
            let mut a = a;
            let k = n / 2;
            a.particles.pos[k] = DVec3::new(3.0, 9.9, 5.0);
            let (moved, crossings) = a.sim_box.wrap(DVec3::new(3.0, 10.1, 5.3));
            assert_eq!(crossings, 1);
            b.particles.pos[n - 1 - k] = moved;
            let expect = (0.13 / n as f64).sqrt();
            let got = a.rms_distance(&b);
            // one difference of order 10 rounded in f64 then squared
            assert!((got - expect).abs() < 1e-12, "n = {n}: {got} vs {expect}");
            assert!(
                (b.rms_distance(&a) - got).abs() < 1e-12,
                "n = {n}: not symmetric"
            );
        }
    }
}
