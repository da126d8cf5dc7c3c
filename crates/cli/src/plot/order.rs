//! How the order parameters evolve with strain, run by run.

use std::path::{Path, PathBuf};

use super::chart::*;
use crate::error::CliError;

/// One run's layer order against strain: its label, the (strain, order)
/// points, and the strain of the onset of layering, if it layered.
pub type OrderCurve = (String, Vec<(f64, f64)>, Option<f64>);

/// Order parameters against strain for several runs (the transient into
/// layers): the layer order at each run's dominant count, and q6.
pub fn order_evolution(
    runs: &[OrderCurve],
    n: usize,
    stem: &Path,
) -> Result<Vec<PathBuf>, CliError> {
    let series = runs
        .iter()
        .enumerate()
        .map(|(colour, (label, pts, onset))| Series {
            label: label.clone(),
            points: pts
                .iter()
                .map(|&(x, y)| Pt {
                    x,
                    y,
                    err: 0.0,
                    // the snapshot where the layers set in, open
                    mark: if onset.is_some_and(|o| (x - o).abs() < 1e-9) {
                        Mark::Open
                    } else {
                        Mark::Filled
                    },
                })
                .collect(),
            model: Vec::new(),
            colour,
            style: 0,
            joined: true,
            faded: false,
        })
        .collect();
    let random = 1.0 / (n.max(1) as f64).sqrt();
    write_both(
        stem,
        &Chart {
            title: "Layer order against strain",
            x_label: "strain",
            y_label: "layer order |<exp(2πi n y / L)>|",
            log_x: false,
            log_y: true,
            series,
            note: "dashed: 1/√N\n(random packing)\nand 0.2 (layered)",
            levels: &[random, cg_structure::report::LAYER_THRESHOLD],
            band: None,
            styles: &[],
            open: &["onset of", "layering"],
            inset: None,
        },
    )
}
