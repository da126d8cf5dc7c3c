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

use cg_sim::rng::Rng;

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
    for t in cg_sim::folder::files::TABLES {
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
                    format!(
                        "writing {}",
                        name.trim_start_matches('.').trim_end_matches(".tmp")
                    )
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
            .env(cg_sim::fault::VAR, format!("{point}:{n}"))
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
            analyse_ok: false,
            resume_ok: false,
            resume_says: None,
        },
        Damage {
            name: "checkpoint not a checkpoint",
            harm: |d| std::fs::write(d.join("checkpoint.bin"), b"PAR1 what is this").unwrap(),
            file: Some("checkpoint.bin"),
            says: "wrong magic number",
            analyse_ok: false,
            resume_ok: false,
            resume_says: None,
        },
        Damage {
            name: "checkpoint of another run, run.toml deleted",
            harm: |d| {
                let other = d.with_file_name(format!(
                    "{}-other",
                    d.file_name().unwrap().to_string_lossy()
                ));
                let mut a = base_case().args(&other);
                let k = a.iter().position(|s| s == "--seed").unwrap();
                a[k + 1] = "99".into();
                ok(cg().args(&a).output().unwrap());
                std::fs::copy(other.join("checkpoint.bin"), d.join("checkpoint.bin")).unwrap();
                std::fs::remove_file(d.join("run.toml")).unwrap();
            },
            file: Some("checkpoint.bin"),
            says: "belongs to another run: system.seed = 99 here, 1 in the tables",
            analyse_ok: false,
            resume_ok: false,
            resume_says: None,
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
            ok(analyse);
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
        .env(cg_sim::fault::VAR, "write:12")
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
