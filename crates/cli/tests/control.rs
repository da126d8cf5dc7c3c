//! End-to-end tests of the servos: the pressure control settles, neither
//! rings nor drifts, and returns the volume fraction of the fixed-volume
//! run whose pressure it is given; the shear-stress control returns the
//! rate of the run whose stress it is given; impossible requests are
//! refused before any work.

mod common;

use common::*;

use std::path::Path;

/// `cg analyse --json` of a run.
fn analyse(run: &Path) -> serde_json::Value {
    let out = ok(cg()
        .args(["analyse", "--json", "--no-structure"])
        .arg(run)
        .output()
        .unwrap());
    serde_json::from_str(&out).unwrap()
}

/// The same point of the paper's Table 1 system (300 particles, rate 1e-2,
/// seed 2, four strain units) with the extra flags.
fn run(dir: &Path, phi: f64, extra: &[&str]) {
    run_at(dir, phi, 0.01, 4.0, extra);
}

/// As [`run`] at another rate and strain.
fn run_at(dir: &Path, phi: f64, rate: f64, strain: f64, extra: &[&str]) {
    ok(cg()
        .arg("run")
        .arg("--out")
        .arg(dir)
        .args(["--n", "300", "--seed", "2", "--snapshot-every", "1"])
        .args(["--rate", &rate.to_string(), "--strain", &strain.to_string()])
        .args(["--phi", &phi.to_string()])
        .args(extra)
        .output()
        .unwrap());
}

/// Means of `phi` over blocks of ten series rows (0.1 strain units), with
/// the strain at each block's end: the noise of the 300 particles (0.0015
/// in phi row to row) falls to about 0.0005, far below the steps and
/// overshoots judged here.
fn smoothed(run: &Path) -> Vec<(f64, f64)> {
    let t = cg_format::read::read_table(&run.join("series.parquet")).unwrap();
    let (strain, phi) = (t.f64s("strain").unwrap(), t.f64s("phi").unwrap());
    // row 0 is the packing before the shear
    (1..phi.len() - 9)
        .step_by(10)
        .map(|k| (strain[k + 9], phi[k..k + 10].iter().sum::<f64>() / 10.0))
        .collect()
}

/// At the pressure a fixed-volume run at phi 0.6 measured, the servo
/// started from phi 0.57 and from 0.63:
/// - settles: its smoothed phi comes within a fifth of the starting step
///   of its final mean by strain 2 (measured: 0.5 to 1.0; a servo time of
///   5 strain units over this packing's stiffness `d ln p / d ln phi`
///   of about 18 gives 0.3 for the pure first-order law, the rest is the
///   time the pressure takes to follow the volume);
/// - does not ring: past its final mean it overshoots by less than a
///   quarter of the step (measured: none from below, 13 % from above; a
///   second-order loop damped to 0.4 of critical overshoots by 25 %);
/// - does not drift: `cg analyse` calls the window steady (phi, p and
///   T_g agree between its halves within three standard errors) from
///   before strain 2;
/// - returns the fixed-volume run's phi: within three standard errors
///   combining the run's own with phi's share of the fixed-volume
///   pressure's, `phi sigma_p / (p G)`, with `G = 15` a lower bound on the
///   stiffness measured between phi 0.55 and 0.60 at this rate (18.5),
///   and the two starts agree with each other within three of their
///   errors (no memory of where they came from).
#[test]
fn the_pressure_servo_settles_without_ringing_and_returns_the_volume_runs_phi() {
    let tmp = tempfile::tempdir().unwrap();
    let fixed = tmp.path().join("volume");
    run(&fixed, 0.6, &[]);
    let v = analyse(&fixed);
    let (p, p_err) = (v["p"].as_f64().unwrap(), v["p_err"].as_f64().unwrap());
    assert_eq!(v["control"], "volume");
    assert!(v["phi_err"].is_null() && v["pressure_target"].is_null());
    let mut returned = Vec::new();
    for start in [0.57, 0.63] {
        let dir = tmp.path().join(format!("from{start}"));
        run(&dir, start, &["--pressure", &p.to_string()]);
        // the folder keeps its promises: whole, in order, agreeing with
        // its checkpoint
        let check = ok(cg().arg("check").arg(&dir).output().unwrap());
        assert!(check.contains("sound"), "{check}");
        let s = analyse(&dir);
        assert_eq!(s["control"], "pressure");
        assert_eq!(s["pressure_target"].as_f64(), Some(p));
        let (phi, phi_err) = (s["phi"].as_f64().unwrap(), s["phi_err"].as_f64().unwrap());
        assert!(s["steady"].as_bool().unwrap(), "from {start}: {s}");
        assert!(
            s["strain_discarded"].as_f64().unwrap() < 2.0,
            "from {start}: {s}"
        );
        let curve = smoothed(&dir);
        let last = &curve[curve.len() / 2..];
        let end = last.iter().map(|c| c.1).sum::<f64>() / last.len() as f64;
        let step = end - start;
        let settled = curve
            .iter()
            .find(|c| (c.1 - end).abs() < 0.2 * step.abs())
            .map(|c| c.0);
        assert!(
            settled.is_some_and(|s| s < 2.0),
            "from {start}: settled at {settled:?}: {curve:?}"
        );
        let overshoot = curve
            .iter()
            .map(|c| (c.1 - end) * step.signum())
            .fold(0.0f64, f64::max);
        assert!(
            overshoot < 0.25 * step.abs(),
            "from {start}: overshoot {overshoot} of a step {step}: {curve:?}"
        );
        let of_pressure = 0.6 * p_err / (p * 15.0);
        let tolerance = 3.0 * (phi_err * phi_err + of_pressure * of_pressure).sqrt();
        assert!(
            (phi - 0.6).abs() < tolerance,
            "from {start}: phi {phi} +- {phi_err} against 0.6 (tolerance {tolerance})"
        );
        returned.push((phi, phi_err));
    }
    let [(a, ea), (b, eb)] = returned[..] else {
        unreachable!()
    };
    assert!(
        (a - b).abs() < 3.0 * (ea * ea + eb * eb).sqrt(),
        "the two starts disagree: {a} +- {ea}, {b} +- {eb}"
    );
}

