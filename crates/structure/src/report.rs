//! The structure verdict of a run: layering, bond order, banding and other
//! inhomogeneity over the steady-state window, and the order parameters as a
//! function of strain.
//!
//! Thresholds (docs/structure.md):
//! - **layered**: the mean Fourier amplitude at the dominant layer count over
//!   the window exceeds [`LAYER_THRESHOLD`] (0.2). Random packings of 4096
//!   spheres give 0.02 to 0.04; perfect layers 1.
//! - **onset strain**: the earliest snapshot strain from which every later
//!   snapshot exceeds the threshold at that count.
//! - **shear band**: localisation below [`crate::flow::BAND_THRESHOLD`] and
//!   below the noise floor of the window (`crate::flow`).

use std::path::Path;

use cg_fields::profile::{average, snapshot_profile};
use cg_fields::{Fluctuation, Kernel, KernelKind, ProfileSpec};
use cg_format::open::RunPaths;
use cg_format::read::{Snapshot, Table, read_snapshots};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::bond_order::{hexatic, mean_steinhardt, neighbour_pairs};
use crate::error::StructureError;
use crate::flow::{BAND_THRESHOLD, banding, clustering, secondary_flow};
use crate::layers::{Layering, amplitude, assign, crossings_per_strain, layering, layering_at};

/// Fourier amplitude above which a run counts as layered.
pub const LAYER_THRESHOLD: f64 = 0.2;

/// Most snapshots of the window used for the costlier bond-order averages.
const BOND_SNAPSHOTS: usize = 8;

/// Analysis options.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Options {
    /// Start of the steady-state window (strain); default: the second half
    /// of the run.
    pub from_strain: Option<f64>,
    /// Neighbour cutoff for bond order, length units; default `1.4 d_p`.
    pub r_cut: Option<f64>,
}

/// Order parameters of one snapshot.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SnapshotOrder {
    /// Strain.
    pub strain: f64,
    /// Layer count of this snapshot's largest amplitude.
    pub layer_count: usize,
    /// That amplitude.
    pub layer_order: f64,
    /// The amplitude at the window's dominant layer count.
    pub order_at_dominant: f64,
}

/// The verdict.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StructureReport {
    /// Whether the steady state is layered.
    pub layered: bool,
    /// Fraction of the height (in quarters) whose local layer order exceeds
    /// the threshold: 1 for a fully layered stack, 0 for none, in between
    /// for layers in part of the height.
    pub layered_fraction: f64,
    /// Layered in part of the height only (some but not all quarters).
    pub partially_layered: bool,
    /// Dominant layer count in the window.
    pub layer_count: usize,
    /// Mean amplitude at that count over the window.
    pub layer_order: f64,
    /// Layer spacing `L_y / n`, length units.
    pub layer_spacing: f64,
    /// Layer spacing over the mean diameter.
    pub layer_spacing_diameters: f64,
    /// Layer changes per particle per unit strain in the window (null when
    /// not layered or when no consecutive snapshots share a count).
    pub crossings_per_strain: Option<f64>,
    /// The same, before the onset of layering, counted across the planes
    /// the final number of layers would occupy in each snapshot: how often
    /// particles changed "layer" while there were none yet, the baseline
    /// for [`Self::crossings_per_strain`] (null when not layered or
    /// layered from the start).
    pub crossings_before_onset: Option<f64>,
    /// Mean per-particle Steinhardt q4 over (up to 8 snapshots of) the window.
    pub q4: f64,
    /// Mean per-particle Steinhardt q6.
    pub q6: f64,
    /// Mean in-layer hexatic order `|psi6|` (meaningful when layered).
    pub psi6: f64,
    /// Whether the time-averaged velocity profile is banded.
    pub shear_band: bool,
    /// Fraction of the height carrying half the velocity rise.
    pub localisation: f64,
    /// The localisation noise alone reaches in 1 % of resampled uniform
    /// flows (null with one snapshot); a band must lie below it.
    pub band_noise_floor: Option<f64>,
    /// Largest local shear rate over the imposed.
    pub max_rate_ratio: f64,
    /// Secondary flow amplitude along z, relative to the image speed.
    pub secondary_flow: f64,
    /// Clustering index in the window (1: an ideal gas).
    pub clustering: f64,
    /// Clustering index of the first snapshot (the prepared packing).
    pub clustering_initial: f64,
    /// Strain at which layering set in for good (null if never).
    pub onset_strain: Option<f64>,
    /// The window: first and last strain, and snapshots in it.
    pub window: (f64, f64, usize),
    /// Thresholds used: layer order, band localisation.
    pub thresholds: (f64, f64),
    /// Order parameters of every snapshot.
    pub evolution: Vec<SnapshotOrder>,
    /// What each layer carries and how the layers move, over the window at
    /// its dominant layer count (null when not layered).
    #[serde(default)]
    pub per_layer: Option<crate::layers::LayerMeasures>,
    /// The strongest planes over the window along any direction the shear
    /// keeps (normal in the y-z plane), layered or not: whether a packing
    /// not layered along y orders along the vorticity or a tilted direction
    /// instead (null for a box too small to hold a plane spacing, and in
    /// reports written before it was measured).
    #[serde(default)]
    pub planes: Option<crate::layers::Planes>,
}

