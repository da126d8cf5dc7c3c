//! Narrow phase: contact detection on the listed pairs and the pair forces,
//! with the contact part of the stress on request.
//!
//! Each listed pair's force is evaluated once: added to the particle that
//! owns the pair at once and left in a per-pair slot, from which every
//! particle then gathers minus the forces of the pairs that list it as the
//! partner (the list's reverse index). Each slot and each particle is
//! written by one thread only (the one on the owner's granule), summed in a
//! fixed order: no locks, no atomics, a trajectory that does not depend on
//! the thread count, and momentum conserved exactly pair by pair. The pair
//! loop and the gather each give one run of granules to each thread, sized
//! by what each thread got through of its own the step before
//! ([`Balance`]).
//!
//! The pair loop over a granule of particles runs in two passes. The first
//! computes every listed separation, zeroes the pair's slot and keeps the
//! touching pairs by a branch-free compaction (`k += touching as usize`); the
//! touching pairs' square roots and divisions then run in a loop of their
//! own, two at a time; the second pass evaluates forces on those pairs
//! alone, in one long loop. Whether a listed pair touches is a coin flip
//! the branch predictor cannot learn (about 40 % touch at the default
//! skin), and the mispredictions cost more than the arithmetic
//! (docs/benchmarks.md has the measured steps).
//!
//! In mixed precision (`numerics.precision = "mixed"`) the second pass and
//! the square roots run in f32 on the f64 differences, and the slots hold
//! f32 forces; one loop, generic over the slot type, serves both.

use std::cell::RefCell;
use std::ops::Range;

use glam::{DVec3, Vec3};
use rayon::prelude::*;

use crate::broad_phase::{Images, NeighborList, decode};
use crate::threads::{Balance, Cut, GRANULE};
use cg_model::contact::{ContactModel, ForceSummary, PairContact};
use cg_model::drag::Drag;
use cg_model::params::Precision;

/// A pair's force as its slot keeps it for the partner's gather: f64, or f32
/// in mixed precision (where it was computed in f32, so nothing is lost).
trait Slot: Copy + Default + Send + Sync {
    /// Whether the pair's distance, normal, overlap and force are computed
    /// in f32.
    const MIXED: bool;
    /// The slot holding force `f` (exact: in mixed precision `f` is an f32
    /// value).
    fn new(f: DVec3) -> Self;
    /// The force held.
    fn get(self) -> DVec3;
}

impl Slot for DVec3 {
    const MIXED: bool = false;
    #[inline(always)]
    fn new(f: DVec3) -> Self {
        f
    }
    #[inline(always)]
    fn get(self) -> DVec3 {
        self
    }
}

impl Slot for Vec3 {
    const MIXED: bool = true;
    #[inline(always)]
    fn new(f: DVec3) -> Self {
        f.as_vec3()
    }
    #[inline(always)]
    fn get(self) -> DVec3 {
        self.as_dvec3()
    }
}

/// The inputs of a force evaluation, borrowed from the state and scratch.
pub struct PairInputs<'a> {
    /// The image shifts of the list at this instant.
    pub images: &'a Images,
    /// Radii.
    pub radius: &'a [f64],
    /// Positions (continuous since the list was built).
    pub pos: &'a [DVec3],
    /// Velocities the dashpot uses (see `Drive::contact_velocity`).
    pub vel: &'a [DVec3],
    /// x velocity of the image one box up, as the dashpot sees it.
    pub image_velocity: f64,
    /// 1 / mass.
    pub inv_mass: &'a [f64],
    /// `shear_rate` times the drive's
    /// [`cg_model::drive::Drive::dashpot_misses_shear`], 1/time: the mean
    /// shear the dashpot's velocities leave out, for the dissipated power.
    pub dashpot_shear: f64,
    /// The arithmetic of the pair forces.
    pub precision: Precision,
}

