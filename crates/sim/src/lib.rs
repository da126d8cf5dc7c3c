//! `cg-sim`: a lean discrete-element simulator for steady simple shear of
//! frictionless, polydisperse soft spheres in a Lees-Edwards periodic box.
//!
//! The pipeline, one module per stage: [`prepare`] makes the packing,
//! [`integrate`] advances it (drift, [`broad_phase`], [`narrow_phase`],
//! kick) under a [`drive`] on a pool of [`threads`], [`observe`] measures the global time series,
//! [`output`] writes Parquet and [`run`] strings it together with
//! checkpoints and the stability [`guard`]. [`units`] states the unit
//! system; [`boundary`] owns the Lees-Edwards image rule that every crate of
//! the workspace uses. Around the runs: [`folder`] names a run folder's
//! files and checks them, [`read`] reads them back (and Parquet other tools
//! wrote), [`sweep`] is a set of runs over volume fractions and rates.

pub mod atomic;
pub mod bench;
pub mod boundary;
pub mod broad_phase;
pub mod checkpoint;
pub mod collision;
pub mod contact;
pub mod drive;
pub mod error;
pub mod excerpt;
pub mod export;
pub mod fault;
pub mod folder;
pub mod guard;
pub mod import;
pub mod integrate;
pub mod limits;
pub mod narrow_phase;
pub mod observe;
pub mod output;
pub mod params;
pub mod prepare;
pub mod read;
pub mod rng;
pub mod run;
pub mod schema;
pub mod state;
pub mod sweep;
#[cfg(test)]
mod test_support;
pub mod threads;
pub mod units;

pub use boundary::LeesEdwardsBox;
pub use error::SimError;
pub use params::Params;
pub use state::{Particles, State};
