//! `cargo bench -p cg-engine --bench clusters`: what a cluster-pair list
//! (GROMACS's nbnxm layout, Páll and Hess 2013) would cost on the paper's
//! packings, measured before one is built into the engine (issue 34).
//!
//! For each packing (the paper's N = 4096, sheared past its start) it
//! prints, per cluster shape (i-cluster x j-cluster sizes), sort order and
//! skin, what a half cluster-pair list asks per particle: cluster pairs,
//! distance evaluations (every lane of every listed cluster pair, padding
//! included), the touching pairs among them, and the useful fraction. It
//! then times a fixed-width-array kernel of the linear spring-dashpot over
//! such lists (the i-cluster's forces in registers, the j-cluster's written
//! once a cluster pair, the cutoff a mask) against today's narrow phase on
//! the same packing, in the same process, interleaved, one thread. The
//! kernel's forces are checked against a pair-by-pair sum before timing.
//!
//! `cargo bench -p cg-engine --bench clusters -- counts REPS` runs one
//! packing through today's step and two cluster kernels only, for
//! cachegrind's per-function counts (docs/benchmarks.md has the commands).
//!
//! The list is exact across the sheared boundary: images from
//! `LeesEdwardsBox::image_shift`, the one home of the image rule.

use std::time::Instant;

use cg_engine::bench::Bench;
use cg_model::boundary::LeesEdwardsBox;
use cg_model::cells::pairs_within;
use cg_model::params::{DriveKind, Params};
use glam::DVec3;

/// How particles are put in order before they are cut into clusters.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Order {
    /// Columns over x and z about a cluster's width wide, sorted by y
    /// inside and padded to whole clusters (nbnxm's grid).
    Columns,
    /// Cells at least the list cutoff wide in z-major order (today's
    /// re-sort), particles in the order they come inside a cell.
    Cells,
    /// The same cells, sorted by y inside each.
    CellsByY,
}

/// A packing's particles, folded into its box.
struct Packing {
    b: LeesEdwardsBox,
    pos: Vec<DVec3>,
    vel: Vec<DVec3>,
    radius: Vec<f64>,
}

/// Slots in cluster order: a particle, or padding.
fn slots(p: &Packing, order: Order, pad: usize, cutoff: f64) -> Vec<Option<usize>> {
    let n = p.pos.len();
    let (lx, ly, lz) = (p.b.lx, p.b.ly, p.b.lz);
    let key = |w: f64, l: f64| ((l / w).floor() as usize).max(1);
    match order {
        Order::Columns => {
            let side = (pad as f64 * p.b.volume() / n as f64).cbrt();
            let (nx, nz) = (key(side, lx), key(side, lz));
            let mut cols: Vec<Vec<usize>> = vec![Vec::new(); nx * nz];
            for (i, q) in p.pos.iter().enumerate() {
                let cx = ((q.x / lx * nx as f64) as usize).min(nx - 1);
                let cz = ((q.z / lz * nz as f64) as usize).min(nz - 1);
                cols[cx + nx * cz].push(i);
            }
            let mut out = Vec::new();
            for mut c in cols {
                c.sort_by(|&a, &b| p.pos[a].y.total_cmp(&p.pos[b].y));
                out.extend(c.iter().map(|&i| Some(i)));
                out.resize(out.len().next_multiple_of(pad), None);
            }
            out
        }
        Order::Cells | Order::CellsByY => {
            let (nx, ny, nz) = (key(cutoff, lx), key(cutoff, ly), key(cutoff, lz));
            let cell = |q: DVec3| {
                let c = |v: f64, l: f64, m: usize| ((v / l * m as f64) as usize).min(m - 1);
                c(q.x, lx, nx) + nx * (c(q.y, ly, ny) + ny * c(q.z, lz, nz))
            };
            let mut idx: Vec<usize> = (0..n).collect();
            if order == Order::Cells {
                idx.sort_by_key(|&i| cell(p.pos[i]));
            } else {
                idx.sort_by(|&a, &b| {
                    (cell(p.pos[a]), p.pos[a].y)
                        .partial_cmp(&(cell(p.pos[b]), p.pos[b].y))
                        .unwrap()
                });
            }
            let mut out: Vec<Option<usize>> = idx.into_iter().map(Some).collect();
            out.resize(n.next_multiple_of(pad), None);
            out
        }
    }
}

