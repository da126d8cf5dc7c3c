//! `cg import`: another code's output as a run folder (`cg_sim::import`).

use std::path::Path;

use cg_sim::import::{self, DumpFrame, Frame};
use cg_sim::params::Valid;

use crate::args::{FrameFlag, ImportLammpsArgs, ImportMercuryArgs};
use crate::error::CliError;

/// `cg import lammps DUMP --out DIR`.
pub fn lammps(a: ImportLammpsArgs) -> Result<(), CliError> {
    let params = a.params.params()?;
    let text = std::fs::read_to_string(&a.dump).map_err(|e| CliError::io(&a.dump, e))?;
    let frames = import::parse_lammps_dump(&text, &a.dump)?;
    let dt = a.dt.unwrap_or(params.derived().dt);
    write(&frames, &params, dt, a.frame, &a.dump, &a.out)
}

/// `cg import mercury NAME.data --out DIR`.
pub fn mercury(a: ImportMercuryArgs) -> Result<(), CliError> {
    let params = a.params.params()?;
    let path = if a.data.exists() || a.data.extension().is_some() {
        a.data.clone()
    } else {
        a.data.with_extension("data")
    };
    let text = std::fs::read_to_string(&path).map_err(|e| CliError::io(&path, e))?;
    let dt = a.dt.unwrap_or(params.derived().dt);
    let frames = import::parse_mercury_data(&text, &path, params.shear.rate, dt)?;
    write(&frames, &params, dt, a.frame, &path, &a.out)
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
    let done = import::write_folder(frames, params, dt, frame, source, out)?;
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
