//! Bond order: Steinhardt `q4`, `q6` (global, per particle) and the hexatic
//! `psi6` within layers, plus the radial distribution function.
//!
//! **Neighbours** are all particles within a fixed distance `r_cut` of each
//! other in the Lees-Edwards minimum image; the default `r_cut = 1.4 d_p`
//! (2.8 length units) is the first minimum of `g(r)` of these packings, and
//! a ball of fixed radius is also what freud's `Steinhardt` uses with
//! `neighbors={"r_max": r_cut}`, which is how the tests compare with it.
//!
//! `q_l(i) = sqrt(4 pi / (2l+1) sum_m |q_lm(i)|^2)` with `q_lm(i)` the mean of
//! `Y_lm` over i's bonds. By the addition theorem this equals
//! `sqrt(sum_{j,k} P_l(cos theta_jk)) / N_b`, a double sum over pairs of
//! i's bonds of the Legendre polynomial of the angle between them: no
//! spherical harmonics needed, and exactly rotation invariant.

use cg_format::read::Snapshot;
use cg_model::cells::pairs_within;
use glam::DVec3;
use rayon::prelude::*;

/// Legendre polynomial `P_4`.
fn p4(x: f64) -> f64 {
    let x2 = x * x;
    (35.0 * x2 * x2 - 30.0 * x2 + 3.0) / 8.0
}

/// Legendre polynomial `P_6`.
fn p6(x: f64) -> f64 {
    let x2 = x * x;
    (231.0 * x2 * x2 * x2 - 315.0 * x2 * x2 + 105.0 * x2 - 5.0) / 16.0
}

/// The neighbour pairs `(i, j)`, `i < j`, of a snapshot: closer than
/// `r_cut` (length units) in the minimum image. Found once per snapshot
/// and shared by every bond measure.
pub fn neighbour_pairs(snap: &Snapshot, r_cut: f64) -> Vec<(u32, u32)> {
    pairs_within(&snap.sim_box, &snap.pos, r_cut)
}

/// Each particle's bond vectors (to its neighbours in `pairs`).
pub fn bonds(snap: &Snapshot, pairs: &[(u32, u32)]) -> Vec<Vec<DVec3>> {
    let b = &snap.sim_box;
    let mut out = vec![Vec::new(); snap.pos.len()];
    for &(i, j) in pairs {
        let d = b
            .minimum_image(snap.pos[j as usize] - snap.pos[i as usize])
            .d;
        out[i as usize].push(d);
        out[j as usize].push(-d);
    }
    out
}

/// Per-particle `q4` and `q6` (0 for a particle without neighbours).
pub fn steinhardt(bonds: &[Vec<DVec3>]) -> Vec<(f64, f64)> {
    bonds
        .par_iter()
        .map(|bs| {
            let nb = bs.len();
            if nb == 0 {
                return (0.0, 0.0);
            }
            let units: Vec<DVec3> = bs.iter().map(|d| d.normalize()).collect();
            let (mut s4, mut s6) = (0.0, 0.0);
            for a in &units {
                for c in &units {
                    let x = a.dot(*c).clamp(-1.0, 1.0);
                    s4 += p4(x);
                    s6 += p6(x);
                }
            }
            let nb2 = (nb * nb) as f64;
            ((s4.max(0.0) / nb2).sqrt(), (s6.max(0.0) / nb2).sqrt())
        })
        .collect()
}

/// Mean of the per-particle `q4` and `q6` over particles with neighbours
/// (the neighbours in `pairs`).
pub fn mean_steinhardt(snap: &Snapshot, pairs: &[(u32, u32)]) -> (f64, f64) {
    let b = bonds(snap, pairs);
    let q = steinhardt(&b);
    let with: Vec<&(f64, f64)> = q
        .iter()
        .zip(&b)
        .filter(|(_, b)| !b.is_empty())
        .map(|(q, _)| q)
        .collect();
    let m = with.len().max(1) as f64;
    (
        with.iter().map(|q| q.0).sum::<f64>() / m,
        with.iter().map(|q| q.1).sum::<f64>() / m,
    )
}

/// The hexatic order within layers: for each particle, `psi6_i = (1/n_i)
/// sum_j exp(6 i theta_ij)` over its neighbours in the same layer, `theta`
/// the bond angle in the x-z plane; returns the mean of `|psi6_i|` over
/// particles with in-layer neighbours (1 for a perfect triangular lattice,
/// about `1/sqrt(n_i)` for random bonds). Neighbours are those in `pairs`.
pub fn hexatic(snap: &Snapshot, layer_of: &[usize], pairs: &[(u32, u32)]) -> f64 {
    let b = &snap.sim_box;
    let n = snap.pos.len();
    let mut sum = vec![(0.0f64, 0.0f64, 0usize); n];
    for &(i, j) in pairs {
        let (i, j) = (i as usize, j as usize);
        if layer_of[i] != layer_of[j] {
            continue;
        }
        let d = b.minimum_image(snap.pos[j] - snap.pos[i]).d;
        let theta = d.z.atan2(d.x);
        let (s, c) = (6.0 * theta).sin_cos();
        // the bond seen from j is rotated by pi: 6 pi is a full turn
        for k in [i, j] {
            sum[k].0 += c;
            sum[k].1 += s;
            sum[k].2 += 1;
        }
    }
    let with: Vec<f64> = sum
        .iter()
        .filter(|s| s.2 > 0)
        .map(|(c, s, k)| (c * c + s * s).sqrt() / *k as f64)
        .collect();
    if with.is_empty() {
        0.0
    } else {
        with.iter().sum::<f64>() / with.len() as f64
    }
}

