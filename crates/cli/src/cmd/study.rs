//! `cg study timestep`: speed against accuracy of the time step and the
//! Verlet skin on one steady state, and where the method breaks.

use std::fmt::Write as _;

use cg_engine::bench::{prepared, sheared_series, sheared_steps};
use cg_model::Params;
use cg_model::params::{Precision, Valid};
use cg_model::state::State;

use crate::args::{TimestepArgs, WidthArgs};
use crate::error::CliError;

/// One setting's outcome.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct Row {
    steps_per_contact: f64,
    dt: f64,
    skin: f64,
    /// The pair forces' arithmetic (f64 in tables written before it was
    /// a choice).
    #[serde(default)]
    precision: Precision,
    seconds: f64,
    ns_per_particle_step: f64,
    seconds_per_strain: f64,
    list_builds: u64,
    p: f64,
    p_err: f64,
    tau: f64,
    tau_err: f64,
    temperature: f64,
    temperature_err: f64,
    p_rel_error: f64,
    tau_rel_error: f64,
    temperature_rel_error: f64,
    /// Twice the combined standard error of the difference from the
    /// reference, relative to it, for p, tau, T_g: errors below it are noise.
    #[serde(default = "nans")]
    noise: [f64; 3],
    /// A mixed-precision row's relative differences from the f64 run at the
    /// same time step and skin, p, tau, T_g.
    #[serde(default)]
    vs_double: Option<[f64; 3]>,
    /// The energy balance of the measured window
    /// ([`cg_model::observe::balance_residual`]): the scheme's own error, no
    /// difference of two noisy means. None: a window of fewer than two
    /// rows, or a table written before it.
    #[serde(default)]
    energy_residual: Option<f64>,
    /// RMS distance between this setting's particles and the reference's,
    /// mean diameters, `--trajectory-time` after one shared steady state
    /// (None: not measured, as for the reference itself).
    #[serde(default)]
    trajectory: Option<f64>,
    /// A mixed-precision row's trajectory distance from the f64 run at the
    /// same time step and skin, mean diameters: what f32 alone moves.
    #[serde(default)]
    trajectory_vs_double: Option<f64>,
}

/// Unknown: what a table written before the noise floor was recorded reads.
fn nans() -> [f64; 3] {
    [f64::NAN; 3]
}

impl Row {
    /// Means and standard errors of p, tau, T_g.
    fn measures(&self) -> [(f64, f64); 3] {
        [
            (self.p, self.p_err),
            (self.tau, self.tau_err),
            (self.temperature, self.temperature_err),
        ]
    }

    /// Whether this is the study's reference: the finest step, the first
    /// skin, in f64.
    fn is_reference(&self, finest: f64, skin: f64) -> bool {
        self.steps_per_contact == finest && self.skin == skin && self.precision == Precision::Double
    }

    /// Whether the `k`th error (p, tau, T_g) is within the noise.
    fn vs_noise(&self, k: usize) -> bool {
        let e = [
            self.p_rel_error,
            self.tau_rel_error,
            self.temperature_rel_error,
        ][k];
        e < self.noise[k]
    }
}

/// The stress chart's points: every setting but the reference.
fn cost_points(rows: &[Row], finest: f64, skin: f64) -> Vec<crate::plot::CostPoint> {
    rows.iter()
        .filter(|r| !r.is_reference(finest, skin))
        .map(|r| crate::plot::CostPoint {
            skin: r.skin,
            mixed: r.precision == Precision::Mixed,
            seconds_per_strain: r.seconds_per_strain,
            errors: vec![r.p_rel_error, r.tau_rel_error, r.temperature_rel_error],
            noise: r.noise.to_vec(),
        })
        .collect()
}

/// The noise-free chart's points: every setting (the reference has an
/// energy residual of its own; its trajectory distance, NaN, is left out).
fn exact_points(rows: &[Row]) -> Vec<crate::plot::CostPoint> {
    rows.iter()
        .map(|r| crate::plot::CostPoint {
            skin: r.skin,
            mixed: r.precision == Precision::Mixed,
            seconds_per_strain: r.seconds_per_strain,
            errors: vec![
                r.energy_residual.map_or(f64::NAN, f64::abs),
                r.trajectory.unwrap_or(f64::NAN),
            ],
            noise: vec![f64::NAN; 2],
        })
        .collect()
}

