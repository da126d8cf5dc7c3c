//! Physics and file-level tests of the simulator: conservation laws,
//! convergence order, determinism, resume, and the files a run leaves.

use std::path::Path;

use cg_engine::integrate::Stepper;
use cg_engine::prepare;
use cg_engine::run::{self, Control};
use cg_format::lock::RunLock;
use cg_format::read::{read_contacts, read_snapshots, read_table};
use cg_format::status::{Phase, Status};
use cg_model::drag::Drag;
use cg_model::drive::{AffineDrive, BoundaryDrive, Drive};
use cg_model::observe::SeriesRow;
use cg_model::params::Control as BoxControl;
use cg_model::params::{AffineDashpot, DriveKind, Precision};
use cg_model::rng::Rng;
use cg_model::{Params, State};
use glam::DVec3;

fn small(n: usize, phi: f64, rate: f64) -> Params {
    let mut p = Params::default();
    p.system.n = n;
    p.system.phi = phi;
    p.shear.rate = rate;
    p.prepare.relax_time = 5.0;
    p
}

fn continue_always(_: &run::Progress) -> Control {
    Control::Continue
}

/// Total momentum minus what the Lees-Edwards crossings handed out is
/// conserved, under both drives.
#[test]
fn momentum_is_conserved_in_shear() {
    for kind in [DriveKind::Boundary, DriveKind::Affine] {
        let mut p = small(400, 0.6, 0.5);
        p.shear.drive = kind;
        let (mut state, _) = prepare::prepare(&p.validate().unwrap(), |_| {}).unwrap();
        state.sim_box.shear_rate = p.shear.rate;
        let model = p.contact_model();
        let check = |state: &mut State, drive: &dyn Fn(&mut Stepper, &mut State)| {
            let mut stepper = Stepper::for_numerics(state, &p.numerics);
            let p0 = state.momentum();
            let scale = |s: &State| {
                s.particles
                    .mass
                    .iter()
                    .zip(&s.particles.vel)
                    .map(|(m, v)| m * v.length())
                    .sum::<f64>()
            };
            let before = scale(state);
            for _ in 0..3000 {
                drive(&mut stepper, state);
            }
            // under the affine drive the stored velocities start at zero
            let scale = before.max(scale(state));
            let drift = state.momentum() - DVec3::new(state.crossing_momentum, 0.0, 0.0) - p0;
            // Pair forces are exactly antisymmetric; what is left is the
            // round-off of summing and of m * (F / m), about 1e-16 of the
            // momentum scale per step, a random walk over 3000 steps: 1e-11
            // is orders of magnitude above that and orders below any
            // physical leak (a missing image force changes it by O(1)).
            assert!(
                drift.length() < 1e-11 * scale,
                "{kind:?}: drift {drift} vs scale {scale}"
            );
            stepper.list.builds()
        };
        let builds = match kind {
            DriveKind::Boundary => {
                let d = BoundaryDrive::default();
                for (v, x) in state.particles.vel.iter_mut().zip(&state.particles.pos) {
                    *v = d.on_profile(&state.sim_box, x.y);
                }
                check(&mut state, &|st, s| {
                    st.step(s, &model, &d, false);
                })
            }
            DriveKind::Affine => {
                let d = AffineDrive {
                    dashpot: AffineDashpot::Full,
                    drag: Drag::None,
                };
                check(&mut state, &|st, s| {
                    st.step(s, &model, &d, false);
                })
            }
        };
        assert!(builds > 1, "the run should have rebuilt its lists");
        if kind == DriveKind::Boundary {
            assert!(
                state.crossing_momentum != 0.0,
                "particles should have crossed the sheared boundary"
            );
        }
    }
}

/// With e_n = 1 and no shear, energy is conserved with an error that falls
/// as dt^2 (velocity Verlet is second order).
#[test]
fn elastic_energy_error_is_second_order() {
    let mut errors = Vec::new();
    let mut p = small(300, 0.45, 0.1);
    p.contact.restitution = 1.0;
    let (base, _) = prepare::prepare(&p.validate().unwrap(), |_| {}).unwrap();
    for spc in [20.0, 40.0, 80.0] {
        p.numerics.steps_per_contact = spc;
        let mut state = base.clone();
        state.dt = p.validate().unwrap().derived().dt;
        state.sim_box.shear_rate = 0.0;
        let mut rng = Rng::new(4);
        // thermal velocities of 0.05: collisions overlap by ~1 % of a radius
        for v in &mut state.particles.vel {
            *v = 0.05 * DVec3::new(rng.normal(), rng.normal(), rng.normal());
        }
        let model = p.contact_model();
        let drive = BoundaryDrive::default();
        let mut stepper = Stepper::for_numerics(&mut state, &p.numerics);
        let energy = |state: &State, f: &cg_model::contact::ForceSummary| {
            let r = SeriesRow::measure(state, &drive, f, &Default::default());
            r.kinetic_energy + r.elastic_energy
        };
        let f0 = stepper.start_forces(&mut state, &model, &drive);
        let e0 = energy(&state, &f0);
        let t_end = 20.0;
        let steps = (t_end / state.dt).round() as u64;
        let mut worst = 0.0f64;
        let mut contacts = 0;
        for _ in 0..steps {
            let f = stepper.step(&mut state, &model, &drive, true);
            contacts = contacts.max(f.contacts);
            worst = worst.max((energy(&state, &f) - e0).abs() / e0);
        }
        assert!(contacts > 10, "the gas should collide");
        errors.push(worst);
    }
    // Second order: halving dt divides the error by 4. The kink of the
    // linear spring at first touch adds a little higher-order noise, so
    // accept a ratio above 3 (first order would give 2).
    for w in errors.windows(2) {
        assert!(w[0] / w[1] > 3.0, "energy errors {errors:?}");
    }
    assert!(errors[1] < 1e-3, "energy errors {errors:?}");
}

