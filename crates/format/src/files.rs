//! The names of a run folder's and a sweep folder's files
//! (docs/schema.md describes each), and what a path given on the command
//! line is by them: a run, a sweep, a summary, a table or one of its parts,
//! or none of these.

use std::path::Path;

/// Resolved parameters: a copy for people, the checkpoint is the record.
pub const CONFIG: &str = "run.toml";
/// Particle snapshots.
pub const PARTICLES: &str = "run.parquet";
/// Contact snapshots.
pub const CONTACTS: &str = "contacts.parquet";
/// Time series.
pub const SERIES: &str = "series.parquet";
/// Exact state for resuming.
pub const CHECKPOINT: &str = "checkpoint.bin";
/// Progress and outcome.
pub const STATUS: &str = "status.json";
/// Advisory lock of the process writing the run.
pub const LOCK: &str = "run.lock";
/// The three tables, in the order the run writes a snapshot's parts.
pub const TABLES: [&str; 3] = [PARTICLES, CONTACTS, SERIES];
/// The run's files beside its tables, a sweep task's log and marker
/// among them: no other command's output may replace one, and none may
/// be a link.
pub const OWN: [&str; 6] = [CONFIG, CHECKPOINT, STATUS, LOCK, sweep::RUNNING, sweep::LOG];

/// The names of a sweep folder's own files, and of a sweep task's files in
/// a point's run folder: the sweep crate writes them, and the folder check
/// and [`crate::open::RunPaths`] recognise a sweep by them.
pub mod sweep {
    /// The sweep's manifest: its parameters and points.
    pub const MANIFEST: &str = "sweep.json";
    /// The sweep's summary table, one row per finished point.
    pub const SUMMARY: &str = "summary.parquet";
    /// A sweep task's log, in the point's run folder.
    pub const LOG: &str = "log.txt";
    /// A sweep task's marker (`PID HOST [JOB]`, heartbeat by its mtime), in
    /// the point's run folder.
    pub const RUNNING: &str = "running.pid";
    /// The folder of a sweep's Slurm scripts.
    pub const SCRIPTS: &str = "slurm";
}

/// Whether `dir` holds any file a run writes.
pub fn holds_a_run(dir: &Path) -> bool {
    [CHECKPOINT, CONFIG, STATUS]
        .iter()
        .chain(TABLES.iter())
        .any(|f| dir.join(f).exists())
}

/// Whether `dir` is a sweep folder, or its `figures/` or `slurm/` folder:
/// a place for the sweep's own files, not for a run.
pub fn is_sweep_folder(dir: &Path) -> bool {
    let is_sweep = |d: &Path| d.join(sweep::MANIFEST).is_file();
    is_sweep(dir)
        || dir
            .file_name()
            .is_some_and(|n| n == "figures" || n == sweep::SCRIPTS)
            && dir.parent().is_some_and(is_sweep)
}