/// Analyse the run at `path` (its folder or `DIR/run.parquet`).
pub fn analyse(path: &Path, opts: &Options) -> Result<StructureReport, StructureError> {
    let paths = RunPaths::open(path)?;
    let (snaps, table) = read_snapshots(&paths.particles)?;
    analyse_snapshots(&snaps, mean_diameter(&table, &snaps), opts)
}

/// The mean diameter the structure measures scale with, in length units:
/// the run's own (`system.mean_diameter`), or, for a table without cg
/// metadata (written elsewhere), twice the mean radius of its first
/// snapshot.
pub fn mean_diameter(table: &Table, snaps: &[Snapshot]) -> f64 {
    table.params().map_or_else(
        || {
            let r = &snaps[0].radius;
            2.0 * r.iter().sum::<f64>() / r.len().max(1) as f64
        },
        |p| p.system.mean_diameter,
    )
}

/// Analyse snapshots directly (mean diameter `d` in length units).
pub fn analyse_snapshots(
    snaps: &[Snapshot],
    d: f64,
    opts: &Options,
) -> Result<StructureReport, StructureError> {
    let order = layer_evolution(snaps, d, opts.from_strain)?;
    let window = &snaps[snaps.len() - order.window..];
    let window: Vec<&Snapshot> = window.iter().collect();
    let (n_win, last, dominant) = (window.len(), &snaps[snaps.len() - 1], order.dominant);
    let ly = last.sim_box.ly;
    // where in the height the layers are, averaged over the window
    let mut slabs = [0.0; crate::layers::SLABS];
    for w in &window {
        for (acc, v) in slabs
            .iter_mut()
            .zip(crate::layers::slab_orders(w, dominant))
        {
            *acc += v / n_win as f64;
        }
    }
    let layered_fraction =
        slabs.iter().filter(|&&v| v > LAYER_THRESHOLD).count() as f64 / slabs.len() as f64;
    let crossings = if order.layered {
        crossings_per_strain(&window, &order.window_layers)
    } else {
        None
    };
    let crossings_before = order.onset_strain.and_then(|onset| {
        let before: Vec<&Snapshot> = snaps.iter().filter(|s| s.strain < onset).collect();
        let at: Vec<Layering> = before.iter().map(|s| layering_at(s, dominant)).collect();
        crossings_per_strain(&before, &at)
    });
    let per_layer = if order.layered {
        let at: Vec<Layering> = window.iter().map(|s| layering_at(s, dominant)).collect();
        crate::layers::per_layer(&window, &at)
    } else {
        None
    };
    let (q4, q6, psi6) = mean_bond_order(&window, d, opts.r_cut.unwrap_or(1.4 * d), dominant, ly);
    let band = velocity_banding(&window, d)?;
    Ok(StructureReport {
        layered: order.layered,
        layered_fraction,
        partially_layered: layered_fraction > 0.0 && layered_fraction < 1.0,
        layer_count: dominant,
        layer_order: order.layer_order,
        layer_spacing: ly / dominant as f64,
        layer_spacing_diameters: ly / dominant as f64 / d,
        crossings_per_strain: crossings,
        crossings_before_onset: crossings_before,
        q4,
        q6,
        psi6,
        shear_band: band.banded,
        localisation: band.localisation,
        band_noise_floor: band.noise_floor,
        max_rate_ratio: band.max_rate_ratio,
        secondary_flow: secondary_flow(&window, 8),
        clustering: window.iter().map(|s| clustering(s, 3.0 * d)).sum::<f64>() / n_win as f64,
        clustering_initial: clustering(&snaps[0], 3.0 * d),
        onset_strain: order.onset_strain,
        window: (window[0].strain, last.strain, n_win),
        thresholds: (LAYER_THRESHOLD, BAND_THRESHOLD),
        evolution: order.evolution,
        per_layer,
        planes: crate::layers::planes(&window, d).map(|p| p.with_onset(snaps, LAYER_THRESHOLD)),
    })
}

