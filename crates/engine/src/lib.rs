//! `cg-engine`: a lean discrete-element engine for steady simple shear of
//! frictionless, polydisperse soft spheres in a Lees-Edwards periodic box.
//!
//! The pipeline, one module per stage: [`prepare`] makes the packing,
//! [`integrate`] advances it (drift, [`broad_phase`], [`narrow_phase`],
//! kick, [`collision`] for hard-sphere events) on a pool of [`threads`],
//! and [`run`] strings it together with checkpoints and the stability
//! [`guard`], writing through `cg-format`. [`limits`] refuses runs the
//! machine's memory cannot hold; [`bench`] times the step. [`import`] turns
//! other codes' dumps into run folders; it lives here, not in the format,
//! because a frame without contact forces has its contacts and stresses
//! rebuilt with the engine's contact law.
//!
//! The model (parameters, state, drives, measured quantities) is
//! `cg-model`; the files are `cg-format`. Nothing outside the binary and the
//! sweeps needs this crate.

pub mod bench;
pub mod broad_phase;
pub mod collision;
pub mod error;
pub mod guard;
pub mod import;
pub mod integrate;
pub mod limits;
pub mod narrow_phase;
pub mod prepare;
pub mod run;
#[cfg(test)]
mod test_support;
pub mod threads;

pub use error::EngineError;