impl PairInputs<'_> {
    /// The branch vector from the image of the entry's partner to `i`, and
    /// the partner's slot.
    #[inline(always)]
    fn branch(&self, i: usize, entry: u32) -> (DVec3, usize, usize) {
        let (j, code) = decode(entry);
        (self.pos[i] - self.pos[j] - self.images.shift[code], j, code)
    }

    /// The force of a pair known to touch at distance `r`, `inv_r = 1 / r`
    /// (computed apart, where the pair loop vectorises them; f32 values when
    /// `mixed`, a constant where it is inlined).
    #[inline(always)]
    fn touching_at<C: ContactModel>(
        &self,
        model: &C,
        mixed: bool,
        i: usize,
        entry: u32,
        r: f64,
        inv_r: f64,
    ) -> PairContact {
        let (d, j, code) = self.branch(i, entry);
        let dv = self.vel[i]
            - self.vel[j]
            - DVec3::new(self.images.sy[code] * self.image_velocity, 0.0, 0.0);
        let reach = self.radius[i] + self.radius[j];
        if mixed {
            // the differences in f64, the rest in f32 (`r`, `inv_r` are
            // f32 values, so the casts are exact)
            let normal = d.as_vec3() * inv_r as f32;
            let overlap = reach as f32 - r as f32;
            let vn = dv.as_vec3().dot(normal);
            let fn_ = model.normal_force_f32(overlap, vn);
            PairContact {
                force: (fn_ * normal).as_dvec3(),
                branch: d,
                overlap: overlap.into(),
                normal_force: fn_.into(),
                normal_velocity: vn.into(),
            }
        } else {
            // one division, not glam's three
            let normal = d * inv_r;
            let overlap = reach - r;
            let vn = dv.dot(normal);
            let fn_ = model.normal_force(overlap, vn);
            PairContact {
                force: fn_ * normal,
                branch: d,
                overlap,
                normal_force: fn_,
                normal_velocity: vn,
            }
        }
    }

    /// The contact of slot `i` with a list entry, if they touch, in the
    /// precision of the force evaluation.
    #[inline(always)]
    pub fn contact<C: ContactModel>(&self, model: &C, i: usize, entry: u32) -> Option<PairContact> {
        let (d, j, _) = self.branch(i, entry);
        let reach = self.radius[i] + self.radius[j];
        let r2 = d.length_squared();
        (r2 < reach * reach).then(|| match self.precision {
            Precision::Double => {
                let r = r2.sqrt();
                self.touching_at(model, false, i, entry, r, 1.0 / r)
            }
            Precision::Mixed => {
                let (r, inv_r) = distance_f32(r2);
                self.touching_at(model, true, i, entry, r, inv_r)
            }
        })
    }
}

/// The distance and its inverse of squared distance `r2`, in f32 (returned
/// as f64, exactly).
#[inline(always)]
fn distance_f32(r2: f64) -> (f64, f64) {
    let r = (r2 as f32).sqrt();
    (r.into(), (1.0 / r).into())
}

/// The touching pairs of the granule a worker is on: (particle, slot), and
/// their squared distances, then distances, and inverse distances.
struct Touching {
    pair: Vec<(u32, u32)>,
    r: Vec<f64>,
    inv_r: Vec<f64>,
}

thread_local! {
    /// One per thread, grown once and then reused, so the hot loop
    /// allocates nothing.
    static TOUCHING: RefCell<Touching> = const {
        RefCell::new(Touching {
            pair: Vec::new(),
            r: Vec::new(),
            inv_r: Vec::new(),
        })
    };
}

/// The narrow phase's scratch: one force slot per listed pair and one
/// partial summary per granule, kept between steps so that no step
/// allocates.
#[derive(Debug, Clone, Default)]
pub struct Scratch {
    pair_force: Vec<DVec3>,
    /// The slots in mixed precision.
    pair_force_f32: Vec<Vec3>,
    partial: Vec<ForceSummary>,
    /// How the pair loop divides among the threads.
    pairs: Balance,
    /// How the gather divides among the threads (its own balance: per
    /// particle, the gather's work is not the pair loop's).
    gather: Balance,
}

