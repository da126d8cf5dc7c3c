//! One-dimensional profiles along y (averaged over x and z), the default
//! geometry for simple shear.
//!
//! The profile is a set of `N` equal bins spanning `[0, ly)`; each value is
//! the *exact average of the coarse-grained field over its bin*, computed
//! from the kernel's antiderivatives. So the bins integrate the fields
//! exactly: total mass and the y-average of the contact stress come out equal
//! to the particles' mass and the global virial stress to round-off, for
//! every kernel and width. With bins much narrower than the kernel the
//! values are the point values MercuryCG reports.
//!
//! Periodic images along y are Lees-Edwards images: a particle near the top
//! also contributes below the bottom, with its velocity shifted by
//! `-shear_rate * ly`, so a homogeneous shear flow gives a straight velocity
//! profile right up to both ends.
//!
//! The kinetic stress (and the temperature) use each particle's fluctuation
//! about the *local linear fit* of the velocity in each bin: the kernel
//! weighted least-squares line through the particles' velocities. A linear
//! flow is fitted exactly, so the mean shear across the kernel does not
//! inflate the temperature (MercuryCG's fluctuation about the bin's own mean
//! velocity adds about `rho (shear_rate s)^2` for a kernel of standard
//! deviation `s`); the fit's slope is the local shear rate. The alternative
//! of fluctuations about the imposed profile is available
//! ([`Fluctuation::Imposed`]) and matches the simulator's series.

use cg_format::read::{ContactSnapshot, Snapshot};
use cg_model::state::sphere_volume;
use glam::DVec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::FieldsError;
use crate::kernel::Kernel;
use crate::tensor::Sym3;

/// What the kinetic stress measures fluctuations against.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Fluctuation {
    /// The local linear fit of the coarse-grained velocity (default).
    Local,
    /// The imposed profile `shear_rate (y - ly/2)`.
    Imposed,
}

/// How to coarse-grain.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ProfileSpec {
    /// The kernel.
    pub kernel: Kernel,
    /// Number of bins along y.
    pub points: usize,
    /// Reference for the velocity fluctuations.
    pub fluctuation: Fluctuation,
}

/// A symmetric tensor `[xx, yy, zz, xy, xz, yz]`.
pub use cg_model::observe::Sym;
pub(crate) use cg_model::observe::outer;

/// Coarse-grained fields on the bins along y, for one snapshot or averaged
/// over a window of snapshots. Densities are per unit volume.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Profile {
    /// Bin centres, length units.
    pub y: Vec<f64>,
    /// Strain of the first snapshot in the window.
    pub strain_from: f64,
    /// Strain of the last snapshot in the window.
    pub strain_to: f64,
    /// Snapshots averaged.
    pub snapshots: usize,
    /// Mass density, mass/length^3.
    pub density: Vec<f64>,
    /// Solid volume fraction.
    pub volume_fraction: Vec<f64>,
    /// Momentum density `j = sum m v W`, mass/(length^2 time).
    pub momentum: Vec<DVec3>,
    /// Velocity: the intercept of the local linear fit, length/time. It
    /// equals `j / rho` wherever the density is uniform across the kernel
    /// and, unlike `j / rho`, reproduces a linear profile exactly even where
    /// particles sit unevenly (layers) within the kernel.
    pub velocity: Vec<DVec3>,
    /// Local shear rate `d V_x / d y` (slope of the local fit), 1/time.
    pub shear_rate: Vec<f64>,
    /// Kinetic stress, stress units.
    pub kinetic: Vec<Sym>,
    /// Contact stress, stress units.
    pub contact: Vec<Sym>,
    /// Contacts per unit volume, 1/length^3: each contact spread along its
    /// branch vector as its stress is.
    pub contact_density: Vec<f64>,
    /// The fabric's density `sum n n W`, 1/length^3 (`n` the unit branch
    /// vector): [`Self::fabric`] is it over `contact_density`.
    pub fabric_moment: Vec<Sym>,
}

impl Profile {
    /// The contact fabric `R = <n n>` in bin `k`, weighted as the contact
    /// stress is; None where no contact reaches the bin.
    pub fn fabric(&self, k: usize) -> Option<Sym3> {
        let c = self.contact_density[k];
        (c > 0.0).then(|| Sym3(self.fabric_moment[k].map(|x| x / c)))
    }

    /// Total stress in bin `k`.
    pub fn stress(&self, k: usize) -> Sym {
        std::array::from_fn(|c| self.kinetic[k][c] + self.contact[k][c])
    }

