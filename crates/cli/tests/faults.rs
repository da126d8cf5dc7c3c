//! The fault-injection suite. Runs are killed with SIGKILL at random
//! moments and at chosen ones (during the preparation, with a file half-way
//! to disk), then resumed: every resumed run must end bit for bit as the
//! uninterrupted one. Damaged files must be named by `cg check`, `cg
//! analyse` and `cg run --resume`; a second writer is refused; a full disk
//! fails a run cleanly, and it resumes once there is room.
//!
//! The default tests try 20 seeds on small runs. The long version tries
//! 200, with awkward sizes and all three models:
//! `cargo test -p cg-cli --test faults -- --ignored --nocapture` (about three
//! minutes on two cores).

mod common;

use common::*;

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use cg_model::rng::Rng;

/// One run of the suite: its seed, size, model and length.
#[derive(Debug, Clone)]
struct Case {
    seed: u64,
    n: usize,
    model: usize,
    strain: f64,
}

/// The models a case may use: the default one, the affine drive, and the
/// paper's (affine, fluctuating dashpot, drag).
const MODELS: [&[&str]; 3] = [
    &[],
    &["--drive", "affine"],
    &[
        "--drive",
        "affine",
        "--affine-dashpot",
        "fluctuating",
        "--background-drag",
        "215.712",
    ],
];

