//! One run's analysis: the steady state, its averages with error bars, the
//! dimensionless numbers and the structure verdicts. This is `cg analyse`,
//! and one row of a sweep's `summary.parquet` ([`crate::table`]).
//!
//! Steady state (docs/analysis.md): unless `--from-strain` is given, the
//! transient is cut where MSER puts it for both pressure and temperature
//! (the later of the two), never past half the series. The rest is called
//! steady when at least one strain unit is left and the means of its two
//! halves agree within three combined standard errors, for p and T_g.

use std::path::Path;

use cg_format::open::RunPaths;
use cg_format::read::Table;
use cg_format::status::Phase;
use cg_model::drag::DragLaw;
use cg_model::params::{AffineDashpot, Control, DriveKind};
use serde::{Deserialize, Serialize};

use cg_structure::tensor::Sym3;

use crate::error::AnalysisError;
use crate::stats;

/// The analysis of one run. Units: stress in the scaled units, eta in
/// stress x time, temperatures as velocity squared.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[allow(non_snake_case)]
pub struct Summary {
    /// Run folder name.
    pub name: String,
    /// Volume fraction: the imposed one at fixed volume; under the
    /// pressure control, the steady window's mean.
    pub phi: f64,
    /// The standard error of `phi` under the pressure control (block
    /// averaging, as p's); null at fixed volume, where phi is imposed.
    pub phi_err: Option<f64>,
    /// What held the box: `volume` (fixed) or `pressure` (a servo on the
    /// box height).
    pub control: Control,
    /// The imposed pressure under the pressure control, stress units; null
    /// at fixed volume.
    pub pressure_target: Option<f64>,
    /// Shear rate, 1/time: the imposed one, or under the shear-stress
    /// control the steady window's mean.
    pub shear_rate: f64,
    /// Its standard error under the shear-stress control; null where the
    /// rate is imposed.
    pub shear_rate_err: Option<f64>,
    /// The imposed shear stress under the shear-stress control, stress
    /// units; null where the rate is imposed.
    pub shear_stress_target: Option<f64>,
    /// Particles.
    pub n: i64,
    /// Seed.
    pub seed: i64,
    /// Drive (boundary or affine).
    pub drive: DriveKind,
    /// What the dashpot sees under the affine drive (full or fluctuating;
    /// "full" under the boundary drive, where it sees everything).
    pub affine_dashpot: AffineDashpot,
    /// Background drag coefficient C, mass/time.
    pub background_drag: f64,
    /// Drag law (uniform or mass).
    pub drag_law: DragLaw,
    /// The model in a few words, from drive, dashpot and drag
    /// ([`cg_model::Params::model_label`]): the flow-curve figures draw one
    /// line style per model.
    pub model: String,
    /// Where the run stands: finished (its checkpoint, or without one its
    /// series, reaches the run's strain), failed, or shearing (unfinished);
    /// `cg_format::read::phase`.
    pub status: Phase,
    /// Strain reached.
    pub strain_total: f64,
    /// Strain discarded as transient.
    pub strain_discarded: f64,
    /// Whether the retained window passed the stationarity test.
    pub steady: bool,
    /// Why not, when not steady.
    pub steady_note: String,
    /// Pressure.
    pub p: f64,
    /// Its standard error.
    pub p_err: f64,
    /// Shear stress `-sigma_xy`.
    pub tau: f64,
    /// Its standard error.
    pub tau_err: f64,
    /// Viscosity `tau / shear_rate`.
    pub eta: f64,
    /// Its standard error.
    pub eta_err: f64,
    /// Bulk friction `tau / p`.
    pub mu: f64,
    /// Its standard error.
    pub mu_err: f64,
    /// Inertial number `shear_rate d / sqrt(p / rho)`.
    pub I: f64,
    /// Its standard error (from p's).
    pub I_err: f64,
    /// Softness `p d / k_n`.
    pub p_star: f64,
    /// Granular temperature about the imposed profile.
    pub temperature: f64,
    /// Dimensionless temperature `T rho d / k_n`.
    pub T_star: f64,
    /// Its standard error.
    pub T_star_err: f64,
    /// Contacts per particle.
    pub coordination: f64,
    /// First normal-stress difference `N1 = sxx - syy` of the
    /// compression-positive stress (docs/schema.md), stress units; the
    /// tension-positive rheology convention's N1 is its negative. Null for
    /// summaries written before it.
    pub n1: Option<f64>,
    /// Its standard error (block averaging, as p's).
    pub n1_err: Option<f64>,
    /// Second normal-stress difference `N2 = syy - szz`, as `n1`.
    pub n2: Option<f64>,
    /// Its standard error.
    pub n2_err: Option<f64>,
    /// Principal stresses of the window's mean stress, largest
    /// (most compressive) first, stress units.
    pub s1: Option<f64>,
    /// The intermediate principal stress.
    pub s2: Option<f64>,
    /// The smallest principal stress.
    pub s3: Option<f64>,
    /// Angle of the major principal stress in the flow-gradient plane,
    /// degrees from +x towards -y (docs/structure.md): 45 for a Newtonian
    /// fluid.
    pub stress_angle: Option<f64>,
    /// Contact fabric anisotropy `|R'|` over the window's contact
    /// snapshots (`cg_structure::fabric`), dimensionless; null without
    /// contact snapshots in the window.
    pub fabric_anisotropy: Option<f64>,
    /// Its standard error over the snapshots.
    pub fabric_anisotropy_err: Option<f64>,
    /// Angle of the fabric's major direction, degrees, as `stress_angle`.
    pub fabric_angle: Option<f64>,
    /// Alignment of the stress and fabric deviators, `s' : R' / (|s'|
    /// |R'|)`: 1 when coaxial and proportional.
    pub stress_fabric_alignment: Option<f64>,
    /// Energy balance over the window: `(dE - W + D_contact + D_drag) / W`
    /// with `E` the kinetic and elastic energy and `W` the shear's work
    /// (null for series written before the energy account).
    pub energy_residual: Option<f64>,
    /// The drag's share of the dissipation in the window, `D_drag /
    /// (D_contact + D_drag)`: near 1 the flow is overdamped by the drag.
    pub drag_share: Option<f64>,
    /// Block size (series rows) of the quantity among p, tau and T_g with
    /// the fewest blocks (the slowest to decorrelate).
    pub block: i64,
    /// Its blocks in the window.
    pub blocks: i64,
    /// Which quantity that is: "p", "tau" or "T_g".
    #[serde(default)]
    pub blocks_of: String,
    /// Whether there were enough blocks (8) for the error bars to be
    /// trusted.
    pub errors_reliable: bool,
    /// Layered steady state (null when no snapshots to tell).
    pub layered: Option<bool>,
    /// Layer count.
    pub layer_count: Option<i64>,
    /// Layer order parameter.
    pub layer_order: Option<f64>,
    /// Strain at which layering set in.
    pub onset_strain: Option<f64>,
    /// Shear band in the velocity profile.
    pub shear_band: Option<bool>,
    /// Fraction of the height carrying half the velocity rise.
    pub localisation: Option<f64>,
    /// The localisation noise alone reaches (`cg_structure::flow`).
    pub band_noise_floor: Option<f64>,
    /// Layered runs: the fastest shear between neighbouring layers over
    /// the imposed rate (the largest of `cg_structure::layers::
    /// LayerMeasures::slip`; 1 for a uniform shear, far above for a band).
    pub interlayer_slip: Option<f64>,
    /// Layered runs: the shear rate inside the layers over the imposed.
    pub in_layer_rate: Option<f64>,
    /// Layered runs: layer changes per particle per strain of the smaller
    /// and the larger half of the particles.
    pub crossings_small: Option<f64>,
    /// See [`Self::crossings_small`].
    pub crossings_large: Option<f64>,
    /// Layered runs: the spread of the layers' mean diameters over random
    /// membership's (about 1 unsegregated).
    pub layer_segregation: Option<f64>,
    /// The time step as contact durations' fractions: `dt = t_c /
    /// steps_per_contact` (null in summaries written before it was
    /// recorded).
    pub steps_per_contact: Option<f64>,
    /// The size distribution's `r_max / r_min` (null in summaries written
    /// before it was recorded).
    pub polydispersity: Option<f64>,
    /// The box's relative sides `x:y:z` as configured (`system.box_shape`
    /// over its x side; `1:1:1` a cube; under the pressure control `L_y`
    /// then moves).
    pub box_shape: String,
    /// The Fourier amplitude of the strongest planes over the window along
    /// any direction the shear keeps (`cg_structure::layers::Planes`; null
    /// without snapshots, and in summaries written before it was measured).
    pub plane_order: Option<f64>,
    /// The signed angle of those planes' normal from y toward z, degrees
    /// (0: layers along y, 90: planes stacked along the vorticity;
    /// `cg_structure::layers::Planes::tilt_degrees`).
    pub plane_tilt: Option<f64>,
    /// Where those planes set in, strain units (the onset rule of the
    /// layers along y applied to their amplitude in every snapshot;
    /// `cg_structure::layers::Planes::onset_strain`): null where their
    /// order is at or below the layering threshold, and in summaries
    /// written before version 5.
    pub plane_onset: Option<f64>,
    /// Run folder.
    pub dir: String,
}

