//! `cg import`: another code's output as a run folder (`cg_sim::import`).

use std::path::Path;

use cg_sim::import::{self, DumpFrame, Frame};
use cg_sim::params::Valid;

use crate::args::{FrameFlag, ImportLammpsArgs, ImportMercuryArgs};
use crate::error::CliError;

/// `cg import lammps DUMP --out DIR`.
pub fn lammps(a: ImportLammpsArgs) -> Result<(), CliError> {
    let params = checked(&a.params)?;
    let text = read(&a.dump, "a LAMMPS text dump")?;
    let frames = import::parse_lammps_dump(&text, &a.dump)?;
    let dt = a.dt.unwrap_or(params.derived().dt);
    write(&frames, &params, dt, a.frame, &a.dump, &a.out)
}

/// `cg import mercury NAME.data --out DIR`.
pub fn mercury(a: ImportMercuryArgs) -> Result<(), CliError> {
    let params = checked(&a.params)?;
    let path = if a.data.exists() || a.data.extension().is_some() {
        a.data.clone()
    } else {
        a.data.with_extension("data")
    };
    let text = read(&path, "a MercuryDPM .data file")?;
    let dt = a.dt.unwrap_or(params.derived().dt);
    let frames = import::parse_mercury_data(&text, &path, params.shear.rate, dt)?;
    write(&frames, &params, dt, a.frame, &path, &a.out)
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
        return Err(CliError::Usage(format!(
            "{}: no such file; give {what}",
            path.display()
        )));
    }
    let bytes = std::fs::read(path).map_err(|e| CliError::io(path, e))?;
    String::from_utf8(bytes).map_err(|_| {
        CliError::Sim(cg_sim::SimError::format(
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
    source: &Path,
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
    let done = import::write_folder(frames, params, dt, frame, source, out)?;
    for note in &done.notes {
        eprintln!("note: {note}");
    }
    println!(
        "{}: {} frames of {} particles (phi {:.4}, strain {:.4} at the last), contacts and series rebuilt",
        out.display(),
        done.frames,
        done.n,
        done.phi,
        done.strain
    );
    Ok(())
}
