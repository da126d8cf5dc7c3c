//! Runs made elsewhere, as run folders: a LAMMPS text dump or a MercuryDPM
//! `.data` file of a sheared packing becomes a folder that `cg analyse`,
//! `cg profile`, `cg layers`, `cg plot` and `cg export` read as they read
//! our own. ([`parse_mercury_data`] says how a `.data` file maps; the rest
//! of this page is the LAMMPS dump's, and the writing shared by both.)
//!
//! What a dump holds, each frame: the step, the box (orthogonal, or
//! triclinic with an `xy` tilt) and a row per particle with the columns its
//! `ITEM: ATOMS` line names, in any order: `id`, `radius` (or `diameter`),
//! `x y z` (or unwrapped `xu yu zu`, or scaled `xs ys zs`), `vx vy vz`;
//! others (`type`, forces, ...) are ignored.
//!
//! How it maps:
//! - the box's `xy` tilt is the Lees-Edwards offset (folded into `[-lx/2,
//!   lx/2)`, so LAMMPS's box flips change nothing); `xz` and `yz` must be 0;
//! - positions are folded into our orthogonal box `[0, lx) x [0, ly) x [0,
//!   lz)` by the image rule: the same points of the periodic system;
//! - velocities: LAMMPS under `fix deform ... remap v` keeps them
//!   lab-frame with its lower boundary at rest (the streaming profile of
//!   `compute temp/deform` is `shear_rate (y - ylo)`), ours have the box
//!   centre at rest (`shear_rate (y - ly/2)`): [`Frame::Lower`] shifts every
//!   `vx` by `-shear_rate ly / 2`; [`Frame::Centre`] takes them as they are;
//! - time is `step * dt` and strain `shear_rate * time`, from the parameters
//!   given (a dump has neither);
//! - particles are numbered 0 to n-1 in the order of their LAMMPS ids;
//! - contacts and the series row of each frame are rebuilt from the
//!   positions, velocities and the contact law of the parameters (the
//!   dashpot with each frame's velocities), as a run computes them.

use std::path::Path;

use glam::DVec3;

use crate::boundary::{LeesEdwardsBox, wrap_centered};
use crate::error::SimError;
use crate::folder::files;
use crate::integrate::Stepper;
use crate::observe::{EnergyAccount, SeriesRow};
use crate::output::PartWriter;
use crate::params::Params;
use crate::prepare::Protocol;
use crate::run::{Phase, Status};
use crate::state::{Particles, State};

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
    /// LAMMPS ids.
    pub id: Vec<i64>,
    /// Radii, length units.
    pub radius: Vec<f64>,
    /// Positions, length units.
    pub pos: Vec<DVec3>,
    /// Velocities, length/time units.
    pub vel: Vec<DVec3>,
}

/// Parse a LAMMPS text dump (`dump ... custom`), every frame. `path` names
/// the file in errors, which also give the line.
pub fn parse_lammps_dump(text: &str, path: &Path) -> Result<Vec<DumpFrame>, SimError> {
    let mut c = Cursor::new(text, path);
    let mut frames = Vec::new();
    while let Some(l) = c.next_line() {
        if l.is_empty() {
            continue;
        }
        if l != "ITEM: TIMESTEP" {
            return Err(c.bad(format!(
                "expected 'ITEM: TIMESTEP', found '{l}': not a LAMMPS text dump"
            )));
        }
        let s = c.line("the step")?;
        let step: u64 = s
            .parse()
            .map_err(|_| c.bad(format!("'{s}' is not a step (a count from 0)")))?;
        c.expect("ITEM: NUMBER OF ATOMS")?;
        let s = c.line("the atom count")?;
        let n: usize = s
            .parse()
            .map_err(|_| c.bad(format!("'{s}' is not an atom count")))?;
        let (lo, sides, xy) = read_box(&mut c)?;
        let columns = Columns::of(&mut c)?;
        let mut f = DumpFrame {
            step,
            lo,
            sides,
            xy,
            id: Vec::with_capacity(n),
            radius: Vec::with_capacity(n),
            pos: Vec::with_capacity(n),
            vel: Vec::with_capacity(n),
        };
        for _ in 0..n {
            columns.read_atom(&mut c, &mut f)?;
        }
        frames.push(f);
    }
    if frames.is_empty() {
        return Err(SimError::format(
            path,
            "holds no frame: not a LAMMPS text dump",
        ));
    }
    Ok(frames)
}

