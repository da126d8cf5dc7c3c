//! A whole import: another code's files read, checked against each other
//! and written as a run folder. What `cg import lammps|mercury` and the
//! Python module's `import_lammps` / `import_mercury` do, so both front
//! ends refuse and note the same things.

use std::path::{Path, PathBuf};

use super::{ContactFrame, DumpFrame, Frame, Imported, lammps};
use crate::error::EngineError;
use cg_format::FormatError;
use cg_model::ModelError;
use cg_model::params::{Params, Valid};

/// What an import made: the folder's account, the source's notes first,
/// and the contact file where the contacts are the source's own (else they
/// and the series were rebuilt from the contact law).
#[derive(Debug, Clone)]
pub struct Import {
    /// Frames, particles, phi and strain written, and every note.
    pub written: Imported,
    /// The source's contact file, if its forces were used.
    pub contacts: Option<PathBuf>,
}

/// A LAMMPS text dump `dump` (with its `dump local` of the contacts,
/// `contacts`, whose ENTRIES columns `contact_columns` names where they are
/// not LAMMPS's defaults) as the run folder `out`, under `params` at time
/// step `dt` (default: the parameters').
pub fn lammps(
    dump: &Path,
    contacts: Option<&Path>,
    contact_columns: Option<&[String]>,
    params: &Valid,
    dt: Option<f64>,
    frame: Frame,
    out: &Path,
) -> Result<Import, EngineError> {
    if let Some(names) = contact_columns {
        if contacts.is_none() {
            return Err(ModelError::Config(
                "--contact-columns names the columns of the contact dump: give the dump (--contacts) too, \
                 or leave the names out"
                    .into(),
            )
            .into());
        }
        column_names(names)?;
    }
    let mut frames = super::parse_lammps_dump(&read(dump, "a LAMMPS text dump")?, dump)?;
    let mut notes = Vec::new();
    if let Some(local) = contacts {
        let text = read(local, "a LAMMPS local dump of the contacts")?;
        let c = super::parse_lammps_local(&text, local, contact_columns)?;
        notes.extend(attach(&mut frames, c, local)?);
    }
    let dt = dt.unwrap_or(params.derived().dt);
    write(&frames, params, dt, frame, dump, contacts, notes, out)
}

/// A MercuryDPM run `name` (`name.data`, with `name.fstat` and
/// `name.restart` where they are; `name` may carry any of the three
/// extensions) as the run folder `out`. The `.restart`'s time step, shear
/// rate and species are the run's: a `rate` or `dt` given that disagrees
/// is refused; otherwise the rate is `params`' and the time step `dt`, else
/// the parameters'.
pub fn mercury(
    name: &Path,
    params: &Valid,
    rate: Option<f64>,
    dt: Option<f64>,
    frame: Frame,
    out: &Path,
) -> Result<Import, EngineError> {
    let mut params: Params = (**params).clone();
    let known = name
        .extension()
        .is_some_and(|e| ["data", "fstat", "restart"].iter().any(|k| e == *k));
    let base = if known {
        name.with_extension("")
    } else {
        name.to_path_buf()
    };
    let file = |ext: &str| PathBuf::from(format!("{}.{ext}", base.display()));
    let (data, fstat, restart) = (file("data"), file("fstat"), file("restart"));
    let mut notes = Vec::new();
    let mut dt = dt;
    let restart_read = if restart.is_file() {
        Some(super::parse_mercury_restart(
            &read(&restart, "a MercuryDPM .restart file")?,
            &restart,
        )?)
    } else {
        None
    };
    if let Some(r) = &restart_read {
        for (key, given, theirs) in [("shear.rate", rate, r.shear_rate()), ("dt", dt, Some(r.dt))] {
            if let (Some(g), Some(t)) = (given, theirs)
                && (g / t - 1.0).abs() > 1e-9
            {
                return Err(ModelError::InvalidParam {
                    key: key.into(),
                    value: g.to_string(),
                    reason: format!(
                        "{} says {t}; leave it out (the run's own value is used)",
                        restart.display()
                    ),
                }
                .into());
            }
        }
        dt = Some(r.dt);
    }
    let rate = restart_read
        .as_ref()
        .and_then(|r| r.shear_rate())
        .unwrap_or(params.shear.rate);
    let dt = match dt {
        Some(dt) => dt,
        None => params.clone().validate()?.derived().dt,
    };
    let mut frames =
        super::parse_mercury_data(&read(&data, "a MercuryDPM .data file")?, &data, rate, dt)?;
    if let Some(r) = &restart_read {
        r.check_box(&frames[0], &restart)?;
        notes.push(format!("from {}: time step {}", restart.display(), r.dt));
        notes.extend(
            r.configure(&mut params, &restart)?
                .into_iter()
                .map(|n| format!("from {}: {n}", restart.display())),
        );
    }
    let params = params.validate()?;
    let contacts = fstat.is_file().then_some(fstat.as_path());
    if let Some(path) = contacts {
        let c = super::parse_mercury_fstat(&read(path, "a MercuryDPM .fstat file")?, path, dt)?;
        notes.extend(attach(&mut frames, c, path)?);
    }
    write(&frames, &params, dt, frame, &data, contacts, notes, out)
}

