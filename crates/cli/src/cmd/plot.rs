//! `cg plot`: figures.

use crate::args::PlotCommand;
use crate::error::CliError;
use crate::plot;

/// Draw the requested figure and say where it went.
pub fn run(c: PlotCommand) -> Result<(), CliError> {
    let files = match c {
        PlotCommand::FlowCurves { sweep, out } => {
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
            plot::flow_curves(&summary, &out)?
        }
        PlotCommand::Snapshot { run, strain, out } => plot::snapshot(&run, strain, &out)?,
        PlotCommand::Profiles { profile, out } => plot::profiles(&profile, &out)?,
    };
    for f in files {
        println!("{}", f.display());
    }
    Ok(())
}
