//! Inhomogeneous flow: shear bands in the velocity profile, secondary flow
//! along the vorticity direction, and density clustering.
//!
//! **Localisation.** Across the box the velocity rises by exactly
//! `shear_rate * L_y` (the Lees-Edwards images impose it). Sort the bins of
//! the coarse-grained profile by local shear rate, largest first, and count
//! how much of the height it takes to carry half of that rise: the
//! localisation `f` is that fraction of the height. A homogeneous flow needs
//! half the height (`f = 0.5`); a band that carries the whole rise in a tenth
//! of the height gives `f = 0.05`. A run is **banded** when `f < 0.25`: half
//! the velocity jump in less than a quarter of the box.

use cg_sim::read::Snapshot;
use serde::{Deserialize, Serialize};

/// Threshold on the localisation below which a profile is a shear band.
pub const BAND_THRESHOLD: f64 = 0.25;

/// What the velocity profile says about banding.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Banding {
    /// Fraction of the height carrying half the velocity rise, in (0, 0.5].
    pub localisation: f64,
    /// `localisation < BAND_THRESHOLD`.
    pub banded: bool,
    /// Largest local shear rate over the imposed one.
    pub max_rate_ratio: f64,
}

/// Banding of a profile of local shear rates (equal bins) under an imposed
/// `shear_rate`.
pub fn banding(local_rates: &[f64], shear_rate: f64) -> Banding {
    let n = local_rates.len();
    let mut sorted: Vec<f64> = local_rates.to_vec();
    sorted.sort_by(|a, b| b.total_cmp(a));
    // the rise carried by each bin is rate * dy; the total is shear_rate * ly
    let total = shear_rate * n as f64;
    let mut carried = 0.0;
    let mut used = n as f64;
    for (k, r) in sorted.iter().enumerate() {
        if carried + r >= 0.5 * total {
            // interpolate within the bin that crosses half
            used = k as f64 + (0.5 * total - carried) / r;
            break;
        }
        carried += r;
    }
    let localisation = (used / n as f64).clamp(0.0, 1.0);
    Banding {
        localisation,
        banded: localisation < BAND_THRESHOLD,
        max_rate_ratio: sorted.first().map_or(0.0, |r| r / shear_rate),
    }
}

/// Secondary flow: the amplitude of the mean x velocity fluctuation as a
/// function of z (bins along z, averaged over x and y and over the given
/// snapshots), relative to the image speed `shear_rate * L_y / 2`. Near 0
/// for a homogeneous shear flow; LAMMPS runs of this system develop an
/// `O(0.1)` z-modulation at shear rate 1 after about 15 strain units.
pub fn secondary_flow(snaps: &[&Snapshot], bins: usize) -> f64 {
    let Some(first) = snaps.first() else {
        return 0.0;
    };
    let b = first.sim_box;
    let mut sum = vec![0.0; bins];
    let mut count = vec![0.0; bins];
    for s in snaps {
        for (p, v) in s.pos.iter().zip(&s.vel) {
            let k = ((p.z / b.lz * bins as f64) as usize).min(bins - 1);
            sum[k] += v.x - s.sim_box.stream_velocity(p.y);
            count[k] += 1.0;
        }
    }
    let scale = 0.5 * b.shear_rate * b.ly;
    let mean: Vec<f64> = sum
        .iter()
        .zip(&count)
        .map(|(s, c)| if *c > 0.0 { s / c } else { 0.0 })
        .collect();
    let avg = mean.iter().sum::<f64>() / bins as f64;
    mean.iter().map(|m| (m - avg).abs()).fold(0.0, f64::max) / scale.max(f64::MIN_POSITIVE)
}

/// Clustering: the coefficient of variation of the particle count in cubic
/// cells of side about `cell` (length units), relative to the Poisson value
/// `1/sqrt(mean count)` of an ideal gas at the same density. Dense random
/// packings sit well below 1 (they are more uniform than a gas); values above
/// 1 mean clusters and voids.
pub fn clustering(snap: &Snapshot, cell: f64) -> f64 {
    let b = snap.sim_box;
    let n = [
        (b.lx / cell).round().max(1.0) as usize,
        (b.ly / cell).round().max(1.0) as usize,
        (b.lz / cell).round().max(1.0) as usize,
    ];
    let mut counts = vec![0.0; n[0] * n[1] * n[2]];
    for p in &snap.pos {
        let c = |v: f64, l: f64, k: usize| ((v / l * k as f64) as usize).min(k - 1);
        counts[c(p.x, b.lx, n[0]) + n[0] * (c(p.y, b.ly, n[1]) + n[1] * c(p.z, b.lz, n[2]))] += 1.0;
    }
    let m = counts.len() as f64;
    let mean = counts.iter().sum::<f64>() / m;
    if mean <= 0.0 {
        return 0.0;
    }
    let var = counts.iter().map(|c| (c - mean).powi(2)).sum::<f64>() / m;
    var.sqrt() / mean * mean.sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_homogeneous_profile_is_not_banded() {
        let b = banding(&vec![0.1; 50], 0.1);
        assert!((b.localisation - 0.5).abs() < 1e-12 && !b.banded);
        assert!((b.max_rate_ratio - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_band_in_a_tenth_of_the_height_is_banded() {
        // 5 of 50 bins carry 90 % of the rise
        let mut rates = vec![0.1 * 0.1 * 50.0 / 45.0; 50];
        for r in rates.iter_mut().take(25).skip(20) {
            *r = 0.1 * 0.9 * 50.0 / 5.0;
        }
        let b = banding(&rates, 0.1);
        // half the rise fits in 2.78 of the 5 band bins: f = 0.0556
        assert!(
            (b.localisation - 0.5 / 0.9 * 5.0 / 50.0).abs() < 1e-12,
            "{b:?}"
        );
        assert!(b.banded);
    }
}
