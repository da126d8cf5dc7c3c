//! The one home of old table layouts: each version of a table's contract,
//! and one step from every version to the next. Readers migrate what they
//! read to today's layout before they look at a column, so nothing else
//! knows what older files held. A contract that changes (a column added,
//! renamed or given another meaning) gets a new version here, with its
//! step, and the writers tag their files with it.
//!
//! Run folders have had one contract, `cg-run/1` ([`crate::schema`]);
//! sweep summaries have had six:
//!
//! | version | tag (`cg.schema`) | what changed |
//! |---|---|---|
//! | 0 | none | the first summaries: a rate drag `background_damping`, no drag coefficient, dashpot, model, tensor measures, energy account or block source |
//! | 1 | `cg-run/1` | all of those; every run at fixed volume |
//! | 2 | `cg-summary/2` | the controls (`control`, `pressure_target`, `shear_stress_target`) and the errors of a measured volume fraction and rate (`phi_err`, `shear_rate_err`) |
//! | 3 | `cg-summary/3` | the layered runs' per-layer measures (`interlayer_slip`, `in_layer_rate`, `crossings_small`, `crossings_large`, `layer_segregation`) |
//! | 4 | `cg-summary/4` | the time step (`steps_per_contact`), the size distribution (`polydispersity`), the box's shape (`box_shape`), the strongest planes along any direction the shear keeps (`plane_order`, `plane_tilt`) |
//! | 5 | `cg-summary/5` | today's columns (docs/analysis.md): where those planes set in (`plane_onset`) |

use std::collections::HashMap;
use std::sync::Arc;

use arrow_array::{Array, ArrayRef, Float64Array, RecordBatch, StringArray, new_null_array};
use arrow_schema::{DataType, Field, Schema};

/// The summary contract's version today.
pub const SUMMARY_VERSION: u32 = 5;

/// The `cg.schema` tag of each tagged summary version.
const SUMMARY_TAGS: [(&str, u32); 5] = [
    (crate::schema::SCHEMA_VERSION, 1),
    ("cg-summary/2", 2),
    ("cg-summary/3", 3),
    ("cg-summary/4", 4),
    ("cg-summary/5", 5),
];

/// The tag a summary of today's version is written with.
pub fn summary_tag() -> &'static str {
    SUMMARY_TAGS
        .iter()
        .find(|(_, v)| *v == SUMMARY_VERSION)
        .map(|(t, _)| *t)
        .expect("today's version has a tag")
}

/// Which summary version a table's metadata names: untagged tables are the
/// first version (0); a tag this build does not know is refused (a newer
/// toolkit wrote it, or another tool).
pub fn summary_version(metadata: &HashMap<String, String>) -> Result<u32, String> {
    match metadata.get("cg.schema") {
        None => Ok(0),
        Some(tag) => SUMMARY_TAGS
            .iter()
            .find(|(t, _)| t == tag)
            .map(|(_, v)| *v)
            .ok_or_else(|| {
                format!(
                    "is tagged {} (cg.schema), a summary version this build does not know: read it with the \
                     version of cg that wrote it",
                    cg_model::excerpt::quote(tag)
                )
            }),
    }
}

/// `batch`, a summary table's rows of version `from`, in today's layout.
pub fn summary(batch: RecordBatch, from: u32) -> Result<RecordBatch, String> {
    let mut b = batch;
    for v in from..SUMMARY_VERSION {
        b = match v {
            0 => summary_0_to_1(&b)?,
            1 => summary_1_to_2(&b)?,
            2 => summary_2_to_3(&b)?,
            3 => summary_3_to_4(&b)?,
            4 => summary_4_to_5(&b)?,
            _ => unreachable!("one step per version below today's"),
        };
    }
    Ok(b)
}

/// Columns version 1 added that have a value in every row: what the runs
/// of version-0 summaries had (no drag coefficient, the full dashpot, the
/// uniform law, no record of the blocks' source).
const ADDED_IN_1: [(&str, Added); 4] = [
    ("affine_dashpot", Added::Text("full")),
    ("background_drag", Added::Number(0.0)),
    ("drag_law", Added::Text("uniform")),
    ("blocks_of", Added::Text("")),
];

