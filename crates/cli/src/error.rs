//! The CLI's error type: every library error, reported in one readable line.

/// Anything a subcommand can fail with.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// From the model (parameters, configuration).
    #[error(transparent)]
    Model(#[from] cg_model::ModelError),
    /// From the run-folder format (reading, writing, checking files).
    #[error(transparent)]
    Format(#[from] cg_format::FormatError),
    /// From the engine (preparing, running, importing).
    #[error(transparent)]
    Engine(#[from] cg_engine::EngineError),
    /// From the sweeps.
    #[error(transparent)]
    Sweep(#[from] cg_sweep::SweepError),
    /// From the coarse-graining.
    #[error(transparent)]
    Fields(#[from] cg_fields::FieldsError),
    /// From the structure analysis.
    #[error(transparent)]
    Structure(#[from] cg_structure::StructureError),
    /// From the steady-state analysis.
    #[error(transparent)]
    Analysis(#[from] cg_analysis::AnalysisError),
    /// A file the CLI itself reads or writes.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// What went wrong.
        source: std::io::Error,
    },
    /// Flags that do not fit together or a value out of range.
    #[error("{0}")]
    Usage(String),
    /// The work itself failed (drawing or writing a figure, say): not a
    /// mistake in the request.
    #[error("{0}")]
    Failed(String),
    /// The request ran, and what it checked is not sound (`cg check`).
    #[error("{0}")]
    Unsound(String),
    /// Stopped by SIGINT or SIGTERM, resumable; says how to go on.
    #[error("{0}")]
    Interrupted(String),
}

impl CliError {
    /// 2 for mistakes in the request, 1 for failures while doing the work,
    /// 130 for work stopped by a signal (resumable), as shells report it.
    /// Each library's error says itself which it is.
    pub fn exit_code(&self) -> u8 {
        let request = match self {
            CliError::Interrupted(_) => return 130,
            CliError::Model(e) => e.is_request(),
            CliError::Format(e) => e.is_request(),
            CliError::Engine(e) => e.is_request(),
            CliError::Sweep(e) => e.is_request(),
            CliError::Fields(e) => e.is_request(),
            CliError::Structure(e) => e.is_request(),
            CliError::Analysis(e) => e.is_request(),
            CliError::Io { source, .. } => cg_format::error::unusable(source),
            CliError::Usage(_) => true,
            CliError::Failed(_) | CliError::Unsound(_) => false,
        };
        if request { 2 } else { 1 }
    }

    /// Wrap an I/O error with its path.
    pub fn io(path: impl AsRef<std::path::Path>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.as_ref().to_path_buf(),
            source,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::{Error, ErrorKind};

    /// One classification for every crate: a place that cannot be used at
    /// all (no permission, a read-only mount) is a bad request (2), other
    /// I/O failures (a full disk, a vanished file) are failed work (1).
    /// Tests run as root, where permissions cannot be denied, so the kinds
    /// are built here rather than provoked.
    #[test]
    fn unusable_places_are_bad_requests_and_other_failures_failed_work() {
        let sim = |kind| cg_format::FormatError::Io {
            path: "/x".into(),
            source: Error::from(kind),
        };
        for (kind, code) in [
            (ErrorKind::PermissionDenied, 2),
            (ErrorKind::ReadOnlyFilesystem, 2),
            (ErrorKind::StorageFull, 1),
            (ErrorKind::NotFound, 1),
        ] {
            assert_eq!(CliError::from(sim(kind)).exit_code(), code, "{kind:?}");
            assert_eq!(
                CliError::Analysis(cg_analysis::AnalysisError::Format(sim(kind))).exit_code(),
                code,
                "{kind:?} through cg-analysis"
            );
            assert_eq!(
                CliError::io("/x", Error::from(kind)).exit_code(),
                code,
                "{kind:?}"
            );
        }
    }
}
