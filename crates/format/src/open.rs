//! Opening a run for reading: from its folder or any of its tables to the
//! paths of its three tables, checked before anything is read. A path of
//! another kind ([`files::Kind`]) is refused with what to give instead;
//! and where a run stands by its tables alone, when its checkpoint cannot
//! be read.

use std::path::{Path, PathBuf};

use crate::error::FormatError;
use crate::files;
use crate::folder;
use crate::read;
use crate::status::Phase;
use cg_model::Params;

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
        files::expect(path, files::Kind::Run)?;
        let paths = Self::resolve(path)?;
        // a table another program wrote may lie in a folder of its own
        // files, which is no run to check
        if files::holds_a_run(&paths.dir) {
            folder::check(&paths.dir, folder::Depth::Quick)?.first_damage()?;
        }
        Ok(paths)
    }
}

/// Where the run in `dir` stands by its tables alone, as the readers judge
/// a run whose checkpoint cannot be read: its parameters
/// ([`read::run_params`]), and whether its series reaches the run's last step
/// ([`read::phase`]). An error where the tables do not say (damaged, or none).
pub fn finished_by_tables(dir: &Path) -> Result<(Params, bool), FormatError> {
    let paths = RunPaths::open(dir)?;
    let params = read::run_params(dir)?;
    let series = read::read_table(&paths.series)?;
    let last = |c: &str| series.f64s(c).map(|v| v.last().copied());
    let end = match (last("strain")?, last("time")?) {
        (Some(s), Some(t)) => (s, t),
        _ => return Err(FormatError::format(&paths.series, "holds no rows")),
    };
    let finished = read::phase(dir, &params, end) == Phase::Finished;
    Ok((params, finished))
}