impl Summary {
    /// Whether this run is longer than `other` beyond rounding (strains
    /// within 1e-6 of each other are one length): how the figures and the
    /// layering diagram choose among runs of one point.
    pub fn longer_than(&self, other: &Summary) -> bool {
        self.strain_total > other.strain_total * (1.0 + 1e-6)
    }

    /// Whether the run layered along planes tilted toward z that the shear
    /// made, where its y layers did not: the strongest planes' order above
    /// the layering threshold (as the y verdict's), set in after the first
    /// snapshot (a small packing's strongest of many wave vectors can pass
    /// the threshold from the start). False where the summary records no
    /// planes' onset (before version 5).
    pub fn tilted_layers(&self) -> bool {
        self.layered == Some(false)
            && self
                .plane_order
                .is_some_and(|o| o > cg_structure::report::LAYER_THRESHOLD)
            && self.plane_onset.is_some_and(|o| o > 0.0)
    }
}

/// The energy balance of a steady window.
#[derive(Debug, Clone, Copy)]
struct Balance {
    residual: f64,
    drag_share: f64,
}

/// The energy balance of the series from strain `from` to its end, if the
/// series carries the energy account.
fn energy_account(series: &Table, from: f64) -> Option<Balance> {
    let c: Vec<Vec<f64>> = [
        "strain",
        "kinetic_energy",
        "elastic_energy",
        "shear_work",
        "contact_dissipation",
        "drag_dissipation",
    ]
    .iter()
    .map(|n| series.f64s(n))
    .collect::<Result<_, _>>()
    .ok()?;
    let a = c[0].partition_point(|&x| x < from);
    let b = c[0].len().checked_sub(1)?;
    let d = |k: usize| c[k][b] - c[k][a];
    // series written before the pressure control have no box work
    let control_work = series.f64s("control_work").map_or(0.0, |x| x[b] - x[a]);
    let (de, w, dc, dd) = (d(1) + d(2), d(3) + control_work, d(4), d(5));
    (b > a && w != 0.0).then(|| Balance {
        residual: cg_model::observe::balance_residual(de, w, dc, dd),
        drag_share: dd / (dc + dd),
    })
}

