//! `cg-fields`: kernel coarse-graining of particle and contact data into
//! continuum fields (density, velocity, stress, temperature), aware of
//! Lees-Edwards images, the way MercuryCG does it for MercuryDPM but reading
//! `cg` run files (or any files with the same columns).
//!
//! [`kernel`] holds the kernels, [`profile`] the 1D profiles along y,
//! [`grid`] full 3D grids, [`io`] reading runs and writing fields, and
//! [`tensor`] and [`fabric`] the measures of symmetric tensors (principal
//! values and angles, the contact fabric's anisotropy).

pub mod error;
pub mod fabric;
pub mod grid;
pub mod io;
pub mod kernel;
pub mod profile;
pub mod tensor;

pub use error::FieldsError;
pub use kernel::{Kernel, KernelKind};
pub use profile::{Fluctuation, Profile, ProfileSpec};
