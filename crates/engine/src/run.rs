//! The run driver: prepare, shear, observe, write, checkpoint, guard.
//!
//! A run lives in one folder:
//!
//! | file | what |
//! |---|---|
//! | `run.toml` | the resolved parameters |
//! | `run.parquet/` | particle snapshots, one part per snapshot |
//! | `contacts.parquet/` | contact snapshots, one part per snapshot |
//! | `series.parquet/` | global time series, one part per snapshot interval |
//! | `checkpoint.bin` | the exact state at the last snapshot |
//! | `status.json` | running / finished / failed, with the last message |
//! | `run.lock` | the advisory lock of the process writing the run |
//!
//! At every snapshot the driver writes the three parts, rebuilds the
//! neighbour list (so the resumed run, which must rebuild, sees the very same
//! list) and then the checkpoint. A run killed at any moment therefore leaves
//! whole parts up to its last snapshot and a checkpoint at or just before it;
//! resuming deletes any part past the checkpoint and recomputes it, bit for
//! bit.

use std::fs;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use arrow_array::RecordBatch;

use crate::error::EngineError;
use crate::guard::Guard;
use crate::integrate::{Stepper, Timers};
use crate::prepare;
use crate::threads::on_threads;
use cg_format::FormatError;
use cg_format::checkpoint::{self, Header};
use cg_format::files;
use cg_format::lock::RunLock;
use cg_format::output::{BackgroundWriter, Digests, PartWriter, Task};
use cg_format::schema;
use cg_format::status::{Phase, Status};
use cg_model::ModelError;
use cg_model::cadence::Cadence;
use cg_model::contact::LinearSpringDashpot;
use cg_model::drive::Drive;
use cg_model::observe::{EnergyAccount, Powers, SeriesRow};
use cg_model::params::{Params, Valid};
use cg_model::protocol::Protocol;
use cg_model::servo::{PressureServo, RateServo};
use cg_model::state::State;

/// Progress of a run, handed to the monitor a few times a second.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// Current stage.
    pub phase: Phase,
    /// Fraction of the stage done, in [0, 1].
    pub fraction: f64,
    /// Shear strain reached.
    pub strain: f64,
    /// Shear strain to reach.
    pub strain_total: f64,
    /// Time steps per second of wall time over the last interval.
    pub steps_per_second: f64,
}

/// What a run invocation did.
#[derive(Debug, Clone, PartialEq)]
pub struct RunReport {
    /// The run folder.
    pub dir: PathBuf,
    /// Whether the run reached its final strain (false: stopped early by
    /// the monitor, resumable).
    pub finished: bool,
    /// Particles.
    pub n: usize,
    /// Shear steps taken by this invocation.
    pub steps: u64,
    /// Strain reached.
    pub strain: f64,
    /// Wall time of the shear stage (preparation excluded).
    pub wall: Duration,
    /// Wall time of the preparation.
    pub prepare_wall: Duration,
    /// Stage timers of the shear stage.
    pub timers: Timers,
    /// Wall time spent writing files.
    pub output: Duration,
    /// Neighbour-list builds during the shear stage.
    pub list_builds: u64,
    /// Bytes of state and scratch per particle.
    pub bytes_per_particle: f64,
    /// What the user should know about how the run went (an extension that
    /// is not bitwise a longer run, say).
    pub notes: Vec<String>,
}

impl RunReport {
    /// Particle-steps per second of the shear stage.
    pub fn particle_steps_per_second(&self) -> f64 {
        self.n as f64 * self.steps as f64 / self.wall.as_secs_f64().max(1e-9)
    }
}

/// Whether a run should go on, as the monitor sees it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Control {
    /// Keep running.
    Continue,
    /// Stop now, leaving the run as a kill would (resumable from its last
    /// snapshot).
    Stop,
}

/// Receives progress reports (a progress bar, a log line, nothing) and may
/// ask the run to stop.
pub type Monitor<'a> = dyn FnMut(&Progress) -> Control + Send + 'a;