/// The lines of a dump, with the number of the last one read for errors.
struct Cursor<'a> {
    lines: std::iter::Enumerate<std::str::Lines<'a>>,
    at: usize,
    path: &'a Path,
}

impl<'a> Cursor<'a> {
    fn new(text: &'a str, path: &'a Path) -> Self {
        Self {
            lines: text.lines().enumerate(),
            at: 0,
            path,
        }
    }

    fn next_line(&mut self) -> Option<String> {
        let (k, l) = self.lines.next()?;
        self.at = k + 1;
        Some(l.trim().to_string())
    }

    /// The next line, which must be there (it holds `what`).
    fn line(&mut self, what: &str) -> Result<String, SimError> {
        self.next_line()
            .ok_or_else(|| SimError::format(self.path, format!("ends before {what}: truncated?")))
    }

    /// The next line, which must be `item`.
    fn expect(&mut self, item: &str) -> Result<(), SimError> {
        let s = self.line(item)?;
        if s == item {
            Ok(())
        } else {
            Err(self.bad(format!("expected '{item}', found '{s}'")))
        }
    }

    fn bad(&self, what: String) -> SimError {
        SimError::format(self.path, format!("line {}: {what}", self.at))
    }

    fn number(&self, s: &str) -> Result<f64, SimError> {
        s.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| self.bad(format!("'{s}' is not a finite number")))
    }
}

/// The `ITEM: BOX BOUNDS` block: the box's lower corner, its sides and its
/// `xy` tilt.
fn read_box(c: &mut Cursor<'_>) -> Result<(DVec3, DVec3, f64), SimError> {
    let s = c.line("BOX BOUNDS")?;
    let Some(kind) = s.strip_prefix("ITEM: BOX BOUNDS") else {
        return Err(c.bad(format!("expected 'ITEM: BOX BOUNDS', found '{s}'")));
    };
    let flags: Vec<&str> = kind.split_whitespace().rev().take(3).collect();
    if flags.len() != 3 || flags.iter().any(|f| *f != "pp") {
        return Err(c.bad(format!(
            "the box is not periodic in every direction ('{}'): a Lees-Edwards box is",
            kind.trim()
        )));
    }
    let width = if kind.split_whitespace().next() == Some("xy") {
        3
    } else {
        2
    };
    let mut bounds = [[0.0; 3]; 3];
    for row in &mut bounds {
        let s = c.line("the box bounds")?;
        let v: Vec<&str> = s.split_whitespace().collect();
        if v.len() != width {
            return Err(c.bad(format!("a box bound line needs {width} numbers: '{s}'")));
        }
        for (j, x) in v.iter().enumerate() {
            row[j] = c.number(x)?;
        }
    }
    let [xy, xz, yz] = [bounds[0][2], bounds[1][2], bounds[2][2]];
    if xz != 0.0 || yz != 0.0 {
        return Err(c.bad(format!(
            "the box tilts in xz ({xz}) or yz ({yz}): only the xy tilt of simple shear in x along y \
             maps onto a Lees-Edwards box"
        )));
    }
    // a tilted box's dump gives the bounds of the box that encloses it
    let lo = DVec3::new(bounds[0][0] - xy.min(0.0), bounds[1][0], bounds[2][0]);
    let hi = DVec3::new(bounds[0][1] - xy.max(0.0), bounds[1][1], bounds[2][1]);
    let sides = hi - lo;
    if sides.min_element() <= 0.0 {
        return Err(c.bad(format!(
            "the box has a side {} that is not positive",
            sides.min_element()
        )));
    }
    Ok((lo, sides, xy))
}

