//! Integration: one time step of velocity Verlet with a predicted velocity for
//! the dashpot, as a pipeline of stages (drift, broad phase, narrow phase,
//! kick) whose times are kept for `--verbose`.
//!
//! Plain velocity Verlet evaluates a velocity-dependent force with the
//! half-step velocity `v(t + dt/2)`, an O(dt) error in the damping force
//! throughout every contact. Here the dashpot sees the predicted full-step
//! velocity `v(t) + dt a(t)` instead, so the dissipation inside a contact is
//! second order; what remains first order is intrinsic to the contact law,
//! whose force jumps by `gamma vn` at first and last touch (bounded and
//! tested in `collision`). For conservative forces the scheme is exactly
//! velocity Verlet (symplectic, time reversible). docs/physics.md has the
//! argument and the measured orders.

use std::time::{Duration, Instant};

use glam::DVec3;
use rayon::prelude::*;

use crate::broad_phase::NeighborList;
use crate::narrow_phase::{self, Finish, PairInputs, Scratch};
use crate::threads::{Balance, GRANULE, PerGranule};
use cg_model::contact::ContactModel;
use cg_model::contact::ForceSummary;
use cg_model::drive::Drive;
use cg_model::params::{NumericsParams, Precision};
use cg_model::state::State;

/// Particles per parallel work item when folding into the box.
const CHUNK: usize = 512;

/// The two largest of four values given as two (largest, second) pairs.
fn top2(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    if a.0 >= b.0 {
        (a.0, a.1.max(b.0))
    } else {
        (b.0, b.1.max(a.0))
    }
}

/// Fold every position back into the box: a particle that left through the
/// top re-enters at the bottom shifted by `-offset` in x, with its stored x
/// velocity changed as the drive says; the momentum handed out is counted in
/// `state.crossing_momentum`.
pub fn fold_into_box<D: Drive>(state: &mut State, drive: &D) {
    let b = state.sim_box;
    let p = &mut state.particles;
    let kicked: f64 = (
        p.pos.par_chunks_mut(CHUNK),
        p.vel.par_chunks_mut(CHUNK),
        p.mass.par_chunks(CHUNK),
    )
        .into_par_iter()
        .map(|(pos, vel, mass)| {
            let mut kicked = 0.0;
            for k in 0..pos.len() {
                let (folded, crossed) = b.wrap(pos[k]);
                pos[k] = folded;
                if crossed != 0 {
                    let kick = drive.crossing_kick(&b, crossed);
                    vel[k].x += kick;
                    kicked += mass[k] * kick;
                }
            }
            kicked
        })
        .collect::<Vec<_>>()
        .into_iter()
        .sum();
    state.crossing_momentum += kicked;
}

/// Wall time spent in each stage of the pipeline.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Timers {
    /// First half kick, drift, displacement bookkeeping.
    pub integrate: Duration,
    /// Neighbour list rebuilds, re-sorting and folding into the box.
    pub broad_phase: Duration,
    /// Dashpot predictor, contact forces and the closing half kick (done in
    /// the gather).
    pub narrow_phase: Duration,
    /// Global observables (stress, energy).
    pub observe: Duration,
}

impl Timers {
    /// Sum of all stages.
    pub fn total(&self) -> Duration {
        self.integrate + self.broad_phase + self.narrow_phase + self.observe
    }
}

