//! `cg sweep`: run every point of a sweep (here, J at a time, or as a Slurm
//! job array), skipping finished runs and resuming interrupted ones; report
//! where a sweep stands; and summarise it into `summary.parquet` and the
//! flow-curve figures.
//!
//! Each point runs as its own process (`cg sweep DIR --task K`), locally or
//! as an array task, so a crash stays with its run and the cluster and the
//! laptop share one code path.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use cg_sim::run::{self, Control};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;

use crate::args::SweepArgs;
use crate::error::CliError;
use crate::liveness::{HEARTBEAT, Marker, RUNNING, State, heartbeat, state};
use crate::sweep::{self, Manifest, Point};
use cg_analysis::Summary;

/// The sweep at `path`: a sweep folder to continue, or a sweep file to
/// start (or continue) in `out`.
pub fn open_or_create(path: &Path, out: Option<&Path>) -> Result<(PathBuf, Manifest), CliError> {
    if path.join(sweep::MANIFEST).exists() {
        if out.is_some() {
            return Err(CliError::Usage(format!(
                "{} is already a sweep folder; drop --out to continue it",
                path.display()
            )));
        }
        Ok((path.to_path_buf(), sweep::open(path)?))
    } else if path.is_file() {
        let dir =
            out.ok_or_else(|| CliError::Usage("a new sweep needs --out DIR for its runs".into()))?;
        let m = sweep::create(path, dir)?;
        Ok((dir.to_path_buf(), m))
    } else {
        Err(CliError::Usage(format!(
            "{}: neither a sweep file nor a sweep folder",
            path.display()
        )))
    }
}

/// Dispatch on the flags.
pub fn run(a: SweepArgs) -> Result<(), CliError> {
    let (dir, manifest) = open_or_create(&a.path, a.out.as_deref())?;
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
        return crate::slurm::submit(&dir, &manifest, &a);
    }
    run_local(&dir, &manifest, a.jobs.max(1), a.threads)?;
    summarise(&dir, &manifest)
}

fn print_status(dir: &Path, m: &Manifest) -> Result<(), CliError> {
    let mut counts = [0usize; 5];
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
        let label = match st {
            State::NotStarted => "not started",
            State::Running => "running",
            State::Interrupted => "interrupted",
            State::Finished => "finished",
            State::Failed => "failed",
        };
        println!("{:<40} {:<12} {:>10.3} {:>10.3}", p.name, label, s, of);
        if st == State::Running
            && let Some(m) = Marker::read(&sweep::run_dir(dir, p)).filter(Marker::foreign)
        {
            println!(
                "    on {} (last heard from {:.0} s ago)",
                m.host,
                m.age.as_secs_f64()
            );
        }
        if st == State::Failed
            && let Some(msg) = status.and_then(|s| s.message)
        {
            println!("    {msg}");
        }
    }
    println!(
        "{} runs: {} finished, {} running, {} interrupted, {} failed, {} not started",
        m.points.len(),
        counts[State::Finished as usize],
        counts[State::Running as usize],
        counts[State::Interrupted as usize],
        counts[State::Failed as usize],
        counts[State::NotStarted as usize]
    );
    Ok(())
}

/// Run (or resume) point `k` in this process: what a local job or a Slurm
/// array task does.
pub fn run_task(dir: &Path, m: &Manifest, k: usize, threads: usize) -> Result<(), CliError> {
    let p = m.points.get(k).ok_or_else(|| {
        CliError::Usage(format!(
            "task {k} does not exist: the sweep has {} points (0 to {})",
            m.points.len(),
            m.points.len().saturating_sub(1)
        ))
    })?;
    let rd = sweep::run_dir(dir, p);
    let (st, _) = state(dir, p);
    match st {
        State::Finished => return Ok(()),
        State::Running => {
            return Err(CliError::Usage(format!(
                "{} is being run by another process",
                rd.display()
            )));
        }
        _ => {}
    }
    std::fs::create_dir_all(&rd).map_err(|e| CliError::io(&rd, e))?;
    let marker = rd.join(RUNNING);
    std::fs::write(&marker, Marker::text()).map_err(|e| CliError::io(&marker, e))?;
    let mut beat = Instant::now();
    crate::signals::catch()?;
    let mut quiet = |p: &run::Progress| {
        heartbeat(&marker, &mut beat, HEARTBEAT);
        crate::signals::control(p, Control::Continue)
    };
    let result = if rd.join(cg_sim::folder::files::CHECKPOINT).exists() {
        run::resume(&rd, threads, Some(p.params.shear.strain), &mut quiet)
    } else {
        // killed before its first checkpoint (during preparation): nothing
        // in it can be used, so start it again
        for f in [cg_sim::folder::files::CONFIG, cg_sim::folder::files::STATUS] {
            let _ = std::fs::remove_file(rd.join(f));
        }
        run::start(&p.params, &rd, threads, &mut quiet)
    };
    let _ = std::fs::remove_file(&marker);
    if !result?.finished {
        return Err(CliError::Interrupted(format!(
            "{}: stopped by a signal; it resumes from its last checkpoint",
            rd.display()
        )));
    }
    Ok(())
}

