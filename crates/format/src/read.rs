//! Readers for the files of a run, for the analysis crates: particle and
//! contact snapshots and the time series, with the schema checked and every
//! problem reported against the file it was found in.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use arrow_array::{Array, Float64Array, Int64Array, RecordBatch, UInt32Array};
use glam::DVec3;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

use crate::atomic::text_of;
use crate::error::FormatError;
use crate::files;
use crate::output::parts;
use crate::status::Phase;
use cg_model::ModelError;
use cg_model::boundary::LeesEdwardsBox;
use cg_model::params::Params;

/// The text a column holds, whichever of Arrow's three string layouts
/// the writer chose (pyarrow, polars and DuckDB differ); a missing value
/// reads as empty text.
pub fn texts(col: &dyn Array) -> Result<Vec<String>, String> {
    let any = col.as_any();
    let v: Vec<Option<&str>> = if let Some(a) = any.downcast_ref::<arrow_array::StringArray>() {
        a.iter().collect()
    } else if let Some(a) = any.downcast_ref::<arrow_array::LargeStringArray>() {
        a.iter().collect()
    } else if let Some(a) = any.downcast_ref::<arrow_array::StringViewArray>() {
        a.iter().collect()
    } else {
        return Err(format!("has type {}, expected text", col.data_type()));
    };
    Ok(v.into_iter().map(|s| s.unwrap_or("").to_string()).collect())
}

/// A table read whole: its record batches and the key-value metadata of its
/// first part.
#[derive(Debug, Clone)]
pub struct Table {
    /// Where it was read from.
    pub path: PathBuf,
    /// Batches in part order.
    pub batches: Vec<RecordBatch>,
    /// Key-value metadata (`cg.config`, `cg.units`, ...).
    pub metadata: HashMap<String, String>,
}

/// Read every part of a table (a folder of parts or a single file).
pub fn read_table(path: &Path) -> Result<Table, FormatError> {
    let mut batches = Vec::new();
    let mut metadata = HashMap::new();
    for (k, part) in parts(path)?.iter().enumerate() {
        let file = crate::atomic::open_input(part)?;
        let builder = ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| {
            FormatError::format(
                part,
                format!(
                    "not a readable Parquet file ({e}); is it truncated or from another program?"
                ),
            )
        })?;
        if k == 0
            && let Some(kv) = builder.metadata().file_metadata().key_value_metadata()
        {
            for item in kv {
                if let Some(v) = &item.value {
                    metadata.insert(item.key.clone(), v.clone());
                }
            }
        }
        let reader = builder
            .with_batch_size(1 << 16)
            .build()
            .map_err(|e| FormatError::parquet(part, e))?;
        for batch in reader {
            batches
                .push(batch.map_err(|e| FormatError::format(part, format!("corrupt data: {e}")))?);
        }
    }
    in_step_order(Table {
        path: path.to_path_buf(),
        batches,
        metadata,
    })
}

/// The table with its rows in step order, each step's rows as they came: a
/// run writes them so, but another tool's rewrite (a parallel DuckDB copy,
/// a sort by id) may not, and the readers take a step's rows as one
/// snapshot.
fn in_step_order(t: Table) -> Result<Table, FormatError> {
    let Ok(step) = t.i64s("step") else {
        return Ok(t);
    };
    if step.is_sorted() {
        return Ok(t);
    }
    let mut order: Vec<u32> = (0..step.len() as u32).collect();
    order.sort_by_key(|&k| step[k as usize]);
    let mixed = |e: arrow_schema::ArrowError| {
        FormatError::format(&t.path, format!("its parts do not share one schema: {e}"))
    };
    let whole =
        arrow_select::concat::concat_batches(&t.batches[0].schema(), &t.batches).map_err(mixed)?;
    let sorted =
        arrow_select::take::take_record_batch(&whole, &arrow_array::UInt32Array::from(order))
            .map_err(mixed)?;
    Ok(Table {
        batches: vec![sorted],
        ..t
    })
}

impl Table {
    /// Total rows.
    pub fn rows(&self) -> usize {
        self.batches.iter().map(|b| b.num_rows()).sum()
    }