fn run_to_end(p: &Params, dir: &Path, threads: usize) -> run::RunReport {
    run::start(p, dir, threads, &mut continue_always).unwrap()
}

fn bytes_of(dir: &Path, table: &str) -> Vec<Vec<u8>> {
    let mut parts: Vec<_> = std::fs::read_dir(dir.join(table))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    parts.sort();
    parts.iter().map(|p| std::fs::read(p).unwrap()).collect()
}

fn shear_params() -> Params {
    let mut p = small(300, 0.6, 0.2);
    p.shear.strain = 1.0;
    p.output.snapshot_every = 0.25;
    p
}

/// The same parameters and seed give the same files, whatever the thread
/// count; a run stopped mid-way and resumed ends bit for bit the same.
#[test]
fn deterministic_across_threads_and_resume() {
    deterministic(&shear_params());
}

/// Under the servos too, under both drives: the pressure control's rate
/// for the next step and the rate's clock are in the checkpoint; and the
/// box height and the rate do move.
#[test]
fn deterministic_under_the_servos() {
    // the pressure about half the fixed-volume run's, the stress about
    // twice its; the fastest servo the validation allows at rate 0.2
    for (drive, pressure, stress) in [
        (DriveKind::Boundary, Some(500.0), None),
        (DriveKind::Affine, Some(500.0), None),
        (DriveKind::Boundary, None, Some(300.0)),
        (DriveKind::Affine, Some(500.0), Some(300.0)),
    ] {
        let mut p = shear_params();
        p.shear.drive = drive;
        p.shear.servo_strain = 10.0;
        if let Some(target) = pressure {
            p.shear.control = BoxControl::Pressure;
            p.shear.pressure = target;
        }
        p.shear.shear_stress = stress.unwrap_or(0.0);
        let tmp = deterministic(&p);
        let t = read_table(&tmp.path().join("a").join("series.parquet")).unwrap();
        for (column, moves) in [
            ("box_y", pressure.is_some()),
            ("shear_rate", stress.is_some()),
        ] {
            let v = t.f64s(column).unwrap();
            let (first, last) = (v[0], *v.last().unwrap());
            assert_eq!(
                (last / first - 1.0).abs() > 1e-3,
                moves,
                "{drive:?} {pressure:?} {stress:?}: {column} from {first} to {last}"
            );
        }
    }
}

/// A run started from another's last checkpoint (`prepare.from`) begins
/// where that one ended: its first snapshot holds the same particles at
/// the same places with the same lab velocities (the boundary drive keeps
/// them) in the same box and offset, now at another rate; it is as
/// deterministic across threads and through a resume (its offset summed
/// step by step, which the checkpoint records). A source of other
/// particles is refused naming the key.
#[test]
fn a_run_started_from_another_continues_its_state() {
    let tmp = tempfile::tempdir().unwrap();
    let source = tmp.path().join("source");
    run_to_end(&shear_params(), &source, 0);
    let mut p = shear_params();
    p.shear.rate = 0.1;
    p.prepare.from = Some(source.to_string_lossy().into_owned());
    let runs = deterministic(&p);
    let (before, _) = read_snapshots(&source.join("run.parquet")).unwrap();
    let (after, _) = read_snapshots(&runs.path().join("a").join("run.parquet")).unwrap();
    let (end, start) = (before.last().unwrap(), &after[0]);
    assert_ne!(end.sim_box.offset, 0.0);
    assert_eq!(
        (start.sim_box.offset, start.sim_box.ly),
        (end.sim_box.offset, end.sim_box.ly)
    );
    assert_eq!(start.sim_box.shear_rate, 0.1);
    let by_id = |s: &cg_format::read::Snapshot| {
        let mut v: Vec<(u32, DVec3, DVec3)> = (0..s.id.len())
            .map(|k| (s.id[k], s.pos[k], s.vel[k]))
            .collect();
        v.sort_by_key(|x| x.0);
        v
    };
    assert_eq!(by_id(start), by_id(end));
    let mut other = p.clone();
    other.system.seed = 9;
    let e = run::start(&other, &tmp.path().join("x"), 1, &mut continue_always).unwrap_err();
    assert!(e.to_string().contains("system.seed"), "{e}");
}