/// Start a new run in `dir` (which must not hold one) and carry it to the
/// end. `threads = 0` uses every core.
pub fn start(
    params: &Params,
    dir: &Path,
    threads: usize,
    monitor: &mut Monitor<'_>,
) -> Result<RunReport, EngineError> {
    let params = &params.validate()?;
    crate::limits::check_memory(
        params.system.n as f64 * crate::limits::RUN_BYTES_PER_PARTICLE,
        "system.n",
        params.system.n,
    )?;
    let ckpt = dir.join(files::CHECKPOINT);
    if ckpt.exists() {
        let message = if checkpoint::read(&ckpt).is_ok() {
            format!(
                "already holds a run: resume it with `cg run --resume {}`, or choose another --out",
                dir.display()
            )
        } else {
            format!(
                "already holds a run whose checkpoint cannot be read, so it cannot be resumed \
                 (`cg check {}` says what is damaged): choose another --out",
                dir.display()
            )
        };
        return Err(FormatError::Output {
            path: dir.to_path_buf(),
            message,
        }
        .into());
    }
    if dir.exists() && !dir.is_dir() {
        return Err(FormatError::Output {
            path: dir.to_path_buf(),
            message: "is a file, not a folder: give --out a folder (new or empty) for the run"
                .into(),
        }
        .into());
    }
    if cg_format::files::is_sweep_folder(dir) {
        return Err(FormatError::Output {
            path: dir.to_path_buf(),
            message: "is a sweep folder or one of its figures or slurm folders: give the run a folder of its own"
                .into(),
        }.into());
    }
    fs::create_dir_all(dir).map_err(|e| FormatError::io(dir, e))?;
    let _lock = RunLock::acquire(dir)?;
    // a folder without a checkpoint holds nothing to keep when it was
    // killed during its preparation or before its first checkpoint (part 0
    // at most); more parts mean the checkpoint was lost, not never written
    for table in files::TABLES {
        let later = fs::read_dir(dir.join(table))
            .into_iter()
            .flatten()
            .flatten()
            .filter_map(|e| cg_format::output::part_index(&e.file_name().to_string_lossy()))
            .filter(|&k| k > 0)
            .count();
        if later > 0 {
            return Err(FormatError::Output {
                path: dir.to_path_buf(),
                message: format!(
                    "holds {} snapshots in {table} but no checkpoint.bin: the run can be read but not resumed or \
                     started again here; give another --out, or delete the folder to run it again",
                    later + 1
                ),
            }.into());
        }
    }
    for table in files::TABLES {
        let t = dir.join(table);
        if t.exists() {
            PartWriter::create(&t, Vec::new())?.truncate(0)?;
        }
    }
    cg_format::atomic::write(&dir.join(files::CONFIG), params.to_toml().as_bytes())?;
    on_threads(threads, || {
        let t = Instant::now();
        Status {
            phase: Phase::Preparing,
            step: 0,
            total_steps: Cadence::of(params).total,
            strain: 0.0,
            strain_total: params.shear.strain,
            message: None,
        }
        .write(dir)?;
        let summed_offset = params.prepare.from.is_some();
        let continued = params
            .prepare
            .from
            .as_deref()
            // a relative source is read from this run's folder (a chained
            // sweep's points name the point before as `../<name>`)
            .map(|source| prepare::continued(params, &dir.join(source)));
        let (state, protocol) = match continued {
            Some(c) => c?,
            None => prepare::ready_to_shear(params, |f| {
                cg_format::fault::point("prepare", || format!("{:.0} % prepared", 100.0 * f));
                // the packing is not saved until it is done: a stop waits
                let _ = monitor(&Progress {
                    phase: Phase::Preparing,
                    fraction: f,
                    strain: 0.0,
                    strain_total: params.shear.strain,
                    steps_per_second: 0.0,
                });
            })?,
        };
        let prepare_wall = t.elapsed();
        let origin = Origin {
            params: params.clone(),
            protocol,
            state,
            next_part: 0,
            list_builds: 0,
            energy: EnergyAccount::default(),
            digests: Digests::new(),
            box_rate: 0.0,
            summed_offset,
        };
        let mut report = cg_model::with_drive!(params, |drive| fresh(origin, dir, drive, monitor))?;
        report.prepare_wall = prepare_wall;
        Ok(report)
    })
}

