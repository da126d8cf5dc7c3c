//! `cg-format`: the run folder on disk, and nothing that computes a run.
//! [`schema`] defines the tables and their metadata; [`output`] writes parts
//! and [`atomic`] every file (never half a file, never through a link);
//! [`checkpoint`] holds the exact state to resume from; [`status`] and
//! [`lock`] a run's outcome and its writer; [`folder`] names a run's and a
//! sweep's files and checks them; [`migrate`] brings older tables to
//! today's layout; [`read`] reads them back (and Parquet
//! other tools wrote); [`export`] writes snapshots for other codes;
//! [`fault`] holds the crash tests' fault points.
//!
//! It depends on `cg-model` only: the engine writes through it, and the
//! analysis crates read through it without linking the engine.

pub mod atomic;
pub mod checkpoint;
pub mod error;
pub mod export;
pub mod fault;
pub mod files;
pub mod folder;
pub mod lock;
pub mod migrate;
pub mod open;
pub mod output;
pub mod read;
pub mod schema;
pub mod status;

pub use error::FormatError;
