//! End-to-end tests: the real `cg` binary in temporary folders.

mod common;

use common::*;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A small, quick run (about a second of shear).
fn small_run(dir: &Path) -> Vec<String> {
    [
        "--out",
        dir.to_str().unwrap(),
        "--n",
        "400",
        "--phi",
        "0.6",
        "--rate",
        "0.05",
        "--strain",
        "0.6",
        "--snapshot-every",
        "0.1",
        "--threads",
        "1",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

#[test]
fn contact_reports_the_paper_constants() {
    let out = ok(cg().args(["contact", "--json"]).output().unwrap());
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for key in [
        "k_n",
        "gamma_n",
        "t_c",
        "e_n",
        "t_c_measured",
        "e_n_measured",
    ] {
        assert!(v[key].is_f64(), "{key} missing in {out}");
    }
    // Table 1: gamma_n 2159 and t_c 0.49 to the digits the paper gives
    assert!((v["gamma_n"].as_f64().unwrap() - 2159.0).abs() < 3.0);
    assert!((v["t_c"].as_f64().unwrap() - 0.49).abs() < 0.005);
    assert!((v["e_n"].as_f64().unwrap() - 0.804).abs() < 1e-9);
    let human = ok(cg().arg("contact").output().unwrap());
    assert!(human.contains("t_c") && human.contains("measured"));
}

/// Every configuration shipped in data/ is valid as it stands: the run file
/// says what the built-in defaults say, and each sweep file makes its
/// manifest (the Slurm scripts without submitting, so nothing runs).
#[test]
fn the_shipped_configurations_are_valid() {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data");
    let contact = |extra: &[&str]| -> serde_json::Value {
        serde_json::from_str(&ok(cg()
            .args(["contact", "--json"])
            .args(extra)
            .output()
            .unwrap()))
        .unwrap()
    };
    let paper = data.join("paper.toml");
    assert_eq!(
        contact(&["--config", paper.to_str().unwrap()]),
        contact(&[]),
        "data/paper.toml and the built-in defaults disagree"
    );
    let tmp = tempfile::tempdir().unwrap();
    let mut sweeps = 0;
    for entry in std::fs::read_dir(&data).unwrap() {
        let file = entry.unwrap().path();
        let text = std::fs::read_to_string(&file).unwrap_or_default();
        if file.extension().is_none_or(|e| e != "toml") || !text.contains("[sweep]") {
            continue;
        }
        let out = tmp.path().join(file.file_stem().unwrap());
        ok(cg()
            .arg("sweep")
            .arg(&file)
            .arg("--out")
            .arg(&out)
            .args(["--slurm", "--dry-run"])
            .output()
            .unwrap());
        let status = ok(cg()
            .arg("sweep")
            .arg(&out)
            .arg("--status")
            .output()
            .unwrap());
        assert!(
            status.contains("not started"),
            "{}: {status}",
            file.display()
        );
        sweeps += 1;
    }
    assert!(sweeps >= 5, "only {sweeps} sweep files found in data/");
}

#[test]
fn bad_input_gets_one_readable_line() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("r");
    let nope = tmp.path().join("nope");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["run", "--out", out.to_str().unwrap(), "--phi", "0.95"],
            "system.phi",
        ),
        (
            vec!["run", "--out", out.to_str().unwrap(), "--rate", "1e-300"],
            "which no run finishes",
        ),
        (
            vec!["run", "--out", out.to_str().unwrap(), "--threads", "100000"],
            "more than 16 times",
        ),
        (vec!["analyse", nope.to_str().unwrap()], "does not exist"),
        // the time-step study refuses, before preparing anything, a
        // trajectory time longer than a run and a reference that cannot
        // take whole steps
        (
            vec![
                "study",
                "timestep",
                "--out",
                out.to_str().unwrap(),
                "--trajectory-time",
                "1e300",
            ],
            "short-time",
        ),
        (
            vec![
                "study",
                "timestep",
                "--out",
                out.to_str().unwrap(),
                "--steps-per-contact",
                "10,12.5",
            ],
            "--steps-per-contact as a whole",
        ),
        (
            vec![
                "study",
                "timestep",
                "--out",
                out.to_str().unwrap(),
                "--strain",
                "1",
                "--discard",
                "0.95",
            ],
            "lengthen --strain",
        ),
        (
            vec!["run", "--out", out.to_str().unwrap(), "--phi", "NaN"],
            "system.phi",
        ),
        (
            vec![
                "run",
                "--out",
                out.to_str().unwrap(),
                "--steps-per-contact",
                "1",
            ],
            "numerics.steps_per_contact",
        ),
        (
            vec!["run", "--out", out.to_str().unwrap(), "--rate", "-1"],
            "shear.rate",
        ),
        (
            vec!["run", "--out", out.to_str().unwrap(), "--n", "10"],
            "system.n",
        ),
        (
            vec!["run", "--resume", tmp.path().to_str().unwrap()],
            "no checkpoint.bin",
        ),
        (
            vec![
                "run",
                "--out",
                out.to_str().unwrap(),
                "--background-drag",
                "-1",
            ],
            "shear.background_drag",
        ),
        (
            vec![
                "run",
                "--out",
                out.to_str().unwrap(),
                "--background-drag",
                "1e6",
            ],
            "shear.background_drag",
        ),
        (
            vec![
                "run",
                "--resume",
                tmp.path().to_str().unwrap(),
                "--strain",
                "5",
                "--phi",
                "0.5",
            ],
            "only --strain",
        ),
        (
            vec!["run", "--out", out.to_str().unwrap(), "--n", "1000000000"],
            "GB of memory",
        ),
        (
            vec!["run", "--out", out.to_str().unwrap(), "--rate", "1e4"],
            "not one step would run",
        ),
    ];
    for (args, needle) in cases {
        let o = cg().args(&args).output().unwrap();
        // every one is a mistake in the request
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let err = fails(o);
        assert!(
            err.contains(needle),
            "{args:?}: expected '{needle}' in: {err}"
        );
        assert_eq!(err.trim().lines().count(), 1, "one line please: {err}");
    }
    assert!(!out.exists(), "a refused run must not create its folder");
    // a config file with a typo
    let cfg = tmp.path().join("bad.toml");
    std::fs::write(&cfg, "[system]\nphii = 0.5\n").unwrap();
    let err = fails(
        cg().args([
            "run",
            "--out",
            out.to_str().unwrap(),
            "--config",
            cfg.to_str().unwrap(),
        ])
        .output()
        .unwrap(),
    );
    assert!(err.contains("phii"), "{err}");
    // a binary file is a bad request like any other config error (exit 2)
    std::fs::write(&cfg, [0u8, 159, 146, 150, 255]).unwrap();
    let out_ = cg()
        .args([
            "run",
            "--out",
            out.to_str().unwrap(),
            "--config",
            cfg.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(out_.status.code(), Some(2));
    assert!(fails(out_).contains("not a text file"));
}

/// kill -9 in the middle of a run leaves every table readable up to the
/// last snapshot and a checkpoint; resuming ends bit for bit where an
/// uninterrupted run ends.
#[test]
fn kill_nine_then_resume_equals_uninterrupted() {
    let tmp = tempfile::tempdir().unwrap();
    let whole = tmp.path().join("whole");
    let killed = tmp.path().join("killed");
    ok(cg().arg("run").args(small_run(&whole)).output().unwrap());

    let mut child = cg()
        .arg("run")
        .args(small_run(&killed))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // wait for the second snapshot to appear, then kill without warning
    let start = Instant::now();
    loop {
        let n = std::fs::read_dir(killed.join("run.parquet"))
            .map(|d| d.count())
            .unwrap_or(0);
        if n >= 2 {
            break;
        }
        if child.try_wait().unwrap().is_some() || start.elapsed() > Duration::from_secs(120) {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    std::thread::sleep(Duration::from_millis(30));
    let _ = child.kill(); // SIGKILL on Unix
    child.wait().unwrap();
    // the kill must have landed mid-run, or the resume below proves nothing
    assert!(
        !finished(&killed),
        "the run finished before the kill; make small_run longer"
    );

    // everything on disk is readable as it stands
    for table in ["run.parquet", "contacts.parquet", "series.parquet"] {
        cg_format::read::read_table(&killed.join(table))
            .unwrap_or_else(|e| panic!("{table} unreadable after kill: {e}"));
    }
    assert!(killed.join("checkpoint.bin").exists());

    ok(cg()
        .args([
            "run",
            "--resume",
            killed.to_str().unwrap(),
            "--threads",
            "2",
        ])
        .output()
        .unwrap());
    for table in ["run.parquet", "contacts.parquet", "series.parquet"] {
        assert_eq!(
            parts(&whole, table),
            parts(&killed, table),
            "{table} differs after kill and resume"
        );
    }
    let status: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(killed.join("status.json")).unwrap())
            .unwrap();
    assert_eq!(status["phase"], "finished");
}

/// SIGTERM to a sweep stops it and its running task (no process left
/// behind), exit 130; the interrupted run resumes when the sweep is run
/// again, and `cg run` answers SIGTERM the same way.
#[test]
fn sigterm_stops_a_sweep_and_its_children() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("slow.toml");
    std::fs::write(
        &cfg,
        "[system]\nn = 300\n[prepare]\nrelax_time = 5.0\n[output]\nsnapshot_every = 0.25\n[sweep]\nphi = [0.6]\nrate = [5e-3]\nstrain = 1.5\n",
    )
    .unwrap();
    let out = tmp.path().join("sweep");
    let child = cg()
        .args([
            "sweep",
            cfg.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let run = out.join("phi0.600_rate5em3_seed1");
    let start = Instant::now();
    while status(&run)["strain"].as_f64().is_none_or(|s| s < 0.3)
        && start.elapsed() < Duration::from_secs(120)
    {
        std::thread::sleep(Duration::from_millis(10));
    }
    let task = std::fs::read_to_string(run.join("running.pid")).unwrap();
    let task_pid = task.split_whitespace().next().unwrap().to_string();
    let _ = Command::new("bash")
        .args(["-c", &format!("kill -TERM {}", child.id())])
        .status();
    let out_ = child.wait_with_output().unwrap();
    assert_eq!(
        out_.status.code(),
        Some(130),
        "{}",
        String::from_utf8_lossy(&out_.stderr)
    );
    assert!(String::from_utf8_lossy(&out_.stderr).contains("stopped by a signal"));
    // the task is gone (or a zombie of init's, which counts as gone)
    let alive = std::fs::read_to_string(format!("/proc/{task_pid}/stat")).is_ok_and(|st| {
        !st.rsplit(')')
            .next()
            .unwrap_or("")
            .trim_start()
            .starts_with('Z')
    });
    assert!(!alive, "the sweep's task {task_pid} outlived it");
    assert!(!finished(&run));
    ok(cg()
        .args(["sweep", out.to_str().unwrap()])
        .output()
        .unwrap());
    assert!(finished(&run));
}

/// `cg bench --json` on a tiny system: the numbers it promises, in the
/// debug build too (where clap checks its argument table).
#[test]
fn bench_reports_json() {
    let out = ok(cg()
        .args([
            "bench", "--n", "300", "--phi", "0.5", "--steps", "50", "--warmup", "10", "--json",
        ])
        .output()
        .unwrap());
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let r = &v[0];
    assert_eq!(r["n"], 300);
    assert_eq!(r["steps"], 50);
    assert!(r["ns_per_particle_step"].as_f64().unwrap() > 0.0, "{r}");
}

/// Python readers (pyarrow, polars) open the files and find the documented
/// columns. Runs when python3 with pyarrow and polars is available, and is
/// required to run where CG_REQUIRE_PYTHON is set (CI).
#[test]
fn python_readers_open_the_run() {
    if !python_has(&["pyarrow", "polars"]) {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("r");
    ok(cg().arg("run").args(small_run(&dir)).output().unwrap());
    let out = python_check("check_run.py", &[&dir]);
    assert!(out.starts_with("ok:"), "{out}");
}

/// `cg study timestep`'s measures without sampling noise, on a small
/// packing: the energy balance closes to second order in dt, the skin
/// leaves the trajectory alone to rounding, the time step moves it, and f32
/// arithmetic moves it less than the time step does. The chart redraws
/// from the table.
#[test]
fn the_timestep_study_resolves_the_time_step_without_noise() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("study");
    ok(cg()
        .args(["study", "timestep", "--out", out.to_str().unwrap()])
        .args(["--n", "400", "--phi", "0.6", "--rate", "0.05"])
        .args(["--strain", "0.4", "--discard", "0.1"])
        .args(["--steps-per-contact", "10,20,40", "--skins", "0.25,0.5"])
        .args(["--mixed", "20", "--stability", "8"])
        .output()
        .unwrap());
    let rows: Vec<serde_json::Value> =
        serde_json::from_str(&std::fs::read_to_string(out.join("timestep.json")).unwrap()).unwrap();
    let row = |spc: f64, skin: f64, precision: &str| {
        rows.iter()
            .find(|r| {
                r["steps_per_contact"] == spc && r["skin"] == skin && r["precision"] == precision
            })
            .unwrap_or_else(|| panic!("no row t_c/{spc} skin {skin} {precision}"))
    };
    let f = |r: &serde_json::Value, k: &str| r[k].as_f64().unwrap_or_else(|| panic!("{k}: {r}"));
    // velocity Verlet with the trapezoid-integrated account closes the
    // balance to second order: halving dt divides the residual by 4. Higher
    // orders at t_c/10 and the sampled window move the ratio by a few per
    // cent (3.9 to 4.2 measured here and at N = 4096); a first-order defect
    // would give 2, a term missing from the account a ratio near 1
    for skin in [0.25, 0.5] {
        let e = |spc| f(row(spc, skin, "double"), "energy_residual");
        for (coarse, fine) in [(10.0, 20.0), (20.0, 40.0)] {
            let ratio = e(coarse) / e(fine);
            assert!(
                (3.0..5.3).contains(&ratio),
                "t_c/{coarse} over t_c/{fine}: {ratio}"
            );
        }
    }
    // the reference is t_c/40 at skin 0.25: the other skin only reorders the
    // sums, a difference at f64 rounding, 2e-15 of a diameter measured; the
    // bound leaves a factor 500 for its growth over five contact times,
    // where a difference grows about 7 times (measured from one to five
    // contact times at N = 4096)
    let same_dt = f(row(40.0, 0.5, "double"), "trajectory");
    assert!(
        same_dt < 1e-12,
        "the skin moved the trajectory by {same_dt}"
    );
    let d10 = f(row(10.0, 0.25, "double"), "trajectory");
    let d20 = f(row(20.0, 0.25, "double"), "trajectory");
    assert!(d10 > d20 && d20 > 1e3 * same_dt, "{d10} {d20}");
    // f32 rounding (about 6e-8 relative) moves the trajectory, but by
    // less than the step from t_c/20 to t_c/40 does
    let mixed = f(row(20.0, 0.25, "mixed"), "trajectory_vs_double");
    assert!(
        mixed > same_dt && mixed < 1e-2 * d20,
        "mixed moved it by {mixed}, dt by {d20}"
    );
    for chart in ["timestep.png", "timestep-exact.png", "timestep.md"] {
        assert!(out.join(chart).exists(), "{chart}");
    }
    let again = tmp.path().join("again.png");
    ok(cg()
        .args(["plot", "timestep"])
        .arg(out.join("timestep.json"))
        .arg("--out")
        .arg(&again)
        .output()
        .unwrap());
    assert!(tmp.path().join("again-exact.png").exists());
}

fn write_sweep(dir: &Path) -> PathBuf {
    let cfg = dir.join("tiny.toml");
    std::fs::write(
        &cfg,
        "[system]\nn = 300\n[prepare]\nrelax_time = 5.0\n[output]\nsnapshot_every = 0.25\n[sweep]\nphi = [0.6]\nrate = [0.1, 0.3]\nstrain = 1.5\n",
    )
    .unwrap();
    cfg
}

/// A tiny sweep runs, its summary holds one row per run with the documented
/// columns, the figures are valid PNG and SVG; a second invocation skips
/// the finished runs without touching them.
#[test]
fn a_tiny_sweep_ends_in_a_summary_and_figures() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write_sweep(tmp.path());
    let out = tmp.path().join("sweep");
    ok(cg()
        .args([
            "sweep",
            cfg.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--jobs",
            "2",
        ])
        .output()
        .unwrap());
    let summary = out.join("summary.parquet");
    let t = cg_format::read::read_table(&summary).unwrap();
    assert_eq!(t.rows(), 2);
    // every number column the summary declares, finite in a finished run
    for col in cg_analysis::table::COLUMNS {
        if let cg_analysis::table::Value::Number(..) = col.value {
            let v = t
                .f64s(col.name)
                .unwrap_or_else(|e| panic!("{}: {e}", col.name));
            assert!(v.iter().all(|x| x.is_finite()), "{}: {v:?}", col.name);
        }
    }
    for name in ["viscosity", "friction", "temperature"] {
        let png = std::fs::read(out.join("figures").join(format!("{name}.png"))).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{name}.png");
        let svg = std::fs::read_to_string(out.join("figures").join(format!("{name}.svg"))).unwrap();
        assert!(svg.contains("<svg") && svg.contains("</svg>"), "{name}.svg");
    }
    let status = ok(cg()
        .args(["sweep", out.to_str().unwrap(), "--status"])
        .output()
        .unwrap());
    assert!(status.contains("2 finished"), "{status}");
    // rerunning finds nothing to do and leaves the runs alone
    let part = out.join("phi0.600_rate1em1_seed1/run.parquet/part-000000.parquet");
    let before = std::fs::metadata(&part).unwrap().modified().unwrap();
    ok(cg()
        .args(["sweep", out.to_str().unwrap()])
        .output()
        .unwrap());
    assert_eq!(
        before,
        std::fs::metadata(&part).unwrap().modified().unwrap()
    );
    // the analysis of one run, as JSON with the documented keys
    let json = ok(cg()
        .args([
            "analyse",
            out.join("phi0.600_rate1em1_seed1").to_str().unwrap(),
            "--json",
        ])
        .output()
        .unwrap());
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
    let columns: Vec<&str> = cg_analysis::table::COLUMNS.iter().map(|c| c.name).collect();
    assert_eq!(keys.len(), columns.len(), "{keys:?}");
    assert!(columns.iter().all(|c| keys.contains(c)), "{keys:?}");
    // two sweeps drawn together; a table that is not a summary is refused
    let both = tmp.path().join("both");
    ok(cg()
        .args(["plot", "flow-curves", out.to_str().unwrap()])
        .arg(&summary)
        .args(["--out", both.to_str().unwrap()])
        .output()
        .unwrap());
    for name in [
        "viscosity",
        "fabric_anisotropy",
        "stress_angle",
        "fabric_angle",
        "n1",
        "n2",
    ] {
        assert!(both.join(format!("{name}.svg")).exists(), "{name}");
    }
    let series = out.join("phi0.600_rate1em1_seed1/series.parquet/part-000000.parquet");
    let msg = fails(
        cg().args(["plot", "flow-curves", out.to_str().unwrap()])
            .arg(&series)
            .args(["--out", both.to_str().unwrap()])
            .output()
            .unwrap(),
    );
    assert!(msg.contains("not a sweep summary"), "{msg}");
    // the order parameter against strain of both runs
    let order = tmp.path().join("order");
    ok(cg()
        .args(["plot", "order", "--out", order.to_str().unwrap()])
        .arg(out.join("phi0.600_rate1em1_seed1"))
        .arg(out.join("phi0.600_rate3em1_seed1"))
        .output()
        .unwrap());
    let png = std::fs::read(order.with_extension("png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
}

/// A sweep killed with its whole process group (as a closed terminal or a
/// lost session does) after its first run finished and during its second,
/// then started again: the finished run is not touched, the interrupted one
/// resumes, the summary holds both.
#[test]
fn an_interrupted_sweep_loses_no_finished_run() {
    use std::os::unix::process::CommandExt;
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("two.toml");
    // the second point (shear rate 5e-3, 30 000 steps) is caught between
    // two of its checkpoints
    std::fs::write(
        &cfg,
        "[system]\nn = 300\n[prepare]\nrelax_time = 5.0\n[output]\nsnapshot_every = 0.25\n[sweep]\nphi = [0.6]\nrate = [0.1, 5e-3]\nstrain = 1.5\n",
    )
    .unwrap();
    let out = tmp.path().join("sweep");
    let mut child = cg()
        .args([
            "sweep",
            cfg.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args(["--jobs", "1"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .process_group(0)
        .spawn()
        .unwrap();
    let first = out.join("phi0.600_rate1em1_seed1");
    let second = out.join("phi0.600_rate5em3_seed1");
    let sheared = |run: &Path| status(run)["strain"].as_f64().is_some_and(|s| s > 0.0);
    let start = Instant::now();
    while !sheared(&second)
        && child.try_wait().unwrap().is_none()
        && start.elapsed() < Duration::from_secs(120)
    {
        std::thread::sleep(Duration::from_millis(5));
    }
    // bash's builtin, since Debian's essential set has bash but not procps
    let _ = Command::new("bash")
        .args(["-c", &format!("kill -KILL -- -{}", child.id())])
        .status();
    child.wait().unwrap();
    // SIGKILL lands at once but the run's process may take a moment to die
    // (it is not our child, so nothing here reaps it): wait until the
    // kernel has it gone or a zombie, as a user restarting would find it
    let task = std::fs::read_to_string(second.join("running.pid")).unwrap_or_default();
    let pid = task.split_whitespace().next().unwrap_or("0").to_string();
    let dying = Instant::now();
    while std::fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|st| {
        !st.rsplit(')')
            .next()
            .unwrap_or("")
            .trim_start()
            .starts_with('Z')
    }) && dying.elapsed() < Duration::from_secs(10)
    {
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(finished(&first), "the first run did not finish in time");
    assert!(
        !finished(&second),
        "the second run finished before the kill"
    );
    let kept = parts(&first, "run.parquet");
    let part = first.join("run.parquet/part-000000.parquet");
    let stamp = std::fs::metadata(&part).unwrap().modified().unwrap();

    ok(cg()
        .args(["sweep", out.to_str().unwrap()])
        .output()
        .unwrap());
    assert_eq!(parts(&first, "run.parquet"), kept);
    assert_eq!(stamp, std::fs::metadata(&part).unwrap().modified().unwrap());
    assert!(finished(&second));
    let t = cg_format::read::read_table(&out.join("summary.parquet")).unwrap();
    assert_eq!(t.rows(), 2);
}

/// The same sweep file with a larger strain, run again on its folder,
/// extends every finished run to it; any other change is refused.
#[test]
fn a_sweep_whose_strain_grows_extends_its_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("grow.toml");
    let text = |strain: f64, phi: f64| {
        format!(
            "[system]\nn = 300\n[prepare]\nrelax_time = 5.0\n[output]\nsnapshot_every = 0.25\n[sweep]\nphi = [{phi}]\nrate = [0.1]\nstrain = {strain}\n"
        )
    };
    let out = tmp.path().join("sweep");
    let sweep = || {
        cg().args([
            "sweep",
            cfg.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap()
    };
    std::fs::write(&cfg, text(0.5, 0.6)).unwrap();
    ok(sweep());
    let run = out.join("phi0.600_rate1em1_seed1");
    assert_eq!(status(&run)["strain_total"], 0.5);
    std::fs::write(&cfg, text(1.0, 0.6)).unwrap();
    ok(sweep());
    assert!(finished(&run));
    assert_eq!(status(&run)["strain_total"], 1.0);
    assert!((status(&run)["strain"].as_f64().unwrap() - 1.0).abs() < 1e-3);
    std::fs::write(&cfg, text(1.0, 0.61)).unwrap();
    let msg = fails(sweep());
    assert!(msg.contains("different sweep"), "{msg}");
}

/// A run another host is on (a Slurm task on a compute node) counts as
/// running while its marker is fresh, and no second process takes it; once
/// the marker is stale the run is interrupted, and a requeued Slurm task
/// takes its own job's marker over at once.
#[test]
fn a_run_on_another_host_is_left_alone_until_its_heartbeat_stops() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("one.toml");
    std::fs::write(
        &cfg,
        "[system]\nn = 300\n[sweep]\nphi = [0.6]\nrate = [0.1]\nstrain = 0.5\n",
    )
    .unwrap();
    let out = tmp.path().join("sweep");
    let out_s = out.to_str().unwrap();
    // the Slurm scripts without Slurm: the sweep folder and its manifest
    ok(cg()
        .args([
            "sweep",
            cfg.to_str().unwrap(),
            "--out",
            out_s,
            "--slurm",
            "--dry-run",
        ])
        .output()
        .unwrap());
    let run = out.join("phi0.600_rate1em1_seed1");
    std::fs::create_dir_all(&run).unwrap();
    let marker = run.join("running.pid");
    std::fs::write(&marker, "4242 node17.cluster.invalid 9001").unwrap();
    let status = |job: Option<&str>| {
        let mut c = cg();
        c.args(["sweep", out_s, "--status"]);
        match job {
            Some(j) => c.env("SLURM_JOB_ID", j),
            None => c.env_remove("SLURM_JOB_ID"),
        };
        ok(c.output().unwrap())
    };
    let fresh = status(None);
    assert!(
        fresh.contains("running") && fresh.contains("on node17.cluster.invalid"),
        "{fresh}"
    );
    let err = fails(
        cg().args(["sweep", out_s, "--task", "0"])
            .env_remove("SLURM_JOB_ID")
            .output()
            .unwrap(),
    );
    assert!(err.contains("being run by another process"), "{err}");
    assert_eq!(
        std::fs::read_to_string(&marker).unwrap(),
        "4242 node17.cluster.invalid 9001",
        "the other host's marker was touched"
    );
    // the same job, requeued onto this host: its old marker is its own
    assert!(status(Some("9001")).contains("interrupted"));
    assert!(status(Some("9002")).contains("1 running"));
    // an hour without a heartbeat: the node is gone
    std::fs::File::options()
        .write(true)
        .open(&marker)
        .unwrap()
        .set_modified(std::time::SystemTime::now() - Duration::from_secs(3600))
        .unwrap();
    let stale = status(None);
    assert!(
        stale.contains("interrupted") && stale.contains("0 running"),
        "{stale}"
    );
}

/// Bad sweeps and bad run folders get clear messages.
#[test]
fn sweep_and_analyse_refuse_bad_input() {
    let tmp = tempfile::tempdir().unwrap();
    let bad = tmp.path().join("bad.toml");
    std::fs::write(&bad, "[sweep]\nphi = []\nrate = [0.1]\n").unwrap();
    let err = fails(
        cg().args([
            "sweep",
            bad.to_str().unwrap(),
            "--out",
            tmp.path().join("s").to_str().unwrap(),
        ])
        .output()
        .unwrap(),
    );
    assert!(err.contains("empty list"), "{err}");
    std::fs::write(&bad, "[sweep]\nphi = [0.6]\nrate = [0.1]\nsteed = [1]\n").unwrap();
    let err = fails(
        cg().args([
            "sweep",
            bad.to_str().unwrap(),
            "--out",
            tmp.path().join("s").to_str().unwrap(),
        ])
        .output()
        .unwrap(),
    );
    assert!(err.contains("steed"), "{err}");
    let err = fails(
        cg().args(["analyse", tmp.path().to_str().unwrap()])
            .output()
            .unwrap(),
    );
    // the message names the folder given, not its parent
    assert!(
        err.contains("holds no run") && err.contains(&format!("{}:", tmp.path().display())),
        "{err}"
    );
    let err = fails(
        cg().args([
            "analyse",
            tmp.path().to_str().unwrap(),
            "--from-strain",
            "nan",
        ])
        .output()
        .unwrap(),
    );
    assert!(err.contains("finite"), "{err}");
    let err = fails(
        cg().args(["sweep", tmp.path().to_str().unwrap(), "--status"])
            .output()
            .unwrap(),
    );
    assert!(
        err.contains("not a sweep folder") || err.contains("neither"),
        "{err}"
    );
}

/// q4, q6, g(r) and the layer Fourier amplitudes of a sheared snapshot
/// (non-zero Lees-Edwards offset) agree with freud's and numpy's. Runs
/// where python3 has freud; required where CG_REQUIRE_PYTHON is set (CI).
#[test]
fn order_parameters_agree_with_freud() {
    if !python_has(&["freud", "polars"]) {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("r");
    ok(cg().arg("run").args(small_run(&dir)).output().unwrap());
    let json = ok(cg()
        .args([
            "layers",
            dir.to_str().unwrap(),
            "--at-strain",
            "0.5",
            "--json",
        ])
        .output()
        .unwrap());
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert!(
        v["le_offset"].as_f64().unwrap().abs() > 0.1,
        "pick a sheared snapshot"
    );
    let metrics = tmp.path().join("metrics.json");
    std::fs::write(&metrics, json).unwrap();
    let out = python_check("check_structure.py", &[&dir, &metrics]);
    assert!(out.starts_with("ok:"), "{out}");
}

/// The homogeneous-flow validation of docs/validation.md (about a minute in
/// release, several in debug): N = 4096 at phi = 0.58 and 0.62, shear rate
/// 0.1, 10 strain units. The time-averaged velocity profile is straight,
/// p, tau and T_g are steady, and the viscosity rises with phi.
/// `cargo test --release -p cg-cli --test cli -- --ignored homogeneous`
#[test]
#[ignore]
fn homogeneous_flow_at_the_paper_parameters() {
    let tmp = tempfile::tempdir().unwrap();
    let mut eta = Vec::new();
    for phi in ["0.58", "0.62"] {
        let dir = tmp.path().join(phi);
        ok(cg()
            .args([
                "run",
                "--out",
                dir.to_str().unwrap(),
                "--phi",
                phi,
                "--rate",
                "0.1",
                "--strain",
                "10",
                "--snapshot-every",
                "0.25",
            ])
            .output()
            .unwrap());
        let s: serde_json::Value = serde_json::from_str(&ok(cg()
            .args(["analyse", dir.to_str().unwrap(), "--json"])
            .output()
            .unwrap()))
        .unwrap();
        assert_eq!(s["steady"], true, "{phi}: {}", s["steady_note"]);
        assert_eq!(s["layered"], false);
        assert_eq!(s["shear_band"], false);
        eta.push(s["eta"].as_f64().unwrap());
        let prof = dir.join("profile.parquet");
        ok(cg()
            .args([
                "profile",
                dir.to_str().unwrap(),
                "--from-strain",
                "2",
                "--out",
                prof.to_str().unwrap(),
            ])
            .output()
            .unwrap());
        let t = cg_format::read::read_table(&prof).unwrap();
        let (win, y, vx) = (
            t.i64s("window").unwrap(),
            t.f64s("y").unwrap(),
            t.f64s("vx").unwrap(),
        );
        let pts: Vec<(f64, f64)> = (0..y.len())
            .filter(|&k| win[k] == 0)
            .map(|k| (y[k], vx[k]))
            .collect();
        // least-squares line through the profile
        let n = pts.len() as f64;
        let (sy, sv) = (
            pts.iter().map(|p| p.0).sum::<f64>() / n,
            pts.iter().map(|p| p.1).sum::<f64>() / n,
        );
        let slope = pts.iter().map(|p| (p.0 - sy) * (p.1 - sv)).sum::<f64>()
            / pts.iter().map(|p| (p.0 - sy).powi(2)).sum::<f64>();
        let worst = pts
            .iter()
            .map(|p| (p.1 - sv - slope * (p.0 - sy)).abs())
            .fold(0.0, f64::max);
        let ly = 2.0 * sy;
        // the slope is the imposed rate to within the noise of 8 strain
        // units (measured 0.6 %); residuals stay below 3 % of the image speed
        assert!((slope / 0.1 - 1.0).abs() < 0.03, "{phi}: slope {slope}");
        assert!(worst < 0.03 * 0.1 * ly / 2.0, "{phi}: residual {worst}");
    }
    assert!(eta[1] > eta[0], "viscosity should rise with phi: {eta:?}");
}

/// Every model's fit of noisy synthetic data agrees with scipy's
/// `curve_fit` on the points `cg fit --json` gives (tests/python/
/// check_fit.py states the tolerance). Runs where python3 has scipy;
/// required where CG_REQUIRE_PYTHON is set (CI).
#[test]
fn fits_agree_with_scipy_curve_fit() {
    if !python_has(&["scipy", "numpy"]) {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let mut rng = cg_model::rng::Rng::new(17);
    let mut noisy = |v: f64| {
        let e = 0.02 * v.abs();
        (v + e * rng.normal(), e)
    };
    let run = |phi: f64, rate: f64| cg_analysis::Summary {
        phi,
        shear_rate: rate,
        status: cg_format::status::Phase::Finished,
        steady: true,
        ..Default::default()
    };
    let mut tables: Vec<(&str, Vec<cg_analysis::Summary>)> = Vec::new();
    // Bagnold, two volume fractions
    let mut rows = Vec::new();
    for (phi, b) in [(0.58, 4.4e4), (0.6, 9.0e4)] {
        for k in 0..7 {
            let mut r = run(phi, 10f64.powf(-4.0 + k as f64 / 3.0));
            (r.tau, r.tau_err) = noisy(b * r.shear_rate * r.shear_rate);
            rows.push(r);
        }
    }
    tables.push(("bagnold", rows));
    // Shi et al. over I and two softnesses
    let mut rows = Vec::new();
    for k in 0..20 {
        let mut r = run(0.64, 1e-3);
        r.I = 10f64.powf(-3.0 + 3.0 * (k % 10) as f64 / 9.0);
        r.p_star = if k < 10 { 0.01 } else { 0.1 };
        let mu = (0.13 + (0.3 - 0.13) / (1.0 + 0.03 / r.I)) * (1.0 - (r.p_star / 0.2f64).sqrt());
        (r.mu, r.mu_err) = noisy(mu);
        rows.push(r);
    }
    tables.push(("shi", rows));
    // jamming: six volume fractions at one rate
    let mut rows = Vec::new();
    for k in 0..6 {
        let mut r = run(0.56 + 0.012 * k as f64, 1e-3);
        (r.eta, r.eta_err) = noisy(0.08 * (0.643 - r.phi).powf(-2.5));
        rows.push(r);
    }
    tables.push(("jamming", rows));
    // the drag plateau: eta = a C over four drags
    let mut rows = Vec::new();
    for k in 0..4 {
        let mut r = run(0.6, 1e-4);
        r.background_drag = 10f64.powi(k - 1);
        (r.eta, r.eta_err) = noisy(3.2 * r.background_drag);
        rows.push(r);
    }
    tables.push(("drag-plateau", rows));
    // the dilatancy over I and two softnesses, at imposed pressure
    let mut rows = Vec::new();
    for k in 0..16 {
        let mut r = run(0.6, 1e-3);
        r.I = 10f64.powf(-3.0 + 3.0 * (k % 8) as f64 / 7.0);
        r.p_star = if k < 8 { 1e-4 } else { 1e-2 };
        let phi = 0.64 * (1.0 - r.I / 2.5) * (1.0 + r.p_star / 0.4);
        let (v, e) = noisy(phi);
        (r.phi, r.phi_err) = (v, Some(0.1 * e));
        rows.push(r);
    }
    tables.push(("dilatancy", rows));
    for (model, rows) in tables {
        let table = tmp.path().join(format!("{model}.parquet"));
        cg_analysis::table::write(&table, &rows).unwrap();
        let json = ok(cg()
            .arg("fit")
            .arg(&table)
            .args(["--model", model, "--json"])
            .output()
            .unwrap());
        let file = tmp.path().join(format!("{model}.json"));
        std::fs::write(&file, json).unwrap();
        let out = python_check("check_fit.py", &[&file]);
        assert!(out.starts_with("ok:"), "{model}: {out}");
    }
}

/// `cg fit` on a summary whose shear stresses follow Bagnold's law
/// exactly at one volume fraction (1 % error bars, no noise) and a
/// parabola's worth of nonsense at another: the first fit gives back B
/// (to 1e-6, the iteration's tolerance on exact data), the second gives
/// its parameters with the verdict that the law does not describe the
/// data, and the JSON carries both; a missing summary is a bad request
/// (2), a misfit under --strict and a fit of nothing a failure (1).
#[test]
fn cg_fit_gives_back_a_known_law_and_says_what_does_not_fit() {
    let tmp = tempfile::tempdir().unwrap();
    let rows: Vec<cg_analysis::Summary> = (0..16)
        .map(|k| {
            let rate = 10f64.powf(-3.0 + k as f64 / 5.0);
            let (phi, tau) = if k % 2 == 0 {
                (0.6, 2.5e4 * rate * rate)
            } else {
                (0.62, 1.0 + (k as f64 - 8.0).powi(2))
            };
            cg_analysis::Summary {
                phi,
                shear_rate: rate,
                tau,
                tau_err: 0.01 * tau,
                status: cg_format::status::Phase::Finished,
                steady: true,
                ..Default::default()
            }
        })
        .collect();
    let table = tmp.path().join("summary.parquet");
    cg_analysis::table::write(&table, &rows).unwrap();
    let out = ok(cg()
        .args([
            "fit",
            table.to_str().unwrap(),
            "--model",
            "bagnold",
            "--json",
            "--plot",
        ])
        .arg(tmp.path().join("figures/bagnold"))
        .output()
        .unwrap());
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let fits = v["fits"].as_array().unwrap();
    assert_eq!(fits.len(), 2);
    let b = fits[0]["fit"]["Ok"]["values"][0].as_f64().unwrap();
    assert!((b / 2.5e4 - 1.0).abs() < 1e-6, "{b}");
    // exact data: the model goes through every point
    for p in fits[0]["data"].as_array().unwrap() {
        let (y, m) = (p["y"].as_f64().unwrap(), p["model"].as_f64().unwrap());
        assert!((m / y - 1.0).abs() < 1e-6, "{p}");
    }
    for ext in ["png", "svg"] {
        let f = tmp.path().join(format!("figures/bagnold.{ext}"));
        assert!(
            std::fs::metadata(&f).unwrap().len() > 1000,
            "{}",
            f.display()
        );
    }
    assert!(fits[0]["fit"]["Ok"]["misfit"].is_null());
    assert!(
        fits[1]["fit"]["Ok"]["misfit"]
            .as_str()
            .unwrap()
            .contains("does not describe the data")
    );
    assert!(
        fits[1]["fit"]["Ok"]["values"][0]
            .as_f64()
            .unwrap()
            .is_finite()
    );
    let text = ok(cg()
        .args([
            "fit",
            table.to_str().unwrap(),
            "--model",
            "bagnold",
            "--phi",
            "0.6",
        ])
        .output()
        .unwrap());
    assert!(
        text.contains("phi 0.6 (8 points)") && !text.contains("0.62"),
        "{text}"
    );
    let err = fails(
        cg().args([
            "fit",
            tmp.path().join("none").to_str().unwrap(),
            "--model",
            "shi",
        ])
        .output()
        .unwrap(),
    );
    assert!(err.contains("no summary"), "{err}");
    let misfit = [
        "fit",
        table.to_str().unwrap(),
        "--model",
        "bagnold",
        "--phi",
        "0.62",
    ];
    let text = ok(cg().args(misfit).output().unwrap());
    assert!(
        text.contains("B ") && text.contains("does not describe the data"),
        "{text}"
    );
    let out = cg().args(misfit).arg("--strict").output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("phi 0.62 (--strict)"));
    // one point for one parameter: nothing to fit
    let one: Vec<cg_analysis::Summary> = rows.iter().take(1).cloned().collect();
    let single = tmp.path().join("one.parquet");
    cg_analysis::table::write(&single, &one).unwrap();
    let out = cg()
        .args(["fit", single.to_str().unwrap(), "--model", "bagnold"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("no group of the summaries could be fitted")
    );
}

/// `cg profile --every S` adds windows in time after the whole window's
/// mean: each is the mean of the snapshots in its strain span, the same
/// numbers `cg profile --from-strain a --to-strain b` gives for those
/// snapshots (one averaging code); `cg plot kymograph` draws them and
/// refuses a column that is not a field or a table without windows in
/// time; `--every` with `--per-snapshot`, or not positive, is refused.
#[test]
fn profiles_in_time_and_their_kymograph() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("r");
    ok(cg().arg("run").args(small_run(&run)).output().unwrap());
    let prof = |name: &str, extra: &[&str]| {
        let out = tmp.path().join(name);
        ok(cg()
            .arg("profile")
            .arg(&run)
            .args(["--points", "24", "--out", out.to_str().unwrap()])
            .args(extra)
            .output()
            .unwrap());
        cg_format::read::read_table(&out).unwrap()
    };
    // snapshots every 0.1 to 0.6: seven, in windows of 0.25 strain units
    let t = prof("every.parquet", &["--every", "0.25"]);
    let (win, from, to) = (
        t.i64s("window").unwrap(),
        t.f64s("strain_from").unwrap(),
        t.f64s("strain_to").unwrap(),
    );
    let mut spans: Vec<(i64, f64, f64)> = (0..win.len())
        .filter(|&k| win[k] > 0)
        .map(|k| (win[k], from[k], to[k]))
        .collect();
    spans.dedup();
    assert_eq!(spans.len(), 3, "{spans:?}");
    for (w, a, b) in spans {
        assert!(b - a < 0.25 && a < b + 1e-12, "window {w}: {a} to {b}");
        let one = prof(
            &format!("w{w}.parquet"),
            &[
                "--from-strain",
                &(a - 1e-6).max(0.0).to_string(),
                "--to-strain",
                &(b + 1e-6).to_string(),
            ],
        );
        for col in ["volume_fraction", "vx", "tau", "temperature"] {
            let (all, alone) = (t.f64s(col).unwrap(), one.f64s(col).unwrap());
            let mine: Vec<f64> = (0..win.len())
                .filter(|&k| win[k] == w)
                .map(|k| all[k])
                .collect();
            assert_eq!(mine, alone[..24], "window {w}, {col}");
        }
    }
    let every = tmp.path().join("every.parquet");
    let fig = tmp.path().join("k");
    let said = ok(cg()
        .args(["plot", "kymograph"])
        .arg(&every)
        .args(["--field", "vx", "--out", fig.to_str().unwrap()])
        .output()
        .unwrap());
    assert!(said.contains("k.png") && fig.with_extension("png").is_file());
    let e = fails(
        cg().args(["plot", "kymograph"])
            .arg(&every)
            .args(["--field", "strain_from", "--out", fig.to_str().unwrap()])
            .output()
            .unwrap(),
    );
    assert!(
        e.contains("not a field") && e.contains("volume_fraction"),
        "{e}"
    );
    prof("mean.parquet", &[]);
    let e = fails(
        cg().args(["plot", "kymograph"])
            .arg(tmp.path().join("mean.parquet"))
            .args(["--out", fig.to_str().unwrap()])
            .output()
            .unwrap(),
    );
    assert!(e.contains("--every"), "{e}");
    for bad in [
        &["--every", "0.2", "--per-snapshot"][..],
        &["--every", "0"][..],
    ] {
        let e = fails(
            cg().arg("profile")
                .arg(&run)
                .args(["--out", tmp.path().join("x.parquet").to_str().unwrap()])
                .args(bad)
                .output()
                .unwrap(),
        );
        assert!(e.contains("--every"), "{bad:?}: {e}");
    }
    assert!(!tmp.path().join("x.parquet").exists());
}

/// `cg plot layering` draws the committed layering runs of the paper's
/// model and refuses to mix size widths in one diagram, naming the run;
/// `cg plot layers` refuses a run with no layers, saying where its window
/// lies and what to change.
#[test]
fn the_layering_diagram_and_the_layer_profiles() {
    let tmp = tempfile::tempdir().unwrap();
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data");
    let layering = |names: &[&str], out: &Path| {
        cg().args(["plot", "layering"])
            .args(
                names
                    .iter()
                    .map(|n| data.join(format!("{n}_summary.parquet"))),
            )
            .arg("--out")
            .arg(out)
            .output()
            .unwrap()
    };
    let fig = tmp.path().join("diagram");
    let said = ok(layering(
        &["layering_diagram_4096", "layering_diagram_4096_056"],
        &fig,
    ));
    assert!(said.contains("diagram.png") && fig.with_extension("svg").is_file());
    let e = fails(layering(
        &["layering_diagram_4096", "layering_width_w20"],
        &tmp.path().join("mixed"),
    ));
    assert!(
        e.contains("polydispersity 2") && e.contains("plot them apart"),
        "{e}"
    );
    assert!(!tmp.path().join("mixed.png").exists());
    // a folder for --out would name hidden files in it; a folder where the
    // SVG goes refuses both files before either is written
    let e = fails(layering(&["layering_diagram_4096"], tmp.path()));
    assert!(
        e.contains("is a folder") && e.contains("FOLDER/NAME"),
        "{e}"
    );
    std::fs::create_dir(tmp.path().join("q.svg")).unwrap();
    let e = fails(layering(&["layering_diagram_4096"], &tmp.path().join("q")));
    assert!(
        e.contains("q.svg") && e.contains("not an ordinary file"),
        "{e}"
    );
    assert!(!tmp.path().join("q.png").exists());
    let run = tmp.path().join("r");
    ok(cg().arg("run").args(small_run(&run)).output().unwrap());
    let e = fails(
        cg().args(["plot", "layers"])
            .arg(&run)
            .args(["--out", tmp.path().join("l").to_str().unwrap()])
            .output()
            .unwrap(),
    );
    assert!(
        e.contains("no layers along y over strain") && e.contains("does not layer"),
        "{e}"
    );
    assert!(!tmp.path().join("l.png").exists());
}