/// Where the columns the import reads sit in an `ITEM: ATOMS` line.
struct Columns {
    count: usize,
    id: usize,
    radius: usize,
    /// The column holds diameters.
    diameter: bool,
    pos: [usize; 3],
    /// Positions are scaled (`xs ys zs`, fractions of the cell).
    scaled: bool,
    vel: [usize; 3],
}

impl Columns {
    fn of(c: &mut Cursor<'_>) -> Result<Self, SimError> {
        let s = c.line("ITEM: ATOMS")?;
        let Some(names) = s.strip_prefix("ITEM: ATOMS") else {
            return Err(c.bad(format!("expected 'ITEM: ATOMS', found '{s}'")));
        };
        let names: Vec<&str> = names.split_whitespace().collect();
        let col = |options: &[&str]| {
            options
                .iter()
                .find_map(|o| names.iter().position(|n| n == o))
        };
        let need = |options: &[&str]| {
            col(options).ok_or_else(|| {
                c.bad(format!(
                    "the dump has no column {} (it has: {})",
                    options.join(" or "),
                    names.join(" ")
                ))
            })
        };
        let (radius, diameter) = match (col(&["radius"]), col(&["diameter"])) {
            (Some(r), _) => (r, false),
            (None, Some(d)) => (d, true),
            (None, None) => return Err(need(&["radius", "diameter"]).unwrap_err()),
        };
        let (pos, scaled) = if let Some(x) = col(&["x"]) {
            ([x, need(&["y"])?, need(&["z"])?], false)
        } else if let Some(x) = col(&["xu"]) {
            ([x, need(&["yu"])?, need(&["zu"])?], false)
        } else if let Some(x) = col(&["xs"]) {
            ([x, need(&["ys"])?, need(&["zs"])?], true)
        } else {
            return Err(need(&["x", "xu", "xs"]).unwrap_err());
        };
        Ok(Self {
            count: names.len(),
            id: need(&["id"])?,
            radius,
            diameter,
            pos,
            scaled,
            vel: [need(&["vx"])?, need(&["vy"])?, need(&["vz"])?],
        })
    }

    /// Read the next atom line into `f`.
    fn read_atom(&self, c: &mut Cursor<'_>, f: &mut DumpFrame) -> Result<(), SimError> {
        let s = c.line("every atom of the frame")?;
        let v: Vec<&str> = s.split_whitespace().collect();
        if v.len() != self.count {
            return Err(c.bad(format!(
                "{} values where the ATOMS line names {}",
                v.len(),
                self.count
            )));
        }
        let at = |j: usize| c.number(v[j]);
        let vec = |j: [usize; 3]| -> Result<DVec3, SimError> {
            Ok(DVec3::new(at(j[0])?, at(j[1])?, at(j[2])?))
        };
        f.id.push(
            v[self.id]
                .parse()
                .map_err(|_| c.bad(format!("'{}' is not an atom id", v[self.id])))?,
        );
        let r = at(self.radius)?;
        f.radius.push(if self.diameter { 0.5 * r } else { r });
        let p = vec(self.pos)?;
        f.pos.push(if self.scaled {
            f.lo + DVec3::new(
                p.x * f.sides.x + p.y * f.xy,
                p.y * f.sides.y,
                p.z * f.sides.z,
            )
        } else {
            p
        });
        f.vel.push(vec(self.vel)?);
        Ok(())
    }
}

