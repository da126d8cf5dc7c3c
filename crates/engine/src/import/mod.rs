//! Runs made elsewhere, as run folders: a LAMMPS text dump or a MercuryDPM
//! `.data` file of a sheared packing becomes a folder that `cg analyse`,
//! `cg profile`, `cg layers`, `cg plot` and `cg export` read as they read
//! our own. The parsers live with their code's files ([`lammps`],
//! [`mercury`], which say what each file holds); this page says how any
//! of them maps, and writes the folder; [`source`] is a whole import, the
//! files read and checked against each other.
//!
//! How a frame maps:
//! - the box's `xy` tilt (LAMMPS) or the Lees-Edwards shift (MercuryDPM) is
//!   the offset, folded into `[-lx/2, lx/2)`, so LAMMPS's box flips change
//!   nothing; `xz` and `yz` must be 0;
//! - positions are folded into our orthogonal box `[0, lx) x [0, ly) x [0,
//!   lz)` by the image rule: the same points of the periodic system;
//! - velocities: LAMMPS under `fix deform ... remap v` keeps them
//!   lab-frame with its lower boundary at rest (the streaming profile of
//!   `compute temp/deform` is `shear_rate (y - ylo)`), ours have the box
//!   centre at rest (`shear_rate (y - ly/2)`): [`Frame::Lower`] shifts every
//!   `vx` by `-shear_rate ly / 2`; [`Frame::Centre`] takes them as they are;
//! - time is `step * dt` and strain `shear_rate * time`, from the parameters
//!   given (a dump has neither);
//! - particles are numbered 0 to n-1 in the order of their source ids;
//! - contacts: where the source's own contact file is given
//!   ([`attach_contacts`]), its forces are the contact table and the
//!   contact stress of the series, whatever law made them (Hertz, friction,
//!   cohesion); the branch vector and overlap come from the positions
//!   through the image rule. Without one, contacts and the series row of
//!   each frame are rebuilt from the positions, velocities and the contact
//!   law of the parameters (the dashpot with each frame's velocities), as a
//!   run computes them.

pub mod lammps;
pub mod mercury;
pub mod source;

use std::collections::{HashMap, HashSet};
use std::path::Path;

use glam::DVec3;

pub use lammps::{parse_lammps_dump, parse_lammps_local};
pub use mercury::{
    Restart, Species, parse_mercury_data, parse_mercury_fstat, parse_mercury_restart,
};

use crate::error::EngineError;
use crate::integrate::Stepper;
use cg_format::FormatError;
use cg_format::files;
use cg_format::output::PartWriter;
use cg_format::status::{Phase, Status};
use cg_model::ModelError;
use cg_model::boundary::{LeesEdwardsBox, wrap_centered};
use cg_model::contact::{ForceSummary, PairContact};
use cg_model::excerpt::quote;
use cg_model::observe::{EnergyAccount, SeriesRow};
use cg_model::params::Params;
use cg_model::protocol::Protocol;
use cg_model::state::{Particles, State};

/// Which frame a dump's velocities are in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Frame {
    /// The lower boundary at rest, as LAMMPS's `fix deform remap v` and
    /// `compute temp/deform` have it.
    Lower,
    /// The box centre at rest, as cg has it.
    Centre,
}

/// One frame of another code's output (a LAMMPS dump, a MercuryDPM
/// `.data` file), in its own coordinates.
#[derive(Debug, Clone, PartialEq)]
pub struct DumpFrame {
    /// The step.
    pub step: u64,
    /// Lower corner of the box (`xlo ylo zlo`), length units.
    pub lo: DVec3,
    /// Box sides `lx ly lz`, length units.
    pub sides: DVec3,
    /// The `xy` tilt, length units (0 for an orthogonal box).
    pub xy: f64,
    /// The source's particle ids (LAMMPS ids, MercuryDPM indices).
    pub id: Vec<i64>,
    /// Radii, length units.
    pub radius: Vec<f64>,
    /// Positions, length units.
    pub pos: Vec<DVec3>,
    /// Velocities, length/time units.
    pub vel: Vec<DVec3>,
    /// The source's own contacts at this step, where its contact file was
    /// given ([`attach_contacts`]); `None`: rebuild them from the law.
    pub contacts: Option<Vec<SourceContact>>,
}

/// One contact as another code wrote it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SourceContact {
    /// The source's id of the particle the force acts on.
    pub a: i64,
    /// The source's id of the other particle.
    pub b: i64,
    /// Force on `a` by `b`, force units (the whole contact force: normal,
    /// tangential, cohesive, whatever the source's law has).
    pub force: DVec3,
}