/// Draw both charts of a study: `<stem>` (the stresses against the
/// reference) and `<stem>-exact` (the measures without sampling noise).
fn charts(
    rows: &[Row],
    finest: f64,
    skin: f64,
    stem: &std::path::Path,
) -> Result<Vec<std::path::PathBuf>, CliError> {
    use crate::plot::{CostChart, cost_accuracy};
    let mut files = cost_accuracy(&cost_points(rows, finest, skin), &CostChart::STRESSES, stem)?;
    if rows
        .iter()
        .any(|r| r.energy_residual.is_some() || r.trajectory.is_some())
    {
        files.extend(cost_accuracy(
            &exact_points(rows),
            &CostChart::EXACT,
            &crate::plot::companion(stem, "-exact"),
        )?);
    }
    Ok(files)
}

/// Redraw the chart of an earlier study from its `timestep.json`.
pub fn replot(
    json: &std::path::Path,
    stem: &std::path::Path,
) -> Result<Vec<std::path::PathBuf>, CliError> {
    let text = cg_format::atomic::read_text(json, cg_format::atomic::MAX_TEXT)?.map_err(|_| {
        CliError::Usage(format!(
            "{}: not text, so not a cg study timestep table",
            json.display()
        ))
    })?;
    let rows: Vec<Row> = serde_json::from_str(&text).map_err(|e| {
        CliError::Usage(format!(
            "{}: not a cg study timestep table: {e}",
            json.display()
        ))
    })?;
    let finest = rows
        .iter()
        .filter(|r| r.precision == Precision::Double)
        .map(|r| r.steps_per_contact)
        .fold(f64::MIN, f64::max);
    let skin = rows.first().map_or(0.0, |r| r.skin);
    charts(&rows, finest, skin, stem)
}

/// Run the study, print and write the table, draw the chart.
pub fn timestep(a: TimestepArgs) -> Result<(), CliError> {
    if a.steps_per_contact.is_empty() || a.skins.is_empty() {
        return Err(CliError::Usage(
            "--steps-per-contact and --skins need at least one value each".into(),
        ));
    }
    if !(a.discard >= 0.0 && a.discard < a.strain) {
        return Err(CliError::Usage(format!(
            "--discard {} must lie in [0, --strain {})",
            a.discard, a.strain
        )));
    }
    // ten series rows (one every 0.01 strain) at least, for a mean and
    // its error
    if a.strain - a.discard < 0.1 {
        return Err(CliError::Usage(format!(
            "the measured window, --strain {} less --discard {}, is under 0.1 strain: lengthen --strain",
            a.strain, a.discard
        )));
    }
    let mut base = Params::default();
    base.system.n = a.n;
    base.system.phi = a.phi;
    base.shear.rate = a.rate;
    let valid = base.validate()?;
    let with = |spc: f64, skin: f64| {
        let mut p = base.clone();
        p.numerics.steps_per_contact = spc;
        p.numerics.skin = skin;
        p
    };
    let mut settings = Vec::new();
    for &skin in &a.skins {
        for &spc in &a.steps_per_contact {
            settings.push(with(spc, skin).validate()?);
        }
    }
    for &spc in &a.mixed {
        let mut p = with(spc, a.skins[0]);
        p.numerics.precision = Precision::Mixed;
        settings.push(p.validate()?);
    }
    // the reference: the finest step at the first skin, in f64
    let finest = a.steps_per_contact.iter().copied().fold(f64::MIN, f64::max);
    let at = settings
        .iter()
        .position(|p| {
            let n = &p.numerics;
            n.steps_per_contact == finest
                && n.skin == a.skins[0]
                && n.precision == Precision::Double
        })
        .expect("the settings hold every step at the first skin in f64");
    let plan = trajectory_plan(&a, &settings, at)?;
    cg_format::folder::refuse_run_file(&a.out)?;
    std::fs::create_dir_all(&a.out).map_err(|e| CliError::io(&a.out, e))?;
    eprintln!("preparing the packing (N = {}, phi = {})", a.n, a.phi);
    let start = prepared(&valid)?;
    let mut rows = Vec::new();
    let mut reference_end = None;
    for (k, p) in settings.iter().enumerate() {
        let n = &p.numerics;
        let mixed = if n.precision == Precision::Mixed {
            ", mixed precision"
        } else {
            ""
        };
        eprintln!("dt = t_c/{}, skin {}{mixed}", n.steps_per_contact, n.skin);
        let (row, end) = measure(p, &start, &a)?;
        rows.push(row);
        if k == at {
            reference_end = Some(end);
        }
    }
    let reference = rows[at].clone();
    eprintln!(
        "trajectories over {} contact durations from one steady state",
        a.trajectory_time
    );
    let end = reference_end.expect("the reference ran");
    trajectories(&a, &settings, &plan, at, end, &mut rows)?;
    let doubles = rows.clone();
    for (k, r) in rows.iter_mut().enumerate() {
        r.p_rel_error = (r.p / reference.p - 1.0).abs();
        r.tau_rel_error = (r.tau / reference.tau - 1.0).abs();
        r.temperature_rel_error = (r.temperature / reference.temperature - 1.0).abs();
        r.noise = noise(&r.measures(), &reference.measures());
        if let Some(t) = f64_twin(&settings, k) {
            let (m, d) = (r.measures(), doubles[t].measures());
            r.vs_double = Some(std::array::from_fn(|k| (m[k].0 / d[k].0 - 1.0).abs()));
        }
    }
    let st = stability(&a, &start, |spc| with(spc, a.skins[0]));
    let md = report(&a, &rows, finest, &st);
    print!("{md}");
    let table = a.out.join("timestep.md");
    std::fs::write(&table, &md).map_err(|e| CliError::io(&table, e))?;
    let json = a.out.join("timestep.json");
    std::fs::write(
        &json,
        serde_json::to_string_pretty(&rows).expect("serialises"),
    )
    .map_err(|e| CliError::io(&json, e))?;
    let files = charts(&rows, finest, a.skins[0], &a.out.join("timestep"))?;
    for f in files.iter().chain([&table, &json]) {
        println!("{}", f.display());
    }
    Ok(())
}

