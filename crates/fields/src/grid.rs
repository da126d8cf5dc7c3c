//! Full 3D grids: point values of the coarse-grained fields at the centres of
//! an `nx x ny x nz` lattice over the box, with the 3D kernel.
//!
//! Images: periodic in x and z; across y the Lees-Edwards image of a
//! particle sits `shift * offset` along x and moves `shift * shear_rate * ly`
//! faster. Contacts contribute along their branch vectors by Gauss-Legendre
//! quadrature (no closed form exists in 3D); the number of nodes grows with
//! the branch length so that nodes are at most a quarter cutoff apart, which
//! the tests bound against a far finer quadrature. As in the profiles, the
//! kinetic stress uses fluctuations about the local linear fit of the
//! velocity along y, so simple shear does not inflate the temperature.

use cg_format::read::{ContactSnapshot, Snapshot};
use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::error::FieldsError;
use crate::kernel::Kernel;
use crate::profile::{Sym, linear_fit, outer};
use cg_model::state::sphere_volume;

/// Gauss-Legendre nodes and weights on [0, 1], for 4 nodes.
const GL4: [(f64, f64); 4] = [
    (0.069_431_844_202_973_71, 0.173_927_422_568_726_93),
    (0.330_009_478_207_571_87, 0.326_072_577_431_273_07),
    (0.669_990_521_792_428_1, 0.326_072_577_431_273_07),
    (0.930_568_155_797_026_3, 0.173_927_422_568_726_93),
];

/// A grid request.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GridSpec {
    /// The kernel.
    pub kernel: Kernel,
    /// Points along x, y, z.
    pub n: [usize; 3],
}

/// Coarse-grained fields at grid points (index `ix + nx (iy + ny iz)`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Grid {
    /// Points along x, y, z.
    pub n: [usize; 3],
    /// Grid spacing along x, y, z.
    pub spacing: [f64; 3],
    /// Mass density.
    pub density: Vec<f64>,
    /// Velocity `j / rho`.
    pub velocity: Vec<DVec3>,
    /// Kinetic stress.
    pub kinetic: Vec<Sym>,
    /// Contact stress.
    pub contact: Vec<Sym>,
}

/// The grid of one snapshot: points, spacing, the kernel and its cutoff,
/// and how many y images of the box the cutoff reaches.
struct Layout {
    n: [usize; 3],
    h: [f64; 3],
    kernel: Kernel,
    reach: i32,
    sim_box: cg_model::LeesEdwardsBox,
}

impl Layout {
    /// Every particle image within the cutoff of a grid point: calls
    /// `f(index, d, w, v)` with `d` from the image to the point, `w` the
    /// image's kernel-weighted mass and `v` its velocity (the image's own,
    /// the Lees-Edwards image velocity added).
    fn particles(
        &self,
        snap: &Snapshot,
        mass: &[f64],
        mut f: impl FnMut(usize, DVec3, f64, DVec3),
    ) {
        let b = &self.sim_box;
        for i in 0..snap.pos.len() {
            for s in -self.reach..=self.reach {
                let p = snap.pos[i] + b.image_shift(0, s, 0);
                let v = snap.vel[i] + DVec3::new(b.image_velocity(s), 0.0, 0.0);
                self.near(p, |idx, d| {
                    f(idx, d, mass[i] * self.kernel.w3(d.length()), v)
                });
            }
        }
    }

    /// The contact stress on the grid: each contact's `f (x) b` spread
    /// along its branch by Gauss-Legendre quadrature, on panels no longer
    /// than a quarter of the cutoff.
    fn contact_stress(
        &self,
        snap: &Snapshot,
        c: &ContactSnapshot,
    ) -> Result<Vec<Sym>, FieldsError> {
        let (b, k) = (&self.sim_box, &self.kernel);
        let mut contact = vec![[0.0; 6]; self.n[0] * self.n[1] * self.n[2]];
        let mut slot = std::collections::HashMap::with_capacity(snap.id.len());
        for (k, &id) in snap.id.iter().enumerate() {
            slot.insert(id, k);
        }
        for q in 0..c.i.len() {
            let si = *slot.get(&c.i[q]).ok_or_else(|| {
                FieldsError::Mismatch(format!(
                    "contact of particle {} at step {}, which the snapshot lacks",
                    c.i[q], c.step
                ))
            })?;
            let fb = outer(c.force[q], c.branch[q]);
            let panels = ((4.0 * c.branch[q].length() / k.cutoff).ceil() as usize).max(1);
            for pan in 0..panels {
                for (x, wq) in GL4 {
                    let t = (pan as f64 + x) / panels as f64;
                    let point = snap.pos[si] - t * c.branch[q];
                    let weight = wq / panels as f64;
                    for s in -self.reach..=self.reach {
                        self.near(point + b.image_shift(0, s, 0), |idx, d| {
                            let w = weight * k.w3(d.length());
                            for r in 0..6 {
                                contact[idx][r] += w * fb[r];
                            }
                        });
                    }
                }
            }
        }
        Ok(contact)
    }