/// As [`deterministic_across_threads_and_resume`], in mixed precision; and
/// the setting takes effect (the files differ from the f64 run's).
#[test]
fn deterministic_across_threads_and_resume_in_mixed_precision() {
    let mut p = shear_params();
    p.numerics.precision = Precision::Mixed;
    let tmp = deterministic(&p);
    let double = tmp.path().join("double");
    run_to_end(&shear_params(), &double, 1);
    assert_ne!(
        bytes_of(&tmp.path().join("a"), "series.parquet"),
        bytes_of(&double, "series.parquet")
    );
}

/// As [`deterministic_across_threads_and_resume`], with the drag in the
/// local frame (its slab means summed in particle order, recomputed each
/// step, so nothing of them is in the checkpoint); and the frame takes
/// effect (the files differ from the imposed frame's).
#[test]
fn deterministic_across_threads_and_resume_in_the_local_drag_frame() {
    let mut p = shear_params();
    p.shear.background_drag = 50.0;
    p.shear.drag_frame = cg_model::drag::DragFrame::Local;
    let tmp = deterministic(&p);
    let imposed = tmp.path().join("imposed");
    p.shear.drag_frame = cg_model::drag::DragFrame::Imposed;
    run_to_end(&p, &imposed, 1);
    assert_ne!(
        bytes_of(&tmp.path().join("a"), "series.parquet"),
        bytes_of(&imposed, "series.parquet")
    );
}

/// A box of another shape (`system.box_shape`) is prepared in that shape at
/// the volume fraction asked for, without overlaps beyond the guard's, and
/// sheared like a cube: the same files on one and two threads and through a
/// stop and resume, with momentum conserved across its sheared boundary.
#[test]
fn a_box_of_another_shape_is_prepared_and_sheared_like_a_cube() {
    let mut p = shear_params();
    p.system.box_shape = [1.0, 1.6, 0.8];
    let (state, protocol) = prepare::prepare(&p.validate().unwrap(), |_| {}).unwrap();
    let b = state.sim_box;
    // the compression multiplies every side by one factor a step and lands
    // on the target sides: ratios to rounding
    assert!((b.ly / b.lx - 1.6).abs() < 1e-12, "{b:?}");
    assert!((b.lz / b.lx - 0.8).abs() < 1e-12, "{b:?}");
    // phi from the drawn radii, exact but for the volume's rounding
    assert!(
        (state.phi() / p.system.phi - 1.0).abs() < 1e-12,
        "{}",
        state.phi()
    );
    assert!(
        protocol.description.contains("1 : 1.6000 : 0.8000"),
        "{}",
        protocol.description
    );
    let tmp = deterministic(&p);
    // the run's own box kept its shape to the end (a snapshot's box)
    let (snaps, _) =
        cg_format::read::read_snapshots(&tmp.path().join("a").join("run.parquet")).unwrap();
    let last = snaps.last().unwrap();
    assert!((last.sim_box.ly / last.sim_box.lx - 1.6).abs() < 1e-12);
}

/// Run `p` on one and two threads, and stopped and resumed, into a, b and c
/// of the folder returned; assert the three agree to the byte.
fn deterministic(p: &Params) -> tempfile::TempDir {
    let tmp = tempfile::tempdir().unwrap();
    let p = p.clone();
    let a = tmp.path().join("a");
    let b = tmp.path().join("b");
    let c = tmp.path().join("c");
    let ra = run_to_end(&p, &a, 1);
    assert!(ra.finished);
    run_to_end(&p, &b, 2);
    for table in ["run.parquet", "contacts.parquet", "series.parquet"] {
        assert_eq!(
            bytes_of(&a, table),
            bytes_of(&b, table),
            "{table} differs between 1 and 2 threads"
        );
    }
    // stop at the first progress report past a quarter of the strain
    let stopped = run::start(&p, &c, 1, &mut |pr: &run::Progress| {
        if pr.strain > 0.3 {
            Control::Stop
        } else {
            Control::Continue
        }
    })
    .unwrap();
    if stopped.finished {
        // the machine ran the whole thing between two reports; nothing to resume
        return tmp;
    }
    assert_eq!(Status::read(&c).unwrap().phase, Phase::Shearing);
    let resumed = run::resume(&c, 2, None, &mut continue_always).unwrap();
    assert!(resumed.finished);
    for table in ["run.parquet", "contacts.parquet", "series.parquet"] {
        assert_eq!(
            bytes_of(&a, table),
            bytes_of(&c, table),
            "{table} differs after resume"
        );
    }
    assert_eq!(Status::read(&c).unwrap().phase, Phase::Finished);
    tmp
}