    /// The run's parameters, if the file carries them.
    pub fn params(&self) -> Option<Params> {
        self.metadata
            .get("cg.config")
            .and_then(|s| Params::from_json(s).ok())
    }

    fn column<'a, T: Array + 'static>(
        &'a self,
        batch: &'a RecordBatch,
        name: &str,
        kind: &str,
    ) -> Result<&'a T, FormatError> {
        let col = batch.column_by_name(name).ok_or_else(|| {
            FormatError::format(
                &self.path,
                format!("missing column '{name}' (is this a cg run table of the right kind?)"),
            )
        })?;
        col.as_any().downcast_ref::<T>().ok_or_else(|| {
            FormatError::format(
                &self.path,
                format!(
                    "column '{name}' has type {}, expected {kind}",
                    col.data_type()
                ),
            )
        })
    }

    /// A float column, all batches concatenated. Nulls and NaN are errors.
    pub fn f64s(&self, name: &str) -> Result<Vec<f64>, FormatError> {
        let mut out = Vec::with_capacity(self.rows());
        for b in &self.batches {
            let c: &Float64Array = self.column(b, name, "Float64")?;
            if c.null_count() > 0 {
                return Err(FormatError::format(
                    &self.path,
                    format!("column '{name}' has missing values"),
                ));
            }
            out.extend_from_slice(c.values());
        }
        if let Some(k) = out.iter().position(|v| !v.is_finite()) {
            return Err(FormatError::format(
                &self.path,
                format!("column '{name}' holds a non-finite value at row {k}"),
            ));
        }
        Ok(out)
    }

    /// Any numeric column (Float64 or Int64) as floats, all batches
    /// concatenated, missing values and NaN kept as NaN: for tables where
    /// they mean "nothing measured here" (a profile bin without particles).
    pub fn numbers(&self, name: &str) -> Result<Vec<f64>, FormatError> {
        let mut out = Vec::with_capacity(self.rows());
        for b in &self.batches {
            let col = b.column_by_name(name).ok_or_else(|| {
                FormatError::format(&self.path, format!("missing column '{name}'"))
            })?;
            let any = col.as_any();
            if let Some(c) = any.downcast_ref::<Float64Array>() {
                out.extend(c.iter().map(|v| v.unwrap_or(f64::NAN)));
            } else if let Some(c) = any.downcast_ref::<Int64Array>() {
                out.extend(c.iter().map(|v| v.map_or(f64::NAN, |v| v as f64)));
            } else {
                return Err(FormatError::format(
                    &self.path,
                    format!(
                        "column '{name}' has type {}, expected a number",
                        col.data_type()
                    ),
                ));
            }
        }
        Ok(out)
    }

    /// An i64 column, all batches concatenated.
    pub fn i64s(&self, name: &str) -> Result<Vec<i64>, FormatError> {
        let mut out = Vec::with_capacity(self.rows());
        for b in &self.batches {
            let c: &Int64Array = self.column(b, name, "Int64")?;
            out.extend_from_slice(c.values());
        }
        Ok(out)
    }

    /// A u32 column, all batches concatenated.
    pub fn u32s(&self, name: &str) -> Result<Vec<u32>, FormatError> {
        let mut out = Vec::with_capacity(self.rows());
        for b in &self.batches {
            let c: &UInt32Array = self.column(b, name, "UInt32")?;
            out.extend_from_slice(c.values());
        }
        Ok(out)
    }
}

/// The parameters embedded in the last part of a table (`cg.config`): the
/// newest, since an extended run's later parts carry its larger strain.
pub fn embedded_params(table: &Path) -> Result<Option<Params>, FormatError> {
    let all = parts(table)?;
    part_params(all.last().expect("parts() returns at least one"))
}

