//! Broad phase: a cell list feeding a Verlet list, correct across the sheared
//! y boundary, rebuilt only when particles could have closed the skin.
//!
//! The list is a full one (each pair appears under both partners), stored in
//! compressed-row form. Pairs are kept when `|r_i - r_j| < r_i + r_j + skin`
//! in the minimum image. A list is valid while no unlisted pair can have come
//! into contact. Writing `u_i` for a particle's displacement *relative to the
//! imposed affine motion* since the build, the separation of any pair changes
//! by `u_i - u_j + (affine strain since build) * b_y`, and along the way `b_y`
//! of a pair about to touch never exceeded `2 r_max + 2 skin`. So the list is
//! safe while
//!
//! `2 max|u| + strain_since_build * (2 r_max + 2 skin) < skin`.
//!
//! Measuring displacement against the streaming profile, not the lab frame,
//! is what keeps rebuilds rare at high shear rate: a lab-frame criterion
//! (LAMMPS's) counts the streaming motion, `shear_rate * ly / 2` at the
//! boundaries, which is irrelevant to which pairs meet.
//!
//! At each build the particles are re-sorted into cell order, so that
//! neighbours in space sit near each other in memory.

use glam::DVec3;
use rayon::prelude::*;

use crate::boundary::LeesEdwardsBox;
use crate::state::State;

/// Particles per parallel work item in the list build; fixed so the list (and
/// with it the force summation order) does not depend on the thread count.
const CHUNK: usize = 256;

/// A Verlet neighbour list with its rebuild bookkeeping.
#[derive(Debug, Clone)]
pub struct NeighborList {
    skin: f64,
    starts: Vec<u32>,
    neighbors: Vec<u32>,
    /// Non-affine displacement of each particle since the last build.
    pub(crate) disp: Vec<DVec3>,
    /// Affine strain (shear plus compression) applied since the last build.
    pub(crate) affine_strain: f64,
    /// Largest radius present, length units.
    r_max: f64,
    /// Builds so far.
    builds: u64,
    /// Whether builds re-sort the particles into cell order.
    sort: bool,
}

/// The cell grid of one build.
struct Grid {
    n: [usize; 3],
    width: [f64; 3],
    /// First slot of each cell in `members`; one more entry than cells.
    cell_start: Vec<u32>,
    /// Particle slots ordered by cell.
    members: Vec<u32>,
}

impl NeighborList {
    /// An empty list with the given skin (length units); call
    /// [`Self::build`] before use.
    pub fn new(skin: f64) -> Self {
        Self {
            skin,
            starts: vec![0],
            neighbors: Vec::new(),
            disp: Vec::new(),
            affine_strain: 0.0,
            r_max: 0.0,
            builds: 0,
            sort: true,
        }
    }

    /// Turn spatial re-sorting at each build on or off (on by default; off
    /// only to measure what it buys).
    pub fn set_sorting(&mut self, sort: bool) {
        self.sort = sort;
    }

    /// The skin, length units.
    pub fn skin(&self) -> f64 {
        self.skin
    }

    /// Number of builds so far.
    pub fn builds(&self) -> u64 {
        self.builds
    }

    /// Set the build counter (a resumed run continues its count).
    pub fn set_build_count(&mut self, builds: u64) {
        self.builds = builds;
    }

    /// The listed neighbours of slot `i`.
    #[inline(always)]
    pub fn neighbors(&self, i: usize) -> &[u32] {
        &self.neighbors[self.starts[i] as usize..self.starts[i + 1] as usize]
    }

    /// Total list entries (twice the listed pairs).
    pub fn len(&self) -> usize {
        self.neighbors.len()
    }

    /// Whether the list holds no pair.
    pub fn is_empty(&self) -> bool {
        self.neighbors.is_empty()
    }

    /// Bytes held by the list and its bookkeeping.
    pub fn bytes(&self) -> usize {
        self.starts.capacity() * 4 + self.neighbors.capacity() * 4 + self.disp.capacity() * 24
    }

