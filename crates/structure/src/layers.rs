//! Layering along y: the Fourier order parameter, the layer count, layer
//! assignment, and how often particles change layer.
//!
//! For an integer `n`, `A_n = |(1/N) sum_j exp(2 pi i n y_j / L_y)|`. Random
//! positions give `A_n ~ sqrt(pi / 4N)` (the mean modulus of a 2D random
//! walk of N unit steps, divided by N); `n` perfect layers give 1 at `A_n`.
//! The layer count is the `n` of the largest `A_n` for `n` up to the number
//! of layers a half-diameter stacking allows (the smallest such `n` when its
//! harmonics `2n, 3n, ...` come within 5 %), and the layer order is that
//! amplitude. Layer centres follow from the phase of the same sum.

use std::f64::consts::TAU;

use cg_format::read::Snapshot;
use serde::{Deserialize, Serialize};

/// The layering of one snapshot.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Layering {
    /// Strain of the snapshot.
    pub strain: f64,
    /// The `n` of the largest Fourier amplitude.
    pub count: usize,
    /// That amplitude, in [0, 1].
    pub order: f64,
    /// Position of the first layer centre, in `[0, L_y / n)`.
    pub phase: f64,
    /// Layer spacing `L_y / n`, length units.
    pub spacing: f64,
}

/// The complex amplitude `(1/N) sum exp(2 pi i n y / L)`, as (re, im).
pub fn amplitude(y: &[f64], ly: f64, n: usize) -> (f64, f64) {
    let k = TAU * n as f64 / ly;
    let (mut re, mut im) = (0.0, 0.0);
    for &v in y {
        let (s, c) = (k * v).sin_cos();
        re += c;
        im += s;
    }
    let m = y.len().max(1) as f64;
    (re / m, im / m)
}

/// The largest layer count considered: layers no closer than half a mean
/// diameter (denser stacking than that cannot hold spheres).
pub fn max_layers(ly: f64, mean_diameter: f64) -> usize {
    ((2.0 * ly / mean_diameter).floor() as usize).max(1)
}

/// Measure the layering of a snapshot.
pub fn layering(snap: &Snapshot, mean_diameter: f64) -> Layering {
    let ly = snap.sim_box.ly;
    let y: Vec<f64> = snap.pos.iter().map(|p| p.y).collect();
    let amps: Vec<(usize, f64, f64, f64)> = (1..=max_layers(ly, mean_diameter))
        .map(|n| {
            let (re, im) = amplitude(&y, ly, n);
            (n, (re * re + im * im).sqrt(), re, im)
        })
        .collect();
    // n layers also light up the harmonics 2n, 3n, ... (equally, for
    // perfect layers): take the smallest n within 5 % of the largest
    let top = amps.iter().map(|a| a.1).fold(0.0, f64::max);
    let &(n, ..) = amps
        .iter()
        .find(|a| a.1 >= 0.95 * top)
        .expect("at least one layer count");
    layering_at(snap, n)
}

/// The layering of a snapshot at a given layer count `n`: its amplitude
/// and where the centres of `n` layers would sit.
pub fn layering_at(snap: &Snapshot, n: usize) -> Layering {
    let ly = snap.sim_box.ly;
    let y: Vec<f64> = snap.pos.iter().map(|p| p.y).collect();
    let (re, im) = amplitude(&y, ly, n);
    let spacing = ly / n as f64;
    // exp(i k y) peaks where k y = arg: the first centre
    let phase = (im.atan2(re) / TAU * spacing).rem_euclid(spacing);
    Layering {
        strain: snap.strain,
        count: n,
        order: (re * re + im * im).sqrt(),
        phase,
        spacing,
    }
}

/// Slabs along y over which the local layer order is measured.
pub const SLABS: usize = 4;

/// The layer order within each of [`SLABS`] equal slabs of the height, at
/// layer count `n`: the Fourier amplitude over the particles of the slab
/// alone. A stack layered only in part of the height shows high values in
/// some slabs and random-packing values (about `1/sqrt(N/SLABS)`) in others.
pub fn slab_orders(snap: &Snapshot, n: usize) -> [f64; SLABS] {
    let ly = snap.sim_box.ly;
    let mut ys: [Vec<f64>; SLABS] = Default::default();
    for p in &snap.pos {
        let k = ((p.y / ly * SLABS as f64) as usize).min(SLABS - 1);
        ys[k].push(p.y);
    }
    std::array::from_fn(|k| {
        let (re, im) = amplitude(&ys[k], ly, n);
        (re * re + im * im).sqrt()
    })
}

/// The layer (0..n) each particle sits in, by nearest layer centre with
/// periodic distance, in snapshot row order.
pub fn assign(snap: &Snapshot, l: &Layering) -> Vec<usize> {
    snap.pos
        .iter()
        .map(|p| {
            let k = ((p.y - l.phase) / l.spacing).round();
            (k as i64).rem_euclid(l.count as i64) as usize
        })
        .collect()
}

