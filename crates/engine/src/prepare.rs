//! Preparation of the initial packing: random non-overlapping insertion in a
//! dilute box, isotropic compression to the target volume fraction, and
//! relaxation at rest, every choice recorded in a [`Protocol`].

use std::path::Path;

use glam::DVec3;

use crate::error::EngineError;
use crate::guard::{Breach, Guard};
use crate::integrate::Stepper;
use cg_model::ModelError;
use cg_model::boundary::LeesEdwardsBox;
use cg_model::drag::Drag;
use cg_model::drive::{AffineDrive, Drive};
use cg_model::params::{AffineDashpot, Params, Valid};
use cg_model::protocol::Protocol;
use cg_model::rng::Rng;
use cg_model::state::{Particles, State, sphere_volume};

/// Insertion attempts per particle before giving up.
const MAX_ATTEMPTS: usize = 200_000;

/// The relaxation stops once no particle feels more than this fraction of
/// `k_n d_p` (a force that would hold an overlap of a millionth of a
/// diameter).
const FORCE_TOL: f64 = 1e-6;

/// FIRE's velocity mixing and time-step adaptation, with the constants of
/// Bitzek et al.; the time step moves between the run's own and five times
/// it (about t_c/10, still stable for a dense packing).
#[derive(Debug)]
struct Fire {
    alpha: f64,
    downhill: u32,
    dt0: f64,
}

impl Fire {
    fn new(dt0: f64) -> Self {
        Self {
            alpha: 0.1,
            downhill: 0,
            dt0,
        }
    }

    /// Mix the velocities toward the force (or stop them when going uphill)
    /// and adapt `dt`; returns the largest force on a particle.
    fn update(&mut self, p: &mut Particles, dt: &mut f64) -> f64 {
        let (mut power, mut v2, mut f2, mut fmax2) = (0.0, 0.0, 0.0, 0.0f64);
        for k in 0..p.len() {
            let f = p.mass[k] * p.acc[k];
            power += f.dot(p.vel[k]);
            v2 += p.vel[k].length_squared();
            f2 += f.length_squared();
            fmax2 = fmax2.max(f.length_squared());
        }
        if power > 0.0 {
            let scale = if f2 > 0.0 {
                self.alpha * (v2 / f2).sqrt()
            } else {
                0.0
            };
            for k in 0..p.len() {
                p.vel[k] = (1.0 - self.alpha) * p.vel[k] + scale * p.mass[k] * p.acc[k];
            }
            self.downhill += 1;
            if self.downhill > 5 {
                self.alpha *= 0.99;
                *dt = (*dt * 1.1).min(5.0 * self.dt0);
            }
        } else {
            p.vel.iter_mut().for_each(|v| *v = DVec3::ZERO);
            self.alpha = 0.1;
            self.downhill = 0;
            *dt = (*dt * 0.5).max(self.dt0);
        }
        fmax2.sqrt()
    }
}

/// Draw the radii: uniform in `[r_min, r_max]`.
pub fn radii(params: &Valid, rng: &mut Rng) -> Vec<f64> {
    let d = params.derived();
    (0..params.system.n)
        .map(|_| rng.range(d.r_min, d.r_max))
        .collect()
}

