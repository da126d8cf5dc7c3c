//! The sweeps' one error type: what running a sweep's points (the engine)
//! or reading and writing its folder (the format) reports.

use cg_engine::EngineError;
use cg_format::FormatError;
use cg_model::ModelError;

/// Anything planning, running, summarising or scripting a sweep can fail
/// with.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The sweep file or a point's parameters cannot describe a run.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The sweep folder, its manifest or a script could not be read, written
    /// or trusted.
    #[error(transparent)]
    Format(#[from] FormatError),
    /// A point's run failed.
    #[error(transparent)]
    Engine(#[from] EngineError),
}

impl SweepError {
    /// Whether the request is at fault rather than the work failing.
    pub fn is_request(&self) -> bool {
        match self {
            Self::Model(e) => e.is_request(),
            Self::Format(e) => e.is_request(),
            Self::Engine(e) => e.is_request(),
        }
    }
}
