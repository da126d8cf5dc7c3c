//! The names of a run folder's and a sweep folder's files
//! (docs/schema.md describes each), and what a path given on the command
//! line is by them: a run, a sweep, a summary, a table or one of its parts,
//! or none of these.

use std::path::Path;

use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

use crate::error::FormatError;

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

/// What a path is, by the files it holds or its name and metadata.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A run folder (`cg run`, a sweep's point, an import).
    Run,
    /// One of a run's three tables (`DIR/run.parquet`, ...).
    Table,
    /// One part of a run's table (`DIR/run.parquet/part-000001.parquet`).
    Part,
    /// A sweep folder (it holds `sweep.json`).
    Sweep,
    /// A sweep's summary table (`summary.parquet`, or a Parquet file whose
    /// metadata says `cg.kind = summary`).
    Summary,
    /// A sweep's `figures/` or `slurm/` folder.
    SweepFiles,
    /// A file the toolkit did not name (another program's, or one renamed).
    Foreign,
    /// A folder that holds nothing the toolkit wrote, or a path that does
    /// not exist.
    Other,
}

impl Kind {
    /// What this kind is, in words, and what a command that wanted `want`
    /// ([`Kind::Run`]: a run folder or one of its tables; [`Kind::Summary`];
    /// or [`Kind::Other`] standing for a run folder itself, as `cg run
    /// --resume` and `cg check` take) should be given instead.
    pub fn refusal(self, want: Kind) -> String {
        let summary = want == Kind::Summary;
        let instead = match want {
            Kind::Summary => {
                "give a sweep's summary.parquet (`cg sweep DIR --summarise` writes it), or the sweep folder"
            }
            Kind::Other => "give a run folder (made by `cg run`, a sweep or `cg import`)",
            _ => "give a run folder (made by `cg run`, a sweep or `cg import`), or its run.parquet",
        };
        let what = match self {
            Kind::Run => "is a run folder, not a sweep summary",
            Kind::Table if summary => "is one of a run's tables, not a sweep summary",
            Kind::Table => "is one of a run's tables, not its folder",
            Kind::Part if summary => "is one part of a run's table, not a sweep summary",
            Kind::Part => "is one part of a run's table",
            Kind::Sweep => "is a sweep folder, not a run",
            Kind::Summary => "is a sweep's summary table, not a run",
            Kind::SweepFiles if summary => {
                "is a sweep's figures or Slurm folder, not a sweep summary"
            }
            Kind::SweepFiles => "is a sweep's figures or Slurm folder",
            Kind::Foreign if summary => "is not a sweep summary (not Parquet)",
            Kind::Foreign => "is not a run's table",
            Kind::Other if summary => "holds no sweep and no sweep summary",
            Kind::Other => "holds no run (no checkpoint.bin, run.toml, status.json or tables)",
        };
        match (self, want) {
            (Kind::Sweep, Kind::Run | Kind::Other) => format!(
                "{what}: give one of its runs (a folder inside it); `cg sweep DIR` goes on with it, \
                 `cg sweep DIR --summarise` summarises it"
            ),
            (Kind::Summary, Kind::Run | Kind::Other) => format!(
                "{what}: give it to `cg fit` or `cg plot flow-curves`, or {}",
                &instead[5..]
            ),
            _ => format!("{what}: {instead}"),
        }
    }
}

/// What `path` is. Reads at most a Parquet footer.
pub fn kind_of(path: &Path) -> Kind {
    let name = |p: &Path| p.file_name().map(|n| n.to_string_lossy().into_owned());
    let parent = path.parent().filter(|p| !p.as_os_str().is_empty());
    if path.is_dir() {
        if path.join(sweep::MANIFEST).is_file() {
            Kind::Sweep
        } else if is_sweep_folder(path) {
            Kind::SweepFiles
        } else if holds_a_run(path) {
            Kind::Run
        } else if name(path).is_some_and(|n| TABLES.contains(&n.as_str()))
            && parent.is_some_and(holds_a_run)
        {
            Kind::Table
        } else {
            Kind::Other
        }
    } else if path.is_file() {
        let in_table = parent.is_some_and(|t| {
            name(t).is_some_and(|n| TABLES.contains(&n.as_str()))
                && crate::output::part_index(&name(path).unwrap_or_default()).is_some()
        });
        if in_table {
            Kind::Part
        } else if name(path).is_some_and(|n| n == sweep::SUMMARY) || says_summary(path) {
            Kind::Summary
        } else if name(path).is_some_and(|n| TABLES.contains(&n.as_str())) {
            Kind::Table
        } else {
            Kind::Foreign
        }
    } else {
        Kind::Other
    }
}

/// Whether `path` is a Parquet file whose metadata says it is a summary.
fn says_summary(path: &Path) -> bool {
    let Ok(file) = crate::atomic::open_input(path) else {
        return false;
    };
    let Ok(builder) = ParquetRecordBatchReaderBuilder::try_new(file) else {
        return false;
    };
    builder
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .is_some_and(|kv| {
            kv.iter()
                .any(|e| e.key == "cg.kind" && e.value.as_deref() == Some("summary"))
        })
}

/// Whether the file at `path` begins as Parquet does (`PAR1`).
fn is_parquet(path: &Path) -> bool {
    use std::io::Read;
    let mut magic = [0u8; 4];
    crate::atomic::open_input(path)
        .and_then(|mut f| {
            f.read_exact(&mut magic)
                .map_err(|e| FormatError::io(path, e))
        })
        .is_ok_and(|()| &magic == b"PAR1")
}

/// Refuse `path` unless it is of the kind `want` ([`Kind::Run`] takes a run
/// folder or one of its tables, [`Kind::Other`] a folder of no other kind,
/// as resuming and checking take), saying what it is and what to give: a
/// bad request, so the command exits 2.
pub fn expect(path: &Path, want: Kind) -> Result<(), FormatError> {
    if !path.exists() {
        return Err(FormatError::Output {
            path: path.to_path_buf(),
            message: match want {
                Kind::Summary => {
                    "does not exist: no summary there; give a sweep's summary.parquet, or the sweep folder".into()
                }
                _ => {
                    "does not exist: give a run folder made by `cg run`, or its run.parquet".into()
                }
            },
        });
    }
    let kind = kind_of(path);
    let fits = match want {
        // a table another program wrote under a name of its own, beside no
        // run (inside one, a file that is not one of its tables is no part
        // of it): its columns decide
        Kind::Run => {
            matches!(kind, Kind::Run | Kind::Table)
                || (kind == Kind::Foreign
                    && is_parquet(path)
                    && !path.parent().is_some_and(holds_a_run))
        }
        // another program's copy of a summary has neither its name nor,
        // perhaps, its metadata: its columns decide
        Kind::Summary => kind == Kind::Summary || (kind == Kind::Foreign && is_parquet(path)),
        // a run folder itself; one that holds nothing yet is for the
        // command to judge
        Kind::Other => kind == Kind::Run || (kind == Kind::Other && !path.is_file()),
        other => kind == other,
    };
    if fits {
        Ok(())
    } else {
        Err(FormatError::Output {
            path: path.to_path_buf(),
            message: kind.refusal(want),
        })
    }
}
