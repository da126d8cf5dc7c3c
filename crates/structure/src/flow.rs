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
//! the velocity jump in less than a quarter of the box, and when noise alone
//! would not give so small an `f`.
//!
//! **Noise floor.** A time average of few snapshots at a low shear rate is
//! dominated by the velocity fluctuations, and sorting noisy bins always
//! finds some that look fast: a uniform flow plus noise has `f < 0.5`. The
//! noise is estimated from the window itself: each snapshot's departure from
//! the mean profile is given a random sign and the signed departures are
//! averaged onto the uniform profile (a sign-flip resampling; it keeps the
//! correlation between neighbouring bins that the kernel introduces, and
//! assumes the snapshots are independent). The noise floor is the
//! localisation that 1 % of these resampled uniform flows fall below; a band
//! must lie below it as well as below the threshold.

use cg_format::read::Snapshot;
use cg_model::rng::Rng;
use serde::{Deserialize, Serialize};

/// Threshold on the localisation below which a profile is a shear band.
pub const BAND_THRESHOLD: f64 = 0.25;

/// What the velocity profile says about banding.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Banding {
    /// Fraction of the height carrying half the velocity rise, in (0, 0.5].
    pub localisation: f64,
    /// The localisation that 1 % of uniform flows with the window's noise
    /// fall below; `None` with fewer than two snapshots (no noise estimate).
    /// Near 0.5 when the profile is well resolved.
    pub noise_floor: Option<f64>,
    /// `localisation` below both [`BAND_THRESHOLD`] and the noise floor.
    pub banded: bool,
    /// Largest local shear rate over the imposed one.
    pub max_rate_ratio: f64,
}

/// Sign patterns drawn for the noise floor: every one when there are at most
/// this many, a seeded random selection of this many otherwise.
const SIGN_PATTERNS: usize = 1024;

/// Fraction of the resampled uniform flows allowed below the noise floor.
const FLOOR_QUANTILE: f64 = 0.01;

/// Fraction of the height carrying half the rise `shear_rate * n` of a
/// profile of `n` equal bins (see the module doc).
fn localisation(local_rates: &[f64], shear_rate: f64) -> f64 {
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
    (used / n as f64).clamp(0.0, 1.0)
}

/// The noise floor of the localisation (module doc): `samples` are the
/// window's per-snapshot profiles as contributions whose plain average is
/// `mean`.
fn noise_floor(mean: &[f64], samples: &[Vec<f64>], shear_rate: f64) -> Option<f64> {
    let m = samples.len();
    if m < 2 {
        return None;
    }
    let departures: Vec<Vec<f64>> = samples
        .iter()
        .map(|s| {
            s.iter()
                .zip(mean)
                .map(|(s, r)| (s - r) / m as f64)
                .collect()
        })
        .collect();
    let exhaustive = m < usize::BITS as usize && 1usize << m <= SIGN_PATTERNS;
    let patterns = if exhaustive {
        1usize << m
    } else {
        SIGN_PATTERNS
    };
    let mut rng = Rng::new(0x5eed_ba4d);
    let mut signs = vec![1.0; m];
    let mut draw = vec![0.0; mean.len()];
    let mut resampled: Vec<f64> = (0..patterns)
        .map(|k| {
            for (s, sign) in signs.iter_mut().enumerate() {
                let negative = if exhaustive {
                    (k >> s) & 1 == 1
                } else {
                    rng.next_u64() & 1 == 1
                };
                *sign = if negative { -1.0 } else { 1.0 };
            }
            draw.fill(shear_rate);
            for (dep, sign) in departures.iter().zip(&signs) {
                for (d, x) in draw.iter_mut().zip(dep) {
                    *d += sign * x;
                }
            }
            localisation(&draw, shear_rate)
        })
        .collect();
    resampled.sort_by(f64::total_cmp);
    Some(resampled[(FLOOR_QUANTILE * patterns as f64) as usize])
}