/// Twice the combined standard error of each measure's difference from the
/// reference's, relative to the reference: what an error must exceed to be
/// resolved.
fn noise(row: &[(f64, f64); 3], reference: &[(f64, f64); 3]) -> [f64; 3] {
    std::array::from_fn(|k| 2.0 * row[k].1.hypot(reference[k].1) / reference[k].0.abs())
}

/// For a mixed-precision setting `k`, the f64 setting at the same time
/// step and skin, if the study has one.
fn f64_twin(settings: &[Valid], k: usize) -> Option<usize> {
    let n = &settings[k].numerics;
    if n.precision != Precision::Mixed {
        return None;
    }
    settings.iter().position(|t| {
        let t = &t.numerics;
        t.precision == Precision::Double
            && t.steps_per_contact == n.steps_per_contact
            && t.skin == n.skin
    })
}

/// A whole number of steps: `x` when it is one (to rounding), at least 1.
fn whole(x: f64) -> Option<u64> {
    let r = x.round();
    (r >= 1.0 && (x - r).abs() <= 1e-9 * r).then_some(r as u64)
}

/// Each setting's trajectory run: its steps per contact `m` and the steps
/// `--trajectory-time` takes, when both are whole numbers (None: left out
/// of the comparison). Refuses, before any work, a reference that cannot
/// take part or a time that is not a short one.
fn trajectory_plan(
    a: &TimestepArgs,
    settings: &[Valid],
    at: usize,
) -> Result<Vec<Option<(u64, u64)>>, CliError> {
    let reference = &settings[at];
    let strain = a.trajectory_time * reference.derived().contact_time * a.rate;
    if strain > a.strain {
        return Err(CliError::Usage(format!(
            "--trajectory-time {:e} contact durations is {strain:.3e} strain, more than a run's --strain {}: \
             the comparison is a short-time one (default 5 contact durations)",
            a.trajectory_time, a.strain
        )));
    }
    let plan: Vec<_> = settings
        .iter()
        .map(|p| {
            let m = whole(p.numerics.steps_per_contact)?;
            Some((m, whole(a.trajectory_time * m as f64)?))
        })
        .collect();
    if plan[at].is_none() {
        return Err(CliError::Usage(format!(
            "the trajectory comparison needs whole numbers of steps per contact and of steps in --trajectory-time \
             for the reference, t_c/{} over {} contact durations: give the finest --steps-per-contact as a whole \
             number, and a --trajectory-time that it turns into whole steps",
            reference.numerics.steps_per_contact, a.trajectory_time
        )));
    }
    Ok(plan)
}

