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

use cg_sim::run::{self, Control, Phase, Status};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;

use crate::args::SweepArgs;
use crate::error::CliError;
use crate::sweep::{self, Manifest, Point};
use cg_analysis::Summary;

/// Marker a running task leaves in its run folder: `pid host [slurm-job]`,
/// its time stamp refreshed every [`HEARTBEAT`] while the run goes on.
const RUNNING: &str = "running.pid";

/// How often a task refreshes its marker.
const HEARTBEAT: Duration = Duration::from_secs(60);

/// Age beyond which a marker left by another host no longer counts: its
/// task would have refreshed it, so the node died or the task was killed.
/// Ten heartbeats, so that a busy file system does not end a live run.
const STALE: Duration = Duration::from_secs(600);

/// Dispatch on the flags.
pub fn run(a: SweepArgs) -> Result<(), CliError> {
    let (dir, manifest) = if a.path.join(sweep::MANIFEST).exists() {
        if a.out.is_some() {
            return Err(CliError::Usage(format!(
                "{} is already a sweep folder; drop --out to continue it",
                a.path.display()
            )));
        }
        (a.path.clone(), sweep::open(&a.path)?)
    } else if a.path.is_file() {
        let dir = a
            .out
            .clone()
            .ok_or_else(|| CliError::Usage("a new sweep needs --out DIR for its runs".into()))?;
        let m = sweep::create(&a.path, &dir)?;
        (dir, m)
    } else {
        return Err(CliError::Usage(format!(
            "{}: neither a sweep file nor a sweep folder",
            a.path.display()
        )));
    };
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

/// Where one point stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum State {
    /// No folder yet.
    NotStarted,
    /// A live process is on it.
    Running,
    /// Stopped mid-way (killed, timed out): resumable.
    Interrupted,
    /// Done.
    Finished,
    /// Stopped by a guard or an error.
    Failed,
}

/// Whether process `pid` is alive: present and neither a zombie nor dead
/// (a run killed with its parent stays a zombie until init reaps it, and
/// must count as interrupted then already).
fn process_alive(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|stat| {
        // the state letter follows the command name, which is in parentheses
        // and may itself hold spaces or parentheses
        let state = stat
            .rfind(')')
            .and_then(|end| stat[end + 1..].split_whitespace().next());
        !matches!(state, Some("Z" | "X" | "x") | None)
    })
}

/// What a task's marker says: who runs the point, and how long ago it last
/// said so.
struct Marker {
    pid: u32,
    host: String,
    job: Option<String>,
    age: Duration,
}

impl Marker {
    fn read(rd: &Path) -> Option<Self> {
        let path = rd.join(RUNNING);
        let text = std::fs::read_to_string(&path).ok()?;
        let mut it = text.split_whitespace();
        let pid = it.next()?.parse().ok()?;
        let host = it.next().unwrap_or("").to_string();
        let job = it.next().map(str::to_string);
        let age = std::fs::metadata(&path)
            .and_then(|m| m.modified())
            .ok()
            .and_then(|t| t.elapsed().ok())
            .unwrap_or(Duration::ZERO);
        Some(Self {
            pid,
            host,
            job,
            age,
        })
    }

    /// The marker this process leaves.
    fn text() -> String {
        let job = slurm_job().map_or(String::new(), |j| format!(" {j}"));
        format!("{} {}{job}", std::process::id(), run::hostname())
    }

    /// Whether the task that left it is still at work. On this host the
    /// process is asked; from another host the heartbeat must be fresh,
    /// unless the marker is this Slurm job's own, left by the incarnation
    /// that was requeued (Slurm keeps the job id).
    fn alive(&self) -> bool {
        if self.host == run::hostname() {
            process_alive(self.pid)
        } else if self.job.is_some() && self.job == slurm_job() {
            false
        } else {
            self.age < STALE
        }
    }

    fn foreign(&self) -> bool {
        self.host != run::hostname()
    }
}

/// The Slurm job this process runs in, if any.
fn slurm_job() -> Option<String> {
    std::env::var("SLURM_JOB_ID").ok().filter(|j| !j.is_empty())
}

/// The state of a point, from its folder.
pub fn state(dir: &Path, p: &Point) -> (State, Option<Status>) {
    let rd = sweep::run_dir(dir, p);
    let status = Status::read(&rd).ok();
    let running = Marker::read(&rd).is_some_and(|m| m.alive());
    let st = match (&status, running) {
        (_, true) => State::Running,
        (None, _) if !rd.exists() => State::NotStarted,
        (None, _) => State::Interrupted,
        (Some(s), _) => match s.phase {
            // a sweep whose strain grew extends its finished runs
            Phase::Finished if s.strain_total < p.params.shear.strain => State::Interrupted,
            Phase::Finished => State::Finished,
            Phase::Failed => State::Failed,
            _ => State::Interrupted,
        },
    };
    (st, status)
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
fn heartbeat(marker: &Path, beat: &mut Instant, every: Duration) {
    if beat.elapsed() >= every {
        let _ = std::fs::File::options()
            .write(true)
            .open(marker)
            .and_then(|f| f.set_modified(std::time::SystemTime::now()));
        *beat = Instant::now();
    }
}

fn run_local(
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
    for r in rows {
        match r {
            Ok(s) => summaries.push(s),
            Err((name, e)) => eprintln!("  {name}: not analysed: {e}"),
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_heartbeat_refreshes_the_marker_and_keeps_its_text() {
        let tmp = tempfile::tempdir().unwrap();
        let marker = tmp.path().join(RUNNING);
        std::fs::write(&marker, "4242 here 77").unwrap();
        let old = std::time::SystemTime::now() - Duration::from_secs(3600);
        let age = || {
            std::fs::metadata(&marker)
                .unwrap()
                .modified()
                .unwrap()
                .elapsed()
                .unwrap_or_default()
        };
        let set_old = || {
            std::fs::File::options()
                .write(true)
                .open(&marker)
                .unwrap()
                .set_modified(old)
                .unwrap()
        };
        set_old();
        // not yet due: untouched
        let mut beat = Instant::now();
        heartbeat(&marker, &mut beat, Duration::from_secs(60));
        assert!(age() > Duration::from_secs(3000));
        // due: the time stamp is now, the text as it was
        heartbeat(&marker, &mut beat, Duration::ZERO);
        assert!(age() < Duration::from_secs(60));
        assert_eq!(std::fs::read_to_string(&marker).unwrap(), "4242 here 77");
        // and the marker then reads as fresh
        set_old();
        assert!(Marker::read(tmp.path()).unwrap().age > STALE);
        heartbeat(&marker, &mut beat, Duration::ZERO);
        assert!(Marker::read(tmp.path()).unwrap().age < STALE);
    }
}