/// The contacts another code wrote at one step.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactFrame {
    /// The step.
    pub step: u64,
    /// The box sides the file gives with them, length units, if it does.
    pub sides: Option<DVec3>,
    /// Every contact listed (a pair may be listed twice, once from each
    /// side, as MercuryDPM writes them).
    pub contacts: Vec<SourceContact>,
}

/// Give each particle frame the contacts written at its step, each pair
/// once. Every frame needs them; contact frames at steps with no particle
/// frame are left out, and their count returned. Refused, naming `source`
/// (the contact file) and the step: a contact of a particle the frame
/// does not hold or of one with itself, a force that is not finite, a pair
/// listed twice with forces that disagree (beyond 1e-9 relative: the
/// round-off of a printed force), a box other than the particles'.
pub fn attach_contacts(
    frames: &mut [DumpFrame],
    contacts: Vec<ContactFrame>,
    source: &Path,
) -> Result<usize, EngineError> {
    let mut by_step: HashMap<u64, ContactFrame> = HashMap::with_capacity(contacts.len());
    for c in contacts {
        let step = c.step;
        if by_step.insert(step, c).is_some() {
            return Err(FormatError::format(
                source,
                format!("two contact frames at step {step}: steps must not repeat"),
            )
            .into());
        }
    }
    for f in frames.iter_mut() {
        let Some(c) = by_step.remove(&f.step) else {
            return Err(FormatError::format(
                source,
                format!(
                    "has no contacts at step {}, where the particles have a frame: write both at the same steps",
                    f.step
                ),
            ).into());
        };
        f.contacts = Some(checked_contacts(f, c, source)?);
    }
    Ok(by_step.len())
}

/// The contacts of `c` for frame `f`, each pair once, or why not.
fn checked_contacts(
    f: &DumpFrame,
    c: ContactFrame,
    source: &Path,
) -> Result<Vec<SourceContact>, EngineError> {
    let bad = |what: String| {
        FormatError::format(source, format!("the contacts at step {}: {what}", f.step))
    };
    if let Some(sides) = c.sides
        && (sides - f.sides).abs().max_element() > 1e-9 * f.sides.max_element()
    {
        return Err(bad(format!(
            "the box is {sides}, the particles' {}: the two files are not of one run",
            f.sides
        ))
        .into());
    }
    let ids: HashSet<i64> = f.id.iter().copied().collect();
    let mut first: HashMap<(i64, i64), DVec3> = HashMap::with_capacity(c.contacts.len());
    let mut kept = Vec::with_capacity(c.contacts.len());
    for k in c.contacts {
        for id in [k.a, k.b] {
            if !ids.contains(&id) {
                return Err(bad(format!(
                    "a contact names particle {id}, which the particle frame does not hold: the two files are not of one run"
                )).into());
            }
        }
        if k.a == k.b {
            return Err(bad(format!("particle {} in contact with itself", k.a)).into());
        }
        if !k.force.is_finite() {
            return Err(bad(format!(
                "the force between {} and {} is not finite",
                k.a, k.b
            ))
            .into());
        }
        // the force on the lower id by the higher, whichever side listed it
        let (key, on_low) = if k.a < k.b {
            ((k.a, k.b), k.force)
        } else {
            ((k.b, k.a), -k.force)
        };
        match first.get(&key) {
            None => {
                first.insert(key, on_low);
                kept.push(k);
            }
            Some(seen)
                if (*seen - on_low).length() <= 1e-9 * seen.length().max(on_low.length()) => {}
            Some(seen) => {
                return Err(bad(format!(
                    "the pair {} {} is listed twice with different forces ({seen} and {on_low} on {}): \
                     a pair is one contact",
                    key.0, key.1, key.0
                )).into());
            }
        }
    }
    Ok(kept)
}

/// The most records of a frame reserved for before they are read: a
/// count in a header is the file's word, not yet a fact.
const RESERVE: usize = 1 << 20;

/// The lines of a text file, with the number and text of the last one
/// read for errors, which quote at most a short excerpt of it
/// ([`cg_model::excerpt`]).
struct Cursor<'a> {
    lines: std::iter::Enumerate<std::str::Lines<'a>>,
    at: usize,
    raw: &'a str,
    size: usize,
    path: &'a Path,
}

impl<'a> Cursor<'a> {
    fn new(text: &'a str, path: &'a Path) -> Self {
        Self {
            lines: text.lines().enumerate(),
            at: 0,
            raw: "",
            size: text.len(),
            path,
        }
    }

    fn next_line(&mut self) -> Option<String> {
        let (k, l) = self.lines.next()?;
        self.at = k + 1;
        self.raw = l;
        Some(l.trim().to_string())
    }

