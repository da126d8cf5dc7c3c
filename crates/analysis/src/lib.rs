//! `cg-analysis`: what a run's time series says once the shear is steady.
//! [`stats`] finds the end of the transient and puts honest error bars on
//! correlated means; [`summary`] turns one run into its [`Summary`] (the
//! steady-state averages, the dimensionless numbers, the energy balance
//! and the structure verdicts of `cg-structure`); [`table`] writes and
//! reads a sweep's summaries as one Parquet table, its columns declared
//! once.
//!
//! A crate of its own because none of the others fits it: the simulator
//! must not know about statistics, the structure crate measures snapshots
//! rather than series, and the command line should only print what this
//! computes.

pub mod error;
pub mod fit;
pub mod stats;
pub mod summary;
pub mod table;

pub use error::AnalysisError;
pub use summary::{Summary, analyse};