/// The scratch a step needs besides the state: the neighbour list, the
/// dashpot velocities, the fluctuations, and the stage timers.
#[derive(Debug, Clone)]
pub struct Stepper {
    /// The Verlet list.
    pub list: NeighborList,
    /// Velocities the dashpot sees at the end of the step being taken.
    contact_vel: Vec<DVec3>,
    /// Predicted fluctuating velocities (for the drag).
    fluct: Vec<DVec3>,
    /// Per granule: the drag's power and `sum m c_x c_y`, summed in order.
    granule_sums: Vec<[f64; 2]>,
    /// Under the local drag frame, the slab height (length units) over
    /// which the drag's reference flow is the mean fluctuation; 0 for the
    /// imposed frame (default).
    pub drag_slab: f64,
    /// Per slab: the drag-weighted sum of fluctuations and of weights.
    slab_sums: Vec<(DVec3, f64)>,
    /// The narrow phase's pair slots and partial sums.
    scratch: Scratch,
    /// How the drift and the predictor divide among the threads: as the
    /// gather did.
    following: Balance,
    /// The arithmetic of the pair forces (default f64).
    pub precision: Precision,
    /// Whether the box height or the shear rate may change between steps
    /// (the servos), or the offset did not start at zero (a run started
    /// from another's state): the Lees-Edwards offset is then summed step
    /// by step, `shear_rate ly dt` at each step's rate and height, instead
    /// of following `shear_rate ly t` (default false).
    pub moving_box: bool,
    /// Stage timers, accumulated over all steps.
    pub timers: Timers,
    /// What the last force evaluation saw.
    pub last: ForceSummary,
}

impl Stepper {
    /// A stepper for `state` (positions inside the box) with Verlet skin
    /// `skin`; builds the list (and re-sorts the particles). The
    /// accelerations in `state` are used as they are: a fresh state needs
    /// [`Self::start_forces`] first, a state read from a checkpoint already
    /// holds the right ones.
    pub fn new(state: &mut State, skin: f64) -> Self {
        let mut s = Self {
            list: NeighborList::new(skin),
            contact_vel: Vec::new(),
            fluct: Vec::new(),
            granule_sums: Vec::new(),
            drag_slab: 0.0,
            slab_sums: Vec::new(),
            scratch: Scratch::default(),
            following: Balance::default(),
            precision: Precision::Double,
            moving_box: false,
            timers: Timers::default(),
            last: ForceSummary::default(),
        };
        let t = Instant::now();
        let _ = s.list.build(state);
        s.timers.broad_phase += t.elapsed();
        s
    }

    /// A stepper with the skin and precision of `numerics`, as
    /// [`Self::new`].
    pub fn for_numerics(state: &mut State, numerics: &NumericsParams) -> Self {
        let mut s = Self::new(state, numerics.skin);
        s.precision = numerics.precision;
        s
    }

    /// A stepper for a run of `params`: the skin and precision of its
    /// numerics, and its drag's frame.
    pub fn for_params(state: &mut State, params: &cg_model::params::Params) -> Self {
        let mut s = Self::for_numerics(state, &params.numerics);
        if params.shear.drag_frame == cg_model::drag::DragFrame::Local {
            s.drag_slab = params.system.mean_diameter;
        }
        s
    }

    /// Evaluate the accelerations of a state at rest in time (no predictor:
    /// the stored velocities are those of this instant), observing.
    pub fn start_forces<C: ContactModel, D: Drive>(
        &mut self,
        state: &mut State,
        model: &C,
        drive: &D,
    ) -> ForceSummary {
        self.forces(state, model, drive, true, 0.0, 0.0)
    }

    /// Fold the positions back into the box (with the drive's velocity
    /// change for each Lees-Edwards crossing), re-sort the particles and
    /// rebuild the neighbour list.
    pub fn rebuild<D: Drive>(&mut self, state: &mut State, drive: &D) {
        let t = Instant::now();
        fold_into_box(state, drive);
        // the per-particle scratch is recomputed before its next use
        let _ = self.list.build(state);
        self.timers.broad_phase += t.elapsed();
    }