impl Case {
    fn args(&self, dir: &Path) -> Vec<String> {
        let mut a: Vec<String> = [
            "run",
            "--out",
            dir.to_str().unwrap(),
            "--n",
            &self.n.to_string(),
            "--phi",
            "0.6",
            "--rate",
            "0.1",
            "--strain",
            &self.strain.to_string(),
            "--snapshot-every",
            "0.2",
            "--threads",
            "1",
            "--seed",
            &self.seed.to_string(),
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        a.extend(MODELS[self.model].iter().map(|s| s.to_string()));
        a
    }
}

/// Everything a run leaves that must not depend on interruptions: the
/// parts of the three tables and the final checkpoint.
fn fingerprint(dir: &Path) -> Vec<Vec<u8>> {
    let mut all = Vec::new();
    for t in cg_format::files::TABLES {
        all.extend(parts(dir, t));
    }
    all.push(std::fs::read(dir.join("checkpoint.bin")).unwrap());
    all
}

/// How a run is stopped.
#[derive(Debug, Clone, Copy)]
enum Kill {
    /// SIGKILL this long after the start.
    After(Duration),
    /// SIGKILL once the run waits at this fault point's N-th passage.
    At(&'static str, u64),
}

/// Where a kill landed, read from what it left on disk.
fn landed_in(dir: &Path) -> String {
    fn temporaries(d: &Path, out: &mut Vec<String>) {
        for e in std::fs::read_dir(d).into_iter().flatten().flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if e.path().is_dir() {
                temporaries(&e.path(), out);
            } else if name.ends_with(".tmp") {
                let table = d.file_name().unwrap().to_string_lossy();
                out.push(if table.ends_with(".parquet") {
                    format!("writing a {table} part")
                } else {
                    // `.NAME.RANDOM.tmp`
                    let bare = name.trim_start_matches('.').trim_end_matches(".tmp");
                    format!("writing {}", bare.rsplit_once('.').map_or(bare, |(n, _)| n))
                });
            }
        }
    }
    // the writer thread works beside the stepping, so a kill often finds
    // both going on
    let phase = if dir.join("checkpoint.bin").exists() {
        "shearing"
    } else {
        "preparation"
    };
    let mut t = Vec::new();
    temporaries(dir, &mut t);
    match t.pop() {
        Some(w) => format!("{phase}, {w}"),
        None => phase.into(),
    }
}

/// Spawn `args` under `kill`, kill it, and say where the kill landed (None
/// when the run ended first).
fn spawn_and_kill(args: &[String], kill: Kill, dir: &Path) -> Option<String> {
    let mut cmd = cg();
    cmd.args(args).stdout(Stdio::null());
    let mut child: Child = match kill {
        Kill::After(_) => cmd.stderr(Stdio::null()).spawn().unwrap(),
        Kill::At(point, n) => cmd
            .env(cg_format::fault::VAR, format!("{point}:{n}"))
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    };
    match kill {
        Kill::After(d) => std::thread::sleep(d),
        Kill::At(..) => {
            // wait for the run to say it waits at the point (or to end)
            let stderr = child.stderr.take().unwrap();
            for line in BufReader::new(stderr).lines() {
                if line.unwrap().contains("fault point") {
                    break;
                }
            }
        }
    }
    let ended_first = child.try_wait().unwrap().is_some_and(|s| s.success());
    let _ = child.kill();
    child.wait().unwrap();
    (!ended_first).then(|| landed_in(dir))
}

/// Carry a killed run to its end: resume it, or start it again where the
/// kill came before it had written its run.toml.
fn carry_on(case: &Case, dir: &Path, threads: &str) -> std::process::Output {
    if dir.join("run.toml").exists() || dir.join("checkpoint.bin").exists() {
        cg().args([
            "run",
            "--resume",
            dir.to_str().unwrap(),
            "--threads",
            threads,
        ])
        .output()
        .unwrap()
    } else {
        cg().args(case.args(dir)).output().unwrap()
    }
}

/// One row of the suite's table.
#[derive(Debug)]
struct Outcome {
    case: Case,
    kill: String,
    landed: Vec<String>,
    bitwise: bool,
}

/// Run `case` whole, then killed (once or twice) and resumed, and compare.
fn try_case(case: &Case, kills: &[Kill], root: &Path) -> Outcome {
    let whole = root.join(format!("whole-{}", case.seed));
    let t = Instant::now();
    ok(cg().args(case.args(&whole)).output().unwrap());
    let wall = t.elapsed();
    let killed = root.join(format!("killed-{}", case.seed));
    let mut landed = Vec::new();
    let mut args = case.args(&killed);
    for (k, kill) in kills.iter().enumerate() {
        let kill = match *kill {
            // a random moment is drawn within the run's own duration
            Kill::After(f) => Kill::After(wall.mul_f64(f.as_secs_f64())),
            other => other,
        };
        if k > 0 {
            args = if killed.join("checkpoint.bin").exists() || killed.join("run.toml").exists() {
                vec![
                    "run".into(),
                    "--resume".into(),
                    killed.to_str().unwrap().into(),
                    "--threads".into(),
                    "1".into(),
                ]
            } else {
                case.args(&killed)
            };
        }
        if let Some(at) = spawn_and_kill(&args, kill, &killed) {
            landed.push(at);
        }
    }
    ok(carry_on(case, &killed, "2"));
    let bitwise = fingerprint(&whole) == fingerprint(&killed);
    let _ = std::fs::remove_dir_all(&whole);
    let _ = std::fs::remove_dir_all(&killed);
    Outcome {
        case: case.clone(),
        kill: format!("{kills:?}"),
        landed,
        bitwise,
    }
}

/// The kills of case `k`: a fault point in the preparation or in a file
/// write for some, random moments (one or two kills) for the rest, so that
/// every phase is hit whatever the timing of the machine.
fn kills_of(k: usize, rng: &mut Rng) -> Vec<Kill> {
    // fractions of the run's duration, carried as durations in seconds
    let frac = |rng: &mut Rng| Kill::After(Duration::from_secs_f64(rng.range(0.02, 1.0)));
    match k % 5 {
        0 => vec![Kill::At("prepare", 1 + (rng.next_u64() % 2))],
        // a snapshot's writes, after run.toml and the first status: its
        // particle, contact and series parts, checkpoint and status; cases
        // take each in turn, at a random snapshot
        1 => vec![Kill::At(
            "write",
            3 + 5 * (rng.next_u64() % 5) + (k as u64 / 5) % 5,
        )],
        2 => vec![frac(rng), frac(rng)],
        _ => vec![frac(rng)],
    }
}

fn suite(cases: Vec<Case>, seed: u64) -> Vec<Outcome> {
    let tmp = tempfile::tempdir().unwrap();
    let mut rng = Rng::new(seed);
    let plans: Vec<(Case, Vec<Kill>)> = cases
        .into_iter()
        .enumerate()
        .map(|(k, c)| (c, kills_of(k, &mut rng)))
        .collect();
    // two cases at a time, one core each
    let mut out: Vec<Outcome> = std::thread::scope(|s| {
        let half = plans.len().div_ceil(2);
        let workers: Vec<_> = plans
            .chunks(half.max(1))
            .map(|chunk| {
                let root = tmp.path();
                s.spawn(move || {
                    chunk
                        .iter()
                        .map(|(c, k)| try_case(c, k, root))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|w| w.join().unwrap())
            .collect()
    });
    out.sort_by_key(|o| o.case.seed);
    eprintln!("seed  n     model  kills -> landed in                        bitwise");
    for o in &out {
        eprintln!(
            "{:<5} {:<5} {:<6} {} -> {:?}  {}",
            o.case.seed, o.case.n, o.case.model, o.kill, o.landed, o.bitwise
        );
    }
    let landed: usize = out.iter().map(|o| o.landed.len()).sum();
    let tried: usize = out
        .iter()
        .map(|o| o.kill.matches("After").count() + o.kill.matches("At").count())
        .sum();
    eprintln!(
        "kills tried {tried}, landed {landed}; runs resumed bitwise {} of {}",
        out.iter().filter(|o| o.bitwise).count(),
        out.len()
    );
    out
}

fn assert_suite(out: &[Outcome]) {
    for o in out {
        assert!(o.bitwise, "resumed run differs from the whole one: {o:?}");
    }
    let all: Vec<&String> = out.iter().flat_map(|o| &o.landed).collect();
    for phase in ["preparation", "shearing", "writing a run.parquet part"] {
        assert!(
            all.iter().any(|l| l.contains(phase)),
            "no kill landed in {phase}: {all:?}"
        );
    }
}

/// 20 seeds, each killed at a random or chosen moment, every resume
/// bitwise the uninterrupted run.
#[test]
fn kill_nine_at_any_moment_then_resume_is_bitwise() {
    let cases = (1..=20)
        .map(|seed| Case {
            seed,
            n: [128, 255, 256][seed as usize % 3],
            model: seed as usize % 3,
            strain: 1.0,
        })
        .collect();
    let out = suite(cases, 7);
    assert_suite(&out);
}

/// The long version: 200 seeds, awkward sizes, longer runs.
#[test]
#[ignore]
fn kill_nine_at_any_moment_then_resume_is_bitwise_long() {
    let sizes = [26, 27, 64, 255, 256, 257, 1000];
    let cases = (1..=200)
        .map(|seed| Case {
            seed,
            n: sizes[seed as usize % sizes.len()],
            model: seed as usize % 3,
            strain: 3.0,
        })
        .collect();
    let out = suite(cases, 11);
    assert_suite(&out);
}

/// A finished run to damage, and the files of its tables.
struct Damage {
    name: &'static str,
    /// What to do to a copy of the run.
    harm: fn(&Path),
    /// The file `cg check` must call damaged (None: the run stays sound).
    file: Option<&'static str>,
    /// What the message must say.
    says: &'static str,
    /// Whether `cg analyse` and `cg run --resume` go through.
    analyse_ok: bool,
    resume_ok: bool,
    /// What a refused resume must say, where not the damaged file's name.
    resume_says: Option<&'static str>,
}

fn part(dir: &Path, table: &str, k: u64) -> PathBuf {
    dir.join(table).join(format!("part-{k:06}.parquet"))
}

fn truncate(p: &Path) {
    let b = std::fs::read(p).unwrap();
    std::fs::write(p, &b[..b.len() / 2]).unwrap();
}

/// Every file under `dir` but the lock, with its bytes.
fn files_of(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        if e.path().is_dir() {
            out.extend(files_of(&e.path()));
        } else if e.file_name() != "run.lock" {
            out.push((e.path(), std::fs::read(e.path()).unwrap()));
        }
    }
    out.sort();
    out
}

/// Flip one bit in the middle of a file, where the data pages are (a
/// flip there decodes without complaint more often than not).
fn flip(p: &Path) {
    let mut b = std::fs::read(p).unwrap();
    let k = b.len() / 2;
    b[k] ^= 0x10;
    std::fs::write(p, b).unwrap();
}

/// Every way a run folder gets damaged that the issue lists and a few more,
/// with the message each must produce.
fn damages() -> Vec<Damage> {
    vec![
        Damage {
            name: "truncated particle part",
            harm: |d| truncate(&part(d, "run.parquet", 1)),
            file: Some("run.parquet/part-000001.parquet"),
            says: "where the checkpoint recorded",
            analyse_ok: false,
            resume_ok: false,
            resume_says: None,
        },
        Damage {
            name: "truncated series part",
            harm: |d| truncate(&part(d, "series.parquet", 2)),
            file: Some("series.parquet/part-000002.parquet"),
            says: "where the checkpoint recorded",
            analyse_ok: false,
            resume_ok: false,
            resume_says: None,
        },
        Damage {
            name: "empty contacts part",
            harm: |d| std::fs::write(part(d, "contacts.parquet", 3), b"").unwrap(),
            file: Some("contacts.parquet/part-000003.parquet"),
            says: "is 0 bytes, where the checkpoint recorded",
            analyse_ok: false,
            resume_ok: false,
            resume_says: None,
        },
        Damage {
            name: "one bit flipped in a series part",
            harm: |d| flip(&part(d, "series.parquet", 3)),
            file: Some("series.parquet/part-000003.parquet"),
            says: "differ from the checksum the checkpoint recorded",
            analyse_ok: false,
            resume_ok: false,
            resume_says: None,
        },
        Damage {
            name: "one bit flipped in a particle part",
            harm: |d| flip(&part(d, "run.parquet", 2)),
            file: Some("run.parquet/part-000002.parquet"),
            says: "differ from the checksum the checkpoint recorded",
            analyse_ok: false,
            resume_ok: false,
            resume_says: None,
        },
        Damage {
            name: "series part deleted in the middle",
            harm: |d| std::fs::remove_file(part(d, "series.parquet", 2)).unwrap(),
            file: Some("series.parquet/part-000002.parquet"),
            says: "is missing",
            analyse_ok: false,
            resume_ok: false,
            resume_says: None,
        },
        Damage {
            name: "last series part deleted",
            harm: |d| std::fs::remove_file(part(d, "series.parquet", 5)).unwrap(),
            file: Some("series.parquet/part-000005.parquet"),
            says: "the checkpoint counts 6 parts",
            analyse_ok: false,
            resume_ok: false,
            resume_says: None,
        },
        Damage {
            name: "last particle part deleted",
            harm: |d| std::fs::remove_file(part(d, "run.parquet", 5)).unwrap(),
            file: Some("run.parquet/part-000005.parquet"),
            says: "the checkpoint counts 6 parts",
            analyse_ok: false,
            resume_ok: false,
            resume_says: None,
        },
        Damage {
            name: "contacts table deleted",
            harm: |d| std::fs::remove_dir_all(d.join("contacts.parquet")).unwrap(),
            file: Some("contacts.parquet"),
            says: "is missing, where the checkpoint counts 6 parts",
            analyse_ok: false,
            resume_ok: false,
            resume_says: None,
        },
        Damage {
            name: "series part in the particle table",
            harm: |d| {
                std::fs::copy(part(d, "series.parquet", 1), part(d, "run.parquet", 1)).unwrap();
            },
            file: Some("run.parquet/part-000001.parquet"),
            says: "where the checkpoint recorded",
            analyse_ok: false,
            resume_ok: false,
            resume_says: None,
        },
        Damage {
            name: "an earlier part copied over a later one",
            harm: |d| {
                std::fs::copy(part(d, "run.parquet", 0), part(d, "run.parquet", 2)).unwrap();
            },
            file: Some("run.parquet/part-000002.parquet"),
            says: "starts at step 0",
            analyse_ok: false,
            resume_ok: false,
            resume_says: None,
        },
        Damage {
            name: "foreign file among the parts",
            harm: |d| {
                std::fs::copy(
                    part(d, "series.parquet", 1),
                    d.join("series.parquet/extra.parquet"),
                )
                .unwrap();
            },
            file: Some("series.parquet/extra.parquet"),
            says: "is not a part of this run",
            analyse_ok: false,
            resume_ok: false,
            resume_says: None,
        },
        Damage {
            name: "run.toml edited",
            harm: |d| {
                let p = d.join("run.toml");
                let t = std::fs::read_to_string(&p).unwrap();
                std::fs::write(&p, t.replace("phi = 0.6", "phi = 0.5")).unwrap();
            },
            file: Some("run.toml"),
            says: "system.phi = 0.5 here, 0.6 in checkpoint.bin",
            analyse_ok: false,
            resume_ok: false,
            resume_says: None,
        },
        Damage {
            name: "run.toml emptied",
            harm: |d| std::fs::write(d.join("run.toml"), "").unwrap(),
            file: Some("run.toml"),
            says: "disagrees with the run's own record",
            analyse_ok: false,
            resume_ok: false,
            resume_says: None,
        },
        Damage {
            name: "run.toml binary",
            harm: |d| std::fs::write(d.join("run.toml"), [0u8, 159, 146, 150, 255]).unwrap(),
            file: Some("run.toml"),
            says: "does not parse",
            analyse_ok: false,
            resume_ok: false,
            resume_says: None,
        },
        Damage {
            name: "checkpoint truncated",
            harm: |d| truncate(&d.join("checkpoint.bin")),
            file: Some("checkpoint.bin"),
            says: "checksum mismatch",
            analyse_ok: true,
            resume_ok: false,
            resume_says: None,
        },
        Damage {
            name: "checkpoint not a checkpoint",
            harm: |d| std::fs::write(d.join("checkpoint.bin"), b"PAR1 what is this").unwrap(),
            file: Some("checkpoint.bin"),
            says: "wrong magic number",
            analyse_ok: true,
            resume_ok: false,
            resume_says: None,
        },
        Damage {
            name: "checkpoint of another run, run.toml deleted",
            harm: |d| take_checkpoint_of_another_run(d, "--seed", "99"),
            file: Some("checkpoint.bin"),
            says: "belongs to another run: system.seed = 99 here, 1 in the tables",
            analyse_ok: false,
            resume_ok: false,
            resume_says: None,
        },
        Damage {
            name: "checkpoint of a run with other snapshots, run.toml deleted",
            harm: |d| take_checkpoint_of_another_run(d, "--snapshot-every", "0.25"),
            file: Some("checkpoint.bin"),
            says: "belongs to another run: output.snapshot_every = 0.25 here, 0.2 in the tables",
            analyse_ok: false,
            resume_ok: false,
            resume_says: None,
        },
        Damage {
            name: "checkpoint emptied, the series' last part deleted",
            harm: |d| {
                std::fs::write(d.join("checkpoint.bin"), b"").unwrap();
                let mut parts: Vec<_> = std::fs::read_dir(d.join("series.parquet"))
                    .unwrap()
                    .map(|e| e.unwrap().path())
                    .collect();
                parts.sort();
                std::fs::remove_file(parts.last().unwrap()).unwrap();
            },
            file: Some("series.parquet"),
            says: "before the last snapshot",
            analyse_ok: false,
            resume_ok: false,
            resume_says: Some("checkpoint.bin"),
        },
        Damage {
            name: "checkpoint deleted",
            harm: |d| std::fs::remove_file(d.join("checkpoint.bin")).unwrap(),
            file: None,
            says: "can be read but not resumed",
            analyse_ok: true,
            resume_ok: false,
            resume_says: Some("but no checkpoint.bin"),
        },
        Damage {
            name: "series part in the particle table, checkpoint deleted",
            harm: |d| {
                std::fs::copy(part(d, "series.parquet", 1), part(d, "run.parquet", 1)).unwrap();
                std::fs::remove_file(d.join("checkpoint.bin")).unwrap();
            },
            file: Some("run.parquet/part-000001.parquet"),
            says: "lacks column 'id'",
            analyse_ok: false,
            resume_ok: false,
            resume_says: Some("but no checkpoint.bin"),
        },
        Damage {
            name: "status.json garbage",
            harm: |d| std::fs::write(d.join("status.json"), "{not json").unwrap(),
            file: Some("status.json"),
            says: "`cg run --resume` rewrites it",
            analyse_ok: true,
            resume_ok: true,
            resume_says: None,
        },
        Damage {
            name: "leftover temporary",
            harm: |d| {
                std::fs::write(d.join("run.parquet/.part-000006.parquet.tmp"), b"PAR1").unwrap()
            },
            file: None,
            says: "a temporary left by a process stopped while writing it",
            analyse_ok: true,
            resume_ok: true,
            resume_says: None,
        },
        Damage {
            name: "run.toml deleted",
            harm: |d| std::fs::remove_file(d.join("run.toml")).unwrap(),
            file: None,
            says: "only a copy for people",
            analyse_ok: true,
            resume_ok: true,
            resume_says: None,
        },
    ]
}

/// Put into `d` the checkpoint of the base case run with `flag` set to
/// `value`, and delete `d`'s run.toml (whose disagreement would be named
/// first).
fn take_checkpoint_of_another_run(d: &Path, flag: &str, value: &str) {
    let other = d.with_file_name(format!(
        "{}-other{flag}",
        d.file_name().unwrap().to_string_lossy()
    ));
    let mut a = base_case().args(&other);
    let k = a.iter().position(|s| s == flag).unwrap();
    a[k + 1] = value.into();
    ok(cg().args(&a).output().unwrap());
    std::fs::copy(other.join("checkpoint.bin"), d.join("checkpoint.bin")).unwrap();
    std::fs::remove_file(d.join("run.toml")).unwrap();
}

fn base_case() -> Case {
    Case {
        seed: 1,
        n: 200,
        model: 0,
        strain: 1.0,
    }
}

/// Each damage, on a copy of one finished run: `cg check` exits 1 and names
/// the file with the expected words; `cg analyse` and `cg run --resume`
/// refuse it naming the same file, or go through where the damage is
/// harmless. Nothing is silent, nothing panics.
#[test]
fn every_damaged_file_is_named() {
    let tmp = tempfile::tempdir().unwrap();
    let good = tmp.path().join("good");
    ok(cg().args(base_case().args(&good)).output().unwrap());
    ok(cg()
        .args(["check", good.to_str().unwrap()])
        .output()
        .unwrap());
    let mut table = Vec::new();
    for (k, d) in damages().iter().enumerate() {
        let dir = tmp.path().join(format!("case{k}"));
        copy_dir(&good, &dir);
        (d.harm)(&dir);
        let before = files_of(&dir);
        let check = cg()
            .args(["check", dir.to_str().unwrap()])
            .output()
            .unwrap();
        let said = String::from_utf8_lossy(&check.stdout).into_owned();
        match d.file {
            Some(file) => {
                // damage is work that failed, not a bad request
                assert_eq!(check.status.code(), Some(1), "{}", d.name);
                fails(check);
                let line = said
                    .lines()
                    .find(|l| l.contains("DAMAGED") && l.contains(&format!(" {file}:")))
                    .unwrap_or_else(|| {
                        panic!("{}: cg check does not name {file}:\n{said}", d.name)
                    });
                assert!(line.contains(d.says), "{}: {line}", d.name);
            }
            None => {
                assert!(check.status.success(), "{}: {said}", d.name);
                assert!(said.contains(d.says), "{}: {said}", d.name);
            }
        }
        let analyse = cg()
            .args(["analyse", dir.to_str().unwrap()])
            .output()
            .unwrap();
        let named = |out: std::process::Output, what: &str, file: &str| {
            let err = fails(out);
            assert!(
                err.contains(file)
                    || err.contains(&file.replace('/', std::path::MAIN_SEPARATOR_STR)),
                "{}: {what} does not name {file}: {err}",
                d.name
            );
        };
        if d.analyse_ok {
            // read past an unreadable checkpoint, and said so
            let noted = String::from_utf8_lossy(&analyse.stderr).contains("from its tables alone");
            let unreadable = dir.join("checkpoint.bin").exists()
                && cg_format::checkpoint::read(&dir.join("checkpoint.bin")).is_err();
            assert_eq!(noted, unreadable, "{}", d.name);
            // a finished run stays finished by the evidence left: the
            // checkpoint's step, else where its series ends
            let said = ok(analyse);
            assert!(said.contains("status finished"), "{}: {said}", d.name);
        } else {
            named(analyse, "cg analyse", d.file.unwrap());
        }
        let resume = cg()
            .args(["run", "--resume", dir.to_str().unwrap()])
            .output()
            .unwrap();
        if d.resume_ok {
            ok(resume);
            ok(cg()
                .args(["check", dir.to_str().unwrap()])
                .output()
                .unwrap());
        } else {
            named(resume, "cg run --resume", d.resume_says.or(d.file).unwrap());
            // nor may an extension build on it
            let extend = cg()
                .args(["run", "--resume", dir.to_str().unwrap(), "--strain", "2"])
                .output()
                .unwrap();
            named(
                extend,
                "cg run --resume --strain",
                d.resume_says.or(d.file).unwrap(),
            );
            // a refused request leaves the folder as it was (the lock file
            // aside, which names its last holder)
            assert_eq!(files_of(&dir), before, "{}: cg changed the folder", d.name);
        }
        table.push(d.name);
    }
    eprintln!(
        "damaged files tried {}: every one named by cg check, analyse and resume, none silent",
        table.len()
    );
}

/// Two writers: while a run waits at a fault point holding its lock, a
/// resume of the same folder is refused naming the holder's pid and host,
/// `cg check` names the holder too; once the first is killed the second
/// goes through and ends bitwise as a whole run.
#[test]
fn a_second_writer_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let case = base_case();
    let whole = tmp.path().join("whole");
    ok(cg().args(case.args(&whole)).output().unwrap());
    let dir = tmp.path().join("r");
    let mut first = cg()
        .args(case.args(&dir))
        .env(cg_format::fault::VAR, "write:12")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = first.stderr.take().unwrap();
    for line in BufReader::new(stderr).lines() {
        if line.unwrap().contains("fault point") {
            break;
        }
    }
    let pid = format!("pid {}", first.id());
    let second = cg()
        .args(["run", "--resume", dir.to_str().unwrap()])
        .output()
        .unwrap();
    let err = fails(second);
    assert!(
        err.contains("is being written by another process") && err.contains(&pid),
        "{err}"
    );
    let check = String::from_utf8_lossy(
        &cg()
            .args(["check", dir.to_str().unwrap()])
            .output()
            .unwrap()
            .stdout,
    )
    .into_owned();
    assert!(check.contains(&format!("held by {pid}")), "{check}");
    first.kill().unwrap();
    first.wait().unwrap();
    ok(cg()
        .args(["run", "--resume", dir.to_str().unwrap()])
        .output()
        .unwrap());
    assert_eq!(fingerprint(&whole), fingerprint(&dir));
}

/// A tmpfs of a given size, unmounted when dropped.
struct Tmpfs(PathBuf);

impl Tmpfs {
    fn mount(at: &Path, size: &str) -> Option<Self> {
        std::fs::create_dir_all(at).unwrap();
        let ok = Command::new("mount")
            .args([
                "-t",
                "tmpfs",
                "-o",
                &format!("size={size}"),
                "tmpfs",
                at.to_str().unwrap(),
            ])
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        ok.then(|| Self(at.to_path_buf()))
    }

    fn resize(&self, size: &str) {
        let s = Command::new("mount")
            .args([
                "-o",
                &format!("remount,size={size}"),
                self.0.to_str().unwrap(),
            ])
            .status()
            .unwrap();
        assert!(s.success());
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

/// A disk that fills mid-run: the run fails with the system's words and
/// exit 1, leaves no temporary, says "failed" with the reason in its
/// status, stays sound for `cg check`; given room it resumes, bitwise.
/// Needs a small tmpfs (root); skipped with a message where the machine
/// does not allow one.
#[test]
fn a_full_disk_fails_cleanly_and_resumes() {
    let tmp = tempfile::tempdir().unwrap();
    let case = base_case();
    let whole = tmp.path().join("whole");
    ok(cg().args(case.args(&whole)).output().unwrap());
    let size: u64 = fingerprint(&whole).iter().map(|b| b.len() as u64).sum();
    // room for about half the run's files
    let Some(fs) = Tmpfs::mount(&tmp.path().join("small"), &format!("{}k", size / 2 / 1024)) else {
        eprintln!(
            "skipped: cannot mount a small tmpfs here (needs root); the full-disk case is untested"
        );
        return;
    };
    let dir = fs.0.join("r");
    let err = fails(cg().args(case.args(&dir)).output().unwrap());
    assert!(err.contains("No space left on device"), "{err}");
    let st = status(&dir);
    assert_eq!(st["phase"], "failed", "{st}");
    assert!(
        st["message"].as_str().unwrap().contains("No space left"),
        "{st}"
    );
    let mut left = Vec::new();
    fn walk(d: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(d).unwrap().flatten() {
            if e.path().is_dir() {
                walk(&e.path(), out);
            } else if e.file_name().to_string_lossy().ends_with(".tmp") {
                out.push(e.path());
            }
        }
    }
    walk(&dir, &mut left);
    assert!(left.is_empty(), "temporaries left: {left:?}");
    ok(cg()
        .args(["check", dir.to_str().unwrap()])
        .output()
        .unwrap());
    fs.resize(&format!("{}k", 4 * size / 1024));
    ok(cg()
        .args(["run", "--resume", dir.to_str().unwrap()])
        .output()
        .unwrap());
    assert_eq!(fingerprint(&whole), fingerprint(&dir));
}

/// Another command's output aimed at a run's own files (its checkpoint, a
/// part, a table) is refused, and the run stays as it was.
#[test]
fn outputs_never_overwrite_a_runs_files() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("r");
    ok(cg().args(base_case().args(&run)).output().unwrap());
    let before = files_of(&run);
    let r = run.to_str().unwrap();
    for out in [
        format!("{r}/checkpoint.bin"),
        format!("{r}/status.json"),
        format!("{r}/series.parquet"),
        format!("{r}/run.parquet/part-000003.parquet"),
        format!("{r}/run.parquet/part-000009.parquet"),
    ] {
        let o = cg().args(["profile", r, "--out", &out]).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{out}");
        assert!(fails(o).contains("is one of the files of a run"), "{out}");
    }
    let o = cg()
        .args(base_case().args(&run.join("contacts.parquet")))
        .output()
        .unwrap();
    assert!(fails(o).contains("is one of the files of a run"));
    assert_eq!(files_of(&run), before);
    // beside them is fine
    ok(cg()
        .args(["profile", r, "--out", &format!("{r}/profile.parquet")])
        .output()
        .unwrap());
}

/// Requests a sound run cannot answer are bad requests (exit 2, one line),
/// whichever crate refuses them.
#[test]
fn requests_a_run_cannot_answer_exit_2() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("r");
    ok(cg().args(base_case().args(&run)).output().unwrap());
    let r = run.to_str().unwrap();
    let p = tmp.path().join("p.parquet");
    for args in [
        vec!["profile", r, "--out", p.to_str().unwrap(), "--width", "0"],
        vec!["layers", r, "--from-strain", "5"],
        vec!["analyse", r, "--from-strain", "5"],
        vec!["layers", r, "--at-strain", "inf"],
    ] {
        let o = cg().args(&args).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let err = fails(o);
        // one line of ours, or clap's error and its hint
        let lines = err.trim().lines().filter(|l| !l.is_empty()).count();
        assert!(lines <= 2, "{args:?}: {err}");
    }
}

// ---------------------------------------------------------------------------
// The hostile-input family (docs/validation.md): inputs a careless or
// malicious file, folder name or flag can hand `cg`. Each case asserts its
// exit code, that nothing outside the folder it names changed, and that a
// refused folder is left as it was.

/// What a tree holds: every path under it (links not followed) with its
/// kind and a hash of its bytes, or of a link's target. The lock is left
/// out: taking it rewrites its holder line, which is not a change of the
/// run.
fn tree(root: &Path) -> Vec<(PathBuf, &'static str, u64)> {
    use std::hash::{DefaultHasher, Hash, Hasher};
    let hash = |b: &[u8]| {
        let mut h = DefaultHasher::new();
        b.hash(&mut h);
        h.finish()
    };
    let mut out = Vec::new();
    let Ok(entries) = std::fs::read_dir(root) else {
        return out;
    };
    for e in entries.flatten() {
        let (p, t) = (e.path(), e.file_type().unwrap());
        if e.file_name() == "run.lock" {
            continue;
        }
        if t.is_symlink() {
            let target = std::fs::read_link(&p).unwrap();
            out.push((p, "link", hash(target.as_os_str().as_encoded_bytes())));
        } else if t.is_dir() {
            out.push((p.clone(), "dir", 0));
            out.extend(tree(&p));
        } else {
            out.push((p.clone(), "file", hash(&std::fs::read(&p).unwrap())));
        }
    }
    out.sort();
    out
}

/// Runs `args`, asserts the exit code and, when it fails, a message
/// without a panic; returns stderr.
fn exits(code: i32, args: &[&str]) -> String {
    let o = cg().args(args).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(code), "{args:?}: {err}");
    if code != 0 {
        fails(o);
    }
    err
}

const TINY_SWEEP: &str = "[system]\nn = 100\n[prepare]\nrelax_time = 5.0\n[output]\nsnapshot_every = 0.2\n[sweep]\nphi = [0.6]\nrate = [0.1]\nstrain = 0.4\n";

/// A finished one-point sweep in `root/name`.
fn tiny_sweep(root: &Path, name: &str) -> PathBuf {
    let file = root.join(format!("{name}.toml"));
    std::fs::write(&file, TINY_SWEEP).unwrap();
    let dir = root.join(name);
    ok(cg()
        .args([
            "sweep",
            file.to_str().unwrap(),
            "--out",
            dir.to_str().unwrap(),
            "--jobs",
            "1",
        ])
        .output()
        .unwrap());
    dir
}

/// A manifest's point names are data: one naming a folder elsewhere, or
/// another run, is refused before anything is made, and nothing outside
/// the sweep folder (nor inside) changes.
#[test]
fn hostile_manifest_names_write_nothing_anywhere() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().join("root");
    std::fs::create_dir(&root).unwrap();
    let sweep = tiny_sweep(&root, "s");
    let other = root.join("other");
    ok(cg().args(base_case().args(&other)).output().unwrap());
    let manifest = sweep.join("sweep.json");
    let pristine = std::fs::read_to_string(&manifest).unwrap();
    let point = "phi0.600_rate1em1_seed1";
    for name in [
        "../../escape",
        "/tmp/cg-hostile-absolute",
        "../other",
        "other",
        ".hidden",
        "a/b",
    ] {
        std::fs::write(&manifest, pristine.replace(point, name)).unwrap();
        // the point's own folder moved away, so an accepted name would run
        let before = tree(tmp.path());
        for args in [
            vec!["sweep", sweep.to_str().unwrap(), "--jobs", "1"],
            vec!["sweep", sweep.to_str().unwrap(), "--summarise"],
            vec!["sweep", sweep.to_str().unwrap(), "--task", "0"],
        ] {
            let err = exits(1, &args);
            assert!(err.contains("sweep.json"), "{name}: {err}");
        }
        assert_eq!(tree(tmp.path()), before, "{name}: something changed");
        assert!(!Path::new("/tmp/cg-hostile-absolute").exists());
    }
}