/// Columns version 1 added that version-0 runs did not measure: missing.
const MEASURED_FROM_1: [&str; 14] = [
    "n1",
    "n1_err",
    "n2",
    "n2_err",
    "s1",
    "s2",
    "s3",
    "stress_angle",
    "fabric_anisotropy",
    "fabric_anisotropy_err",
    "fabric_angle",
    "stress_fabric_alignment",
    "energy_residual",
    "drag_share",
];

/// A column added with one value in every row.
#[derive(Clone, Copy)]
enum Added {
    Text(&'static str),
    Number(f64),
}

/// Version 0 to 1: the columns version 1 added, and the `model` named from
/// the drive and the old rate drag `background_damping`, which is dropped
/// (a rate drag acted only under the affine drive).
fn summary_0_to_1(b: &RecordBatch) -> Result<RecordBatch, String> {
    let rows = b.num_rows();
    let text = |name: &str| -> Result<Vec<String>, String> {
        let col = b
            .column_by_name(name)
            .ok_or_else(|| format!("has no column '{name}': not a sweep summary"))?;
        crate::read::texts(col.as_ref()).map_err(|m| format!("column '{name}' {m}"))
    };
    let drive = text("drive")?;
    let damping = b
        .column_by_name("background_damping")
        .and_then(|c| c.as_any().downcast_ref::<Float64Array>().cloned());
    let model: Vec<String> = (0..rows)
        .map(|k| {
            let z = damping.as_ref().map_or(0.0, |d| d.value(k));
            if z > 0.0 && drive[k] == "affine" {
                format!("{}, rate drag {z}", drive[k])
            } else {
                drive[k].clone()
            }
        })
        .collect();
    let mut added: Vec<(&str, ArrayRef)> = ADDED_IN_1
        .iter()
        .map(|&(name, value)| (name, value.column(rows)))
        .collect();
    added.push(("model", Arc::new(StringArray::from_iter_values(model))));
    for name in MEASURED_FROM_1 {
        added.push((name, new_null_array(&DataType::Float64, rows)));
    }
    with_columns(b, "background_damping", added)
}

/// Version 1 to 2: every version-1 run was at fixed volume and rate, so
/// its `phi` and `shear_rate` were imposed, with no errors and no
/// targets.
fn summary_1_to_2(b: &RecordBatch) -> Result<RecordBatch, String> {
    let rows = b.num_rows();
    with_columns(
        b,
        "",
        vec![
            ("control", Added::Text("volume").column(rows)),
            ("phi_err", new_null_array(&DataType::Float64, rows)),
            ("pressure_target", new_null_array(&DataType::Float64, rows)),
            ("shear_rate_err", new_null_array(&DataType::Float64, rows)),
            (
                "shear_stress_target",
                new_null_array(&DataType::Float64, rows),
            ),
        ],
    )
}

/// The per-layer measures version 3 added: version-2 runs were not
/// measured so, missing.
const PER_LAYER: [&str; 5] = [
    "interlayer_slip",
    "in_layer_rate",
    "crossings_small",
    "crossings_large",
    "layer_segregation",
];

/// Version 2 to 3: the per-layer measures, missing.
fn summary_2_to_3(b: &RecordBatch) -> Result<RecordBatch, String> {
    let rows = b.num_rows();
    with_columns(
        b,
        "",
        PER_LAYER
            .iter()
            .map(|&name| (name, new_null_array(&DataType::Float64, rows)))
            .collect(),
    )
}

impl Added {
    /// The column of `rows` rows that holds this value.
    fn column(self, rows: usize) -> ArrayRef {
        match self {
            Added::Text(t) => Arc::new(StringArray::from_iter_values((0..rows).map(|_| t))),
            Added::Number(x) => Arc::new(Float64Array::from_iter_values((0..rows).map(|_| x))),
        }
    }
}

/// `b` without its column `dropped` (if any) and with the columns `added`
/// it does not hold yet, at the end.
fn with_columns(
    b: &RecordBatch,
    dropped: &str,
    added: Vec<(&str, ArrayRef)>,
) -> Result<RecordBatch, String> {
    let mut fields: Vec<Field> = Vec::new();
    let mut columns: Vec<ArrayRef> = Vec::new();
    for (f, c) in b.schema().fields().iter().zip(b.columns()) {
        if f.name() != dropped {
            fields.push(f.as_ref().clone());
            columns.push(c.clone());
        }
    }
    for (name, array) in added {
        if b.column_by_name(name).is_none() {
            fields.push(Field::new(
                name,
                array.data_type().clone(),
                array.null_count() > 0,
            ));
            columns.push(array);
        }
    }
    RecordBatch::try_new(Arc::new(Schema::new(fields)), columns).map_err(|e| e.to_string())
}

/// Version 3 to 4: version-3 summaries did not record the time step or
/// the size distribution (missing); every run then was in a cube (the
/// shape could not be set); the planes were not measured (missing).
fn summary_3_to_4(b: &RecordBatch) -> Result<RecordBatch, String> {
    let rows = b.num_rows();
    let missing = || new_null_array(&DataType::Float64, rows);
    with_columns(
        b,
        "",
        vec![
            ("steps_per_contact", missing()),
            ("polydispersity", missing()),
            ("box_shape", Added::Text("1:1:1").column(rows)),
            ("plane_order", missing()),
            ("plane_tilt", missing()),
        ],
    )
}

/// Version 4 to 5: the planes' onset, not measured before.
fn summary_4_to_5(b: &RecordBatch) -> Result<RecordBatch, String> {
    let rows = b.num_rows();
    with_columns(
        b,
        "",
        vec![("plane_onset", new_null_array(&DataType::Float64, rows))],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v0(drive: &[&str], damping: &[f64]) -> RecordBatch {
        RecordBatch::try_from_iter([
            (
                "drive",
                Arc::new(StringArray::from_iter_values(drive.iter().copied())) as ArrayRef,
            ),
            (
                "background_damping",
                Arc::new(Float64Array::from(damping.to_vec())) as ArrayRef,
            ),
        ])
        .unwrap()
    }

    /// The step adds what version 1 added, names the model as version 0's
    /// runs were (a rate drag under the affine drive only) and drops the old
    /// column; a version-1 table passes unchanged.
    #[test]
    fn a_first_version_summary_reads_as_todays() {
        let b = summary(v0(&["affine", "boundary", "affine"], &[1e-4, 1e-4, 0.0]), 0).unwrap();
        assert!(b.column_by_name("background_damping").is_none());
        let text = |n: &str| {
            let a = b.column_by_name(n).unwrap();
            let a = a.as_any().downcast_ref::<StringArray>().unwrap();
            (0..a.len())
                .map(|k| a.value(k).to_string())
                .collect::<Vec<_>>()
        };
        assert_eq!(
            text("model"),
            ["affine, rate drag 0.0001", "boundary", "affine"]
        );
        assert_eq!(text("drag_law"), ["uniform"; 3]);
        assert_eq!(text("affine_dashpot"), ["full"; 3]);
        assert_eq!(b.column_by_name("n1").unwrap().null_count(), 3);
        let drag = b.column_by_name("background_drag").unwrap();
        let drag = drag.as_any().downcast_ref::<Float64Array>().unwrap();
        assert_eq!(drag.values().to_vec(), vec![0.0; 3]);
        // and on through version 2: at fixed volume, phi imposed
        assert_eq!(text("control"), ["volume"; 3]);
        assert_eq!(b.column_by_name("phi_err").unwrap().null_count(), 3);
        assert_eq!(b.column_by_name("pressure_target").unwrap().null_count(), 3);
        // and through version 4: cubes, the time step and planes unknown
        assert_eq!(text("box_shape"), ["1:1:1"; 3]);
        for name in [
            "steps_per_contact",
            "polydispersity",
            "plane_order",
            "plane_tilt",
            "plane_onset",
        ] {
            assert_eq!(b.column_by_name(name).unwrap().null_count(), 3, "{name}");
        }
        let today = summary(b.clone(), SUMMARY_VERSION).unwrap();
        assert_eq!(today, b);
    }

    #[test]
    fn versions_come_from_the_tag() {
        let tagged = |t: &str| HashMap::from([("cg.schema".to_string(), t.to_string())]);
        assert_eq!(summary_version(&HashMap::new()), Ok(0));
        assert_eq!(summary_version(&tagged(summary_tag())), Ok(SUMMARY_VERSION));
        let e = summary_version(&tagged("cg-run/9")).unwrap_err();
        assert!(e.contains("cg-run/9") && e.contains("does not know"), "{e}");
    }
}
