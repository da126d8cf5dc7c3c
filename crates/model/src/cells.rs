//! The cell grid of a Lees-Edwards box: which cells' particles may lie
//! within a reach of a point, at which image, found once per build. The
//! engine's Verlet list is built on it, and the analysis crates' pair
//! searches (bond order, radial distribution) use it through
//! [`pairs_within`], without the engine.

use glam::DVec3;
use rayon::prelude::*;

use crate::boundary::LeesEdwardsBox;

/// Particles per parallel work item of [`pairs_within`].
const CHUNK: usize = 256;

/// The image code of a y image `sy` and periodic copies `kx`, `kz`, each in
/// {-1, 0, 1}: `(sy + 1) * 9 + (kx + 1) * 3 + (kz + 1)`, so 13 is "no shift".
#[inline(always)]
pub fn image_code(sy: i64, kx: i64, kz: i64) -> u32 {
    ((sy + 1) * 9 + (kx + 1) * 3 + (kz + 1)) as u32
}

/// The cell grid of one build.
pub struct Grid {
    /// Cells along x, y and z (1, 1, 1: a box too small for cells).
    pub n: [usize; 3],
    /// Cell widths along x, y and z, length units.
    pub width: [f64; 3],
    /// First slot of each cell in `members`; one more entry than cells.
    pub cell_start: Vec<u32>,
    /// Particle slots ordered by cell.
    pub members: Vec<u32>,
    /// Whether `members` is the identity (particles sorted into cell order).
    pub sorted: bool,
}

impl Grid {
    /// The grid of cells at least `cutoff` wide over box `b`, with the
    /// slots of `pos` sorted into their cells.
    pub fn new(b: &LeesEdwardsBox, cutoff: f64, pos: &[DVec3]) -> Self {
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
        let (mut cell_start, mut members) = (Vec::new(), Vec::new());
        counting_sort(
            pos.len(),
            |i| cell_of[i] as usize,
            ncells,
            &mut cell_start,
            &mut members,
        );
        Self {
            n,
            width,
            cell_start,
            members,
            sorted: false,
        }
    }

    /// Call `f(j, shift, code)` for every slot `j` (above `after`, if
    /// given) in the cells that can hold a partner within `reach` of a point
    /// at `p`, each slot once, with
    /// the shift that carries `j` to the image meant and its image code.
    /// Along y the cells past the top and bottom are the sheared images:
    /// there the x range searched is shifted by the image's offset.
    pub fn for_each_candidate(
        &self,
        b: &LeesEdwardsBox,
        pos: &[DVec3],
        p: DVec3,
        reach: f64,
        after: Option<usize>,
        mut f: impl FnMut(usize, DVec3, u32),
    ) {
        if self.n[0] == 1 {
            // a box too small for cells: every slot, at the image the
            // minimum-image rule picks
            for &j in &self.members {
                let j = j as usize;
                if after.is_some_and(|a| j <= a) {
                    continue;
                }
                let raw = p - pos[j];
                let im = b.minimum_image(raw);
                let shift = raw - im.d;
                let sy = i64::from(im.shift);
                let kx = ((shift.x - sy as f64 * b.offset) / b.lx).round() as i64;
                let kz = (shift.z / b.lz).round() as i64;
                f(j, shift, image_code(sy, kx, kz));
            }
            return;
        }
        self.for_each_run(
            b,
            p - DVec3::splat(reach),
            p + DVec3::splat(reach),
            |run, shift, code| {
                let run = &self.members[run];
                // sorted slots rise along a run: skip those at or below `after`
                // at once; unsorted ones are filtered one by one
                let start = match after {
                    Some(i) if self.sorted => run.partition_point(|&m| m as usize <= i),
                    _ => 0,
                };
                for &j in &run[start..] {
                    let j = j as usize;
                    if !self.sorted && after.is_some_and(|i| j <= i) {
                        continue;
                    }
                    f(j, shift, code);
                }
            },
        );
    }

