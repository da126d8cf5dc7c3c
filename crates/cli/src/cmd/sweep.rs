//! `cg sweep`: run every point of a sweep (here, J at a time, or as a Slurm
//! job array), skipping finished runs and resuming interrupted ones; report
//! where a sweep stands; and summarise it into `summary.parquet` and the
//! flow-curve figures.
//!
//! Each point runs as its own process (`cg sweep DIR --task K`), locally or
//! as an array task, so a crash stays with its run and the cluster and the
//! laptop share one code path. The sweep model (points, manifest, liveness,
//! the Slurm scripts) is `cg_sweep`; this module runs processes,
//! submits jobs and prints.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use cg_analysis::Summary;
use cg_engine::run::Control;
use cg_format::status::Status;
use cg_sweep::liveness::{Marker, PointState, state};
use cg_sweep::{self as sweep, Manifest, slurm};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;

use crate::args::SweepArgs;
use crate::error::CliError;

/// What `--status` and the summary say of a point folder that holds
/// another run.
const FOREIGN: &str = "its folder holds another run (a checkpoint of other parameters than the point's) or is \
                       a link or a file: left alone and not summarised; move it out to run the point";

/// What `--status` and the sweep say of an unfinished point whose
/// checkpoint cannot be read or is gone.
const DAMAGED: &str = "unfinished, and its checkpoint.bin cannot be read or is gone: it cannot go on; \
                       `cg check` its folder, then move the folder out to run the point again (its \
                       tables are summarised as they are where they pass the check)";

/// Dispatch on the flags.
pub fn run(a: SweepArgs) -> Result<(), CliError> {
    if a.slurm {
        // before the folder is made: a refused folder gets nothing
        let exe = std::env::current_exe().map_err(|e| CliError::io("cg", e))?;
        let dir = a.out.as_deref().unwrap_or(&a.path);
        let abs = std::path::absolute(dir).map_err(|e| CliError::io(dir, e))?;
        slurm::check_paths(&exe, &abs)?;
    }
    let (dir, manifest) = sweep::open_or_create(&a.path, a.out.as_deref(), a.max_points)?;
    if a.status {
        return print_status(&dir, &manifest);
    }
    if let Some(k) = a.task {
        return run_task(&dir, &manifest, k, a.threads.unwrap_or(0));
    }
    if a.summarise {
        return summarise(&dir, &manifest);
    }
    if a.slurm {
        return submit(&dir, &manifest, &a);
    }
    run_local(&dir, &manifest, a.jobs, a.threads)?;
    summarise(&dir, &manifest)
}

fn print_status(dir: &Path, m: &Manifest) -> Result<(), CliError> {
    let mut counts = [0usize; 7];
    println!(
        "{:<40} {:<12} {:>10} {:>10}",
        "run", "state", "strain", "of"
    );
    for p in &m.points {
        let (st, status) = state(dir, p);
        counts[st as usize] += 1;
        let (s, of) = status
            .as_ref()
            .map_or((0.0, p.params.shear.strain), |s| (s.strain, s.strain_total));
        println!("{:<40} {:<12} {:>10.3} {:>10.3}", p.name, st.label(), s, of);
        if st == PointState::Running
            && let Some(m) = Marker::read(&sweep::run_dir(dir, p)).filter(Marker::foreign)
        {
            println!(
                "    on {} (last heard from {:.0} s ago)",
                m.host,
                m.age.as_secs_f64()
            );
        }
        if st == PointState::Failed
            && let Some(msg) = status.and_then(|s| s.message)
        {
            println!("    {msg}");
        }
        if st == PointState::Foreign {
            println!("    {FOREIGN}");
        }
        if st == PointState::Damaged {
            println!("    {DAMAGED}");
        }
    }
    println!(
        "{}: {} finished, {} running, {} interrupted, {} failed, {} foreign, {} damaged, {} not \
         started",
        runs(m.points.len()),
        counts[PointState::Finished as usize],
        counts[PointState::Running as usize],
        counts[PointState::Interrupted as usize],
        counts[PointState::Failed as usize],
        counts[PointState::Foreign as usize],
        counts[PointState::Damaged as usize],
        counts[PointState::NotStarted as usize]
    );
    Ok(())
}

/// Run (or resume) point `k` in this process, stopping at its last
/// checkpoint on SIGINT or SIGTERM.
fn run_task(dir: &Path, m: &Manifest, k: usize, threads: usize) -> Result<(), CliError> {
    crate::signals::catch()?;
    let mut quiet = |p: &cg_engine::run::Progress| crate::signals::control(p, Control::Continue);
    match sweep::run_point(dir, m, k, threads, &mut quiet)? {
        Some(report) if !report.finished => Err(CliError::Interrupted(format!(
            "{}: stopped by a signal; it resumes from its last checkpoint",
            report.dir.display()
        ))),
        _ => Ok(()),
    }
}

