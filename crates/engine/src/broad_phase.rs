//! Broad phase: a cell list feeding a Verlet list, correct across the sheared
//! y boundary, rebuilt only when particles could have closed the skin.
//!
//! The list is a half one (each pair once, under the slot that owns it: the
//! one the other follows within half the array, round its end; see
//! [`owns`]), stored in compressed-row form, plus a reverse index: for
//! every particle, the entries that name it as the partner. So the force loop
//! can evaluate each pair once and each particle can still gather its own
//! forces without a write conflict. Pairs are kept when `|r_i - r_j| < r_i +
//! r_j + skin` in the minimum image. Each entry also records *which* image of the
//! partner was meant (y image, x and z periodic copies) in its top five bits,
//! so the force loop subtracts a shift from a 27-entry table instead of
//! re-deriving the minimum image for every pair every step. For that to hold,
//! positions are not folded back into the box between builds: they move
//! continuously, and the build folds them (see `Stepper::rebuild`).
//!
//! A list is valid while no unlisted pair can have come into contact.
//! Writing `u_i` for a particle's displacement *relative to the imposed
//! affine motion* since the build, the separation of any pair changes by
//! `u_i - u_j + (affine strain since build) * b_y`, and along the way `b_y`
//! of a pair about to touch never exceeded `2 r_max + 2 skin`. So the list is
//! safe while
//!
//! `|u|_1 + |u|_2 + strain_since_build * (2 r_max + 2 skin) < skin`,
//!
//! with `|u|_1`, `|u|_2` the two largest displacements.
//!
//! Measuring displacement against the streaming profile, not the lab frame,
//! is what keeps rebuilds rare at high shear rate: a lab-frame criterion
//! (LAMMPS's) counts the streaming motion, `shear_rate * ly / 2` at the
//! boundaries, which is irrelevant to which pairs meet.
//!
//! At each build the particles are re-sorted into cell order, so that
//! neighbours in space sit near each other in memory. Sorted, the search
//! goes cell by cell: the particles of a cell's 27 neighbours are gathered
//! once, at their images, into one buffer in slot order, and each particle
//! of the cell scans the two parts of it that it owns. That saves the
//! per-particle bookkeeping of nine rows of cells; the search particle by
//! particle remains for unsorted slots and boxes under four cells a side.

use std::cell::RefCell;

use glam::DVec3;
use rayon::prelude::*;

use cg_model::boundary::LeesEdwardsBox;
use cg_model::cells::{Grid, counting_sort, image_code};
use cg_model::state::State;

/// Particles per parallel work item in the list build; fixed so the list (and
/// with it the force summation order) does not depend on the thread count.
const CHUNK: usize = 256;

/// Rows of cells per parallel work item of a sorted build (fixed, like
/// `CHUNK`, so that the list does not depend on the thread count).
const ROWS: usize = 2;

/// Bits of a list entry that hold the partner's slot; the five above hold
/// the image code.
const INDEX_BITS: u32 = 27;

/// Most particles a list can index.
pub const MAX_PARTICLES: usize = 1 << INDEX_BITS;

/// Whether slot `i` owns (lists, and computes the force of) its pair with
/// slot `j`, of `n` slots: when `j` is among the `n / 2` slots that follow
/// `i` round the end of the array. Exactly one of any two distinct slots
/// owns their pair.
///
/// Why not the lower slot: slots sorted into cell order are slabs along z,
/// and with the lower slot owning, the pairs across the periodic boundary
/// in z went to the bottom slab too. A thread's run of slots then computed
/// the pairs across both its edges or across neither, and the runs that
/// balanced the pair loop were not those that balanced the gather: the
/// particles between the two cuts moved their data between cores twice a
/// step. Round the end, each run computes the pairs across its upper edge
/// and gathers those across its lower one.
#[inline(always)]
pub fn owns(i: usize, j: usize, n: usize) -> bool {
    if j > i {
        j - i <= n / 2
    } else {
        j + n - i <= (n - 1) / 2
    }
}

