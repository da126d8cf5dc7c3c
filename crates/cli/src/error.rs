//! The CLI's error type: every library error, reported in one readable line.

/// Anything a subcommand can fail with.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// From the simulator.
    #[error(transparent)]
    Sim(#[from] cg_sim::SimError),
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
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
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

/// Whether an I/O error says the place asked for cannot be used at all (no
/// permission, a read-only file system): the request must name another,
/// so it is a bad request, not failed work.
fn unusable(e: &std::io::Error) -> bool {
    matches!(
        e.kind(),
        std::io::ErrorKind::PermissionDenied | std::io::ErrorKind::ReadOnlyFilesystem
    )
}

impl CliError {
    /// 2 for mistakes in the request, 1 for failures while doing the work,
    /// 130 for work stopped by a signal (resumable), as shells report it.
    pub fn exit_code(&self) -> u8 {
        use cg_analysis::AnalysisError as A;
        // what the simulator's readers call a bad request, whichever crate
        // passed it on
        let bad = |e: &cg_sim::SimError| match e {
            cg_sim::SimError::InvalidParam { .. }
            | cg_sim::SimError::Config(_)
            | cg_sim::SimError::Output { .. } => true,
            cg_sim::SimError::Io { source, .. } => unusable(source),
            _ => false,
        };
        match self {
            CliError::Interrupted(_) => 130,
            CliError::Io { source, .. } if unusable(source) => 2,
            CliError::Usage(_)
            | CliError::Analysis(A::Request(_))
            | CliError::Fields(cg_fields::FieldsError::Invalid(_))
            | CliError::Structure(
                cg_structure::StructureError::Invalid(_)
                | cg_structure::StructureError::Fields(cg_fields::FieldsError::Invalid(_)),
            ) => 2,
            CliError::Sim(e)
            | CliError::Analysis(A::Sim(e))
            | CliError::Fields(cg_fields::FieldsError::Sim(e))
            | CliError::Structure(cg_structure::StructureError::Sim(e))
            | CliError::Analysis(A::Structure(cg_structure::StructureError::Sim(e)))
                if bad(e) =>
            {
                2
            }
            _ => 1,
        }
    }

    /// Wrap an I/O error with its path.
    pub fn io(path: impl AsRef<std::path::Path>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.as_ref().display().to_string(),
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
        let sim = |kind| cg_sim::SimError::Io {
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
                CliError::Analysis(cg_analysis::AnalysisError::Sim(sim(kind))).exit_code(),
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
