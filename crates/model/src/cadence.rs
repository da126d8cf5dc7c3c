//! When a run's series rows and snapshots fall, in steps: derived from the
//! parameters alone, so the run driver, the folder check and the readers
//! agree on where a run's parts end.

use crate::params::Valid;

/// When series rows and snapshots fall, in steps, and the total.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cadence {
    /// Steps between series rows (fractional: rows fall on the step nearest
    /// each multiple of the requested strain, so no rounding accumulates).
    pub series: f64,
    /// Steps between snapshots, likewise.
    pub snapshot: f64,
    /// Shear steps in all.
    pub total: u64,
}
/// Whether `k` is the step nearest to a positive multiple of `every` steps.
fn on_grid(k: u64, every: f64) -> bool {
    let m = (k as f64 / every).round();
    m >= 1.0 && (m * every).round() as u64 == k
}
impl Cadence {
    /// The cadence the parameters ask for (intervals of at least one step).
    pub fn of(params: &Valid) -> Self {
        let strain_per_step = params.shear.rate * params.derived().dt;
        let steps = |strain: f64| (strain / strain_per_step).max(1.0);
        Self {
            series: steps(params.output.series_every),
            snapshot: steps(params.output.snapshot_every),
            total: (params.shear.strain / strain_per_step).round() as u64,
        }
    }

    /// Whether step `k` ends with a snapshot: on the snapshot grid and at
    /// the last step, skipping a grid point within half an interval of the
    /// last.
    pub fn is_snapshot(&self, k: u64) -> bool {
        k == self.total
            || (on_grid(k, self.snapshot)
                && (self.total.saturating_sub(k) as f64) >= 0.5 * self.snapshot)
    }

    /// Whether step `k` records a series row (every snapshot step too).
    pub fn is_series(&self, k: u64) -> bool {
        on_grid(k, self.series) || self.is_snapshot(k)
    }
}
