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
use rayon::prelude::*;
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
    crossings_of(snaps, layers, &|_| true)
}

/// [`crossings_per_strain`] of the particles whose id `pick` accepts.
fn crossings_of(
    snaps: &[&Snapshot],
    layers: &[Layering],
    pick: &dyn Fn(u32) -> bool,
) -> Option<f64> {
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
        let mut picked = 0.0;
        for (k, &id) in a.id.iter().enumerate() {
            if !pick(id) {
                continue;
            }
            picked += 1.0;
            if let Some(&kb) = slot_b.get(id as usize).filter(|&&s| s != usize::MAX) {
                let moved = (ib[kb] as i64 - ia[k] as i64 - drift).rem_euclid(n);
                if moved != 0 {
                    changes += 1.0;
                }
            }
        }
        particle_strain += picked * dstrain;
    }
    (particle_strain > 0.0).then(|| changes / particle_strain)
}

/// What the layers of a layered window carry and how they move: the
/// per-layer measures (docs/structure.md, "Per-layer measures").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LayerMeasures {
    /// The layers from the bottom of the box up, averaged over the window.
    pub layers: Vec<LayerStats>,
    /// Between each layer and the next one up (the periodic gap across
    /// `y = 0` left out): the difference of their mean `v_x` over the
    /// distance of their centres, over the imposed shear rate: the shear
    /// rate at the layers' scale, 1 in every gap for a uniform shear, far
    /// above 1 in a few for a band.
    pub slip: Vec<f64>,
    /// The mean of [`Self::slip`]: close to 1 whatever the flow (over a
    /// period the velocity rises by the rate times `L_y`); the gaps say
    /// more.
    pub slip_mean: f64,
    /// The shear rate inside the layers, over the imposed: the slope of
    /// `v_x` against a particle's offset from its layer's centre, pooled
    /// over layers and snapshots (mass-weighted).
    pub in_layer_rate: f64,
    /// Layer changes per particle per unit strain of the smaller half of
    /// the particles (by radius) and of the larger half: which carry the
    /// migration. Null where no two snapshots share the layer count.
    pub crossings_small: Option<f64>,
    /// See [`Self::crossings_small`].
    pub crossings_large: Option<f64>,
    /// Size segregation between layers: the spread (standard deviation)
    /// of the layers' mean diameters over the spread random membership
    /// gives (the particles' diameter spread over the root of a layer's
    /// particle count). About 1 for layers of mixed sizes; well above 1
    /// where sizes sort into layers. Null for particles of one size.
    pub segregation: Option<f64>,
}

/// One layer of a layered window.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LayerStats {
    /// Height of its centre, length units (the window's mean).
    pub y: f64,
    /// Particles in it, the window's mean.
    pub particles: f64,
    /// Their mean diameter, length units.
    pub diameter: f64,
    /// Their mass-weighted mean `v_x`, velocity units, in the run's frame
    /// (the box's centre at rest: `-shear_rate L_y / 2` at the bottom).
    pub vx: f64,
    /// Their granular temperature about the layer's own flow (its mean
    /// velocity and in-layer shear), `sum m |c|^2 / (3 sum m)` with mass
    /// proportional to `r^3`, velocity^2.
    pub temperature: f64,
}

/// Each particle of `snap` in layering `l`: its layer (from the bottom),
/// its offset from that layer's centre, and its `v_x` seen from the layer
/// (a particle above the top layer's half belongs to the bottom layer
/// through the periodic boundary, as its image below with that image's
/// velocity).
fn members(snap: &Snapshot, l: &Layering) -> Vec<(usize, f64, f64)> {
    let n = l.count;
    snap.pos
        .iter()
        .zip(&snap.vel)
        .map(|(p, v)| {
            let k = ((p.y - l.phase) / l.spacing).round().max(0.0) as usize;
            let (k, y, vx) = if k >= n {
                (
                    k % n,
                    p.y - snap.sim_box.ly,
                    v.x + snap.sim_box.image_velocity(-1),
                )
            } else {
                (k, p.y, v.x)
            };
            (k, y - (l.phase + k as f64 * l.spacing), vx)
        })
        .collect()
}