/// Folder names and flags that would add to a Slurm script reach it as
/// one word or are refused; running the written scripts runs nothing else.
#[test]
fn hostile_names_cannot_inject_into_slurm_scripts() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("s.toml");
    std::fs::write(&file, TINY_SWEEP).unwrap();
    let f = file.to_str().unwrap();
    for name in [
        "x$(touch PWNED)y",
        "with space",
        "q'uote`touch PWNED`",
        "semi;touch PWNED #c",
    ] {
        let dir = tmp.path().join(name);
        ok(cg()
            .args([
                "sweep",
                f,
                "--out",
                dir.to_str().unwrap(),
                "--slurm",
                "--dry-run",
            ])
            .output()
            .unwrap());
        // the summary script, run by hand: one folder, nothing executed
        let o = Command::new("bash")
            .arg(dir.join("slurm/summary.sh"))
            .current_dir(tmp.path())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains(&format!("{}: no run has data", dir.display())),
            "{name}: {err}"
        );
        assert!(!tmp.path().join("PWNED").exists(), "{name} ran a command");
    }
    let dir = tmp.path().join("s");
    let d = dir.to_str().unwrap();
    let before = tree(tmp.path());
    for bad in [
        ["--partition", "debug\n#SBATCH --mem=1T"],
        ["--partition", "a b"],
        ["--time", "1:00\nrm -rf /"],
        ["--time", "$(reboot)"],
    ] {
        exits(
            2,
            &[
                "sweep",
                f,
                "--out",
                d,
                "--slurm",
                "--dry-run",
                bad[0],
                bad[1],
            ],
        );
    }
    for name in ["new\nline", "dou\"ble"] {
        let refused = tmp.path().join(name);
        let r = refused.to_str().unwrap();
        exits(2, &["sweep", f, "--out", r, "--slurm", "--dry-run"]);
        // the refused folder may hold its manifest, nothing of Slurm's
        assert!(!refused.join("slurm").exists());
        let _ = std::fs::remove_dir_all(&refused);
    }
    assert_eq!(tree(tmp.path()), before);
}

