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
                let summary = if sweep.is_dir() {
                    sweep.join("summary.parquet")
                } else {
                    sweep
                };
                if !summary.exists() {
                    return Err(CliError::Usage(format!(
                        "{} does not exist: summarise the sweep first (`cg sweep DIR --summarise`)",
                        summary.display()
                    )));
                }
                summaries.push(summary);
            }
            plot::flow_curves(&summaries, &out)?
        }
        PlotCommand::Snapshot { run, strain, out } => plot::snapshot(&run, strain, &out)?,
        PlotCommand::Profiles { profile, out } => plot::profiles(&profile, &out)?,
        PlotCommand::Timestep { table, out } => crate::cmd::study::replot(&table, &out)?,
        PlotCommand::Order { runs, out } => {
            let mut curves = Vec::new();
            for r in &runs {
                let rep = cg_structure::analyse(
                    r,
                    &cg_structure::Options {
                        from_strain: None,
                        r_cut: None,
                    },
                )?;
                let label = r.file_name().map_or_else(
                    || r.display().to_string(),
                    |n| n.to_string_lossy().into_owned(),
                );
                curves.push((
                    label,
                    rep.evolution
                        .iter()
                        .map(|e| (e.strain, e.order_at_dominant.max(1e-4)))
                        .collect(),
                ));
            }
            plot::order_evolution(&curves, &out)?
        }
    };
    for f in files {
        println!("{}", f.display());
    }
    Ok(())
}
