//! A sweep's summaries as one Parquet table (`summary.parquet`): one row
//! per run, one column per field of [`Summary`], in the order of its
//! fields. [`COLUMNS`] declares them once; writing, reading and the tests
//! derive from it (a test holds it to the struct's fields).

use std::path::Path;
use std::sync::Arc;

use arrow_array::{
    Array, ArrayRef, BooleanArray, Float64Array, Int64Array, LargeStringArray, RecordBatch,
    StringArray, StringViewArray,
};
use arrow_schema::{DataType, Field, Schema};

use crate::error::AnalysisError;
use crate::summary::Summary;

/// How a column's values are read from and written to a [`Summary`].
#[derive(Clone, Copy)]
pub enum Value {
    /// A number.
    F(fn(&Summary) -> f64, fn(&mut Summary, f64)),
    /// A number that may be missing.
    OF(fn(&Summary) -> Option<f64>, fn(&mut Summary, Option<f64>)),
    /// An integer.
    I(fn(&Summary) -> i64, fn(&mut Summary, i64)),
    /// An integer that may be missing.
    OI(fn(&Summary) -> Option<i64>, fn(&mut Summary, Option<i64>)),
    /// A flag.
    B(fn(&Summary) -> bool, fn(&mut Summary, bool)),
    /// A flag that may be missing.
    OB(fn(&Summary) -> Option<bool>, fn(&mut Summary, Option<bool>)),
    /// Text.
    S(fn(&Summary) -> String, fn(&mut Summary, String)),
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
    (@ S $f:ident) => { Value::S(|r| r.$f.clone(), |r, v| r.$f = v) };
    (@ $kind:ident $f:ident) => { Value::$kind(|r| r.$f, |r, v| r.$f = v) };
}

columns! {
    name: S, phi: F, shear_rate: F, n: I, seed: I, drive: S, affine_dashpot: S,
    background_drag: F, drag_law: S, model: S, status: S, strain_total: F,
    strain_discarded: F, steady: B, steady_note: S, p: F, p_err: F, tau: F,
    tau_err: F, eta: F, eta_err: F, mu: F, mu_err: F, I: F, I_err: F, p_star: F,
    temperature: F, T_star: F, T_star_err: F, coordination: F,
    n1: OF, n1_err: OF, n2: OF, n2_err: OF, s1: OF, s2: OF, s3: OF, stress_angle: OF,
    fabric_anisotropy: OF, fabric_anisotropy_err: OF, fabric_angle: OF,
    stress_fabric_alignment: OF,
    energy_residual: OF, drag_share: OF, block: I, blocks: I, blocks_of: S,
    errors_reliable: B, layered: OB, layer_count: OI, layer_order: OF,
    onset_strain: OF, shear_band: OB, localisation: OF, band_noise_floor: OF,
    dir: S,
}

