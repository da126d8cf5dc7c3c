//! The simulator's one error type. Every message says what went wrong and
//! what to change.

use std::path::PathBuf;

/// Anything the simulator, its preparation or its files can fail with.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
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
    /// A file operation failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// Parquet encoding or decoding failed.
    #[error("{}: {message}", path.display())]
    Parquet {
        /// The file.
        path: PathBuf,
        /// What the Parquet or Arrow library said.
        message: String,
    },
    /// A file is readable but is not what it should be (a foreign or
    /// truncated Parquet file, a missing column, a checkpoint of another run).
    #[error("{}: {message}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// The output folder is in a state the request cannot use.
    #[error("{}: {message}", path.display())]
    Output {
        /// The run folder.
        path: PathBuf,
        /// What is wrong and what to do.
        message: String,
    },
}

impl SimError {
    /// Wrap an I/O error with the path it concerns.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }

    /// Wrap a Parquet/Arrow error with the path it concerns.
    pub fn parquet(path: impl Into<PathBuf>, e: impl std::fmt::Display) -> Self {
        Self::Parquet {
            path: path.into(),
            message: e.to_string(),
        }
    }

    /// A format problem in a file.
    pub fn format(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        Self::Format {
            path: path.into(),
            message: message.into(),
        }
    }
}