/// Parse a MercuryDPM `.data` file (its documented 3D layout): per time, a
/// line `N time xmin ymin zmin xmax ymax zmax`, then N lines `x y z vx vy
/// vz rad q1 q2 q3 omex omey omez xi` (orientation, spin and `xi` ignored).
/// The file does not hold the Lees-Edwards shift: it is taken as `rate *
/// ly * time` (a shear started at time 0), and the step as `time / dt`
/// rounded. Particles keep the file's order as their ids.
pub fn parse_mercury_data(
    text: &str,
    path: &Path,
    rate: f64,
    dt: f64,
) -> Result<Vec<DumpFrame>, SimError> {
    let mut c = Cursor::new(text, path);
    let mut frames = Vec::new();
    while let Some(l) = c.next_line() {
        if l.is_empty() {
            continue;
        }
        let head: Vec<&str> = l.split_whitespace().collect();
        if head.len() != 8 {
            return Err(c.bad(format!(
                "expected 'N time xmin ymin zmin xmax ymax zmax' (8 values), found {}: not a MercuryDPM 3D .data file",
                head.len()
            )));
        }
        let n: usize = head[0]
            .parse()
            .map_err(|_| c.bad(format!("'{}' is not a particle count", head[0])))?;
        let v: Vec<f64> = head[1..]
            .iter()
            .map(|x| c.number(x))
            .collect::<Result<_, _>>()?;
        let (time, lo, hi) = (
            v[0],
            DVec3::new(v[1], v[2], v[3]),
            DVec3::new(v[4], v[5], v[6]),
        );
        let sides = hi - lo;
        if sides.min_element() <= 0.0 || time < 0.0 {
            return Err(
                c.bad("the domain needs positive sides and the time must not be negative".into())
            );
        }
        let mut f = DumpFrame {
            step: (time / dt).round() as u64,
            lo,
            sides,
            xy: rate * sides.y * time,
            id: (0..n as i64).collect(),
            radius: Vec::with_capacity(n),
            pos: Vec::with_capacity(n),
            vel: Vec::with_capacity(n),
        };
        for _ in 0..n {
            let s = c.line("every particle of the time step")?;
            let w: Vec<&str> = s.split_whitespace().collect();
            if w.len() != 14 {
                return Err(c.bad(format!(
                    "{} values where a 3D .data particle line has 14 (x y z vx vy vz rad q1 q2 q3 omex omey omez xi)",
                    w.len()
                )));
            }
            let x: Vec<f64> = w[..7]
                .iter()
                .map(|t| c.number(t))
                .collect::<Result<_, _>>()?;
            f.pos.push(DVec3::new(x[0], x[1], x[2]));
            f.vel.push(DVec3::new(x[3], x[4], x[5]));
            f.radius.push(x[6]);
        }
        frames.push(f);
    }
    if frames.is_empty() {
        return Err(SimError::format(
            path,
            "holds no time step: not a MercuryDPM .data file",
        ));
    }
    Ok(frames)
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
) -> Result<Imported, SimError> {
    if !(dt > 0.0 && dt.is_finite()) {
        return Err(SimError::InvalidParam {
            key: "dt".into(),
            value: dt.to_string(),
            reason: "must be the LAMMPS run's positive time step".into(),
        });
    }
    if crate::folder::holds_a_run(dir) {
        return Err(SimError::Output {
            path: dir.to_path_buf(),
            message: "already holds a run: import into a new folder".into(),
        });
    }
    if std::fs::read_dir(dir).is_ok_and(|mut d| d.next().is_some()) {
        return Err(SimError::Output {
            path: dir.to_path_buf(),
            message: "exists and is not empty: import into a new folder".into(),
        });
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
        SimError::InvalidParam { key, value, reason }
            if key == "system.phi" || key == "system.n" =>
        {
            SimError::format(
                source,
                format!("its particles give {key} = {value}, which cg refuses: {reason}"),
            )
        }
        other => other,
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
    std::fs::create_dir_all(&work).map_err(|e| SimError::io(&work, e))?;
    let written = write_run(frames, &p, &protocol, dt, frame, source, &work);
    if written.is_err() {
        let _ = std::fs::remove_dir_all(&work);
    }
    let last_strain = written?;
    std::fs::rename(&work, dir).map_err(|e| {
        let _ = std::fs::remove_dir_all(&work);
        SimError::io(dir, e)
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
fn check_frames(frames: &[DumpFrame], rate: f64, dt: f64, source: &Path) -> Result<(), SimError> {
    let bad = |f: &DumpFrame, what: String| {
        SimError::format(source, format!("the frame at step {}: {what}", f.step))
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
            ));
        }
        if (f.sides - first.sides).abs().max_element() > 1e-9 * first.sides.max_element() {
            return Err(bad(
                f,
                format!(
                    "the box is {}, the first frame's {}: the box must not change",
                    f.sides, first.sides
                ),
            ));
        }
        if k > 0 && f.step <= frames[k - 1].step {
            return Err(bad(
                f,
                format!(
                    "it follows the frame at step {}: steps must increase",
                    frames[k - 1].step
                ),
            ));
        }
        let mut ids = f.id.clone();
        ids.sort_unstable();
        if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
            return Err(bad(f, format!("particle id {} appears twice", w[0])));
        }
        if let Some(r) = f.radius.iter().find(|r| **r <= 0.0) {
            return Err(bad(f, format!("a radius of {r}: radii must be positive")));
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
            ));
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
    p: &crate::params::Valid,
    protocol: &Protocol,
    dt: f64,
    frame: Frame,
    source: &Path,
    dir: &Path,
) -> Result<f64, SimError> {
    let meta = |kind: &str| crate::schema::metadata(kind, p, protocol);
    let particles = PartWriter::create(dir.join(files::PARTICLES), meta("particles"))?;
    let contacts = PartWriter::create(dir.join(files::CONTACTS), meta("contacts"))?;
    let series = PartWriter::create(dir.join(files::SERIES), meta("series"))?;
    let model = p.contact_model();
    let mut last_strain = 0.0;
    for (k, f) in frames.iter().enumerate() {
        let mut state = state_of(f, p, dt, frame);
        if state.strain() < last_strain {
            return Err(SimError::format(
                source,
                format!(
                    "the frame at step {} comes before the one ahead of it: frames must be in step order",
                    f.step
                ),
            ));
        }
        last_strain = state.strain();
        crate::with_drive!(p, |drive| {
            let mut stepper = Stepper::new(&mut state, p.numerics.skin);
            let forces = stepper.start_forces(&mut state, &model, &drive);
            let touching = stepper.contacts(&state, &model, &drive);
            let row = SeriesRow::measure(&state, &drive, &forces, &EnergyAccount::default());
            if !(row.pressure().is_finite() && forces.max_overlap.is_finite()) {
                return Err(SimError::format(
                    source,
                    format!(
                        "the frame at step {}: non-finite forces (two particles at the same place?)",
                        f.step
                    ),
                ));
            }
            particles.write(k as u64, &crate::schema::particle_batch(&state, &drive))?;
            contacts.write(k as u64, &crate::schema::contact_batch(&state, &touching))?;
            series.write(k as u64, &crate::schema::series_batch(&[row]))?;
            Ok::<(), SimError>(())
        })?;
    }
    crate::atomic::write(&dir.join(files::CONFIG), p.to_toml().as_bytes())?;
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
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DUMP: &str = "ITEM: TIMESTEP
100
ITEM: NUMBER OF ATOMS
3
ITEM: BOX BOUNDS xy xz yz pp pp pp
-2.5 10 -2.5
0 10 0
0 10 0
ITEM: ATOMS vx type id x y z radius vy vz
1 1 7 -1.0 9.0 5 0.5 0 0
0 1 2 3.0 10.5 5 0.6 0 0
0 1 4 12.0 1.0 5 0.7 0 0
";

    #[test]
    fn a_triclinic_dump_in_any_column_order() {
        let f = &parse_lammps_dump(DUMP, Path::new("d")).unwrap()[0];
        assert_eq!((f.step, f.id.len(), f.xy), (100, 3, -2.5));
        assert_eq!(f.lo, DVec3::new(0.0, 0.0, 0.0));
        assert_eq!(f.sides, DVec3::new(10.0, 10.0, 10.0));
        assert_eq!(f.radius, vec![0.5, 0.6, 0.7]);
        assert_eq!(f.vel[0], DVec3::new(1.0, 0.0, 0.0));
        let mut p = Params::default();
        p.shear.rate = 0.2;
        let s = state_of(f, &p, 0.01, Frame::Lower);
        // ordered by id: 2, 4, 7
        assert_eq!(s.particles.radius, vec![0.6, 0.7, 0.5]);
        // every position in the box; the one above the top came back at the
        // bottom shifted by -offset (+2.5), the one beyond x folded by lx
        for q in &s.particles.pos {
            assert!(
                (0.0..10.0).contains(&q.x) && (0.0..10.0).contains(&q.y),
                "{q}"
            );
        }
        assert!((s.particles.pos[0] - DVec3::new(5.5, 0.5, 5.0)).length() < 1e-12);
        assert!((s.particles.pos[1] - DVec3::new(2.0, 1.0, 5.0)).length() < 1e-12);
        assert!((s.particles.pos[2] - DVec3::new(9.0, 9.0, 5.0)).length() < 1e-12);
        // the lower boundary at rest becomes the centre at rest
        assert!((s.particles.vel[2].x - (1.0 - 0.5 * 0.2 * 10.0)).abs() < 1e-12);
        assert_eq!((s.step, s.time()), (100, 1.0));
    }

    #[test]
    fn a_mercury_data_file_as_documented() {
        // written by hand to the documented 3D layout (no MercuryDPM here)
        let text = "2 0.5 0 0 0 10 10 10\n\
                    1 2 3 0.1 0 0 0.5 0 0 0 0 0 0 0\n\
                    4 9.5 6 -0.2 0 0 0.6 0 0 0 0 0 0 0\n\
                    2 1.0 0 0 0 10 10 10\n\
                    1.1 2 3 0.1 0 0 0.5 0 0 0 0 0 0 0\n\
                    4 9.6 6 -0.2 0 0 0.6 0 0 0 0 0 0 0\n";
        let f = parse_mercury_data(text, Path::new("m.data"), 0.1, 0.01).unwrap();
        assert_eq!(f.len(), 2);
        assert_eq!((f[0].step, f[1].step), (50, 100));
        // the shift the shear has made by then: rate ly t
        assert!((f[1].xy - 0.1 * 10.0 * 1.0).abs() < 1e-12);
        assert_eq!(f[0].radius, vec![0.5, 0.6]);
        assert_eq!(f[1].pos[0], DVec3::new(1.1, 2.0, 3.0));
        for (bad, needle) in [
            ("2 0.5 0 0 0 10 10\n", "8 values"),
            ("1 0.5 0 0 0 10 10 10\n1 2 3\n", "14 (x y z"),
            ("1 0.5 0 0 0 10 10 10\n", "truncated"),
        ] {
            let e = parse_mercury_data(bad, Path::new("m.data"), 0.1, 0.01)
                .unwrap_err()
                .to_string();
            assert!(e.contains(needle), "expected '{needle}' in: {e}");
        }
    }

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
        let open = DUMP.replace("pp pp pp", "pp ff pp");
        let e = parse_lammps_dump(&open, Path::new("d"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("not periodic"), "{e}");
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

    #[test]
    fn bad_dumps_are_refused_with_the_line() {
        for (text, needle) in [
            ("hello\n", "line 1: expected 'ITEM: TIMESTEP'"),
            (&DUMP[..DUMP.rfind("0 1 4").unwrap()], "truncated"),
            (
                &DUMP[..DUMP.len() - 6],
                "line 12: 7 values where the ATOMS line names 9",
            ),
            (&DUMP.replace("0 10 0\n0 10 0", "0 10 1\n0 10 0"), "xz"),
            (
                &DUMP.replace(" radius ", " r "),
                "no column radius or diameter",
            ),
            (
                &DUMP.replace("0 1 2 3.0", "0 1 2 nan"),
                "line 11: 'nan' is not a finite number",
            ),
            ("", "holds no frame"),
        ] {
            let e = parse_lammps_dump(text, Path::new("d"))
                .unwrap_err()
                .to_string();
            assert!(e.contains(needle), "expected '{needle}' in: {e}");
        }
    }
}