/// The files hold the documented columns, one snapshot per part, and the
/// resolved configuration; the series holds the stress it promises.
#[test]
fn files_follow_the_schema() {
    let tmp = tempfile::tempdir().unwrap();
    let p = shear_params();
    let dir = tmp.path().join("r");
    run_to_end(&p, &dir, 0);
    let (snaps, table) = read_snapshots(&dir.join("run.parquet")).unwrap();
    let strains: Vec<f64> = snaps.iter().map(|s| s.strain).collect();
    assert_eq!(
        snaps.len(),
        5,
        "snapshots at strain 0, 0.25, 0.5, 0.75, 1: {strains:?}"
    );
    assert_eq!(table.params().unwrap(), p);
    assert!(table.metadata.contains_key("cg.protocol"));
    let last = snaps.last().unwrap();
    assert!((last.strain - 1.0).abs() < 0.01);
    assert_eq!(last.id, (0..300).collect::<Vec<u32>>());
    for s in &snaps {
        assert!(
            s.pos
                .iter()
                .all(|r| (0.0..s.sim_box.lx).contains(&r.x) && (0.0..s.sim_box.ly).contains(&r.y))
        );
        // the recorded offset is the one the strain implies
        assert!((s.sim_box.offset - s.sim_box.offset_after(s.time)).abs() < 1e-9);
    }
    let contacts = read_contacts(&dir.join("contacts.parquet")).unwrap();
    assert!(
        contacts
            .iter()
            .all(|c| c.i.iter().zip(&c.j).all(|(i, j)| i != j))
    );
    // each contact's force is along its branch vector and repulsive-ish:
    // f x b = 0 for central forces
    for c in &contacts {
        for (f, b) in c.force.iter().zip(&c.branch) {
            assert!(f.cross(*b).length() <= 1e-9 * f.length() * b.length());
        }
    }
    let series = read_table(&dir.join("series.parquet")).unwrap();
    let (pr, sxx, syy, szz) = (
        series.f64s("p").unwrap(),
        series.f64s("sxx").unwrap(),
        series.f64s("syy").unwrap(),
        series.f64s("szz").unwrap(),
    );
    for k in 0..pr.len() {
        assert!((pr[k] - (sxx[k] + syy[k] + szz[k]) / 3.0).abs() <= 1e-12 * pr[k].abs().max(1.0));
    }
    let toml = std::fs::read_to_string(dir.join("run.toml")).unwrap();
    assert_eq!(Params::from_toml(&toml).unwrap(), p);
}

/// Under positive shear the shear stress is positive (tau = -sigma_xy > 0)
/// and the contact virial of the snapshot matches the series.
#[test]
fn shear_stress_sign_and_virial_consistency() {
    let tmp = tempfile::tempdir().unwrap();
    let mut p = shear_params();
    p.shear.strain = 2.0;
    let dir = tmp.path().join("r");
    run_to_end(&p, &dir, 0);
    let series = read_table(&dir.join("series.parquet")).unwrap();
    let (strain, tau) = (series.f64s("strain").unwrap(), series.f64s("tau").unwrap());
    let late: Vec<f64> = strain
        .iter()
        .zip(&tau)
        .filter(|(s, _)| **s > 1.0)
        .map(|(_, t)| *t)
        .collect();
    let mean = late.iter().sum::<f64>() / late.len() as f64;
    assert!(
        mean > 0.0,
        "mean tau {mean} should be positive under positive shear"
    );
    // the contact stress of the last snapshot, recomputed from the contact
    // file, equals the series row of the same step to round-off
    let contacts = read_contacts(&dir.join("contacts.parquet")).unwrap();
    let (snaps, _) = read_snapshots(&dir.join("run.parquet")).unwrap();
    let (c, s) = (contacts.last().unwrap(), snaps.last().unwrap());
    assert_eq!(c.step, s.step);
    let sxy: f64 = c
        .force
        .iter()
        .zip(&c.branch)
        .map(|(f, b)| f.x * b.y)
        .sum::<f64>()
        / s.sim_box.volume();
    let steps = series.i64s("step").unwrap();
    let row = steps.iter().position(|&k| k == s.step).unwrap();
    let sxy_series = series.f64s("sxy_con").unwrap()[row];
    assert!(
        (sxy - sxy_series).abs() <= 1e-9 * sxy.abs().max(1e-6),
        "{sxy} vs {sxy_series}"
    );
}

/// A run refuses to overwrite an existing one, and a resume of a finished
/// run has nothing left to do.
#[test]
fn existing_runs_are_not_overwritten() {
    let tmp = tempfile::tempdir().unwrap();
    let p = shear_params();
    let dir = tmp.path().join("r");
    run_to_end(&p, &dir, 0);
    let before = bytes_of(&dir, "run.parquet");
    let e = run::start(&p, &dir, 0, &mut continue_always).unwrap_err();
    assert!(e.to_string().contains("already holds a run"), "{e}");
    assert_eq!(before, bytes_of(&dir, "run.parquet"));
    let r = run::resume(&dir, 0, None, &mut continue_always).unwrap();
    assert_eq!(r.steps, 0);
}