    /// Whether a pair could have come into contact unlisted, given the
    /// largest non-affine displacement since the build.
    pub fn needs_rebuild(&self, max_disp: f64) -> bool {
        2.0 * max_disp + self.affine_strain * (2.0 * self.r_max + 2.0 * self.skin) >= self.skin
    }

    /// Record an affine deformation of strain `strain` (shear `shear_rate *
    /// dt`, or a compression's relative change of box side).
    pub fn add_affine_strain(&mut self, strain: f64) {
        self.affine_strain += strain.abs();
    }

    /// Rebuild the list for the current positions, re-sorting the particles
    /// into cell order first (unless sorting is off).
    pub fn build(&mut self, state: &mut State) {
        let n = state.particles.len();
        self.r_max = state.particles.radius.iter().copied().fold(0.0, f64::max);
        let cutoff = 2.0 * self.r_max + self.skin;
        let mut grid = Grid::new(&state.sim_box, cutoff, &state.particles.pos);
        if self.sort && n > 0 {
            state.particles.permute(&grid.members);
            // after the permutation the members of each cell are contiguous
            grid.members
                .iter_mut()
                .enumerate()
                .for_each(|(k, m)| *m = k as u32);
        }
        let p = &state.particles;
        let b = &state.sim_box;
        let skin = self.skin;
        let r_max = self.r_max;
        let chunks: Vec<(Vec<u32>, Vec<u32>)> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                let range = c * CHUNK..((c + 1) * CHUNK).min(n);
                let mut counts = Vec::with_capacity(range.len());
                let mut list = Vec::with_capacity(range.len() * 16);
                for i in range {
                    let before = list.len();
                    grid.for_each_candidate(b, p.pos[i], p.radius[i] + r_max + skin, |j| {
                        if j != i {
                            let d = b.minimum_image(p.pos[i] - p.pos[j]).d;
                            let reach = p.radius[i] + p.radius[j] + skin;
                            if d.length_squared() < reach * reach {
                                list.push(j as u32);
                            }
                        }
                    });
                    counts.push((list.len() - before) as u32);
                }
                (counts, list)
            })
            .collect();
        self.starts.clear();
        self.starts.reserve(n + 1);
        self.starts.push(0);
        self.neighbors.clear();
        let mut total = 0u32;
        for (counts, list) in &chunks {
            for &c in counts {
                total += c;
                self.starts.push(total);
            }
            self.neighbors.extend_from_slice(list);
        }
        self.disp.clear();
        self.disp.resize(n, DVec3::ZERO);
        self.affine_strain = 0.0;
        self.builds += 1;
    }
}

/// Every pair `(i, j)`, `i < j`, closer than `cutoff` in the Lees-Edwards
/// minimum image, found with the same cell grid as the Verlet list (for the
/// analysis crates: bond order, radial distribution). `cutoff` must be below
/// half the smallest box side.
pub fn pairs_within(b: &LeesEdwardsBox, pos: &[DVec3], cutoff: f64) -> Vec<(u32, u32)> {
    let grid = Grid::new(b, cutoff, pos);
    let n = pos.len();
    let chunks: Vec<Vec<(u32, u32)>> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut out = Vec::new();
            for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                grid.for_each_candidate(b, pos[i], cutoff, |j| {
                    if j > i && b.minimum_image(pos[i] - pos[j]).d.length_squared() < cutoff * cutoff {
                        out.push((i as u32, j as u32));
                    }
                });
            }
            out
        })
        .collect();
    chunks.concat()
}

