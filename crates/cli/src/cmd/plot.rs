//! `cg plot`: figures.

use crate::args::PlotCommand;
use crate::error::CliError;
use crate::plot;

/// Draw the requested figure and say where it went.
pub fn run(c: PlotCommand) -> Result<(), CliError> {
    let files = match c {
        PlotCommand::FlowCurves { sweeps, out } => {
            let mut summaries = Vec::with_capacity(sweeps.len());
            for sweep in sweeps {
                summaries.push(super::summary_of(&sweep)?);
            }
            plot::flow_curves(&summaries, &out)?
        }
        PlotCommand::Snapshot { run, strain, out } => plot::snapshot(&run, strain, &out)?,
        PlotCommand::Profiles { profile, out } => plot::profiles(&profile, &out)?,
        PlotCommand::Kymograph {
            profile,
            field,
            out,
        } => plot::kymograph(&profile, &field, &out)?,
        PlotCommand::Timestep { table, out } => crate::cmd::study::replot(&table, &out)?,
        PlotCommand::Order { runs, out } => {
            let mut curves = Vec::new();
            let mut n = 0;
            for r in &runs {
                // the layer measures only: no bond order, no profiles
                let paths = cg_format::open::RunPaths::open(r)?;
                let (snaps, table) = cg_format::read::read_snapshots(&paths.particles)?;
                let d = cg_structure::report::mean_diameter(&table, &snaps);
                let rep = cg_structure::report::layer_evolution(&snaps, d, None)?;
                let params = table.params();
                let label = params.as_ref().map_or_else(
                    || r.display().to_string(),
                    // short enough for the legend column: the model is the
                    // caption's to say
                    // (B: boundary drive, A: affine)
                    |p| {
                        format!(
                            "{} {:e} N{} s{} {}",
                            p.system.phi,
                            p.shear.rate,
                            p.system.n,
                            p.system.seed,
                            match p.shear.drive {
                                cg_model::params::DriveKind::Boundary => "B",
                                cg_model::params::DriveKind::Affine => "A",
                            }
                        )
                    },
                );
                n = n.max(params.map_or(0, |p| p.system.n));
                curves.push((
                    label,
                    rep.evolution
                        .iter()
                        .map(|e| (e.strain, e.order_at_dominant.max(1e-4)))
                        .collect(),
                    rep.onset_strain,
                ));
            }
            plot::order_evolution(&curves, n, &out)?
        }
    };
    for f in files {
        println!("{}", f.display());
    }
    Ok(())
}