/// The radial distribution function on `bins` shells up to `r_max`:
/// `g(r) = V / (N (N-1)/2) * pairs(r) / shell volume`, the normalisation
/// freud's `RDF` uses. Returns the shell centres and `g`.
pub fn rdf(snap: &Snapshot, r_max: f64, bins: usize) -> (Vec<f64>, Vec<f64>) {
    let b = &snap.sim_box;
    let dr = r_max / bins as f64;
    let mut h = vec![0.0; bins];
    for (i, j) in pairs_within(b, &snap.pos, r_max) {
        let r = b
            .minimum_image(snap.pos[i as usize] - snap.pos[j as usize])
            .d
            .length();
        let k = ((r / dr) as usize).min(bins - 1);
        h[k] += 1.0;
    }
    let n = snap.pos.len() as f64;
    let pairs = n * (n - 1.0) / 2.0;
    let centres = (0..bins).map(|k| (k as f64 + 0.5) * dr).collect();
    let g = (0..bins)
        .map(|k| {
            let (lo, hi) = (k as f64 * dr, (k + 1) as f64 * dr);
            let shell = 4.0 / 3.0 * std::f64::consts::PI * (hi.powi(3) - lo.powi(3));
            h[k] * b.volume() / (pairs * shell)
        })
        .collect();
    (centres, g)
}

#[cfg(test)]
mod tests {
    use super::*;
    use cg_model::LeesEdwardsBox;

    fn lattice_snapshot(fcc: bool) -> Snapshot {
        // a cubic box of 6^3 unit cells of side a; fcc adds face centres
        let a = 2.0f64.sqrt() * 2.0;
        let mut pos = Vec::new();
        let basis: Vec<DVec3> = if fcc {
            vec![
                DVec3::ZERO,
                DVec3::new(0.5, 0.5, 0.0),
                DVec3::new(0.5, 0.0, 0.5),
                DVec3::new(0.0, 0.5, 0.5),
            ]
        } else {
            vec![DVec3::ZERO]
        };
        for i in 0..6 {
            for j in 0..6 {
                for k in 0..6 {
                    for o in &basis {
                        pos.push(
                            (DVec3::new(i as f64, j as f64, k as f64) + *o + DVec3::splat(0.25))
                                * a,
                        );
                    }
                }
            }
        }
        let n = pos.len();
        Snapshot::new(
            LeesEdwardsBox::cubic(6.0 * a),
            vec![1.0; n],
            pos,
            vec![DVec3::ZERO; n],
        )
    }

    #[test]
    fn fcc_and_simple_cubic_have_their_textbook_q_values() {
        // fcc nearest neighbours at a / sqrt 2 = 2; simple cubic at a = 2.83
        let fcc = lattice_snapshot(true);
        let (q4, q6) = mean_steinhardt(&fcc, &neighbour_pairs(&fcc, 2.2));
        // Steinhardt et al. 1983: fcc q4 = 0.19094, q6 = 0.57452
        assert!(
            (q4 - 0.190_94).abs() < 1e-4 && (q6 - 0.574_52).abs() < 1e-4,
            "fcc {q4} {q6}"
        );
        let sc = lattice_snapshot(false);
        let (q4, q6) = mean_steinhardt(&sc, &neighbour_pairs(&sc, 3.0));
        // simple cubic: q4 = 0.76376, q6 = 0.35355
        assert!(
            (q4 - 0.763_76).abs() < 1e-4 && (q6 - 0.353_55).abs() < 1e-4,
            "sc {q4} {q6}"
        );
    }

    #[test]
    fn a_triangular_layer_is_perfectly_hexatic() {
        let a = 2.0;
        let (nx, nz) = (10, 12);
        let lx = nx as f64 * a;
        let lz = nz as f64 * a * 3f64.sqrt() / 2.0;
        let mut pos = Vec::new();
        for j in 0..nz {
            for i in 0..nx {
                let x = (i as f64 + 0.5 * (j % 2) as f64) * a;
                pos.push(DVec3::new(x, 5.0, j as f64 * a * 3f64.sqrt() / 2.0));
            }
        }
        let n = pos.len();
        let sim_box = LeesEdwardsBox {
            lx,
            ly: 20.0,
            lz,
            offset: 0.0,
            shear_rate: 0.0,
        };
        let snap = Snapshot::new(sim_box, vec![1.0; n], pos, vec![DVec3::ZERO; n]);
        let psi = hexatic(&snap, &vec![0; n], &neighbour_pairs(&snap, 2.5));
        assert!((psi - 1.0).abs() < 1e-12, "{psi}");
    }
}