    /// Grid points within the cutoff of `p` (x and z periodic, y not: the
    /// caller passes each y image): calls `f(index, distance_vector)`.
    fn near(&self, p: DVec3, mut f: impl FnMut(usize, DVec3)) {
        let [nx, ny, nz] = self.n;
        let [hx, hy, hz] = self.h;
        let c = self.kernel.cutoff;
        let range =
            |v: f64, h: f64| ((v - c) / h - 0.5).ceil() as i64..=((v + c) / h - 0.5).floor() as i64;
        for iy in range(p.y, hy) {
            if iy < 0 || iy >= ny as i64 {
                continue;
            }
            let gy = (iy as f64 + 0.5) * hy;
            for iz in range(p.z, hz) {
                let gz = (iz as f64 + 0.5) * hz;
                for ix in range(p.x, hx) {
                    let gx = (ix as f64 + 0.5) * hx;
                    let d = DVec3::new(gx, gy, gz) - p;
                    if d.length_squared() < c * c {
                        let idx = ix.rem_euclid(nx as i64) as usize
                            + nx * (iy as usize + ny * iz.rem_euclid(nz as i64) as usize);
                        f(idx, d);
                    }
                }
            }
        }
    }
}

/// Coarse-grain one snapshot onto a 3D grid.
pub fn snapshot_grid(
    spec: &GridSpec,
    snap: &Snapshot,
    contacts: Option<&ContactSnapshot>,
    density: f64,
) -> Result<Grid, FieldsError> {
    let b = snap.sim_box;
    let k = &spec.kernel;
    if spec.n.contains(&0) {
        return Err(FieldsError::Invalid(
            "a grid needs at least one point along each side".into(),
        ));
    }
    if k.width > 0.5 * b.min_side() {
        return Err(FieldsError::Invalid(format!(
            "kernel width {} exceeds half the smallest box side {:.3}; choose a smaller width",
            k.width,
            0.5 * b.min_side()
        )));
    }
    let reach = 1 + (k.cutoff / b.ly).floor() as i32;
    let n = spec.n;
    let cells = n[0] * n[1] * n[2];
    let lay = Layout {
        n,
        h: [b.lx / n[0] as f64, b.ly / n[1] as f64, b.lz / n[2] as f64],
        kernel: *k,
        reach,
        sim_box: b,
    };
    let mass: Vec<f64> = snap
        .radius
        .iter()
        .map(|&r| density * sphere_volume(r))
        .collect();
    let (mut m0, mut s1, mut s2) = (vec![0.0; cells], vec![0.0; cells], vec![0.0; cells]);
    let (mut t0, mut t1) = (vec![DVec3::ZERO; cells], vec![DVec3::ZERO; cells]);
    lay.particles(snap, &mass, |idx, d, w, v| {
        // d points from the particle to the grid point: the particle sits
        // at -d.y relative to the point
        m0[idx] += w;
        s1[idx] -= w * d.y;
        s2[idx] += w * d.y * d.y;
        t0[idx] += w * v;
        t1[idx] -= w * d.y * v;
    });
    let fit: Vec<(DVec3, DVec3)> = (0..cells)
        .map(|c| linear_fit(m0[c], s1[c], s2[c], t0[c], t1[c]))
        .collect();
    let mut kinetic = vec![[0.0; 6]; cells];
    lay.particles(snap, &mass, |idx, d, w, v| {
        let (v0, g) = fit[idx];
        let c = v - v0 + g * d.y;
        let o = outer(c, c);
        for q in 0..6 {
            kinetic[idx][q] += w * o[q];
        }
    });
    let contact = match contacts {
        Some(c) => lay.contact_stress(snap, c)?,
        None => vec![[0.0; 6]; cells],
    };
    Ok(Grid {
        n,
        spacing: lay.h,
        velocity: (0..cells)
            .map(|c| {
                if m0[c] > 0.0 {
                    t0[c] / m0[c]
                } else {
                    DVec3::ZERO
                }
            })
            .collect(),
        density: m0,
        kinetic,
        contact,
    })
}
