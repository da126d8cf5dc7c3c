//! Fixtures the unit tests of the simulator share: random overlapping
//! packings in a sheared box, drawn from a seeded generator.

use glam::DVec3;

use cg_model::boundary::LeesEdwardsBox;
use cg_model::rng::Rng;
use cg_model::state::{Particles, State};

/// `n` particles of radii uniform in [0.8, 1.2] at uniform random places
/// (overlaps allowed) in a box of sides `side` whose image above is
/// shifted by `offset`, shearing at rate 0.1, time step 0.01. Draws the
/// radii, then the positions, from `rng`, which the caller may go on using.
pub fn random_state(rng: &mut Rng, n: usize, side: [f64; 3], offset: f64) -> State {
    let radius: Vec<f64> = (0..n).map(|_| rng.range(0.8, 1.2)).collect();
    let pos = (0..n)
        .map(|_| rng.point(DVec3::ZERO, DVec3::from_array(side)))
        .collect();
    State {
        particles: Particles::new(radius, 1.0, pos),
        sim_box: LeesEdwardsBox {
            lx: side[0],
            ly: side[1],
            lz: side[2],
            offset,
            shear_rate: 0.1,
        },
        step: 0,
        dt: 0.01,
        crossing_momentum: 0.0,
        clock: Default::default(),
    }
}
