//! `cg-fields`: kernel coarse-graining of particle and contact data into
//! continuum fields (density, velocity, stress, temperature), aware of
//! Lees-Edwards images, the way MercuryCG does it for MercuryDPM but reading
//! `cg` run files (or any files with the same columns).
//!
//! [`kernel`] holds the kernels, [`profile`] the 1D profiles along y,
//! [`grid`] full 3D grids, and [`io`] reading runs and writing fields.

pub mod error;
pub mod grid;
pub mod io;
pub mod kernel;
pub mod profile;

pub use error::FieldsError;
pub use kernel::{Kernel, KernelKind};
pub use profile::{Fluctuation, Profile, ProfileSpec};