/// Guards: an overlap beyond the limit stops the run with a message naming
/// the parameter, and the files written before stay readable.
#[test]
fn overlap_guard_stops_with_a_clear_message() {
    let tmp = tempfile::tempdir().unwrap();
    // at shear rate 20 collisions at ~40 length/time overlap by several radii
    let mut p = small(300, 0.62, 20.0);
    p.shear.strain = 20.0;
    p.output.snapshot_every = 1.0;
    p.output.series_every = 0.5;
    let dir = tmp.path().join("r");
    let e = run::start(&p, &dir, 0, &mut continue_always).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("numerics.max_overlap") && msg.contains("shear.rate"),
        "{msg}"
    );
    let status = Status::read(&dir).unwrap();
    assert_eq!(status.phase, Phase::Failed);
    read_snapshots(&dir.join("run.parquet")).unwrap();
    read_table(&dir.join("series.parquet")).unwrap();
}

/// A corrupted checkpoint is refused with a message, not a panic.
#[test]
fn damaged_checkpoint_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let p = shear_params();
    let dir = tmp.path().join("r");
    run_to_end(&p, &dir, 0);
    let ck = dir.join("checkpoint.bin");
    let mut bytes = std::fs::read(&ck).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0xff;
    std::fs::write(&ck, &bytes).unwrap();
    let e = run::resume(&dir, 0, None, &mut continue_always).unwrap_err();
    assert!(e.to_string().contains("checksum"), "{e}");
    std::fs::write(&ck, &bytes[..100]).unwrap();
    assert!(run::resume(&dir, 0, None, &mut continue_always).is_err());
}

/// Read every column of a table as floats (the integer `step` too), for
/// comparing the data of two runs whose metadata differ.
fn columns_of(dir: &Path, table: &str) -> Vec<(String, Vec<f64>)> {
    let t = read_table(&dir.join(table)).unwrap();
    let schema = t.batches[0].schema();
    schema
        .fields()
        .iter()
        .map(|f| {
            let name = f.name().clone();
            let v = match f.data_type() {
                arrow_schema::DataType::Float64 => t.f64s(&name).unwrap(),
                arrow_schema::DataType::Int64 => {
                    t.i64s(&name).unwrap().iter().map(|&x| x as f64).collect()
                }
                _ => t.u32s(&name).unwrap().iter().map(|&x| x as f64).collect(),
            };
            (name, v)
        })
        .collect()
}

/// A finished run extended to a larger strain is, column by column and bit
/// by bit, the run started with that strain (the old end lies on the
/// snapshot grid); the new strain becomes the run's configuration.
#[test]
fn an_extended_run_is_the_longer_run() {
    let tmp = tempfile::tempdir().unwrap();
    let mut long = shear_params();
    long.shear.strain = 2.0;
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    run_to_end(&long, &a, 1);
    run_to_end(&shear_params(), &b, 2);
    let e = run::resume(&b, 1, Some(0.5), &mut continue_always).unwrap_err();
    assert!(e.to_string().contains("shear.strain"), "{e}");
    let r = run::resume(&b, 1, Some(2.0), &mut continue_always).unwrap();
    assert!(r.finished && r.steps > 0 && r.notes.is_empty(), "{r:?}");
    for table in ["run.parquet", "contacts.parquet", "series.parquet"] {
        let (ca, cb) = (columns_of(&a, table), columns_of(&b, table));
        assert_eq!(ca.len(), cb.len());
        for ((name, x), (_, y)) in ca.iter().zip(&cb) {
            assert!(
                x.len() == y.len() && x.iter().zip(y).all(|(u, v)| u.to_bits() == v.to_bits()),
                "{table}: column {name} differs after the extension"
            );
        }
    }
    let toml = std::fs::read_to_string(b.join("run.toml")).unwrap();
    assert_eq!(Params::from_toml(&toml).unwrap(), long);
    assert_eq!(Status::read(&b).unwrap().strain_total, 2.0);

    // an extension killed after it rewrote run.toml and before its first
    // checkpoint: a plain resume completes it, and says so
    let c = tmp.path().join("c");
    run_to_end(&shear_params(), &c, 1);
    std::fs::write(c.join("run.toml"), long.to_toml()).unwrap();
    let check = cg_format::folder::check(&c, cg_format::folder::Depth::Quick).unwrap();
    assert!(check.damaged().next().is_none(), "{check:?}");
    let r = run::resume(&c, 1, None, &mut continue_always).unwrap();
    assert!(
        r.finished && r.notes.iter().any(|n| n.contains("extension")),
        "{r:?}"
    );
    let bits = |d: &Path, t: &str| -> Vec<(String, Vec<u64>)> {
        columns_of(d, t)
            .into_iter()
            .map(|(n, v)| (n, v.iter().map(|x| x.to_bits()).collect()))
            .collect()
    };
    for table in ["run.parquet", "contacts.parquet", "series.parquet"] {
        assert_eq!(bits(&a, table), bits(&c, table), "{table}");
    }
}

