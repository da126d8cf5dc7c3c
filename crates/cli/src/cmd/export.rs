//! `cg export`: a run's snapshots as extended XYZ, a LAMMPS text dump or
//! GSD (`cg_format::export`), each particle's y-layer index in the XYZ and the
//! GSD.

use std::io::{BufWriter, Write};

use cg_format::export::{gsd, write_lammps, write_xyz};
use cg_structure::layers::{assign, layering};

use crate::args::{ExportArgs, ExportFormat};
use crate::error::CliError;

/// Write every `--every`-th snapshot of the run into `--out`, atomically.
pub fn run(a: ExportArgs) -> Result<(), CliError> {
    cg_format::folder::refuse_run_file(&a.out)?;
    if a.out.is_dir() {
        return Err(CliError::Usage(format!(
            "{}: --out is a folder; give a file name",
            a.out.display()
        )));
    }
    if let Some(parent) = a.out.parent().filter(|p| !p.as_os_str().is_empty())
        && !parent.is_dir()
    {
        return Err(CliError::Usage(format!(
            "{}: the folder of --out does not exist; create it first",
            parent.display()
        )));
    }
    let paths = cg_format::open::RunPaths::open(&a.run)?;
    let (snaps, table) = cg_format::read::read_snapshots(&paths.particles)?;
    let d = cg_structure::report::mean_diameter(&table, &snaps);
    let frames: Vec<_> = snaps.iter().step_by(a.every).collect();
    let layers = |s: &cg_format::read::Snapshot| assign(s, &layering(s, d));
    if a.format == ExportFormat::Gsd {
        let layer: Vec<Vec<usize>> = frames.iter().map(|s| layers(s)).collect();
        let with: Vec<_> = frames
            .iter()
            .zip(&layer)
            .map(|(s, l)| (*s, Some(&l[..])))
            .collect();
        cg_format::atomic::write(&a.out, &gsd(&with))?;
    } else {
        cg_format::atomic::write_with(&a.out, |file, tmp| {
            let io = |e| cg_format::FormatError::io(tmp, e);
            let mut w = BufWriter::new(file);
            for s in &frames {
                match a.format {
                    ExportFormat::Xyz => write_xyz(&mut w, s, Some(&layers(s))),
                    _ => write_lammps(&mut w, s),
                }
                .map_err(io)?;
            }
            w.flush().map_err(io)?;
            w.into_inner().map_err(|e| io(e.into_error()))
        })?;
    }
    println!(
        "{}: {} of {} snapshots, {} particles each",
        a.out.display(),
        frames.len(),
        snaps.len(),
        snaps[0].pos.len()
    );
    Ok(())
}