impl Grid {
    fn new(b: &LeesEdwardsBox, cutoff: f64, pos: &[DVec3]) -> Self {
        let sides = [b.lx, b.ly, b.lz];
        // Cells at least one cutoff wide, and at least three per side so
        // that the three cells visited per direction are distinct; a box too
        // small for that gets a single cell and an all-pairs search.
        let mut n = sides.map(|l| ((l / cutoff).floor() as usize).max(1));
        if n.iter().any(|&k| k < 3) {
            n = [1, 1, 1];
        }
        let width = [
            sides[0] / n[0] as f64,
            sides[1] / n[1] as f64,
            sides[2] / n[2] as f64,
        ];
        let ncells = n[0] * n[1] * n[2];
        let cell_of: Vec<u32> = pos
            .iter()
            .map(|p| {
                let c = |k: usize, v: f64| ((v / width[k]) as usize).min(n[k] - 1);
                (c(0, p.x) + n[0] * (c(1, p.y) + n[1] * c(2, p.z))) as u32
            })
            .collect();
        // counting sort, stable in slot order
        let mut cell_start = vec![0u32; ncells + 1];
        for &c in &cell_of {
            cell_start[c as usize + 1] += 1;
        }
        for k in 0..ncells {
            cell_start[k + 1] += cell_start[k];
        }
        let mut fill = cell_start.clone();
        let mut members = vec![0u32; pos.len()];
        for (i, &c) in cell_of.iter().enumerate() {
            members[fill[c as usize] as usize] = i as u32;
            fill[c as usize] += 1;
        }
        Self {
            n,
            width,
            cell_start,
            members,
        }
    }

