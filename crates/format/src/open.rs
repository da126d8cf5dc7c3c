//! What a path given on the command line is ([`Kind`]), and opening a run
//! for reading: from its folder or any of its tables to the paths of its
//! three tables, checked before anything is read. A path of another kind
//! is refused with what to give instead.

use std::path::{Path, PathBuf};

use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

use crate::error::FormatError;
use crate::files;
use crate::folder;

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
    /// should be given instead.
    fn refusal(self, want: Kind) -> String {
        let instead = match want {
            Kind::Summary => {
                "give a sweep's summary.parquet (`cg sweep DIR --summarise` writes it), or the sweep folder"
            }
            _ => "give a run folder (made by `cg run`, a sweep or `cg import`), or its run.parquet",
        };
        let what = match self {
            Kind::Run => "is a run folder, not a sweep summary",
            Kind::Table => "is one of a run's tables, not a sweep summary",
            Kind::Part if want == Kind::Summary => {
                "is one part of a run's table, not a sweep summary"
            }
            Kind::Part => "is one part of a run's table",
            Kind::Sweep => "is a sweep folder, not a run",
            Kind::Summary => "is a sweep's summary table, not a run",
            Kind::SweepFiles if want == Kind::Summary => {
                "is a sweep's figures or Slurm folder, not a sweep summary"
            }
            Kind::SweepFiles => "is a sweep's figures or Slurm folder",
            Kind::Foreign => "is not a run's table",
            Kind::Other if want == Kind::Summary => "holds no sweep and no sweep summary",
            Kind::Other => "holds no run (no checkpoint.bin, run.toml, status.json or tables)",
        };
        match (self, want) {
            (Kind::Sweep, Kind::Run) => format!(
                "{what}: give one of its runs (a folder inside it), or summarise it with `cg sweep DIR --summarise`"
            ),
            (Kind::Summary, Kind::Run) => format!(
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
        if path.join(files::sweep::MANIFEST).is_file() {
            Kind::Sweep
        } else if files::is_sweep_folder(path) {
            Kind::SweepFiles
        } else if files::holds_a_run(path) {
            Kind::Run
        } else if name(path).is_some_and(|n| files::TABLES.contains(&n.as_str()))
            && parent.is_some_and(files::holds_a_run)
        {
            Kind::Table
        } else {
            Kind::Other
        }
    } else if path.is_file() {
        let in_table = parent.is_some_and(|t| {
            name(t).is_some_and(|n| files::TABLES.contains(&n.as_str()))
                && crate::output::part_index(&name(path).unwrap_or_default()).is_some()
        });
        if in_table {
            Kind::Part
        } else if name(path).is_some_and(|n| n == files::sweep::SUMMARY) || says_summary(path) {
            Kind::Summary
        } else if name(path).is_some_and(|n| files::TABLES.contains(&n.as_str())) {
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
/// folder or one of its tables), saying what it is and what to give: a bad
/// request, so the command exits 2.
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
        // a table another program wrote under a name of its own: its
        // columns decide
        Kind::Run => {
            matches!(kind, Kind::Run | Kind::Table) || (kind == Kind::Foreign && is_parquet(path))
        }
        // another program's copy of a summary has neither its name nor,
        // perhaps, its metadata: its columns decide
        Kind::Summary => matches!(kind, Kind::Summary | Kind::Foreign),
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

/// Where the three tables of a run live.
#[derive(Debug, Clone, PartialEq)]
pub struct RunPaths {
    /// The run folder.
    pub dir: PathBuf,
    /// Particle snapshots.
    pub particles: PathBuf,
    /// Contact snapshots.
    pub contacts: PathBuf,
    /// Global time series.
    pub series: PathBuf,
}

impl RunPaths {
    /// Resolve a run from its folder or from the path of any of its tables
    /// (`DIR/run.parquet` is what users usually pass).
    pub fn resolve(path: &Path) -> Result<Self, FormatError> {
        if !path.exists() {
            return Err(FormatError::Output {
                path: path.to_path_buf(),
                message: "does not exist: give a run folder made by `cg run`, or its run.parquet"
                    .into(),
            });
        }
        // a folder is the run folder, even one without tables yet (the error
        // then names it, not its parent)
        let is_run_dir = path.is_dir() && path.extension().is_none_or(|e| e != "parquet");
        let (dir, particles) = if is_run_dir {
            (path.to_path_buf(), path.join(files::PARTICLES))
        } else {
            let dir = match path.parent() {
                Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
                _ => PathBuf::from("."),
            };
            let is_other_table = path
                .file_name()
                .is_some_and(|n| n == files::CONTACTS || n == files::SERIES);
            let particles = if is_other_table {
                dir.join(files::PARTICLES)
            } else {
                path.to_path_buf()
            };
            (dir, particles)
        };
        Ok(Self {
            particles,
            contacts: dir.join(files::CONTACTS),
            series: dir.join(files::SERIES),
            dir,
        })
    }

    /// [`Self::resolve`], then the quick check of every file of the run
    /// folder ([`folder::check`]): a lost, truncated or foreign part
    /// is an error naming it, before anything is read.
    /// A folder given that holds no run (a sweep folder, an empty one) is a
    /// bad request, said as such.
    pub fn open(path: &Path) -> Result<Self, FormatError> {
        expect(path, Kind::Run)?;
        let paths = Self::resolve(path)?;
        // a table another program wrote may lie in a folder of its own
        // files, which is no run to check
        if files::holds_a_run(&paths.dir) {
            folder::check(&paths.dir, folder::Depth::Quick)?.first_damage()?;
        }
        Ok(paths)
    }
}