impl Scratch {
    /// How the last gather divided among the threads (see
    /// [`Balance::run_as`]).
    pub fn gather_balance(&self) -> &Balance {
        &self.gather
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        self.pair_force.capacity() * size_of::<DVec3>()
            + self.pair_force_f32.capacity() * size_of::<Vec3>()
            + self.partial.capacity() * size_of::<ForceSummary>()
    }
}

/// What the gather does with a particle's acceleration once its pairs are
/// summed: the drag, and the closing half kick of the step. Done there, in
/// the loop that wrote the acceleration, the kick costs no parallel region
/// and no pass of its own over the velocities (docs/benchmarks.md).
pub struct Finish<'a> {
    /// Drag on the fluctuating velocity: `-drag.rate(1/m_i) * fluct[i]` is
    /// added to the acceleration. With none, `fluct` is not read.
    pub drag: Drag,
    /// Velocity fluctuations the drag acts on, velocity units.
    pub fluct: &'a [DVec3],
    /// Stored velocities, velocity units: each gets `kick * a[i]` added.
    pub vel: &'a mut [DVec3],
    /// Time the velocities are kicked by, time units (half a time step in
    /// a step, 0 for none: `vel` is then left as it is).
    pub kick: f64,
}

/// Compute the acceleration of every particle from its contacts, then
/// finish it as `finish` says (drag, half kick).
pub fn accelerations<C: ContactModel>(
    model: &C,
    input: &PairInputs<'_>,
    list: &NeighborList,
    finish: Finish<'_>,
    scratch: &mut Scratch,
    acc: &mut [DVec3],
    observe: bool,
) -> ForceSummary {
    let Scratch {
        pair_force,
        pair_force_f32,
        partial,
        pairs,
        gather,
    } = scratch;
    let balances = (pairs, gather);
    match input.precision {
        Precision::Double => evaluate(
            model, input, list, finish, pair_force, partial, balances, acc, observe,
        ),
        Precision::Mixed => evaluate(
            model,
            input,
            list,
            finish,
            pair_force_f32,
            partial,
            balances,
            acc,
            observe,
        ),
    }
}

/// [`accelerations`] with the pair forces kept in slots of type `S`.
#[allow(clippy::too_many_arguments)]
fn evaluate<C: ContactModel, S: Slot>(
    model: &C,
    input: &PairInputs<'_>,
    list: &NeighborList,
    finish: Finish<'_>,
    slots: &mut Vec<S>,
    partial: &mut Vec<ForceSummary>,
    (pairs, gathers): (&mut Balance, &mut Balance),
    acc: &mut [DVec3],
    observe: bool,
) -> ForceSummary {
    let n = input.pos.len();
    slots.resize(list.len(), S::default());
    partial.resize(n.div_ceil(GRANULE), ForceSummary::default());
    let work = Granules {
        first: 0,
        own: acc,
        slots,
        partial,
        list,
    };
    let granules = n.div_ceil(GRANULE);
    // a granule's pair loop costs about one listed pair per particle
    // besides its pairs
    let pair_work = |g: usize| {
        let i = (g * GRANULE).min(n);
        list.first_slot(i) + i
    };
    pairs.run(granules, pair_work, work, &|_, run: Granules<'_, S>| {
        TOUCHING.with_borrow_mut(|touching| {
            run.each(|first, own, forces, s| {
                let granule = first..first + own.len();
                *s = pair_forces(model, input, list, granule, own, forces, touching, observe);
            })
        })
    });
    // gather: to the own pairs' sum of pass 2 (already in `acc`, in slot
    // order), the pairs that list the particle as the partner pull back
    let pair_force: &[S] = slots;
    let Finish {
        drag,
        fluct,
        vel,
        kick,
    } = finish;
    let gather_work = |g: usize| {
        let i = (g * GRANULE).min(n);
        list.first_reverse(i) + 2 * i
    };
    let gather = |g: usize, (acc, vel): (&mut [DVec3], &mut [DVec3])| {
        for (k, (a, v)) in acc.iter_mut().zip(vel).enumerate() {
            let i = g * GRANULE + k;
            let mut f = *a;
            for &p in list.reverse(i) {
                f -= pair_force[p as usize].get();
            }
            *a = f * input.inv_mass[i];
            if drag.is_some() {
                *a -= drag.rate(input.inv_mass[i]) * fluct[i];
            }
            if kick != 0.0 {
                *v += kick * *a;
            }
        }
    };
    gathers.run(granules, gather_work, (acc, vel), &gather);
    let mut total = ForceSummary::default();
    for s in partial.iter() {
        total.max_overlap = total.max_overlap.max(s.max_overlap);
        total.contacts += s.contacts;
        for k in 0..6 {
            total.virial[k] += s.virial[k];
        }
        total.elastic_energy += s.elastic_energy;
        total.dissipation += s.dissipation;
    }
    total
}