/// The per-layer measures of a window of snapshots and their layerings,
/// over those at the first snapshot's layer count; `None` for an empty
/// window or one with fewer than two layers. The imposed rate is the first
/// snapshot's box's (a window at one rate; under the shear-stress control,
/// the rate where the window starts).
pub fn per_layer(snaps: &[&Snapshot], layers: &[Layering]) -> Option<LayerMeasures> {
    let n = layers.first()?.count;
    let kept: Vec<usize> = (0..snaps.len()).filter(|&w| layers[w].count == n).collect();
    let rate = snaps.first()?.sim_box.shear_rate;
    if n < 2 || kept.is_empty() || rate == 0.0 {
        return None;
    }
    // first pass: each layer's mass, momentum, centre, size; the pooled
    // in-layer slope of v_x against the offset
    let mut mass = vec![0.0; n];
    let mut momentum = vec![0.0; n];
    let mut count = vec![0.0; n];
    let mut diameter = vec![0.0; n];
    let mut centre = vec![0.0; n];
    let all: Vec<Vec<(usize, f64, f64)>> = kept
        .iter()
        .map(|&w| members(snaps[w], &layers[w]))
        .collect();
    for (m, &w) in all.iter().zip(&kept) {
        for k in 0..n {
            centre[k] += layers[w].phase + k as f64 * layers[w].spacing;
        }
        for (&(k, _, vx), &r) in m.iter().zip(&snaps[w].radius) {
            let weight = r * r * r;
            mass[k] += weight;
            momentum[k] += weight * vx;
            count[k] += 1.0;
            diameter[k] += 2.0 * r;
        }
    }
    let vx: Vec<f64> = (0..n)
        .map(|k| momentum[k] / mass[k].max(f64::MIN_POSITIVE))
        .collect();
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (m, &w) in all.iter().zip(&kept) {
        for (&(k, off, v), &r) in m.iter().zip(&snaps[w].radius) {
            let weight = r * r * r;
            sxy += weight * off * (v - vx[k]);
            sxx += weight * off * off;
        }
    }
    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    // second pass: temperatures about each layer's own flow
    let mut heat = vec![0.0; n];
    for (m, &w) in all.iter().zip(&kept) {
        let s = snaps[w];
        for ((&(k, off, v), &r), vel) in m.iter().zip(&s.radius).zip(&s.vel) {
            let weight = r * r * r;
            let cx = v - vx[k] - slope * off;
            heat[k] += weight * (cx * cx + vel.y * vel.y + vel.z * vel.z);
        }
    }
    // the y and z mean velocities are zero in a steady simple shear (the
    // box's momentum is held at zero), so they are not subtracted
    let frames = kept.len() as f64;
    let stats: Vec<LayerStats> = (0..n)
        .map(|k| LayerStats {
            y: centre[k] / frames,
            particles: count[k] / frames,
            diameter: diameter[k] / count[k].max(1.0),
            vx: vx[k],
            temperature: heat[k] / (3.0 * mass[k].max(f64::MIN_POSITIVE)),
        })
        .collect();
    let slip: Vec<f64> = stats
        .windows(2)
        .map(|p| (p[1].vx - p[0].vx) / (p[1].y - p[0].y) / rate)
        .collect();
    let radii = &snaps[kept[0]].radius;
    let mut sorted = radii.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2];
    let id_max = snaps[kept[0]].id.iter().copied().max().unwrap_or(0) as usize;
    let mut small = vec![false; id_max + 1];
    for (&id, &r) in snaps[kept[0]].id.iter().zip(radii) {
        small[id as usize] = r < median;
    }
    let window: Vec<&Snapshot> = kept.iter().map(|&w| snaps[w]).collect();
    let at: Vec<Layering> = kept.iter().map(|&w| layers[w]).collect();
    let is_small = |id: u32| small.get(id as usize).copied().unwrap_or(false);
    let d_mean = sorted.iter().sum::<f64>() * 2.0 / sorted.len() as f64;
    let d_spread = (sorted
        .iter()
        .map(|r| (2.0 * r - d_mean).powi(2))
        .sum::<f64>()
        / sorted.len() as f64)
        .sqrt();
    let layer_mean = stats.iter().map(|l| l.diameter).sum::<f64>() / n as f64;
    let layer_spread = (stats
        .iter()
        .map(|l| (l.diameter - layer_mean).powi(2))
        .sum::<f64>()
        / n as f64)
        .sqrt();
    let per_layer_count = stats.iter().map(|l| l.particles).sum::<f64>() / n as f64;
    Some(LayerMeasures {
        slip_mean: slip.iter().sum::<f64>() / slip.len() as f64,
        slip,
        in_layer_rate: slope / rate,
        crossings_small: crossings_of(&window, &at, &|id| is_small(id)),
        crossings_large: crossings_of(&window, &at, &|id| !is_small(id)),
        segregation: (d_spread > 0.0)
            .then(|| layer_spread / (d_spread / per_layer_count.max(1.0).sqrt())),
        layers: stats,
    })
}

