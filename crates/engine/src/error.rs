//! The engine's one error type: a packing that could not be made, dynamics
//! that left the method's range, or what the model and the format report.

use cg_format::FormatError;
use cg_model::ModelError;

/// Anything preparing, running or importing a run can fail with.
#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    /// The parameters cannot describe a run.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A run folder or file could not be read, written or trusted.
    #[error(transparent)]
    Format(#[from] FormatError),
    /// The initial packing could not be made.
    #[error("preparation failed: {0}")]
    Preparation(String),
    /// The dynamics left the range where the method is valid.
    #[error("run stopped at step {step} (strain {strain:.4}): {reason}")]
    Unstable {
        /// Step at which the guard fired.
        step: u64,
        /// Shear strain at that step.
        strain: f64,
        /// What happened and which parameter to change.
        reason: String,
    },
}

impl EngineError {
    /// Whether the request is at fault rather than the work failing: as the
    /// model and the format judge theirs; a failed preparation or an
    /// unstable run is failed work.
    pub fn is_request(&self) -> bool {
        match self {
            Self::Model(e) => e.is_request(),
            Self::Format(e) => e.is_request(),
            Self::Preparation(_) | Self::Unstable { .. } => false,
        }
    }
}