    /// The next line, which must be there (it holds `what`).
    fn line(&mut self, what: &str) -> Result<String, EngineError> {
        self.next_line().ok_or_else(|| {
            FormatError::format(self.path, format!("ends before {what}: truncated?")).into()
        })
    }

    /// The next line, which must be `item`.
    fn expect(&mut self, item: &str) -> Result<(), EngineError> {
        let s = self.line(item)?;
        if s == item {
            Ok(())
        } else {
            Err(self.bad(format!("expected '{item}', found {}", quote(&s))))
        }
    }

    fn bad(&self, what: String) -> EngineError {
        FormatError::format(self.path, format!("line {}: {what}", self.at)).into()
    }

    /// An error about `token` of the current line: where it is, and a short
    /// excerpt of it.
    fn bad_token(&self, token: &str, what: &str) -> EngineError {
        FormatError::format(
            self.path,
            format!(
                "line {}, column {}: {} {what}",
                self.at,
                cg_model::excerpt::column(self.raw, token),
                quote(token)
            ),
        )
        .into()
    }

    fn number(&self, s: &str) -> Result<f64, EngineError> {
        s.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| self.bad_token(s, "is not a finite number"))
    }

    /// A count of `what` read from the file, each of which takes at least
    /// `bytes_each` bytes of it: a count the file cannot hold is refused
    /// before anything is allocated for it.
    fn count(&self, s: &str, what: &str, bytes_each: usize) -> Result<usize, EngineError> {
        let n: usize = s
            .parse()
            .map_err(|_| self.bad_token(s, &format!("is not a count of {what}")))?;
        if n.saturating_mul(bytes_each) > self.size {
            return Err(self.bad_token(
                s,
                &format!(
                    "{what}, more than the file's {} bytes can hold (each takes at least {bytes_each}): a \
                     damaged or foreign header",
                    self.size
                ),
            ));
        }
        Ok(n)
    }
}

/// What an import wrote.
#[derive(Debug, Clone)]
pub struct Imported {
    /// Frames written.
    pub frames: usize,
    /// Particles per frame.
    pub n: usize,
    /// The volume fraction of the first frame.
    pub phi: f64,
    /// Strain of the last frame.
    pub strain: f64,
    /// What looked doubtful (a mean velocity that suggests the other
    /// frame, say), for the user to see.
    pub notes: Vec<String>,
}

/// Write `frames` (read from `source`) as a run folder `dir`, which must
/// not hold a run: the particles, the contacts and the series rebuilt with
/// the contact law of `params` at time step `dt` (time units; time is
/// `step * dt`), velocities taken in `frame`. The run's `system.n`,
/// `system.phi` and `shear.strain` are the frames'.
pub fn write_folder(
    frames: &[DumpFrame],
    params: &Params,
    dt: f64,
    frame: Frame,
    source: &Path,
    dir: &Path,
) -> Result<Imported, EngineError> {
    if !(dt > 0.0 && dt.is_finite()) {
        return Err(ModelError::InvalidParam {
            key: "dt".into(),
            value: dt.to_string(),
            reason: "must be the LAMMPS run's positive time step".into(),
        }
        .into());
    }
    if cg_format::files::holds_a_run(dir) {
        return Err(FormatError::Output {
            path: dir.to_path_buf(),
            message: "already holds a run: import into a new folder".into(),
        }
        .into());
    }
    if std::fs::read_dir(dir).is_ok_and(|mut d| d.next().is_some()) {
        return Err(FormatError::Output {
            path: dir.to_path_buf(),
            message: "exists and is not empty: import into a new folder".into(),
        }
        .into());
    }
    check_frames(frames, params.shear.rate, dt, source)?;
    let n = frames[0].id.len();
    let first = state_of(&frames[0], params, dt, frame);
    let notes = frame_notes(&first, params.shear.rate, frame);
    let mut p = params.clone();
    p.system.n = n;
    p.system.phi = first.phi();
    p.shear.strain = state_of(frames.last().expect("a frame"), params, dt, frame).strain();
    let p = p.validate().map_err(|e| match e {
        ModelError::InvalidParam { key, value, reason }
            if key == "system.phi" || key == "system.n" =>
        {
            FormatError::format(
                source,
                format!("its particles give {key} = {value}, which cg refuses: {reason}"),
            )
        }
        other => other.into(),
    })?;
    let protocol = Protocol {
        insert_phi: 0.0,
        insert_side: 0.0,
        side: first.sim_box.ly,
        phi: first.phi(),
        compress_steps: 0,
        relax_steps: 0,
        residual_force: f64::NAN,
        max_overlap: f64::NAN,
        coordination: f64::NAN,
        description: format!(
            "imported from {} ({} frames; velocities with the {} at rest; contacts and series rebuilt from the \
             contact law)",
            source.display(),
            frames.len(),
            if frame == Frame::Lower {
                "lower boundary"
            } else {
                "box centre"
            }
        ),
    };
    // the folder appears whole or not at all: written under a hidden name,
    // renamed into place once complete
    let name = dir
        .file_name()
        .map_or("import".into(), |n| n.to_string_lossy().into_owned());
    let work = dir.with_file_name(format!(".{name}.importing"));
    let _ = std::fs::remove_dir_all(&work);
    std::fs::create_dir_all(&work).map_err(|e| FormatError::io(&work, e))?;
    let written = write_run(frames, &p, &protocol, dt, frame, source, &work);
    if written.is_err() {
        let _ = std::fs::remove_dir_all(&work);
    }
    let last_strain = written?;
    std::fs::rename(&work, dir).map_err(|e| {
        let _ = std::fs::remove_dir_all(&work);
        FormatError::io(dir, e)
    })?;
    Ok(Imported {
        frames: frames.len(),
        n,
        phi: first.phi(),
        strain: last_strain,
        notes,
    })
}