/// How the layering of a run evolves: what [`layer_evolution`] finds.
#[derive(Debug, Clone)]
pub struct LayerEvolution {
    /// Every snapshot's layer count and order, and its order at the
    /// dominant count.
    pub evolution: Vec<SnapshotOrder>,
    /// The layer count that dominates the window.
    pub dominant: usize,
    /// Mean order at the dominant count over the window.
    pub layer_order: f64,
    /// Whether that exceeds [`LAYER_THRESHOLD`].
    pub layered: bool,
    /// Strain from which every later snapshot is layered (if layered).
    pub onset_strain: Option<f64>,
    /// Snapshots in the window: the last `window` of them.
    pub window: usize,
    /// The layering of each snapshot of the window.
    pub window_layers: Vec<Layering>,
}

/// The layering of every snapshot, with the verdicts over the window
/// from `from_strain` (default: the second half of the run). Only the
/// layer measures: no bond order, no profiles.
pub fn layer_evolution(
    snaps: &[Snapshot],
    d: f64,
    from_strain: Option<f64>,
) -> Result<LayerEvolution, StructureError> {
    let last = snaps
        .last()
        .ok_or_else(|| StructureError::Invalid("no snapshot to analyse".into()))?;
    let from = from_strain.unwrap_or(0.5 * last.strain);
    let n_win = snaps.iter().filter(|s| s.strain >= from - 1e-9).count();
    if n_win == 0 {
        return Err(StructureError::Invalid(format!(
            "no snapshot at strain >= {from}: the run ends at strain {:.4}",
            last.strain
        )));
    }
    // layering of every snapshot, and the count that dominates the window
    let all: Vec<Layering> = snaps.par_iter().map(|s| layering(s, d)).collect();
    let window_layers: Vec<Layering> = all[snaps.len() - n_win..].to_vec();
    let dominant = mode(window_layers.iter().map(|l| l.count));
    let at = |s: &Snapshot, n: usize| {
        let y: Vec<f64> = s.pos.iter().map(|p| p.y).collect();
        let (re, im) = amplitude(&y, s.sim_box.ly, n);
        (re * re + im * im).sqrt()
    };
    let evolution: Vec<SnapshotOrder> = snaps
        .iter()
        .zip(&all)
        .map(|(s, l)| SnapshotOrder {
            strain: s.strain,
            layer_count: l.count,
            layer_order: l.order,
            order_at_dominant: at(s, dominant),
        })
        .collect();
    let layer_order = evolution[snaps.len() - n_win..]
        .iter()
        .map(|e| e.order_at_dominant)
        .sum::<f64>()
        / n_win as f64;
    let layered = layer_order > LAYER_THRESHOLD;
    let onset_strain = if layered {
        crate::layers::onset(
            evolution.iter().map(|e| (e.strain, e.order_at_dominant)),
            LAYER_THRESHOLD,
        )
    } else {
        None
    };
    Ok(LayerEvolution {
        evolution,
        dominant,
        layer_order,
        layered,
        onset_strain,
        window: n_win,
        window_layers,
    })
}