fn fresh<D: Drive>(
    origin: Origin,
    dir: &Path,
    drive: D,
    monitor: &mut Monitor<'_>,
) -> Result<RunReport, EngineError> {
    let mut runner = Runner::new(origin, dir, drive)?;
    runner.start_forces();
    runner.snapshot()?;
    runner.shear(monitor)
}

/// Continue the run in `dir` from its checkpoint to the end; with
/// `extend_to`, to that total strain instead of the one it was started
/// with (a finished run then goes on). An extended run is bitwise the run
/// that would have been started with the larger strain when its last
/// snapshot lies on that run's snapshot grid (a strain that is a multiple
/// of `output.snapshot_every`); otherwise it differs by the extra snapshot
/// and list rebuild at the old end, and the report says so.
pub fn resume(
    dir: &Path,
    threads: usize,
    extend_to: Option<f64>,
    monitor: &mut Monitor<'_>,
) -> Result<RunReport, EngineError> {
    if dir.exists() {
        files::expect(dir, files::Kind::Other)?;
    }
    let path = dir.join(files::CHECKPOINT);
    if !path.exists() {
        let config = dir.join(files::CONFIG);
        if !config.exists() {
            return Err(FormatError::Output {
                path: dir.to_path_buf(),
                message: "has no checkpoint.bin to resume from and no run.toml (start a run with `cg run --out`)"
                    .into(),
            }.into());
        }
        // killed before its first checkpoint: nothing was kept, so it starts
        // again from its own parameters
        let text = cg_format::atomic::text_of(&config)?;
        let mut params =
            Params::from_toml(&text).map_err(|e| FormatError::format(&config, e.to_string()))?;
        if let Some(strain) = extend_to {
            params.shear.strain = strain;
        }
        let mut report = start(&params, dir, threads, monitor)?;
        report.notes.push(
            "the run had no checkpoint (it was stopped during its preparation or before its first snapshot): \
             it started again from run.toml"
                .into(),
        );
        return Ok(report);
    }
    let _lock = RunLock::acquire(dir)?;
    let (mut header, state) = checkpoint::read(&path)?;
    cg_format::read::check_copy(dir, &header.params, &path)?;
    let mut params = header.params.validate()?;
    check_kept(dir, header.next_part)?;
    let mut notes = Vec::new();
    let pending = cg_format::read::pending_extension(dir, &header.params);
    if let (None, Some(s)) = (extend_to, pending) {
        notes.push(format!(
            "run.toml asks for strain {s}: an extension stopped before its first checkpoint, completed now"
        ));
    }
    let extend_to = extend_to.or(pending);
    if let Some(strain) = extend_to.filter(|&s| s != header.params.shear.strain) {
        let reached = state.strain();
        let old_end = Cadence::of(&params).total;
        if !(strain.is_finite() && strain >= header.params.shear.strain.min(reached)) {
            return Err(ModelError::InvalidParam {
                key: "shear.strain".into(),
                value: strain.to_string(),
                reason: format!(
                    "cannot end the run before its checkpoint: it was started for strain {} and its checkpoint \
                     is at {reached:.4}; give a total strain of at least that",
                    header.params.shear.strain
                ),
            }.into());
        }
        header.params.shear.strain = strain;
        params = header.params.validate()?;
        let cadence = Cadence::of(&params);
        if state.step == old_end && state.step < cadence.total && !cadence.is_snapshot(state.step) {
            notes.push(format!(
                "the old end (strain {reached:.4}) is not on the snapshot grid of output.snapshot_every = {}: \
                 the extended run has one extra snapshot and list rebuild there, so it is not bitwise the run \
                 started with --strain {strain}",
                header.params.output.snapshot_every
            ));
        }
        cg_format::atomic::write(&dir.join(files::CONFIG), header.params.to_toml().as_bytes())?;
    }
    let origin = Origin {
        params,
        protocol: header.protocol,
        state,
        next_part: header.next_part,
        list_builds: header.list_builds,
        energy: header.energy,
        digests: header.digests,
        box_rate: header.box_rate,
        summed_offset: header.summed_offset,
    };
    let mut report = on_threads(threads, || {
        cg_model::with_drive!(&origin.params, |drive| resumed(origin, dir, drive, monitor))
    })?;
    report.notes.splice(0..0, notes);
    Ok(report)
}

