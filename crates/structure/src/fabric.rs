//! The contact fabric of a snapshot and over a window of snapshots
//! (`cg_fields::fabric` holds the measures of a fabric tensor: its
//! anisotropy `|R'|`, `J2` and major direction).

use std::path::Path;

use serde::{Deserialize, Serialize};

use cg_fields::tensor::Sym3;

use crate::StructureError;

pub use cg_fields::fabric::Fabric;

/// The fabric over the contact snapshots of a window.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WindowFabric {
    /// Snapshots in the window (with contacts).
    pub snapshots: usize,
    /// The fabric of the snapshots' mean tensor.
    pub mean: Fabric,
    /// The standard error of the anisotropy, from its spread over the
    /// snapshots (NaN for one snapshot).
    pub anisotropy_err: f64,
}

/// The fabric of the contact table at `contacts` over its snapshots from
/// step `from_step` on. None when no snapshot there has a contact.
pub fn window(contacts: &Path, from_step: i64) -> Result<Option<WindowFabric>, StructureError> {
    let snaps = cg_format::read::read_contacts(contacts)?;
    let each: Vec<Fabric> = snaps
        .iter()
        .filter(|s| s.step >= from_step)
        .filter_map(|s| Fabric::of_branches(&s.branch))
        .collect();
    let Some(tensor) = Sym3::mean(each.iter().map(|f| &f.tensor)) else {
        return Ok(None);
    };
    let contacts_total = each.iter().map(|f| f.contacts).sum();
    let n = each.len() as f64;
    let mean_a = each.iter().map(|f| f.anisotropy).sum::<f64>() / n;
    let var = each
        .iter()
        .map(|f| (f.anisotropy - mean_a).powi(2))
        .sum::<f64>()
        / (n - 1.0);
    Ok(
        Fabric::of_tensor(tensor, contacts_total).map(|mean| WindowFabric {
            snapshots: each.len(),
            mean,
            anisotropy_err: (var / n).sqrt(),
        }),
    )
}