/// Layer changes per particle per unit strain between consecutive snapshots
/// that share the same layer count, tracking particles by id. Layers are
/// matched between snapshots by the shift of their centres (mod one
/// spacing), so a slow drift of the whole stack is not counted. Changes
/// between two snapshots count once however many happened: the cadence of
/// snapshots bounds what can be seen. `None` if no pair of snapshots shares
/// a layer count.
pub fn crossings_per_strain(snaps: &[&Snapshot], layers: &[Layering]) -> Option<f64> {
    let (mut changes, mut particle_strain) = (0.0, 0.0);
    for w in 0..snaps.len().saturating_sub(1) {
        let (a, b) = (snaps[w], snaps[w + 1]);
        let (la, lb) = (&layers[w], &layers[w + 1]);
        let dstrain = b.strain - a.strain;
        if la.count != lb.count || dstrain <= 0.0 {
            continue;
        }
        // how many whole layers the stack's centres moved between the two
        let drift = ((lb.phase - la.phase) / la.spacing).round() as i64;
        let ia = assign(a, la);
        let ib = assign(b, lb);
        let mut slot_b = vec![usize::MAX; b.id.iter().copied().max().map_or(0, |m| m as usize + 1)];
        for (k, &id) in b.id.iter().enumerate() {
            slot_b[id as usize] = k;
        }
        let n = la.count as i64;
        for (k, &id) in a.id.iter().enumerate() {
            if let Some(&kb) = slot_b.get(id as usize).filter(|&&s| s != usize::MAX) {
                let moved = (ib[kb] as i64 - ia[k] as i64 - drift).rem_euclid(n);
                if moved != 0 {
                    changes += 1.0;
                }
            }
        }
        particle_strain += a.id.len() as f64 * dstrain;
    }
    (particle_strain > 0.0).then(|| changes / particle_strain)
}

/// Histogram of y positions (number density per unit volume) in `bins`
/// bins: the sub-diameter density profile in which layers show directly.
pub fn density_profile(snap: &Snapshot, bins: usize) -> Vec<f64> {
    let b = snap.sim_box;
    let dy = b.ly / bins as f64;
    let mut h = vec![0.0; bins];
    for p in &snap.pos {
        let k = ((p.y / dy) as usize).min(bins - 1);
        h[k] += 1.0;
    }
    let vol = dy * b.lx * b.lz;
    h.iter().map(|c| c / vol).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use cg_model::LeesEdwardsBox;
    use cg_model::rng::Rng;
    use glam::DVec3;

    fn snapshot(pos: Vec<DVec3>, side: f64) -> Snapshot {
        let n = pos.len();
        Snapshot::new(
            LeesEdwardsBox::cubic(side),
            vec![1.0; n],
            pos,
            vec![DVec3::ZERO; n],
        )
    }

    #[test]
    fn perfect_layers_are_found_with_their_count_and_phase() {
        let side = 30.0;
        let mut rng = Rng::new(1);
        for n_layers in [1usize, 2, 3, 12, 15] {
            let spacing = side / n_layers as f64;
            let phase = 0.37 * spacing;
            let pos = (0..3000)
                .map(|k| {
                    DVec3::new(
                        rng.range(0.0, side),
                        phase + (k % n_layers) as f64 * spacing,
                        rng.range(0.0, side),
                    )
                })
                .collect();
            let l = layering(&snapshot(pos, side), 2.0);
            assert_eq!(l.count, n_layers);
            assert!((l.order - 1.0).abs() < 1e-9, "{l:?}");
            assert!((l.phase - phase).abs() < 1e-9, "{l:?}");
        }
    }

    #[test]
    fn random_positions_give_about_one_over_root_n() {
        let side = 30.0;
        for seed in 0..5 {
            let mut rng = Rng::new(seed);
            let n = 4096;
            let pos = (0..n)
                .map(|_| rng.point(DVec3::ZERO, DVec3::splat(side)))
                .collect();
            let l = layering(&snapshot(pos, side), 2.0);
            // the largest of ~30 Rayleigh variables of scale 1/sqrt(2N): a
            // few times 1/sqrt(N), far below any layered state
            assert!(l.order < 4.0 / (n as f64).sqrt(), "seed {seed}: {l:?}");
        }
    }

    #[test]
    fn crossings_count_particles_that_change_layer() {
        let side = 20.0;
        let n_layers = 10;
        let spacing = side / n_layers as f64;
        let pos: Vec<DVec3> = (0..1000)
            .map(|k| {
                DVec3::new(
                    (k / 10) as f64 * 0.2,
                    (k % n_layers) as f64 * spacing + 0.5,
                    3.0,
                )
            })
            .collect();
        let a = snapshot(pos.clone(), side);
        let mut b = snapshot(pos, side);
        b.strain = 0.5;
        // 50 particles hop one layer up; the one crossing the top stays in
        // its (periodic) layer
        for k in 0..50 {
            b.pos[k * 3].y = (b.pos[k * 3].y + spacing) % side;
        }
        b.pos[999].y = (b.pos[999].y + 0.2 * spacing) % side;
        let la = layering(&a, 2.0);
        let lb = layering(&b, 2.0);
        let rate = crossings_per_strain(&[&a, &b], &[la, lb]).unwrap();
        assert!((rate - 50.0 / (1000.0 * 0.5)).abs() < 1e-12, "{rate}");
    }
}