/// A run of whole granules of the pair loop: their particles' accelerations,
/// their pair slots (one contiguous run, since a particle's slots follow
/// its predecessor's) and their partial summaries.
struct Granules<'a, S> {
    /// Slot of the run's first particle.
    first: usize,
    own: &'a mut [DVec3],
    slots: &'a mut [S],
    partial: &'a mut [ForceSummary],
    list: &'a NeighborList,
}

impl<S: Send> Cut for Granules<'_, S> {
    fn cut(self, granule: usize) -> (Self, Self) {
        // the run's last granule may be short
        let k = (granule * GRANULE).min(self.own.len());
        let mid = self.first + k;
        let (own_a, own_b) = self.own.split_at_mut(k);
        let (slots_a, slots_b) = self
            .slots
            .split_at_mut(self.list.first_slot(mid) - self.list.first_slot(self.first));
        let (part_a, part_b) = self.partial.split_at_mut(granule);
        let a = Granules {
            first: self.first,
            own: own_a,
            slots: slots_a,
            partial: part_a,
            list: self.list,
        };
        let b = Granules {
            first: mid,
            own: own_b,
            slots: slots_b,
            partial: part_b,
            list: self.list,
        };
        (a, b)
    }
}

impl<S> Granules<'_, S> {
    /// Run `f(first particle, own, slots, summary)` on each granule in turn.
    fn each(self, mut f: impl FnMut(usize, &mut [DVec3], &mut [S], &mut ForceSummary)) {
        let (mut own, mut slots, mut first) = (self.own, self.slots, self.first);
        for s in self.partial {
            let len = own.len().min(GRANULE);
            let (o, rest) = own.split_at_mut(len);
            let (sl, srest) =
                slots.split_at_mut(self.list.first_slot(first + len) - self.list.first_slot(first));
            f(first, o, sl, s);
            (own, slots, first) = (rest, srest, first + len);
        }
    }
}