/// The parameters embedded in one part file (`cg.config`), if it has them.
pub fn part_params(part: &Path) -> Result<Option<Params>, FormatError> {
    let file = crate::atomic::open_input(part)?;
    let builder = ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| {
        FormatError::format(
            part,
            format!("not a readable Parquet file ({e}); is it truncated or from another program?"),
        )
    })?;
    let kv = builder.metadata().file_metadata().key_value_metadata();
    let config = kv.and_then(|kv| {
        kv.iter()
            .find(|item| item.key == "cg.config")
            .and_then(|item| item.value.clone())
    });
    config
        .map(|json| {
            Params::from_json(&json).map_err(|e| {
                FormatError::format(part, format!("its cg.config metadata does not parse: {e}"))
            })
        })
        .transpose()
}

/// The total strain a `run.toml` asks for beyond its checkpoint's, where
/// that is its only difference: an extension (`cg run --resume DIR --strain
/// S`) stopped before its first checkpoint, which a resume completes.
pub fn pending_extension(dir: &Path, params: &Params) -> Option<f64> {
    let text = text_of(&dir.join(files::CONFIG)).ok()?;
    let written = Params::from_toml(&text).ok()?;
    let diff = differences(&written, params);
    (diff.len() == 1 && diff[0].0 == "shear.strain" && written.shear.strain > params.shear.strain)
        .then_some(written.shear.strain)
}

/// [`differences`] said in words: `key = a here, b in ELSEWHERE; ...`.
pub fn listed(diff: &[(String, String, String)], elsewhere: &str) -> String {
    let list: Vec<String> = diff
        .iter()
        .map(|(k, a, b)| format!("{k} = {a} here, {b} in {elsewhere}"))
        .collect();
    list.join("; ")
}

/// Every `section.key = value` on which two parameter sets differ, in
/// key order; a key one of them leaves out (an optional one, such as
/// `prepare.from`) reads "(none)" there.
pub fn differences(a: &Params, b: &Params) -> Vec<(String, String, String)> {
    fn flat(p: &Params) -> std::collections::BTreeMap<String, String> {
        let table: toml::Table = toml::from_str(&p.to_toml()).expect("parameters round-trip");
        let mut out = std::collections::BTreeMap::new();
        for (section, keys) in table {
            if let toml::Value::Table(keys) = keys {
                for (k, v) in keys {
                    out.insert(format!("{section}.{k}"), v.to_string());
                }
            }
        }
        out
    }
    let (fa, fb) = (flat(a), flat(b));
    let keys: std::collections::BTreeSet<&String> = fa.keys().chain(fb.keys()).collect();
    let none = "(none)".to_string();
    keys.into_iter()
        .map(|k| {
            let (x, y) = (fa.get(k).unwrap_or(&none), fb.get(k).unwrap_or(&none));
            (k.clone(), x.clone(), y.clone())
        })
        .filter(|(_, x, y)| x != y)
        .collect()
}

/// The parameters of the run in `dir`, from its one authority: the
/// checkpoint (what a resume continues), or where there is none (a run
/// made elsewhere, or stopped before its first checkpoint) or it is damaged
/// the metadata embedded in its tables' last parts, which a damaged
/// checkpoint does not touch: its readable tables stay readable (only a
/// resume needs the checkpoint, and refuses it). `run.toml` is a copy for
/// people: where it disagrees, that is an error naming each value, never
/// silently one or the other.
pub fn run_params(dir: &Path) -> Result<Params, FormatError> {
    let ckpt = dir.join(files::CHECKPOINT);
    let damaged = match ckpt.exists().then(|| crate::checkpoint::read(&ckpt)) {
        Some(Ok((header, _))) => {
            check_copy(dir, &header.params, &ckpt)?;
            return Ok(header.params);
        }
        Some(Err(e)) => Some(e),
        None => None,
    };
    let mut found = None;
    for table in [files::SERIES, files::PARTICLES] {
        let t = dir.join(table);
        if t.exists()
            && let Some(p) = embedded_params(&t)?
        {
            found = Some((p, t));
            break;
        }
    }
    let (params, source) = match (found, damaged) {
        (Some(found), _) => found,
        (None, Some(damaged)) => return Err(damaged),
        (None, None) => {
            return Err(FormatError::format(
                dir,
                "holds neither a checkpoint nor tables with cg.config metadata: not a cg run folder",
            ));
        }
    };
    check_copy(dir, &params, &source)?;
    Ok(params)
}