/// Write the Slurm scripts for the points neither finished nor running
/// and, unless `--dry-run`, submit them.
fn submit(dir: &Path, m: &Manifest, a: &SweepArgs) -> Result<(), CliError> {
    let todo = sweep::points_where(dir, m, |s| {
        !matches!(
            s,
            PointState::Finished | PointState::Running | PointState::Foreign | PointState::Damaged
        )
    });
    let exe = std::env::current_exe().map_err(|e| CliError::io("cg", e))?;
    let abs = std::fs::canonicalize(dir).map_err(|e| CliError::io(dir, e))?;
    let options = slurm::Options {
        cpus_per_task: a.cpus_per_task,
        partition: a.partition.clone(),
        time: a.time.clone(),
        requeue: a.requeue,
        one_at_a_time: m.points.iter().any(|p| p.after.is_some()),
    };
    let (array, summary) = slurm::write(dir, &slurm::scripts(&exe, &abs, &todo, &options)?)?;
    let Some(array) = array else {
        println!(
            "{}: every point is finished or running; nothing to submit",
            dir.display()
        );
        return Ok(());
    };
    if a.dry_run {
        println!(
            "wrote {} ({} tasks) and {}; not submitted (--dry-run)",
            array.display(),
            todo.len(),
            summary.display()
        );
        return Ok(());
    }
    let sbatch = |args: &[&str]| -> Result<String, CliError> {
        let out = Command::new("sbatch").args(args).output().map_err(|e| {
            CliError::Failed(format!(
                "cannot run sbatch ({e}): is Slurm installed? --dry-run writes the scripts only"
            ))
        })?;
        if !out.status.success() {
            return Err(CliError::Failed(format!(
                "sbatch failed: {}",
                String::from_utf8_lossy(&out.stderr).trim()
            )));
        }
        Ok(String::from_utf8_lossy(&out.stdout)
            .trim()
            .split(';')
            .next()
            .unwrap_or("")
            .to_string())
    };
    let job = sbatch(&["--parsable", &array.to_string_lossy()])?;
    let dep = format!("--dependency=afterany:{job}");
    let sjob = sbatch(&["--parsable", &dep, &summary.to_string_lossy()])?;
    println!(
        "submitted array job {job} ({} tasks) and summary job {sjob} (after it)",
        todo.len()
    );
    Ok(())
}

/// Run the points neither finished nor running nor failed, `jobs` at a
/// time (default: one per core, or one per point left when fewer), each as
/// its own `cg sweep DIR --task K` process on `threads` threads (default:
/// the cores shared among the jobs).
pub fn run_local(
    dir: &Path,
    m: &Manifest,
    jobs: Option<usize>,
    threads: Option<usize>,
) -> Result<(), CliError> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let exe = std::env::current_exe().map_err(|e| CliError::io("cg", e))?;
    let states: Vec<PointState> = m.points.iter().map(|p| state(dir, p).0).collect();
    let todo: Vec<usize> = (0..m.points.len())
        .filter(|&k| matches!(states[k], PointState::NotStarted | PointState::Interrupted))
        .collect();
    // independent runs share no lines: two cores get more through a sweep
    // as two one-thread runs than as one two-thread run; a chain's points
    // wait for each other, so it runs one at a time on all the cores
    let chained = m.points.iter().any(|p| p.after.is_some());
    if chained && jobs.is_some_and(|j| j > 1) {
        eprintln!("sweep: a chain runs one point at a time: --jobs is 1 here");
    }
    let jobs = if chained {
        1
    } else {
        jobs.unwrap_or(cores.min(todo.len())).max(1)
    };
    let threads = threads.unwrap_or((cores / jobs).max(1));
    let skipped = m.points.len() - todo.len();
    let count = |which: PointState| states.iter().filter(|&&s| s == which).count();
    let (finished, elsewhere, failed_before, foreign, damaged) = (
        count(PointState::Finished),
        count(PointState::Running),
        count(PointState::Failed),
        count(PointState::Foreign),
        count(PointState::Damaged),
    );
    let total_strain: f64 = m.points.iter().map(|p| p.params.shear.strain).sum();
    let bar = ProgressBar::with_draw_target(Some(1000), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template("sweep [{bar:30}] {percent}% {msg} ETA {eta}")
            .expect("template")
            .progress_chars("=> "),
    );
    let mut queue = todo.into_iter();
    let mut running: Vec<(usize, Child)> = Vec::new();
    let mut failed: Vec<String> = Vec::new();
    let start = Instant::now();
    crate::signals::catch()?;
    loop {
        if crate::signals::requested() {
            bar.finish_and_clear();
            return Err(stop_children(running));
        }
        // a chain stops at its first failure: the points after it would
        // start from nothing
        while running.len() < jobs && (!chained || failed.is_empty()) {
            let Some(k) = queue.next() else { break };
            let rd = sweep::run_dir(dir, &m.points[k]);
            std::fs::create_dir_all(&rd).map_err(|e| CliError::io(&rd, e))?;
            let log_path = rd.join(cg_sweep::LOG);
            let log = cg_format::atomic::open_in_place(&log_path, false)?;
            log.set_len(0).map_err(|e| CliError::io(&log_path, e))?;
            let child = Command::new(&exe)
                .args([
                    "sweep",
                    &dir.to_string_lossy(),
                    "--task",
                    &k.to_string(),
                    "--threads",
                    &threads.to_string(),
                ])
                .stdout(Stdio::null())
                .stderr(log)
                .spawn()
                .map_err(|e| CliError::io(&exe, e))?;
            running.push((k, child));
        }
        if running.is_empty() {
            break;
        }
        std::thread::sleep(Duration::from_millis(300));
        let mut still = Vec::new();
        for (k, mut c) in running {
            match c.try_wait().map_err(|e| CliError::io(&exe, e))? {
                Some(code) if !code.success() => failed.push(m.points[k].name.clone()),
                Some(_) => {}
                None => still.push((k, c)),
            }
        }
        running = still;
        // progress for the bar only: the status reports are enough
        let done: f64 = m
            .points
            .iter()
            .map(|p| Status::read(&sweep::run_dir(dir, p)).map_or(0.0, |s| s.strain))
            .sum();
        bar.set_position((1000.0 * done / total_strain.max(1e-12)) as u64);
        bar.set_message(format!(
            "{} running, {} failed, {finished} were done",
            running.len(),
            failed.len()
        ));
    }
    bar.finish_and_clear();
    eprintln!(
        "sweep: {} in {:.0} s ({finished} already finished, {elsewhere} being run by another \
         process, {failed_before} failed before, {foreign} holding another run and {damaged} \
         damaged, left alone)",
        runs(m.points.len() - skipped),
        start.elapsed().as_secs_f64()
    );
    for (p, _) in m
        .points
        .iter()
        .zip(&states)
        .filter(|(_, s)| **s == PointState::Damaged)
    {
        eprintln!("  damaged: {}: {DAMAGED}", p.name);
    }
    for name in &failed {
        let log = dir.join(name).join(cg_sweep::LOG);
        let why = std::fs::read_to_string(&log).unwrap_or_default();
        eprintln!(
            "  failed: {name}: {}",
            why.trim().lines().last().unwrap_or("see its log.txt")
        );
    }
    Ok(())
}

