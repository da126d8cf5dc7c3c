//! The structure crate's error type.

/// What structure analysis can fail with.
#[derive(Debug, thiserror::Error)]
pub enum StructureError {
    /// Reading the run failed.
    #[error(transparent)]
    Sim(#[from] cg_sim::SimError),
    /// Coarse-graining the velocity profile failed.
    #[error(transparent)]
    Fields(#[from] cg_fields::FieldsError),
    /// A request that cannot be met.
    #[error("{0}")]
    Invalid(String),
}