/// Refresh the marker's time stamp if `every` has passed since `beat`. Only
/// the time stamp changes, so a reader never sees the marker half written;
/// a failed refresh only risks the run being called stale later.
pub fn run_local(
    dir: &Path,
    m: &Manifest,
    jobs: usize,
    threads: Option<usize>,
) -> Result<(), CliError> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = threads.unwrap_or((cores / jobs).max(1));
    let exe = std::env::current_exe().map_err(|e| CliError::io("cg", e))?;
    let states: Vec<State> = m.points.iter().map(|p| state(dir, p).0).collect();
    let todo: Vec<usize> = (0..m.points.len())
        .filter(|&k| matches!(states[k], State::NotStarted | State::Interrupted))
        .collect();
    let skipped = m.points.len() - todo.len();
    let count = |which: State| states.iter().filter(|&&s| s == which).count();
    let (finished, elsewhere, failed_before) = (
        count(State::Finished),
        count(State::Running),
        count(State::Failed),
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
        while running.len() < jobs {
            let Some(k) = queue.next() else { break };
            let rd = sweep::run_dir(dir, &m.points[k]);
            std::fs::create_dir_all(&rd).map_err(|e| CliError::io(&rd, e))?;
            let log = std::fs::File::create(rd.join("log.txt"))
                .map_err(|e| CliError::io(rd.join("log.txt"), e))?;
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
        let done: f64 = m
            .points
            .iter()
            .map(|p| state(dir, p).1.map_or(0.0, |s| s.strain))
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
        "sweep: {} runs in {:.0} s ({finished} already finished, {elsewhere} being run by \
         another process, {failed_before} failed before and left alone)",
        m.points.len() - skipped,
        start.elapsed().as_secs_f64()
    );
    for name in &failed {
        let log = dir.join(name).join("log.txt");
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
/// flow-curve figures.
pub fn summarise(dir: &Path, m: &Manifest) -> Result<(), CliError> {
    let rows: Vec<Result<Summary, (String, CliError)>> = m
        .points
        .par_iter()
        .filter(|p| {
            sweep::run_dir(dir, p)
                .join(cg_sim::folder::files::SERIES)
                .exists()
        })
        .map(|p| {
            cg_analysis::analyse(&sweep::run_dir(dir, p), None, true)
                .map_err(|e| (p.name.clone(), CliError::from(e)))
        })
        .collect();
    let mut summaries = Vec::new();
    let mut failed = Vec::new();
    for r in rows {
        match r {
            Ok(s) => summaries.push(s),
            Err((name, e)) => {
                eprintln!("  {name}: not analysed: {e}");
                failed.push(name);
            }
        }
    }
    if summaries.is_empty() && !failed.is_empty() {
        return Err(CliError::Failed(format!(
            "{}: none of the {} runs with data could be analysed ({}; see above)",
            dir.display(),
            failed.len(),
            failed.join(", ")
        )));
    }
    if summaries.is_empty() {
        return Err(CliError::Usage(format!(
            "{}: no run has data to summarise yet",
            dir.display()
        )));
    }
    let path = dir.join("summary.parquet");
    cg_analysis::table::write(&path, &summaries)?;
    let figures = dir.join("figures");
    let written = crate::plot::flow_curves(std::slice::from_ref(&path), &figures)?;
    println!("{}: {} runs summarised", path.display(), summaries.len());
    for f in written {
        println!("  {}", f.display());
    }
    Ok(())
}

/// The folder of each point (for the demo's snapshot figure).
pub fn point_dir(dir: &Path, m: &Manifest, pred: impl Fn(&Point) -> bool) -> Option<PathBuf> {
    m.points
        .iter()
        .find(|p| pred(p))
        .map(|p| sweep::run_dir(dir, p))
}
