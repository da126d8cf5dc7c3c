//! The coarse-graining crate's error type.

/// What coarse-graining can fail with.
#[derive(Debug, thiserror::Error)]
pub enum FieldsError {
    /// Reading the run's files failed.
    #[error(transparent)]
    Format(#[from] cg_format::FormatError),
    /// A request that cannot be met (width, window, points).
    #[error("{0}")]
    Invalid(String),
    /// Particle and contact data do not belong together.
    #[error("{0}")]
    Mismatch(String),
}

impl FieldsError {
    /// Whether the request is at fault (what to change is in it) rather
    /// than the work failing.
    pub fn is_request(&self) -> bool {
        match self {
            Self::Format(e) => e.is_request(),
            Self::Invalid(_) => true,
            Self::Mismatch(_) => false,
        }
    }
}