/// What looks doubtful in the first frame, as taken in `frame`: a mean x
/// velocity near the boundary speed suggests the velocities are in the
/// other frame.
fn frame_notes(first: &State, rate: f64, frame: Frame) -> Vec<String> {
    let mut notes = Vec::new();
    let b = first.sim_box;
    let mean_vx =
        first.particles.vel.iter().map(|v| v.x).sum::<f64>() / first.particles.len() as f64;
    if mean_vx.abs() > 0.25 * rate * b.ly {
        notes.push(format!(
            "the mean x velocity of the first frame is {mean_vx:.4} with the {} at rest, where shear rate {} \
             and height {:.4} make the boundary speed {:.4}: are the velocities in the other frame (--frame)?",
            if frame == Frame::Lower { "lower boundary" } else { "box centre" },
            rate,
            b.ly,
            0.5 * rate * b.ly
        ));
    }
    notes
}

/// Refuse frames that are not one sheared packing: a changing particle
/// count or box, steps that do not increase, repeated ids, radii that are
/// not positive, or a tilt that the shear rate and time step do not give
/// (`rate ly step dt`, folded, to half a step's tilt).
fn check_frames(
    frames: &[DumpFrame],
    rate: f64,
    dt: f64,
    source: &Path,
) -> Result<(), EngineError> {
    let bad = |f: &DumpFrame, what: String| {
        FormatError::format(source, format!("the frame at step {}: {what}", f.step))
    };
    let first = &frames[0];
    let n = first.id.len();
    for (k, f) in frames.iter().enumerate() {
        if f.id.len() != n {
            return Err(bad(
                f,
                format!(
                    "{} particles, the first frame {n}: the import needs one set of particles",
                    f.id.len()
                ),
            )
            .into());
        }
        if (f.sides - first.sides).abs().max_element() > 1e-9 * first.sides.max_element() {
            return Err(bad(
                f,
                format!(
                    "the box is {}, the first frame's {}: the box must not change",
                    f.sides, first.sides
                ),
            )
            .into());
        }
        if k > 0 && f.step <= frames[k - 1].step {
            return Err(bad(
                f,
                format!(
                    "it follows the frame at step {}: steps must increase",
                    frames[k - 1].step
                ),
            )
            .into());
        }
        let mut ids = f.id.clone();
        ids.sort_unstable();
        if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
            return Err(bad(f, format!("particle id {} appears twice", w[0])).into());
        }
        // folding a position from far away loses its digits (1e300 folds
        // to 0): a million box lengths keep 1e-10 of a side
        let far = 1e6 * f.sides.max_element();
        if let Some(k) = f
            .pos
            .iter()
            .position(|p| (*p - f.lo).abs().max_element() > far)
        {
            return Err(bad(
                f,
                format!(
                    "particle id {} is at ({:.6e}, {:.6e}, {:.6e}), more than a million box lengths from the box: \
                     its position cannot be folded into the box without losing its digits",
                    f.id[k], f.pos[k].x, f.pos[k].y, f.pos[k].z
                ),
            ).into());
        }
        if let Some(r) = f.radius.iter().find(|r| **r <= 0.0) {
            return Err(bad(f, format!("a radius of {r}: radii must be positive")).into());
        }
        let want = wrap_centered(rate * f.sides.y * f.step as f64 * dt, f.sides.x);
        let off = wrap_centered(f.xy - want, f.sides.x).abs();
        if off > 1e-6 * f.sides.x + 0.5 * rate * f.sides.y * dt {
            return Err(bad(
                f,
                format!(
                    "the box tilt is {}, where shear rate {rate} and time step {dt} give {want:.6} after {} steps: \
                     give the run's --rate and --dt (the shear must start at step 0)",
                    wrap_centered(f.xy, f.sides.x),
                    f.step
                ),
            ).into());
        }
    }
    Ok(())
}