/// Refuse to resume the run in `dir` unless its checkpoint is its own and
/// the `next_part` parts it counts on are all there, whole and in order;
/// the rest is rewritten by the resume (status, parts past the checkpoint)
/// or checked apart (run.toml). Nothing is changed before this passes.
fn check_kept(dir: &Path, next_part: u64) -> Result<(), EngineError> {
    let check = cg_format::folder::check(dir, cg_format::folder::Depth::Quick)?;
    let kept = |p: &Path| {
        p == dir.join(files::CHECKPOINT)
            || files::TABLES.iter().any(|t| p.starts_with(dir.join(t)))
                && p.file_name()
                    .and_then(|n| cg_format::output::part_index(&n.to_string_lossy()))
                    .is_none_or(|k| k < next_part)
    };
    // a link anywhere would take a write of the resume elsewhere
    let link = |p: &Path| fs::symlink_metadata(p).is_ok_and(|m| m.file_type().is_symlink());
    match check.damaged().find(|f| kept(&f.path) || link(&f.path)) {
        Some(f) => Err(FormatError::format(
            &f.path,
            format!(
                "{}; resuming would build on it, so the run was left as it is",
                f.what
            ),
        )
        .into()),
        None => Ok(()),
    }
}

fn resumed<D: Drive>(
    origin: Origin,
    dir: &Path,
    drive: D,
    monitor: &mut Monitor<'_>,
) -> Result<RunReport, EngineError> {
    let next_part = origin.next_part;
    let mut runner = Runner::new(origin, dir, drive)?;
    cg_format::atomic::remove_temporaries(dir)?;
    for w in runner.writers() {
        w.truncate(next_part)?;
    }
    if runner.state.step < runner.cadence.total {
        runner.status(Phase::Shearing, None).write(dir)?;
    }
    runner.shear(monitor)
}

/// Where a run's shear starts from, fresh or resumed: the same start-up
/// for both.
struct Origin {
    params: Valid,
    protocol: Protocol,
    /// The packing: the prepared one at step 0, or the checkpoint's.
    state: State,
    /// Parts each table holds already.
    next_part: u64,
    /// Neighbour-list builds so far (the count goes on across a resume).
    list_builds: u64,
    energy: EnergyAccount,
    /// The digests of the parts written so far.
    digests: Digests,
    /// The pressure servo's rate for the next step (0 at fixed volume).
    box_rate: f64,
    /// Whether the offset is summed step by step whatever the servos do
    /// (a run started from another's state).
    summed_offset: bool,
}

struct Runner<D: Drive> {
    params: Valid,
    protocol: Protocol,
    dir: PathBuf,
    drive: D,
    model: LinearSpringDashpot,
    state: State,
    stepper: Stepper,
    particles: PartWriter,
    contacts: PartWriter,
    series: PartWriter,
    next_part: u64,
    builds_before: u64,
    pending: Vec<SeriesRow>,
    cadence: Cadence,
    output: Duration,
    writer: BackgroundWriter,
    /// The digests of the parts written so far, filled in by the writer
    /// thread's part tasks and read by its checkpoint task, which runs
    /// after them.
    digests: Arc<Mutex<Digests>>,
    guard: Guard,
    energy: EnergyAccount,
    /// The pressure control, if the run has one.
    servo: Option<PressureServo>,
    /// The shear-stress control, if the run has one.
    rate_servo: Option<RateServo>,
    /// The servo's `d ln L_y / dt` for the next step, 1/time.
    box_rate: f64,
    /// The lowest box height the neighbour search allows, length units.
    min_height: f64,
}

