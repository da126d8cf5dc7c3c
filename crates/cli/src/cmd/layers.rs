//! `cg layers`: the structure verdict of a run.

use crate::args::LayersArgs;
use crate::error::CliError;

/// The order parameters of one snapshot, as `cg layers --at-strain` prints
/// them (and tests/python/check_structure.py compares with freud).
#[derive(serde::Serialize)]
struct SnapshotMetrics {
    strain: f64,
    le_offset: f64,
    r_cut: f64,
    q4: f64,
    q6: f64,
    layer_count: usize,
    layer_order: f64,
    /// `A_n` for n = 1, 2, ...
    amplitudes: Vec<f64>,
    rdf_r_max: f64,
    rdf_r: Vec<f64>,
    rdf_g: Vec<f64>,
}

fn snapshot_metrics(a: &LayersArgs, strain: f64) -> Result<(), CliError> {
    use cg_structure::{bond_order, layers};
    let paths = cg_format::open::RunPaths::open(&a.run)?;
    let (snaps, table) = cg_format::read::read_snapshots(&paths.particles)?;
    let d = cg_structure::report::mean_diameter(&table, &snaps);
    let s = cg_format::read::nearest_snapshot(&snaps, strain, "--at-strain")?;
    let r_cut = 1.4 * d;
    let (q4, q6) = bond_order::mean_steinhardt(s, &bond_order::neighbour_pairs(s, r_cut));
    let l = layers::layering(s, d);
    let y: Vec<f64> = s.pos.iter().map(|p| p.y).collect();
    let amplitudes = (1..=layers::max_layers(s.sim_box.ly, d))
        .map(|n| {
            let (re, im) = layers::amplitude(&y, s.sim_box.ly, n);
            (re * re + im * im).sqrt()
        })
        .collect();
    let rdf_r_max = 2.5 * d;
    let (rdf_r, rdf_g) = bond_order::rdf(s, rdf_r_max, 50);
    let m = SnapshotMetrics {
        strain: s.strain,
        le_offset: s.sim_box.offset,
        r_cut,
        q4,
        q6,
        layer_count: l.count,
        layer_order: l.order,
        amplitudes,
        rdf_r_max,
        rdf_r,
        rdf_g,
    };
    if a.json {
        println!("{}", serde_json::to_string_pretty(&m).expect("serialises"));
    } else {
        println!(
            "snapshot at strain {:.3}: q4 {:.4}, q6 {:.4} (r_cut {r_cut}), {} layers with order {:.4}",
            m.strain, m.q4, m.q6, m.layer_count, m.layer_order
        );
    }
    Ok(())
}

/// Analyse and print (JSON or a short table).
pub fn run(a: LayersArgs) -> Result<(), CliError> {
    if let Some(strain) = a.at_strain {
        return snapshot_metrics(&a, strain);
    }
    let (r, note) = cg_analysis::summary::layers(&a.run, a.from_strain)?;
    if let Some(note) = note {
        eprintln!("cg layers: {note}");
    }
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
        (Some(s), Some(c)) => println!(
            "onset strain  {s:.3}; layer changes per particle per strain {c:.3}{}",
            r.crossings_before_onset
                .map_or(String::new(), |b| format!(" (before the onset: {b:.3})"))
        ),
        (Some(s), None) => println!("onset strain  {s:.3}"),
        _ => {}
    }
    if let Some(m) = &r.per_layer {
        let c = |v: Option<f64>| v.map_or_else(|| "-".to_string(), |v| format!("{v:.3}"));
        println!(
            "per layer     between layers {:.2} to {:.2} x the imposed rate, inside them {:.2}; layer changes per \
             particle per strain: small half {}, large half {}; size segregation {} (1: mixed); \
             --json for each layer",
            m.slip.iter().copied().fold(f64::INFINITY, f64::min),
            m.slip.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            m.in_layer_rate,
            c(m.crossings_small),
            c(m.crossings_large),
            c(m.segregation)
        );
    }
    if let Some(p) = &r.planes {
        println!(
            "planes        strongest along any direction the shear keeps: order {:.3} (random level {:.3}) at \
             (n_y, n_z) = ({}, {}), normal {:.1} degrees from y toward z, spacing {:.3} = {:.3} diameters{}",
            p.order,
            p.random_level,
            p.count_y,
            p.count_z,
            p.tilt_degrees,
            p.spacing,
            p.spacing_diameters,
            match p.onset_strain {
                None => String::new(),
                Some(o) if r.evolution.first().is_some_and(|e| o <= e.strain) =>
                    "; present from the first snapshot".into(),
                Some(o) => format!("; set in at strain {o:.3}"),
            }
        );
    }
    println!(
        "bond order    q4 {:.3}, q6 {:.3}, in-layer psi6 {:.3}",
        r.q4, r.q6, r.psi6
    );
    println!(
        "shear band    {}  (half the velocity rise carried by {:.0} % of the height; threshold {:.0} %{}; fastest bin {:.2} x the mean rate)",
        r.shear_band,
        100.0 * r.localisation,
        100.0 * r.thresholds.1,
        r.band_noise_floor.map_or(String::new(), |f| format!(
            ", noise alone reaches {:.0} %",
            100.0 * f
        )),
        r.max_rate_ratio
    );
    println!(
        "secondary flow {:.3} of the image speed; clustering {:.2} (initial {:.2})",
        r.secondary_flow, r.clustering, r.clustering_initial
    );
    Ok(())
}
