//! The throughput benchmark behind `cg bench` and `cargo bench`: prepare a
//! packing (untimed), shear it for a warm-up, then time shear steps without
//! any output.

use std::time::{Duration, Instant};

use serde::Serialize;

use crate::error::EngineError;
use crate::guard::Guard;
use crate::integrate::{Stepper, Timers};
use crate::prepare;
use crate::run::bytes_per_particle;
use crate::threads::on_threads;
use cg_model::drive::Drive;
use cg_model::observe::{EnergyAccount, Powers, SeriesRow};
use cg_model::params::{Params, Valid};
use cg_model::state::State;

/// A sheared packing ready to be timed.
pub struct Bench {
    params: Params,
    state: State,
    stepper: Stepper,
}

/// What a timed stretch of steps measured.
#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    /// Particles.
    pub n: usize,
    /// Volume fraction.
    pub phi: f64,
    /// Shear rate.
    pub rate: f64,
    /// Timed steps.
    pub steps: u64,
    /// Worker threads.
    pub threads: usize,
    /// Wall time of the timed steps, seconds.
    pub seconds: f64,
    /// Particle-steps per second.
    pub particle_steps_per_second: f64,
    /// Nanoseconds per particle-step.
    pub ns_per_particle_step: f64,
    /// Neighbour-list builds during the timed steps.
    pub neighbor_rebuilds: u64,
    /// Listed candidate pairs per particle (a half list: each pair once).
    pub neighbors_per_particle: f64,
    /// Bytes of state and scratch per particle.
    pub bytes_per_particle: f64,
    /// Seconds in each stage: integrate, broad phase, narrow phase.
    pub stage_seconds: [f64; 3],
}

impl Bench {
    /// Prepare the packing of `params` and shear it for `warmup` steps.
    pub fn new(params: &Params, warmup: u64) -> Result<Self, EngineError> {
        let mut state = prepared(&params.validate()?)?;
        let mut stepper = Stepper::for_params(&mut state, params);
        let model = params.contact_model();
        cg_model::with_drive!(params, |drive| stepper
            .start_forces(&mut state, &model, &drive));
        let mut b = Self {
            params: params.clone(),
            state,
            stepper,
        };
        b.time(warmup, 1)?;
        Ok(b)
    }

    /// The packing as it stands (positions continuous since the last list
    /// build: fold them with `LeesEdwardsBox::wrap` to place them in the
    /// box).
    pub fn state(&self) -> &State {
        &self.state
    }

    /// Time `steps` shear steps on `threads` threads (0: every core),
    /// continuing from where the packing is.
    pub fn time(&mut self, steps: u64, threads: usize) -> Result<BenchReport, EngineError> {
        let (p, state, stepper) = (&self.params, &mut self.state, &mut self.stepper);
        on_threads(threads, || {
            let threads = rayon::current_num_threads();
            cg_model::with_drive!(p, |drive| time_steps(
                p, state, stepper, &drive, steps, threads
            ))
        })
    }
}

fn unstable(state: &State, reason: String) -> EngineError {
    EngineError::Unstable {
        step: state.step,
        strain: state.strain(),
        reason,
    }
}

fn time_steps<D: Drive>(
    p: &Params,
    state: &mut State,
    stepper: &mut Stepper,
    drive: &D,
    steps: u64,
    threads: usize,
) -> Result<BenchReport, EngineError> {
    let model = p.contact_model();
    let builds = stepper.list.builds();
    stepper.timers = Timers::default();
    let guard = Guard::unvalidated(p, state.sim_box.ly);
    let t = Instant::now();
    for _ in 0..steps {
        let overlap = stepper.step(state, &model, drive, false).max_overlap;
        guard
            .check(overlap, None)
            .map_err(|reason| unstable(state, reason))?;
    }
    let seconds = t.elapsed().as_secs_f64();
    let n = state.particles.len();
    let sec = |d: Duration| d.as_secs_f64();
    Ok(BenchReport {
        n,
        phi: p.system.phi,
        rate: p.shear.rate,
        steps,
        threads,
        seconds,
        particle_steps_per_second: n as f64 * steps as f64 / seconds,
        ns_per_particle_step: 1e9 * seconds / (n as f64 * steps as f64),
        neighbor_rebuilds: stepper.list.builds() - builds,
        neighbors_per_particle: stepper.list.len() as f64 / n as f64,
        bytes_per_particle: bytes_per_particle(state, stepper),
        stage_seconds: [
            sec(stepper.timers.integrate),
            sec(stepper.timers.broad_phase),
            sec(stepper.timers.narrow_phase),
        ],
    })
}