    /// Pressure `tr(sigma)/3` in bin `k`.
    pub fn pressure(&self, k: usize) -> f64 {
        let s = self.stress(k);
        (s[0] + s[1] + s[2]) / 3.0
    }

    /// Shear stress `-sigma_xy` in bin `k`.
    pub fn shear_stress(&self, k: usize) -> f64 {
        -self.stress(k)[3]
    }

    /// Granular temperature `tr(sigma_kin) / (3 rho)` in bin `k`.
    pub fn temperature(&self, k: usize) -> f64 {
        let s = self.kinetic[k];
        if self.density[k] > 0.0 {
            (s[0] + s[1] + s[2]) / (3.0 * self.density[k])
        } else {
            0.0
        }
    }

    /// The y-average of a per-bin quantity.
    pub fn mean(values: impl Iterator<Item = f64>, n: usize) -> f64 {
        values.sum::<f64>() / n as f64
    }
}

/// Per-bin accumulators of one snapshot.
#[derive(Clone)]
struct Acc {
    mass: Vec<f64>,
    volume: Vec<f64>,
    momentum: Vec<DVec3>,
    // weighted least-squares moments about the bin centre
    s1: Vec<f64>,
    s2: Vec<f64>,
    t1: Vec<DVec3>,
    kinetic: Vec<Sym>,
    contact: Vec<Sym>,
    contacts: Vec<f64>,
    fabric: Vec<Sym>,
}

impl Acc {
    fn new(n: usize) -> Self {
        Self {
            mass: vec![0.0; n],
            volume: vec![0.0; n],
            momentum: vec![DVec3::ZERO; n],
            s1: vec![0.0; n],
            s2: vec![0.0; n],
            t1: vec![DVec3::ZERO; n],
            kinetic: vec![[0.0; 6]; n],
            contact: vec![[0.0; 6]; n],
            contacts: vec![0.0; n],
            fabric: vec![[0.0; 6]; n],
        }
    }
}

fn add_scaled(acc: &mut Sym, t: &Sym, w: f64) {
    for k in 0..6 {
        acc[k] += w * t[k];
    }
}

/// The weighted least-squares line `V(y') = V0 + G (y' - y)` from the
/// moments `s0 = sum w`, `s1 = sum w d`, `s2 = sum w d^2`, `t0 = sum w v`,
/// `t1 = sum w d v` of the offsets `d` from `y`: returns `(V0, G)`, with no
/// slope when the weights sit at one height (a single particle).
pub(crate) fn linear_fit(s0: f64, s1: f64, s2: f64, t0: DVec3, t1: DVec3) -> (DVec3, DVec3) {
    let det = s0 * s2 - s1 * s1;
    if s0 <= 0.0 {
        (DVec3::ZERO, DVec3::ZERO)
    } else if det <= 1e-12 * s0 * s2.max(f64::MIN_POSITIVE) {
        (t0 / s0, DVec3::ZERO)
    } else {
        ((s2 * t0 - s1 * t1) / det, (s0 * t1 - s1 * t0) / det)
    }
}

/// The bins a kernel centred at `lo..=hi` (in y, possibly outside the box)
/// reaches, with the bin averages of the kernel: calls `f(bin, weight)`.
fn for_each_bin(
    kernel: &Kernel,
    n: usize,
    dy: f64,
    lo: f64,
    hi: f64,
    mut weight: impl FnMut(f64, f64) -> f64,
    mut f: impl FnMut(usize, f64),
) {
    let c = kernel.cutoff;
    let first = (((lo - c) / dy).floor().max(0.0)) as usize;
    let last = (((hi + c) / dy).floor() as i64).min(n as i64 - 1);
    if last < first as i64 {
        return;
    }
    for k in first..=last as usize {
        let w = weight(k as f64 * dy, (k + 1) as f64 * dy);
        if w != 0.0 {
            f(k, w);
        }
    }
}

/// Call `f(i, y, v, bin, w)` for every particle `i` of `snap` at each of
/// its y `images` (height `y` and velocity `v` there, length and velocity
/// units) and every bin to which the kernel gives it weight `w`.
fn for_each_particle_bin(
    kernel: &Kernel,
    snap: &Snapshot,
    images: &[i32],
    n: usize,
    dy: f64,
    mut f: impl FnMut(usize, f64, DVec3, usize, f64),
) {
    let b = snap.sim_box;
    for i in 0..snap.pos.len() {
        for &s in images {
            let y = snap.pos[i].y + b.image_shift(0, s, 0).y;
            let v = snap.vel[i] + DVec3::new(b.image_velocity(s), 0.0, 0.0);
            for_each_bin(
                kernel,
                n,
                dy,
                y,
                y,
                |lo, hi| kernel.bin_average(y, lo, hi),
                |bin, w| f(i, y, v, bin, w),
            );
        }
    }
}