/// Make the packing the parameters ask for, at rest. Calls
/// `progress(fraction_done)` now and then.
pub fn prepare(
    params: &Valid,
    mut progress: impl FnMut(f64),
) -> Result<(State, Protocol), EngineError> {
    let d = params.derived();
    let mut rng = Rng::new(params.system.seed);
    let radius = radii(params, &mut rng);
    let volume: f64 = radius.iter().map(|&r| sphere_volume(r)).sum();
    let sides = DVec3::from_array(params.box_sides(volume, params.system.phi));
    let insert_phi = params.prepare.insert_phi.min(params.system.phi);
    // the insertion box has the final one's shape, so that the compression
    // is isotropic
    let insert_sides = DVec3::from_array(params.box_sides(volume, insert_phi));
    let pos = insert(&radius, insert_sides, &mut rng)?;

    let mut state = State {
        particles: Particles::new(radius, params.system.density, pos),
        sim_box: LeesEdwardsBox::with_sides(insert_sides),
        step: 0,
        dt: d.dt,
        crossing_momentum: 0.0,
        clock: Default::default(),
    };
    let model = params.contact_model();
    let drive = AffineDrive {
        dashpot: AffineDashpot::Full,
        drag: if params.prepare.damping > 0.0 {
            Drag::Rate(params.prepare.damping)
        } else {
            Drag::None
        },
    };
    let mut stepper = Stepper::new(&mut state, params.numerics.skin);
    stepper.start_forces(&mut state, &model, &drive);

    // Compression: shrink box and positions together by a constant factor
    // per step; the last step lands exactly on the target sides.
    let factor = (-params.prepare.compress_rate * d.dt).exp();
    let compress_steps = ((sides.x / insert_sides.x).ln() / factor.ln())
        .ceil()
        .max(0.0) as u64;
    let relax_steps = (params.prepare.relax_time / d.dt).ceil() as u64;
    let total = (compress_steps + relax_steps).max(1) as f64;
    let g = Guard::new(params, sides.y);
    let mut current = insert_sides;
    for k in 0..compress_steps {
        let next = if k + 1 == compress_steps {
            sides
        } else {
            current * factor
        };
        let f = next.x / current.x;
        current = next;
        for p in &mut state.particles.pos {
            *p *= f;
        }
        state.sim_box = LeesEdwardsBox::with_sides(current);
        stepper.list.add_affine_strain(1.0 - f);
        let s = stepper.step(&mut state, &model, &drive, false);
        guard(&g, s.max_overlap, "compression", params)?;
        if k % 1000 == 0 {
            progress(k as f64 / total);
        }
    }
    let free = AffineDrive {
        dashpot: AffineDashpot::Full,
        drag: Drag::None,
    };
    let (relaxed_steps, residual) =
        relax(params, &mut state, &mut stepper, &g, relax_steps, |k| {
            progress((compress_steps + k) as f64 / total)
        })?;
    state.dt = d.dt;
    stepper.rebuild(&mut state, &free);
    // report the relaxed packing, then start the clock at rest
    stepper.step(&mut state, &model, &drive, true);
    let contacts = stepper.last.contacts;
    come_to_rest(&mut state);
    let phi = state.phi();
    progress(1.0);
    let protocol = Protocol {
        insert_phi,
        insert_side: insert_sides.x,
        side: sides.x,
        phi,
        compress_steps,
        relax_steps: relaxed_steps,
        residual_force: residual,
        max_overlap: stepper.last.max_overlap,
        coordination: 2.0 * contacts as f64 / state.particles.len() as f64,
        description: format!(
            "random sequential insertion of {} spheres (largest first) in {} at phi = {insert_phi}; \
             isotropic affine compression at rate {} to phi = {phi:.4} over {compress_steps} steps with \
             background drag {}; FIRE relaxation for {relaxed_steps} steps (largest force left {residual:.3e}); \
             velocities then zeroed",
            params.system.n,
            shape_words(sides),
            params.prepare.compress_rate,
            params.prepare.damping
        ),
    };
    Ok((state, protocol))
}

/// Relax the compressed packing by FIRE (Bitzek et al., PRL 97, 170201,
/// 2006) at fixed time step, for at most `steps` steps or until the largest
/// force falls below the tolerance: plain damped dynamics relaxes a packing
/// near jamming very slowly, and overdamped compression alone leaves it
/// stuck in a stressed state well below random close packing. Calls
/// `progress(k)` every 1000 steps; returns the steps taken and the largest
/// force left.
fn relax(
    params: &Valid,
    state: &mut State,
    stepper: &mut Stepper,
    g: &Guard,
    steps: u64,
    mut progress: impl FnMut(u64),
) -> Result<(u64, f64), EngineError> {
    let model = params.contact_model();
    let free = AffineDrive {
        dashpot: AffineDashpot::Full,
        drag: Drag::None,
    };
    let force_tol = FORCE_TOL * params.contact.stiffness * params.system.mean_diameter;
    let mut fire = Fire::new(params.derived().dt);
    let mut relaxed_steps = 0;
    let mut residual = f64::INFINITY;
    for k in 0..steps {
        let s = stepper.step(state, &model, &free, false);
        guard(g, s.max_overlap, "relaxation", params)?;
        relaxed_steps = k + 1;
        residual = fire.update(&mut state.particles, &mut state.dt);
        if residual < force_tol {
            break;
        }
        if k % 1000 == 0 {
            progress(k);
        }
    }
    Ok((relaxed_steps, residual))
}