/// Split a list entry into the partner's slot and its image code.
#[inline(always)]
pub fn decode(entry: u32) -> (usize, usize) {
    (
        (entry & (MAX_PARTICLES as u32 - 1)) as usize,
        (entry >> INDEX_BITS) as usize,
    )
}

/// The 27 image shifts of a list at one instant: the partner's image is at
/// `r_j + shift`, and moves `sy` times the image velocity faster.
#[derive(Debug, Clone, Copy)]
pub struct Images {
    /// Position shift per image code, length units.
    pub shift: [DVec3; 27],
    /// The y image `sy` per image code.
    pub sy: [f64; 27],
}

/// One parallel work item's share of a build: the partner count of each of
/// its particles and their entries, in slot order. Kept in the list between
/// builds, so that once grown a build allocates nothing in its parallel
/// part: two threads growing vectors at once contend for the allocator's
/// lock and one of them sleeps in the kernel (docs/benchmarks.md).
#[derive(Debug, Clone, Default)]
struct Piece {
    counts: Vec<u32>,
    list: Vec<u32>,
}

impl Piece {
    fn bytes(&self) -> usize {
        (self.counts.capacity() + self.list.capacity()) * size_of::<u32>()
    }
}

/// A cell's candidate partners as a sorted build gathers them: the runs of
/// slots of its 27 neighbour cells, then those particles at their images
/// (position, radius plus skin, list entry), in slot order.
#[derive(Default)]
struct Candidates {
    runs: Vec<(std::ops::Range<usize>, DVec3, u32)>,
    image: Vec<DVec3>,
    rad: Vec<f64>,
    entry: Vec<u32>,
}

thread_local! {
    /// One candidate buffer per thread, grown once and then reused.
    static CANDIDATES: RefCell<Candidates> = RefCell::new(Candidates::default());
}

/// A Verlet neighbour list with its rebuild bookkeeping.
#[derive(Debug, Clone)]
pub struct NeighborList {
    skin: f64,
    /// `entries[starts[i]..starts[i+1]]` are the partners of `i` whose pair
    /// it owns ([`owns`]).
    starts: Vec<u32>,
    entries: Vec<u32>,
    /// `rev[rev_starts[j]..rev_starts[j+1]]` are the indices into `entries`
    /// that name `j` as the partner.
    rev_starts: Vec<u32>,
    rev: Vec<u32>,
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
    /// The box offset and time when the list was built: during the list's
    /// life the offset grows continuously from there.
    built_offset: f64,
    built_time: f64,
    /// How far the image above has moved in x since the build, length
    /// units, when the box height or rate changed since (see
    /// [`Self::add_travel`]); `None` while both held still, and the
    /// travel is `shear_rate ly (time - built_time)`.
    travel: Option<f64>,
    /// The work items' output of the last build, reused by the next.
    pieces: Vec<Piece>,
}