/// Fill each row's `trajectory`: its setting's positions against the
/// reference's (row `at`) after `--trajectory-time` contact durations, all
/// from one shared steady state. That state is the reference run's last
/// (`end`) carried on to a whole number of contact durations, so that a
/// setting with a whole number of steps per contact reaches it at a whole
/// step and keeps the same clock (and Lees-Edwards offset). Settings the
/// `plan` leaves out stay None.
fn trajectories(
    a: &TimestepArgs,
    settings: &[Valid],
    plan: &[Option<(u64, u64)>],
    at: usize,
    end: State,
    rows: &mut [Row],
) -> Result<(), CliError> {
    let (m, _) = plan[at].expect("the plan has the reference");
    let extra = (m - end.step % m) % m;
    let shared = sheared_steps(&settings[at], &end, extra, extra, a.threads)?.end;
    let contacts = shared.step / m;
    let ends = settings
        .iter()
        .zip(plan)
        .map(|(p, plan)| {
            plan.map(|(m, steps)| {
                let mut start = shared.clone();
                start.step = contacts * m;
                sheared_steps(p, &start, steps, steps, a.threads).map(|s| s.end)
            })
            .transpose()
        })
        .collect::<Result<Vec<_>, _>>()?;
    let target = ends[at].as_ref().expect("the reference's trajectory ran");
    let d = settings[at].system.mean_diameter;
    for (k, (row, end)) in rows.iter_mut().zip(&ends).enumerate() {
        let Some(end) = end else { continue };
        if k != at {
            row.trajectory = Some(end.rms_distance(target) / d);
        }
        if let Some(Some(twin)) = f64_twin(settings, k).map(|t| &ends[t]) {
            row.trajectory_vs_double = Some(end.rms_distance(twin) / d);
        }
    }
    Ok(())
}

/// Shear `start` with the time step and skin of `p` and measure its cost,
/// its block-averaged p, tau and T_g past `--discard` (relative errors
/// left for the caller, who knows the reference) and the energy balance of
/// that window. Also gives the run's last state.
fn measure(p: &Valid, start: &State, a: &TimestepArgs) -> Result<(Row, State), CliError> {
    let s = sheared_series(p, start, a.strain, 0.01, a.threads)?;
    let kept: Vec<_> = s.rows.iter().filter(|r| r.strain >= a.discard).collect();
    let energy_residual = match (kept.first(), kept.last()) {
        (Some(first), Some(last)) if kept.len() > 1 => Some(last.energy_residual_since(first)),
        _ => None,
    };
    let series = |f: &dyn Fn(&cg_model::observe::SeriesRow) -> f64| {
        kept.iter().map(|r| f(r)).collect::<Vec<f64>>()
    };
    let (pe, te, ge) = (
        cg_analysis::stats::estimate(&series(&|r| r.pressure())),
        cg_analysis::stats::estimate(&series(&|r| r.shear_stress())),
        cg_analysis::stats::estimate(&series(&|r| r.temperature)),
    );
    let row = Row {
        steps_per_contact: p.numerics.steps_per_contact,
        dt: p.derived().dt,
        skin: p.numerics.skin,
        precision: p.numerics.precision,
        seconds: s.seconds,
        ns_per_particle_step: 1e9 * s.seconds / (s.steps as f64 * a.n as f64),
        seconds_per_strain: s.seconds / a.strain,
        list_builds: s.builds,
        p: pe.mean,
        p_err: pe.err,
        tau: te.mean,
        tau_err: te.err,
        temperature: ge.mean,
        temperature_err: ge.err,
        p_rel_error: f64::NAN,
        tau_rel_error: f64::NAN,
        temperature_rel_error: f64::NAN,
        noise: nans(),
        vs_double: None,
        energy_residual,
        trajectory: None,
        trajectory_vs_double: None,
    };
    Ok((row, s.end))
}

/// How a table names a precision (as the configuration does).
fn precision_name(p: Precision) -> &'static str {
    match p {
        Precision::Double => "double",
        Precision::Mixed => "mixed",
    }
}

/// Where the time step breaks, from the `--stability` scan.
struct Stability {
    /// The last step of the scan that stayed stable (steps per contact;
    /// the coarsest when the scan runs from fine to coarse, as its
    /// default does).
    stable: Option<f64>,
    /// The first that did not, and the guard's message.
    broke: Option<(f64, String)>,
    /// The first that `cg run` refuses, and its message.
    refusal: Option<(f64, String)>,
}