/// Coarse-grain one snapshot (with its contacts, if any) into a profile.
/// `density` is the particle material density (to turn radii into masses).
pub fn snapshot_profile(
    spec: &ProfileSpec,
    snap: &Snapshot,
    contacts: Option<&ContactSnapshot>,
    density: f64,
) -> Result<Profile, FieldsError> {
    let b = snap.sim_box;
    let n = spec.points;
    check(spec, b.ly)?;
    let dy = b.ly / n as f64;
    let area = b.lx * b.lz;
    let k = &spec.kernel;
    let volume: Vec<f64> = snap.radius.iter().map(|&r| sphere_volume(r)).collect();
    let mass: Vec<f64> = volume.iter().map(|&v| density * v).collect();
    let mut acc = Acc::new(n);
    // enough y images for the kernel to wrap the box (wide kernels reach
    // more than one box height)
    let reach = 1 + (k.cutoff / b.ly).floor() as i32;
    let images: Vec<i32> = (-reach..=reach).collect();
    // pass 1: mass, volume, momentum and the moments of the local fit
    for_each_particle_bin(k, snap, &images, n, dy, |i, y, v, bin, w| {
        let mw = mass[i] * w;
        let d = y - (bin as f64 + 0.5) * dy;
        acc.mass[bin] += mw;
        acc.volume[bin] += volume[i] * w;
        acc.momentum[bin] += mw * v;
        acc.s1[bin] += mw * d;
        acc.s2[bin] += mw * d * d;
        acc.t1[bin] += mw * d * v;
    });
    // the local linear fit V(y') = V0 + G (y' - y_bin) of each bin
    let fit: Vec<(DVec3, DVec3)> = (0..n)
        .map(|bin| {
            linear_fit(
                acc.mass[bin],
                acc.s1[bin],
                acc.s2[bin],
                acc.momentum[bin],
                acc.t1[bin],
            )
        })
        .collect();
    // pass 2: kinetic stress from the fluctuations
    for_each_particle_bin(k, snap, &images, n, dy, |i, y, v, bin, w| {
        let c = match spec.fluctuation {
            Fluctuation::Local => {
                let (v0, g) = fit[bin];
                v - v0 - g * (y - (bin as f64 + 0.5) * dy)
            }
            Fluctuation::Imposed => {
                snap.vel[i] - DVec3::new(b.stream_velocity(snap.pos[i].y), 0.0, 0.0)
            }
        };
        add_scaled(&mut acc.kinetic[bin], &outer(c, c), mass[i] * w);
    });
    if let Some(c) = contacts {
        add_contacts(&mut acc, k, snap, c, &images, dy)?;
    }
    let inv_vol = 1.0 / area;
    Ok(Profile {
        y: (0..n).map(|k| (k as f64 + 0.5) * dy).collect(),
        strain_from: snap.strain,
        strain_to: snap.strain,
        snapshots: 1,
        momentum: acc.momentum.iter().map(|j| *j * inv_vol).collect(),
        velocity: fit.iter().map(|(v0, _)| *v0).collect(),
        shear_rate: fit.iter().map(|(_, g)| g.x).collect(),
        density: acc.mass.iter().map(|m| m * inv_vol).collect(),
        volume_fraction: acc.volume.iter().map(|v| v * inv_vol).collect(),
        kinetic: acc.kinetic.iter().map(|s| s.map(|x| x * inv_vol)).collect(),
        contact: acc.contact.iter().map(|s| s.map(|x| x * inv_vol)).collect(),
        contact_density: acc.contacts.iter().map(|c| c * inv_vol).collect(),
        fabric_moment: acc.fabric.iter().map(|s| s.map(|x| x * inv_vol)).collect(),
    })
}