impl NeighborList {
    /// An empty list with the given skin (length units); call
    /// [`Self::build`] before use.
    pub fn new(skin: f64) -> Self {
        Self {
            skin,
            starts: vec![0],
            entries: Vec::new(),
            rev_starts: vec![0],
            rev: Vec::new(),
            disp: Vec::new(),
            affine_strain: 0.0,
            r_max: 0.0,
            builds: 0,
            sort: true,
            built_offset: 0.0,
            built_time: 0.0,
            travel: None,
            pieces: Vec::new(),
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

    /// Index range into [`Self::all_entries`] of the owned partners of
    /// slot `i`.
    #[inline(always)]
    pub fn range(&self, i: usize) -> std::ops::Range<usize> {
        self.starts[i] as usize..self.starts[i + 1] as usize
    }

    /// Index into [`Self::all_entries`] of the first entry of slot `i`, or
    /// the entry count for `i` = the particle count.
    #[inline(always)]
    pub fn first_slot(&self, i: usize) -> usize {
        self.starts[i] as usize
    }

    /// Every entry, grouped by the owning slot (decode with [`decode`]).
    pub fn all_entries(&self) -> &[u32] {
        &self.entries
    }

    /// The entries of slot `i`: the partners whose pairs it owns, with their
    /// images.
    #[inline(always)]
    pub fn entries(&self, i: usize) -> &[u32] {
        &self.entries[self.range(i)]
    }

    /// Indices into [`Self::all_entries`] of the entries naming `j` as the
    /// partner.
    #[inline(always)]
    pub fn reverse(&self, j: usize) -> &[u32] {
        &self.rev[self.rev_starts[j] as usize..self.rev_starts[j + 1] as usize]
    }

    /// Index into the reverse index of the first entry naming `j`, or
    /// the entry count for `j` = the particle count.
    #[inline(always)]
    pub fn first_reverse(&self, j: usize) -> usize {
        self.rev_starts[j] as usize
    }

    /// The owning slot of entry index `entry` (the particle whose partners it
    /// lists).
    fn owner(&self, entry: usize) -> usize {
        self.starts.partition_point(|&s| s as usize <= entry) - 1
    }

    /// Every listed neighbour of slot `i` (both directions).
    pub fn neighbors(&self, i: usize) -> impl Iterator<Item = usize> + '_ {
        self.entries(i)
            .iter()
            .map(|&e| decode(e).0)
            .chain(self.reverse(i).iter().map(|&p| self.owner(p as usize)))
    }

    /// Listed pairs.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether the list holds no pair.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Bytes held by the list and its bookkeeping.
    pub fn bytes(&self) -> usize {
        (self.starts.capacity()
            + self.entries.capacity()
            + self.rev_starts.capacity()
            + self.rev.capacity())
            * 4
            + self.disp.capacity() * 24
            + self.pieces.iter().map(Piece::bytes).sum::<usize>()
    }

    /// The image shifts at `time` in box `b` (whose sides may have changed
    /// since the build, as under compression).
    pub fn images(&self, b: &LeesEdwardsBox, time: f64) -> Images {
        // the offset carried on from the build, not folded: the listed
        // image of a pair must not jump by lx while the list lives
        let carried = LeesEdwardsBox {
            offset: self.built_offset
                + self
                    .travel
                    .unwrap_or(b.shear_rate * b.ly * (time - self.built_time)),
            ..*b
        };
        let mut shift = [DVec3::ZERO; 27];
        let mut sy = [0.0; 27];
        for y in -1..=1i32 {
            for x in -1..=1i32 {
                for z in -1..=1i32 {
                    let c = image_code(y.into(), x.into(), z.into()) as usize;
                    shift[c] = carried.image_shift(x, y, z);
                    sy[c] = f64::from(y);
                }
            }
        }
        Images { shift, sy }
    }

    /// Whether a pair could have come into contact unlisted, given the sum
    /// of the two largest non-affine displacements since the build (no pair
    /// can have closed its gap by more).
    pub fn needs_rebuild(&self, two_largest: f64) -> bool {
        two_largest + self.affine_strain * (2.0 * self.r_max + 2.0 * self.skin) >= self.skin
    }

    /// Record an affine deformation of strain `strain` (shear `shear_rate *
    /// dt`, or a compression's relative change of box side).
    pub fn add_affine_strain(&mut self, strain: f64) {
        self.affine_strain += strain.abs();
    }

    /// Record that the image above moved by `dx` in x (length units) over a
    /// step in a box whose height changes: the listed images then follow
    /// the sum of the steps' moves instead of the constant box's formula
    /// (which a fixed box keeps, so its trajectories stay bitwise those of
    /// earlier versions).
    pub fn add_travel(&mut self, dx: f64) {
        self.travel = Some(self.travel.unwrap_or(0.0) + dx);
    }

    /// Rebuild the list for the current positions, which must lie in the
    /// box, re-sorting the particles into cell order first (unless sorting
    /// is off). Returns the order applied (slot `k` now holds what slot
    /// `order[k]` held), for the caller's own per-particle arrays.
    pub fn build(&mut self, state: &mut State) -> Option<Vec<u32>> {
        let n = state.particles.len();
        self.r_max = state.particles.radius.iter().copied().fold(0.0, f64::max);
        let cutoff = 2.0 * self.r_max + self.skin;
        let mut grid = Grid::new(&state.sim_box, cutoff, &state.particles.pos);
        let mut order = None;
        if self.sort && n > 0 {
            state.particles.permute(&grid.members);
            order = Some(grid.members.clone());
            // after the permutation the members of each cell are contiguous
            grid.members
                .iter_mut()
                .enumerate()
                .for_each(|(k, m)| *m = k as u32);
            grid.sorted = true;
        }
        let p = &state.particles;
        let b = &state.sim_box;
        let skin = self.skin;
        let r_max = self.r_max;
        // each pair once: the owned partners of every i, with the image of j
        let by_cell = by_cell(&grid);
        let [_, ny, nz] = grid.n;
        let rows = ny * nz;
        let items = if by_cell {
            rows.div_ceil(ROWS)
        } else {
            n.div_ceil(CHUNK)
        };
        self.pieces.resize_with(items, Piece::default);
        self.pieces
            .par_iter_mut()
            .enumerate()
            .for_each(|(c, piece)| {
                piece.counts.clear();
                piece.list.clear();
                if by_cell {
                    // whole rows of cells at a time, in slot order
                    let rows = c * ROWS..((c + 1) * ROWS).min(rows);
                    CANDIDATES.with_borrow_mut(|buffer| {
                        pairs_by_cell(
                            &grid,
                            b,
                            &p.pos,
                            &p.radius,
                            skin,
                            2.0 * r_max + skin,
                            rows,
                            buffer,
                            piece,
                        )
                    });
                    return;
                }
                for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                    let before = piece.list.len();
                    grid.for_each_candidate(
                        b,
                        &p.pos,
                        p.pos[i],
                        p.radius[i] + r_max + skin,
                        None,
                        |j, shift, code| {
                            if !owns(i, j, n) {
                                return;
                            }
                            let d = p.pos[i] - p.pos[j] - shift;
                            let reach = p.radius[i] + p.radius[j] + skin;
                            if d.length_squared() < reach * reach {
                                piece.list.push(j as u32 | (code << INDEX_BITS));
                            }
                        },
                    );
                    piece.counts.push((piece.list.len() - before) as u32);
                }
            });
        self.assemble(n);
        self.disp.clear();
        self.disp.resize(n, DVec3::ZERO);
        self.affine_strain = 0.0;
        self.built_offset = state.sim_box.offset;
        self.built_time = state.time();
        self.travel = None;
        self.builds += 1;
        order
    }

