//! A sweep's summaries as one Parquet table (`summary.parquet`): one row
//! per run, one column per field of [`Summary`], in the order of its
//! fields. [`COLUMNS`] declares them once; writing, reading and the tests
//! derive from it (a test holds it to the struct's fields).

use std::path::Path;
use std::sync::Arc;

use arrow_array::{
    Array, ArrayRef, BooleanArray, Float64Array, Int64Array, RecordBatch, StringArray,
};
use arrow_schema::{DataType, Field, Schema};

use crate::error::AnalysisError;
use crate::summary::Summary;

/// How a column's values are read from and written to a [`Summary`].
#[derive(Clone, Copy)]
pub enum Value {
    /// A number.
    Number(fn(&Summary) -> f64, fn(&mut Summary, f64)),
    /// A number that may be missing.
    MaybeNumber(fn(&Summary) -> Option<f64>, fn(&mut Summary, Option<f64>)),
    /// An integer.
    Integer(fn(&Summary) -> i64, fn(&mut Summary, i64)),
    /// An integer that may be missing.
    MaybeInteger(fn(&Summary) -> Option<i64>, fn(&mut Summary, Option<i64>)),
    /// A flag.
    Flag(fn(&Summary) -> bool, fn(&mut Summary, bool)),
    /// A flag that may be missing.
    MaybeFlag(fn(&Summary) -> Option<bool>, fn(&mut Summary, Option<bool>)),
    /// Text.
    Text(fn(&Summary) -> String, fn(&mut Summary, String)),
    /// One of a few words (a drive, a drag law, a run's stage): written as
    /// text, read back refusing a word that is not one of them.
    Choice(
        fn(&Summary) -> String,
        fn(&mut Summary, &str) -> Result<(), String>,
    ),
}

/// The word an enum is written as (its serde name).
fn word<T: serde::Serialize>(v: &T) -> String {
    match serde_json::to_value(v) {
        Ok(serde_json::Value::String(s)) => s,
        _ => unreachable!("the summary's choices serialise as words"),
    }
}

/// The enum a word names, or why not.
fn parse<T: serde::de::DeserializeOwned>(s: &str) -> Result<T, String> {
    serde_json::from_value(serde_json::Value::String(s.into())).map_err(|_| {
        format!(
            "holds '{}', which is not one of its words",
            cg_model::excerpt::clip(s, 40)
        )
    })
}

/// One column of the summary table.
#[derive(Clone, Copy)]
pub struct Column {
    /// Its name: the field's.
    pub name: &'static str,
    /// Its values.
    pub value: Value,
}

macro_rules! columns {
    ($($field:ident: $kind:ident),* $(,)?) => {
        /// Every column of the summary table, in order: one per field of
        /// [`Summary`], whose docs give each one's meaning and unit.
        pub const COLUMNS: &[Column] = &[$(Column {
            name: stringify!($field),
            value: columns!(@ $kind $field),
        }),*];
    };
    (@ Text $f:ident) => { Value::Text(|r| r.$f.clone(), |r, v| r.$f = v) };
    (@ Choice $f:ident) => { Value::Choice(|r| word(&r.$f), |r, v| parse(v).map(|x| r.$f = x)) };
    (@ $kind:ident $f:ident) => { Value::$kind(|r| r.$f, |r, v| r.$f = v) };
}

