//! The analysis crate's one error type.

/// Anything an analysis can fail with.
#[derive(Debug, thiserror::Error)]
pub enum AnalysisError {
    /// Reading the run's files.
    #[error(transparent)]
    Sim(#[from] cg_sim::SimError),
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
    #[error("{path}: {message}")]
    Table {
        /// The file.
        path: String,
        /// What is wrong with it.
        message: String,
    },
}