/// The 27 images of a partner, `(sx, sy, sz)` each in -1..=1.
fn images(b: &LeesEdwardsBox) -> Vec<(DVec3, i32)> {
    let mut v = Vec::with_capacity(27);
    for sz in -1..=1 {
        for sy in -1..=1 {
            for sx in -1..=1 {
                v.push((b.image_shift(sx, sy, sz), sy));
            }
        }
    }
    v
}

/// A half cluster-pair list: `(I, J, image)` for i-clusters of `mi` slots
/// and j-clusters of `mj`, listed when their boxes (the j-cluster's at the
/// image) come within `cutoff` and J holds a slot after I's first, so that
/// every pair of slots `a < b` falls in exactly one listed cluster pair
/// (that of `a`'s i-cluster and `b`'s j-cluster, at `b`'s near image); the
/// kernel masks lanes with `b <= a`.
fn cluster_pairs(
    p: &Packing,
    slots: &[Option<usize>],
    mi: usize,
    mj: usize,
    cutoff: f64,
) -> Vec<(u32, u32, u8)> {
    let bbox = |m: usize| -> Vec<(DVec3, DVec3)> {
        slots
            .chunks(m)
            .map(|c| {
                let mut lo = DVec3::splat(f64::INFINITY);
                let mut hi = DVec3::splat(f64::NEG_INFINITY);
                for &i in c.iter().flatten() {
                    lo = lo.min(p.pos[i]);
                    hi = hi.max(p.pos[i]);
                }
                (lo, hi)
            })
            .collect()
    };
    let (bi, bj) = (bbox(mi), bbox(mj));
    let img = images(&p.b);
    let c2 = cutoff * cutoff;
    let mut list = Vec::new();
    for (ci, &(lo_i, hi_i)) in bi.iter().enumerate() {
        if !lo_i.x.is_finite() {
            continue;
        }
        for (cj, &(lo_j, hi_j)) in bj.iter().enumerate() {
            if cj * mj + mj - 1 <= ci * mi || !lo_j.x.is_finite() {
                continue;
            }
            for (k, &(shift, _)) in img.iter().enumerate() {
                let gap = (lo_j + shift - hi_i)
                    .max(lo_i - (hi_j + shift))
                    .max(DVec3::ZERO);
                if gap.length_squared() < c2 {
                    list.push((ci as u32, cj as u32, k as u8));
                }
            }
        }
    }
    list
}

/// What a cluster-pair list asks per particle: listed cluster pairs, lane
/// evaluations, touching pairs, pairs within the Verlet list's reach
/// `r_i + r_j + skin`.
fn count(
    p: &Packing,
    slots: &[Option<usize>],
    list: &[(u32, u32, u8)],
    mi: usize,
    mj: usize,
    skin: f64,
) -> (f64, f64, u64, u64) {
    let img = images(&p.b);
    let (mut touching, mut listed) = (0u64, 0u64);
    for &(ci, cj, k) in list {
        let shift = img[k as usize].0;
        for a in ci as usize * mi..(ci as usize + 1) * mi {
            let Some(i) = slots[a] else { continue };
            for (b, &sj) in slots.iter().enumerate().skip(cj as usize * mj).take(mj) {
                let Some(j) = sj else { continue };
                if b <= a {
                    continue;
                }
                let r = (p.pos[i] - p.pos[j] - shift).length();
                let reach = p.radius[i] + p.radius[j];
                touching += u64::from(r < reach);
                listed += u64::from(r < reach + skin);
            }
        }
    }
    let n = p.pos.len() as f64;
    (
        list.len() as f64 / n,
        (list.len() * mi * mj) as f64 / n,
        touching,
        listed,
    )
}