/// The energy account closes: over a window, the change of kinetic plus
/// elastic energy equals the shear's work and the servos' (the box's
/// stretches on the contacts, the rate's changes on the fluctuations)
/// minus what the dashpots and the drag dissipated, under both drives,
/// both dashpots, with and without the drag, at fixed volume and rate and
/// under each servo. The residual is the integrator's error, second order
/// in dt: the test asserts it below 2e-3 of the work at 50 steps per
/// contact (measured 7.4e-4 to 1.1e-3 in the seven cases, 3.1e-3 to 3.9e-3
/// at 25) and that it falls at least threefold when dt halves, which a
/// missing or misplaced term could not do: each is 1 % to 100 % of the
/// work, the box's stretches 4 to 7 % here; the rate's changes are only
/// 3e-4 of it, which the residual's fall still catches (without them the
/// stress case gave 1.3e-3 then 1.2e-3).
#[test]
fn the_energy_account_balances() {
    let tmp = tempfile::tempdir().unwrap();
    // the pressure: 0.7 to 0.8 of the fixed-volume run's, so the box
    // grows through the window
    let cases = [
        (DriveKind::Boundary, AffineDashpot::Full, 0.0, Servo::None),
        (DriveKind::Boundary, AffineDashpot::Full, 216.0, Servo::None),
        (DriveKind::Affine, AffineDashpot::Full, 0.0, Servo::None),
        (
            DriveKind::Affine,
            AffineDashpot::Fluctuating,
            216.0,
            Servo::None,
        ),
        (
            DriveKind::Boundary,
            AffineDashpot::Full,
            0.0,
            Servo::Pressure(300.0),
        ),
        (
            DriveKind::Affine,
            AffineDashpot::Fluctuating,
            216.0,
            Servo::Pressure(300.0),
        ),
        // about twice the fixed-rate run's stress: the rate rises
        (
            DriveKind::Boundary,
            AffineDashpot::Full,
            0.0,
            Servo::Stress(150.0),
        ),
    ];
    for (k, (drive, dashpot, drag, servo)) in cases.into_iter().enumerate() {
        let mut residuals = Vec::new();
        for spc in [25.0, 50.0] {
            let mut p = small(300, 0.6, 0.05);
            p.shear.strain = 1.5;
            p.shear.drive = drive;
            p.shear.affine_dashpot = dashpot;
            p.shear.background_drag = drag;
            p.numerics.steps_per_contact = spc;
            p.output.snapshot_every = 0.5;
            // the fastest servo the validation allows at this rate
            p.shear.servo_strain = 2.5;
            match servo {
                Servo::Pressure(target) => {
                    p.shear.control = BoxControl::Pressure;
                    p.shear.pressure = target;
                }
                Servo::Stress(target) => p.shear.shear_stress = target,
                Servo::None => {}
            }
            let dir = tmp.path().join(format!("e{k}_{spc}"));
            run_to_end(&p, &dir, 0);
            let t = read_table(&dir.join("series.parquet")).unwrap();
            let col = |n: &str| t.f64s(n).unwrap();
            let strain = col("strain");
            let a = strain.partition_point(|&s| s < 0.5);
            let b = strain.len() - 1;
            let d = |v: Vec<f64>| v[b] - v[a];
            let de = d(col("kinetic_energy")) + d(col("elastic_energy"));
            let (w, dc, dd) = (
                d(col("shear_work")) + d(col("control_work")),
                d(col("contact_dissipation")),
                d(col("drag_dissipation")),
            );
            let (phi, rate) = (col("phi"), col("shear_rate"));
            assert_eq!(
                matches!(servo, Servo::Pressure(_)),
                (phi[b] / phi[a] - 1.0).abs() > 1e-3,
                "{drive:?}: the box moves under the pressure control only: phi {} to {}",
                phi[a],
                phi[b]
            );
            assert_eq!(
                matches!(servo, Servo::Stress(_)),
                (rate[b] / rate[a] - 1.0).abs() > 1e-3,
                "{drive:?}: the rate moves under the shear-stress control only: {} to {}",
                rate[a],
                rate[b]
            );
            assert!(w > 0.0 && dc > 0.0, "{drive:?}: work {w}, dissipation {dc}");
            assert_eq!(dd > 0.0, drag > 0.0, "{drive:?}: drag dissipation {dd}");
            residuals.push(((de - w + dc + dd) / w).abs());
        }
        let case = format!("{drive:?} {dashpot:?} drag {drag} {servo:?}");
        assert!(residuals[1] < 2e-3, "{case}: residuals {residuals:?}");
        assert!(
            residuals[0] > 3.0 * residuals[1],
            "{case}: residuals {residuals:?} should fall as dt^2"
        );
    }
}

/// Which servo a case of [`the_energy_account_balances`] runs with.
#[derive(Debug, Clone, Copy)]
enum Servo {
    None,
    /// The pressure control at this target.
    Pressure(f64),
    /// The shear-stress control at this target.
    Stress(f64),
}