/// At the shear stress a run at rate 1e-2 (phi 0.6) measured, the
/// shear-stress control started at half that rate, with a servo of one
/// strain unit, returns rate 1e-2: within three standard errors combining
/// its own with the rate's share of the fixed-rate stress's, `rate
/// sigma_tau / (tau n)`, with `n = 1` for the flow curve's slope `d ln
/// tau / d ln rate` (the Newtonian slope; at I = 0.15 below jamming the
/// flow is inertial, where Bagnold's 2 is approached, so 1 overstates the
/// share). Its clock is the time of 16 strain units at rate 1e-2: the
/// servo integrates the stress's noise, so at N = 300 the rate wanders by
/// about 5 % over a strain unit or two, and `cg analyse` calls a window
/// steady (the rate, p and T_g agree between its halves) only from about
/// ten strain units on. eta is `tau / rate` from the measured rate.
#[test]
fn the_shear_stress_control_returns_the_rate_of_the_fixed_rate_run() {
    let tmp = tempfile::tempdir().unwrap();
    let fixed = tmp.path().join("rate");
    run(&fixed, 0.6, &[]);
    let v = analyse(&fixed);
    let (tau, tau_err) = (v["tau"].as_f64().unwrap(), v["tau_err"].as_f64().unwrap());
    assert!(v["shear_rate_err"].is_null() && v["shear_stress_target"].is_null());
    let dir = tmp.path().join("stress");
    let start = 0.005;
    run_at(
        &dir,
        0.6,
        start,
        16.0 * start / 0.01,
        &["--shear-stress", &tau.to_string(), "--servo-strain", "1"],
    );
    let check = ok(cg().arg("check").arg(&dir).output().unwrap());
    assert!(check.contains("sound"), "{check}");
    let s = analyse(&dir);
    assert_eq!(s["shear_stress_target"].as_f64(), Some(tau));
    assert!(s["steady"].as_bool().unwrap(), "{s}");
    assert!(s["strain_total"].as_f64().unwrap() > 12.0, "{s}");
    let (rate, err) = (
        s["shear_rate"].as_f64().unwrap(),
        s["shear_rate_err"].as_f64().unwrap(),
    );
    let of_stress = 0.01 * tau_err / tau;
    let tolerance = 3.0 * (err * err + of_stress * of_stress).sqrt();
    assert!(
        (rate - 0.01).abs() < tolerance,
        "rate {rate} +- {err} against 0.01 (tolerance {tolerance})"
    );
    let eta = s["eta"].as_f64().unwrap();
    let expect = s["tau"].as_f64().unwrap() / rate;
    assert!(
        (eta / expect - 1.0).abs() < 0.05,
        "eta {eta} vs tau/rate {expect}"
    );
}