/// Where the run in `dir` (made with `params`) stands, from its own
/// evidence: its checkpoint's step against the run's last step, or where
/// there is no readable checkpoint (an import, a run whose checkpoint was
/// removed or damaged) where its series ends, `series_end` = (strain, time
/// of the last row), against the run's last step: the strain it was made
/// for to half a step (the last step is the nearest to the target), or
/// under the stress control, whose strain is an outcome, its clock.
/// `status.json` is a report for people and monitors and is believed only
/// for a failure, which no other file records; an unfinished run is
/// `Shearing`.
pub fn phase(dir: &Path, params: &Params, series_end: (f64, f64)) -> Phase {
    let ckpt = dir.join(files::CHECKPOINT);
    let header = ckpt
        .exists()
        .then(|| crate::checkpoint::read(&ckpt).ok())
        .flatten();
    let finished = if let Some((h, _)) = header {
        params
            .validate()
            .is_ok_and(|v| h.step >= cg_model::cadence::Cadence::of(&v).total)
    } else {
        series_reaches_the_end(params, series_end)
    };
    if finished {
        Phase::Finished
    } else if crate::status::Status::read(dir).is_ok_and(|s| s.phase == Phase::Failed) {
        Phase::Failed
    } else {
        Phase::Shearing
    }
}

/// Whether a series ending at `(strain, time)` holds the last step of a
/// run made with `params`: every run writes a row at its last step.
fn series_reaches_the_end(params: &Params, (strain, time): (f64, f64)) -> bool {
    // parameters refused now (an older version's): the target itself
    let Ok(v) = params.validate() else {
        return strain >= params.shear.strain * (1.0 - 1e-9);
    };
    let dt = v.derived().dt;
    let last = cg_model::cadence::Cadence::of(&v).total as f64;
    // the tolerances are half a step, far above the rounding of the
    // accumulated strain and clock, far below a step a series row misses
    if v.shear.shear_stress > 0.0 {
        time >= (last - 0.5) * dt
    } else {
        strain >= v.shear.strain - 0.5 * v.shear.rate * dt
    }
}

/// Check that the run's `run.toml`, where there is one, says what its
/// authority `params` (read from `source`) says.
pub fn check_copy(dir: &Path, params: &Params, source: &Path) -> Result<(), FormatError> {
    let copy = dir.join(files::CONFIG);
    if !copy.exists() {
        return Ok(());
    }
    let text = text_of(&copy)?;
    let written =
        Params::from_toml(&text).map_err(|e| FormatError::format(&copy, e.to_string()))?;
    let diff = differences(&written, params);
    if diff.is_empty() || pending_extension(dir, params).is_some() {
        return Ok(());
    }
    Err(FormatError::format(
        &copy,
        format!(
            "disagrees with the run's own record: {}. run.toml is only a copy: restore it, or delete it \
             (the run's files keep the parameters)",
            listed(&diff, &source.display().to_string())
        ),
    ))
}

/// Row ranges of consecutive equal `step` values.
fn groups(step: &[i64]) -> Vec<(i64, std::ops::Range<usize>)> {
    let mut out = Vec::new();
    let mut start = 0;
    for k in 1..=step.len() {
        if k == step.len() || step[k] != step[start] {
            if k > start {
                out.push((step[start], start..k));
            }
            start = k;
        }
    }
    out
}

/// One particle snapshot.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// Step since the shear started.
    pub step: i64,
    /// Time since the shear started.
    pub time: f64,
    /// Shear strain.
    pub strain: f64,
    /// The box (offset and shear rate of this instant).
    pub sim_box: LeesEdwardsBox,
    /// Particle ids.
    pub id: Vec<u32>,
    /// Radii.
    pub radius: Vec<f64>,
    /// Positions.
    pub pos: Vec<DVec3>,
    /// Lab-frame velocities.
    pub vel: Vec<DVec3>,
}