/// Links planted where `cg` writes are never followed: not at an output,
/// nor at its old fixed temporary name, nor at a run's lock, log, status or
/// checkpoint; `cg check` names each one.
#[test]
fn planted_links_are_never_followed() {
    let tmp = tempfile::tempdir().unwrap();
    let victim = tmp.path().join("victim");
    std::fs::write(&victim, b"precious").unwrap();
    let run = tmp.path().join("r");
    ok(cg().args(base_case().args(&run)).output().unwrap());
    let r = run.to_str().unwrap();
    let link = |at: &Path| std::os::unix::fs::symlink(&victim, at).unwrap();
    // outputs: a link at the output is refused, one at the old temporary
    // name is passed by
    let out = tmp.path().join("a.xyz");
    link(&tmp.path().join(".a.xyz.tmp"));
    ok(cg()
        .args([
            "export",
            r,
            "--format",
            "xyz",
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap());
    assert!(std::fs::symlink_metadata(&out).unwrap().is_file());
    let out = tmp.path().join("p.parquet");
    link(&out);
    exits(2, &["profile", r, "--out", out.to_str().unwrap()]);
    let sweep = tiny_sweep(tmp.path(), "s");
    let summary = sweep.join("summary.parquet");
    std::fs::remove_file(&summary).unwrap();
    link(&summary);
    exits(2, &["sweep", sweep.to_str().unwrap(), "--summarise"]);
    assert_eq!(std::fs::read(&victim).unwrap(), b"precious");
    // a run's own files: each link named by `cg check`, no write through it
    for file in [
        "run.lock",
        "status.json",
        "checkpoint.bin",
        "series.parquet/part-000001.parquet",
    ] {
        let copy = tmp.path().join(format!("copy-{}", file.replace('/', "-")));
        copy_dir(&run, &copy);
        let at = copy.join(file);
        let _ = std::fs::remove_file(&at);
        link(&at);
        let c = copy.to_str().unwrap();
        let err =
            String::from_utf8_lossy(&cg().args(["check", c]).output().unwrap().stdout).into_owned();
        assert!(err.contains("symbolic link"), "{file}: {err}");
        let before = tree(&copy);
        let o = cg()
            .args(["run", "--resume", c, "--strain", "1.4"])
            .output()
            .unwrap();
        assert!(
            !o.status.success(),
            "{file}: a resume through a link went ahead"
        );
        fails(o);
        assert_eq!(std::fs::read(&victim).unwrap(), b"precious", "{file}");
        let after: Vec<_> = tree(&copy)
            .into_iter()
            .filter(|(p, ..)| !crate_temporary(p))
            .collect();
        assert_eq!(after, before, "{file}: the refused run changed");
    }
    // a sweep task's log and marker
    let sweep = tmp.path().join("s2");
    let file = tmp.path().join("s2.toml");
    std::fs::write(&file, TINY_SWEEP).unwrap();
    exits(
        0,
        &[
            "sweep",
            file.to_str().unwrap(),
            "--out",
            sweep.to_str().unwrap(),
            "--status",
        ],
    );
    let point = sweep.join("phi0.600_rate1em1_seed1");
    std::fs::create_dir(&point).unwrap();
    link(&point.join("log.txt"));
    exits(2, &["sweep", sweep.to_str().unwrap(), "--jobs", "1"]);
    std::fs::remove_file(point.join("log.txt")).unwrap();
    link(&point.join("running.pid"));
    exits(2, &["sweep", sweep.to_str().unwrap(), "--task", "0"]);
    assert_eq!(std::fs::read(&victim).unwrap(), b"precious");
}

/// A temporary a refused command may have left (none should be).
fn crate_temporary(p: &Path) -> bool {
    p.file_name()
        .is_some_and(|n| cg_format::atomic::is_temporary(&n.to_string_lossy()))
}

/// Files that say what they are not: a status.json that claims the end, a
/// foreign run in a sweep's point folder, another run's part in a run
/// without a checkpoint. None is believed.
#[test]
fn what_a_file_says_of_itself_is_not_evidence() {
    let tmp = tempfile::tempdir().unwrap();
    // an unfinished run whose status claims the end
    let run = tmp.path().join("r");
    let mut case = base_case();
    case.strain = 3.0;
    let landed = spawn_and_kill(&case.args(&run), Kill::At("write", 12), &run);
    assert!(
        landed.is_some() && run.join("checkpoint.bin").exists(),
        "{landed:?}"
    );
    let mut st = status(&run);
    st["phase"] = "finished".into();
    std::fs::write(run.join("status.json"), st.to_string()).unwrap();
    let json = ok(cg()
        .args(["analyse", run.to_str().unwrap(), "--json", "--no-structure"])
        .output()
        .unwrap());
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["status"], "shearing", "{json}");
    assert!(
        v["steady_note"]
            .as_str()
            .unwrap()
            .contains("run not finished"),
        "{json}"
    );
    // in a sweep: the point is resumed, not skipped
    let sweep = tiny_sweep(tmp.path(), "s");
    let point = sweep.join("phi0.600_rate1em1_seed1");
    let s = sweep.to_str().unwrap();
    std::fs::remove_dir_all(&point).unwrap();
    let mut p = base_case();
    p.n = 100;
    p.strain = 0.4;
    // a foreign run in the point's folder: left alone, left out, named
    let mut foreign = p.clone();
    foreign.seed = 7;
    ok(cg().args(foreign.args(&point)).output().unwrap());
    let before = tree(&point);
    let out = ok(cg().args(["sweep", s, "--status"]).output().unwrap());
    assert!(out.contains("foreign"), "{out}");
    let err = exits(1, &["sweep", s, "--jobs", "1"]);
    assert!(
        err.contains("phi0.600_rate1em1_seed1") && err.contains("another run"),
        "{err}"
    );
    exits(1, &["sweep", s, "--summarise"]);
    assert_eq!(tree(&point), before, "the foreign run was touched");
    // without a checkpoint, a part of another run is named
    let a = tmp.path().join("a");
    let b = tmp.path().join("b");
    ok(cg().args(p.args(&a)).output().unwrap());
    ok(cg().args(foreign.args(&b)).output().unwrap());
    std::fs::remove_file(a.join("checkpoint.bin")).unwrap();
    std::fs::remove_file(a.join("run.toml")).unwrap();
    std::fs::copy(part(&b, "series.parquet", 1), part(&a, "series.parquet", 1)).unwrap();
    let before = tree(&a);
    let o = cg().args(["check", a.to_str().unwrap()]).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(
        said.contains("part-000001") && said.contains("another run"),
        "{said}"
    );
    let err = exits(1, &["analyse", a.to_str().unwrap()]);
    assert!(err.contains("another run"), "{err}");
    assert_eq!(tree(&a), before);
}

/// What a file quotes back is short and escaped, and counts in a header
/// are checked against the file before anything is allocated for them.
#[test]
fn hostile_files_get_short_messages_and_no_huge_allocations() {
    let tmp = tempfile::tempdir().unwrap();
    let t = |name: &str, text: &[u8]| {
        let p = tmp.path().join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let out = tmp.path().join("o");
    let o = out.to_str().unwrap();
    let head = "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n";
    let bounds = "ITEM: BOX BOUNDS xy xz yz pp pp pp\n0 10 0\n0 10 0\n0 10 0\nITEM: ATOMS id radius x y z vx vy vz\n";
    let long = format!("{head}1\n{bounds}1 0.5 {} 1 1 0 0 0\n", "9".repeat(1 << 20));
    let huge = format!("{head}1000000000000\n{bounds}1 0.5 1 1 1 0 0 0\n");
    for (file, says) in [
        (t("long.dump", long.as_bytes()), "bytes in all"),
        (t("huge.dump", huge.as_bytes()), "more than the file's"),
    ] {
        let err = exits(
            1,
            &[
                "import", "lammps", &file, "--out", o, "--rate", "0.1", "--dt", "1e-4",
            ],
        );
        assert!(
            err.contains(says) && err.len() < 600,
            "{} bytes: {}",
            err.len(),
            &err[..err.len().min(600)]
        );
        assert!(!out.exists());
    }
    let mercury = t(
        "m.data",
        b"1000000000000 0 0 0 0 10 10 10\n1 1 1 0 0 0 0.5 0 0 0 0 0 0 1\n",
    );
    let err = exits(
        1,
        &["import", "mercury", &mercury, "--out", o, "--rate", "0.1"],
    );
    assert!(err.contains("more than the file's"), "{err}");
    let binary = t(
        "b.toml",
        b"\x7fELF\x02\x01\x01\x1b[2J\x00\x00garbage = = =\n",
    );
    let err = exits(2, &["run", "--config", &binary, "--out", o]);
    assert!(!err.contains('\u{1b}') && err.len() < 400, "{err}");
    let text = t(
        "l.toml",
        format!("[system]\nn = \"{}\"\n", "x".repeat(1 << 20)).as_bytes(),
    );
    let err = exits(2, &["run", "--config", &text, "--out", o]);
    assert!(
        err.len() < 400 && err.contains("line 2"),
        "{} bytes",
        err.len()
    );
    // a sweep of a million points is refused before its folder is made
    let list = |k: usize, step: f64| {
        (1..=k)
            .map(|i| format!("{}", 0.5 + step * i as f64))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let big = t(
        "big.toml",
        format!(
            "[sweep]\nphi = [{}]\nrate = [{}]\n",
            list(1000, 1e-5),
            list(1000, 1e-3)
        )
        .as_bytes(),
    );
    let err = exits(2, &["sweep", &big, "--out", o, "--status"]);
    assert!(err.contains("--max-points"), "{err}");
    assert!(!out.exists());
}

/// Odd but legal requests get the answer asked for or a refusal: a
/// summary given twice counts once, a strain beyond the run is refused,
/// a summary with an extreme value is drawn in bounded time.
#[test]
fn odd_requests_get_right_answers_or_refusals() {
    let tmp = tempfile::tempdir().unwrap();
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data");
    let summary = data.join("mercury_reproduction_summary.parquet");
    let s = summary.to_str().unwrap();
    let once = cg()
        .args(["fit", s, "--model", "bagnold", "--json"])
        .output()
        .unwrap();
    let twice = cg()
        .args(["fit", s, s, "--model", "bagnold", "--json"])
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&twice.stderr).contains("counted once"));
    assert_eq!(
        twice.stdout, once.stdout,
        "a repeated summary changed the fit"
    );
    assert_eq!(twice.status.code(), once.status.code());
    assert!(once.stdout.len() > 100);
    let run = tmp.path().join("r");
    ok(cg().args(base_case().args(&run)).output().unwrap());
    let r = run.to_str().unwrap();
    for strain in ["1e6", "3", "1e300"] {
        let err = exits(2, &["layers", r, "--at-strain", strain]);
        assert!(err.contains("span strain"), "{err}");
    }
    exits(0, &["layers", r, "--at-strain", "0.5"]);
    // tau = 1e308 in one row
    let mut rows = cg_analysis::table::read(&summary).unwrap();
    rows[0].tau = 1e308;
    rows[1].p = 1e-300;
    let extreme = tmp.path().join("extreme.parquet");
    cg_analysis::table::write(&extreme, &rows).unwrap();
    let mut child = cg()
        .args([
            "plot",
            "flow-curves",
            extreme.to_str().unwrap(),
            "--out",
            tmp.path().join("f").to_str().unwrap(),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    // a plot of a few dozen rows takes seconds; a minute means it runs on
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            panic!("plot flow-curves ran on past a minute on tau = 1e308");
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// Outputs aimed at a sweep's own files are refused; folders that hold
/// no run are bad requests for every reader; a summary that leaves a
/// damaged run out fails, naming it.
#[test]
fn sweep_files_are_guarded_and_exit_codes_are_one_classification() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("s.toml");
    std::fs::write(
        &file,
        TINY_SWEEP.replace("rate = [0.1]", "rate = [0.1, 0.3]"),
    )
    .unwrap();
    let sweep = tmp.path().join("s");
    let s = sweep.to_str().unwrap();
    ok(cg()
        .args(["sweep", file.to_str().unwrap(), "--out", s])
        .output()
        .unwrap());
    let point = sweep.join("phi0.600_rate1em1_seed1");
    let pt = point.to_str().unwrap();
    let before = tree(&sweep);
    exits(
        2,
        &[
            "export",
            pt,
            "--format",
            "xyz",
            "--out",
            &format!("{s}/sweep.json"),
        ],
    );
    exits(
        2,
        &["profile", pt, "--out", &format!("{s}/summary.parquet")],
    );
    exits(
        2,
        &[
            "export",
            pt,
            "--format",
            "xyz",
            "--out",
            &format!("{s}/slurm/array.sh"),
        ],
    );
    assert_eq!(tree(&sweep), before);
    let empty = tmp.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let out = tmp.path().join("x");
    for dir in [s, empty.to_str().unwrap()] {
        exits(2, &["profile", dir, "--out", out.to_str().unwrap()]);
        exits(2, &["layers", dir]);
        exits(2, &["plot", "order", dir, "--out", out.to_str().unwrap()]);
        exits(2, &["analyse", dir]);
    }
    truncate(&part(&point, "series.parquet", 1));
    let err = exits(1, &["sweep", s, "--summarise"]);
    assert!(
        err.contains("phi0.600_rate1em1_seed1") && err.contains("1 of 2 runs"),
        "{err}"
    );
    // the rest is summarised all the same
    assert_eq!(
        cg_analysis::table::read(&sweep.join("summary.parquet"))
            .unwrap()
            .len(),
        1
    );
}

/// The cases an independent probe found after the first round of fixes:
/// links at a sweep's figures and slurm folders and at a new run's table
/// folders, a hard-linked lock, inputs that are not ordinary files, a
/// snapshot interval below one step, runs and sweeps in each other's
/// folders, a refused Slurm folder left empty, outputs aimed at a task's
/// log, one run's row twice with other values.
#[test]
fn the_probes_second_round_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path();
    let elsewhere = root.join("elsewhere");
    std::fs::create_dir(&elsewhere).unwrap();
    let victim = root.join("victim");
    std::fs::write(&victim, b"precious").unwrap();
    let untouched = |what: &str| {
        assert_eq!(
            std::fs::read_dir(&elsewhere).unwrap().count(),
            0,
            "{what} wrote elsewhere"
        );
        assert_eq!(
            std::fs::read(&victim).unwrap(),
            b"precious",
            "{what} changed the victim"
        );
    };
    // a sweep's figures/ and slurm/ as links
    let sweep = tiny_sweep(root, "s");
    let s = sweep.to_str().unwrap();
    std::fs::remove_dir_all(sweep.join("figures")).unwrap();
    std::os::unix::fs::symlink(&elsewhere, sweep.join("figures")).unwrap();
    exits(2, &["sweep", s, "--summarise"]);
    std::os::unix::fs::symlink(&elsewhere, sweep.join("slurm")).unwrap();
    exits(2, &["sweep", s, "--slurm", "--dry-run"]);
    untouched("a linked sweep folder");
    // a new run whose table folder is a link
    let n1 = root.join("n1");
    std::fs::create_dir(&n1).unwrap();
    std::os::unix::fs::symlink(&elsewhere, n1.join("run.parquet")).unwrap();
    let mut small = base_case();
    small.n = 100;
    small.strain = 0.4;
    let o = cg().args(small.args(&n1)).output().unwrap();
    assert!(!o.status.success());
    fails(o);
    untouched("a linked table folder");
    // a hard-linked lock
    let n2 = root.join("n2");
    std::fs::create_dir(&n2).unwrap();
    std::fs::hard_link(&victim, n2.join("run.lock")).unwrap();
    exits(
        2,
        &small
            .args(&n2)
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>(),
    );
    untouched("a hard-linked lock");
    // inputs that are not ordinary files: no read without end, no hang
    let fifo = root.join("fifo");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    for input in ["/dev/zero", fifo.to_str().unwrap(), root.to_str().unwrap()] {
        let err = exits(
            2,
            &[
                "run",
                "--config",
                input,
                "--out",
                root.join("x").to_str().unwrap(),
            ],
        );
        assert!(err.contains("not an ordinary file"), "{input}: {err}");
    }
    // a snapshot a step is refused before any work
    let err = exits(
        2,
        &[
            "run",
            "--out",
            root.join("y").to_str().unwrap(),
            "--snapshot-every",
            "1e-300",
        ],
    );
    assert!(err.contains("output.snapshot_every"), "{err}");
    // runs and sweeps keep to folders of their own
    let run = root.join("r");
    ok(cg().args(small.args(&run)).output().unwrap());
    let file = root.join("s.toml");
    let before = tree(&run);
    exits(
        2,
        &[
            "sweep",
            file.to_str().unwrap(),
            "--out",
            run.to_str().unwrap(),
        ],
    );
    assert_eq!(tree(&run), before);
    let before = tree(&sweep);
    for into in [
        sweep.clone(),
        sweep.join("phi0.600_rate1em1_seed1/../figures"),
    ] {
        let mut case = small.clone();
        case.seed = 5;
        let o = cg().args(case.args(&into)).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{}", into.display());
    }
    assert_eq!(tree(&sweep), before);
    // an output into a run's table folder through a link to it, or from a
    // working folder inside it
    let table_link = root.join("t");
    std::os::unix::fs::symlink(run.join("run.parquet"), &table_link).unwrap();
    let before = tree(&run);
    let into = table_link.join("part-000002.parquet");
    let r = run.to_str().unwrap();
    exits(
        2,
        &[
            "export",
            r,
            "--format",
            "xyz",
            "--out",
            into.to_str().unwrap(),
        ],
    );
    let o = cg()
        .args([
            "export",
            "..",
            "--format",
            "xyz",
            "--out",
            "part-000002.parquet",
        ])
        .current_dir(run.join("run.parquet"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(tree(&run), before);
    // an output aimed at a task's log or marker
    let point = sweep.join("phi0.600_rate1em1_seed1");
    for own in ["log.txt", "running.pid"] {
        let out = point.join(own);
        exits(
            2,
            &[
                "export",
                point.to_str().unwrap(),
                "--format",
                "xyz",
                "--out",
                out.to_str().unwrap(),
            ],
        );
    }
    // a Slurm folder refused before anything is made in it
    let refused = root.join("per%cent");
    exits(
        2,
        &[
            "sweep",
            file.to_str().unwrap(),
            "--out",
            refused.to_str().unwrap(),
            "--slurm",
            "--dry-run",
        ],
    );
    assert!(!refused.exists());
    // the same run's row twice with another value is refused, as a bad
    // request: the inputs given disagree, and the fix is to leave one out
    let summary = sweep.join("summary.parquet");
    let mut rows = cg_analysis::table::read(&summary).unwrap();
    rows[0].tau *= 1.0 + 1e-12;
    let other = root.join("moved.parquet");
    cg_analysis::table::write(&other, &rows).unwrap();
    let err = exits(
        2,
        &[
            "fit",
            summary.to_str().unwrap(),
            other.to_str().unwrap(),
            "--model",
            "bagnold",
        ],
    );
    assert!(err.contains("one run has one result"), "{err}");
}

/// The third probe's findings: every command answers a path of the wrong
/// kind with what it is and what to give (exit 2), and no figure lands
/// among a run's or a sweep's own files.
#[test]
fn wrong_kinds_are_named_and_figures_keep_out_of_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path();
    let sweep = tiny_sweep(root, "s");
    let point = std::fs::read_dir(&sweep)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.join("checkpoint.bin").exists())
        .expect("a point ran");
    let (s, r) = (sweep.to_str().unwrap(), point.to_str().unwrap());
    let summary = sweep.join("summary.parquet");
    let text = root.join("notes.txt");
    std::fs::write(&text, "not a table").unwrap();
    let part = point.join("run.parquet/part-000001.parquet");
    for (args, says) in [
        (
            vec!["analyse", summary.to_str().unwrap()],
            "is a sweep's summary table, not a run",
        ),
        (
            vec!["analyse", part.to_str().unwrap()],
            "is one part of a run's table",
        ),
        (vec!["check", s], "is a sweep folder, not a run"),
        (vec!["run", "--resume", s], "is a sweep folder, not a run"),
        (
            vec!["fit", "--model", "bagnold", r],
            "is a run folder, not a sweep summary",
        ),
        (
            vec!["fit", "--model", "bagnold", text.to_str().unwrap()],
            "is not a sweep summary",
        ),
        (
            vec!["analyse", text.to_str().unwrap()],
            "is not a run's table",
        ),
    ] {
        let err = exits(2, &args);
        assert!(err.contains(says), "{args:?}: {err}");
    }
    // a Parquet file inside a run that is not one of its tables is no part of it
    let stray = point.join("extra.parquet");
    std::fs::copy(&summary, &stray).unwrap();
    let err = exits(2, &["analyse", stray.to_str().unwrap()]);
    assert!(
        err.contains("is a sweep's summary table") || err.contains("is not a run's table"),
        "{err}"
    );
    // figures: never into a table folder; a file is no figure folder; a
    // missing folder is a bad request, not a failure naming a temporary
    let before = std::fs::read_dir(point.join("run.parquet"))
        .unwrap()
        .count();
    let inside = point.join("run.parquet/part-000001");
    exits(
        2,
        &["plot", "snapshot", r, "--out", inside.to_str().unwrap()],
    );
    assert_eq!(
        std::fs::read_dir(point.join("run.parquet"))
            .unwrap()
            .count(),
        before
    );
    let err = exits(
        2,
        &["plot", "flow-curves", s, "--out", summary.to_str().unwrap()],
    );
    assert!(err.contains("is a file"), "{err}");
    let nowhere = root.join("no/such/folder/p.parquet");
    let err = exits(2, &["profile", r, "--out", nowhere.to_str().unwrap()]);
    assert!(
        err.contains("does not exist") && !err.contains(".p.parquet."),
        "{err}"
    );
}

/// A sweep point whose checkpoint cannot be read (or is gone, past the
/// first) is judged by its tables,
/// as the readers judge it: finished where they reach the point's strain
/// (skipped, summarised), else damaged: never resumed, its folder left as
/// it is, named by `--status`, the sweep and `--task`.
#[test]
fn a_sweep_point_with_an_unreadable_checkpoint_is_judged_by_its_tables() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = tiny_sweep(tmp.path(), "s");
    let s = sweep.to_str().unwrap();
    let point = sweep.join("phi0.600_rate1em1_seed1");
    std::fs::write(point.join("checkpoint.bin"), b"").unwrap();
    let out = ok(cg().args(["sweep", s, "--status"]).output().unwrap());
    assert!(
        out.contains("1 finished") && out.contains("0 damaged"),
        "{out}"
    );
    let before = tree(&point);
    exits(0, &["sweep", s, "--jobs", "1"]);
    assert_eq!(tree(&point), before, "a finished point was touched");
    // the sweep extended: the run cannot go on
    let longer = tmp.path().join("s.toml");
    let file = std::fs::read_to_string(&longer).unwrap();
    std::fs::write(&longer, file.replace("strain = 0.4", "strain = 0.6")).unwrap();
    let l = longer.to_str().unwrap();
    let err = exits(0, &["sweep", l, "--out", s, "--jobs", "1"]);
    assert!(
        err.contains("1 damaged") && err.contains("damaged: phi0.600_rate1em1_seed1"),
        "{err}"
    );
    let out = ok(cg().args(["sweep", s, "--status"]).output().unwrap());
    assert!(
        out.contains("damaged") && out.contains("cannot be read"),
        "{out}"
    );
    let err = exits(2, &["sweep", s, "--task", "0"]);
    assert!(err.contains("cannot go on"), "{err}");
    // its tables are summarised as they are: a run of the old strain
    let rows = cg_analysis::table::read(&sweep.join("summary.parquet")).unwrap();
    assert_eq!(rows.len(), 1);
    // (to the half step the last step rounds to)
    assert!((rows[0].strain_total - 0.4).abs() < 1e-3, "{rows:?}");
    let after = tree(&point);
    // the task's log is the sweep's, written beside the run
    let kept = |t: Vec<(PathBuf, &'static str, u64)>| {
        t.into_iter()
            .filter(|(p, _, _)| !p.ends_with("log.txt"))
            .collect::<Vec<_>>()
    };
    assert_eq!(kept(after), kept(before), "a damaged point was touched");
    // a checkpoint gone from a finished run: judged alike, nothing removed
    // (a run stopped before its first checkpoint is the one started again)
    let gone = tiny_sweep(tmp.path(), "g");
    let point = gone.join("phi0.600_rate1em1_seed1");
    std::fs::remove_file(point.join("checkpoint.bin")).unwrap();
    let before = tree(&point);
    let g = gone.to_str().unwrap();
    let out = ok(cg().args(["sweep", g, "--status"]).output().unwrap());
    assert!(out.contains("1 run: 1 finished"), "{out}");
    exits(0, &["sweep", g, "--jobs", "1"]);
    assert_eq!(tree(&point), before, "a finished point was touched");
}