/// The slots' data as a kernel reads it, padding far away with radius 0.
struct Soa {
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    vx: Vec<f64>,
    vy: Vec<f64>,
    vz: Vec<f64>,
    r: Vec<f64>,
    /// The slot's index, as f64 so that the lane mask stays in one type.
    slot: Vec<f64>,
}

impl Soa {
    fn new(p: &Packing, slots: &[Option<usize>]) -> Self {
        let far = 1e6;
        let get = |f: &dyn Fn(usize) -> f64, pad: f64| -> Vec<f64> {
            slots.iter().map(|s| s.map_or(pad, f)).collect()
        };
        Self {
            x: get(&|i| p.pos[i].x, far),
            y: get(&|i| p.pos[i].y, far),
            z: get(&|i| p.pos[i].z, far),
            vx: get(&|i| p.vel[i].x, 0.0),
            vy: get(&|i| p.vel[i].y, 0.0),
            vz: get(&|i| p.vel[i].z, 0.0),
            r: get(&|i| p.radius[i], 0.0),
            slot: (0..slots.len()).map(|s| s as f64).collect(),
        }
    }
}

/// What both cluster kernels read: the slots' data, the list, the images
/// (shift and x velocity per image code) and the contact law's `k` and
/// `gamma`.
#[derive(Clone, Copy)]
struct Pairs<'a> {
    s: &'a Soa,
    list: &'a [(u32, u32, u8)],
    shift: &'a [DVec3],
    image_vx: &'a [f64],
    k: f64,
    gamma: f64,
}

/// The `MJ` lanes of j-cluster `c` of one of the slots' arrays.
#[inline(always)]
fn lanes<const MJ: usize>(v: &[f64], c: usize) -> [f64; MJ] {
    v[c * MJ..c * MJ + MJ].try_into().unwrap()
}

/// The linear spring-dashpot forces (`k delta - gamma v_n` along the
/// normal) of every listed cluster pair, added into `f` (x, y, z per slot).
/// Fixed-width lanes over the j-cluster: the i-cluster's forces build up in
/// per-lane accumulators summed in a fixed order, the j-cluster's are
/// written once a cluster pair.
#[inline(never)]
fn cluster_forces<const MI: usize, const MJ: usize>(
    p: &Pairs,
    fx: &mut [f64],
    fy: &mut [f64],
    fz: &mut [f64],
) {
    let Pairs {
        s,
        list,
        shift,
        image_vx,
        k,
        gamma,
    } = *p;
    let lanes = lanes::<MJ>;
    for &(ci, cj, img) in list {
        let (ci, cj) = (ci as usize, cj as usize);
        let sh = shift[img as usize];
        let dvi = image_vx[img as usize];
        let xj = lanes(&s.x, cj).map(|v| v + sh.x);
        let yj = lanes(&s.y, cj).map(|v| v + sh.y);
        let zj = lanes(&s.z, cj).map(|v| v + sh.z);
        let vxj = lanes(&s.vx, cj).map(|v| v + dvi);
        let (vyj, vzj) = (lanes(&s.vy, cj), lanes(&s.vz, cj));
        let (rj, sj) = (lanes(&s.r, cj), lanes(&s.slot, cj));
        let (mut gx, mut gy, mut gz) = ([0.0; MJ], [0.0; MJ], [0.0; MJ]);
        for a in ci * MI..ci * MI + MI {
            let (xi, yi, zi, ri, si) = (s.x[a], s.y[a], s.z[a], s.r[a], s.slot[a]);
            let (vxi, vyi, vzi) = (s.vx[a], s.vy[a], s.vz[a]);
            let (mut hx, mut hy, mut hz) = ([0.0; MJ], [0.0; MJ], [0.0; MJ]);
            for l in 0..MJ {
                let (dx, dy, dz) = (xi - xj[l], yi - yj[l], zi - zj[l]);
                let r2 = dx * dx + dy * dy + dz * dz;
                let reach = ri + rj[l];
                // `&`, not `&&`, and selects, not branches: the lanes
                // vectorise only without control flow
                let on = (r2 < reach * reach) & (sj[l] > si);
                // lanes off take a harmless distance, so nothing is NaN
                let r = if on { r2 } else { 1.0 }.sqrt();
                let inv = 1.0 / r;
                let (nx, ny, nz) = (dx * inv, dy * inv, dz * inv);
                let vn = (vxi - vxj[l]) * nx + (vyi - vyj[l]) * ny + (vzi - vzj[l]) * nz;
                let f = f64::from(u8::from(on)) * (k * (reach - r) - gamma * vn);
                hx[l] = f * nx;
                hy[l] = f * ny;
                hz[l] = f * nz;
            }
            let (mut sx, mut sy, mut sz) = (0.0, 0.0, 0.0);
            for l in 0..MJ {
                sx += hx[l];
                sy += hy[l];
                sz += hz[l];
                gx[l] -= hx[l];
                gy[l] -= hy[l];
                gz[l] -= hz[l];
            }
            fx[a] += sx;
            fy[a] += sy;
            fz[a] += sz;
        }
        for l in 0..MJ {
            fx[cj * MJ + l] += gx[l];
            fy[cj * MJ + l] += gy[l];
            fz[cj * MJ + l] += gz[l];
        }
    }
}