/// Stop every particle and start the clock: step 0, nothing handed out
/// across the boundary yet.
fn come_to_rest(state: &mut State) {
    for v in &mut state.particles.vel {
        *v = DVec3::ZERO;
    }
    for a in &mut state.particles.acc {
        *a = DVec3::ZERO;
    }
    state.step = 0;
    state.crossing_momentum = 0.0;
}

/// The prepared packing where every shear starts, a run's and a
/// benchmark's alike: at step 0, its box shearing at `shear.rate` with no
/// offset yet, every particle on the drive's profile.
pub fn ready_to_shear(
    params: &Valid,
    progress: impl FnMut(f64),
) -> Result<(State, Protocol), EngineError> {
    let (mut state, protocol) = prepare(params, progress)?;
    state.sim_box.shear_rate = params.shear.rate;
    state.sim_box.offset = 0.0;
    let b = state.sim_box;
    let p = &mut state.particles;
    cg_model::with_drive!(params, |drive| {
        for (v, r) in p.vel.iter_mut().zip(&p.pos) {
            *v = drive.on_profile(&b, r.y);
        }
    });
    Ok((state, protocol))
}

/// The packing a run continues from (`prepare.from`): the last checkpoint
/// of the run in `source`, at step 0 under `params`' shear. Its box and
/// Lees-Edwards offset are kept (the run then sums its offset step by
/// step); under the boundary drive every particle keeps its lab velocity,
/// under the affine drive its fluctuation about the imposed profile, the
/// rules the shear-stress control follows when it changes the rate. The
/// source's `[system]` must be `params`' own: its particles are these.
pub fn continued(params: &Valid, source: &Path) -> Result<(State, Protocol), EngineError> {
    let ckpt = source.join(cg_format::files::CHECKPOINT);
    if !ckpt.is_file() {
        return Err(ModelError::InvalidParam {
            key: "prepare.from".into(),
            value: source.display().to_string(),
            reason: "holds no checkpoint.bin to start from: give a run folder (finished or not) made by \
                     `cg run`"
                .into(),
        }
        .into());
    }
    let (header, old) = cg_format::checkpoint::read(&ckpt)?;
    let differs: Vec<String> = cg_format::read::differences(&header.params, params)
        .into_iter()
        .filter(|(k, _, _)| k.starts_with("system."))
        .map(|(k, a, b)| format!("{k} = {a} there, {b} here"))
        .collect();
    if !differs.is_empty() {
        return Err(ModelError::InvalidParam {
            key: "prepare.from".into(),
            value: source.display().to_string(),
            reason: format!(
                "holds other particles: {}. Give this run the source's [system]",
                differs.join("; ")
            ),
        }
        .into());
    }
    let d = params.derived();
    let before = old.sim_box;
    let mut after = before;
    after.shear_rate = params.shear.rate;
    let mut particles = old.particles.clone();
    let p = &mut particles;
    cg_model::with_drive!(&header.params, |src| {
        for (v, r) in p.vel.iter_mut().zip(&p.pos) {
            let (lab, c) = (
                src.lab_velocity(&before, r.y, *v),
                src.fluctuation(&before, r.y, *v),
            );
            *v = match params.shear.drive {
                cg_model::params::DriveKind::Boundary => lab,
                cg_model::params::DriveKind::Affine => c,
            };
        }
    });
    let state = State {
        particles,
        sim_box: after,
        step: 0,
        dt: d.dt,
        crossing_momentum: 0.0,
        clock: Default::default(),
    };
    let mut protocol = header.protocol.clone();
    protocol.description = format!(
        "continued from {} at its strain {:.4} (step {}, phi {:.4}); its packing: {}",
        source.display(),
        old.strain(),
        old.step,
        state.phi(),
        header.protocol.description
    );
    Ok((state, protocol))
}