/// Stop the running tasks (SIGTERM: each ends at its last checkpoint) and
/// wait for them, at most a minute before killing what is left.
fn stop_children(running: Vec<(usize, Child)>) -> CliError {
    for (_, c) in &running {
        crate::signals::terminate(c.id());
    }
    let waited = Instant::now();
    for (_, mut c) in running {
        while c.try_wait().ok().flatten().is_none() {
            if waited.elapsed() > Duration::from_secs(60) {
                let _ = c.kill();
                let _ = c.wait();
                break;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }
    CliError::Interrupted(
        "sweep stopped by a signal; its runs stopped at their last checkpoints: rerun `cg sweep DIR` to go on"
            .into(),
    )
}

/// Analyse every run that has data, write `summary.parquet` and the
/// flow-curve figures. A point whose folder holds another run, or whose
/// run cannot be analysed, is left out and named; the summary of the rest
/// is written, and the command then fails (exit 1) so that a script sees
/// the gap.
pub fn summarise(dir: &Path, m: &Manifest) -> Result<(), CliError> {
    let rows: Vec<Result<Summary, (String, String)>> = m
        .points
        .par_iter()
        .filter(|p| {
            sweep::run_dir(dir, p)
                .join(cg_format::files::SERIES)
                .exists()
        })
        .map(|p| {
            if state(dir, p).0 == PointState::Foreign {
                return Err((p.name.clone(), FOREIGN.to_string()));
            }
            cg_analysis::analyse(&sweep::run_dir(dir, p), None, true)
                .map_err(|e| (p.name.clone(), CliError::from(e).to_string()))
        })
        .collect();
    let mut summaries = Vec::new();
    let mut left_out = Vec::new();
    for r in rows {
        match r {
            Ok(s) => summaries.push(s),
            Err((name, why)) => {
                eprintln!("  {name}: not summarised: {why}");
                left_out.push(name);
            }
        }
    }
    if summaries.is_empty() && !left_out.is_empty() {
        return Err(CliError::Failed(format!(
            "{}: none of the {} runs with data could be summarised ({}; see above)",
            dir.display(),
            left_out.len(),
            left_out.join(", ")
        )));
    }
    if summaries.is_empty() {
        return Err(CliError::Usage(format!(
            "{}: no run has data to summarise yet",
            dir.display()
        )));
    }
    let path = dir.join(sweep::SUMMARY);
    let figures = dir.join("figures");
    cg_format::atomic::create_dir(&figures)?;
    cg_analysis::table::write(&path, &summaries)?;
    let written = crate::plot::flow_curves(std::slice::from_ref(&path), &figures)?;
    println!("{}: {} summarised", path.display(), runs(summaries.len()));
    for f in written {
        println!("  {}", f.display());
    }
    if !left_out.is_empty() {
        return Err(CliError::Failed(format!(
            "{}: {} of {} runs with data were left out of the summary: {} (see above)",
            dir.display(),
            left_out.len(),
            left_out.len() + summaries.len(),
            left_out.join(", ")
        )));
    }
    Ok(())
}

/// "1 run", "2 runs".
fn runs(n: usize) -> String {
    if n == 1 {
        "1 run".into()
    } else {
        format!("{n} runs")
    }
}