    /// Advance `state` by one time step. With `observe`, the returned summary
    /// also holds the contact virial, elastic energy and contact count.
    pub fn step<C: ContactModel, D: Drive>(
        &mut self,
        state: &mut State,
        model: &C,
        drive: &D,
        observe: bool,
    ) -> ForceSummary {
        let t0 = Instant::now();
        let dt = state.dt;
        state.step += 1;
        let b = &mut state.sim_box;
        if self.moving_box {
            let travel = b.shear_rate * b.ly * dt;
            b.offset = cg_model::boundary::wrap_centered(b.offset + travel, b.lx);
            self.list.add_travel(travel);
        } else {
            b.offset = b.offset_after(state.step as f64 * dt);
        }
        let b = state.sim_box;
        let p = &mut state.particles;
        let disp = &mut self.list.disp;
        // half kick and drift (positions stay continuous until the next
        // build folds them), and the non-affine displacement for the
        // rebuild criterion; each particle on the thread whose gather
        // wrote its acceleration and velocity (the closing half kick of the
        // last step). The dashpot's predictor stays a loop of its own:
        // fused in here it slows this loop on two threads more than it
        // saves (docs/benchmarks.md, "Tried and not kept")
        let (first2, second2) = self.following.run_as(
            self.scratch.gather_balance(),
            p.len().div_ceil(GRANULE),
            ((&mut p.pos[..], &mut p.vel[..]), &p.acc[..], &mut disp[..]),
            &|_, ((pos, vel), acc, disp)| {
                let mut top = (0.0f64, 0.0f64);
                for k in 0..pos.len() {
                    vel[k] += 0.5 * dt * acc[k];
                    let y = pos[k].y;
                    let step = dt * (vel[k] + DVec3::new(drive.advection(&b, y), 0.0, 0.0));
                    // the step minus what the imposed profile alone would do
                    disp[k] += step - DVec3::new(dt * b.stream_velocity(y), 0.0, 0.0);
                    top = top2(top, (disp[k].length_squared(), 0.0));
                    pos[k] += step;
                }
                top
            },
            &top2,
        );
        self.list.add_affine_strain(b.shear_rate * dt);
        self.timers.integrate += t0.elapsed();

        if self.list.needs_rebuild(first2.sqrt() + second2.sqrt()) {
            self.rebuild(state, drive);
        }
        self.forces(state, model, drive, observe, 0.5 * dt, 0.5 * dt)
    }

    /// Stretch the box and every position along y by the factor `f` (the
    /// pressure control's move of the box height, applied between steps):
    /// the images stay exact, each particle keeps its velocity relative to
    /// the imposed profile (under the boundary drive its stored x velocity
    /// follows the profile's change at its new height), and the list
    /// counts the stretch as affine strain. Returns the work done on the
    /// contacts, `-(f - 1) W_yy` with `W` the contact virial of the last
    /// force evaluation (which must have been made observing), energy
    /// units.
    pub fn stretch_y<D: Drive>(&mut self, state: &mut State, f: f64, drive: &D) -> f64 {
        let t = Instant::now();
        let before = state.sim_box;
        let mut after = before;
        after.ly *= f;
        let p = &mut state.particles;
        p.pos
            .par_chunks_mut(CHUNK)
            .zip(p.vel.par_chunks_mut(CHUNK))
            .for_each(|(pos, vel)| {
                for (r, v) in pos.iter_mut().zip(vel) {
                    let y = r.y;
                    r.y *= f;
                    *v += drive.on_profile(&after, r.y) - drive.on_profile(&before, y);
                }
            });
        state.sim_box = after;
        self.list.add_affine_strain(f - 1.0);
        self.timers.integrate += t.elapsed();
        -(f - 1.0) * self.last.virial[1]
    }

