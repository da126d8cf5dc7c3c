//! `cg import`: another code's output as a run folder (`cg_sim::import`).

use cg_sim::import::{self, Frame};

use crate::args::{FrameFlag, ImportLammpsArgs};
use crate::error::CliError;

/// `cg import lammps DUMP --out DIR`.
pub fn lammps(a: ImportLammpsArgs) -> Result<(), CliError> {
    let params = a.params.params()?;
    let text = std::fs::read_to_string(&a.dump).map_err(|e| CliError::io(&a.dump, e))?;
    let frames = import::parse_lammps_dump(&text, &a.dump)?;
    let frame = match a.frame {
        FrameFlag::Lower => Frame::Lower,
        FrameFlag::Centre => Frame::Centre,
    };
    let dt = a.dt.unwrap_or(params.derived().dt);
    let done = import::lammps(&frames, &params, dt, frame, &a.dump, &a.out)?;
    println!(
        "{}: {} frames of {} particles (phi {:.4}, strain {:.4} at the last), contacts and series rebuilt",
        a.out.display(),
        done.frames,
        done.n,
        done.phi,
        done.strain
    );
    Ok(())
}