columns! {
    name: Text, phi: Number, phi_err: MaybeNumber, control: Choice, pressure_target: MaybeNumber, shear_rate: Number,
    shear_rate_err: MaybeNumber, shear_stress_target: MaybeNumber, n: Integer, seed: Integer, drive: Choice, affine_dashpot: Choice,
    background_drag: Number, drag_law: Choice, model: Text, status: Choice, strain_total: Number,
    strain_discarded: Number, steady: Flag, steady_note: Text, p: Number, p_err: Number, tau: Number,
    tau_err: Number, eta: Number, eta_err: Number, mu: Number, mu_err: Number, I: Number, I_err: Number, p_star: Number,
    temperature: Number, T_star: Number, T_star_err: Number, coordination: Number,
    n1: MaybeNumber, n1_err: MaybeNumber, n2: MaybeNumber, n2_err: MaybeNumber, s1: MaybeNumber, s2: MaybeNumber, s3: MaybeNumber, stress_angle: MaybeNumber,
    fabric_anisotropy: MaybeNumber, fabric_anisotropy_err: MaybeNumber, fabric_angle: MaybeNumber,
    stress_fabric_alignment: MaybeNumber,
    energy_residual: MaybeNumber, drag_share: MaybeNumber, block: Integer, blocks: Integer, blocks_of: Text,
    errors_reliable: Flag, layered: MaybeFlag, layer_count: MaybeInteger, layer_order: MaybeNumber,
    onset_strain: MaybeNumber, shear_band: MaybeFlag, localisation: MaybeNumber, band_noise_floor: MaybeNumber,
    interlayer_slip: MaybeNumber, in_layer_rate: MaybeNumber, crossings_small: MaybeNumber,
    crossings_large: MaybeNumber, layer_segregation: MaybeNumber, steps_per_contact: MaybeNumber,
    polydispersity: MaybeNumber, box_shape: Text, plane_order: MaybeNumber, plane_tilt: MaybeNumber,
    plane_onset: MaybeNumber, dir: Text,
}

/// The summaries as one record batch, columns in [`COLUMNS`] order.
pub fn batch(rows: &[Summary]) -> RecordBatch {
    let (fields, arrays): (Vec<Field>, Vec<ArrayRef>) = COLUMNS
        .iter()
        .map(|c| {
            let (kind, nullable, array): (DataType, bool, ArrayRef) = match c.value {
                Value::Number(get, _) => (
                    DataType::Float64,
                    false,
                    Arc::new(Float64Array::from_iter_values(rows.iter().map(get))),
                ),
                Value::MaybeNumber(get, _) => (
                    DataType::Float64,
                    true,
                    Arc::new(rows.iter().map(get).collect::<Float64Array>()),
                ),
                Value::Integer(get, _) => (
                    DataType::Int64,
                    false,
                    Arc::new(Int64Array::from_iter_values(rows.iter().map(get))),
                ),
                Value::MaybeInteger(get, _) => (
                    DataType::Int64,
                    true,
                    Arc::new(rows.iter().map(get).collect::<Int64Array>()),
                ),
                Value::Flag(get, _) => (
                    DataType::Boolean,
                    false,
                    Arc::new(rows.iter().map(|r| Some(get(r))).collect::<BooleanArray>()),
                ),
                Value::MaybeFlag(get, _) => (
                    DataType::Boolean,
                    true,
                    Arc::new(rows.iter().map(get).collect::<BooleanArray>()),
                ),
                Value::Text(get, _) | Value::Choice(get, _) => (
                    DataType::Utf8,
                    false,
                    Arc::new(StringArray::from_iter_values(rows.iter().map(get))),
                ),
            };
            (Field::new(c.name, kind, nullable), array)
        })
        .unzip();
    RecordBatch::try_new(Arc::new(Schema::new(fields)), arrays).expect("columns match the schema")
}

/// Write the summaries to `path` as Parquet, atomically.
pub fn write(path: &Path, rows: &[Summary]) -> Result<(), AnalysisError> {
    let meta = cg_format::output::key_values(vec![
        ("cg.kind".into(), "summary".into()),
        ("cg.schema".into(), cg_format::migrate::summary_tag().into()),
    ]);
    cg_format::output::write_file(path, &batch(rows), &meta)?;
    Ok(())
}