/// The same forces in two passes, as today's pair loop runs: the lanes'
/// squared distances in fixed-width arrays (no square root, no division),
/// the touching pairs kept as (slot, slot, image) in `touching`; then the
/// forces of those pairs alone, one at a time (skipped with
/// `distances_only`: the first pass's cost alone).
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn cluster_two_pass<const MI: usize, const MJ: usize>(
    p: &Pairs,
    fx: &mut [f64],
    fy: &mut [f64],
    fz: &mut [f64],
    touching: &mut Vec<(u32, u32, u8)>,
    distances_only: bool,
) {
    let Pairs {
        s,
        list,
        shift,
        image_vx,
        k,
        gamma,
    } = *p;
    let lanes = lanes::<MJ>;
    touching.clear();
    for &(ci, cj, img) in list {
        let (ci, cj) = (ci as usize, cj as usize);
        let sh = shift[img as usize];
        let xj = lanes(&s.x, cj).map(|v| v + sh.x);
        let yj = lanes(&s.y, cj).map(|v| v + sh.y);
        let zj = lanes(&s.z, cj).map(|v| v + sh.z);
        let (rj, sj) = (lanes(&s.r, cj), lanes(&s.slot, cj));
        for a in ci * MI..ci * MI + MI {
            let (xi, yi, zi, ri, si) = (s.x[a], s.y[a], s.z[a], s.r[a], s.slot[a]);
            let mut on = [false; MJ];
            for l in 0..MJ {
                let (dx, dy, dz) = (xi - xj[l], yi - yj[l], zi - zj[l]);
                let reach = ri + rj[l];
                on[l] = (dx * dx + dy * dy + dz * dz < reach * reach) & (sj[l] > si);
            }
            // a row of lanes touches rarely (a few per cent a lane): one
            // test a row, the compaction only where one does
            if on.iter().any(|&o| o) {
                for (l, &o) in on.iter().enumerate() {
                    if o {
                        touching.push((a as u32, (cj * MJ + l) as u32, img));
                    }
                }
            }
        }
    }
    if distances_only {
        return;
    }
    for &(a, b, img) in touching.iter() {
        let (a, b) = (a as usize, b as usize);
        let sh = shift[img as usize];
        let d = DVec3::new(
            s.x[a] - s.x[b] - sh.x,
            s.y[a] - s.y[b] - sh.y,
            s.z[a] - s.z[b] - sh.z,
        );
        let r = d.length();
        let n = d / r;
        let dv = DVec3::new(
            s.vx[a] - s.vx[b] - image_vx[img as usize],
            s.vy[a] - s.vy[b],
            s.vz[a] - s.vz[b],
        );
        let f = (k * (s.r[a] + s.r[b] - r) - gamma * dv.dot(n)) * n;
        fx[a] += f.x;
        fy[a] += f.y;
        fz[a] += f.z;
        fx[b] -= f.x;
        fy[b] -= f.y;
        fz[b] -= f.z;
    }
}

