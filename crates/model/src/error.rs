//! The model's one error type: a parameter or a configuration that cannot
//! describe a run. Every message says what to change.

/// A parameter set that cannot be run as given.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// A parameter is out of range.
    #[error("{key} = {value} {reason}")]
    InvalidParam {
        /// The configuration key, e.g. `system.phi`.
        key: String,
        /// The offending value as given.
        value: String,
        /// Why it is refused and what to do instead.
        reason: String,
    },
    /// A configuration file could not be parsed.
    #[error("bad configuration: {0}")]
    Config(String),
}

impl ModelError {
    /// Whether the request is at fault (what to change is in the request):
    /// always, since the model only judges what it was asked for.
    pub fn is_request(&self) -> bool {
        true
    }
}