/// Read several summary tables as one list of rows, each run once: a row
/// given twice (two paths to one table, a copy) would count twice in a fit
/// and shrink its errors. A row equal to one read before in every value
/// but its name and folder is dropped (returned in the count). A row of
/// the same run folder and parameters as one read before with other
/// values is refused, naming both: one run has one result. Rows of other
/// folders that differ are other runs: a summary does not record the time
/// step or the precision, so two runs of one point may differ there.
pub fn read_all(paths: &[impl AsRef<Path>]) -> Result<(Vec<Summary>, usize), AnalysisError> {
    let run = |r: &Summary| {
        serde_json::to_string(&(
            &r.dir,
            r.n,
            r.phi,
            r.shear_rate,
            r.seed,
            &r.model,
            r.strain_total,
        ))
        .expect("serialises")
    };
    // the values, in JSON where a missing value equals a missing value
    let values = |r: &Summary| {
        let mut v = r.clone();
        v.name.clear();
        v.dir.clear();
        serde_json::to_string(&v).expect("a summary serialises")
    };
    let mut same_values = std::collections::HashSet::new();
    let mut same_run: std::collections::HashMap<String, String> = Default::default();
    let (mut rows, mut dropped) = (Vec::new(), 0);
    for path in paths {
        let path = path.as_ref();
        for row in read(path)? {
            let here = format!("{} ({})", row.name, path.display());
            if !same_values.insert(values(&row)) {
                dropped += 1;
                continue;
            }
            if !row.dir.is_empty()
                && let Some(first) = same_run.insert(run(&row), here.clone())
            {
                return Err(AnalysisError::Table {
                    path: path.to_path_buf(),
                    message: format!(
                        "row {here} is the run of {first} (same folder, parameters and strain) with other \
                         values: one run has one result; leave one of the two out"
                    ),
                });
            }
            rows.push(row);
        }
    }
    Ok((rows, dropped))
}

/// Read a summary table back, one [`Summary`] per row. Tables written by
/// earlier versions load too: [`cg_format::migrate`] brings them to
/// today's columns first.
pub fn read(path: &Path) -> Result<Vec<Summary>, AnalysisError> {
    let bad = |message: String| AnalysisError::Table {
        path: path.to_path_buf(),
        message,
    };
    cg_format::files::expect(path, cg_format::files::Kind::Summary)?;
    let table = cg_format::read::read_table(path)?;
    let version = cg_format::migrate::summary_version(&table.metadata).map_err(bad)?;
    let mut out = Vec::new();
    for b in table.batches {
        let b = cg_format::migrate::summary(b, version).map_err(bad)?;
        let mut rows = vec![Summary::default(); b.num_rows()];
        for c in COLUMNS {
            let Some(col) = b.column_by_name(c.name) else {
                return Err(bad(format!(
                    "no column '{}': not a sweep summary; give a summary.parquet that \
                     `cg sweep DIR --summarise` wrote",
                    c.name
                )));
            };
            fill(&mut rows, col.as_ref(), c)
                .map_err(|m| bad(format!("column '{}' {m}", c.name)))?;
        }
        out.extend(rows);
    }
    Ok(out)
}

