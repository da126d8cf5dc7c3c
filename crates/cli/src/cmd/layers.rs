//! `cg layers`: the structure verdict of a run.

use cg_structure::{Options, analyse};

use crate::args::LayersArgs;
use crate::error::CliError;

/// Analyse and print (JSON or a short table).
pub fn run(a: LayersArgs) -> Result<(), CliError> {
    let r = analyse(
        &a.run,
        &Options {
            from_strain: a.from_strain,
            r_cut: None,
        },
    )?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r).expect("serialises"));
        return Ok(());
    }
    let (from, to, n) = r.window;
    println!("steady window: strain {from:.3} to {to:.3} ({n} snapshots)");
    println!(
        "layered       {}  ({} layers, order {:.3}, threshold {}; spacing {:.3} = {:.3} diameters)",
        r.layered,
        r.layer_count,
        r.layer_order,
        r.thresholds.0,
        r.layer_spacing,
        r.layer_spacing_diameters
    );
    match (r.onset_strain, r.crossings_per_strain) {
        (Some(s), Some(c)) => {
            println!("onset strain  {s:.3}; layer changes per particle per strain {c:.3}")
        }
        (Some(s), None) => println!("onset strain  {s:.3}"),
        _ => {}
    }
    println!(
        "bond order    q4 {:.3}, q6 {:.3}, in-layer psi6 {:.3}",
        r.q4, r.q6, r.psi6
    );
    println!(
        "shear band    {}  (half the velocity rise carried by {:.0} % of the height; threshold {:.0} %; fastest bin {:.2} x the mean rate)",
        r.shear_band,
        100.0 * r.localisation,
        100.0 * r.thresholds.1,
        r.max_rate_ratio
    );
    println!(
        "secondary flow {:.3} of the image speed; clustering {:.2} (initial {:.2})",
        r.secondary_flow, r.clustering, r.clustering_initial
    );
    Ok(())
}