/// A second writer of a run folder is refused while the first runs, with
/// the holder named; once the first ends, the folder is free again.
#[test]
fn a_run_folder_has_one_writer() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("r");
    let p = shear_params();
    let (started_tx, started_rx) = std::sync::mpsc::channel();
    let (go_tx, go_rx) = std::sync::mpsc::channel::<()>();
    let first = {
        let (dir, p) = (dir.clone(), p.clone());
        std::thread::spawn(move || {
            let mut once = Some((started_tx, go_rx));
            run::start(&p, &dir, 1, &mut |_: &run::Progress| {
                // hold the run at its first report until the main thread
                // has tried to write the folder
                if let Some((tx, rx)) = once.take() {
                    tx.send(()).unwrap();
                    rx.recv().unwrap();
                }
                Control::Continue
            })
            .unwrap()
        })
    };
    started_rx.recv().unwrap();
    for e in [
        run::start(&p, &dir, 1, &mut continue_always).unwrap_err(),
        run::resume(&dir, 1, None, &mut continue_always).unwrap_err(),
    ] {
        let msg = e.to_string();
        assert!(
            msg.contains("being written by another process")
                && msg.contains(&format!("pid {}", std::process::id())),
            "{msg}"
        );
    }
    assert!(RunLock::holder(&dir).is_some());
    go_tx.send(()).unwrap();
    assert!(first.join().unwrap().finished);
    assert_eq!(RunLock::holder(&dir), None);
    assert_eq!(
        run::resume(&dir, 1, None, &mut continue_always)
            .unwrap()
            .steps,
        0
    );
}

/// A run stopped before its first checkpoint (during its preparation) is
/// no dead end: resuming starts it again, and so does `start` on its
/// folder.
/// Delete every part but part 0 of each table, as a kill before the first
/// checkpoint leaves them.
fn keep_only_the_first_parts(dir: &Path) {
    for table in ["run.parquet", "contacts.parquet", "series.parquet"] {
        let mut parts: Vec<_> = std::fs::read_dir(dir.join(table))
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        parts.sort();
        for extra in &parts[1..] {
            std::fs::remove_file(extra).unwrap();
        }
    }
}

#[test]
fn a_run_killed_before_its_first_checkpoint_starts_again() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("r");
    let p = shear_params();
    let whole = tmp.path().join("whole");
    run_to_end(&p, &whole, 1);
    // what a kill during the preparation leaves: run.toml, status.json,
    // perhaps a first part without its checkpoint
    run_to_end(&p, &dir, 1);
    std::fs::remove_file(dir.join("checkpoint.bin")).unwrap();
    keep_only_the_first_parts(&dir);
    let r = run::resume(&dir, 1, None, &mut continue_always).unwrap();
    assert!(r.finished && r.notes[0].contains("started again"), "{r:?}");
    for table in ["run.parquet", "contacts.parquet", "series.parquet"] {
        assert_eq!(bytes_of(&whole, table), bytes_of(&dir, table), "{table}");
    }
    // a finished run that lost its checkpoint is not such a folder: its
    // snapshots are kept, and starting over there is refused
    std::fs::remove_file(dir.join("checkpoint.bin")).unwrap();
    let e = run::start(&p, &dir, 1, &mut continue_always).unwrap_err();
    assert!(e.to_string().contains("but no checkpoint.bin"), "{e}");
    assert_eq!(
        bytes_of(&whole, "run.parquet"),
        bytes_of(&dir, "run.parquet")
    );
    // with part 0 at most, start reuses the folder as resume does
    keep_only_the_first_parts(&dir);
    run_to_end(&p, &dir, 1);
    assert_eq!(
        bytes_of(&whole, "run.parquet"),
        bytes_of(&dir, "run.parquet")
    );
}

/// The checkpoint (or the tables' metadata) is the run's one record of its
/// parameters; an edited or emptied run.toml is refused with both values
/// named, by resume and by the readers alike, and a deleted one is not
/// needed.
#[test]
fn run_toml_is_a_checked_copy() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("r");
    let p = shear_params();
    run_to_end(&p, &dir, 1);
    assert_eq!(cg_format::read::run_params(&dir).unwrap(), p);
    let toml = dir.join("run.toml");
    let good = std::fs::read_to_string(&toml).unwrap();
    for bad in [good.replace("phi = 0.6", "phi = 0.5"), String::new()] {
        std::fs::write(&toml, &bad).unwrap();
        for msg in [
            cg_format::read::run_params(&dir).unwrap_err().to_string(),
            run::resume(&dir, 1, None, &mut continue_always)
                .unwrap_err()
                .to_string(),
        ] {
            assert!(
                msg.contains("system.phi = 0.5") || msg.contains("system.n = 4096"),
                "{msg}"
            );
            assert!(msg.contains("checkpoint.bin"), "{msg}");
        }
    }
    std::fs::remove_file(&toml).unwrap();
    assert_eq!(cg_format::read::run_params(&dir).unwrap(), p);
    // without a checkpoint the tables' metadata speak for the run
    std::fs::remove_file(dir.join("checkpoint.bin")).unwrap();
    assert_eq!(cg_format::read::run_params(&dir).unwrap(), p);
}