/// Shortest and longest plane spacing, in mean diameters, that
/// [`plane_amplitudes`] searches: from well inside the first shell of
/// neighbours (0.9 to 0.94 diameters for the layers seen) to where planes
/// could no longer hold spheres between them.
pub const PLANE_SPACINGS: (f64, f64) = (0.6, 1.5);

/// A density wave along a direction the shear leaves intact: planes whose
/// normal lies in the gradient-vorticity (y-z) plane. Shear along x moves
/// particles within such planes, so planes normal to z (stacked along the
/// vorticity) or tilted between y and z survive it as layers along y do;
/// planes with a normal along x do not.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Planes {
    /// Planes crossed along y over the box height: the wave vector is
    /// `2 pi (0, count_y / L_y, count_z / L_z)`.
    pub count_y: i64,
    /// Planes crossed along z over the box depth (>= 0).
    pub count_z: i64,
    /// Angle of the planes' normal from y toward z, degrees, in (-90, 90]:
    /// 0 for layers along y, 90 for planes stacked along the vorticity z;
    /// the sign tells the two mirror tilts apart (the normal taken with
    /// its y component positive: toward +z positive).
    pub tilt_degrees: f64,
    /// Plane spacing `2 pi / |k|`, length units.
    pub spacing: f64,
    /// That spacing over the mean diameter.
    pub spacing_diameters: f64,
    /// The Fourier amplitude `|(1/N) sum exp(i k . r)|` at that wave
    /// vector, averaged over the window: 1 for perfect planes.
    pub order: f64,
    /// The median of the same window-averaged amplitude over every wave
    /// vector searched: what the packing's liquid-like order gives with no
    /// planes (about `sqrt(pi S(k) / 4N)`, `S(k)` near its first peak).
    pub random_level: f64,
    /// Where these planes set in, strain units: the onset rule of the
    /// layers along y ([`onset`]) applied to their amplitude in every
    /// snapshot of the run. None where their window order is at or below
    /// the layering threshold, or before it was measured.
    #[serde(default)]
    pub onset_strain: Option<f64>,
}

/// The onset of layering in a run that ends layered: the first snapshot of
/// its last stretch of orders above `threshold`, from `(strain, order)` in
/// strain order; none if the last snapshot is at or below it.
pub fn onset(orders: impl DoubleEndedIterator<Item = (f64, f64)>, threshold: f64) -> Option<f64> {
    let mut onset = None;
    for (strain, order) in orders.rev() {
        if order > threshold {
            onset = Some(strain);
        } else {
            break;
        }
    }
    onset
}

impl Planes {
    /// These planes with their onset read from every snapshot of the run
    /// (`snaps`, in strain order), when their window order is above the
    /// layering `threshold` (`report::LAYER_THRESHOLD`).
    pub fn with_onset(self, snaps: &[Snapshot], threshold: f64) -> Self {
        if self.order <= threshold {
            return self;
        }
        let k = [(self.count_y, self.count_z)];
        let orders: Vec<(f64, f64)> = snaps
            .par_iter()
            .map(|s| (s.strain, plane_amplitudes(s, &k)[0]))
            .collect();
        Self {
            onset_strain: onset(orders.into_iter(), threshold),
            ..self
        }
    }
}

/// Every wave vector `2 pi (0, ny / L_y, nz / L_z)` of the half plane (`nz
/// > 0`, or `nz = 0` and `ny > 0`) whose plane spacing lies within
/// [`PLANE_SPACINGS`] of `mean_diameter`, as `(ny, nz)`.
pub fn plane_vectors(ly: f64, lz: f64, mean_diameter: f64) -> Vec<(i64, i64)> {
    let (lo, hi) = (
        PLANE_SPACINGS.0 * mean_diameter,
        PLANE_SPACINGS.1 * mean_diameter,
    );
    let (ny_max, nz_max) = ((ly / lo).floor() as i64, (lz / lo).floor() as i64);
    let mut v = Vec::new();
    for nz in 0..=nz_max {
        for ny in -ny_max..=ny_max {
            if nz == 0 && ny <= 0 {
                continue;
            }
            let k = ((ny as f64 / ly).powi(2) + (nz as f64 / lz).powi(2)).sqrt();
            let spacing = 1.0 / k;
            if spacing >= lo && spacing <= hi {
                v.push((ny, nz));
            }
        }
    }
    v
}

