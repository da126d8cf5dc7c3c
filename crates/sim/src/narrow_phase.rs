//! Narrow phase: contact detection on the listed pairs and the pair forces,
//! with the contact part of the stress on request.
//!
//! Each particle sums the forces from its own list entries (a full list), so
//! every particle's force is written by one thread only and summed in list
//! order: no locks, no atomics, and a trajectory that does not depend on the
//! thread count. The price is evaluating each pair twice; the pair force is
//! exactly antisymmetric (see `LeesEdwardsBox::minimum_image`), so momentum
//! is still conserved to round-off.

use glam::DVec3;
use rayon::prelude::*;

use crate::boundary::LeesEdwardsBox;
use crate::broad_phase::NeighborList;
use crate::contact::ContactModel;

/// Particles per parallel work item; fixed so that the partial sums of the
/// observables are combined in the same order whatever the thread count.
const CHUNK: usize = 256;

/// One touching pair as the narrow phase sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairContact {
    /// Force on `i` by `j`, force units.
    pub force: DVec3,
    /// Branch vector from `j`'s image to `i`, length units.
    pub branch: DVec3,
    /// Overlap `r_i + r_j - |branch|`, length units.
    pub overlap: f64,
    /// Normal force magnitude (positive repulsive), force units.
    pub normal_force: f64,
}

/// What a force evaluation saw, summed over pairs (each pair once).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ForceSummary {
    /// Largest overlap, length units.
    pub max_overlap: f64,
    /// Contacts (touching pairs). Counted only when observing.
    pub contacts: u64,
    /// `sum f_ij (x) b_ij` over contacts, `[xx, yy, zz, xy, xz, yz]`, force
    /// length (divide by the volume for a stress). Only when observing.
    pub virial: [f64; 6],
    /// Elastic energy stored in the contacts. Only when observing.
    pub elastic_energy: f64,
}

/// The inputs of a force evaluation, borrowed from the state and scratch.
pub struct PairInputs<'a> {
    /// The box (its offset sets the images).
    pub sim_box: &'a LeesEdwardsBox,
    /// Radii.
    pub radius: &'a [f64],
    /// Positions.
    pub pos: &'a [DVec3],
    /// Velocities the dashpot uses (see `Drive::contact_velocity`).
    pub vel: &'a [DVec3],
    /// x velocity of the image one box up, as the dashpot sees it.
    pub image_velocity: f64,
    /// 1 / mass.
    pub inv_mass: &'a [f64],
}

impl PairInputs<'_> {
    /// The contact between slots `i` and `j`, if they touch.
    #[inline(always)]
    pub fn contact<C: ContactModel>(&self, model: &C, i: usize, j: usize) -> Option<PairContact> {
        let im = self.sim_box.minimum_image(self.pos[i] - self.pos[j]);
        let r2 = im.d.length_squared();
        let reach = self.radius[i] + self.radius[j];
        if r2 >= reach * reach {
            return None;
        }
        let r = r2.sqrt();
        let normal = im.d / r;
        let dv = self.vel[i]
            - self.vel[j]
            - DVec3::new(f64::from(im.shift) * self.image_velocity, 0.0, 0.0);
        let overlap = reach - r;
        let fn_ = model.normal_force(overlap, dv.dot(normal));
        Some(PairContact {
            force: fn_ * normal,
            branch: im.d,
            overlap,
            normal_force: fn_,
        })
    }
}

/// Compute the acceleration of every particle from its contacts, and add the
/// drag `-drag * fluct[i]` (pass `drag = 0` for none).
pub fn accelerations<C: ContactModel>(
    model: &C,
    input: &PairInputs<'_>,
    list: &NeighborList,
    drag: f64,
    fluct: &[DVec3],
    acc: &mut [DVec3],
    observe: bool,
) -> ForceSummary {
    let partial: Vec<ForceSummary> = acc
        .par_chunks_mut(CHUNK)
        .enumerate()
        .map(|(c, chunk)| {
            let mut s = ForceSummary::default();
            for (k, a) in chunk.iter_mut().enumerate() {
                let i = c * CHUNK + k;
                let mut f = DVec3::ZERO;
                for &j in list.neighbors(i) {
                    if let Some(pc) = input.contact(model, i, j as usize) {
                        f += pc.force;
                        s.max_overlap = s.max_overlap.max(pc.overlap);
                        if observe {
                            // each pair is met twice, once from each side
                            let (fv, b) = (0.5 * pc.force, pc.branch);
                            s.virial[0] += fv.x * b.x;
                            s.virial[1] += fv.y * b.y;
                            s.virial[2] += fv.z * b.z;
                            s.virial[3] += fv.x * b.y;
                            s.virial[4] += fv.x * b.z;
                            s.virial[5] += fv.y * b.z;
                            s.elastic_energy += 0.5 * model.elastic_energy(pc.overlap);
                            s.contacts += 1;
                        }
                    }
                }
                *a = f * input.inv_mass[i] - drag * fluct[i];
            }
            s
        })
        .collect();
    let mut total = ForceSummary::default();
    for s in partial {
        total.max_overlap = total.max_overlap.max(s.max_overlap);
        total.contacts += s.contacts;
        for k in 0..6 {
            total.virial[k] += s.virial[k];
        }
        total.elastic_energy += s.elastic_energy;
    }
    // every contact was counted from both sides
    total.contacts /= 2;
    total
}

/// Every touching pair once (`i < j` by slot), for a contact snapshot.
pub fn contacts<C: ContactModel>(
    model: &C,
    input: &PairInputs<'_>,
    list: &NeighborList,
) -> Vec<(usize, usize, PairContact)> {
    let n = input.pos.len();
    (0..n)
        .into_par_iter()
        .with_min_len(CHUNK)
        .flat_map_iter(|i| {
            list.neighbors(i)
                .iter()
                .filter(move |&&j| (j as usize) > i)
                .filter_map(move |&j| {
                    input
                        .contact(model, i, j as usize)
                        .map(|pc| (i, j as usize, pc))
                })
        })
        .collect()
}
