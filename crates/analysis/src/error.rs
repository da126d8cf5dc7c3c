//! The analysis crate's one error type.

/// Anything an analysis can fail with.
#[derive(Debug, thiserror::Error)]
pub enum AnalysisError {
    /// Reading the run's files.
    #[error(transparent)]
    Format(#[from] cg_format::FormatError),
    /// The structure analysis of its snapshots.
    #[error(transparent)]
    Structure(#[from] cg_structure::StructureError),
    /// A request the run cannot answer (too short a series, a window past
    /// its end, a non-finite strain), with what to change.
    #[error("{0}")]
    Request(String),
    /// A model that the data do not support: too few points, parameters
    /// the data do not determine, no convergence, or residuals far beyond
    /// the error bars. Not a number: why.
    #[error("{0}")]
    NoFit(String),
    /// A file that is not a summary table, or not this version's.
    #[error("{}: {message}", path.display())]
    Table {
        /// The file.
        path: std::path::PathBuf,
        /// What is wrong with it.
        message: String,
    },
}

impl AnalysisError {
    /// Whether the request is at fault (a window past the run's end, a
    /// folder of the wrong kind) rather than the work failing (a damaged
    /// file, data that support no fit).
    pub fn is_request(&self) -> bool {
        match self {
            Self::Format(e) => e.is_request(),
            Self::Structure(e) => e.is_request(),
            // a table that is not a summary of a version this build reads,
            // or two tables that disagree about one run: another input
            Self::Request(_) | Self::Table { .. } => true,
            Self::NoFit(_) => false,
        }
    }
}