/// A chained sweep (down and up in rate) runs its points in order, each
/// starting from the last state of the one before: the first snapshot of
/// a point is the last of its predecessor, particle for particle. A point
/// asked for before the one it starts from is finished is refused, and
/// leaves nothing behind.
#[test]
fn a_chained_sweep_continues_each_point_from_the_one_before() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("chain.toml");
    std::fs::write(
        &file,
        "[system]\nn = 300\nseed = 2\nphi = 0.6\n[output]\nsnapshot_every = 1.0\n\
         [sweep]\nphi = [0.6]\nrate = [0.02, 0.01, 0.02]\nstrain = 2.0\nchain = true\n",
    )
    .unwrap();
    let dir = tmp.path().join("sweep");
    let names = [
        "k00_phi0.600_rate2em2_seed2",
        "k01_phi0.600_rate1em2_seed2",
        "k02_phi0.600_rate2em2_seed2",
    ];
    let e = fails(
        cg().arg("sweep")
            .arg(&file)
            .arg("--out")
            .arg(&dir)
            .args(["--task", "1"])
            .output()
            .unwrap(),
    );
    assert!(
        e.contains("starts from the end of point 0") && e.contains(names[0]),
        "{e}"
    );
    assert!(!dir.join(names[1]).exists());
    ok(cg()
        .arg("sweep")
        .arg(&dir)
        .args(["--jobs", "2"])
        .output()
        .unwrap());
    let snaps = |name: &str| {
        cg_format::read::read_snapshots(&dir.join(name).join("run.parquet"))
            .unwrap()
            .0
    };
    let by_id = |s: &cg_format::read::Snapshot| {
        let mut v: Vec<(u32, [f64; 3])> = (0..s.id.len())
            .map(|k| (s.id[k], s.pos[k].to_array()))
            .collect();
        v.sort_by_key(|x| x.0);
        v
    };
    for k in 1..3 {
        let (before, after) = (snaps(names[k - 1]), snaps(names[k]));
        let (end, start) = (before.last().unwrap(), &after[0]);
        assert_eq!(by_id(start), by_id(end), "point {k}");
        assert_eq!(start.sim_box.offset, end.sim_box.offset, "point {k}");
        assert!(finished(&dir.join(names[k])));
    }
    let status = ok(cg()
        .arg("sweep")
        .arg(&dir)
        .arg("--status")
        .output()
        .unwrap());
    assert!(status.contains("3 runs: 3 finished"), "{status}");
}

/// An impossible request is refused before any work, naming the key and
/// what to change; nothing is written.
#[test]
fn impossible_pressure_requests_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let config = tmp.path().join("fixed.toml");
    std::fs::write(&config, "[shear]\npressure = 5.0\n").unwrap();
    let cases: [(&[&str], &str); 8] = [
        (&["--shear-stress", "-1"], "shear.shear_stress"),
        (&["--shear-stress", "inf"], "shear.shear_stress"),
        (&["--pressure", "-1"], "shear.pressure"),
        (&["--pressure", "NaN"], "shear.pressure"),
        (&["--pressure", "0"], "shear.pressure"),
        // a mean overlap of a sixth of the smallest radius
        (&["--pressure", "1e5"], "lower the pressure"),
        // a servo time of 0.5 at rate 1: under 100 contact durations
        (
            &["--pressure", "5", "--rate", "1", "--servo-strain", "0.5"],
            "shear.servo_strain",
        ),
        (&["--config", config.to_str().unwrap()], "shear.control"),
    ];
    for (k, (flags, expect)) in cases.iter().enumerate() {
        let dir = tmp.path().join(format!("r{k}"));
        let err = fails(
            cg().arg("run")
                .arg("--out")
                .arg(&dir)
                .args(["--n", "300"])
                .args(*flags)
                .output()
                .unwrap(),
        );
        assert!(err.contains(expect), "{flags:?}: {err}");
        assert!(!dir.exists(), "{flags:?}: wrote {}", dir.display());
    }
}
