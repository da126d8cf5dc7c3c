//! `cg profile`: coarse-grained profiles along y, to Parquet.

use std::time::Instant;

use cg_fields::io::{Material, load_run, window, write_profiles};
use cg_fields::profile::{average, profiles};
use cg_fields::{Fluctuation, Kernel, KernelKind, ProfileSpec};

use crate::args::ProfileArgs;
use crate::error::CliError;

/// Read the run, coarse-grain the window, write the table.
pub fn run(a: ProfileArgs) -> Result<(), CliError> {
    let kind: KernelKind = a.kernel.parse().map_err(CliError::Usage)?;
    cg_format::folder::refuse_run_file(&a.out)?;
    let t = Instant::now();
    let data = load_run(&a.run)?;
    let material = match (&data.params, a.density) {
        (_, Some(density)) => Material {
            density,
            ..data.params.as_ref().map(Material::of).unwrap_or(Material {
                density,
                diameter: 2.0,
                stiffness: 1e5,
            })
        },
        (Some(p), None) => Material::of(p),
        (None, None) => {
            return Err(CliError::Usage(format!(
                "{} carries no run configuration: pass --density (and the material's scales are assumed to be the paper's)",
                a.run.display()
            )));
        }
    };
    let width = a.width.unwrap_or(0.5 * material.diameter);
    let spec = ProfileSpec {
        kernel: Kernel::new(kind, width),
        points: a.points,
        fluctuation: if a.imposed {
            Fluctuation::Imposed
        } else {
            Fluctuation::Local
        },
    };
    // each profile holds a few dozen columns of `points` rows, one per
    // snapshot of the window (all of them kept with --per-snapshot)
    let kept = if a.per_snapshot {
        data.snapshots.len() + 1
    } else {
        2
    };
    cg_engine::limits::check_memory(
        a.points as f64 * 40.0 * 8.0 * kept as f64,
        "--points",
        a.points,
    )?;
    let chosen: Vec<_> = window(&data.snapshots, a.from_strain, a.to_strain)?
        .into_iter()
        .cloned()
        .collect();
    let per = profiles(&spec, &chosen, &data.contacts, material.density)?;
    let mut windows = vec![average(&per)?];
    if a.per_snapshot {
        windows.extend(per);
    }
    write_profiles(&a.out, &windows, &spec, &material, data.params.as_ref())?;
    println!(
        "{}: {} bins, {} snapshots (strain {:.3} to {:.3}), {:?} kernel of width {width}, in {:.2} s",
        a.out.display(),
        spec.points,
        windows[0].snapshots,
        windows[0].strain_from,
        windows[0].strain_to,
        kind,
        t.elapsed().as_secs_f64()
    );
    Ok(())
}