/// The same forces pair by pair, per particle: the reference.
fn reference_forces(p: &Packing, k: f64, gamma: f64) -> Vec<DVec3> {
    let r_max = p.radius.iter().copied().fold(0.0, f64::max);
    let mut f = vec![DVec3::ZERO; p.pos.len()];
    for (i, j) in pairs_within(&p.b, &p.pos, 2.0 * r_max) {
        let (i, j) = (i as usize, j as usize);
        let im = p.b.minimum_image(p.pos[i] - p.pos[j]);
        let r = im.d.length();
        let reach = p.radius[i] + p.radius[j];
        if r < reach {
            let n = im.d / r;
            let dv = p.vel[i] - p.vel[j] - DVec3::new(p.b.image_velocity(im.shift), 0.0, 0.0);
            let fij = (k * (reach - r) - gamma * dv.dot(n)) * n;
            f[i] += fij;
            f[j] -= fij;
        }
    }
    f
}

/// Which cluster kernel is timed.
#[derive(Clone, Copy, PartialEq)]
enum Kernel {
    /// Every lane's force, masked ([`cluster_forces`]).
    AllLanes,
    /// Distances, then the touching pairs' forces ([`cluster_two_pass`]).
    TwoPass,
    /// The two-pass kernel's first pass alone.
    Distances,
}

/// Kernel time per particle, ns, over `reps` force evaluations, and the
/// largest deviation of its forces (the two-pass kernel's, for
/// [`Kernel::Distances`]) from the reference over the largest reference
/// force.
#[allow(clippy::too_many_arguments)]
fn time_kernel<const MI: usize, const MJ: usize>(
    p: &Packing,
    which: Kernel,
    order: Order,
    skin: f64,
    reps: usize,
    k: f64,
    gamma: f64,
) -> (f64, f64) {
    let r_max = p.radius.iter().copied().fold(0.0, f64::max);
    let cutoff = 2.0 * r_max + skin;
    let sl = slots(p, order, MI.max(MJ), cutoff);
    let list = cluster_pairs(p, &sl, MI, MJ, cutoff);
    let soa = Soa::new(p, &sl);
    let img = images(&p.b);
    let shift: Vec<DVec3> = img.iter().map(|i| i.0).collect();
    let ivx: Vec<f64> = img.iter().map(|i| p.b.image_velocity(i.1)).collect();
    let m = sl.len();
    let (mut fx, mut fy, mut fz) = (vec![0.0; m], vec![0.0; m], vec![0.0; m]);
    let mut touching = Vec::new();
    let pairs = Pairs {
        s: &soa,
        list: &list,
        shift: &shift,
        image_vx: &ivx,
        k,
        gamma,
    };
    let mut kernel = |which: Kernel, fx: &mut [f64], fy: &mut [f64], fz: &mut [f64]| {
        if which == Kernel::AllLanes {
            cluster_forces::<MI, MJ>(&pairs, fx, fy, fz);
        } else {
            let distances_only = which == Kernel::Distances;
            cluster_two_pass::<MI, MJ>(&pairs, fx, fy, fz, &mut touching, distances_only);
        }
    };
    let checked = if which == Kernel::Distances {
        Kernel::TwoPass
    } else {
        which
    };
    kernel(checked, &mut fx, &mut fy, &mut fz);
    let reference = reference_forces(p, k, gamma);
    let scale = reference.iter().map(|f| f.length()).fold(0.0, f64::max);
    let mut worst = 0.0f64;
    for (a, s) in sl.iter().enumerate() {
        if let Some(i) = s {
            worst = worst.max((DVec3::new(fx[a], fy[a], fz[a]) - reference[*i]).length() / scale);
        }
    }
    let t = Instant::now();
    for _ in 0..reps {
        for v in [&mut fx, &mut fy, &mut fz] {
            v.iter_mut().for_each(|f| *f = 0.0);
        }
        kernel(which, &mut fx, &mut fy, &mut fz);
    }
    let ns = 1e9 * t.elapsed().as_secs_f64() / (reps * p.pos.len()) as f64;
    (ns, worst)
}