/// The snapshot of `snaps` nearest strain `strain`, or an error saying the
/// strains they span when `strain` lies outside them by more than half
/// their widest spacing (the nearest would then be no answer to the
/// request). `flag` names the request in the error.
pub fn nearest_snapshot<'a>(
    snaps: &'a [Snapshot],
    strain: f64,
    flag: &str,
) -> Result<&'a Snapshot, FormatError> {
    let (first, last) = match (snaps.first(), snaps.last()) {
        (Some(a), Some(b)) => (a.strain, b.strain),
        _ => {
            return Err(
                ModelError::Config(format!("{flag} {strain}: the run has no snapshot")).into(),
            );
        }
    };
    let spacing = snaps
        .windows(2)
        .map(|w| w[1].strain - w[0].strain)
        .fold(0.0, f64::max);
    if !(strain.is_finite() && strain >= first - 0.5 * spacing && strain <= last + 0.5 * spacing) {
        return Err(ModelError::Config(format!(
            "{flag} {strain}: the run's snapshots span strain {first:.4} to {last:.4}; give a strain in that range"
        )).into());
    }
    Ok(snaps
        .iter()
        .min_by(|a, b| {
            (a.strain - strain)
                .abs()
                .total_cmp(&(b.strain - strain).abs())
        })
        .expect("non-empty"))
}

impl Snapshot {
    /// A snapshot at the start of the shear (step, time and strain 0) of
    /// the particles with radii `radius`, positions `pos` and lab-frame
    /// velocities `vel` in `sim_box`, numbered 0 to n-1: for configurations
    /// made elsewhere, by hand or in a test. Set `step`, `time` and
    /// `strain` for a later instant. Panics unless the three lists are as
    /// long as each other.
    pub fn new(
        sim_box: LeesEdwardsBox,
        radius: Vec<f64>,
        pos: Vec<DVec3>,
        vel: Vec<DVec3>,
    ) -> Self {
        assert!(
            radius.len() == pos.len() && vel.len() == pos.len() && pos.len() <= u32::MAX as usize,
            "a snapshot needs a radius, a position and a velocity per particle ({}, {}, {} given)",
            radius.len(),
            pos.len(),
            vel.len()
        );
        Self {
            step: 0,
            time: 0.0,
            strain: 0.0,
            sim_box,
            id: (0..pos.len() as u32).collect(),
            radius,
            pos,
            vel,
        }
    }
}

/// Read all particle snapshots of a run (`run.parquet`, a folder or file).
pub fn read_snapshots(path: &Path) -> Result<(Vec<Snapshot>, Table), FormatError> {
    let t = read_table(path)?;
    let step = t.i64s("step")?;
    let (time, strain) = (t.f64s("time")?, t.f64s("strain")?);
    let id = t.u32s("id")?;
    let radius = t.f64s("radius")?;
    let (x, y, z) = (t.f64s("x")?, t.f64s("y")?, t.f64s("z")?);
    let (vx, vy, vz) = (t.f64s("vx")?, t.f64s("vy")?, t.f64s("vz")?);
    let (bx, by, bz, off) = (
        t.f64s("box_x")?,
        t.f64s("box_y")?,
        t.f64s("box_z")?,
        t.f64s("le_offset")?,
    );
    // older or foreign files may lack the rate column; the config knows it
    let rate = match t.f64s("shear_rate") {
        Ok(r) => r,
        Err(_) => {
            let p = t.params().ok_or_else(|| {
                FormatError::format(
                    path,
                    "no 'shear_rate' column and no cg.config metadata: the shear rate is unknown",
                )
            })?;
            vec![p.shear.rate; step.len()]
        }
    };
    let mut out = Vec::new();
    for (s, r) in groups(&step) {
        let k = r.start;
        let sim_box = LeesEdwardsBox {
            lx: bx[k],
            ly: by[k],
            lz: bz[k],
            offset: off[k],
            shear_rate: rate[k],
        };
        if !(sim_box.lx > 0.0 && sim_box.ly > 0.0 && sim_box.lz > 0.0) {
            return Err(FormatError::format(
                path,
                format!("snapshot at step {s} has a non-positive box side"),
            ));
        }
        // a run writes positions folded into the box; anything else is
        // damage, which the neighbour search must never see
        let sides = [sim_box.lx, sim_box.ly, sim_box.lz];
        for k in r.clone() {
            let p = [x[k], y[k], z[k]];
            if let Some(a) =
                (0..3).find(|&a| !(p[a] >= -1e-9 * sides[a] && p[a] <= sides[a] * (1.0 + 1e-9)))
            {
                return Err(FormatError::format(
                    path,
                    format!(
                        "snapshot at step {s}: particle {} has {} = {} outside the box [0, {}]: not a position a run \
                         writes (damaged data)",
                        id[k],
                        ["x", "y", "z"][a],
                        if p[a].abs() < 1e6 {
                            format!("{}", p[a])
                        } else {
                            format!("{:e}", p[a])
                        },
                        sides[a]
                    ),
                ));
            }
        }
        let snap = Snapshot {
            step: s,
            time: time[k],
            strain: strain[k],
            sim_box,
            id: id[r.clone()].to_vec(),
            radius: radius[r.clone()].to_vec(),
            pos: r.clone().map(|i| DVec3::new(x[i], y[i], z[i])).collect(),
            vel: r.clone().map(|i| DVec3::new(vx[i], vy[i], vz[i])).collect(),
        };
        out.push(snap);
    }
    if out.is_empty() {
        return Err(FormatError::format(path, "holds no particle snapshot"));
    }
    Ok((out, t))
}

