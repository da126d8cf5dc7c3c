//! The engine's own memory figure; the check itself is the model's
//! (`cg_model::limits`), shared with the coarse-graining.

pub use cg_model::limits::{IGNORE, available_memory, check_memory};

/// Bytes of memory a run needs per particle, with room to spare: the state
/// and the step's scratch are about 540 (docs/benchmarks.md), and a
/// snapshot's copies for the writer thread (the state, the particle and
/// contact tables) add about as much again.
pub const RUN_BYTES_PER_PARTICLE: f64 = 1200.0;
