//! `cg-structure`: detect and quantify structure in sheared packings —
//! layering along the gradient direction ([`layers`]), bond order
//! ([`bond_order`]), shear bands and other inhomogeneous flow ([`flow`]) —
//! and combine them into a run's verdict ([`report`]), so that every flow
//! curve can mark the runs that were not homogeneous.

pub mod bond_order;
pub mod error;
pub mod fabric;
pub mod flow;
pub mod layers;
pub mod report;
/// The tensors live with the coarse-grained fields that also need them.
pub use cg_fields::tensor;

pub use error::StructureError;
pub use report::{Options, StructureReport, analyse};