/// The pair forces of one granule of particles, in two passes. `own` and
/// `forces` are the granule's particles and its pair slots: each particle's
/// own pairs are summed into `own`, and each pair's force is left in its
/// slot for the partner's gather.
#[allow(clippy::too_many_arguments)]
fn pair_forces<C: ContactModel, S: Slot>(
    model: &C,
    input: &PairInputs<'_>,
    list: &NeighborList,
    granule: Range<usize>,
    own: &mut [DVec3],
    forces: &mut [S],
    touching: &mut Touching,
    observe: bool,
) -> ForceSummary {
    let (first, base) = (granule.start, list.first_slot(granule.start));
    let mut s = ForceSummary::default();
    // pass 1: zero every slot, keep the touching pairs
    let Touching { pair, r, inv_r } = touching;
    pair.resize(forces.len(), (0, 0));
    r.resize(forces.len(), 0.0);
    inv_r.resize(forces.len(), 0.0);
    let mut m = 0;
    for i in granule {
        let (pi, ri) = (input.pos[i], input.radius[i]);
        for p in list.range(i) {
            let (j, code) = decode(list.all_entries()[p]);
            let d = pi - input.pos[j] - input.images.shift[code];
            let reach = ri + input.radius[j];
            forces[p - base] = S::default();
            let r2 = d.length_squared();
            pair[m] = (i as u32, p as u32);
            r[m] = r2;
            m += usize::from(r2 < reach * reach);
        }
    }
    // the square roots and divisions of the touching pairs, in a loop of
    // their own, where they run two at a time
    if S::MIXED {
        for (r, inv_r) in r[..m].iter_mut().zip(&mut inv_r[..m]) {
            (*r, *inv_r) = distance_f32(*r);
        }
    } else {
        for (r, inv_r) in r[..m].iter_mut().zip(&mut inv_r[..m]) {
            *r = r.sqrt();
            *inv_r = 1.0 / *r;
        }
    }
    // pass 2: the touching pairs' forces, one long loop; the owner's share
    // (the particle whose list holds the pair, see `broad_phase::owns`) is
    // summed here, the force is left in the pair's slot and the partner's
    // gather subtracts it
    own.iter_mut().for_each(|f| *f = DVec3::ZERO);
    for (k, &(i, p)) in pair[..m].iter().enumerate() {
        let (i, p) = (i as usize, p as usize);
        let entry = list.all_entries()[p];
        let pc = input.touching_at(model, S::MIXED, i, entry, r[k], inv_r[k]);
        forces[p - base] = S::new(pc.force);
        own[i - first] += pc.force;
        s.max_overlap = s.max_overlap.max(pc.overlap);
        let (f, b) = (pc.force, pc.branch);
        s.virial[3] += f.x * b.y;
        let vn_true = pc.normal_velocity + input.dashpot_shear * b.y * b.x * inv_r[k];
        s.dissipation -= model.dashpot_force(pc.overlap, pc.normal_velocity) * vn_true;
        if observe {
            s.virial[0] += f.x * b.x;
            s.virial[1] += f.y * b.y;
            s.virial[2] += f.z * b.z;
            s.virial[4] += f.x * b.z;
            s.virial[5] += f.y * b.z;
            s.elastic_energy += model.elastic_energy(pc.overlap);
            s.contacts += 1;
        }
    }
    s
}