/// The run at `path`, its series table and the series' columns.
fn open_series(path: &Path) -> Result<(RunPaths, Table, Vec<Vec<f64>>), AnalysisError> {
    let paths = RunPaths::open(path)?;
    if !paths.series.exists() {
        return Err(AnalysisError::Request(format!(
            "{}: the run has no series table ({}); was it started?",
            paths.dir.display(),
            paths.series.display()
        )));
    }
    let (series, cols) = read_series(&paths)?;
    Ok((paths, series, cols))
}

/// Where the steady window of the run at `path` starts, strain: the rule
/// of [`analyse`] (MSER on p and on T_g over the series, and on phi under
/// the pressure control), so that every command that reports a run's
/// steady state reports one window.
pub fn steady_from(path: &Path) -> Result<f64, AnalysisError> {
    let (paths, series, cols) = open_series(path)?;
    // tables another tool rewrote may have lost the parameters: their
    // window is then judged as at fixed volume and rate
    let params = cg_format::read::run_params(&paths.dir).unwrap_or_default();
    let watched = watched(&series, &cols, &params)?;
    Ok(cols[0][window_start(&cols[0], &watched, None)?])
}

/// The series a steady state must have settled: p and T_g, and phi where
/// the box height follows the pressure control.
fn watched(
    series: &Table,
    cols: &[Vec<f64>],
    params: &cg_model::Params,
) -> Result<Vec<(&'static str, Vec<f64>)>, AnalysisError> {
    let mut w = vec![("p", cols[1].clone()), ("T_g", cols[3].clone())];
    if params.shear.control == Control::Pressure {
        w.push(("phi", series.f64s("phi")?));
    }
    if params.shear.shear_stress > 0.0 {
        w.push(("the shear rate", series.f64s("shear_rate")?));
    }
    Ok(w)
}