/// Mean `q4`, `q6` and in-layer `psi6` (`dominant` layers across the
/// height `ly`) over a few snapshots spread over the window, neighbours
/// within `r_cut`: one pair search per snapshot serves all three.
fn mean_bond_order(
    window: &[&Snapshot],
    d: f64,
    r_cut: f64,
    dominant: usize,
    ly: f64,
) -> (f64, f64, f64) {
    let stride = window.len().div_ceil(BOND_SNAPSHOTS).max(1);
    let sample: Vec<&Snapshot> = window.iter().step_by(stride).copied().collect();
    let bond: Vec<(f64, f64, f64)> = sample
        .par_iter()
        .map(|s| {
            let pairs = neighbour_pairs(s, r_cut);
            let (q4, q6) = mean_steinhardt(s, &pairs);
            let l = layering(s, d);
            let layers = Layering {
                count: dominant,
                spacing: ly / dominant as f64,
                ..l
            };
            (q4, q6, hexatic(s, &assign(s, &layers), &pairs))
        })
        .collect();
    let m = bond.len() as f64;
    let mean = |f: fn(&(f64, f64, f64)) -> f64| bond.iter().map(f).sum::<f64>() / m;
    (mean(|b| b.0), mean(|b| b.1), mean(|b| b.2))
}

/// The shear-band verdict of the window's velocity profile: Lucy kernel
/// of width d/2 (cutoff one diameter), bins of half a diameter.
fn velocity_banding(window: &[&Snapshot], d: f64) -> Result<crate::flow::Banding, StructureError> {
    let last = window[window.len() - 1];
    let ly = last.sim_box.ly;
    let spec = ProfileSpec {
        kernel: Kernel::new(KernelKind::Lucy, 0.5 * d),
        points: ((ly / (0.5 * d)).round() as usize).max(4),
        fluctuation: Fluctuation::Local,
    };
    let per: Vec<_> = window
        .par_iter()
        .map(|s| snapshot_profile(&spec, s, None, 1.0))
        .collect::<Result<_, _>>()?;
    let profile = average(&per)?;
    // each snapshot's share of the density-weighted mean, for the noise floor
    let samples: Vec<Vec<f64>> = per
        .iter()
        .map(|p| {
            (0..p.shear_rate.len())
                .map(|k| {
                    let rho = profile.density[k];
                    if rho > 0.0 {
                        p.density[k] * p.shear_rate[k] / rho
                    } else {
                        0.0
                    }
                })
                .collect()
        })
        .collect();
    Ok(banding(
        &profile.shear_rate,
        &samples,
        last.sim_box.shear_rate,
    ))
}

fn mode(values: impl Iterator<Item = usize>) -> usize {
    let mut counts = std::collections::BTreeMap::new();
    for v in values {
        *counts.entry(v).or_insert(0usize) += 1;
    }
    counts
        .into_iter()
        .max_by_key(|&(v, c)| (c, std::cmp::Reverse(v)))
        .map_or(1, |(v, _)| v)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Without cg metadata the diameter comes from the data, never from an
    /// assumed value; with it, from the run's parameters.
    #[test]
    fn the_mean_diameter_is_the_runs() {
        let snap = Snapshot::new(
            cg_model::LeesEdwardsBox::cubic(10.0),
            vec![1.0, 1.2, 1.4],
            vec![glam::DVec3::ZERO; 3],
            vec![glam::DVec3::ZERO; 3],
        );
        let mut table = Table {
            path: "t.parquet".into(),
            batches: Vec::new(),
            metadata: Default::default(),
        };
        assert!((mean_diameter(&table, std::slice::from_ref(&snap)) - 2.4).abs() < 1e-12);
        let mut p = cg_model::Params::default();
        p.system.mean_diameter = 3.0;
        table.metadata.insert("cg.config".into(), p.to_json());
        assert_eq!(mean_diameter(&table, &[snap]), 3.0);
    }
}
