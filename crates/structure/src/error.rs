//! The structure crate's error type.

/// What structure analysis can fail with.
#[derive(Debug, thiserror::Error)]
pub enum StructureError {
    /// Reading the run failed.
    #[error(transparent)]
    Format(#[from] cg_format::FormatError),
    /// Coarse-graining the velocity profile failed.
    #[error(transparent)]
    Fields(#[from] cg_fields::FieldsError),
    /// A request that cannot be met.
    #[error("{0}")]
    Invalid(String),
}

impl StructureError {
    /// Whether the request is at fault rather than the work failing.
    pub fn is_request(&self) -> bool {
        match self {
            Self::Format(e) => e.is_request(),
            Self::Fields(e) => e.is_request(),
            Self::Invalid(_) => true,
        }
    }
}
