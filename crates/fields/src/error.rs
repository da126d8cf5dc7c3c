//! The coarse-graining crate's error type.

/// What coarse-graining can fail with.
#[derive(Debug, thiserror::Error)]
pub enum FieldsError {
    /// Reading the run's files failed.
    #[error(transparent)]
    Sim(#[from] cg_sim::SimError),
    /// A request that cannot be met (width, window, points).
    #[error("{0}")]
    Invalid(String),
    /// Particle and contact data do not belong together.
    #[error("{0}")]
    Mismatch(String),
}