/// The run folder of `frames` in `dir`: the particle, contact and series
/// tables (a part a frame, the contacts and the series row rebuilt with the
/// contact law of `p`), run.toml and a finished status. Returns the strain
/// of the last frame.
fn write_run(
    frames: &[DumpFrame],
    p: &cg_model::params::Valid,
    protocol: &Protocol,
    dt: f64,
    frame: Frame,
    source: &Path,
    dir: &Path,
) -> Result<f64, EngineError> {
    let meta = |kind: &str| cg_format::schema::metadata(kind, p, protocol);
    let particles = PartWriter::create(dir.join(files::PARTICLES), meta("particles"))?;
    let contacts = PartWriter::create(dir.join(files::CONTACTS), meta("contacts"))?;
    let series = PartWriter::create(dir.join(files::SERIES), meta("series"))?;
    let model = p.contact_model();
    let mut last_strain = 0.0;
    for (k, f) in frames.iter().enumerate() {
        let mut state = state_of(f, p, dt, frame);
        if state.strain() < last_strain {
            return Err(FormatError::format(
                source,
                format!(
                    "the frame at step {} comes before the one ahead of it: frames must be in step order",
                    f.step
                ),
            ).into());
        }
        last_strain = state.strain();
        cg_model::with_drive!(p, |drive| {
            let mut stepper = Stepper::for_numerics(&mut state, &p.numerics);
            let mut forces = stepper.start_forces(&mut state, &model, &drive);
            let mut touching = stepper.contacts(&state, &model, &drive);
            if !(forces.virial.iter().all(|v| v.is_finite()) && forces.max_overlap.is_finite()) {
                return Err(FormatError::format(
                    source,
                    format!(
                        "the frame at step {}: non-finite forces (two particles at the same place?)",
                        f.step
                    ),
                ).into());
            }
            if let Some(given) = &f.contacts {
                touching = source_pairs(&state, f, given, source)?;
                forces = summary_of(&touching);
            }
            let row = SeriesRow::measure(&state, &drive, &forces, &EnergyAccount::default());
            if !(row.pressure().is_finite() && row.shear_stress().is_finite()) {
                return Err(FormatError::format(
                    source,
                    format!(
                        "the frame at step {}: its contact forces give a stress that is not finite",
                        f.step
                    ),
                )
                .into());
            }
            particles.write(k as u64, &cg_format::schema::particle_batch(&state, &drive))?;
            contacts.write(
                k as u64,
                &cg_format::schema::contact_batch(&state, &touching),
            )?;
            series.write(k as u64, &cg_format::schema::series_batch(&[row]))?;
            Ok::<(), EngineError>(())
        })?;
    }
    cg_format::atomic::write(&dir.join(files::CONFIG), p.to_toml().as_bytes())?;
    Status {
        phase: Phase::Finished,
        step: frames.last().map_or(0, |f| f.step),
        total_steps: frames.last().map_or(0, |f| f.step),
        strain: last_strain,
        strain_total: last_strain,
        message: Some(format!("imported from {}", source.display())),
    }
    .write(dir)?;
    Ok(last_strain)
}

/// The source's contacts of frame `f` as pairs of `state` (whose particle
/// ids are the places of `f`'s ids in id order): each pair once (the first listing kept), the
/// branch vector and overlap from the positions through the image rule,
/// listed pairs that neither touch nor push left out.
fn source_pairs(
    state: &State,
    f: &DumpFrame,
    given: &[SourceContact],
    source: &Path,
) -> Result<Vec<(usize, usize, PairContact)>, EngineError> {
    let mut ids = f.id.clone();
    ids.sort_unstable();
    let bad = |what: String| {
        FormatError::format(source, format!("the contacts at step {}: {what}", f.step))
    };
    // the stepper may have reordered the particles for locality; their ids
    // are their places in id order
    let mut at = vec![0; ids.len()];
    for (k, &id) in state.particles.id.iter().enumerate() {
        at[id as usize] = k;
    }
    let index = |id: i64| {
        ids.binary_search(&id).map(|k| at[k]).map_err(|_| {
            bad(format!(
                "a contact names particle {id}, which the particle frame does not hold"
            ))
        })
    };
    let p = &state.particles;
    let mut pairs = Vec::with_capacity(given.len());
    for c in given {
        let (i, j) = (index(c.a)?, index(c.b)?);
        let branch = state.sim_box.minimum_image(p.pos[i] - p.pos[j]).d;
        let overlap = p.radius[i] + p.radius[j] - branch.length();
        if overlap <= 0.0 && c.force == DVec3::ZERO {
            continue;
        }
        pairs.push((
            i,
            j,
            PairContact {
                force: c.force,
                branch,
                overlap,
                normal_force: c.force.dot(branch.normalize_or_zero()),
                // the source's dashpot is not in its file
                normal_velocity: f64::NAN,
            },
        ));
    }
    Ok(pairs)
}