/// Refuse a window start that is not a strain: not finite, or negative.
fn check_from(from_strain: Option<f64>) -> Result<(), AnalysisError> {
    match from_strain {
        Some(s) if !(s.is_finite() && s >= 0.0) => Err(AnalysisError::Request(format!(
            "--from-strain {s}: give a finite strain >= 0 (where the steady window starts)"
        ))),
        _ => Ok(()),
    }
}

/// The structure verdict of the run at `path` (`cg layers`) over the
/// window from `from_strain`, by default the steady window `cg analyse`
/// reports. A series too short for that rule (an import of a few frames)
/// leaves the structure's own window, the second half of the snapshots:
/// the second value then says so.
pub fn layers(
    path: &Path,
    from_strain: Option<f64>,
) -> Result<(cg_structure::StructureReport, Option<String>), AnalysisError> {
    check_from(from_strain)?;
    let (from, note) = match from_strain {
        Some(s) => (Some(s), None),
        None => match steady_from(path) {
            Ok(s) => (Some(s), None),
            Err(AnalysisError::Request(why)) => (
                None,
                Some(format!(
                    "{why}: the window is the second half of the snapshots"
                )),
            ),
            Err(e) => return Err(e),
        },
    };
    let report = cg_structure::analyse(
        path,
        &cg_structure::Options {
            from_strain: from,
            r_cut: None,
        },
    )?;
    Ok((report, note))
}

/// Analyse the run at `path` (its folder or one of its tables).
pub fn analyse(
    path: &Path,
    from_strain: Option<f64>,
    with_structure: bool,
) -> Result<Summary, AnalysisError> {
    check_from(from_strain)?;
    let (paths, series, cols) = open_series(path)?;
    let params = cg_format::read::run_params(&paths.dir)?;
    let (strain, p, tau, temp, coord) = (&cols[0], &cols[1], &cols[2], &cols[3], &cols[4]);
    let strain_total = *strain.last().expect("rows");
    let time_end = *series.f64s("time")?.last().expect("rows");
    let phase = cg_format::read::phase(&paths.dir, &params, (strain_total, time_end));
    let watched = watched(&series, &cols, &params)?;
    let cut = window_start(strain, &watched, from_strain)?;
    let (p_w, tau_w, t_w) = (&p[cut..], &tau[cut..], &temp[cut..]);
    let notes = unsteadiness(strain, cut, &watched, phase);
    let account = energy_account(&series, strain[cut]);
    let pe = stats::estimate(p_w);
    let te = stats::estimate(tau_w);
    let tge = stats::estimate(t_w);
    let mu = stats::ratio(tau_w, p_w);
    // under the shear-stress control the rate is the response, measured
    let measured_rate = (params.shear.shear_stress > 0.0)
        .then(|| series.f64s("shear_rate"))
        .transpose()?;
    let (rate, eta) = match &measured_rate {
        Some(r) => (
            stats::estimate(&r[cut..]).mean,
            stats::ratio(tau_w, &r[cut..]),
        ),
        None => {
            let rate = params.shear.rate;
            let e = stats::estimate(tau_w);
            (
                rate,
                stats::Estimate {
                    mean: e.mean / rate,
                    err: e.err / rate,
                    ..e
                },
            )
        }
    };
    let d = params.system.mean_diameter;
    let rho = params.system.density;
    let k = params.contact.stiffness;
    let inertial = rate * d / (pe.mean / rho).sqrt();
    let (slowest_name, slowest) = [("p", &pe), ("tau", &te), ("T_g", &tge)]
        .into_iter()
        .min_by_key(|(_, e)| e.blocks)
        .expect("three estimates");
    let mut s = Summary {
        name: paths
            .dir
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
        phi: params.system.phi,
        phi_err: None,
        control: params.shear.control,
        pressure_target: (params.shear.control == Control::Pressure)
            .then_some(params.shear.pressure),
        shear_rate: rate,
        shear_rate_err: None,
        shear_stress_target: (params.shear.shear_stress > 0.0).then_some(params.shear.shear_stress),
        n: params.system.n as i64,
        seed: params.system.seed as i64,
        drive: params.shear.drive,
        affine_dashpot: params.shear.affine_dashpot,
        background_drag: params.shear.background_drag,
        drag_law: params.shear.drag_law,
        model: params.model_label(),
        status: phase,
        strain_total,
        strain_discarded: strain[cut],
        steady: notes.is_empty(),
        steady_note: notes.join("; "),
        p: pe.mean,
        p_err: pe.err,
        tau: te.mean,
        tau_err: te.err,
        eta: eta.mean,
        eta_err: eta.err,
        mu: mu.mean,
        mu_err: mu.err,
        I: inertial,
        I_err: 0.5 * inertial * pe.err / pe.mean,
        p_star: pe.mean * d / k,
        temperature: tge.mean,
        T_star: tge.mean * rho * d / k,
        T_star_err: tge.err * rho * d / k,
        coordination: stats::mean(&coord[cut..]),
        n1: None,
        n1_err: None,
        n2: None,
        n2_err: None,
        s1: None,
        s2: None,
        s3: None,
        stress_angle: None,
        fabric_anisotropy: None,
        fabric_anisotropy_err: None,
        fabric_angle: None,
        stress_fabric_alignment: None,
        energy_residual: account.map(|a| a.residual),
        drag_share: account.map(|a| a.drag_share),
        block: slowest.block as i64,
        blocks: slowest.blocks as i64,
        blocks_of: slowest_name.to_string(),
        errors_reliable: slowest.reliable(),
        layered: None,
        layer_count: None,
        layer_order: None,
        onset_strain: None,
        shear_band: None,
        localisation: None,
        band_noise_floor: None,
        interlayer_slip: None,
        in_layer_rate: None,
        crossings_small: None,
        crossings_large: None,
        layer_segregation: None,
        steps_per_contact: Some(params.numerics.steps_per_contact),
        polydispersity: Some(params.system.polydispersity),
        box_shape: params
            .system
            .box_shape
            .map(|a| (a / params.system.box_shape[0]).to_string())
            .join(":"),
        plane_order: None,
        plane_tilt: None,
        plane_onset: None,
        dir: paths.dir.display().to_string(),
    };
    if params.shear.control == Control::Pressure {
        let phi = stats::estimate(&series.f64s("phi")?[cut..]);
        (s.phi, s.phi_err) = (phi.mean, Some(phi.err));
    }
    if let Some(r) = &measured_rate {
        s.shear_rate_err = Some(stats::estimate(&r[cut..]).err);
        s.I_err = inertial * (s.shear_rate_err.unwrap_or(0.0) / rate).hypot(0.5 * pe.err / pe.mean);
    }
    let stress = add_stress(&mut s, &series, cut)?;
    if paths.contacts.exists() {
        add_fabric(&mut s, &paths.contacts, &series, cut, stress)?;
    }
    if with_structure && paths.particles.exists() {
        add_structure(&mut s, &paths.particles)?;
    }
    Ok(s)
}