    /// Change the shear rate to `rate` (1/time) from this instant (the
    /// shear-stress control's move). Returns the work this does on the
    /// fluctuations, energy units: the change of their kinetic energy, as
    /// the imposed profile changes under particles that keep their
    /// velocities (the boundary drive; under the affine drive the stored
    /// fluctuations are kept and the work is zero).
    pub fn set_shear_rate<D: Drive>(&mut self, state: &mut State, rate: f64, drive: &D) -> f64 {
        let t = Instant::now();
        let before = state.sim_box;
        let mut after = before;
        after.shear_rate = rate;
        let p = &state.particles;
        let work: f64 = (
            p.pos.par_chunks(CHUNK),
            p.vel.par_chunks(CHUNK),
            p.mass.par_chunks(CHUNK),
        )
            .into_par_iter()
            .map(|(pos, vel, mass)| {
                let mut w = 0.0;
                for k in 0..pos.len() {
                    let (y, v) = (pos[k].y, vel[k]);
                    let (c0, c1) = (
                        drive.fluctuation(&before, y, v),
                        drive.fluctuation(&after, y, v),
                    );
                    w += 0.5 * mass[k] * (c1.length_squared() - c0.length_squared());
                }
                w
            })
            .collect::<Vec<_>>()
            .into_iter()
            .sum();
        state.set_shear_rate(rate);
        self.timers.integrate += t.elapsed();
        work
    }

    /// Evaluate the accelerations at the current positions, with the dashpot
    /// seeing the stored velocities advanced by `ahead * a` (the predictor;
    /// 0 at rest or on the first evaluation), and kick the velocities by
    /// `kick * a` with the new accelerations (0: no kick).
    fn forces<C: ContactModel, D: Drive>(
        &mut self,
        state: &mut State,
        model: &C,
        drive: &D,
        observe: bool,
        ahead: f64,
        kick: f64,
    ) -> ForceSummary {
        let t = Instant::now();
        let b = state.sim_box;
        let images = self.list.images(&b, state.time());
        let p = &mut state.particles;
        let n = p.len();
        let granules = n.div_ceil(GRANULE);
        self.contact_vel.resize(n, DVec3::ZERO);
        self.fluct.resize(n, DVec3::ZERO);
        self.granule_sums.resize(granules, [0.0; 2]);
        // without drag the fluctuations are not stored: not writing them
        // keeps 24 bytes a particle out of the caches each step
        let drag = drive.drag();
        let kinetic_work = drive.kinetic_work();
        // each particle on the thread that drifted it; the drag's power and
        // the kinetic xy stress (for the energy account) summed per granule
        self.following.run_as(
            self.scratch.gather_balance(),
            granules,
            (
                (&mut self.contact_vel[..], &mut self.fluct[..]),
                ((&p.vel[..], &p.acc[..]), (&p.pos[..], &p.mass[..])),
                PerGranule(&mut self.granule_sums[..]),
            ),
            &|_, ((cv, fl), ((vel, acc), (pos, mass)), sums)| {
                for (g, sum) in sums.0.iter_mut().enumerate() {
                    let (mut drag_power, mut kinetic_xy) = (0.0, 0.0);
                    for k in g * GRANULE..((g + 1) * GRANULE).min(cv.len()) {
                        let v = vel[k] + ahead * acc[k];
                        let y = pos[k].y;
                        cv[k] = drive.contact_velocity(&b, y, v);
                        if drag.is_some() || kinetic_work != 0.0 {
                            let c = drive.fluctuation(&b, y, v);
                            let m = mass[k];
                            kinetic_xy += m * c.x * c.y;
                            if drag.is_some() {
                                fl[k] = c;
                                drag_power += drag.rate(1.0 / m) * m * c.length_squared();
                            }
                        }
                    }
                    *sum = [drag_power, kinetic_xy];
                }
            },
            &|(), ()| (),
        );
        // the local frame: each fluctuation about its slab's mean (one pass
        // in particle order, so the sums do not depend on the threads)
        let local_power = (self.drag_slab > 0.0 && drag.is_some()).then(|| {
            let slabs = ((b.ly / self.drag_slab).floor() as usize).max(1);
            let slab = |y: f64| ((y / b.ly * slabs as f64) as usize).min(slabs - 1);
            self.slab_sums.clear();
            self.slab_sums.resize(slabs, (DVec3::ZERO, 0.0));
            for k in 0..n {
                // the drag's coefficient, so that the drag sums to zero in
                // each slab and its power is the coefficient times |c - u|^2
                let w = drag.rate(p.inv_mass[k]) * p.mass[k];
                let s = &mut self.slab_sums[slab(p.pos[k].y)];
                s.0 += w * self.fluct[k];
                s.1 += w;
            }
            let mut power = 0.0;
            for k in 0..n {
                let (sum, w) = self.slab_sums[slab(p.pos[k].y)];
                self.fluct[k] -= sum / w;
                power += drag.rate(p.inv_mass[k]) * p.mass[k] * self.fluct[k].length_squared();
            }
            power
        });
        let input = PairInputs {
            images: &images,
            radius: &p.radius,
            pos: &p.pos,
            vel: &self.contact_vel,
            image_velocity: drive.dashpot_image_velocity(&b),
            inv_mass: &p.inv_mass,
            dashpot_shear: drive.dashpot_misses_shear() * b.shear_rate,
            precision: self.precision,
        };
        let finish = Finish {
            drag,
            fluct: &self.fluct,
            vel: &mut p.vel,
            kick,
        };
        let summary = narrow_phase::accelerations(
            model,
            &input,
            &self.list,
            finish,
            &mut self.scratch,
            &mut p.acc,
            observe,
        );
        let mut summary = summary;
        for [drag_power, kinetic_xy] in &self.granule_sums {
            summary.drag_power += drag_power;
            summary.kinetic_xy += kinetic_xy;
        }
        if let Some(power) = local_power {
            summary.drag_power = power;
        }
        self.last = summary;
        self.timers.narrow_phase += t.elapsed();
        summary
    }

