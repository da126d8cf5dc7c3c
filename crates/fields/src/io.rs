//! Reading a run for coarse-graining, choosing the strain window, and
//! writing fields to Parquet.

use std::path::Path;
use std::sync::Arc;

use arrow_array::{ArrayRef, Float64Array, Int64Array, RecordBatch};
use arrow_schema::{DataType, Field, Schema};
use cg_format::open::RunPaths;
use cg_format::read::{ContactSnapshot, Snapshot, read_contacts, read_snapshots};
use cg_model::Params;
use serde::{Deserialize, Serialize};

use crate::error::FieldsError;
use crate::fabric::Fabric;
use crate::profile::{Profile, ProfileSpec};
use crate::tensor::Sym3;

/// Material constants needed to turn radii into masses and stresses into
/// dimensionless numbers; from the run's metadata, or given for runs made
/// elsewhere.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Material {
    /// Particle density, mass/length^3.
    pub density: f64,
    /// Mean diameter `d_p`, length units.
    pub diameter: f64,
    /// Normal stiffness `k_n`, mass/time^2.
    pub stiffness: f64,
}

impl Material {
    /// The material of a run's parameters.
    pub fn of(p: &Params) -> Self {
        Self {
            density: p.system.density,
            diameter: p.system.mean_diameter,
            stiffness: p.contact.stiffness,
        }
    }
}

impl Material {
    /// The material of a run whose parameters are `params` (none for a
    /// run made elsewhere), its density replaced by `density` where given;
    /// without parameters the density must be given (the diameter and
    /// stiffness are then assumed to be the paper's).
    pub fn for_run(params: Option<&Params>, density: Option<f64>) -> Result<Self, FieldsError> {
        match (params, density) {
            (p, Some(density)) => Ok(Self {
                density,
                ..p.map(Self::of).unwrap_or(Self {
                    density,
                    diameter: 2.0,
                    stiffness: 1e5,
                })
            }),
            (Some(p), None) => Ok(Self::of(p)),
            (None, None) => Err(FieldsError::Invalid(
                "the run carries no configuration: give the particle density (--density), and the \
                 material's scales are assumed to be the paper's"
                    .into(),
            )),
        }
    }
}

/// What `cg profile` asks of a run: the kernel and its bins, the window,
/// and the material where the run does not say.
#[derive(Debug, Clone, PartialEq)]
pub struct ProfileRequest {
    /// Kernel family.
    pub kernel: crate::KernelKind,
    /// Kernel width, length units (default: half the mean diameter).
    pub width: Option<f64>,
    /// Bins along y.
    pub points: usize,
    /// Velocity fluctuations about the imposed profile instead of the
    /// local mean.
    pub imposed: bool,
    /// First strain of the window (default: the first snapshot).
    pub from_strain: Option<f64>,
    /// Last strain of the window (default: the last snapshot).
    pub to_strain: Option<f64>,
    /// Particle density, mass/length^3 (default: the run's).
    pub density: Option<f64>,
    /// Keep each snapshot's profile after the window's mean.
    pub per_snapshot: bool,
    /// Also average in consecutive windows of this much strain (the
    /// fields in time: a kymograph's columns), after the window's mean.
    /// Not with `per_snapshot`.
    pub every: Option<f64>,
}

/// Profiles of a run: the window's mean first, then (when asked) each
/// snapshot's; with what made them.
#[derive(Debug, Clone)]
pub struct RunProfiles {
    /// The window's mean, then each snapshot's.
    pub windows: Vec<Profile>,
    /// The kernel and bins used.
    pub spec: ProfileSpec,
    /// The material used.
    pub material: Material,
    /// The run's configuration, where it has one.
    pub params: Option<Params>,
}

/// The means of `per` (in strain order) over consecutive windows of
/// `every` strain units, the first starting at the first snapshot: a
/// snapshot at strain `s` falls in window `floor((s - s_0) / every)`, and
/// windows without a snapshot are left out.
fn in_windows(per: &[Profile], every: f64) -> Result<Vec<Profile>, FieldsError> {
    let Some(first) = per.first().map(|p| p.strain_from) else {
        return Ok(Vec::new());
    };
    let mut out = Vec::new();
    let mut start = 0;
    while start < per.len() {
        let k = ((per[start].strain_from - first) / every + 1e-9).floor();
        let end = start
            + per[start..]
                .iter()
                .take_while(|p| ((p.strain_from - first) / every + 1e-9).floor() == k)
                .count();
        out.push(crate::profile::average(&per[start..end])?);
        start = end;
    }
    Ok(out)
}

