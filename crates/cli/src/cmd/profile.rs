//! `cg profile`: coarse-grained profiles along y, to Parquet.

use std::time::Instant;

use cg_fields::KernelKind;
use cg_fields::io::{ProfileRequest, profile_run, write_profiles};

use crate::args::ProfileArgs;
use crate::error::CliError;

/// Read the run, coarse-grain the window, write the table.
pub fn run(a: ProfileArgs) -> Result<(), CliError> {
    let kind: KernelKind = a.kernel.parse().map_err(CliError::Usage)?;
    cg_format::folder::refuse_run_file(&a.out)?;
    let t = Instant::now();
    let r = profile_run(
        &a.run,
        &ProfileRequest {
            kernel: kind,
            width: a.width,
            points: a.points,
            imposed: a.imposed,
            from_strain: a.from_strain,
            to_strain: a.to_strain,
            density: a.density,
            per_snapshot: a.per_snapshot,
            every: a.every,
        },
    )?;
    write_profiles(&a.out, &r.windows, &r.spec, &r.material, r.params.as_ref())?;
    println!(
        "{}: {} bins, {} snapshots (strain {:.3} to {:.3}), {:?} kernel of width {}, in {:.2} s",
        a.out.display(),
        r.spec.points,
        r.windows[0].snapshots,
        r.windows[0].strain_from,
        r.windows[0].strain_to,
        kind,
        r.spec.kernel.width,
        t.elapsed().as_secs_f64()
    );
    Ok(())
}
