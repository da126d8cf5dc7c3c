//! MercuryDPM's files: `.data` (particles), `.fstat` (contacts) and
//! `.restart` (box, time step, species, the Lees-Edwards boundary), in the
//! layouts its documentation and source give.

use std::path::Path;

use glam::DVec3;

use super::{ContactFrame, Cursor, DumpFrame, RESERVE, SourceContact};
use crate::error::EngineError;
use cg_format::FormatError;
use cg_model::boundary::wrap_centered;
use cg_model::contact::LinearSpringDashpot;
use cg_model::params::Params;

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
) -> Result<Vec<DumpFrame>, EngineError> {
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
        // each particle has a line of its own (whose 14 numbers are checked
        // as it is read)
        let n = c.count(head[0], "particles", 2)?;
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
            radius: Vec::with_capacity(n.min(RESERVE)),
            pos: Vec::with_capacity(n.min(RESERVE)),
            vel: Vec::with_capacity(n.min(RESERVE)),
            contacts: None,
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
        return Err(
            FormatError::format(path, "holds no time step: not a MercuryDPM .data file").into(),
        );
    }
    Ok(frames)
}

/// Parse a MercuryDPM `.fstat` file: per time, three header lines `# time
/// marker`, `# xmin ymin zmin xmax ymax zmax`, `# rmin rmax ...`, then a
/// line per contact and side: `t P I cx cy cz delta delta_t fn ft nx ny nz
/// tx ty tz`, the force on particle `P` being `fn n + ft t`. A pair is
/// written from both sides; a negative `I` is a wall, which a Lees-Edwards
/// box does not have. The step of a time is `time / dt` rounded.
pub fn parse_mercury_fstat(
    text: &str,
    path: &Path,
    dt: f64,
) -> Result<Vec<ContactFrame>, EngineError> {
    let mut c = Cursor::new(text, path);
    let mut frames: Vec<ContactFrame> = Vec::new();
    let (mut in_header, mut header_line) = (false, 0);
    while let Some(l) = c.next_line() {
        if l.is_empty() {
            continue;
        }
        if let Some(h) = l.strip_prefix('#') {
            let v: Vec<&str> = h.split_whitespace().collect();
            header_line = if in_header { header_line + 1 } else { 0 };
            in_header = true;
            if header_line == 0 {
                let time = v
                    .first()
                    .ok_or_else(|| c.bad("a header line '#' without the time".into()))?;
                let time = c.number(time)?;
                if time < 0.0 {
                    return Err(c.bad(format!("the time {time} is negative")));
                }
                frames.push(ContactFrame {
                    step: (time / dt).round() as u64,
                    sides: None,
                    contacts: Vec::new(),
                });
            } else if header_line == 1 && v.len() == 6 {
                let x: Vec<f64> = v.iter().map(|t| c.number(t)).collect::<Result<_, _>>()?;
                let frame = frames.last_mut().expect("pushed at the first header line");
                frame.sides = Some(DVec3::new(x[3] - x[0], x[4] - x[1], x[5] - x[2]));
            }
            continue;
        }
        in_header = false;
        let Some(frame) = frames.last_mut() else {
            return Err(c.bad(
                "a contact line before the first '# time' header: not a MercuryDPM .fstat file"
                    .into(),
            ));
        };
        let w: Vec<&str> = l.split_whitespace().collect();
        if w.len() != 16 {
            return Err(c.bad(format!(
                "{} values where an .fstat contact line has 16 (t P I cx cy cz delta delta_t fn ft nx ny nz tx ty tz)",
                w.len()
            )));
        }
        let index = |k: usize| {
            w[k].parse::<i64>()
                .map_err(|_| c.bad_token(w[k], "is not a particle index"))
        };
        let (p, i) = (index(1)?, index(2)?);
        if p < 0 {
            return Err(c.bad(format!("the particle index {p} is negative")));
        }
        if i < 0 {
            return Err(c.bad(format!(
                "a contact with wall {}: a Lees-Edwards box has no walls",
                -i - 1
            )));
        }
        let x: Vec<f64> = w[8..]
            .iter()
            .map(|t| c.number(t))
            .collect::<Result<_, _>>()?;
        let normal = DVec3::new(x[2], x[3], x[4]);
        let tangential = DVec3::new(x[5], x[6], x[7]);
        // a unit normal, and a unit tangent where there is a tangential
        // force: 1e-6 allows for six printed digits
        if (normal.length() - 1.0).abs() > 1e-6
            || (x[1] != 0.0 && (tangential.length() - 1.0).abs() > 1e-6)
        {
            return Err(c.bad(format!(
                "the normal {normal} (or tangent {tangential}) is not a unit vector"
            )));
        }
        frame.contacts.push(SourceContact {
            a: p,
            b: i,
            force: x[0] * normal + x[1] * tangential,
        });
    }
    if frames.is_empty() {
        return Err(
            FormatError::format(path, "holds no time step: not a MercuryDPM .fstat file").into(),
        );
    }
    Ok(frames)
}

