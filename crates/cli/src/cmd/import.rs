//! `cg import`: another code's output as a run folder (`cg_engine::import`).

use std::path::{Path, PathBuf};

use cg_engine::import::{self, DumpFrame, Frame};
use cg_model::params::{Params, Valid};

use crate::args::{FrameFlag, ImportLammpsArgs, ImportMercuryArgs};
use crate::error::CliError;

/// `cg import lammps DUMP [--contacts LOCAL] --out DIR`.
pub fn lammps(a: ImportLammpsArgs) -> Result<(), CliError> {
    let params = checked(&a.params)?;
    let text = read(&a.dump, "a LAMMPS text dump")?;
    let mut frames = import::parse_lammps_dump(&text, &a.dump)?;
    let mut notes = Vec::new();
    if let Some(names) = &a.contact_columns {
        column_names(names)?;
    }
    if let Some(local) = &a.contacts {
        let text = read(local, "a LAMMPS local dump of the contacts")?;
        let contacts = import::parse_lammps_local(&text, local, a.contact_columns.as_deref())?;
        notes.extend(attach(&mut frames, contacts, local)?);
    }
    let dt = a.dt.unwrap_or(params.derived().dt);
    let source = Source {
        path: &a.dump,
        contacts: a.contacts.as_deref(),
        notes,
    };
    write(&frames, &params, dt, a.frame, source, &a.out)
}

/// `cg import mercury NAME --out DIR`: NAME.data, with NAME.fstat and
/// NAME.restart where they are.
pub fn mercury(a: ImportMercuryArgs) -> Result<(), CliError> {
    let mut params: Params = (*checked(&a.params)?).clone();
    let known = a
        .data
        .extension()
        .is_some_and(|e| ["data", "fstat", "restart"].iter().any(|k| e == *k));
    let base = if known {
        a.data.with_extension("")
    } else {
        a.data.clone()
    };
    let file = |ext: &str| PathBuf::from(format!("{}.{ext}", base.display()));
    let (data, fstat, restart) = (file("data"), file("fstat"), file("restart"));
    let mut notes = Vec::new();
    let mut dt = a.dt;
    let restart_read = if restart.is_file() {
        Some(import::parse_mercury_restart(
            &read(&restart, "a MercuryDPM .restart file")?,
            &restart,
        )?)
    } else {
        None
    };
    if let Some(r) = &restart_read {
        for (flag, given, theirs) in [
            ("--rate", a.params.rate, r.shear_rate()),
            ("--dt", a.dt, Some(r.dt)),
        ] {
            if let (Some(g), Some(t)) = (given, theirs)
                && (g / t - 1.0).abs() > 1e-9
            {
                return Err(CliError::Usage(format!(
                    "{flag} {g}: {} says {t}; drop {flag} (the run's own value is used)",
                    restart.display()
                )));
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
        import::parse_mercury_data(&read(&data, "a MercuryDPM .data file")?, &data, rate, dt)?;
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
        let c = import::parse_mercury_fstat(&read(path, "a MercuryDPM .fstat file")?, path, dt)?;
        notes.extend(attach(&mut frames, c, path)?);
    }
    let source = Source {
        path: &data,
        contacts,
        notes,
    };
    write(&frames, &params, dt, a.frame, source, &a.out)
}

/// Refuse `--contact-columns` that are not each of id1, id2, fx, fy, fz
/// once, with `-` for the columns to skip.
fn column_names(names: &[String]) -> Result<(), CliError> {
    let usage = |why: String| {
        CliError::Usage(format!(
            "--contact-columns {}: {why}; name each column of the ENTRIES line in order, as id1, id2, fx, \
             fy, fz or - (skip), e.g. id1,id2,-,fx,fy,fz",
            names.join(",")
        ))
    };
    if let Some(odd) = names
        .iter()
        .find(|n| !matches!(n.as_str(), "id1" | "id2" | "fx" | "fy" | "fz" | "-"))
    {
        return Err(usage(format!("'{odd}' is not one of them")));
    }
    for want in import::lammps::CONTACT_COLUMNS {
        let times = names.iter().filter(|n| *n == want).count();
        if times != 1 {
            return Err(usage(format!("{want} appears {times} times")));
        }
    }
    Ok(())
}

/// Give the frames their source's contacts; a note if some contact frames
/// had no particle frame.
fn attach(
    frames: &mut [DumpFrame],
    contacts: Vec<import::ContactFrame>,
    path: &Path,
) -> Result<Option<String>, CliError> {
    let unused = import::attach_contacts(frames, contacts, path)?;
    Ok((unused > 0).then(|| {
        format!(
            "{}: {unused} contact frames at steps with no particle frame, left out",
            path.display()
        )
    }))
}

/// Where the frames came from, for the folder's description and the user.
struct Source<'a> {
    path: &'a Path,
    /// The contact file, if the contacts are the source's own.
    contacts: Option<&'a Path>,
    /// What the reading found worth saying.
    notes: Vec<String>,
}

/// The parameters of the flags, refusing those the source gives.
fn checked(flags: &crate::args::ParamFlags) -> Result<Valid, CliError> {
    for (given, flag) in [
        (flags.n.is_some(), "--n"),
        (flags.phi.is_some(), "--phi"),
        (flags.strain.is_some(), "--strain"),
    ] {
        if given {
            return Err(CliError::Usage(format!(
                "{flag}: an import takes the particle count, volume fraction and strain from its source; drop {flag}"
            )));
        }
    }
    flags.params()
}

/// The text of the source file `path` (`what` it should be).
fn read(path: &Path, what: &str) -> Result<String, CliError> {
    if !path.is_file() {
        let why = if path.exists() {
            "not a regular file"
        } else {
            "no such file"
        };
        return Err(CliError::Usage(format!(
            "{}: {why}; give {what}",
            path.display()
        )));
    }
    let bytes = cg_format::atomic::read_input(path, u64::MAX)?;
    String::from_utf8(bytes).map_err(|_| {
        CliError::Format(cg_format::FormatError::format(
            path,
            format!("not text, so not {what}"),
        ))
    })
}

fn write(
    frames: &[DumpFrame],
    params: &Valid,
    dt: f64,
    frame: FrameFlag,
    source: Source<'_>,
    out: &Path,
) -> Result<(), CliError> {
    let frame = match frame {
        FrameFlag::Lower => Frame::Lower,
        FrameFlag::Centre => Frame::Centre,
    };
    if out.exists() && !out.is_dir() {
        return Err(CliError::Usage(format!(
            "{}: --out is a file; give a new folder for the run",
            out.display()
        )));
    }
    let done = import::write_folder(frames, params, dt, frame, source.path, out)?;
    for note in source.notes.iter().chain(&done.notes) {
        eprintln!("note: {note}");
    }
    let contacts = match source.contacts {
        Some(c) => format!("contacts from {}", c.display()),
        None => "contacts and series rebuilt from the contact law".into(),
    };
    println!(
        "{}: {} frames of {} particles (phi {:.4}, strain {:.4} at the last), {contacts}",
        out.display(),
        done.frames,
        done.n,
        done.phi,
        done.strain
    );
    Ok(())
}