/// The amplitude `|(1/N) sum_j exp(i k . r_j)|` of `snap` at each of
/// `vectors` (as [`plane_vectors`] gives them, for this snapshot's box).
/// Each particle's `exp(i k . r)` is a power of `exp(2 pi i y / L_y)`
/// times one of `exp(2 pi i z / L_z)`, so a wave vector costs one complex
/// product a particle.
pub fn plane_amplitudes(snap: &Snapshot, vectors: &[(i64, i64)]) -> Vec<f64> {
    let b = snap.sim_box;
    let ny_max = vectors
        .iter()
        .map(|v| v.0.unsigned_abs())
        .max()
        .unwrap_or(0) as usize;
    let nz_max = vectors
        .iter()
        .map(|v| v.1.unsigned_abs())
        .max()
        .unwrap_or(0) as usize;
    let powers = |theta: f64, n: usize, out: &mut Vec<(f64, f64)>| {
        out.clear();
        // each power from its own sin_cos: no error carried from one to the next
        out.extend((0..=n).map(|k| {
            let (s, c) = (theta * k as f64).sin_cos();
            (c, s)
        }));
    };
    let (mut py, mut pz) = (Vec::new(), Vec::new());
    let mut sum = vec![(0.0, 0.0); vectors.len()];
    for p in &snap.pos {
        powers(TAU * p.y / b.ly, ny_max, &mut py);
        powers(TAU * p.z / b.lz, nz_max, &mut pz);
        for (acc, &(ny, nz)) in sum.iter_mut().zip(vectors) {
            let (yc, ys) = py[ny.unsigned_abs() as usize];
            let ys = if ny < 0 { -ys } else { ys };
            let (zc, zs) = pz[nz as usize];
            acc.0 += yc * zc - ys * zs;
            acc.1 += yc * zs + ys * zc;
        }
    }
    let m = snap.pos.len().max(1) as f64;
    sum.iter()
        .map(|&(re, im)| (re * re + im * im).sqrt() / m)
        .collect()
}