fn packing(bench: &Bench) -> Packing {
    let s = bench.state();
    let b = s.sim_box;
    Packing {
        b,
        pos: s.particles.pos.iter().map(|&q| b.wrap(q).0).collect(),
        vel: s.particles.vel.clone(),
        radius: s.particles.radius.clone(),
    }
}

/// The `counts REPS` mode, for cachegrind: one packing, today's step and
/// the cluster kernels (two passes 1x4, all lanes 2x2) each over `reps`
/// repeats. Two runs' per-function counts (`cg_annotate`) differ by
/// exactly the difference in repeats of each, the preparation, the
/// warm-up and the checks cancelling: instructions and misses per step,
/// to divide by the listed pairs and lanes it prints.
fn counts(reps: usize) {
    let mut params = Params::default();
    params.system.phi = 0.62;
    params.shear.rate = 0.1;
    // a faster preparation than the paper's (benches/n_scaling.sh's): under
    // cachegrind it is most of the run, and the sheared state is the same
    params.prepare.compress_rate = 0.05;
    params.prepare.relax_time = 5.0;
    let mut bench = Bench::new(&params, 500).expect("the packing prepares");
    let r = bench.time(reps as u64, 1).expect("stable");
    let p = packing(&bench);
    let n = p.pos.len();
    let r_max = p.radius.iter().copied().fold(0.0, f64::max);
    let cutoff = 2.0 * r_max + 0.5;
    println!(
        "today: {reps} steps, {:.3} listed pairs a particle (half), {} list builds",
        r.neighbors_per_particle, r.neighbor_rebuilds
    );
    for (mi, mj) in [(1, 4), (2, 2)] {
        let sl = slots(&p, Order::Columns, mi.max(mj), cutoff);
        let list = cluster_pairs(&p, &sl, mi, mj, cutoff);
        let (pairs, lanes, touching, _) = count(&p, &sl, &list, mi, mj, 0.5);
        println!(
            "{mi}x{mj} columns, skin 0.5: {pairs:.2} cluster pairs, {lanes:.1} lanes, {:.3} touching pairs a particle",
            touching as f64 / n as f64
        );
    }
    let model = params.contact_model();
    let (k, gamma) = (model.stiffness, model.damping);
    let c = Order::Columns;
    time_kernel::<1, 4>(&p, Kernel::TwoPass, c, 0.5, reps, k, gamma);
    time_kernel::<2, 2>(&p, Kernel::AllLanes, c, 0.5, reps, k, gamma);
}

