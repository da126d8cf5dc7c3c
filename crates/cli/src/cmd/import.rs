//! `cg import`: another code's output as a run folder
//! (`cg_engine::import::source`, which the Python module calls too).

use cg_engine::import::Frame;
use cg_engine::import::source::{self, Import};
use cg_model::params::Valid;

use crate::args::{FrameFlag, ImportLammpsArgs, ImportMercuryArgs};
use crate::error::CliError;

/// `cg import lammps DUMP [--contacts LOCAL] --out DIR`.
pub fn lammps(a: ImportLammpsArgs) -> Result<(), CliError> {
    let params = checked(&a.params)?;
    let done = source::lammps(
        &a.dump,
        a.contacts.as_deref(),
        a.contact_columns.as_deref(),
        &params,
        a.dt,
        frame(a.frame),
        &a.out,
    )?;
    report(&done, &a.out);
    Ok(())
}

/// `cg import mercury NAME --out DIR`: NAME.data, with NAME.fstat and
/// NAME.restart where they are.
pub fn mercury(a: ImportMercuryArgs) -> Result<(), CliError> {
    let params = checked(&a.params)?;
    let done = source::mercury(
        &a.data,
        &params,
        a.params.rate,
        a.dt,
        frame(a.frame),
        &a.out,
    )?;
    report(&done, &a.out);
    Ok(())
}

fn frame(f: FrameFlag) -> Frame {
    match f {
        FrameFlag::Lower => Frame::Lower,
        FrameFlag::Centre => Frame::Centre,
    }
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

fn report(done: &Import, out: &std::path::Path) {
    let w = &done.written;
    for note in &w.notes {
        eprintln!("note: {note}");
    }
    let contacts = match &done.contacts {
        Some(c) => format!("contacts from {}", c.display()),
        None => "contacts and series rebuilt from the contact law".into(),
    };
    println!(
        "{}: {} frames of {} particles (phi {:.4}, strain {:.4} at the last), {contacts}",
        out.display(),
        w.frames,
        w.n,
        w.phi,
        w.strain
    );
}