    /// Call `f` with every slot in the cells that can hold a partner within
    /// `reach` of a point at `p`, each slot once. Along y the cells past the
    /// top and bottom are the sheared images: there the x range searched is
    /// shifted by the image's offset.
    fn for_each_candidate(
        &self,
        b: &LeesEdwardsBox,
        p: DVec3,
        reach: f64,
        mut f: impl FnMut(usize),
    ) {
        let [nx, ny, nz] = self.n;
        if nx == 1 {
            for &j in &self.members {
                f(j as usize);
            }
            return;
        }
        let range =
            |v: f64, w: f64| ((v - reach) / w).floor() as i64..=((v + reach) / w).floor() as i64;
        let wrap = |k: i64, n: usize| k.rem_euclid(n as i64) as usize;
        for cz in range(p.z, self.width[2]) {
            let cz = wrap(cz, nz);
            for cy_raw in range(p.y, self.width[1]) {
                // the row above the top is the image one box up, whose
                // particles sit at x + offset: search x - offset there
                let shift = if cy_raw >= ny as i64 {
                    1.0
                } else if cy_raw < 0 {
                    -1.0
                } else {
                    0.0
                };
                let cy = wrap(cy_raw, ny);
                let xs = p.x - shift * b.offset;
                for cx in range(xs, self.width[0]) {
                    let cx = wrap(cx, nx);
                    let cell = cx + nx * (cy + ny * cz);
                    let (a, e) = (
                        self.cell_start[cell] as usize,
                        self.cell_start[cell + 1] as usize,
                    );
                    for &j in &self.members[a..e] {
                        f(j as usize);
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use crate::state::Particles;

    /// A random (overlapping) configuration of `n` particles in a box.
    fn random_state(n: usize, side: [f64; 3], offset: f64, seed: u64) -> State {
        let mut rng = Rng::new(seed);
        let radius: Vec<f64> = (0..n).map(|_| rng.range(0.8, 1.2)).collect();
        let pos = (0..n)
            .map(|_| {
                DVec3::new(
                    rng.range(0.0, side[0]),
                    rng.range(0.0, side[1]),
                    rng.range(0.0, side[2]),
                )
            })
            .collect();
        State {
            particles: Particles::new(radius, 1.0, pos),
            sim_box: LeesEdwardsBox {
                lx: side[0],
                ly: side[1],
                lz: side[2],
                offset,
                shear_rate: 0.1,
            },
            step: 0,
            dt: 0.01,
            crossing_momentum: 0.0,
        }
    }

    /// Every pair within reach, by brute force over explicit image copies
    /// (not through `minimum_image`), as sorted (id, id) pairs.
    fn brute_force_pairs(s: &State, skin: f64) -> Vec<(u32, u32)> {
        let p = &s.particles;
        let b = &s.sim_box;
        let mut pairs = Vec::new();
        for i in 0..p.len() {
            for j in 0..p.len() {
                if i == j {
                    continue;
                }
                let reach = p.radius[i] + p.radius[j] + skin;
                let mut hit = false;
                for sy in -1..=1 {
                    for kx in -2..=2 {
                        for kz in -1..=1 {
                            let image = p.pos[j]
                                + DVec3::new(
                                    f64::from(sy) * b.offset + f64::from(kx) * b.lx,
                                    f64::from(sy) * b.ly,
                                    f64::from(kz) * b.lz,
                                );
                            hit |= p.pos[i].distance_squared(image) < reach * reach;
                        }
                    }
                }
                if hit {
                    pairs.push((p.id[i], p.id[j]));
                }
            }
        }
        pairs.sort_unstable();
        pairs
    }

    fn listed_pairs(s: &State, list: &NeighborList) -> Vec<(u32, u32)> {
        let mut pairs = Vec::new();
        for i in 0..s.particles.len() {
            for &j in list.neighbors(i) {
                pairs.push((s.particles.id[i], s.particles.id[j as usize]));
            }
        }
        pairs.sort_unstable();
        pairs
    }

    #[test]
    fn finds_exactly_the_brute_force_pairs_at_any_offset() {
        // awkward sizes, in a box with cells and in one too small for them
        // (2.7 is the largest cutoff, so 7 x 6 x 8 gets two cells a side)
        for side in [[14.0, 13.0, 15.5], [7.0, 6.0, 8.0]] {
            for (k, &n) in [1usize, 2, 3, 17, 255, 256, 257].iter().enumerate() {
                for (m, &frac) in [0.0, 0.037, 0.33, -0.4, 0.4999].iter().enumerate() {
                    let offset = frac * side[0];
                    let mut s = random_state(n, side, offset, (10 * k + m) as u64);
                    let mut list = NeighborList::new(0.3);
                    list.build(&mut s);
                    let expect = brute_force_pairs(&s, 0.3);
                    assert_eq!(
                        listed_pairs(&s, &list),
                        expect,
                        "n {n} offset {offset} side {side:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn pairs_within_a_cutoff_match_the_brute_force() {
        for offset in [0.0, 4.1] {
            let s = random_state(300, [14.0, 13.0, 15.5], offset, 3);
            let got: Vec<(u32, u32)> = pairs_within(&s.sim_box, &s.particles.pos, 2.8);
            let mut expect = Vec::new();
            for i in 0..300 {
                for j in i + 1..300 {
                    if s.sim_box.minimum_image(s.particles.pos[i] - s.particles.pos[j]).d.length() < 2.8 {
                        expect.push((i as u32, j as u32));
                    }
                }
            }
            let mut got = got;
            got.sort_unstable();
            assert_eq!(got, expect);
        }
    }

    #[test]
    fn sorting_does_not_change_the_pairs() {
        let mut a = random_state(300, [16.0, 16.0, 16.0], 2.2, 9);
        let mut b = a.clone();
        let mut la = NeighborList::new(0.25);
        let mut lb = NeighborList::new(0.25);
        lb.set_sorting(false);
        la.build(&mut a);
        lb.build(&mut b);
        assert_eq!(listed_pairs(&a, &la), listed_pairs(&b, &lb));
        assert_ne!(
            a.particles.id, b.particles.id,
            "the sorted build should have reordered"
        );
        // sorting an already sorted state changes nothing
        let before = a.particles.clone();
        la.build(&mut a);
        assert_eq!(before, a.particles);
    }

    #[test]
    fn rebuild_criterion_counts_shear_but_not_streaming() {
        let mut s = random_state(50, [16.0, 16.0, 16.0], 0.0, 1);
        let mut list = NeighborList::new(0.4);
        list.build(&mut s);
        assert!(!list.needs_rebuild(0.0));
        assert!(!list.needs_rebuild(0.19));
        assert!(list.needs_rebuild(0.2));
        // affine strain counts with the lever arm 2 r_max + 2 skin
        let r_max = s.particles.radius.iter().copied().fold(0.0, f64::max);
        list.add_affine_strain(0.4 / (2.0 * r_max + 0.8) * 0.999);
        assert!(!list.needs_rebuild(0.0));
        list.add_affine_strain(0.01);
        assert!(list.needs_rebuild(0.0));
    }
}