fn main() {
    // `cargo bench` passes `--bench`; `counts` picks the cachegrind mode,
    // any other argument is ignored
    let args: Vec<String> = std::env::args().collect();
    if let Some(k) = args.iter().position(|a| a == "counts") {
        let reps = args
            .get(k + 1)
            .and_then(|r| r.parse().ok())
            .expect("counts REPS: the repeats, a whole number");
        counts(reps);
        return;
    }
    let cases = [
        (
            "phi 0.62, rate 0.1 (cg bench's default)",
            0.62,
            0.1,
            DriveKind::Boundary,
        ),
        ("phi 0.55, rate 0.01", 0.55, 0.01, DriveKind::Boundary),
    ];
    for (name, phi, rate, drive) in cases {
        let mut params = Params::default();
        params.system.phi = phi;
        params.shear.rate = rate;
        params.shear.drive = drive;
        let mut bench = Bench::new(&params, 2000).expect("the packing prepares");
        let p = packing(&bench);
        let n = p.pos.len();
        let r_max = p.radius.iter().copied().fold(0.0, f64::max);
        let all_touching = pairs_within(&p.b, &p.pos, 2.0 * r_max)
            .iter()
            .filter(|&&(i, j)| {
                let d = p.b.minimum_image(p.pos[i as usize] - p.pos[j as usize]).d;
                d.length() < p.radius[i as usize] + p.radius[j as usize]
            })
            .count() as u64;
        println!(
            "\n## {name}, N = {n}: {:.3} touching pairs a particle (half)",
            all_touching as f64 / n as f64
        );
        println!(
            "\n| order | i x j | skin | cluster pairs / particle | lanes / particle | Verlet pairs / particle | useful (touching / lanes) |"
        );
        println!("|---|---|---|---|---|---|---|");
        for skin in [0.2, 0.5, 0.8] {
            let cutoff = 2.0 * r_max + skin;
            for order in [Order::Columns, Order::Cells, Order::CellsByY] {
                for (mi, mj) in [(1, 4), (2, 2), (4, 2), (2, 4), (4, 4), (8, 4), (8, 8)] {
                    let sl = slots(&p, order, mi.max(mj), cutoff);
                    let list = cluster_pairs(&p, &sl, mi, mj, cutoff);
                    let (pairs, lanes, touching, listed) = count(&p, &sl, &list, mi, mj, skin);
                    // every touching pair is in the list exactly once
                    assert_eq!(touching, all_touching, "{order:?} {mi}x{mj} skin {skin}");
                    println!(
                        "| {order:?} | {mi}x{mj} | {skin} | {pairs:.2} | {lanes:.1} | {:.2} | {:.3} |",
                        listed as f64 / n as f64,
                        touching as f64 / n as f64 / lanes
                    );
                }
            }
        }
        let model = params.contact_model();
        let (k, gamma) = (model.stiffness, model.damping);
        let steps = 300;
        println!(
            "\n| round | today's narrow phase | all lanes 2x2 | 4x2 | 4x4 | two passes 1x4 | 2x2 | 4x2 | 4x4 | first pass alone 1x4 | 2x2 | 4x4 |"
        );
        println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
        for round in 1..=3 {
            let r = bench.time(steps, 1).expect("stable");
            let today = 1e9 * r.stage_seconds[2] / (n as f64 * steps as f64);
            let p = packing(&bench);
            let reps = steps as usize;
            let c = Order::Columns;
            let mut cells = Vec::new();
            for (ns, worst) in [
                time_kernel::<2, 2>(&p, Kernel::AllLanes, c, 0.5, reps, k, gamma),
                time_kernel::<4, 2>(&p, Kernel::AllLanes, c, 0.5, reps, k, gamma),
                time_kernel::<4, 4>(&p, Kernel::AllLanes, c, 0.5, reps, k, gamma),
                time_kernel::<1, 4>(&p, Kernel::TwoPass, c, 0.5, reps, k, gamma),
                time_kernel::<2, 2>(&p, Kernel::TwoPass, c, 0.5, reps, k, gamma),
                time_kernel::<4, 2>(&p, Kernel::TwoPass, c, 0.5, reps, k, gamma),
                time_kernel::<4, 4>(&p, Kernel::TwoPass, c, 0.5, reps, k, gamma),
                time_kernel::<1, 4>(&p, Kernel::Distances, c, 0.5, reps, k, gamma),
                time_kernel::<2, 2>(&p, Kernel::Distances, c, 0.5, reps, k, gamma),
                time_kernel::<4, 4>(&p, Kernel::Distances, c, 0.5, reps, k, gamma),
            ] {
                // the kernels sum the same pair forces in another order:
                // rounding of a few terms of the largest force
                assert!(
                    worst < 1e-12,
                    "a cluster kernel's forces differ by {worst:e}"
                );
                cells.push(format!("{ns:.1}"));
            }
            println!("| {round} | {today:.1} | {} |", cells.join(" | "));
        }
    }
}