/// Shear a unit of strain at each `--stability` step (`with(spc)` gives
/// its parameters) until one breaks. Below MIN_STEPS_PER_CONTACT `cg run`
/// refuses the time step; the study runs it anyway to show where the
/// method really breaks.
fn stability(a: &TimestepArgs, start: &State, with: impl Fn(f64) -> Params) -> Stability {
    let mut st = Stability {
        stable: None,
        broke: None,
        refusal: None,
    };
    for &spc in &a.stability {
        let p = with(spc);
        if let (Err(e), None) = (p.validate(), &st.refusal) {
            st.refusal = Some((spc, e.to_string()));
        }
        eprintln!("stability: dt = t_c/{spc}");
        match sheared_series(&p, start, 1.0, 0.05, a.threads) {
            Ok(_) => st.stable = Some(spc),
            Err(e) => {
                st.broke = Some((spc, e.to_string()));
                break;
            }
        }
    }
    st
}

/// The study as Markdown: the table of settings and where it breaks.
fn report(a: &TimestepArgs, rows: &[Row], finest: f64, st: &Stability) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "Speed against accuracy: N = {}, phi = {}, shear rate {}, {} strain per run ({} discarded), {} thread(s).",
        a.n, a.phi, a.rate, a.strain, a.discard, a.threads
    );
    let _ = writeln!(
        md,
        "Errors are relative to dt = t_c/{finest} at skin {} in f64; +- is the block standard error of each mean; \
         an error marked * is below twice the combined standard error of the difference (noise, not resolved).",
        a.skins[0]
    );
    let _ = writeln!(
        md,
        "Without sampling noise: the energy residual `(dE - W + D) / W` of each measured window, and the RMS distance \
         (mean diameters) between each setting's particles and the reference's {} contact durations after one shared steady state.\n",
        a.trajectory_time
    );
    let _ = writeln!(
        md,
        "| dt | skin | precision | ns/particle-step | s per strain | list builds | p | rel. err. p | tau | rel. err. tau | T_g | rel. err. T_g | energy residual | trajectory |"
    );
    let _ = writeln!(
        md,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    let star = |r: &Row, k: usize| if r.vs_noise(k) { "*" } else { "" };
    let known = |x: Option<f64>| x.map_or("-".into(), |x| format!("{x:.2e}"));
    for r in rows {
        let _ = writeln!(
            md,
            "| t_c/{} | {} | {} | {:.1} | {:.2} | {} | {:.2} +- {:.2} | {:.1e}{} | {:.2} +- {:.2} | {:.1e}{} | {:.4e} +- {:.1e} | {:.1e}{} | {} | {} |",
            r.steps_per_contact,
            r.skin,
            precision_name(r.precision),
            r.ns_per_particle_step,
            r.seconds_per_strain,
            r.list_builds,
            r.p,
            r.p_err,
            r.p_rel_error,
            star(r, 0),
            r.tau,
            r.tau_err,
            r.tau_rel_error,
            star(r, 1),
            r.temperature,
            r.temperature_err,
            r.temperature_rel_error,
            star(r, 2),
            known(r.energy_residual),
            known(r.trajectory)
        );
    }
    let _ = writeln!(md);
    let left_out: Vec<String> = rows
        .iter()
        .filter(|r| r.trajectory.is_none() && !r.is_reference(finest, a.skins[0]))
        .map(|r| {
            format!(
                "t_c/{} at skin {} ({})",
                r.steps_per_contact,
                r.skin,
                precision_name(r.precision)
            )
        })
        .collect();
    if !left_out.is_empty() {
        let _ = writeln!(
            md,
            "Not in the trajectory comparison (steps per contact, or the steps of {} contact durations, not whole): {}.\n",
            a.trajectory_time,
            left_out.join(", ")
        );
    }
    let mixed: Vec<(&Row, [f64; 3])> = rows
        .iter()
        .filter_map(|r| r.vs_double.map(|v| (r, v)))
        .collect();
    if !mixed.is_empty() {
        let _ = writeln!(
            md,
            "Mixed precision against f64 at the same time step and skin (relative differences; the runs part from one state and decorrelate, so these too are at the noise floor unless they exceed it; the trajectory distance, in mean diameters, has no such noise):\n\n| dt | skin | p | tau | T_g | noise floor p, tau, T_g | trajectory |\n|---|---|---|---|---|---|---|"
        );
        for (r, vs) in mixed {
            let _ = writeln!(
                md,
                "| t_c/{} | {} | {:.1e} | {:.1e} | {:.1e} | {:.1e}, {:.1e}, {:.1e} | {} |",
                r.steps_per_contact,
                r.skin,
                vs[0],
                vs[1],
                vs[2],
                r.noise[0],
                r.noise[1],
                r.noise[2],
                known(r.trajectory_vs_double)
            );
        }
        let _ = writeln!(md);
    }
    match (st.stable, &st.broke) {
        (Some(s), Some((b, msg))) => {
            let _ = writeln!(
                md,
                "Largest stable time step tried: t_c/{s}. At t_c/{b}: `{msg}`"
            );
        }
        (Some(s), None) => {
            let _ = writeln!(md, "Every tried time step down to t_c/{s} stayed stable.");
        }
        (None, Some((b, msg))) => {
            let _ = writeln!(md, "Already t_c/{b} failed: `{msg}`");
        }
        (None, None) => {}
    }
    if let Some((spc, msg)) = &st.refusal {
        let _ = writeln!(md, "\n`cg run` refuses dt = t_c/{spc} and beyond: `{msg}`");
    }
    md
}