/// What a MercuryDPM `.restart` file says about a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Restart {
    /// Lower corner of the domain (`xMin yMin zMin`), length units.
    pub lo: DVec3,
    /// Upper corner (`xMax yMax zMax`), length units.
    pub hi: DVec3,
    /// The time step, time units.
    pub dt: f64,
    /// The time the file was written, time units.
    pub time: f64,
    /// The Lees-Edwards boundary's `shift` (length units) and `vel` (the
    /// top's velocity relative to the bottom, length/time), if it has one.
    pub lees_edwards: Option<(f64, f64)>,
    /// The species, in file order.
    pub species: Vec<Species>,
}

/// One species of a `.restart` file.
#[derive(Debug, Clone, PartialEq)]
pub struct Species {
    /// Its class, `LinearViscoelasticSpecies` say.
    pub name: String,
    /// Material density, mass/length^3.
    pub density: Option<f64>,
    /// Normal stiffness, mass/time^2 (linear laws).
    pub stiffness: Option<f64>,
    /// Normal dissipation `gamma_n`, mass/time (linear laws).
    pub dissipation: Option<f64>,
}

/// Parse a MercuryDPM `.restart` file (`restart_version` first; the domain
/// `xMin .. zMax`, `timeStep`, `time`, the `Species` block and a
/// `LeesEdwardsBoundary ... shift S vel V` line, as MercuryDPM writes
/// them; other keys are ignored).
pub fn parse_mercury_restart(text: &str, path: &Path) -> Result<Restart, EngineError> {
    let bad = |what: String| FormatError::format(path, what);
    let lines: Vec<Vec<&str>> = text
        .lines()
        .map(|l| l.split_whitespace().collect())
        .collect();
    if lines.iter().find(|l| !l.is_empty()).and_then(|l| l.first()) != Some(&"restart_version") {
        return Err(bad(
            "does not begin with restart_version: not a MercuryDPM .restart file".into(),
        )
        .into());
    }
    // the value after `key` on a line, as MercuryDPM writes `key value` pairs
    let value = |line: &[&str], key: &str| -> Result<Option<f64>, EngineError> {
        match line.iter().position(|t| *t == key) {
            None => Ok(None),
            Some(k) => line
                .get(k + 1)
                .and_then(|v| v.parse::<f64>().ok())
                .filter(|v| v.is_finite())
                .map(Some)
                .ok_or_else(|| bad(format!("'{key}' is not followed by a finite number")).into()),
        }
    };
    let find = |key: &str| -> Result<f64, EngineError> {
        for l in &lines {
            if let Some(v) = value(l, key)? {
                return Ok(v);
            }
        }
        Err(bad(format!(
            "has no '{key}': not a complete MercuryDPM .restart file"
        ))
        .into())
    };
    let lo = DVec3::new(find("xMin")?, find("yMin")?, find("zMin")?);
    let hi = DVec3::new(find("xMax")?, find("yMax")?, find("zMax")?);
    let timing = lines
        .iter()
        .find(|l| l.first() == Some(&"timeStep"))
        .ok_or_else(|| bad("has no 'timeStep' line".into()))?;
    let dt = value(timing, "timeStep")?.filter(|d| *d > 0.0);
    let time = value(timing, "time")?;
    let (Some(dt), Some(time)) = (dt, time) else {
        return Err(
            bad("its timeStep line needs a positive 'timeStep' and a 'time'".into()).into(),
        );
    };
    let mut species = Vec::new();
    if let Some(k) = lines.iter().position(|l| l.first() == Some(&"Species")) {
        let count = lines[k]
            .get(1)
            .and_then(|c| c.parse::<usize>().ok())
            .unwrap_or(0);
        for l in lines
            .iter()
            .skip(k + 1)
            .filter(|l| !l.is_empty())
            .take(count)
        {
            species.push(Species {
                name: l[0].to_string(),
                density: value(l, "density")?,
                stiffness: value(l, "stiffness")?,
                dissipation: value(l, "dissipation")?,
            });
        }
    }
    let lees_edwards = match lines
        .iter()
        .find(|l| l.first() == Some(&"LeesEdwardsBoundary"))
    {
        None => None,
        Some(l) => match (
            value(l, "shift")?,
            value(l, "vel")?,
            value(l, "down")?,
            value(l, "up")?,
        ) {
            (Some(s), Some(v), down, up) => {
                if v <= 0.0 {
                    return Err(bad(format!(
                        "its LeesEdwardsBoundary has vel {v}: cg imports a shear at a positive rate (the top \
                         moving in +x)"
                    )).into());
                }
                let (down, up) = (down.unwrap_or(lo.y), up.unwrap_or(hi.y));
                if (up - down - (hi.y - lo.y)).abs() > 1e-9 * (hi.y - lo.y).abs() {
                    return Err(bad(format!(
                        "its LeesEdwardsBoundary spans y from {down} to {up}, the domain from {} to {}: \
                         the boundary must span the domain",
                        lo.y, hi.y
                    )).into());
                }
                Some((s, v))
            }
            _ => {
                return Err(
                    bad("its LeesEdwardsBoundary line has no 'shift' and 'vel'".into()).into(),
                );
            }
        },
    };
    if (hi - lo).min_element() <= 0.0 {
        return Err(bad(format!(
            "the domain {lo} to {hi} has a side that is not positive"
        ))
        .into());
    }
    Ok(Restart {
        lo,
        hi,
        dt,
        time,
        lees_edwards,
        species,
    })
}

