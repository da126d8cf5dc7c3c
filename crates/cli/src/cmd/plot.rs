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
        PlotCommand::Layering { sweeps, out } => {
            let mut summaries = Vec::with_capacity(sweeps.len());
            for sweep in sweeps {
                summaries.push(super::summary_of(&sweep)?);
            }
            plot::layering_diagram(&summaries, &out)?
        }
        PlotCommand::Layers {
            run,
            from_strain,
            out,
        } => {
            let (r, note) = cg_analysis::summary::layers(&run, from_strain)?;
            if let Some(note) = note {
                eprintln!("cg plot layers: {note}");
            }
            let (from, to, _) = r.window;
            let Some(m) = r.per_layer.as_ref() else {
                let threshold = cg_structure::report::LAYER_THRESHOLD;
                let planes = r.planes.filter(|p| p.order > threshold && p.count_z != 0);
                let hint = match (r.onset_strain, planes) {
                    (Some(o), _) => format!("give --from-strain {o:.3}, where the layers set in"),
                    (None, Some(p)) => format!(
                        "its strongest planes are tilted {:.1} degrees toward z (order {:.3}, `cg layers`), \
                         and the per-layer profiles follow layers along y only",
                        p.tilt_degrees, p.order
                    ),
                    (None, None) => "the run does not layer along y in this window".into(),
                };
                return Err(CliError::Usage(format!(
                    "{}: no layers along y over strain {from:.3} to {to:.3} (the amplitude at its \
                     dominant count of {} is {:.3}, at or below the threshold {threshold}): nothing to \
                     draw; {hint}",
                    run.display(),
                    r.layer_count,
                    r.layer_order,
                )));
            };
            let dir = cg_format::open::RunPaths::open(&run)?.dir;
            let params = cg_format::read::run_params(&dir)?;
            let ly = r.layer_spacing * r.layer_count as f64;
            plot::layer_profiles(m, params.shear.rate, ly, (from, to), &out)?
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