/// One contact snapshot.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ContactSnapshot {
    /// Step since the shear started.
    pub step: i64,
    /// Id of the first particle.
    pub i: Vec<u32>,
    /// Id of the second particle.
    pub j: Vec<u32>,
    /// Force on `i` by `j`.
    pub force: Vec<DVec3>,
    /// Branch vector from `j`'s image to `i`.
    pub branch: Vec<DVec3>,
    /// Overlap.
    pub overlap: Vec<f64>,
}

/// Read all contact snapshots of a run.
pub fn read_contacts(path: &Path) -> Result<Vec<ContactSnapshot>, FormatError> {
    let t = read_table(path)?;
    let step = t.i64s("step")?;
    let (i, j) = (t.u32s("i")?, t.u32s("j")?);
    let (fx, fy, fz) = (t.f64s("fx")?, t.f64s("fy")?, t.f64s("fz")?);
    let (bx, by, bz) = (t.f64s("bx")?, t.f64s("by")?, t.f64s("bz")?);
    let overlap = t.f64s("overlap")?;
    Ok(groups(&step)
        .into_iter()
        .map(|(s, r)| ContactSnapshot {
            step: s,
            i: i[r.clone()].to_vec(),
            j: j[r.clone()].to_vec(),
            force: r.clone().map(|k| DVec3::new(fx[k], fy[k], fz[k])).collect(),
            branch: r.clone().map(|k| DVec3::new(bx[k], by[k], bz[k])).collect(),
            overlap: overlap[r].to_vec(),
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The last step is the one nearest the target strain, up to half a
    /// step short of it: a series ending there is finished, one ending a
    /// step before is not; under the stress control the clock decides.
    #[test]
    fn a_series_reaches_the_end_at_the_last_step() {
        for strain in [1.0, 2.0, 0.37] {
            let mut p = Params::default();
            p.shear.strain = strain;
            let v = p.validate().unwrap();
            let dt = v.derived().dt;
            let per_step = v.shear.rate * dt;
            let last = cg_model::cadence::Cadence::of(&v).total as f64;
            let end = |k: f64| (k * per_step, k * dt);
            assert!(series_reaches_the_end(&p, end(last)), "strain {strain}");
            assert!(
                !series_reaches_the_end(&p, end(last - 1.0)),
                "strain {strain}"
            );
            // the stress control: the strain is an outcome, the clock is not
            p.shear.shear_stress = 1.0;
            assert!(series_reaches_the_end(&p, (0.3 * strain, last * dt)));
            assert!(!series_reaches_the_end(
                &p,
                (2.0 * strain, (last - 1.0) * dt)
            ));
        }
    }
}
