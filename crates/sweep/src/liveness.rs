//! Which sweep points are being worked on, and by whom: the marker a
//! running task leaves in its run folder, its heartbeat, and the state of
//! a point read from its folder (for `cg sweep --status`, for deciding
//! what to run, and for the Slurm submission).

use std::path::Path;
use std::time::{Duration, Instant};

use super::{Point, run_dir};
use cg_format::checkpoint;
use cg_format::files;
use cg_format::lock::hostname;
use cg_format::status::{Phase, Status};
use cg_model::cadence::Cadence;
use cg_model::params::Params;

/// Marker a running task leaves in its run folder: `pid host [slurm-job]`,
/// its time stamp refreshed every [`HEARTBEAT`] while the run goes on.
pub use cg_format::files::sweep::RUNNING;

/// How often a task refreshes its marker.
pub const HEARTBEAT: Duration = Duration::from_secs(60);

/// Age beyond which a marker left by another host no longer counts: its
/// task would have refreshed it, so the node died or the task was killed.
/// Ten heartbeats, so that a busy file system does not end a live run.
const STALE: Duration = Duration::from_secs(600);

/// Where one point stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PointState {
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
    /// Its folder holds another run (other parameters than the point's),
    /// or is not a folder (a file, a link): left alone, never summarised.
    Foreign,
    /// Unfinished, and its checkpoint cannot be read or is gone (from a
    /// run past its first): it cannot go on (`cg check` says what is
    /// damaged); left alone, its tables summarised as they are where they
    /// pass the check.
    Damaged,
}

impl PointState {
    /// What `cg sweep --status` calls it.
    pub fn label(self) -> &'static str {
        match self {
            PointState::NotStarted => "not started",
            PointState::Running => "running",
            PointState::Interrupted => "interrupted",
            PointState::Finished => "finished",
            PointState::Failed => "failed",
            PointState::Foreign => "foreign",
            PointState::Damaged => "damaged",
        }
    }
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
pub struct Marker {
    /// Process id of the task.
    pub pid: u32,
    /// Its host.
    pub host: String,
    /// Its Slurm job, if any.
    pub job: Option<String>,
    /// Time since it last refreshed the marker.
    pub age: Duration,
}

impl Marker {
    /// The marker in run folder `rd`, if there is one.
    pub fn read(rd: &Path) -> Option<Self> {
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
    pub fn text() -> String {
        let job = slurm_job().map_or(String::new(), |j| format!(" {j}"));
        format!("{} {}{job}", std::process::id(), hostname())
    }

    /// Whether the task that left it is still at work. On this host the
    /// process is asked; from another host the heartbeat must be fresh,
    /// unless the marker is this Slurm job's own, left by the incarnation
    /// that was requeued (Slurm keeps the job id).
    pub fn alive(&self) -> bool {
        if self.host == hostname() {
            process_alive(self.pid)
        } else if self.job.is_some() && self.job == slurm_job() {
            false
        } else {
            self.age < STALE
        }
    }

    /// Whether another host left it.
    pub fn foreign(&self) -> bool {
        self.host != hostname()
    }
}

/// The Slurm job this process runs in, if any.
fn slurm_job() -> Option<String> {
    std::env::var("SLURM_JOB_ID").ok().filter(|j| !j.is_empty())
}

/// The state of a point, from its folder. Its checkpoint is the evidence:
/// a point is finished when its checkpoint reaches the point's strain, and
/// a folder whose checkpoint holds other parameters than the point's holds
/// another run ([`PointState::Foreign`]), which is neither resumed nor
/// summarised. A checkpoint that cannot be read, or is gone from a run
/// past its first one, leaves the tables, as it does for the readers:
/// finished where they reach the point's strain, else
/// [`PointState::Damaged`]; a run stopped before its first checkpoint is
/// started again. `status.json` is only read for what a checkpoint cannot
/// say (that a run failed, and the progress it reports).
pub fn state(dir: &Path, p: &Point) -> (PointState, Option<Status>) {
    let rd = run_dir(dir, p);
    let status = Status::read(&rd).ok();
    if Marker::read(&rd).is_some_and(|m| m.alive()) {
        return (PointState::Running, status);
    }
    match std::fs::symlink_metadata(&rd) {
        Err(_) => return (PointState::NotStarted, status),
        // a link would send the run's writes elsewhere
        Ok(m) if !m.is_dir() => return (PointState::Foreign, status),
        Ok(_) => {}
    }
    let failed = status.as_ref().is_some_and(|s| s.phase == Phase::Failed);
    let ckpt = rd.join(files::CHECKPOINT);
    let st = match checkpoint::read(&ckpt) {
        Ok((h, _)) if !is_point(&h.params, &p.params) => PointState::Foreign,
        Ok((h, _))
            if p.params
                .validate()
                .is_ok_and(|v| h.step >= Cadence::of(&v).total) =>
        {
            PointState::Finished
        }
        // a task that fails is the only writer of a failed status; a
        // resume that cannot be made fails again with the reason
        _ if failed => PointState::Failed,
        Err(_) if ckpt.exists() || cg_format::folder::snapshots_written(&rd) > 1 => {
            match cg_format::open::finished_by_tables(&rd) {
                Ok((theirs, _)) if !is_point(&theirs, &p.params) => PointState::Foreign,
                Ok((theirs, true)) if theirs.shear.strain >= p.params.shear.strain => {
                    PointState::Finished
                }
                _ => PointState::Damaged,
            }
        }
        _ => PointState::Interrupted,
    };
    (st, status)
}

/// Whether a checkpoint's parameters are those of `point`, strain aside (a
/// sweep whose strain grew extends its runs).
fn is_point(theirs: &Params, point: &Params) -> bool {
    let mut same = theirs.clone();
    same.shear.strain = point.shear.strain;
    same == *point
}

/// Refresh the marker's time stamp when `every` has passed since the last
/// beat (its text stays as it is).
pub fn heartbeat(marker: &Path, beat: &mut Instant, every: Duration) {
    if beat.elapsed() >= every {
        let _ = cg_format::atomic::no_follow()
            .write(true)
            .open(marker)
            .and_then(|f| f.set_modified(std::time::SystemTime::now()));
        *beat = Instant::now();
    }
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
