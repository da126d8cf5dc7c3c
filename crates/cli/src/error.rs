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

impl CliError {
    /// 2 for mistakes in the request, 1 for failures while doing the work,
    /// 130 for work stopped by a signal (resumable), as shells report it.
    pub fn exit_code(&self) -> u8 {
        use cg_analysis::AnalysisError as A;
        // what the simulator's readers call a bad request, whichever crate
        // passed it on
        let bad = |e: &cg_sim::SimError| {
            matches!(
                e,
                cg_sim::SimError::InvalidParam { .. }
                    | cg_sim::SimError::Config(_)
                    | cg_sim::SimError::Output { .. }
            )
        };
        match self {
            CliError::Interrupted(_) => 130,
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