/// Banding of a profile of local shear rates (equal bins) under an imposed
/// `shear_rate`, with the noise floor from `samples`, the per-snapshot
/// profiles as contributions whose plain average is `local_rates` (a
/// density-weighted average passes `rho_s * rate_s / mean rho` for each
/// snapshot `s`); pass no samples for the bare threshold.
pub fn banding(local_rates: &[f64], samples: &[Vec<f64>], shear_rate: f64) -> Banding {
    let localisation = localisation(local_rates, shear_rate);
    let noise_floor = noise_floor(local_rates, samples, shear_rate);
    Banding {
        localisation,
        noise_floor,
        banded: localisation < BAND_THRESHOLD && noise_floor.is_none_or(|f| localisation < f),
        max_rate_ratio: local_rates.iter().copied().fold(0.0, f64::max) / shear_rate,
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
        let b = banding(&vec![0.1; 50], &[], 0.1);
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
        let b = banding(&rates, &[], 0.1);
        // half the rise fits in 2.78 of the 5 band bins: f = 0.0556
        assert!(
            (b.localisation - 0.5 / 0.9 * 5.0 / 50.0).abs() < 1e-12,
            "{b:?}"
        );
        assert!(b.banded);
    }
    /// `m` snapshot profiles: `shape` plus independent
    /// Gaussian noise of standard deviation `sigma` per bin and snapshot.
    fn noisy(shape: &[f64], m: usize, sigma: f64, seed: u64) -> (Vec<f64>, Vec<Vec<f64>>) {
        let mut rng = Rng::new(seed);
        let samples: Vec<Vec<f64>> = (0..m)
            .map(|_| shape.iter().map(|r| r + sigma * rng.normal()).collect())
            .collect();
        let mean = (0..shape.len())
            .map(|k| samples.iter().map(|s| s[k]).sum::<f64>() / m as f64)
            .collect();
        (mean, samples)
    }

    #[test]
    fn without_noise_the_floor_is_the_uniform_value_at_any_size() {
        for bins in [1, 2, 3, 255, 256, 257] {
            let flat = vec![0.1; bins];
            let b = banding(&flat, &[flat.clone(), flat.clone()], 0.1);
            // every resampled flow is the uniform one: f = 1/2 up to the
            // round-off of summing the bins' rises (a few ulp per bin)
            let floor = b.noise_floor.unwrap();
            assert!((floor - 0.5).abs() < 1e-12, "{bins} bins: {floor}");
            assert!(!b.banded);
        }
        // one snapshot says nothing about the noise
        assert_eq!(banding(&[0.1; 8], &[vec![0.1; 8]], 0.1).noise_floor, None);
    }

    #[test]
    fn noise_alone_is_not_a_band() {
        // a uniform flow seen through 8 snapshots whose mean carries noise of
        // 1.4 times the imposed rate per bin (sigma / sqrt 8): sorting picks
        // the noisy fast bins and the bare threshold calls it a band
        let (mean, samples) = noisy(&[0.1; 50], 8, 0.4, 7);
        let bare = banding(&mean, &[], 0.1);
        assert!(bare.banded && bare.localisation < 0.25, "{bare:?}");
        // the resampled uniform flows are as noisy, so 1 % of them reach a
        // smaller localisation than this one (it is itself such a flow)
        let b = banding(&mean, &samples, 0.1);
        let floor = b.noise_floor.unwrap();
        assert!(floor < b.localisation && !b.banded, "{b:?}");
    }

    #[test]
    fn a_band_stands_out_of_moderate_noise() {
        // the band of the test above, seen through 12 snapshots (the random
        // sign path) with noise of 0.2 times the rate per bin in the mean
        let mut shape = vec![0.1 * 0.1 * 50.0 / 45.0; 50];
        for r in shape.iter_mut().take(25).skip(20) {
            *r = 0.1 * 0.9 * 50.0 / 5.0;
        }
        let (mean, samples) = noisy(&shape, 12, 0.02 * 12f64.sqrt(), 11);
        let b = banding(&mean, &samples, 0.1);
        // uniform flows with that noise stay near f = 0.5: the fastest half
        // of the bins is about 0.16 above the mean, so f is about 0.43, and
        // 1 % of them reach about 0.40; the band is near 0.056
        let floor = b.noise_floor.unwrap();
        assert!(floor > 0.3 && floor <= 0.5, "{b:?}");
        assert!(b.localisation < 0.08 && b.banded, "{b:?}");
    }
}
