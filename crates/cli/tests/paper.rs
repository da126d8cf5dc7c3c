//! End-to-end tests of `cg paper`: the plan's runs and costs, the group
//! files it writes, and the figures from the committed summaries.

mod common;

use common::*;

use std::path::Path;

fn data() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data")
}

/// Every point of Table 2 is in the plan once (seed 1, outside the
/// finite-size check), each run's steps are its strain at its rate and
/// time step, and its cost is its particle-steps at the speed given.
#[test]
fn the_plan_costs_every_table_2_point() {
    let out = ok(cg()
        .args(["paper", "plan", "--ns", "100", "--json"])
        .output()
        .unwrap());
    let runs: Vec<serde_json::Value> = serde_json::from_str(&out).unwrap();
    let f = |r: &serde_json::Value, k: &str| r[k].as_f64().unwrap();
    // 91 points, the layering's 2e-4 and 2e-3, seed 2 at 5e-4 and 1e-3,
    // and four finite-size partners
    assert_eq!(runs.len(), 91 + 2 + 2 + 4);
    for phi in [0.55, 0.58, 0.59, 0.62, 0.63, 0.64, 0.65] {
        for rate in [
            5e-6, 1e-5, 5e-5, 1e-4, 5e-4, 1e-3, 5e-3, 1e-2, 5e-2, 0.1, 0.5, 1.0, 10.0,
        ] {
            let n = runs
                .iter()
                .filter(|r| {
                    f(r, "phi") == phi
                        && f(r, "rate") == rate
                        && r["seed"] == 1
                        && r["rule"] != "finite_size"
                })
                .count();
            assert_eq!(n, 1, "phi {phi} rate {rate}");
        }
    }
    for r in &runs {
        let (steps, rate, dt, strain) = (f(r, "steps"), f(r, "rate"), f(r, "dt"), f(r, "strain"));
        assert!((steps * rate * dt / strain - 1.0).abs() < 1e-12, "{r}");
        let ch = 100e-9 * f(r, "n") * steps / 3600.0;
        assert!((f(r, "core_hours") / ch - 1.0).abs() < 1e-12, "{r}");
        assert!(f(r, "core_hours_at_most") >= f(r, "core_hours"));
    }
    let table = ok(cg()
        .args(["paper", "plan", "--ns", "100", "--cores", "16"])
        .output()
        .unwrap());
    for word in [
        "layering",
        "fastest",
        "lowest",
        "total:",
        "16 cores",
        "steady state",
    ] {
        assert!(table.contains(word), "{word}: {table}");
    }
    let e = fails(cg().args(["paper", "plan", "--ns=-1"]).output().unwrap());
    assert!(e.contains("--ns"), "{e}");
}

/// `--write-only` writes each group's sweep file and the commands that run
/// it, and the files are sweeps that `cg sweep` takes as they are.
#[test]
fn the_groups_are_sweep_files() {
    let tmp = tempfile::tempdir().unwrap();
    let out = ok(cg()
        .args([
            "paper",
            "run",
            "--write-only",
            "--group",
            "layering,fastest",
            "--out",
        ])
        .arg(tmp.path())
        .output()
        .unwrap());
    assert_eq!(out.lines().count(), 2, "{out}");
    for g in ["layering", "fastest"] {
        let file = tmp.path().join("paper").join(format!("{g}.toml"));
        let text = std::fs::read_to_string(&file).unwrap();
        assert!(text.contains("background_drag"), "{text}");
        let sweep = tmp.path().join(g);
        ok(cg()
            .arg("sweep")
            .arg(&file)
            .arg("--out")
            .arg(&sweep)
            .args(["--slurm", "--dry-run"])
            .output()
            .unwrap());
        let status = ok(cg()
            .arg("sweep")
            .arg(&sweep)
            .arg("--status")
            .output()
            .unwrap());
        let runs = if g == "layering" { 4 } else { 7 };
        assert!(status.contains(&format!("{runs} runs")), "{status}");
    }
    let e = fails(
        cg().args(["paper", "run", "--write-only", "--group", "nope", "--out"])
            .arg(tmp.path())
            .output()
            .unwrap(),
    );
    assert!(e.contains("nope") && e.contains("layering"), "{e}");
    // a sweep's folder is no folder for a plan
    let e = fails(
        cg().args(["paper", "run", "--write-only", "--out"])
            .arg(tmp.path().join("fastest"))
            .output()
            .unwrap(),
    );
    assert!(e.contains("a folder of its own"), "{e}");
    // a group file whose rule extension cannot be run is refused before
    // it is written again, in one line
    let file = tmp.path().join("paper/fastest.toml");
    let good = std::fs::read_to_string(&file).unwrap();
    for bad in [
        "longer = [{ phi = 0.56, rate = 10.0, strain = 400.0 }]",
        "longer = [{ phi = 0.55, rate = 10.0, strain = 100.0 }]",
        "longer = \"x\"",
    ] {
        std::fs::write(&file, format!("{good}{bad}\n")).unwrap();
        let out = cg()
            .args([
                "paper",
                "run",
                "--write-only",
                "--group",
                "fastest",
                "--out",
            ])
            .arg(tmp.path())
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{bad}");
        let e = fails(out);
        assert_eq!(e.trim().lines().count(), 1, "{bad}: {e}");
        assert!(!e.contains("\\n"), "{e}");
    }
}