    /// Every touching pair of the last force evaluation, once, with the force
    /// it exerted in that evaluation.
    pub fn contacts<C: ContactModel, D: Drive>(
        &self,
        state: &State,
        model: &C,
        drive: &D,
    ) -> Vec<(usize, usize, cg_model::contact::PairContact)> {
        let images = self.list.images(&state.sim_box, state.time());
        let input = PairInputs {
            images: &images,
            radius: &state.particles.radius,
            pos: &state.particles.pos,
            vel: &self.contact_vel,
            image_velocity: drive.dashpot_image_velocity(&state.sim_box),
            inv_mass: &state.particles.inv_mass,
            dashpot_shear: drive.dashpot_misses_shear() * state.sim_box.shear_rate,
            precision: self.precision,
        };
        narrow_phase::contacts(model, &input, &self.list)
    }

    /// Bytes of scratch held (list, dashpot velocities).
    pub fn bytes(&self) -> usize {
        self.list.bytes()
            + self.scratch.bytes()
            + (self.contact_vel.capacity() + self.fluct.capacity()) * size_of::<DVec3>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cg_model::boundary::LeesEdwardsBox;
    use cg_model::contact::LinearSpringDashpot;
    use cg_model::drag::Drag;
    use cg_model::drive::{AffineDrive, BoundaryDrive};
    use cg_model::params::AffineDashpot;
    use cg_model::state::Particles;

    fn lone_particle(offset_time: f64) -> State {
        let mut b = LeesEdwardsBox::cubic(12.0);
        b.shear_rate = 0.5;
        let mut state = State {
            particles: Particles::new(vec![1.0], 1.0, vec![DVec3::new(3.0, 11.95, 4.0)]),
            sim_box: b,
            step: (offset_time / 0.01).round() as u64,
            dt: 0.01,
            crossing_momentum: 0.0,
            clock: Default::default(),
        };
        state.sim_box.offset = b.offset_after(state.time());
        state
    }

    #[test]
    fn a_particle_crossing_the_top_reappears_shifted_and_slowed() {
        let model = LinearSpringDashpot {
            stiffness: 1.0,
            damping: 0.0,
        };
        let mut state = lone_particle(0.8);
        // moving up and with the local profile
        state.particles.vel[0] = DVec3::new(
            BoundaryDrive::default().on_profile(&state.sim_box, 11.95).x,
            10.0,
            0.0,
        );
        let vx_before = state.particles.vel[0].x;
        let mut stepper = Stepper::new(&mut state, 0.2);
        stepper.step(&mut state, &model, &BoundaryDrive::default(), false);
        // positions stay continuous until the next build folds them
        stepper.rebuild(&mut state, &BoundaryDrive::default());
        let b = state.sim_box;
        let p = state.particles.pos[0];
        // crossed: y = 11.95 + 0.1 - 12, x = 3 + vx dt - offset (folded)
        assert!((p.y - 0.05).abs() < 1e-12, "{p}");
        let expect_x = (3.0 + vx_before * 0.01 - b.offset).rem_euclid(12.0);
        assert!((p.x - expect_x).abs() < 1e-12, "{p} vs {expect_x}");
        // and re-enters with the velocity of the bottom of the profile
        assert!((state.particles.vel[0].x - (vx_before - 0.5 * 12.0)).abs() < 1e-12);
        assert!((state.crossing_momentum - state.particles.mass[0] * (-6.0)).abs() < 1e-9);
        // which is (to O(dt)) the streaming velocity there
        assert!((state.particles.vel[0].x - b.stream_velocity(p.y)).abs() < 0.5 * 0.1 + 1e-9);
    }

    #[test]
    fn under_the_affine_drive_the_fluctuation_crosses_unchanged() {
        let model = LinearSpringDashpot {
            stiffness: 1.0,
            damping: 0.0,
        };
        let drive = AffineDrive {
            dashpot: AffineDashpot::Full,
            drag: Drag::None,
        };
        let mut state = lone_particle(1.7);
        state.particles.vel[0] = DVec3::new(0.3, 10.0, 0.0);
        let mut stepper = Stepper::new(&mut state, 0.2);
        stepper.step(&mut state, &model, &drive, false);
        stepper.rebuild(&mut state, &drive);
        let b = state.sim_box;
        let p = state.particles.pos[0];
        assert!((p.y - 0.05).abs() < 1e-12);
        let advected = 3.0 + 0.01 * (0.3 + b.stream_velocity(11.95)) - b.offset;
        assert!((p.x - advected.rem_euclid(12.0)).abs() < 1e-12);
        assert_eq!(state.particles.vel[0], DVec3::new(0.3, 10.0, 0.0));
        assert_eq!(state.crossing_momentum, 0.0);
    }

    /// Under a moving box the listed images follow the summed offset:
    /// after stretches both ways and steps with no rebuild between, the
    /// contacts the list finds are exactly those of a brute-force
    /// minimum-image search in the box as it now is, with the same
    /// branches (to round-off: 1e-9 of a radius).
    #[test]
    fn a_stretched_box_keeps_its_images_exact() {
        // soft enough that nothing moves far: the list must live throughout
        let model = LinearSpringDashpot {
            stiffness: 0.01,
            damping: 0.0,
        };
        let drive = BoundaryDrive::default();
        let mut total = 0;
        for n in [2, 3, 255, 256, 257] {
            let mut rng = cg_model::rng::Rng::new(n as u64);
            let mut state = crate::test_support::random_state(&mut rng, n, [12.0, 10.0, 11.0], 3.7);
            state.sim_box.shear_rate = 0.3;
            let ly = state.sim_box.ly;
            let mut stepper = Stepper::new(&mut state, 0.5);
            stepper.moving_box = true;
            // on the profile, so that only the stretches move them apart
            let b = state.sim_box;
            let p = &mut state.particles;
            for (v, x) in p.vel.iter_mut().zip(&p.pos) {
                *v = drive.on_profile(&b, x.y);
            }
            stepper.start_forces(&mut state, &model, &drive);
            for k in 0..20 {
                let f = if k % 3 == 0 { 0.998 } else { 1.002 };
                stepper.stretch_y(&mut state, f, &drive);
                stepper.step(&mut state, &model, &drive, true);
            }
            assert_eq!(stepper.list.builds(), 1, "n {n}: the list was rebuilt");
            assert!((state.sim_box.ly / ly - 1.0).abs() > 1e-2, "n {n}");
            let b = state.sim_box;
            let p = &state.particles;
            let folded: Vec<DVec3> = p.pos.iter().map(|&x| b.wrap(x).0).collect();
            let mut expect = Vec::new();
            for i in 0..n {
                for j in i + 1..n {
                    let d = b.minimum_image(folded[i] - folded[j]).d;
                    if d.length() < p.radius[i] + p.radius[j] {
                        expect.push((i, j, d));
                    }
                }
            }
            let mut found: Vec<(usize, usize, DVec3)> = stepper
                .contacts(&state, &model, &drive)
                .into_iter()
                .map(|(i, j, c)| (i, j, c.branch))
                .collect();
            found.sort_by_key(|c| (c.0, c.1));
            assert_eq!(found.len(), expect.len(), "n {n}");
            for (a, e) in found.iter().zip(&expect) {
                assert_eq!((a.0, a.1), (e.0, e.1), "n {n}");
                assert!((a.2 - e.2).length() < 1e-9, "n {n}: {} vs {}", a.2, e.2);
            }
            total += found.len();
        }
        assert!(total > 500, "only {total} contacts");
    }

    /// Under the local drag frame, the drag acts on the fluctuation about
    /// its slab's mean: two free particles of one slab moving together
    /// (a slab sliding off the imposed profile) keep their velocity and
    /// dissipate nothing, where the imposed frame damps them; moving
    /// apart (a slab mean of zero), they are damped as under the imposed
    /// frame, step for step.
    #[test]
    fn the_local_drag_frame_damps_only_fluctuations_about_the_slab() {
        let model = LinearSpringDashpot {
            stiffness: 1.0,
            damping: 0.0,
        };
        let run = |slab: f64, c: [DVec3; 2]| -> ([DVec3; 2], f64) {
            let mut b = LeesEdwardsBox::cubic(12.0);
            b.shear_rate = 0.5;
            let pos = vec![DVec3::new(2.0, 6.2, 3.0), DVec3::new(8.0, 6.4, 9.0)];
            let mut state = State {
                particles: Particles::new(vec![1.0, 1.0], 1.0, pos),
                sim_box: b,
                step: 0,
                dt: 0.01,
                crossing_momentum: 0.0,
                clock: Default::default(),
            };
            let drive = BoundaryDrive {
                drag: Drag::Rate(0.05),
            };
            let base: Vec<DVec3> = (0..2)
                .map(|k| drive.on_profile(&state.sim_box, state.particles.pos[k].y))
                .collect();
            for k in 0..2 {
                state.particles.vel[k] = base[k] + c[k];
            }
            let mut stepper = Stepper::new(&mut state, 0.2);
            stepper.drag_slab = slab;
            stepper.start_forces(&mut state, &model, &drive);
            let mut power = 0.0;
            for _ in 0..1000 {
                power += stepper.step(&mut state, &model, &drive, false).drag_power;
            }
            let v = &state.particles.vel;
            ([v[0] - base[0], v[1] - base[1]], power)
        };
        let c = DVec3::new(0.3, 0.0, -0.2);
        // the fluctuations are velocities less the profile, exact to a
        // rounding of the profile (0.5 * 6 = 3): 1e-15 bounds what a
        // thousand steps of drag on such a remainder leave
        let close = |a: [DVec3; 2], b: [DVec3; 2]| {
            (a[0] - b[0]).length() < 1e-15 && (a[1] - b[1]).length() < 1e-15
        };
        // together: untouched by the local frame, damped by the imposed
        let (local, power) = run(2.0, [c, c]);
        assert!(close(local, [c, c]), "{local:?}");
        assert!(power.abs() < 1e-28, "{power}");
        let (imposed, power) = run(0.0, [c, c]);
        assert!(imposed[0].length() < 0.7 * c.length() && power > 0.0);
        // apart: the slab's mean is zero, and both frames agree
        let (a, pa) = run(2.0, [c, -c]);
        let (b, pb) = run(0.0, [c, -c]);
        assert!(close(a, b) && (pa / pb - 1.0).abs() < 1e-12, "{a:?} {b:?}");
        // in slabs of their own (0.1 high, one each), each is its slab's
        // mean: neither is damped
        let (own, _) = run(0.1, [c, -c]);
        assert!(close(own, [c, -c]), "{own:?}");
    }

    /// A free particle's fluctuation under the drag decays as `exp(-C t /
    /// m)` (uniform law) or `exp(-zeta t)` (rate law), under both drives.
    /// With the drag evaluated at the predicted velocity, the scheme's
    /// decaying mode multiplies the velocity by `lambda = 1 - x + x^2/2 +
    /// x^3/4 + O(x^4)` per step (`x = rate dt`; the root of `2 lambda^2 +
    /// (3x - 2) lambda - x = 0`), against `exp(-x)`: a relative error of
    /// `5 x^3 / 12` a step, `5 rate t x^2 / 12` after time `t`, which the
    /// test asserts to within 10 % and then checks that it falls fourfold
    /// when `dt` halves.
    #[test]
    fn drag_decays_a_free_velocity_exponentially() {
        /// The fluctuation left of `c0` after `t_end` under `drive`, for a
        /// lone particle started on the profile plus `c0`.
        fn decayed<D: Drive>(drive: &D, dt: f64, c0: DVec3, t_end: f64) -> DVec3 {
            let model = LinearSpringDashpot {
                stiffness: 1.0,
                damping: 0.0,
            };
            let mut state = lone_particle(0.0);
            state.dt = dt;
            let base = drive.on_profile(&state.sim_box, state.particles.pos[0].y);
            state.particles.vel[0] = base + c0;
            let mut stepper = Stepper::new(&mut state, 0.2);
            stepper.start_forces(&mut state, &model, drive);
            for _ in 0..(t_end / dt).round() as u64 {
                stepper.step(&mut state, &model, drive, false);
            }
            state.particles.vel[0] - base
        }
        // no y velocity: the particle stays on its streamline, where the
        // profile under the boundary drive is constant
        let c0 = DVec3::new(0.3, 0.0, -0.2);
        let t_end = 40.0;
        let m = lone_particle(0.0).particles.mass[0];
        let error_after = |drag: Drag, boundary: bool, dt: f64| -> (f64, f64) {
            let c = if boundary {
                decayed(&BoundaryDrive { drag }, dt, c0, t_end)
            } else {
                let d = AffineDrive {
                    dashpot: AffineDashpot::Full,
                    drag,
                };
                decayed(&d, dt, c0, t_end)
            };
            let (rate, t) = (drag.rate(1.0 / m), (t_end / dt).round() * dt);
            let exact = c0 * (-rate * t).exp();
            let predicted = 5.0 * rate * t * (rate * dt).powi(2) / 12.0;
            ((c - exact).length() / exact.length(), predicted)
        };
        for boundary in [true, false] {
            for drag in [Drag::Coefficient(0.05 * m), Drag::Rate(0.05)] {
                let (e1, predicted) = error_after(drag, boundary, 0.2);
                assert!(
                    (e1 / predicted - 1.0).abs() < 0.1,
                    "{drag:?} boundary {boundary}: error {e1:e}, expected {predicted:e}"
                );
                let (e2, _) = error_after(drag, boundary, 0.1);
                assert!(
                    (e1 / e2 - 4.0).abs() < 0.4,
                    "{drag:?}: second order, {e1:e} then {e2:e}"
                );
            }
        }
    }
}
