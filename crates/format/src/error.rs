//! The run-folder format's one error type: a file that cannot be read,
//! written or trusted, or a folder the request cannot use.

use std::path::PathBuf;

use cg_model::ModelError;

/// Anything reading or writing run folders, sweeps and tables can fail with.
#[derive(Debug, thiserror::Error)]
pub enum FormatError {
    /// The parameters a file holds or a request gives cannot describe a run.
    #[error(transparent)]
    Model(#[from] ModelError),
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

/// Whether an I/O error says the place asked for cannot be used at all (no
/// permission, a read-only file system): the request must name another.
pub fn unusable(e: &std::io::Error) -> bool {
    matches!(
        e.kind(),
        std::io::ErrorKind::PermissionDenied | std::io::ErrorKind::ReadOnlyFilesystem
    )
}

impl FormatError {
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

    /// Whether the request is at fault (bad parameters, a folder it cannot
    /// use, a place without permission) rather than the work failing (a
    /// damaged file, a full disk).
    pub fn is_request(&self) -> bool {
        match self {
            Self::Model(e) => e.is_request(),
            Self::Output { .. } => true,
            Self::Io { source, .. } => unusable(source),
            Self::Parquet { .. } | Self::Format { .. } => false,
        }
    }
}