/// Coarse-grain the run at `path` as `r` asks (what `cg profile` writes).
pub fn profile_run(path: &Path, r: &ProfileRequest) -> Result<RunProfiles, FieldsError> {
    if let Some(d) = r.density.filter(|d| !(d.is_finite() && *d > 0.0)) {
        return Err(FieldsError::Invalid(format!(
            "--density {d}: give the particles' mass density, positive"
        )));
    }
    for (flag, s) in [
        ("--from-strain", r.from_strain),
        ("--to-strain", r.to_strain),
    ] {
        if let Some(s) = s.filter(|s| !(s.is_finite() && *s >= 0.0)) {
            return Err(FieldsError::Invalid(format!(
                "{flag} {s}: give a finite strain >= 0"
            )));
        }
    }
    let data = load_run(path)?;
    let material = Material::for_run(data.params.as_ref(), r.density)
        .map_err(|e| FieldsError::Invalid(format!("{}: {e}", path.display())))?;
    let spec = ProfileSpec {
        kernel: crate::Kernel::new(r.kernel, r.width.unwrap_or(0.5 * material.diameter)),
        points: r.points,
        fluctuation: if r.imposed {
            crate::Fluctuation::Imposed
        } else {
            crate::Fluctuation::Local
        },
    };
    if let Some(s) = r.every {
        if !(s.is_finite() && s > 0.0) {
            return Err(FieldsError::Invalid(format!(
                "--every {s}: give the strain of each window, positive"
            )));
        }
        if r.per_snapshot {
            return Err(FieldsError::Invalid(
                "--every and --per-snapshot: give one (--per-snapshot is a window per snapshot)"
                    .into(),
            ));
        }
    }
    // each profile holds a few dozen columns of `points` rows, one per
    // snapshot of the window (all of them kept with per_snapshot or every)
    let kept = if r.per_snapshot || r.every.is_some() {
        data.snapshots.len() + 1
    } else {
        2
    };
    cg_model::limits::check_memory(
        r.points as f64 * 40.0 * 8.0 * kept as f64,
        "--points",
        r.points,
    )
    .map_err(|e| FieldsError::Format(e.into()))?;
    let chosen: Vec<Snapshot> = window(&data.snapshots, r.from_strain, r.to_strain)?
        .into_iter()
        .cloned()
        .collect();
    let per = crate::profile::profiles(&spec, &chosen, &data.contacts, material.density)?;
    let mut windows = vec![crate::profile::average(&per)?];
    if let Some(s) = r.every {
        windows.extend(in_windows(&per, s)?);
    } else if r.per_snapshot {
        windows.extend(per);
    }
    Ok(RunProfiles {
        windows,
        spec,
        material,
        params: data.params,
    })
}

/// A run's snapshots, with their contacts and parameters.
#[derive(Debug, Clone)]
pub struct RunData {
    /// Particle snapshots in order.
    pub snapshots: Vec<Snapshot>,
    /// Contact snapshots (empty when the run wrote none).
    pub contacts: Vec<ContactSnapshot>,
    /// The run's parameters, if its files carry them.
    pub params: Option<Params>,
}

/// Read a run from its folder or from `DIR/run.parquet`.
pub fn load_run(path: &Path) -> Result<RunData, FieldsError> {
    let paths = RunPaths::open(path)?;
    let (snapshots, table) = read_snapshots(&paths.particles)?;
    let contacts = if paths.contacts.exists() {
        read_contacts(&paths.contacts)?
    } else {
        Vec::new()
    };
    Ok(RunData {
        snapshots,
        contacts,
        params: table.params(),
    })
}

/// The snapshots with strain in `[from, to]` (either bound optional).
pub fn window(
    snaps: &[Snapshot],
    from: Option<f64>,
    to: Option<f64>,
) -> Result<Vec<&Snapshot>, FieldsError> {
    let lo = from.unwrap_or(f64::NEG_INFINITY);
    let hi = to.unwrap_or(f64::INFINITY);
    let chosen: Vec<&Snapshot> = snaps
        .iter()
        .filter(|s| s.strain >= lo - 1e-9 && s.strain <= hi + 1e-9)
        .collect();
    if chosen.is_empty() {
        let last = snaps.last().map_or(0.0, |s| s.strain);
        return Err(FieldsError::Invalid(format!(
            "no snapshot has strain in [{lo}, {hi}]: the run's snapshots span strain {:.4} to {last:.4}",
            snaps.first().map_or(0.0, |s| s.strain)
        )));
    }
    Ok(chosen)
}

/// Columns of a profile file, in order.
pub const PROFILE_COLUMNS: &[&str] = &[
    "window",
    "strain_from",
    "strain_to",
    "snapshots",
    "y",
    "density",
    "volume_fraction",
    "jx",
    "jy",
    "jz",
    "vx",
    "vy",
    "vz",
    "sxx",
    "syy",
    "szz",
    "sxy",
    "sxz",
    "syz",
    "sxx_kin",
    "syy_kin",
    "szz_kin",
    "sxy_kin",
    "sxz_kin",
    "syz_kin",
    "sxx_con",
    "syy_con",
    "szz_con",
    "sxy_con",
    "sxz_con",
    "syz_con",
    "p",
    "tau",
    "temperature",
    "shear_rate",
    "inertial_number",
    "friction",
    "p_star",
    "t_star",
    "contact_density",
    "fabric_xx",
    "fabric_yy",
    "fabric_zz",
    "fabric_xy",
    "fabric_xz",
    "fabric_yz",
    "fabric_anisotropy",
    "fabric_angle",
    "n1",
    "n2",
    "stress_angle",
];