    /// Join the work items' pieces into the list of `n` particles, in slot
    /// order, and index it by partner.
    fn assemble(&mut self, n: usize) {
        self.starts.clear();
        self.starts.reserve(n + 1);
        self.starts.push(0);
        self.entries.clear();
        let mut total = 0u32;
        for piece in &self.pieces {
            for &c in &piece.counts {
                total += c;
                self.starts.push(total);
            }
            self.entries.extend_from_slice(&piece.list);
        }
        // the reverse index: the entries sorted by partner
        let entries = &self.entries;
        counting_sort(
            entries.len(),
            |p| decode(entries[p]).0,
            n,
            &mut self.rev_starts,
            &mut self.rev,
        );
    }
}

/// Whether [`pairs_by_cell`] applies: slots sorted into cell order
/// and at least four cells a side, so that the window of a cell (which
/// spans up to four cells in x across the sheared boundary, where cell
/// edges do not line up) meets no cell twice.
fn by_cell(grid: &Grid) -> bool {
    grid.sorted && grid.n.iter().all(|&k| k >= 4)
}

/// The half list of the particles in the rows of cells `rows` (a row:
/// the `nx` cells of one y and z), as (partner count of each particle,
/// entries), slots sorted into cell order. Pairs are kept when closer
/// than `r_i + r_j + skin`; `reach` bounds that.
///
/// Per cell, not per particle: the runs of the cell's 27 neighbours are
/// found once, and their particles copied, at their images, into one
/// buffer in slot order; each particle of the cell then tests the two
/// runs of the buffer whose pairs it owns ([`owns`]: the slots above its
/// own up to half the array, and those that follow it round the end),
/// each in one straight loop. Searching per particle spends most of its
/// time on the bookkeeping of nine rows of cells.
#[allow(clippy::too_many_arguments)]
fn pairs_by_cell(
    grid: &Grid,
    b: &LeesEdwardsBox,
    pos: &[DVec3],
    radius: &[f64],
    skin: f64,
    reach: f64,
    rows: std::ops::Range<usize>,
    buffer: &mut Candidates,
    out: &mut Piece,
) {
    let [nx, ny, _] = grid.n;
    let [wx, wy, wz] = grid.width;
    let n = pos.len();
    let Candidates {
        runs,
        image,
        rad,
        entry,
    } = buffer;
    let Piece { counts, list } = out;
    for row in rows {
        let (cy, cz) = (row % ny, row / ny);
        for cx in 0..nx {
            let cell = grid.cell_start[row * nx + cx] as usize
                ..grid.cell_start[row * nx + cx + 1] as usize;
            if cell.is_empty() {
                continue;
            }
            let corner = DVec3::new(cx as f64 * wx, cy as f64 * wy, cz as f64 * wz);
            runs.clear();
            grid.for_each_run(
                b,
                corner - DVec3::splat(reach),
                corner + DVec3::new(wx, wy, wz) + DVec3::splat(reach),
                |run, shift, code| runs.push((run, shift, code)),
            );
            runs.sort_unstable_by_key(|r| r.0.start);
            image.clear();
            rad.clear();
            entry.clear();
            for (run, shift, code) in runs.iter() {
                // one reservation a run and array, not a check a push
                image.extend(pos[run.clone()].iter().map(|&p| p + *shift));
                rad.extend(radius[run.clone()].iter().map(|&r| r + skin));
                entry.extend(run.clone().map(|j| j as u32 | (code << INDEX_BITS)));
            }
            // slices, whose addresses and lengths stay in registers
            // through the pushes below (through the vectors they were
            // reloaded for every candidate)
            let (image, rad, entry) = (&image[..], &rad[..], &entry[..]);
            // the buffer is in slot order, and the partners a slot owns
            // (`owns`) are two runs of it: those below `i - n + (n - 1)
            // / 2` from the start, and those above `i` up to `i + n / 2`;
            // in a cell away from the ends of the array (most of them)
            // the first run is empty and the second the whole tail
            let slot = |k: usize| decode(entry[k]).0;
            let len = entry.len();
            let wraps = slot(len - 1) - cell.start > n / 2 || slot(0) + n - (n - 1) / 2 < cell.end;
            let (mut low, mut above, mut high) = (0, 0, if wraps { 0 } else { len });
            for i in cell.clone() {
                while above < len && slot(above) <= i {
                    above += 1;
                }
                if wraps {
                    while low < len && slot(low) + n - (n - 1) / 2 <= i {
                        low += 1;
                    }
                    high = high.max(above);
                    while high < len && slot(high) - i <= n / 2 {
                        high += 1;
                    }
                }
                let before = list.len();
                let (pi, ri) = (pos[i], radius[i]);
                for run in [0..low, above..high] {
                    let candidates = image[run.clone()]
                        .iter()
                        .zip(&rad[run.clone()])
                        .zip(&entry[run]);
                    for ((im, &rk), &e) in candidates {
                        let reach = ri + rk;
                        if (pi - *im).length_squared() < reach * reach {
                            list.push(e);
                        }
                    }
                }
                counts.push((list.len() - before) as u32);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cg_model::cells::pairs_within;
    use cg_model::rng::Rng;

    /// A random (overlapping) configuration of `n` particles in a box.
    fn random_state(n: usize, side: [f64; 3], offset: f64, seed: u64) -> State {
        crate::test_support::random_state(&mut Rng::new(seed), n, side, offset)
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
                            let image = p.pos[j] + b.image_shift(kx, sy, kz);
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
            for j in list.neighbors(i) {
                pairs.push((s.particles.id[i], s.particles.id[j]));
            }
        }
        pairs.sort_unstable();
        pairs
    }

    #[test]
    fn finds_exactly_the_brute_force_pairs_at_any_offset() {
        // awkward sizes, in boxes of every kind of search (2.7 is the
        // largest cutoff): 5 x 4 x 5 cells and exactly 4 a side, searched
        // cell by cell (four cells in x across the sheared boundary fill a
        // whole row there); 3 a side, searched particle by particle; and
        // 7 x 6 x 8, too small for cells
        for side in [
            [14.0, 13.0, 15.5],
            [11.0, 11.0, 11.0],
            [9.0, 8.5, 10.0],
            [7.0, 6.0, 8.0],
        ] {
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
    fn each_pair_has_one_owner_and_the_halves_of_the_slots_own_alike() {
        for n in 1..12 {
            for i in 0..n {
                assert!(!owns(i, i, n));
                for j in (0..n).filter(|&j| j != i) {
                    assert_ne!(owns(i, j, n), owns(j, i, n), "{i} {j} of {n}");
                }
            }
        }
        // sorted into 12 slabs of cells: with the lower slot owning, the
        // first half of the slots would own the pairs across the periodic
        // boundary in z too (2.5 % of all); owned round the end, the halves
        // own alike. One box's density fluctuates by about 1 % between its
        // halves, so the fractions are averaged over nine
        let (mut owned, mut lower) = (0.0, 0.0);
        for seed in 1..=9 {
            let mut s = random_state(4000, [34.0, 34.0, 34.0], 3.0, seed);
            let mut list = NeighborList::new(0.3);
            list.build(&mut s);
            let n = s.particles.len();
            let (mut mine, mut low, mut total) = (0usize, 0usize, 0usize);
            for i in 0..n {
                for &e in list.entries(i) {
                    total += 1;
                    mine += usize::from(i < n / 2);
                    low += usize::from(i.min(decode(e).0) < n / 2);
                }
            }
            owned += mine as f64 / total as f64 / 9.0;
            lower += low as f64 / total as f64 / 9.0;
        }
        assert!(lower - 0.5 > 0.02, "the lower-slot rule's excess: {lower}");
        assert!(
            (owned - 0.5).abs() < 0.25 * (lower - 0.5),
            "{owned} against {lower}"
        );
    }

    #[test]
    fn pairs_within_a_cutoff_match_the_brute_force() {
        for offset in [0.0, 4.1] {
            let s = random_state(300, [14.0, 13.0, 15.5], offset, 3);
            let got: Vec<(u32, u32)> = pairs_within(&s.sim_box, &s.particles.pos, 2.8);
            let mut expect = Vec::new();
            for i in 0..300 {
                for j in i + 1..300 {
                    if s.sim_box
                        .minimum_image(s.particles.pos[i] - s.particles.pos[j])
                        .d
                        .length()
                        < 2.8
                    {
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
        assert!(!list.needs_rebuild(0.39));
        assert!(list.needs_rebuild(0.4));
        // affine strain counts with the lever arm 2 r_max + 2 skin
        let r_max = s.particles.radius.iter().copied().fold(0.0, f64::max);
        list.add_affine_strain(0.4 / (2.0 * r_max + 0.8) * 0.999);
        assert!(!list.needs_rebuild(0.0));
        list.add_affine_strain(0.01);
        assert!(list.needs_rebuild(0.0));
    }
}