/// The summaries as one record batch, columns in [`COLUMNS`] order.
pub fn batch(rows: &[Summary]) -> RecordBatch {
    let (fields, arrays): (Vec<Field>, Vec<ArrayRef>) = COLUMNS
        .iter()
        .map(|c| {
            let (kind, nullable, array): (DataType, bool, ArrayRef) = match c.value {
                Value::F(get, _) => (
                    DataType::Float64,
                    false,
                    Arc::new(Float64Array::from_iter_values(rows.iter().map(get))),
                ),
                Value::OF(get, _) => (
                    DataType::Float64,
                    true,
                    Arc::new(rows.iter().map(get).collect::<Float64Array>()),
                ),
                Value::I(get, _) => (
                    DataType::Int64,
                    false,
                    Arc::new(Int64Array::from_iter_values(rows.iter().map(get))),
                ),
                Value::OI(get, _) => (
                    DataType::Int64,
                    true,
                    Arc::new(rows.iter().map(get).collect::<Int64Array>()),
                ),
                Value::B(get, _) => (
                    DataType::Boolean,
                    false,
                    Arc::new(rows.iter().map(|r| Some(get(r))).collect::<BooleanArray>()),
                ),
                Value::OB(get, _) => (
                    DataType::Boolean,
                    true,
                    Arc::new(rows.iter().map(get).collect::<BooleanArray>()),
                ),
                Value::S(get, _) => (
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
    let meta = cg_sim::output::key_values(vec![
        ("cg.kind".into(), "summary".into()),
        ("cg.schema".into(), cg_sim::schema::SCHEMA_VERSION.into()),
    ]);
    cg_sim::output::write_file(path, &batch(rows), &meta)?;
    Ok(())
}

/// Sets a column a table was written without.
type Older = fn(&mut Summary);

/// Columns added after the first summaries were written, with what the
/// runs of those summaries had (the `model` is named after reading, from
/// the drive and the old rate drag `background_damping`).
const ADDED_LATER: &[(&str, Older)] = &[
    ("affine_dashpot", |r| r.affine_dashpot = "full".into()),
    ("background_drag", |r| r.background_drag = 0.0),
    ("drag_law", |r| r.drag_law = "uniform".into()),
    ("model", |_| {}),
    ("blocks_of", |r| r.blocks_of = String::new()),
];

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
                    path: path.display().to_string(),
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
/// earlier versions load too: a missing optional column reads as missing
/// values, the columns [`ADDED_LATER`] as what those runs had.
pub fn read(path: &Path) -> Result<Vec<Summary>, AnalysisError> {
    let bad = |message: String| AnalysisError::Table {
        path: path.display().to_string(),
        message,
    };
    let table = cg_sim::read::read_table(path)?;
    let mut out = Vec::new();
    for b in &table.batches {
        let mut rows = vec![Summary::default(); b.num_rows()];
        for c in COLUMNS {
            let Some(col) = b.column_by_name(c.name) else {
                let optional = matches!(c.value, Value::OF(..) | Value::OI(..) | Value::OB(..));
                if optional {
                    continue;
                }
                if let Some((_, older)) = ADDED_LATER.iter().find(|(n, _)| *n == c.name) {
                    rows.iter_mut().for_each(older);
                    continue;
                }
                return Err(bad(format!(
                    "no column '{}': not a sweep summary, or one too old; summarise the sweep again \
                     (`cg sweep DIR --summarise`)",
                    c.name
                )));
            };
            fill(&mut rows, col.as_ref(), c)
                .map_err(|m| bad(format!("column '{}' {m}", c.name)))?;
        }
        if b.column_by_name("model").is_none() {
            let damping = b
                .column_by_name("background_damping")
                .and_then(|c| c.as_any().downcast_ref::<Float64Array>().cloned());
            for (k, r) in rows.iter_mut().enumerate() {
                let z = damping.as_ref().map_or(0.0, |d| d.value(k));
                r.model = if z > 0.0 && r.drive == "affine" {
                    format!("{}, rate drag {z}", r.drive)
                } else {
                    r.drive.clone()
                };
            }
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
    let texts = |col: &dyn Array| -> Result<Vec<String>, String> {
        let any = col.as_any();
        let v: Vec<Option<&str>> = if let Some(a) = any.downcast_ref::<StringArray>() {
            a.iter().collect()
        } else if let Some(a) = any.downcast_ref::<LargeStringArray>() {
            a.iter().collect()
        } else if let Some(a) = any.downcast_ref::<StringViewArray>() {
            a.iter().collect()
        } else {
            return Err(format!("has type {}, expected text", col.data_type()));
        };
        Ok(v.into_iter().map(|s| s.unwrap_or("").to_string()).collect())
    };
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
        Value::F(_, set) => {
            let a = floats()?;
            required(rows, col, |k| a.value(k), set)?;
        }
        Value::OF(_, set) => {
            let a = floats()?;
            each(rows, col, |k| a.value(k), false, set)?;
        }
        Value::I(_, set) => {
            let a = ints()?;
            required(rows, col, |k| a.value(k), set)?;
        }
        Value::OI(_, set) => {
            let a = ints()?;
            each(rows, col, |k| a.value(k), false, set)?;
        }
        Value::B(_, set) => {
            let a = flags()?;
            required(rows, col, |k| a.value(k), set)?;
        }
        Value::OB(_, set) => {
            let a = flags()?;
            each(rows, col, |k| a.value(k), false, set)?;
        }
        Value::S(_, set) => {
            for (r, v) in rows.iter_mut().zip(texts(col)?) {
                set(r, v);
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

    /// Every summary shipped in data/, the oldest included, reads, and
    /// names a model for each run.
    #[test]
    fn the_shipped_summaries_read() {
        let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data");
        let mut seen = 0;
        for e in std::fs::read_dir(data).unwrap() {
            let p = e.unwrap().path();
            if p.to_string_lossy().ends_with("_summary.parquet") {
                let rows = read(&p).unwrap_or_else(|e| panic!("{e}"));
                assert!(
                    !rows.is_empty() && rows.iter().all(|r| !r.model.is_empty()),
                    "{}",
                    p.display()
                );
                seen += 1;
            }
        }
        assert!(seen >= 4, "{seen} summaries");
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