/// The packing where a run of `params` starts shearing
/// ([`prepare::ready_to_shear`]).
pub fn prepared(params: &Valid) -> Result<State, EngineError> {
    // on a pool of its own, workers kept busy: from outside a pool each
    // parallel region of the compression waits for a sleeping worker
    let (state, _) = on_threads(0, || prepare::ready_to_shear(params, |_| {}))?;
    Ok(state)
}

/// What a measured stretch of shear recorded.
#[derive(Debug, Clone)]
pub struct Sheared {
    /// A series row every `every` strain.
    pub rows: Vec<SeriesRow>,
    /// Wall time of the stepping (observation included), seconds.
    pub seconds: f64,
    /// Steps taken.
    pub steps: u64,
    /// Neighbour-list builds.
    pub builds: u64,
    /// The state after the last step.
    pub end: State,
}

/// Shear a copy of `start` (a state at step 0, as [`prepared`] gives) with
/// the time step and skin of `params` for `strain`, recording a series row
/// every `every` strain, on `threads` threads. Stops where
/// [`Guard`] says the dynamics left the valid range, as `cg run` would.
/// `params` are not validated: the time-step study shears below the stable
/// time step on purpose, to find where the method breaks.
pub fn sheared_series(
    params: &Params,
    start: &State,
    strain: f64,
    every: f64,
    threads: usize,
) -> Result<Sheared, EngineError> {
    let strain_per_step = params.shear.rate * params.derived().dt;
    let steps = (strain / strain_per_step).round() as u64;
    let every = ((every / strain_per_step).round() as u64).max(1);
    sheared_steps(params, start, steps, every, threads)
}

/// [`sheared_series`] counted in steps: `steps` steps from `start` (at any
/// step: its clock goes on, so `start.step * dt` must be its time under
/// the time step of `params`), a series row every `every` steps.
pub fn sheared_steps(
    params: &Params,
    start: &State,
    steps: u64,
    every: u64,
    threads: usize,
) -> Result<Sheared, EngineError> {
    on_threads(threads, || {
        cg_model::with_drive!(params, |drive| shear_with(
            params,
            start,
            steps,
            every.max(1),
            &drive
        ))
    })
}

fn shear_with<D: Drive>(
    params: &Params,
    start: &State,
    total: u64,
    every: u64,
    drive: &D,
) -> Result<Sheared, EngineError> {
    let d = params.derived();
    let mut state = start.clone();
    state.dt = d.dt;
    let model = params.contact_model();
    let guard = Guard::unvalidated(params, state.sim_box.ly);
    let mut stepper = Stepper::for_params(&mut state, params);
    let f0 = stepper.start_forces(&mut state, &model, drive);
    let mut energy = EnergyAccount::start(Powers::of(&f0, drive, params.shear.rate));
    let builds = stepper.list.builds();
    let mut rows = Vec::new();
    let t = Instant::now();
    for k in 1..=total {
        let observe = k % every == 0;
        let f = stepper.step(&mut state, &model, drive, observe);
        energy.add(state.dt, Powers::of(&f, drive, params.shear.rate));
        let row = observe.then(|| SeriesRow::measure(&state, drive, &f, &energy));
        guard
            .check(f.max_overlap, row.as_ref())
            .map_err(|reason| unstable(&state, reason))?;
        rows.extend(row);
    }
    Ok(Sheared {
        rows,
        seconds: t.elapsed().as_secs_f64(),
        steps: total,
        builds: stepper.list.builds() - builds,
        end: state,
    })
}