/// What a force evaluation would have summed over `pairs`: their count,
/// largest overlap and virial (the source's law's elastic energy is not
/// known: NaN).
fn summary_of(pairs: &[(usize, usize, PairContact)]) -> ForceSummary {
    let mut s = ForceSummary {
        elastic_energy: f64::NAN,
        contacts: pairs.len() as u64,
        ..ForceSummary::default()
    };
    for (_, _, c) in pairs {
        s.max_overlap = s.max_overlap.max(c.overlap);
        for (v, x) in s
            .virial
            .iter_mut()
            .zip(cg_model::observe::outer(c.force, c.branch))
        {
            *v += x;
        }
    }
    s
}

/// The state of one dump frame in our box and conventions.
fn state_of(f: &DumpFrame, params: &Params, dt: f64, frame: Frame) -> State {
    let sim_box = LeesEdwardsBox {
        lx: f.sides.x,
        ly: f.sides.y,
        lz: f.sides.z,
        offset: wrap_centered(f.xy, f.sides.x),
        shear_rate: params.shear.rate,
    };
    let mut order: Vec<usize> = (0..f.id.len()).collect();
    order.sort_by_key(|&k| f.id[k]);
    let shift = match frame {
        Frame::Lower => 0.5 * params.shear.rate * sim_box.ly,
        Frame::Centre => 0.0,
    };
    let pos = order
        .iter()
        .map(|&k| sim_box.wrap(f.pos[k] - f.lo).0)
        .collect();
    let mut particles = Particles::new(
        order.iter().map(|&k| f.radius[k]).collect(),
        params.system.density,
        pos,
    );
    particles.vel = order
        .iter()
        .map(|&k| f.vel[k] - DVec3::new(shift, 0.0, 0.0))
        .collect();
    State {
        particles,
        sim_box,
        step: f.step,
        dt,
        crossing_momentum: 0.0,
        clock: Default::default(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use super::lammps::tests::DUMP;

    #[test]
    fn frames_that_are_not_one_sheared_packing_are_refused() {
        // two frames 100 steps apart at rate 0.2, dt 0.01, a box of 10:
        // the tilt grows by 0.2 * 10 * 1.0 = 2 between them
        let frame = |step: u64, xy: f64| DumpFrame {
            step,
            lo: DVec3::ZERO,
            sides: DVec3::splat(10.0),
            xy,
            id: vec![1, 2],
            radius: vec![0.5, 0.5],
            pos: vec![DVec3::splat(1.0), DVec3::splat(3.0)],
            vel: vec![DVec3::ZERO; 2],
            contacts: None,
        };
        let ok = [frame(0, 0.0), frame(100, 2.0)];
        assert!(check_frames(&ok, 0.2, 0.01, Path::new("d")).is_ok());
        let mut cases: Vec<(Vec<DumpFrame>, &str)> = vec![
            (vec![frame(0, 0.0), frame(0, 0.0)], "steps must increase"),
            (
                vec![frame(0, 0.0), frame(100, 3.0)],
                "give the run's --rate and --dt",
            ),
        ];
        let mut twice = frame(0, 0.0);
        twice.id = vec![4, 4];
        cases.push((vec![twice], "id 4 appears twice"));
        let mut far = frame(0, 0.0);
        far.pos[1].x = 1e300;
        cases.push((vec![far], "more than a million box lengths"));
        let mut flat = frame(0, 0.0);
        flat.radius[1] = 0.0;
        cases.push((vec![flat], "radii must be positive"));
        let mut wider = frame(100, 2.0);
        wider.sides.x = 11.0;
        cases.push((vec![frame(0, 0.0), wider], "the box must not change"));
        for (frames, needle) in cases {
            let e = check_frames(&frames, 0.2, 0.01, Path::new("d"))
                .unwrap_err()
                .to_string();
            assert!(e.contains(needle), "expected '{needle}' in: {e}");
        }
    }

    #[test]
    fn velocities_in_the_other_frame_are_noted() {
        let f = &parse_lammps_dump(DUMP, Path::new("d")).unwrap()[0];
        let mut p = Params::default();
        p.shear.rate = 0.2;
        // cg's own velocities (centre at rest) taken as LAMMPS's: every vx
        // shifted by rate ly / 2 = 1
        let mut s = state_of(f, &p, 0.01, Frame::Centre);
        s.particles.vel.iter_mut().for_each(|v| v.x = 0.0);
        assert!(frame_notes(&s, 0.2, Frame::Centre).is_empty());
        s.particles.vel.iter_mut().for_each(|v| v.x = -1.0);
        let notes = frame_notes(&s, 0.2, Frame::Lower);
        assert!(
            notes.len() == 1 && notes[0].contains("--frame"),
            "{notes:?}"
        );
    }

    /// `state` as a frame another code wrote, at the step whose tilt it
    /// has (rate 0.1, dt 0.01).
    fn frame_of(state: &State, step: u64) -> DumpFrame {
        let b = state.sim_box;
        DumpFrame {
            step,
            lo: DVec3::ZERO,
            sides: DVec3::new(b.lx, b.ly, b.lz),
            xy: wrap_centered(0.1 * b.ly * step as f64 * 0.01, b.lx),
            id: (0..state.particles.len() as i64).collect(),
            radius: state.particles.radius.clone(),
            pos: state.particles.pos.clone(),
            vel: state.particles.vel.clone(),
            contacts: None,
        }
    }

    fn params() -> Params {
        let mut p = Params::default();
        p.shear.rate = 0.1;
        p
    }

    #[test]
    fn the_sources_contacts_give_the_stress_the_rebuild_gives() {
        // A rebuilt import's own contacts handed back as a source's, in the
        // ways sources list them (some from the other side with the force
        // negated, some twice, with a listed pair that does not touch),
        // must give the same series: the virial summed here against the
        // narrow phase's. 1e-12 relative is the round-off of summing some
        // hundred terms in another order.
        let mut rng = cg_model::rng::Rng::new(7);
        let mut state = crate::test_support::random_state(&mut rng, 60, [8.0, 8.0, 8.0], 0.0);
        state
            .particles
            .vel
            .iter_mut()
            .for_each(|v| *v = rng.point(DVec3::splat(-0.1), DVec3::splat(0.1)));
        let frames = vec![frame_of(&state, 250), frame_of(&state, 1000)];
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a"), dir.path().join("b"));
        let p = params().validate().unwrap();
        write_folder(&frames, &p, 0.01, Frame::Centre, Path::new("src"), &a).unwrap();
        let rebuilt = cg_format::read::read_contacts(&a.join(files::CONTACTS)).unwrap();
        let given: Vec<ContactFrame> = rebuilt
            .iter()
            .zip(&frames)
            .map(|(c, f)| {
                let mut list = vec![SourceContact {
                    a: 0,
                    b: 1,
                    force: DVec3::ZERO,
                }];
                for k in 0..c.i.len() {
                    let (i, j, force) = (i64::from(c.i[k]), i64::from(c.j[k]), c.force[k]);
                    list.push(if k % 2 == 0 {
                        SourceContact { a: i, b: j, force }
                    } else {
                        SourceContact {
                            a: j,
                            b: i,
                            force: -force,
                        }
                    });
                    if k % 3 == 0 {
                        list.push(SourceContact {
                            a: j,
                            b: i,
                            force: -force,
                        });
                    }
                }
                ContactFrame {
                    step: f.step,
                    sides: None,
                    contacts: list,
                }
            })
            .collect();
        let mut with = frames.clone();
        assert_eq!(
            attach_contacts(&mut with, given, Path::new("src.local")).unwrap(),
            0
        );
        write_folder(&with, &p, 0.01, Frame::Centre, Path::new("src"), &b).unwrap();
        let (sa, sb) = (
            cg_format::read::read_table(&a.join(files::SERIES)).unwrap(),
            cg_format::read::read_table(&b.join(files::SERIES)).unwrap(),
        );
        for col in [
            "p",
            "tau",
            "sxx",
            "syy",
            "szz",
            "sxy",
            "coordination",
            "max_overlap",
        ] {
            let (x, y) = (sa.f64s(col).unwrap(), sb.f64s(col).unwrap());
            for (x, y) in x.iter().zip(&y) {
                assert!(
                    (x - y).abs() <= 1e-12 * x.abs().max(1e-300),
                    "{col}: {x} vs {y}"
                );
            }
        }
        let again = cg_format::read::read_contacts(&b.join(files::CONTACTS)).unwrap();
        assert_eq!(again[1].i.len(), rebuilt[1].i.len());
        assert!(
            rebuilt[1].i.len() > 20,
            "the packing has contacts to compare"
        );
    }

    #[test]
    fn a_source_contact_across_the_sheared_boundary() {
        // i near the bottom, j near the top: j's image below sits at
        // (x_j - offset, y_j - ly), so with offset 2.5 the branch from it
        // to i is (0.3, 0.6, 0), by hand.
        let mut p = Particles::new(
            vec![0.5, 0.5],
            1.0,
            vec![DVec3::new(1.0, 0.4, 5.0), DVec3::new(3.2, 9.8, 5.0)],
        );
        p.vel = vec![DVec3::ZERO; 2];
        let state = State {
            particles: p,
            sim_box: LeesEdwardsBox {
                lx: 10.0,
                ly: 10.0,
                lz: 10.0,
                offset: 2.5,
                shear_rate: 0.1,
            },
            step: 0,
            dt: 0.01,
            crossing_momentum: 0.0,
            clock: Default::default(),
        };
        // the tilt 2.5 is rate ly step dt at step 250
        let mut frame = frame_of(&state, 250);
        assert_eq!(frame.xy, 2.5);
        let force = DVec3::new(0.7, 2.0, 0.0);
        let n = attach_contacts(
            std::slice::from_mut(&mut frame),
            vec![
                ContactFrame {
                    step: 250,
                    sides: None,
                    contacts: vec![SourceContact { a: 0, b: 1, force }],
                },
                ContactFrame {
                    step: 900,
                    sides: None,
                    contacts: vec![],
                },
            ],
            Path::new("c"),
        )
        .unwrap();
        assert_eq!(
            n, 1,
            "the contact frame at a step with no particles is counted"
        );
        let s = state_of(&frame, &params(), 0.01, Frame::Centre);
        let pairs =
            source_pairs(&s, &frame, frame.contacts.as_ref().unwrap(), Path::new("c")).unwrap();
        assert_eq!(pairs.len(), 1);
        let c = pairs[0].2;
        assert!(
            (c.branch - DVec3::new(0.3, 0.6, 0.0)).length() < 1e-12,
            "{}",
            c.branch
        );
        assert!((c.overlap - (1.0 - 0.45f64.sqrt())).abs() < 1e-12);
        let sum = summary_of(&pairs);
        assert!(
            (sum.virial[3] - 0.7 * 0.6).abs() < 1e-12 && (sum.virial[1] - 2.0 * 0.6).abs() < 1e-12
        );
        let twice = |other: DVec3| {
            vec![
                SourceContact { a: 0, b: 1, force },
                SourceContact {
                    a: 1,
                    b: 0,
                    force: other,
                },
            ]
        };
        for (contacts, sides, needle) in [
            (
                vec![SourceContact { a: 0, b: 5, force }],
                None,
                "particle 5, which the particle frame does not hold",
            ),
            (
                vec![SourceContact { a: 1, b: 1, force }],
                None,
                "in contact with itself",
            ),
            (
                vec![SourceContact {
                    a: 0,
                    b: 1,
                    force: DVec3::new(f64::INFINITY, 0.0, 0.0),
                }],
                None,
                "not finite",
            ),
            (
                twice(2.0 * force),
                None,
                "listed twice with different forces",
            ),
            (
                twice(-force),
                Some(DVec3::splat(11.0)),
                "the box is [11, 11, 11]",
            ),
        ] {
            let mut f = frame_of(&state, 250);
            let e = attach_contacts(
                std::slice::from_mut(&mut f),
                vec![ContactFrame {
                    step: 250,
                    sides,
                    contacts,
                }],
                Path::new("c"),
            )
            .unwrap_err()
            .to_string();
            assert!(
                e.starts_with("c: ") && e.contains(needle),
                "expected '{needle}' in: {e}"
            );
        }
        // the other side's listing, the force negated, is the same contact
        let mut f = frame_of(&state, 250);
        attach_contacts(
            std::slice::from_mut(&mut f),
            vec![ContactFrame {
                step: 250,
                sides: Some(DVec3::splat(10.0)),
                contacts: twice(-force),
            }],
            Path::new("c"),
        )
        .unwrap();
        assert_eq!(f.contacts.unwrap().len(), 1);
        let mut bare = frame_of(&state, 250);
        let e = attach_contacts(std::slice::from_mut(&mut bare), vec![], Path::new("c"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("no contacts at step 250"), "{e}");
    }
}