/// The strongest planes of a window of snapshots: the wave vector of the
/// largest window-averaged amplitude among the [`plane_vectors`] of the
/// first snapshot's box (counts across the box, so a box whose height a
/// servo moves keeps its planes). `None` for an empty window or a box too
/// small to hold a plane spacing.
pub fn planes(snaps: &[&Snapshot], mean_diameter: f64) -> Option<Planes> {
    let b = snaps.first()?.sim_box;
    let vectors = plane_vectors(b.ly, b.lz, mean_diameter);
    if vectors.is_empty() {
        return None;
    }
    let mut mean = vec![0.0; vectors.len()];
    for s in snaps {
        for (m, a) in mean.iter_mut().zip(plane_amplitudes(s, &vectors)) {
            *m += a / snaps.len() as f64;
        }
    }
    let best = (0..vectors.len()).max_by(|&a, &b| mean[a].total_cmp(&mean[b]))?;
    let (ny, nz) = vectors[best];
    let (ky, kz) = (ny as f64 / b.ly, nz as f64 / b.lz);
    let spacing = 1.0 / (ky * ky + kz * kz).sqrt();
    let mut sorted = mean.clone();
    sorted.sort_by(f64::total_cmp);
    Some(Planes {
        count_y: ny,
        count_z: nz,
        tilt_degrees: if ny == 0 {
            90.0
        } else {
            (ky.signum() * kz).atan2(ky.abs()).to_degrees()
        },
        spacing,
        spacing_diameters: spacing / mean_diameter,
        order: mean[best],
        random_level: sorted[sorted.len() / 2],
        onset_strain: None,
    })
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

    /// Planes built along y, along z and tilted at 45 degrees between them
    /// (spacing 1.9, a box 30.4 deep holding 16 of them along each axis)
    /// come back with their counts, tilt, spacing and an order of 1; random
    /// positions give a low order at a random level near `sqrt(pi / 4N)`.
    #[test]
    fn planes_are_found_along_any_direction_the_shear_keeps() {
        let (side, n) = (30.4, 4000);
        let mut rng = Rng::new(7);
        // (ny, nz): the planes' wave vector in counts across the box
        for (ny, nz, tilt) in [
            (16i64, 0i64, 0.0),
            (0, 16, 90.0),
            (-11, 11, -45.0),
            (11, 11, 45.0),
        ] {
            let (ky, kz) = (ny as f64 / side, nz as f64 / side);
            let k2 = ky * ky + kz * kz;
            let pos = (0..n)
                .map(|j| {
                    // a random point moved along the normal onto plane j % 7
                    let p = rng.point(DVec3::ZERO, DVec3::splat(side));
                    let phase = p.y * ky + p.z * kz;
                    let shift = ((j % 7) as f64 - phase) / k2;
                    let q = DVec3::new(p.x, p.y + shift * ky, p.z + shift * kz);
                    DVec3::new(q.x, q.y.rem_euclid(side), q.z.rem_euclid(side))
                })
                .collect();
            let s = snapshot(pos, side);
            let p = planes(&[&s], 2.0).unwrap();
            assert_eq!((p.count_y.abs(), p.count_z), (ny.abs(), nz), "{p:?}");
            assert_eq!(p.count_y.signum(), ny.signum(), "{p:?}");
            assert!((p.tilt_degrees - tilt).abs() < 1e-9, "{p:?}");
            assert!((p.spacing - 1.0 / k2.sqrt()).abs() < 1e-12, "{p:?}");
            assert!((p.order - 1.0).abs() < 1e-9, "{p:?}");
        }
        let pos = (0..n)
            .map(|_| rng.point(DVec3::ZERO, DVec3::splat(side)))
            .collect();
        let p = planes(&[&snapshot(pos, side)], 2.0).unwrap();
        // the median of Rayleigh variables of scale 1/sqrt(2N) is
        // sqrt(ln 4 / 2N) = 0.0132 here, the largest of ~1000 of them
        // about 3.7 / sqrt(2N) = 0.041; 0.1 is far below any layered state
        let median = (4f64.ln() / (2.0 * n as f64)).sqrt();
        assert!((p.random_level / median - 1.0).abs() < 0.15, "{p:?}");
        assert!(p.order < 0.1, "{p:?}");
    }

    /// Tilted planes that appear part-way through a run set in at the
    /// first snapshot of the last stretch that holds them, as the y layers'
    /// onset does; a run that ends without them, or whose window order is
    /// below the threshold, has none.
    #[test]
    fn tilted_planes_set_in_where_they_appear() {
        let (side, n) = (30.4, 4000);
        let mut rng = Rng::new(11);
        let (ky, kz) = (11.0 / side, 11.0 / side);
        let k2 = ky * ky + kz * kz;
        let mut planar = |strain: f64, on: bool| {
            let pos = (0..n)
                .map(|j| {
                    let p = rng.point(DVec3::ZERO, DVec3::splat(side));
                    if !on {
                        return p;
                    }
                    let shift = ((j % 7) as f64 - (p.y * ky + p.z * kz)) / k2;
                    let q = DVec3::new(p.x, p.y + shift * ky, p.z + shift * kz);
                    DVec3::new(q.x, q.y.rem_euclid(side), q.z.rem_euclid(side))
                })
                .collect();
            let mut s = snapshot(pos, side);
            s.strain = strain;
            s
        };
        let onset_of = |snaps: &[Snapshot]| {
            let window: Vec<&Snapshot> = snaps.iter().collect();
            let p = planes(&window, 2.0).unwrap();
            (p.order, p.with_onset(snaps, 0.2).onset_strain)
        };
        // random at strains 0 to 2, planes from 3 to 5 (one random blip at 1.5)
        let run: Vec<Snapshot> = [(0.0, false), (1.0, true), (1.5, false), (2.0, false)]
            .into_iter()
            .chain((3..6).map(|k| (f64::from(k), true)))
            .map(|(strain, on)| planar(strain, on))
            .collect();
        let (order, onset) = onset_of(&run);
        assert!(order > 0.2, "{order}");
        assert_eq!(onset, Some(3.0));
        // planes that are gone at the end: no onset, whatever the order
        let mut gone = run.clone();
        gone.push(planar(6.0, false));
        assert_eq!(onset_of(&gone).1, None);
        // random throughout: below the threshold, no onset
        let random: Vec<Snapshot> = (0..3).map(|k| planar(f64::from(k), false)).collect();
        let (order, onset) = onset_of(&random);
        assert!(order < 0.1 && onset.is_none(), "{order} {onset:?}");
    }

    /// The wave vectors searched hold each direction once (the half plane)
    /// and only spacings in the band; y layers are among them.
    #[test]
    fn plane_vectors_cover_the_half_plane_once() {
        for (ly, lz) in [(20.0, 20.0), (31.8, 30.0), (5.0, 40.0)] {
            let v = plane_vectors(ly, lz, 2.0);
            for &(ny, nz) in &v {
                assert!(nz > 0 || ny > 0);
                assert!(!v.contains(&(-ny, -nz)) || (ny, nz) == (0, 0));
                let spacing = 1.0 / ((ny as f64 / ly).powi(2) + (nz as f64 / lz).powi(2)).sqrt();
                assert!((1.2..=3.0).contains(&spacing), "{spacing}");
            }
            let ny = (ly / 1.9).round() as i64;
            assert!(v.contains(&(ny, 0)), "{ly} {lz}");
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

    /// Layers built with known measures: each layer's v_x 1.5 times the
    /// imposed profile at its centre, 0.8 of the rate inside it, a known
    /// velocity spread, big and small particles in alternate layers, and a
    /// lowest layer that straddles y = 0 (its upper half stored above the
    /// top, with its image's velocity). Every measure comes back exactly;
    /// ten small particles hopping a layer count as small crossings only.
    #[test]
    fn per_layer_measures_recover_a_built_stack() {
        let (side, n_layers, rate) = (20.0, 10usize, 0.01);
        let spacing = side / n_layers as f64;
        let phase = 0.1;
        let (a, dy) = (3e-3, 0.2);
        let mut box_ = LeesEdwardsBox::cubic(side);
        box_.shear_rate = rate;
        let (mut pos, mut vel, mut radius) = (Vec::new(), Vec::new(), Vec::new());
        for k in 0..400 {
            let layer = k % n_layers;
            let centre = phase + layer as f64 * spacing;
            // offsets -dy, +dy in equal numbers; vy +-a likewise
            let off = if (k / n_layers) % 2 == 0 { -dy } else { dy };
            let vy = if (k / (2 * n_layers)) % 2 == 0 { a } else { -a };
            let mut y = centre + off;
            let mut vx = 1.5 * rate * (centre - side / 2.0) + 0.8 * rate * off;
            if y < 0.0 {
                // stored as the particle above the top, with the velocity
                // of that image
                y += side;
                vx += rate * side;
            }
            pos.push(DVec3::new((k / n_layers) as f64 * 0.5, y, 1.0));
            vel.push(DVec3::new(vx, vy, 0.0));
            radius.push(if layer % 2 == 0 { 0.6 } else { 0.4 });
        }
        let mut s0 = Snapshot::new(box_, radius, pos, vel);
        s0.sim_box = box_;
        let l0 = layering_at(&s0, n_layers);
        assert!((l0.phase - phase).abs() < 1e-9, "{l0:?}");
        let m = per_layer(&[&s0], &[l0]).unwrap();
        assert_eq!(m.layers.len(), n_layers);
        for gap in &m.slip {
            assert!((gap - 1.5).abs() < 1e-9, "{:?}", m.slip);
        }
        assert!((m.in_layer_rate - 0.8).abs() < 1e-9, "{}", m.in_layer_rate);
        for (k, l) in m.layers.iter().enumerate() {
            assert!((l.y - (phase + k as f64 * spacing)).abs() < 1e-9);
            assert_eq!(l.particles, 40.0);
            assert!((l.temperature - a * a / 3.0).abs() < 1e-15, "{l:?}");
            assert!((l.diameter - if k % 2 == 0 { 1.2 } else { 0.8 }).abs() < 1e-12);
        }
        // sizes sorted into layers: the layers' spread is the particles',
        // root(40) times what random membership would give
        let seg = m.segregation.unwrap();
        assert!((seg - 40f64.sqrt()).abs() < 1e-9, "{seg}");
        // ten small particles (odd layers) hop one layer up
        let mut s1 = s0.clone();
        s1.strain = 0.5;
        let mut hopped = 0;
        for k in (0..400).filter(|k| (k % n_layers) % 2 == 1).take(10) {
            s1.pos[k].y += spacing;
            hopped += 1;
        }
        let l1 = layering_at(&s1, n_layers);
        let m = per_layer(&[&s0, &s1], &[l0, l1]).unwrap();
        assert_eq!(m.crossings_small, Some(f64::from(hopped) / (200.0 * 0.5)));
        assert_eq!(m.crossings_large, Some(0.0));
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
