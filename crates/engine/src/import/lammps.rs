//! LAMMPS text dumps: the particle dump (`dump custom`) and the contact
//! dump (`dump local`). How they map onto a run folder is in [`super`].
//!
//! The particle dump, each frame: the step, the box (orthogonal, or
//! triclinic with an `xy` tilt) and a row per particle with the columns its
//! `ITEM: ATOMS` line names, in any order: `id`, `radius` (or `diameter`),
//! `x y z` (or unwrapped `xu yu zu`, or scaled `xs ys zs`), `vx vy vz`;
//! others (`type`, forces, ...) are ignored.
//!
//! The contact dump, each frame: the step, the entry count, the box and a
//! row per pair with the columns its `ITEM: ENTRIES` line names: the two
//! atom ids (`compute property/local patom1 patom2`) and the force on the
//! first by the second (`compute pair/local fx fy fz`). LAMMPS names them
//! after the computes (`c_pl[1]`, ...) unless `dump_modify colname` renamed
//! them, so the import takes our names for them, in their order
//! ([`parse_lammps_local`]).

use std::path::Path;

use glam::DVec3;

use super::{ContactFrame, Cursor, DumpFrame, RESERVE, SourceContact};
use crate::error::EngineError;
use cg_format::FormatError;
use cg_model::excerpt::quote;

/// Parse a LAMMPS text dump (`dump ... custom`), every frame. `path` names
/// the file in errors, which also give the line.
pub fn parse_lammps_dump(text: &str, path: &Path) -> Result<Vec<DumpFrame>, EngineError> {
    let mut c = Cursor::new(text, path);
    let mut frames = Vec::new();
    while let Some(step) = next_step(&mut c, "text dump")? {
        c.expect("ITEM: NUMBER OF ATOMS")?;
        let s = c.line("the atom count")?;
        // an atom's line holds at least 8 numbers (id, radius, position,
        // velocity), each with its separator
        let n = c.count(&s, "atoms", 16)?;
        let (lo, sides, xy) = read_box(&mut c)?;
        let columns = Columns::of(&mut c)?;
        let mut f = DumpFrame {
            step,
            lo,
            sides,
            xy,
            id: Vec::with_capacity(n.min(RESERVE)),
            radius: Vec::with_capacity(n.min(RESERVE)),
            pos: Vec::with_capacity(n.min(RESERVE)),
            vel: Vec::with_capacity(n.min(RESERVE)),
            contacts: None,
        };
        for _ in 0..n {
            columns.read_atom(&mut c, &mut f)?;
        }
        frames.push(f);
    }
    if frames.is_empty() {
        return Err(FormatError::format(path, "holds no frame: not a LAMMPS text dump").into());
    }
    Ok(frames)
}