    /// Call `f(run, shift, code)` for every run of `members` (positions
    /// `run`) that lies in one row of cells and one periodic copy, over the
    /// cells that can hold a point of the window `lo..hi` (no wider than
    /// the box less one cell), with the shift that carries the run's
    /// particles to the image meant and its code. Each cell comes once.
    /// Along y the cells past the top and bottom are the sheared images:
    /// there the x range searched is shifted by the image's offset.
    pub fn for_each_run(
        &self,
        b: &LeesEdwardsBox,
        lo: DVec3,
        hi: DVec3,
        mut f: impl FnMut(std::ops::Range<usize>, DVec3, u32),
    ) {
        let [nx, ny, nz] = self.n;
        let [wx, wy, wz] = self.width;
        for cz_raw in floor(lo.z / wz)..=floor(hi.z / wz) {
            let (cz, kz) = fold(cz_raw, nz);
            for cy_raw in floor(lo.y / wy)..=floor(hi.y / wy) {
                // the row above the top is the image one box up, whose
                // particles sit at x + offset: search x - offset there
                let (cy, sy) = fold(cy_raw, ny);
                let so = sy as f64 * b.offset;
                let row = nx * (cy + ny * cz);
                let (x0, x1) = (floor((lo.x - so) / wx), floor((hi.x - so) / wx));
                // consecutive cells of a row are consecutive in `members`:
                // visit each run of the x range that shares one periodic
                // copy as one slice (fewer, longer loops: the short per-cell
                // loops cost more in mispredicted exits than in arithmetic)
                for kx in -1..=1i64 {
                    let first = x0.max(kx * nx as i64);
                    let last = x1.min((kx + 1) * nx as i64 - 1);
                    if first > last {
                        continue;
                    }
                    let (c0, c1) = (fold(first, nx).0, fold(last, nx).0);
                    let shift = b.image_shift(kx as i32, sy as i32, kz as i32);
                    let run =
                        self.cell_start[row + c0] as usize..self.cell_start[row + c1 + 1] as usize;
                    f(run, shift, image_code(sy, kx, kz));
                }
            }
        }
    }
}

/// Sort the items `0..len` by `key` (each below `buckets`), stably: `out`
/// becomes the items in key order, ties in item order, and `starts` the
/// `buckets + 1` bounds, bucket `k` holding `out[starts[k]..starts[k + 1]]`.
/// Both buffers are cleared and refilled, keeping their storage.
pub fn counting_sort(
    len: usize,
    key: impl Fn(usize) -> usize,
    buckets: usize,
    starts: &mut Vec<u32>,
    out: &mut Vec<u32>,
) {
    starts.clear();
    starts.resize(buckets + 1, 0);
    for i in 0..len {
        starts[key(i) + 1] += 1;
    }
    for k in 0..buckets {
        starts[k + 1] += starts[k];
    }
    let mut fill = starts.clone();
    out.clear();
    out.resize(len, 0);
    for i in 0..len {
        let k = key(i);
        out[fill[k] as usize] = i as u32;
        fill[k] += 1;
    }
}

/// Every pair `(i, j)`, `i < j`, closer than `cutoff` in the Lees-Edwards
/// minimum image, found with the same cell grid as the Verlet list (for the
/// analysis crates: bond order, radial distribution). Positions must lie in
/// the box and `cutoff` below half the smallest box side.
pub fn pairs_within(b: &LeesEdwardsBox, pos: &[DVec3], cutoff: f64) -> Vec<(u32, u32)> {
    let grid = Grid::new(b, cutoff, pos);
    let n = pos.len();
    let chunks: Vec<Vec<(u32, u32)>> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut out = Vec::new();
            for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                grid.for_each_candidate(b, pos, pos[i], cutoff, Some(i), |j, shift, _| {
                    if (pos[i] - pos[j] - shift).length_squared() < cutoff * cutoff {
                        out.push((i as u32, j as u32));
                    }
                });
            }
            out
        })
        .collect();
    chunks.concat()
}

/// Floor by truncation: `f64::floor` is a libm call on baseline x86-64.
#[inline(always)]
fn floor(x: f64) -> i64 {
    let t = x as i64;
    t - i64::from(x < t as f64)
}

/// Fold a raw cell index, at most one box away, into the box, with the box
/// crossed (-1, 0, 1): by comparison, since an integer division here cost
/// more than the whole distance test.
#[inline(always)]
fn fold(raw: i64, n: usize) -> (usize, i64) {
    if raw < 0 {
        ((raw + n as i64) as usize, -1)
    } else if raw >= n as i64 {
        ((raw - n as i64) as usize, 1)
    } else {
        (raw as usize, 0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn counting_sort_is_a_stable_sort_with_its_bucket_bounds() {
        // against the standard library's stable sort, at awkward sizes and
        // with empty buckets (more buckets than items)
        let mut rng = Rng::new(7);
        let (mut starts, mut out) = (vec![9; 3], vec![9; 5]);
        for len in [0, 1, 2, 3, 255, 256, 257] {
            for buckets in [1, 2, 7, 300] {
                let keys: Vec<usize> = (0..len)
                    .map(|_| (rng.range(0.0, buckets as f64) as usize).min(buckets - 1))
                    .collect();
                counting_sort(len, |i| keys[i], buckets, &mut starts, &mut out);
                let mut expect: Vec<u32> = (0..len as u32).collect();
                expect.sort_by_key(|&i| keys[i as usize]);
                assert_eq!(out, expect, "len {len}, {buckets} buckets");
                assert_eq!(starts.len(), buckets + 1);
                for k in 0..buckets {
                    let bucket = &out[starts[k] as usize..starts[k + 1] as usize];
                    assert!(bucket.iter().all(|&i| keys[i as usize] == k));
                }
                assert_eq!(starts[buckets] as usize, len);
            }
        }
    }
}