/// The figures from data/: every summary that data/paper_figures.txt
/// lists exists, and the three flow figures come out at both widths; a
/// folder with neither a list nor a plan's summaries is refused.
#[test]
fn the_figures_from_the_committed_summaries() {
    let tmp = tempfile::tempdir().unwrap();
    let figs = tmp.path().join("figs");
    ok(cg()
        .args(["paper", "figures"])
        .arg(data())
        .arg("--out")
        .arg(&figs)
        .output()
        .unwrap());
    for name in ["fig2", "fig4", "fig5"] {
        for size in ["single", "double"] {
            for ext in ["png", "svg"] {
                let f = figs.join(format!("{name}_{size}.{ext}"));
                assert!(f.metadata().unwrap().len() > 1000, "{}", f.display());
            }
        }
        let svg = std::fs::read_to_string(figs.join(format!("{name}_single.svg"))).unwrap();
        assert!(svg.contains("width=\"85.0mm\""), "{}", &svg[..200]);
    }
    let e = fails(
        cg().args(["paper", "figures"])
            .arg(tmp.path())
            .arg("--out")
            .arg(tmp.path().join("x"))
            .output()
            .unwrap(),
    );
    assert!(e.contains("paper_figures.txt"), "{e}");
}

/// `cg paper run` runs a group, then the steady-state rule doubles the
/// strain of each short run (at most twice) through `longer` entries in
/// the group's file, and names what is still short; run again, it finds
/// everything done and changes nothing. (Rate 10 at N = 100: 2000 steps
/// a run, whose errors stay unreliable, so the rule goes to its limit.)
#[test]
fn the_steady_state_rule_extends_short_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let run = || {
        ok(cg()
            .args([
                "paper", "run", "--group", "fastest", "--n", "100", "--jobs", "2", "--out",
            ])
            .arg(tmp.path())
            .output()
            .unwrap())
    };
    let out = run();
    let file = tmp.path().join("paper-n100/fastest.toml");
    let text = std::fs::read_to_string(&file).unwrap();
    assert!(text.contains("n = 100"), "{text}");
    let summary = tmp.path().join("paper-n100/fastest/summary.parquet");
    let check = ok(cg()
        .args(["sweep"])
        .arg(tmp.path().join("paper-n100/fastest"))
        .arg("--status")
        .output()
        .unwrap());
    assert!(check.contains("7 runs: 7 finished"), "{check}");
    // every run went on until the rule was met or its limit, 4 x 200
    for line in check.lines().filter(|l| l.starts_with("phi")) {
        let name = line.split_whitespace().next().unwrap();
        let strain: f64 = line.split_whitespace().nth(2).unwrap().parse().unwrap();
        let short = out.contains(&format!("still short: fastest/{name}:"));
        assert!(
            (short && (strain - 800.0).abs() < 0.1) || (!short && strain >= 199.9),
            "{line}\n{out}"
        );
        if strain > 200.1 {
            assert!(
                text.contains(&format!("strain = {}", strain.round())),
                "{name}: {text}"
            );
        }
    }
    assert!(summary.is_file());
    let again = run();
    assert_eq!(std::fs::read_to_string(&file).unwrap(), text, "{again}");
    // the trial's folder is where run's last line says the figures come
    // from: found, and its rate-10 runs (negative stress) named as the
    // reason there is nothing to draw
    let e = fails(
        cg().args(["paper", "figures"])
            .arg(tmp.path())
            .arg("--out")
            .arg(tmp.path().join("figs"))
            .output()
            .unwrap(),
    );
    assert!(
        e.contains("7 runs") && e.contains("1 summaries") && e.contains("negative"),
        "{e}"
    );
}