impl Restart {
    /// Refuse a `.data` frame whose domain is not this file's.
    pub fn check_box(&self, frame: &DumpFrame, source: &Path) -> Result<(), EngineError> {
        let sides = self.hi - self.lo;
        if (sides - frame.sides).abs().max_element() > 1e-9 * sides.max_element() {
            return Err(FormatError::format(
                source,
                format!(
                    "the domain is {sides}, the .data file's {}: the two files are not of one run",
                    frame.sides
                ),
            )
            .into());
        }
        Ok(())
    }

    /// The shear rate of the Lees-Edwards boundary, `vel / (yMax - yMin)`,
    /// 1/time.
    pub fn shear_rate(&self) -> Option<f64> {
        self.lees_edwards.map(|(_, v)| v / (self.hi.y - self.lo.y))
    }

    /// Set in `p` what the file knows: the shear rate, and, from a single
    /// linear viscoelastic species, the density, the stiffness and the
    /// restitution that gives its dissipation to `p`'s smallest pair (so
    /// the damping `p` derives is the file's). Returns what it set, and
    /// what it could not, as notes. Refuses a shift that a shear from time
    /// 0 at that rate does not give (the `.data` file holds no shift, so the
    /// import takes it as `rate ly time`).
    pub fn configure(&self, p: &mut Params, source: &Path) -> Result<Vec<String>, EngineError> {
        let mut notes = Vec::new();
        if let (Some((shift, _)), Some(rate)) = (self.lees_edwards, self.shear_rate()) {
            let (lx, ly) = (self.hi.x - self.lo.x, self.hi.y - self.lo.y);
            let want = wrap_centered(rate * ly * self.time, lx);
            if wrap_centered(shift - want, lx).abs() > 1e-6 * lx + rate.abs() * ly * self.dt {
                return Err(FormatError::format(
                    source,
                    format!(
                        "the Lees-Edwards shift is {shift} at time {}, where a shear from time 0 at rate {rate} gives \
                         {want:.6}: cg takes the shift of each .data time as rate * ly * time, so this run \
                         cannot be imported",
                        self.time
                    ),
                ).into());
            }
            p.shear.rate = rate;
            notes.push(format!(
                "shear rate {rate} (the Lees-Edwards boundary's vel / height)"
            ));
        }
        if self.lees_edwards.is_none() {
            notes.push(format!(
                "no LeesEdwardsBoundary: the shear rate is the configuration's, {}",
                p.shear.rate
            ));
        }
        match self.species.as_slice() {
            [s] if s.name == "LinearViscoelasticSpecies" => {
                let (Some(rho), Some(k), Some(gamma)) = (s.density, s.stiffness, s.dissipation) else {
                    return Err(FormatError::format(
                        source,
                        format!("its {} lacks density, stiffness or dissipation", s.name),
                    ).into());
                };
                if !(rho > 0.0 && k > 0.0 && gamma >= 0.0) {
                    return Err(FormatError::format(
                        source,
                        format!(
                            "its {} has density {rho}, stiffness {k}, dissipation {gamma}: the first two must be \
                             positive and the dissipation not negative",
                            s.name
                        ),
                    ).into());
                }
                p.system.density = rho;
                p.contact.stiffness = k;
                let m_min = rho
                    * cg_model::state::sphere_volume(p.system.mean_diameter / (1.0 + p.system.polydispersity));
                let e = LinearSpringDashpot { stiffness: k, damping: gamma }.restitution(0.5 * m_min);
                if e <= 0.0 {
                    return Err(FormatError::format(
                        source,
                        format!(
                            "the species' dissipation {gamma} overdamps the smallest pair: cg's law needs a \
                             restitution above 0"
                        ),
                    ).into());
                }
                p.contact.restitution = e;
                notes.push(format!(
                    "{}: density {rho}, stiffness {k}, dissipation {gamma} (restitution {e:.6} for the smallest pair)",
                    s.name
                ));
            }
            [s] => notes.push(format!(
                "the species {} is not LinearViscoelasticSpecies: the contact law and density are the \
                 configuration's (stresses from an .fstat are the file's own)",
                s.name
            )),
            [] => notes.push("no species: the contact law is the configuration's".into()),
            many => notes.push(format!(
                "{} species: the contact law and density are the configuration's",
                many.len()
            )),
        }
        Ok(notes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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

    /// An .fstat of two times, written by hand to the layout MercuryDPM's
    /// source writes (no MercuryDPM here): the first pair from both sides,
    /// the second with a tangential force.
    const FSTAT: &str = "# 0.5 1
# 0 0 0 10 10 10
# 0.5 0.6 0 0 0 0
0.5 0 1 1.5 2.5 3 0.05 0 2.0 0 0.6 0.8 0 0 0 0
0.5 1 0 1.5 2.5 3 0.05 0 2.0 0 -0.6 -0.8 0 0 0 0
# 1.0 1
# 0 0 0 10 10 10
# 0.5 0.6 0 0 0 0
1.0 1 0 1.5 2.5 3 0.05 0.01 3.0 0.5 0 1 0 1 0 0
";

    #[test]
    fn an_fstat_file_as_mercury_writes_it() {
        let f = parse_mercury_fstat(FSTAT, Path::new("m.fstat"), 0.01).unwrap();
        assert_eq!((f.len(), f[0].step, f[1].step), (2, 50, 100));
        assert_eq!(f[0].contacts.len(), 2);
        // the force on P is fn n (+ ft t)
        assert_eq!(f[0].contacts[0].force, DVec3::new(1.2, 1.6, 0.0));
        assert_eq!(f[0].contacts[1].force, -f[0].contacts[0].force);
        assert_eq!(
            f[1].contacts[0],
            SourceContact {
                a: 1,
                b: 0,
                force: DVec3::new(0.5, 3.0, 0.0)
            }
        );
        for (text, needle) in [
            (
                FSTAT.replace("0.5 0 1 1.5", "0.5 0 -1 1.5"),
                "a contact with wall 0",
            ),
            (
                FSTAT.replace("0.5 0 1 1.5", "0.5 -3 1 1.5"),
                "the particle index -3 is negative",
            ),
            (
                FSTAT.replace("2.0 0 0.6 0.8 0", "2.0 0 0 0 0"),
                "is not a unit vector",
            ),
            (
                FSTAT.replace(" 0 0 0 0\n0.5 1 0", " 0 0 0\n0.5 1 0"),
                "15 values where an .fstat contact line has 16",
            ),
            (
                "0.5 0 1 1.5 2.5 3 0.05 0 2.0 0 0.6 0.8 0 0 0 0\n".into(),
                "before the first '# time' header",
            ),
            (String::new(), "holds no time step"),
        ] {
            let e = parse_mercury_fstat(&text, Path::new("m.fstat"), 0.01)
                .unwrap_err()
                .to_string();
            assert!(e.contains(needle), "expected '{needle}' in: {e}");
        }
    }

    /// A .restart in the layout MercuryDPM's DPMBase, species and
    /// Lees-Edwards boundary write (by hand): sheared at vel 1 over a
    /// height of 10 from time 0, so the shift at time 2.5 is 2.5.
    const RESTART: &str = "restart_version 1.0 name shear
dataFile name shear.data fileType ONE_FILE saveCount 100 counter 3 nextSavedTimeStep 300
xMin 0 xMax 10 yMin 0 yMax 10 zMin 0 zMax 10
timeStep 0.001 time 2.5 ntimeSteps 2500 timeMax 10
systemDimensions 3 particleDimensions 3 gravity 0 0 0
Species 1
LinearViscoelasticSpecies id 0 density 2000 stiffness 100000 dissipation 1500
Walls 0
Boundaries 1
LeesEdwardsBoundary id 0 left 0 right 10 down 0 up 10 shift 2.5 vel 1
Particles 0
";

    #[test]
    fn a_restart_file_configures_the_import() {
        let r = parse_mercury_restart(RESTART, Path::new("m.restart")).unwrap();
        assert_eq!(
            (r.dt, r.time, r.lees_edwards),
            (0.001, 2.5, Some((2.5, 1.0)))
        );
        assert_eq!(r.shear_rate(), Some(0.1));
        let mut p = Params::default();
        let notes = r.configure(&mut p, Path::new("m.restart")).unwrap();
        assert_eq!(notes.len(), 2, "{notes:?}");
        assert_eq!(
            (p.shear.rate, p.system.density, p.contact.stiffness),
            (0.1, 2000.0, 1e5)
        );
        // the damping cg derives from that restitution is the file's
        // dissipation: the two closed forms invert each other to round-off
        let gamma = p.validate().unwrap().derived().damping;
        assert!((gamma / 1500.0 - 1.0).abs() < 1e-12, "{gamma}");
        for (text, needle) in [
            (
                RESTART.replace("shift 2.5", "shift 4"),
                "the Lees-Edwards shift is 4 at time 2.5",
            ),
            (
                RESTART.replace("dissipation 1500", "dissipation 1e9"),
                "overdamps the smallest pair",
            ),
            (
                RESTART.replace("restart_version", "version"),
                "not a MercuryDPM .restart file",
            ),
            (
                RESTART.replace("zMax 10", "zMax x"),
                "'zMax' is not followed by a finite number",
            ),
            (
                RESTART.replace("timeStep 0.001", "timeStep 0"),
                "a positive 'timeStep'",
            ),
            (
                RESTART.replace("vel 1", "vel -1"),
                "vel -1: cg imports a shear at a positive rate",
            ),
            (
                RESTART.replace("up 10", "up 20"),
                "spans y from 0 to 20, the domain from 0 to 10",
            ),
            (
                RESTART.replace("dissipation 1500", "dissipation -5"),
                "the dissipation not negative",
            ),
            (
                RESTART.replace(" stiffness 100000", ""),
                "lacks density, stiffness or dissipation",
            ),
        ] {
            let e = parse_mercury_restart(&text, Path::new("m.restart"))
                .and_then(|r| r.configure(&mut Params::default(), Path::new("m.restart")))
                .unwrap_err()
                .to_string();
            assert!(e.contains(needle), "expected '{needle}' in: {e}");
        }
        let hertz = RESTART.replace(
            "LinearViscoelasticSpecies id 0 density 2000 stiffness 100000 dissipation 1500",
            "HertzianViscoelasticSpecies id 0 density 2000 elasticModulus 1e7",
        );
        let notes = parse_mercury_restart(&hertz, Path::new("m.restart"))
            .unwrap()
            .configure(&mut Params::default(), Path::new("m"))
            .unwrap();
        assert!(
            notes[1].contains("is not LinearViscoelasticSpecies"),
            "{notes:?}"
        );
    }
}