/// Set column `c` of every row from `col`.
fn fill(rows: &mut [Summary], col: &dyn Array, c: &Column) -> Result<(), String> {
    fn typed<'a, T: 'static>(col: &'a dyn Array, want: &str) -> Result<&'a T, String> {
        col.as_any()
            .downcast_ref::<T>()
            .ok_or_else(|| format!("has type {}, expected {want}", col.data_type()))
    }
    // every row's value (None where missing), handed to `set`; a missing
    // value in a column that must have one is an error
    fn each<T>(
        rows: &mut [Summary],
        col: &dyn Array,
        value: impl Fn(usize) -> T,
        required: bool,
        mut set: impl FnMut(&mut Summary, Option<T>),
    ) -> Result<(), String> {
        for (k, r) in rows.iter_mut().enumerate() {
            if required && col.is_null(k) {
                return Err(format!("has a missing value at row {k}"));
            }
            set(r, col.is_valid(k).then(|| value(k)));
        }
        Ok(())
    }
    // a column that must have every value: a missing one is refused above
    fn required<T: Default>(
        rows: &mut [Summary],
        col: &dyn Array,
        value: impl Fn(usize) -> T,
        set: fn(&mut Summary, T),
    ) -> Result<(), String> {
        each(rows, col, value, true, |r, v| set(r, v.unwrap_or_default()))
    }
    let (floats, ints, flags) = (
        || typed::<Float64Array>(col, "Float64"),
        || typed::<Int64Array>(col, "Int64"),
        || typed::<BooleanArray>(col, "Boolean"),
    );
    match c.value {
        Value::Number(_, set) => {
            let a = floats()?;
            required(rows, col, |k| a.value(k), set)?;
        }
        Value::MaybeNumber(_, set) => {
            let a = floats()?;
            each(rows, col, |k| a.value(k), false, set)?;
        }
        Value::Integer(_, set) => {
            let a = ints()?;
            required(rows, col, |k| a.value(k), set)?;
        }
        Value::MaybeInteger(_, set) => {
            let a = ints()?;
            each(rows, col, |k| a.value(k), false, set)?;
        }
        Value::Flag(_, set) => {
            let a = flags()?;
            required(rows, col, |k| a.value(k), set)?;
        }
        Value::MaybeFlag(_, set) => {
            let a = flags()?;
            each(rows, col, |k| a.value(k), false, set)?;
        }
        Value::Text(_, set) => {
            for (r, v) in rows.iter_mut().zip(cg_format::read::texts(col)?) {
                set(r, v);
            }
        }
        Value::Choice(_, set) => {
            for (k, (r, v)) in rows
                .iter_mut()
                .zip(cg_format::read::texts(col)?)
                .enumerate()
            {
                set(r, &v).map_err(|m| format!("{m} (row {k})"))?;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(k: usize) -> Summary {
        let x = k as f64;
        Summary {
            name: format!("run{k}"),
            phi: 0.5 + 0.01 * x,
            n: 100 + k as i64,
            steady: k.is_multiple_of(2),
            p: f64::NAN,
            tau: -0.0,
            energy_residual: (!k.is_multiple_of(3)).then_some(1e-3 * x),
            layer_count: (k % 2 == 1).then_some(k as i64),
            layered: (k % 3 == 1).then_some(k.is_multiple_of(2)),
            blocks_of: "tau".into(),
            dir: format!("/runs/run{k}"),
            ..Summary::default()
        }
    }

    /// The columns are the struct's fields, in order: serde's view of the
    /// struct is an independent list of them.
    #[test]
    fn the_columns_are_the_fields() {
        // serde writes the fields in declaration order; a default summary
        // holds no commas or colons inside its values
        let json = serde_json::to_string(&Summary::default()).unwrap();
        let fields: Vec<&str> = json
            .trim_matches(['{', '}'])
            .split(',')
            .map(|kv| kv.split(':').next().unwrap().trim_matches('"'))
            .collect();
        let names: Vec<&str> = COLUMNS.iter().map(|c| c.name).collect();
        assert_eq!(fields, names);
    }

    /// Every summary shipped in data/ reads, of both versions: the first
    /// (untagged) through its migration, with the values its runs had and
    /// the measures it lacked missing. Written back, each reads as the same
    /// rows: the migration ends in today's contract.
    #[test]
    fn the_shipped_summaries_of_every_version_read_as_todays() {
        let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data");
        let tmp = tempfile::tempdir().unwrap();
        let mut seen = [0; cg_format::migrate::SUMMARY_VERSION as usize + 1];
        for e in std::fs::read_dir(data).unwrap() {
            let p = e.unwrap().path();
            if !p.to_string_lossy().ends_with("_summary.parquet") {
                continue;
            }
            let meta = cg_format::read::read_table(&p).unwrap().metadata;
            let version = cg_format::migrate::summary_version(&meta).unwrap();
            let rows = read(&p).unwrap_or_else(|e| panic!("{e}"));
            assert!(
                !rows.is_empty() && rows.iter().all(|r| !r.model.is_empty()),
                "{}",
                p.display()
            );
            if version == 0 {
                assert!(rows.iter().all(|r| r.n1.is_none()
                    && r.energy_residual.is_none()
                    && r.background_drag == 0.0
                    && r.drag_law == cg_model::drag::DragLaw::Uniform));
            }
            let again = tmp.path().join(p.file_name().unwrap());
            write(&again, &rows).unwrap();
            assert_eq!(format!("{:?}", read(&again).unwrap()), format!("{rows:?}"));
            seen[version as usize] += 1;
        }
        assert!(
            seen.iter().all(|&n| n >= 1),
            "summaries per version: {seen:?}"
        );
    }

    /// Summaries come back bit for bit (NaN, -0.0 and missing values
    /// included), for 0, 1 and several rows.
    #[test]
    fn a_table_reads_back_what_was_written() {
        let dir = tempfile::tempdir().unwrap();
        for count in [0, 1, 2, 7] {
            let rows: Vec<Summary> = (0..count).map(row).collect();
            let path = dir.path().join(format!("s{count}.parquet"));
            write(&path, &rows).unwrap();
            let back = read(&path).unwrap();
            // Debug prints every double in full: equal text is equal bits
            assert_eq!(format!("{back:?}"), format!("{rows:?}"));
        }
    }
}
