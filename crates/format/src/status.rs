//! A run's stage and outcome: `status.json`, a report for people and
//! scripts. Whether a run finished is decided by its checkpoint
//! ([`crate::read::phase`]); status.json is believed only for a failure.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::FormatError;
use crate::files;
/// What stage a run is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Phase {
    /// Making the packing.
    #[default]
    Preparing,
    /// Shearing.
    Shearing,
    /// Done.
    Finished,
    /// Stopped by a guard or an error.
    Failed,
}
impl Phase {
    /// Its name as files and tables write it (`finished`, ...).
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::Preparing => "preparing",
            Self::Shearing => "shearing",
            Self::Finished => "finished",
            Self::Failed => "failed",
        }
    }
}

impl std::fmt::Display for Phase {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The outcome recorded in `status.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Status {
    /// Stage reached.
    pub phase: Phase,
    /// Step reached.
    pub step: u64,
    /// Steps the run will take in all.
    pub total_steps: u64,
    /// Strain reached.
    pub strain: f64,
    /// Strain the run will reach.
    pub strain_total: f64,
    /// Why it failed, if it did.
    pub message: Option<String>,
}
impl Status {
    /// Read a run folder's status.
    pub fn read(dir: &Path) -> Result<Self, FormatError> {
        let path = dir.join(files::STATUS);
        let text = crate::atomic::text_of(&path)?;
        serde_json::from_str(&text).map_err(|e| FormatError::format(&path, e.to_string()))
    }

    /// Write it into the run folder `dir` (atomically).
    pub fn write(&self, dir: &Path) -> Result<(), FormatError> {
        crate::atomic::write(
            &dir.join(files::STATUS),
            serde_json::to_string_pretty(self)
                .expect("serialises")
                .as_bytes(),
        )
    }
}