impl<D: Drive> Runner<D> {
    fn new(origin: Origin, dir: &Path, drive: D) -> Result<Self, EngineError> {
        let Origin {
            params,
            protocol,
            mut state,
            next_part,
            list_builds: builds,
            energy,
            mut digests,
            box_rate,
            summed_offset,
        } = origin;
        let model = params.contact_model();
        let meta = |kind: &str| schema::metadata(kind, &params, &protocol);
        let particles = PartWriter::create(dir.join(files::PARTICLES), meta("particles"))?;
        let contacts = PartWriter::create(dir.join(files::CONTACTS), meta("contacts"))?;
        let series = PartWriter::create(dir.join(files::SERIES), meta("series"))?;
        let mut stepper = Stepper::for_params(&mut state, &params);
        stepper.list.set_build_count(builds);
        let servo = PressureServo::of(&params);
        let rate_servo = RateServo::of(&params);
        stepper.moving_box = servo.is_some() || rate_servo.is_some() || summed_offset;
        let guard = Guard::new(&params, state.sim_box.ly);
        let d = params.derived();
        Ok(Self {
            servo,
            rate_servo,
            box_rate,
            min_height: 2.0 * (2.0 * d.r_max + params.numerics.skin),
            cadence: Cadence::of(&params),
            params,
            protocol,
            dir: dir.to_path_buf(),
            drive,
            model,
            state,
            stepper,
            particles,
            contacts,
            series,
            next_part,
            builds_before: builds,
            pending: Vec::new(),
            output: Duration::ZERO,
            writer: BackgroundWriter::spawn(),
            digests: {
                for d in digests.values_mut() {
                    d.truncate(next_part as usize);
                }
                Arc::new(Mutex::new(digests))
            },
            guard,
            energy,
        })
    }

    fn writers(&self) -> [&PartWriter; 3] {
        [&self.particles, &self.contacts, &self.series]
    }

    /// Forces and the first series row of a fresh start.
    fn start_forces(&mut self) {
        let forces = self
            .stepper
            .start_forces(&mut self.state, &self.model, &self.drive);
        self.energy = EnergyAccount::start(Powers::of(
            &forces,
            &self.drive,
            self.state.sim_box.shear_rate,
        ));
        let row = SeriesRow::measure(&self.state, &self.drive, &forces, &self.energy);
        if let Some(servo) = self.servo {
            self.box_rate = servo.rate(row.pressure());
        }
        self.pending.push(row);
    }

    fn status(&self, phase: Phase, message: Option<String>) -> Status {
        Status {
            phase,
            step: self.state.step,
            total_steps: self.cadence.total,
            strain: self.state.strain(),
            strain_total: self.params.shear.strain,
            message,
        }
    }

    /// Write the three parts, rebuild the list, checkpoint.
    /// Hand the three parts, the checkpoint and the status to the writer
    /// thread; rebuild the list first (the resumed run must rebuild, so the
    /// uninterrupted one does too, at the same step).
    fn snapshot(&mut self) -> Result<(), EngineError> {
        let t = Instant::now();
        let part = self.next_part;
        // contacts in the slot order of the last force evaluation, then the
        // rebuild (which folds positions into the box and re-sorts), then
        // the particles as folded
        let contacts = self.params.output.contacts.then(|| {
            let c = self.stepper.contacts(&self.state, &self.model, &self.drive);
            schema::contact_batch(&self.state, &c)
        });
        self.stepper.rebuild(&mut self.state, &self.drive);
        let particles = schema::particle_batch(&self.state, &self.drive);
        let series = schema::series_batch(&self.pending);
        self.pending.clear();
        self.next_part += 1;
        let header = Header {
            params: self.params.params().clone(),
            protocol: self.protocol.clone(),
            step: self.state.step,
            dt: self.state.dt,
            sim_box: self.state.sim_box,
            crossing_momentum: self.state.crossing_momentum,
            clock: self.state.clock,
            energy: self.energy,
            next_part: self.next_part,
            list_builds: self.stepper.list.builds(),
            digests: Digests::new(),
            n: self.state.particles.len(),
            box_rate: self.box_rate,
            summed_offset: self.stepper.moving_box,
        };
        let state = self.state.clone();
        let (ckpt, dir) = (self.dir.join(files::CHECKPOINT), self.dir.clone());
        let status = self.status(Phase::Shearing, None);
        let write = |w: &PartWriter, batch: RecordBatch| -> Task {
            let (w, digests) = (w.clone(), Arc::clone(&self.digests));
            Box::new(move || {
                let d = w.write(part, &batch)?;
                let table = w
                    .dir()
                    .file_name()
                    .expect("a table folder")
                    .to_string_lossy();
                let mut all = digests.lock().expect("no writer panicked");
                let list = all.entry(table.into_owned()).or_default();
                list.truncate(part as usize);
                list.push(d);
                Ok(())
            })
        };
        let mut tasks: Vec<Task> = vec![write(&self.particles, particles)];
        if let Some(batch) = contacts {
            tasks.push(write(&self.contacts, batch));
        }
        tasks.push(write(&self.series, series));
        let digests = Arc::clone(&self.digests);
        tasks.push(Box::new(move || {
            let mut header = header;
            header.digests = digests.lock().expect("no writer panicked").clone();
            checkpoint::write(&ckpt, &header, &state)
        }));
        tasks.push(Box::new(move || status.write(&dir)));
        self.writer.submit(tasks)?;
        self.output += t.elapsed();
        Ok(())
    }