/// Every touching pair once, as `(i, j, contact)` with `i < j` by slot
/// (whichever of the two owns it), for a contact snapshot.
pub fn contacts<C: ContactModel>(
    model: &C,
    input: &PairInputs<'_>,
    list: &NeighborList,
) -> Vec<(usize, usize, PairContact)> {
    let n = input.pos.len();
    (0..n)
        .into_par_iter()
        .with_min_len(GRANULE)
        .flat_map_iter(|i| {
            list.entries(i).iter().filter_map(move |&e| {
                let j = decode(e).0;
                input.contact(model, i, e).map(|pc| {
                    if i < j {
                        (i, j, pc)
                    } else {
                        // the same contact seen from the other side
                        let flipped = PairContact {
                            force: -pc.force,
                            branch: -pc.branch,
                            ..pc
                        };
                        (j, i, flipped)
                    }
                })
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::threads::on_threads;
    use cg_model::contact::LinearSpringDashpot;
    use cg_model::rng::Rng;
    use cg_model::state::State;

    /// `n` overlapping particles at random in a sheared box about 40 %
    /// full, with random dashpot velocities.
    fn scene(n: usize, seed: u64) -> (State, NeighborList, Vec<DVec3>) {
        let mut rng = Rng::new(seed);
        // at least 4 cells of 2.7 a side, so that the cell-by-cell search runs
        let side = (n as f64 * 4.19 / 0.4).cbrt().max(11.0);
        let mut state = crate::test_support::random_state(&mut rng, n, [side; 3], 0.3 * side);
        let mut list = NeighborList::new(0.3);
        let _ = list.build(&mut state);
        let vel = (0..n)
            .map(|_| rng.point(DVec3::NEG_ONE, DVec3::ONE))
            .collect();
        (state, list, vel)
    }

    /// The pair inputs of a scene, with dashpot velocities `vel`.
    fn inputs<'a>(
        state: &'a State,
        images: &'a Images,
        vel: &'a [DVec3],
        image_velocity: f64,
    ) -> PairInputs<'a> {
        let p = &state.particles;
        PairInputs {
            images,
            radius: &p.radius,
            pos: &p.pos,
            vel,
            image_velocity,
            inv_mass: &p.inv_mass,
            dashpot_shear: 0.0,
            precision: Precision::Double,
        }
    }

    #[test]
    fn a_snapshot_lists_each_contact_once_from_its_lower_slot() {
        // undamped, so that every contact force pushes `i` away from `j`
        let model = LinearSpringDashpot {
            stiffness: 100.0,
            damping: 0.0,
        };
        let (state, list, vel) = scene(257, 12);
        let p = &state.particles;
        let images = list.images(&state.sim_box, state.time());
        let input = inputs(&state, &images, &vel, 0.0);
        let found = contacts(&model, &input, &list);
        let mut pairs: Vec<(usize, usize)> = found.iter().map(|c| (c.0, c.1)).collect();
        pairs.sort_unstable();
        pairs.dedup();
        assert_eq!(pairs.len(), found.len(), "a contact listed twice");
        assert!(found.len() > 64, "only {} contacts", found.len());
        // some pairs are owned by their upper slot: those come flipped
        assert!(
            found
                .iter()
                .any(|c| !list.entries(c.0).iter().any(|&e| decode(e).0 == c.1))
        );
        for (i, j, c) in found {
            assert!(i < j);
            // the branch from j to i, by the minimum image (independent of
            // the list's image codes), and the force on i along it
            let d = state.sim_box.minimum_image(p.pos[i] - p.pos[j]).d;
            assert!(
                (c.branch - d).length() < 1e-9,
                "{i} {j}: {} vs {d}",
                c.branch
            );
            assert!(c.force.dot(d) > 0.0 && c.overlap > 0.0);
            let expect = model.normal_force(c.overlap, 0.0);
            assert!((c.force.length() - expect).abs() < 1e-9 * expect);
        }
    }

    #[test]
    fn a_run_of_granules_cuts_anywhere_up_to_its_short_end() {
        // a balance may leave the last thread an empty piece: the cut at
        // the end of a run whose last granule is short must give it one
        for n in [1, 63, 65, 130] {
            let (_, list, _) = scene(n, 11);
            let count = n.div_ceil(GRANULE);
            for g in 0..=count {
                let (mut own, mut slots) = (vec![DVec3::ZERO; n], vec![DVec3::ZERO; list.len()]);
                let mut partial = vec![ForceSummary::default(); count];
                let run = Granules {
                    first: 0,
                    own: &mut own,
                    slots: &mut slots,
                    partial: &mut partial,
                    list: &list,
                };
                let (a, b) = run.cut(g);
                let k = (g * GRANULE).min(n);
                assert_eq!((a.own.len(), b.own.len()), (k, n - k), "n {n}, cut {g}");
                assert_eq!(b.first, k);
                assert_eq!(a.slots.len(), list.first_slot(k));
                assert_eq!(a.slots.len() + b.slots.len(), list.len());
                assert_eq!((a.partial.len(), b.partial.len()), (g, count - g));
            }
        }
    }

    #[test]
    fn accelerations_match_a_serial_pair_sum_on_any_thread_count() {
        matches_a_serial_pair_sum(Precision::Double);
    }

    #[test]
    fn mixed_precision_accelerations_match_the_f64_pair_sum_within_f32_rounding() {
        matches_a_serial_pair_sum(Precision::Mixed);
    }

    /// The accelerations in `precision` against an independent serial f64
    /// sum over the listed pairs, and the same to the bit on 1, 2 and 3
    /// threads.
    fn matches_a_serial_pair_sum(precision: Precision) {
        let model = LinearSpringDashpot {
            stiffness: 100.0,
            damping: 3.0,
        };
        // 1 to 5 granules, with full and partial last granules
        let mut worst: f64 = 0.0;
        for (n, seed) in [
            (1, 1),
            (2, 2),
            (3, 3),
            (63, 4),
            (64, 5),
            (65, 6),
            (255, 7),
            (256, 8),
            (257, 9),
        ] {
            let (state, list, vel) = scene(n, seed);
            let p = &state.particles;
            let images = list.images(&state.sim_box, state.time());
            let input = PairInputs {
                precision,
                ..inputs(&state, &images, &vel, 0.7)
            };
            let (rate, kick) = (0.05, 0.02);
            let fluct: Vec<DVec3> = vel.iter().map(|v| 0.5 * *v).collect();
            let run = |threads| {
                on_threads(threads, || {
                    let mut acc = vec![DVec3::ZERO; n];
                    let mut kicked = vel.clone();
                    let finish = Finish {
                        drag: Drag::Rate(rate),
                        fluct: &fluct,
                        vel: &mut kicked,
                        kick,
                    };
                    let summary = accelerations(
                        &model,
                        &input,
                        &list,
                        finish,
                        &mut Scratch::default(),
                        &mut acc,
                        true,
                    );
                    Ok((acc, kicked, summary))
                })
                .expect("a small pool")
            };
            let (one, kicked, summary) = run(1);
            // the same sums in the same order, whoever computes them
            for threads in [2, 3] {
                assert_eq!(
                    run(threads),
                    (one.clone(), kicked.clone(), summary),
                    "n {n}, {threads} threads"
                );
            }
            // an independent serial sum over the listed pairs in f64, both
            // sides at once; and per particle the rounding f32 may add: a
            // pair's overlap `reach - r` rounds by about eps_f32 * reach
            // (force k eps reach), its normal and relative velocity by eps
            // relative (force eps (|f| + gamma |dv|)); 8 eps per term covers
            // the handful of roundings in each
            let double = PairInputs {
                precision: Precision::Double,
                ..inputs(&state, &images, &vel, 0.7)
            };
            let mut force = vec![DVec3::ZERO; n];
            let mut rounding = vec![0.0; n];
            let mut contacts = 0;
            for i in 0..n {
                for &e in list.entries(i) {
                    if let Some(c) = double.contact(&model, i, e) {
                        let j = decode(e).0;
                        force[i] += c.force;
                        force[j] -= c.force;
                        let dv = (vel[i] - vel[j]).length() + 0.7;
                        let reach = p.radius[i] + p.radius[j];
                        let bound = 8.0
                            * f64::from(f32::EPSILON)
                            * (model.stiffness * reach + c.force.length() + model.damping * dv);
                        rounding[i] += bound;
                        rounding[j] += bound;
                        contacts += 1;
                    }
                }
            }
            assert_eq!(summary.contacts, contacts, "n {n}");
            assert!(
                n < 63 || contacts > n as u64 / 4,
                "n {n}: only {contacts} contacts"
            );
            for i in 0..n {
                let expect = force[i] * p.inv_mass[i] - rate * fluct[i];
                // in f64, a handful of terms of size up to k * overlap ~ 200,
                // summed in another order: rounding of a few 1e-14
                let err = (one[i] - expect).length();
                let bound = match precision {
                    Precision::Double => 1e-12 * (1.0 + expect.length()),
                    Precision::Mixed => rounding[i] * p.inv_mass[i],
                };
                assert!(err <= bound, "n {n}, particle {i}: {err} > {bound}");
                if precision == Precision::Mixed && rounding[i] > 0.0 {
                    // the setting takes effect: f32 arithmetic, not f64
                    worst = worst.max(err / (1e-12 * (1.0 + expect.length())));
                }
                // the half kick with the acceleration just summed, exactly
                assert_eq!(kicked[i], vel[i] + kick * one[i], "n {n}, particle {i}");
            }
        }
        if precision == Precision::Mixed {
            assert!(worst > 1.0, "mixed precision computed as f64 does");
        }
    }
}