/// Stop the preparation where the [`Guard`] sees a breach: the packing is
/// too dense for the stiffness at this compression rate.
fn guard(g: &Guard, max_overlap: f64, stage: &str, params: &Params) -> Result<(), EngineError> {
    match g.breach(max_overlap, None) {
        None => Ok(()),
        Some(Breach::Overlap(_) | Breach::Temperature(_)) => {
            Err(EngineError::Preparation(format!(
                "overlap {max_overlap:.4} exceeded numerics.max_overlap ({} of the smallest radius) during {stage}: \
             phi = {} may be too dense for this stiffness; lower prepare.compress_rate or system.phi",
                params.numerics.max_overlap, params.system.phi
            )))
        }
        Some(Breach::NonFinite) => Err(EngineError::Preparation(format!(
            "non-finite forces during {stage}: the time step is too large to be stable; raise \
             numerics.steps_per_contact (now {})",
            params.numerics.steps_per_contact
        ))),
    }
}

/// The box's shape in words, for the protocol's description.
fn shape_words(sides: DVec3) -> String {
    if sides.x == sides.y && sides.y == sides.z {
        "a cube".into()
    } else {
        let s = sides / sides.x;
        format!("a box of sides 1 : {:.4} : {:.4} (x : y : z)", s.y, s.z)
    }
}

/// Random sequential insertion, largest first, without overlaps, in a
/// periodic box of sides `sides`. Returns positions in the order of
/// `radius`.
fn insert(radius: &[f64], sides: DVec3, rng: &mut Rng) -> Result<Vec<DVec3>, EngineError> {
    let n = radius.len();
    let r_max = radius.iter().copied().fold(0.0, f64::max);
    let b = LeesEdwardsBox::with_sides(sides);
    // a cell grid of width >= 2 r_max: a new sphere can only touch spheres
    // in its own and the 26 surrounding cells (with fewer than three cells a
    // side some of those coincide and are merely checked twice)
    let count = |side: f64| ((side / (2.0 * r_max)).floor() as usize).max(1);
    let nc = [count(sides.x), count(sides.y), count(sides.z)];
    let w = [0, 1, 2].map(|a| sides[a] / nc[a] as f64);
    let mut cells: Vec<Vec<usize>> = vec![Vec::new(); nc[0] * nc[1] * nc[2]];
    let cell = |p: DVec3| {
        let c = |a: usize| ((p[a] / w[a]) as usize).min(nc[a] - 1);
        (c(0), c(1), c(2))
    };
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| radius[b].total_cmp(&radius[a]));
    let mut pos = vec![DVec3::ZERO; n];
    for (count, &i) in order.iter().enumerate() {
        let mut ok = false;
        for _ in 0..MAX_ATTEMPTS {
            let p = rng.point(DVec3::ZERO, sides);
            let (cx, cy, cz) = cell(p);
            let mut free = true;
            let [nx, ny, nz] = nc;
            'search: for dz in [nz - 1, 0, 1] {
                for dy in [ny - 1, 0, 1] {
                    for dx in [nx - 1, 0, 1] {
                        let c = (cx + dx) % nx + nx * ((cy + dy) % ny + ny * ((cz + dz) % nz));
                        for &j in &cells[c] {
                            let reach = radius[i] + radius[j];
                            if b.minimum_image(p - pos[j]).d.length_squared() < reach * reach {
                                free = false;
                                break 'search;
                            }
                        }
                    }
                }
            }
            if free {
                pos[i] = p;
                let (cx, cy, cz) = cell(p);
                cells[cx + nc[0] * (cy + nc[1] * cz)].push(i);
                ok = true;
                break;
            }
        }
        if !ok {
            return Err(EngineError::Preparation(format!(
                "random insertion placed only {count} of {n} spheres at phi = {:.3}: lower prepare.insert_phi",
                radius.iter().map(|&r| sphere_volume(r)).sum::<f64>() / sides.element_product()
            )));
        }
    }
    Ok(pos)
}