    fn fail(&mut self, reason: String) -> EngineError {
        // everything queued first, then the rows that show what went wrong;
        // the parts before stay valid
        let _ = self.writer.finish();
        if !self.pending.is_empty() {
            let _ = self
                .series
                .write(self.next_part, &schema::series_batch(&self.pending));
        }
        let err = EngineError::Unstable {
            step: self.state.step,
            strain: self.state.strain(),
            reason,
        };
        let _ = self
            .status(Phase::Failed, Some(err.to_string()))
            .write(&self.dir);
        err
    }

    /// Record in `status.json` that writing failed (a full disk, say), if
    /// that small write still goes through; the parts and the checkpoint
    /// before stay valid, so the run resumes once there is room.
    fn write_failed(&mut self, e: EngineError) -> EngineError {
        let _ = self.writer.finish();
        let _ = self
            .status(
                Phase::Failed,
                Some(format!(
                    "{e} (the run resumes from its last checkpoint once this is fixed)"
                )),
            )
            .write(&self.dir);
        e
    }

    fn shear(&mut self, monitor: &mut Monitor<'_>) -> Result<RunReport, EngineError> {
        let t0 = Instant::now();
        let first = self.state.step;
        let timers_before = self.stepper.timers;
        let mut last_report = (Instant::now(), first);
        while self.state.step < self.cadence.total {
            let next = self.state.step + 1;
            let record = self.cadence.is_series(next);
            if self.servo.is_some() {
                self.move_box()?;
            }
            // the servos read the stress of every step
            let observe = record || self.servo.is_some() || self.rate_servo.is_some();
            let s = self
                .stepper
                .step(&mut self.state, &self.model, &self.drive, observe);
            self.energy.add(
                self.state.dt,
                Powers::of(&s, &self.drive, self.state.sim_box.shear_rate),
            );
            let row = observe.then(|| {
                let t = Instant::now();
                let r = SeriesRow::measure(&self.state, &self.drive, &s, &self.energy);
                self.stepper.timers.observe += t.elapsed();
                r
            });
            self.guard
                .check(s.max_overlap, row.as_ref())
                .map_err(|reason| self.fail(reason))?;
            if let (Some(servo), Some(r)) = (self.servo, &row) {
                self.box_rate = servo.rate(r.pressure());
            }
            if let (Some(servo), Some(r)) = (self.rate_servo, &row) {
                let b = self.state.sim_box;
                let rate = servo.next_rate(b.shear_rate, r.shear_stress(), self.state.dt);
                self.energy.control_work +=
                    self.stepper
                        .set_shear_rate(&mut self.state, rate, &self.drive);
                self.guard.follow(rate, b.ly);
            }
            if let Some(r) = row.filter(|_| record) {
                self.pending.push(r);
            }
            if self.cadence.is_snapshot(next) {
                self.snapshot().map_err(|e| self.write_failed(e))?;
            }
            if next.is_multiple_of(64) {
                let (t, s0) = last_report;
                let dt = t.elapsed().as_secs_f64();
                if dt > 0.2 {
                    let control = monitor(&Progress {
                        phase: Phase::Shearing,
                        fraction: next as f64 / self.cadence.total.max(1) as f64,
                        strain: self.state.strain(),
                        strain_total: self.params.shear.strain,
                        steps_per_second: (next - s0) as f64 / dt,
                    });
                    if control == Control::Stop {
                        self.writer
                            .finish()
                            .map_err(|e| self.write_failed(e.into()))?;
                        return Ok(self.report(t0, first, timers_before, false));
                    }
                    last_report = (Instant::now(), next);
                }
            }
        }
        let t = Instant::now();
        self.writer
            .finish()
            .map_err(|e| self.write_failed(e.into()))?;
        self.output += t.elapsed();
        self.status(Phase::Finished, None).write(&self.dir)?;
        let _ = monitor(&Progress {
            phase: Phase::Finished,
            fraction: 1.0,
            strain: self.state.strain(),
            strain_total: self.params.shear.strain,
            steps_per_second: 0.0,
        });
        Ok(self.report(t0, first, timers_before, true))
    }