/// The width plateau of `cg study width`.
pub fn width(a: WidthArgs) -> Result<(), CliError> {
    use cg_fields::io::{Material, load_run, window};
    use cg_fields::profile::{average, profiles};
    use cg_fields::{Fluctuation, Kernel, KernelKind, ProfileSpec};
    let kind: KernelKind = a.kernel.parse().map_err(CliError::Usage)?;
    let data = load_run(&a.run)?;
    let params = data.params.clone().ok_or_else(|| {
        CliError::Usage(format!(
            "{}: no run configuration in the files",
            a.run.display()
        ))
    })?;
    let m = Material::of(&params);
    let last = data.snapshots.last().map_or(0.0, |s| s.strain);
    let chosen: Vec<_> = window(
        &data.snapshots,
        Some(a.from_strain.unwrap_or(0.5 * last)),
        None,
    )?
    .into_iter()
    .cloned()
    .collect();
    cg_format::folder::refuse_run_file(&a.out)?;
    std::fs::create_dir_all(&a.out).map_err(|e| CliError::io(&a.out, e))?;
    let mut md = format!(
        "Width plateau: {} ({} snapshots from strain {:.2}), {kind:?} kernel, {} bins. Mean over y and spread (standard deviation over the bins) of the time-averaged p(y) and tau(y).\n\n| width w | cutoff c | mean p | spread of p(y) | mean tau | spread of tau(y) |\n|---|---|---|---|---|---|\n",
        a.run.display(),
        chosen.len(),
        chosen[0].strain,
        a.points
    );
    let mut curve = Vec::new();
    for &w in &a.widths {
        let spec = ProfileSpec {
            kernel: Kernel::new(kind, w),
            points: a.points,
            fluctuation: Fluctuation::Local,
        };
        let avg = average(&profiles(&spec, &chosen, &data.contacts, m.density)?)?;
        let n = avg.y.len();
        let ps: Vec<f64> = (0..n).map(|k| avg.pressure(k)).collect();
        let ts: Vec<f64> = (0..n).map(|k| avg.shear_stress(k)).collect();
        let spread = |v: &[f64]| {
            let mean = cg_analysis::stats::mean(v);
            (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / v.len() as f64).sqrt()
        };
        let row = (
            w,
            spec.kernel.cutoff,
            cg_analysis::stats::mean(&ps),
            spread(&ps),
            cg_analysis::stats::mean(&ts),
            spread(&ts),
        );
        let _ = writeln!(
            md,
            "| {} | {} | {:.3} | {:.3} | {:.3} | {:.3} |",
            row.0, row.1, row.2, row.3, row.4, row.5
        );
        curve.push(row);
    }
    print!("{md}");
    let table = a.out.join("width.md");
    std::fs::write(&table, &md).map_err(|e| CliError::io(&table, e))?;
    let files = crate::plot::width_plateau(&curve, &a.out.join("width"))?;
    for f in files.iter().chain([&table]) {
        println!("{}", f.display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn whole_takes_whole_numbers_to_rounding_and_nothing_else() {
        assert_eq!(whole(5.0), Some(5));
        assert_eq!(whole(1.0), Some(1));
        // 0.1 * 50 is 5.000000000000001 in f64
        assert_eq!(whole(0.1 * 50.0), Some(5));
        assert_eq!(whole(12.5), None);
        assert_eq!(whole(0.37 * 20.0), None);
        // no step at all is not a run
        assert_eq!(whole(0.0), None);
        assert_eq!(whole(0.4), None);
        assert_eq!(whole(f64::NAN), None);
    }
}