/// A part lost or cut short before the checkpoint is named, by the readers
/// and by resume, never read past.
#[test]
fn damaged_parts_are_named() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("r");
    run_to_end(&shear_params(), &dir, 1);
    let part = |table: &str, k: u64| dir.join(table).join(format!("part-{k:06}.parquet"));
    // a truncated particle part
    let bytes = std::fs::read(part("run.parquet", 1)).unwrap();
    std::fs::write(part("run.parquet", 1), &bytes[..bytes.len() / 2]).unwrap();
    let e = read_snapshots(&dir.join("run.parquet"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("part-000001.parquet"), "{e}");
    let e = run::resume(&dir, 1, None, &mut continue_always)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("part-000001.parquet") && e.contains("where the checkpoint recorded"),
        "{e}"
    );
    std::fs::write(part("run.parquet", 1), &bytes).unwrap();
    // a deleted series part
    std::fs::remove_file(part("series.parquet", 2)).unwrap();
    let e = read_table(&dir.join("series.parquet"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("part-000002.parquet") && e.contains("missing"),
        "{e}"
    );
    let e = run::resume(&dir, 1, None, &mut continue_always)
        .unwrap_err()
        .to_string();
    assert!(e.contains("part-000002.parquet"), "{e}");

    // a part rewritten whole, valid Parquet, with a position outside the
    // box (what the checksums catch; without a checkpoint, the readers'
    // own check of the values must): named, and never handed to the
    // neighbour search
    let p1 = part("run.parquet", 1);
    let t = read_table(&p1).unwrap();
    let b = &t.batches[0];
    let k = b.schema().index_of("y").unwrap();
    let mut y = t.f64s("y").unwrap();
    y[7] = -50.0;
    let mut cols = b.columns().to_vec();
    cols[k] = std::sync::Arc::new(arrow_array::Float64Array::from(y));
    let bad = arrow_array::RecordBatch::try_new(b.schema(), cols).unwrap();
    let meta: Vec<(String, String)> = t.metadata.clone().into_iter().collect();
    cg_format::output::write_file(&p1, &bad, &cg_format::output::key_values(meta)).unwrap();
    std::fs::remove_file(dir.join("checkpoint.bin")).unwrap();
    let e = read_snapshots(&dir.join("run.parquet"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("y = -50 outside the box"), "{e}");
    let c = cg_format::folder::check(&dir, cg_format::folder::Depth::Full).unwrap();
    let f = c.damaged().next().expect("found");
    assert!(f.path == p1 && f.what.contains("outside the box"), "{f:?}");
}

/// A run's parts written again by another program with the same values (its
/// name, a codec of its own, no dictionary, its own page size) are the run's: the
/// bytes differ from what the checkpoint recorded, the values do not, so
/// the folder check passes and the run resumes. One value changed in such
/// a part is still found.
#[test]
fn parts_written_again_with_the_same_values_are_the_runs() {
    use parquet::arrow::ArrowWriter;
    use parquet::basic::Compression;
    use parquet::file::properties::WriterProperties;
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    run_to_end(&shear_params(), &dir, 1);
    let part = |t: &str, k: u64| dir.join(t).join(format!("part-{k:06}.parquet"));
    let rewrite = |path: &Path, change: Option<usize>| {
        let t = read_table(path).unwrap();
        let mut b = t.batches[0].clone();
        if let Some(row) = change {
            let k = b.schema().index_of("p").unwrap();
            let mut p = t.f64s("p").unwrap();
            p[row] *= 1.0 + 1e-15;
            let mut cols = b.columns().to_vec();
            cols[k] = std::sync::Arc::new(arrow_array::Float64Array::from(p));
            b = arrow_array::RecordBatch::try_new(b.schema(), cols).unwrap();
        }
        // as pyarrow writes: its own name, codec, encoding and pages
        let props = WriterProperties::builder()
            .set_created_by("parquet-cpp-arrow version 21.0.0".into())
            .set_compression(Compression::SNAPPY)
            .set_dictionary_enabled(false)
            .set_data_page_row_count_limit(3)
            .build();
        let file = std::fs::File::create(path).unwrap();
        let mut w = ArrowWriter::try_new(file, b.schema(), Some(props)).unwrap();
        w.write(&b).unwrap();
        w.close().unwrap();
    };
    let before = std::fs::read(part("series.parquet", 1)).unwrap();
    rewrite(&part("series.parquet", 1), None);
    rewrite(&part("run.parquet", 1), None);
    assert_ne!(std::fs::read(part("series.parquet", 1)).unwrap(), before);
    for depth in [
        cg_format::folder::Depth::Quick,
        cg_format::folder::Depth::Full,
    ] {
        let c = cg_format::folder::check(&dir, depth).unwrap();
        assert!(c.damaged().next().is_none(), "{:?}", c.damaged().next());
    }
    let longer = 1.5 * shear_params().shear.strain;
    run::resume(&dir, 1, Some(longer), &mut continue_always).unwrap();
    rewrite(&part("series.parquet", 2), Some(0));
    let c = cg_format::folder::check(&dir, cg_format::folder::Depth::Quick).unwrap();
    let f = c.damaged().next().expect("a changed value is found");
    assert!(
        f.path == part("series.parquet", 2) && f.what.contains("differ from the checksum"),
        "{f:?}"
    );
}