/// The contact stress, count and fabric of `c` into `acc` (one entry a
/// bin of height `dy`): the line integral of the kernel along each branch
/// vector, at each y image in `images`.
fn add_contacts(
    acc: &mut Acc,
    k: &Kernel,
    snap: &Snapshot,
    c: &ContactSnapshot,
    images: &[i32],
    dy: f64,
) -> Result<(), FieldsError> {
    let b = snap.sim_box;
    let n = acc.contact.len();
    let mut slot = vec![usize::MAX; snap.id.iter().copied().max().map_or(0, |m| m as usize + 1)];
    for (k, &id) in snap.id.iter().enumerate() {
        slot[id as usize] = k;
    }
    for q in 0..c.i.len() {
        let si = *slot.get(c.i[q] as usize).unwrap_or(&usize::MAX);
        if si == usize::MAX {
            return Err(FieldsError::Mismatch(format!(
                "contact of particle {} at step {}, which the snapshot lacks",
                c.i[q], c.step
            )));
        }
        let fb = outer(c.force[q], c.branch[q]);
        let unit = c.branch[q].normalize_or_zero();
        let nn = outer(unit, unit);
        let top = snap.pos[si].y;
        let bottom = top - c.branch[q].y;
        for &s in images {
            let shift = b.image_shift(0, s, 0).y;
            let (a, e) = (bottom + shift, top + shift);
            for_each_bin(
                k,
                n,
                dy,
                a.min(e),
                a.max(e),
                |lo, hi| k.bin_average_segment(a, e, lo, hi),
                |bin, w| {
                    add_scaled(&mut acc.contact[bin], &fb, w);
                    acc.contacts[bin] += w;
                    add_scaled(&mut acc.fabric[bin], &nn, w);
                },
            );
        }
    }
    Ok(())
}

fn check(spec: &ProfileSpec, ly: f64) -> Result<(), FieldsError> {
    let w = spec.kernel.width;
    if !(w > 0.0 && w.is_finite()) {
        return Err(FieldsError::Invalid(format!(
            "kernel width {w} must be a positive number"
        )));
    }
    if w > 0.5 * ly {
        return Err(FieldsError::Invalid(format!(
            "kernel width {w} exceeds half the box height {:.3}: such a kernel averages the whole box; choose a smaller --width",
            0.5 * ly
        )));
    }
    if spec.points == 0 {
        return Err(FieldsError::Invalid(
            "the profile needs at least one point".into(),
        ));
    }
    Ok(())
}

/// Average per-snapshot profiles (on the same bins) into one: densities,
/// stresses and the fabric moment with equal weight per snapshot (so the
/// window's fabric is weighted by contact), the velocity mass-weighted
/// (`<j> / <rho>`), the shear rate mass-weighted.
pub fn average(profiles: &[Profile]) -> Result<Profile, FieldsError> {
    let first = profiles
        .first()
        .ok_or_else(|| FieldsError::Invalid("no profile to average".into()))?;
    let n = first.y.len();
    let m = profiles.len() as f64;
    let mut out = Profile {
        y: first.y.clone(),
        strain_from: first.strain_from,
        strain_to: profiles.last().map_or(first.strain_to, |p| p.strain_to),
        snapshots: profiles.iter().map(|p| p.snapshots).sum(),
        density: vec![0.0; n],
        volume_fraction: vec![0.0; n],
        momentum: vec![DVec3::ZERO; n],
        velocity: vec![DVec3::ZERO; n],
        shear_rate: vec![0.0; n],
        kinetic: vec![[0.0; 6]; n],
        contact: vec![[0.0; 6]; n],
        contact_density: vec![0.0; n],
        fabric_moment: vec![[0.0; 6]; n],
    };
    for p in profiles {
        if p.y.len() != n {
            return Err(FieldsError::Invalid(
                "profiles on different bins cannot be averaged".into(),
            ));
        }
        for k in 0..n {
            out.density[k] += p.density[k] / m;
            out.volume_fraction[k] += p.volume_fraction[k] / m;
            out.momentum[k] += p.momentum[k] / m;
            out.velocity[k] += p.density[k] * p.velocity[k] / m;
            out.shear_rate[k] += p.density[k] * p.shear_rate[k] / m;
            add_scaled(&mut out.kinetic[k], &p.kinetic[k], 1.0 / m);
            add_scaled(&mut out.contact[k], &p.contact[k], 1.0 / m);
            out.contact_density[k] += p.contact_density[k] / m;
            add_scaled(&mut out.fabric_moment[k], &p.fabric_moment[k], 1.0 / m);
        }
    }
    for k in 0..n {
        if out.density[k] > 0.0 {
            out.velocity[k] /= out.density[k];
            out.shear_rate[k] /= out.density[k];
        }
    }
    Ok(out)
}

/// Profiles of many snapshots, in parallel. `contacts` is matched to the
/// snapshots by step (a snapshot without contacts has none).
pub fn profiles(
    spec: &ProfileSpec,
    snaps: &[Snapshot],
    contacts: &[ContactSnapshot],
    density: f64,
) -> Result<Vec<Profile>, FieldsError> {
    snaps
        .par_iter()
        .map(|s| {
            let c = contacts.iter().find(|c| c.step == s.step);
            snapshot_profile(spec, s, c, density)
        })
        .collect()
}