/// The `ITEM: BOX BOUNDS` block: the box's lower corner, its sides and its
/// `xy` tilt.
fn read_box(c: &mut Cursor<'_>) -> Result<(DVec3, DVec3, f64), EngineError> {
    let s = c.line("BOX BOUNDS")?;
    let Some(kind) = s.strip_prefix("ITEM: BOX BOUNDS") else {
        return Err(c.bad(format!("expected 'ITEM: BOX BOUNDS', found {}", quote(&s))));
    };
    let flags: Vec<&str> = kind.split_whitespace().rev().take(3).collect();
    if flags.len() != 3 || flags.iter().any(|f| *f != "pp") {
        return Err(c.bad(format!(
            "the box is not periodic in every direction ({}): a Lees-Edwards box is",
            quote(kind.trim())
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
            return Err(c.bad(format!(
                "a box bound line needs {width} numbers: {}",
                quote(&s)
            )));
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

/// The step of the next frame (its `ITEM: TIMESTEP` block), None at the
/// end of the file; `kind` names the dump in errors.
fn next_step(c: &mut Cursor<'_>, kind: &str) -> Result<Option<u64>, EngineError> {
    let Some(l) = std::iter::from_fn(|| c.next_line()).find(|l| !l.is_empty()) else {
        return Ok(None);
    };
    if l != "ITEM: TIMESTEP" {
        return Err(c.bad(format!(
            "expected 'ITEM: TIMESTEP', found {}: not a LAMMPS {kind}",
            quote(&l)
        )));
    }
    let s = c.line("the step")?;
    s.parse()
        .map(Some)
        .map_err(|_| c.bad_token(&s, "is not a step (a count from 0)"))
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
    fn of(c: &mut Cursor<'_>) -> Result<Self, EngineError> {
        let s = c.line("ITEM: ATOMS")?;
        let Some(names) = s.strip_prefix("ITEM: ATOMS") else {
            return Err(c.bad(format!("expected 'ITEM: ATOMS', found {}", quote(&s))));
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
    fn read_atom(&self, c: &mut Cursor<'_>, f: &mut DumpFrame) -> Result<(), EngineError> {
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
        let vec = |j: [usize; 3]| -> Result<DVec3, EngineError> {
            Ok(DVec3::new(at(j[0])?, at(j[1])?, at(j[2])?))
        };
        f.id.push(
            v[self.id]
                .parse()
                .map_err(|_| c.bad_token(v[self.id], "is not an atom id"))?,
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

/// The names [`parse_lammps_local`] reads: the two atom ids and the force
/// on the first by the second.
pub const CONTACT_COLUMNS: [&str; 5] = ["id1", "id2", "fx", "fy", "fz"];

/// Parse a LAMMPS contact dump (`dump local` of `compute property/local
/// patom1 patom2` and `compute pair/local fx fy fz`), every frame. `names`
/// renames the `ITEM: ENTRIES` columns in order (`-` or any other name for
/// one to skip); without it the dump's own names must include
/// [`CONTACT_COLUMNS`] (`patom1`, `patom2` also name the ids). Pairs that
/// LAMMPS lists within its cutoff but that do not touch are kept here, and
/// left out when the frame is written.
pub fn parse_lammps_local(
    text: &str,
    path: &Path,
    names: Option<&[String]>,
) -> Result<Vec<ContactFrame>, EngineError> {
    let mut c = Cursor::new(text, path);
    let mut frames = Vec::new();
    while let Some(step) = next_step(&mut c, "local dump")? {
        let s = c.line("ITEM: NUMBER OF ENTRIES")?;
        if s != "ITEM: NUMBER OF ENTRIES" {
            return Err(c.bad(format!(
                "expected 'ITEM: NUMBER OF ENTRIES', found {}: not a LAMMPS local dump (a particle dump?)",
                quote(&s)
            )));
        }
        let s = c.line("the entry count")?;
        // an entry's line holds at least 5 numbers (two ids, a force)
        let n = c.count(&s, "entries", 10)?;
        let (_, sides, _) = read_box(&mut c)?;
        let at = entry_columns(&mut c, names)?;
        let mut contacts = Vec::with_capacity(n.min(RESERVE));
        for _ in 0..n {
            let s = c.line("every entry of the frame")?;
            let v: Vec<&str> = s.split_whitespace().collect();
            if v.len() != at.count {
                return Err(c.bad(format!(
                    "{} values where the ENTRIES line names {}",
                    v.len(),
                    at.count
                )));
            }
            let id = |k: usize| {
                // ids are integers, though a dump's float format may print them as 12.0
                c.number(v[k]).and_then(|x| {
                    (x.fract() == 0.0)
                        .then_some(x as i64)
                        .ok_or_else(|| c.bad_token(v[k], "is not an atom id"))
                })
            };
            contacts.push(SourceContact {
                a: id(at.ids[0])?,
                b: id(at.ids[1])?,
                force: DVec3::new(
                    c.number(v[at.force[0]])?,
                    c.number(v[at.force[1]])?,
                    c.number(v[at.force[2]])?,
                ),
            });
        }
        frames.push(ContactFrame {
            step,
            sides: Some(sides),
            contacts,
        });
    }
    if frames.is_empty() {
        return Err(FormatError::format(path, "holds no frame: not a LAMMPS local dump").into());
    }
    Ok(frames)
}

/// Where the ids and the force sit in an `ITEM: ENTRIES` line.
struct EntryColumns {
    count: usize,
    ids: [usize; 2],
    force: [usize; 3],
}

fn entry_columns(
    c: &mut Cursor<'_>,
    names: Option<&[String]>,
) -> Result<EntryColumns, EngineError> {
    let s = c.line("ITEM: ENTRIES")?;
    let Some(own) = s.strip_prefix("ITEM: ENTRIES") else {
        return Err(c.bad(format!("expected 'ITEM: ENTRIES', found {}", quote(&s))));
    };
    let own: Vec<&str> = own.split_whitespace().collect();
    let names: Vec<&str> = match names {
        Some(given) if given.len() != own.len() => {
            return Err(c.bad(format!(
                "--contact-columns names {} columns, the dump's ENTRIES line has {} ({})",
                given.len(),
                own.len(),
                own.join(" ")
            )));
        }
        Some(given) => given.iter().map(String::as_str).collect(),
        None => own.clone(),
    };
    let col = |options: &[&str]| {
        options
            .iter()
            .find_map(|o| names.iter().position(|n| n == o))
            .ok_or_else(|| {
                c.bad(format!(
                    "no column {} among the contact dump's ({}): name them with --contact-columns, in order, \
                     e.g. id1,id2,fx,fy,fz (- for one to skip)",
                    options.join(" or "),
                    names.join(" ")
                ))
            })
    };
    Ok(EntryColumns {
        count: own.len(),
        ids: [col(&["id1", "patom1"])?, col(&["id2", "patom2"])?],
        force: [col(&["fx"])?, col(&["fy"])?, col(&["fz"])?],
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::import::{Frame, state_of};
    use cg_model::params::Params;

    /// A triclinic frame of three particles, columns shuffled.
    pub(crate) const DUMP: &str = "ITEM: TIMESTEP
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
                "line 11, column 7: 'nan' is not a finite number",
            ),
            ("", "holds no frame"),
            (&DUMP.replace("pp pp pp", "pp ff pp"), "not periodic"),
        ] {
            let e = parse_lammps_dump(text, Path::new("d"))
                .unwrap_err()
                .to_string();
            assert!(e.contains(needle), "expected '{needle}' in: {e}");
        }
    }

    /// Two frames of a contact dump as LAMMPS writes one (columns named
    /// after the computes), the second listing a pair that does not push.
    const LOCAL: &str = "ITEM: TIMESTEP
0
ITEM: NUMBER OF ENTRIES
1
ITEM: BOX BOUNDS xy xz yz pp pp pp
0 10 0
0 10 0
0 10 0
ITEM: ENTRIES c_pl[1] c_pl[2] c_pf[1] c_pf[2] c_pf[3] c_pf[4]
7 2 0.9 1.5 -0.25 0
ITEM: TIMESTEP
100
ITEM: NUMBER OF ENTRIES
2
ITEM: BOX BOUNDS xy xz yz pp pp pp
-2.5 10 -2.5
0 10 0
0 10 0
ITEM: ENTRIES c_pl[1] c_pl[2] c_pf[1] c_pf[2] c_pf[3] c_pf[4]
7 2 0.9 1.5 -0.25 0
4 2.0 2.3 -0 0 0
";

    fn names(list: &str) -> Vec<String> {
        list.split(',').map(String::from).collect()
    }

    #[test]
    fn a_contact_dump_with_the_columns_named() {
        let n = names("id1,id2,-,fx,fy,fz");
        let f = parse_lammps_local(LOCAL, Path::new("c"), Some(&n)).unwrap();
        assert_eq!((f.len(), f[0].step, f[1].step), (2, 0, 100));
        assert_eq!(
            f[0].contacts,
            vec![SourceContact {
                a: 7,
                b: 2,
                force: DVec3::new(1.5, -0.25, 0.0)
            }]
        );
        // an id printed in a float format is still an id
        assert_eq!((f[1].contacts[1].a, f[1].contacts[1].b), (4, 2));
        // the dump's own names, where dump_modify colname gave ours
        let own = LOCAL.replace(
            "c_pl[1] c_pl[2] c_pf[1] c_pf[2] c_pf[3] c_pf[4]",
            "patom1 patom2 dist fx fy fz",
        );
        assert_eq!(parse_lammps_local(&own, Path::new("c"), None).unwrap(), f);
        for (text, given, needle) in [
            (
                LOCAL.to_string(),
                None,
                "no column id1 or patom1 among the contact dump's (c_pl[1]",
            ),
            (
                LOCAL.to_string(),
                Some(names("id1,id2,fx,fy,fz")),
                "names 5 columns, the dump's ENTRIES line has 6",
            ),
            (
                LOCAL.replace("7 2 0.9", "7.5 2 0.9"),
                Some(n.clone()),
                "'7.5' is not an atom id",
            ),
            (
                LOCAL[..LOCAL.rfind("4 2.0").unwrap()].to_string(),
                Some(n.clone()),
                "truncated",
            ),
            (
                DUMP.to_string(),
                Some(n.clone()),
                "not a LAMMPS local dump (a particle dump?)",
            ),
        ] {
            let e = parse_lammps_local(&text, Path::new("c"), given.as_deref())
                .unwrap_err()
                .to_string();
            assert!(e.contains(needle), "expected '{needle}' in: {e}");
        }
    }
}
