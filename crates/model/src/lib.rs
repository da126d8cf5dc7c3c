//! `cg-model`: what a sheared packing of frictionless soft spheres is, with
//! no engine and no files. [`units`] states the unit system; [`params`] the
//! parameters and their validation; [`contact`] the contact law and what a
//! contact records; [`drive`] how the shear enters (the streaming profile),
//! [`drag`] the background drag; [`state`] the particles in their [`boundary`] box, which owns
//! the Lees-Edwards image rule every crate of the workspace uses, and
//! [`cells`] its cell grid for pair searches; [`observe`]
//! the quantities a run measures; [`protocol`] what the preparation did;
//! [`cadence`] when a run records; [`servo`] how the box follows an imposed
//! pressure; [`rng`] the seeded generator; [`excerpt`]
//! how messages quote what they refuse; [`limits`] the memory a request
//! may ask for.
//!
//! It must not depend on the engine, the run-folder format or any file
//! library: the analysis crates read runs through `cg-format` and describe
//! them with these types alone.

pub mod boundary;
pub mod cadence;
pub mod cells;
pub mod contact;
pub mod drag;
pub mod drive;
pub mod error;
pub mod excerpt;
pub mod limits;
pub mod observe;
pub mod params;
pub mod protocol;
pub mod rng;
pub mod servo;
pub mod state;
pub mod units;

pub use boundary::LeesEdwardsBox;
pub use error::ModelError;
pub use params::Params;
pub use state::{Particles, State};