/// The normal-stress differences with their errors, and the principal
/// stresses and angle of the mean stress, over the series rows from
/// `cut`. Returns the mean stress tensor.
fn add_stress(s: &mut Summary, series: &Table, cut: usize) -> Result<Sym3, AnalysisError> {
    let c: Vec<Vec<f64>> = ["sxx", "syy", "szz", "sxy", "sxz", "syz"]
        .iter()
        .map(|n| series.f64s(n).map(|v| v[cut..].to_vec()))
        .collect::<Result<_, _>>()?;
    let diff = |a: &[f64], b: &[f64]| {
        stats::estimate(&a.iter().zip(b).map(|(x, y)| x - y).collect::<Vec<_>>())
    };
    let (n1, n2) = (diff(&c[0], &c[1]), diff(&c[1], &c[2]));
    (s.n1, s.n1_err, s.n2, s.n2_err) = (Some(n1.mean), Some(n1.err), Some(n2.mean), Some(n2.err));
    let mean = Sym3(std::array::from_fn(|k| stats::mean(&c[k])));
    if let Some(p) = mean.principal() {
        (s.s1, s.s2, s.s3) = (Some(p.values[0]), Some(p.values[1]), Some(p.values[2]));
        s.stress_angle = Some(p.flow_angle());
    }
    Ok(mean)
}

/// The contact fabric over the window's contact snapshots, and its
/// alignment with the mean stress `stress`.
fn add_fabric(
    s: &mut Summary,
    contacts: &Path,
    series: &Table,
    cut: usize,
    stress: Sym3,
) -> Result<(), AnalysisError> {
    let from_step = series.i64s("step")?[cut];
    if let Some(w) = cg_structure::fabric::window(contacts, from_step)? {
        s.fabric_anisotropy = Some(w.mean.anisotropy);
        s.fabric_anisotropy_err = Some(w.anisotropy_err);
        s.fabric_angle = Some(w.mean.angle);
        s.stress_fabric_alignment = Some(stress.alignment(&w.mean.tensor));
    }
    Ok(())
}

