//! What the preparation of a packing did: the record every output file's
//! metadata and the checkpoint carry, so a run says how its packing was
//! made.

use serde::{Deserialize, Serialize};
/// What the preparation did, stored in every output file's metadata.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Protocol {
    /// Volume fraction of the random insertion.
    pub insert_phi: f64,
    /// Side along x of the insertion box, length units (every side, for
    /// the default cube; the box's shape is `system.box_shape`).
    pub insert_side: f64,
    /// Side along x of the final box, length units (every side, for the
    /// default cube).
    pub side: f64,
    /// Volume fraction reached (exact, from the drawn radii).
    pub phi: f64,
    /// Steps spent compressing.
    pub compress_steps: u64,
    /// Steps spent relaxing at the final density.
    pub relax_steps: u64,
    /// Largest force on a particle when the relaxation stopped, force units
    /// (below `1e-6 k_n d_p` when it converged).
    pub residual_force: f64,
    /// Largest overlap at the end, length units.
    pub max_overlap: f64,
    /// Contacts per particle at the end.
    pub coordination: f64,
    /// Description of the protocol in words.
    pub description: String,
}