/// The profile table: one row per bin per window.
pub fn profile_batch(windows: &[Profile], m: &Material) -> RecordBatch {
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); PROFILE_COLUMNS.len()];
    let mut window_col: Vec<i64> = Vec::new();
    let mut snaps_col: Vec<i64> = Vec::new();
    for (w, p) in windows.iter().enumerate() {
        for k in 0..p.y.len() {
            let s = p.stress(k);
            let (pr, tau, t) = (p.pressure(k), p.shear_stress(k), p.temperature(k));
            let rate = p.shear_rate[k];
            let mut row = vec![
                0.0,
                p.strain_from,
                p.strain_to,
                0.0,
                p.y[k],
                p.density[k],
                p.volume_fraction[k],
                p.momentum[k].x,
                p.momentum[k].y,
                p.momentum[k].z,
                p.velocity[k].x,
                p.velocity[k].y,
                p.velocity[k].z,
            ];
            row.extend_from_slice(&s);
            row.extend_from_slice(&p.kinetic[k]);
            row.extend_from_slice(&p.contact[k]);
            row.extend_from_slice(&[
                pr,
                tau,
                t,
                rate,
                if pr > 0.0 {
                    rate.abs() * m.diameter / (pr / m.density).sqrt()
                } else {
                    f64::NAN
                },
                if pr > 0.0 { tau / pr } else { f64::NAN },
                pr * m.diameter / m.stiffness,
                t * m.density * m.diameter / m.stiffness,
                p.contact_density[k],
            ]);
            // a bin's share of contacts is no whole count: left 0
            let fabric = p.fabric(k).and_then(|f| Fabric::of_tensor(f, 0));
            row.extend_from_slice(&fabric.map_or([f64::NAN; 6], |f| f.tensor.0));
            row.extend_from_slice(&fabric.map_or([f64::NAN; 2], |f| [f.anisotropy, f.angle]));
            row.extend_from_slice(&[
                s[0] - s[1],
                s[1] - s[2],
                Sym3(s).principal().map_or(f64::NAN, |q| q.flow_angle()),
            ]);
            for (c, v) in cols.iter_mut().zip(row) {
                c.push(v);
            }
            window_col.push(w as i64);
            snaps_col.push(p.snapshots as i64);
        }
    }
    let mut arrays: Vec<ArrayRef> = Vec::new();
    let mut fields = Vec::new();
    for (k, name) in PROFILE_COLUMNS.iter().enumerate() {
        let (field, array): (Field, ArrayRef) = match *name {
            "window" => (
                Field::new(*name, DataType::Int64, false),
                Arc::new(Int64Array::from(window_col.clone())),
            ),
            "snapshots" => (
                Field::new(*name, DataType::Int64, false),
                Arc::new(Int64Array::from(snaps_col.clone())),
            ),
            _ => (
                Field::new(*name, DataType::Float64, false),
                Arc::new(Float64Array::from(std::mem::take(&mut cols[k]))),
            ),
        };
        fields.push(field);
        arrays.push(array);
    }
    RecordBatch::try_new(Arc::new(Schema::new(fields)), arrays).expect("columns match")
}

/// Write profiles to `path` (one Parquet file), with the kernel, width,
/// windows and the run's configuration in the metadata.
pub fn write_profiles(
    path: &Path,
    windows: &[Profile],
    spec: &ProfileSpec,
    m: &Material,
    run_config: Option<&Params>,
) -> Result<(), FieldsError> {
    let mut meta = vec![
        ("cg.kind".to_string(), "profile".to_string()),
        (
            "cg.kernel".to_string(),
            serde_json::to_string(&spec.kernel).expect("serialises"),
        ),
        (
            "cg.profile".to_string(),
            serde_json::to_string(spec).expect("serialises"),
        ),
        (
            "cg.material".to_string(),
            serde_json::to_string(m).expect("serialises"),
        ),
        (
            "cg.windows".to_string(),
            serde_json::to_string(
                &windows
                    .iter()
                    .map(|w| (w.strain_from, w.strain_to, w.snapshots))
                    .collect::<Vec<_>>(),
            )
            .expect("serialises"),
        ),
    ];
    if let Some(p) = run_config {
        meta.push(("cg.config".to_string(), p.to_json()));
    }
    cg_format::output::write_file(
        path,
        &profile_batch(windows, m),
        &cg_format::output::key_values(meta),
    )?;
    Ok(())
}