/// The run's series table, and its columns strain, p, tau, temperature
/// and coordination; refused when it has fewer than 8 rows.
fn read_series(paths: &RunPaths) -> Result<(Table, Vec<Vec<f64>>), AnalysisError> {
    let series = cg_format::read::read_table(&paths.series)?;
    let cols: Vec<Vec<f64>> = ["strain", "p", "tau", "temperature", "coordination"]
        .iter()
        .map(|n| series.f64s(n))
        .collect::<Result<_, _>>()?;
    let n = cols[0].len();
    if n < 8 {
        return Err(AnalysisError::Request(format!(
            "{}: only {n} series rows; run longer (an import has a row per frame: dump more frames) before analysing",
            paths.dir.display()
        )));
    }
    Ok((series, cols))
}

/// The first series row of the steady window: the one at `from_strain`
/// if given (at least 8 rows must follow), else where MSER finds the
/// transient of every watched series over (the latest).
fn window_start(
    strain: &[f64],
    watched: &[(&str, Vec<f64>)],
    from_strain: Option<f64>,
) -> Result<usize, AnalysisError> {
    let Some(s) = from_strain else {
        return Ok(watched
            .iter()
            .map(|(_, x)| stats::mser(x))
            .max()
            .unwrap_or(0));
    };
    let k = strain.partition_point(|&x| x < s);
    if k + 8 > strain.len() {
        return Err(AnalysisError::Request(format!(
            "--from-strain {s} leaves fewer than 8 series rows: the run reaches strain {:.3}",
            strain.last().copied().unwrap_or(0.0)
        )));
    }
    Ok(k)
}

/// Why the window from row `cut` is not a steady state, if it is not:
/// under a strain unit long, a watched series (p, T_g, phi under the
/// pressure control) drifting between its halves by more than three
/// standard errors, or the run not finished. Empty when steady.
fn unsteadiness(
    strain: &[f64],
    cut: usize,
    watched: &[(&str, Vec<f64>)],
    phase: Phase,
) -> Vec<String> {
    let strain_total = *strain.last().expect("rows");
    let mut notes = Vec::new();
    if strain_total - strain[cut] < 1.0 {
        notes.push(format!(
            "only {:.2} strain units after the transient",
            strain_total - strain[cut]
        ));
    }
    for (name, x) in watched {
        let x = &x[cut..];
        let h = x.len() / 2;
        let (a, b) = (stats::estimate(&x[..h]), stats::estimate(&x[h..]));
        let spread = (a.err.powi(2) + b.err.powi(2)).sqrt();
        if !(spread.is_finite() && (a.mean - b.mean).abs() <= 3.0 * spread) {
            notes.push(format!(
                "{name} drifts: {:.4e} in the first half of the window, {:.4e} in the second",
                a.mean, b.mean
            ));
        }
    }
    if phase != Phase::Finished {
        notes.push(format!(
            "run not finished ({})",
            format!("{phase:?}").to_lowercase()
        ));
    }
    notes
}

/// The structure verdicts of the snapshots in `s`'s steady window. A
/// window without snapshots simply has no verdict; a damaged or unreadable
/// particle table is an error, never a silent "no verdict".
fn add_structure(s: &mut Summary, particles: &Path) -> Result<(), AnalysisError> {
    match cg_structure::analyse(
        particles,
        &cg_structure::Options {
            from_strain: Some(s.strain_discarded),
            r_cut: None,
        },
    ) {
        Ok(r) => {
            s.layered = Some(r.layered);
            s.layer_count = Some(r.layer_count as i64);
            s.layer_order = Some(r.layer_order);
            s.onset_strain = r.onset_strain;
            s.shear_band = Some(r.shear_band);
            s.localisation = Some(r.localisation);
            s.band_noise_floor = r.band_noise_floor;
            if let Some(m) = &r.per_layer {
                s.interlayer_slip = m.slip.iter().copied().reduce(f64::max);
                s.in_layer_rate = Some(m.in_layer_rate);
                s.crossings_small = m.crossings_small;
                s.crossings_large = m.crossings_large;
                s.layer_segregation = m.segregation;
            }
            if let Some(p) = &r.planes {
                s.plane_order = Some(p.order);
                s.plane_tilt = Some(p.tilt_degrees);
                s.plane_onset = p.onset_strain;
            }
            Ok(())
        }
        Err(cg_structure::StructureError::Invalid(_)) => Ok(()),
        Err(e) => Err(e.into()),
    }
}
