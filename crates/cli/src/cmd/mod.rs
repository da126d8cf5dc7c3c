//! One module per subcommand.

pub mod analyse;
pub mod bench;
pub mod check;
pub mod contact;
pub mod demo;
pub mod export;
pub mod fit;
pub mod import;
pub mod layers;
pub mod paper;
pub mod plot;
pub mod profile;
pub mod run;
pub mod study;
pub mod sweep;

use std::path::{Path, PathBuf};

use cg_format::files::Kind;

use crate::error::CliError;

/// Say on stderr (so that --json stays clean) when the run in `dir` was
/// read past a checkpoint that cannot be read: its numbers come from the
/// tables alone, and it cannot be resumed.
pub fn note_unreadable_checkpoint(dir: &Path) {
    let ckpt = dir.join(cg_format::files::CHECKPOINT);
    if ckpt.exists()
        && let Err(e) = cg_format::checkpoint::read(&ckpt)
    {
        eprintln!(
            "note: {e}: the run was read from its tables alone (its parameters, where it ends); \
             it cannot be resumed"
        );
    }
}

/// The summary table a command that reads summaries was given: a sweep
/// folder's `summary.parquet` (which must have been written), or a table
/// itself. Any other kind of path is refused with what to give instead.
pub fn summary_of(path: &Path) -> Result<PathBuf, CliError> {
    if cg_format::files::kind_of(path) == Kind::Sweep {
        let file = path.join(cg_sweep::SUMMARY);
        if !file.is_file() {
            return Err(CliError::Usage(format!(
                "{}: no summary yet; summarise the sweep first (`cg sweep {} --summarise`)",
                file.display(),
                path.display()
            )));
        }
        return Ok(file);
    }
    cg_format::files::expect(path, Kind::Summary)?;
    Ok(path.to_path_buf())
}