/// Refuse contact column names that are not each of id1, id2, fx, fy, fz
/// once, with `-` for the columns to skip.
fn column_names(names: &[String]) -> Result<(), EngineError> {
    let usage = |why: String| {
        ModelError::Config(format!(
            "--contact-columns {}: {why}; name each column of the ENTRIES line in order, as id1, id2, fx, \
             fy, fz or - (skip), e.g. id1,id2,-,fx,fy,fz",
            names.join(",")
        ))
    };
    if let Some(odd) = names
        .iter()
        .find(|n| !matches!(n.as_str(), "id1" | "id2" | "fx" | "fy" | "fz" | "-"))
    {
        return Err(usage(format!("'{odd}' is not one of them")).into());
    }
    for want in lammps::CONTACT_COLUMNS {
        let times = names.iter().filter(|n| *n == want).count();
        if times != 1 {
            return Err(usage(format!("{want} appears {times} times")).into());
        }
    }
    Ok(())
}

/// Give the frames their source's contacts; a note if some contact frames
/// had no particle frame.
fn attach(
    frames: &mut [DumpFrame],
    contacts: Vec<ContactFrame>,
    path: &Path,
) -> Result<Option<String>, EngineError> {
    let unused = super::attach_contacts(frames, contacts, path)?;
    Ok((unused > 0).then(|| {
        format!(
            "{}: {unused} contact frames at steps with no particle frame, left out",
            path.display()
        )
    }))
}

/// The text of the source file `path` (`what` it should be).
fn read(path: &Path, what: &str) -> Result<String, EngineError> {
    if !path.is_file() {
        let why = if path.exists() {
            "not a regular file"
        } else {
            "no such file"
        };
        return Err(ModelError::Config(format!("{}: {why}; give {what}", path.display())).into());
    }
    let bytes = cg_format::atomic::read_input(path, u64::MAX)?;
    String::from_utf8(bytes)
        .map_err(|_| FormatError::format(path, format!("not text, so not {what}")).into())
}

/// Write the frames as the folder `out`, the source's notes before the
/// writer's.
#[allow(clippy::too_many_arguments)]
fn write(
    frames: &[DumpFrame],
    params: &Valid,
    dt: f64,
    frame: Frame,
    source: &Path,
    contacts: Option<&Path>,
    mut notes: Vec<String>,
    out: &Path,
) -> Result<Import, EngineError> {
    if out.exists() && !out.is_dir() {
        return Err(FormatError::Output {
            path: out.to_path_buf(),
            message: "is a file; give a new folder for the run".into(),
        }
        .into());
    }
    let mut written = super::write_folder(frames, params, dt, frame, source, out)?;
    notes.append(&mut written.notes);
    written.notes = notes;
    Ok(Import {
        written,
        contacts: contacts.map(Path::to_path_buf),
    })
}
