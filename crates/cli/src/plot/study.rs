//! The figures of the studies: cost against accuracy (the time step and
//! precision study) and the coarse-graining width plateau.

use std::path::{Path, PathBuf};

use super::chart::*;
use crate::error::CliError;

/// What a speed-accuracy chart shows: the measures of its points' `errors`.
pub struct CostChart {
    /// The panels' titles: one panel for all the measures, or one a
    /// measure (as many as `names`).
    pub titles: &'static [&'static str],
    /// The measures' names, in the order of [`CostPoint::errors`].
    pub names: &'static [&'static str],
    /// The panels' y labels, one a panel.
    pub y_labels: &'static [&'static str],
    /// The note in the corner.
    pub note: &'static str,
    /// Values below this are drawn at it (a log axis needs a floor).
    pub floor: f64,
}

impl CostChart {
    /// The stresses and the granular temperature against the reference.
    pub const STRESSES: Self = Self {
        titles: &["Speed against accuracy"],
        names: &["p", "τ", "T_g"],
        y_labels: &["relative error against the finest time step"],
        note: "left to right:\ncoarse to fine dt;\ngrey: noise floor\n(median 2 s.e.)",
        floor: 1e-5,
    };
    /// The measures without sampling noise.
    pub const EXACT: Self = Self {
        titles: &[
            "Energy balance of the steady window",
            "Trajectory against the finest step's",
        ],
        names: &["energy", "trajectory"],
        y_labels: &[
            "|energy residual| (dE - W + D) / W",
            "RMS distance (mean diameters)",
        ],
        note: "left to right:\ncoarse to fine dt",
        // f64 rounding: a skin moves a trajectory by about this much
        floor: 1e-16,
    };
}

/// A speed-accuracy chart of `cg study timestep`: for each setting, its
/// cost (seconds per strain) against each of the chart's measures.
pub fn cost_accuracy(
    rows: &[CostPoint],
    chart: &CostChart,
    stem: &Path,
) -> Result<Vec<PathBuf>, CliError> {
    let names = chart.names;
    let mut kinds: Vec<(f64, bool)> = rows.iter().map(|r| (r.skin, r.mixed)).collect();
    kinds.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    kinds.dedup();
    let mut skins: Vec<f64> = kinds.iter().map(|k| k.0).collect();
    skins.dedup();
    let panels = chart.titles.len();
    let mut series: Vec<Vec<Series>> = (0..panels).map(|_| Vec::new()).collect();
    for (q, name) in names.iter().enumerate() {
        for &(skin, mixed) in &kinds {
            let precision = if mixed { ", mixed" } else { "" };
            series[q.min(panels - 1)].push(Series {
                label: format!("{name}, skin {skin}{precision}"),
                points: rows
                    .iter()
                    .filter(|r| (r.skin, r.mixed) == (skin, mixed) && r.errors[q].is_finite())
                    .map(|r| Pt {
                        x: r.seconds_per_strain,
                        y: r.errors[q].max(chart.floor),
                        err: 0.0,
                        // within its own noise: not resolved
                        mark: if r.errors[q] < r.noise[q] {
                            Mark::Open
                        } else {
                            Mark::Filled
                        },
                    })
                    .collect(),
                model: Vec::new(),
                // a mixed-precision series in its f64 twin's colour, dotted
                colour: q * skins.len() + skins.iter().position(|&s| s == skin).unwrap_or(0),
                style: usize::from(mixed),
                joined: true,
                faded: false,
            });
        }
    }
    // the band: the median of the points' noise floors
    let mut floors: Vec<f64> = rows
        .iter()
        .flat_map(|r| r.noise.iter().copied())
        .filter(|v| v.is_finite())
        .collect();
    floors.sort_by(f64::total_cmp);
    let band = floors.get(floors.len() / 2).copied();
    let styles = if kinds.iter().any(|k| k.1) {
        vec!["f64".to_string(), "mixed precision".to_string()]
    } else {
        Vec::new()
    };
    let charts: Vec<Chart<'_>> = series
        .into_iter()
        .enumerate()
        .map(|(k, series)| Chart {
            title: chart.titles[k],
            x_label: "cost: seconds per unit strain (one thread)",
            y_label: chart.y_labels[k],
            log_x: true,
            log_y: true,
            series,
            note: chart.note,
            levels: &[],
            band,
            styles: &styles,
            open: &["within its own", "noise (2 s.e.)"],
            inset: None,
        })
        .collect();
    write_panels(stem, &charts, panels)
}

/// One setting of the time-step study, for [`cost_accuracy`].
#[derive(Debug, Clone)]
pub struct CostPoint {
    /// Verlet skin.
    pub skin: f64,
    /// Whether the pair forces ran in mixed precision.
    pub mixed: bool,
    /// Wall seconds per unit strain.
    pub seconds_per_strain: f64,
    /// The chart's measures, in the order of [`CostChart::names`] (NaN:
    /// not measured, left out).
    pub errors: Vec<f64>,
    /// Twice the combined standard error of each (NaN: unknown or none):
    /// values below it are not resolved.
    pub noise: Vec<f64>,
}

/// One kernel width of `cg study width`: `(width, cutoff, mean p, spread
/// of p(y), mean tau, spread of tau(y))`, lengths and stresses in the
/// project's units.
pub type WidthRow = (f64, f64, f64, f64, f64, f64);

/// The width plateau chart: y-means of p and tau (flat) and their spread
/// over y (falling) against the kernel width.
pub fn width_plateau(rows: &[WidthRow], stem: &Path) -> Result<Vec<PathBuf>, CliError> {
    let pt = |x: f64, y: f64| Pt {
        x,
        y,
        err: 0.0,
        mark: Mark::Filled,
    };
    let column = |colour: usize, label: &str, y: fn(&WidthRow) -> f64| Series {
        label: label.into(),
        points: rows.iter().map(|r| pt(r.0, y(r))).collect(),
        model: Vec::new(),
        colour,
        style: 0,
        joined: true,
        faded: false,
    };
    let series = vec![
        column(0, "mean p", |r| r.2),
        column(1, "mean τ", |r| r.4),
        column(2, "spread p(y)", |r| r.3),
        column(3, "spread τ(y)", |r| r.5),
    ];
    write_both(
        stem,
        &Chart {
            title: "Coarse-graining width plateau",
            x_label: "kernel width w (xᵤ)",
            y_label: "stress (mᵤ / (xᵤ tᵤ²))",
            log_x: true,
            log_y: true,
            series,
            note: "means over y: flat;\nspread over y:\nnoise, falls with w",
            levels: &[],
            band: None,
            styles: &[],
            open: &["layered or", "banded"],
            inset: None,
        },
    )
}