    /// Stretch the box height by the servo's rate over one step; stop the
    /// run where the box would grow too flat for the neighbour search.
    fn move_box(&mut self) -> Result<(), EngineError> {
        let f = PressureServo::stretch(self.box_rate, self.state.dt);
        if self.state.sim_box.ly * f < self.min_height {
            let message = format!(
                "the pressure control squeezed the box height to {:.3}, under twice the neighbour cutoff \
                 ({:.3}): shear.pressure = {} packs these particles denser than this box can hold; use more \
                 particles (system.n) or a lower pressure",
                self.state.sim_box.ly, self.min_height, self.params.shear.pressure
            );
            return Err(self.fail(message));
        }
        let work = self.stepper.stretch_y(&mut self.state, f, &self.drive);
        self.energy.control_work += work;
        Ok(())
    }

    fn report(&self, t0: Instant, first: u64, timers_before: Timers, finished: bool) -> RunReport {
        let mut timers = self.stepper.timers;
        timers.integrate -= timers_before.integrate;
        timers.broad_phase -= timers_before.broad_phase;
        timers.narrow_phase -= timers_before.narrow_phase;
        timers.observe -= timers_before.observe;
        let n = self.state.particles.len();
        RunReport {
            dir: self.dir.clone(),
            finished,
            n,
            steps: self.state.step - first,
            strain: self.state.strain(),
            wall: t0.elapsed(),
            prepare_wall: Duration::ZERO,
            timers,
            output: self.output,
            list_builds: self.stepper.list.builds() - self.builds_before,
            bytes_per_particle: bytes_per_particle(&self.state, &self.stepper),
            notes: Vec::new(),
        }
    }
}

/// Bytes of particle state and step scratch per particle.
pub fn bytes_per_particle(state: &State, stepper: &Stepper) -> f64 {
    let p = &state.particles;
    let state_bytes = p.id.capacity() * 4
        + (p.radius.capacity() + p.mass.capacity() + p.inv_mass.capacity()) * 8
        + (p.pos.capacity() + p.vel.capacity() + p.acc.capacity()) * 24;
    (state_bytes + stepper.bytes()) as f64 / p.len().max(1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn snapshots_fall_on_their_strains_and_at_the_end() {
        let mut p = Params::default();
        p.shear.rate = 0.2;
        p.shear.strain = 1.0;
        p.output.snapshot_every = 0.25;
        let c = Cadence::of(&p.validate().unwrap());
        let snaps: Vec<u64> = (1..=c.total).filter(|&k| c.is_snapshot(k)).collect();
        assert_eq!(snaps.len(), 4, "{snaps:?} of {c:?}");
        assert_eq!(*snaps.last().unwrap(), c.total);
        let strain_per_step = p.shear.rate * p.derived().dt;
        for (k, s) in snaps.iter().enumerate() {
            // within half a step of the requested strain
            assert!(
                (*s as f64 * strain_per_step - 0.25 * (k + 1) as f64).abs()
                    <= 0.5 * strain_per_step + 1e-12
            );
        }
        assert!(snaps.iter().all(|&k| c.is_series(k)));
    }
}
