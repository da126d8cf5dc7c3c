//! The file schema of a run: the columns of the particle, contact and series
//! tables and how rows are built from the simulator's state. This is the
//! interface between the simulator and every analysis; docs/schema.md
//! documents it for users and the readers in [`crate::read`] check it.

use std::sync::Arc;

use arrow_array::{ArrayRef, Float64Array, Int64Array, RecordBatch, UInt32Array};
use arrow_schema::{DataType, Field, Schema, SchemaRef};

use cg_model::contact::PairContact;
use cg_model::drive::Drive;
use cg_model::observe::SeriesRow;
use cg_model::params::Params;
use cg_model::protocol::Protocol;
use cg_model::state::State;

/// Version of the file layout, stored as `cg.schema` in every file.
pub const SCHEMA_VERSION: &str = "cg-run/1";

/// Columns of the particle snapshots (`run.parquet`), in order.
pub const PARTICLE_COLUMNS: &[(&str, DataType)] = &[
    ("step", DataType::Int64),
    ("time", DataType::Float64),
    ("strain", DataType::Float64),
    ("id", DataType::UInt32),
    ("radius", DataType::Float64),
    ("x", DataType::Float64),
    ("y", DataType::Float64),
    ("z", DataType::Float64),
    ("vx", DataType::Float64),
    ("vy", DataType::Float64),
    ("vz", DataType::Float64),
    ("box_x", DataType::Float64),
    ("box_y", DataType::Float64),
    ("box_z", DataType::Float64),
    ("le_offset", DataType::Float64),
    ("shear_rate", DataType::Float64),
];

/// Columns of the contact snapshots (`contacts.parquet`), in order.
pub const CONTACT_COLUMNS: &[(&str, DataType)] = &[
    ("step", DataType::Int64),
    ("time", DataType::Float64),
    ("strain", DataType::Float64),
    ("i", DataType::UInt32),
    ("j", DataType::UInt32),
    ("fx", DataType::Float64),
    ("fy", DataType::Float64),
    ("fz", DataType::Float64),
    ("bx", DataType::Float64),
    ("by", DataType::Float64),
    ("bz", DataType::Float64),
    ("overlap", DataType::Float64),
];

/// The six independent components of a symmetric tensor, in the order of
/// [`cg_model::observe::Sym`].
pub const TENSOR: [&str; 6] = ["xx", "yy", "zz", "xy", "xz", "yz"];

/// Columns of the time series (`series.parquet`), in order: the scalars,
/// then `s..` (total stress), `s.._kin` (kinetic part), `s.._con` (contact
/// part) for each tensor component.
pub fn series_columns() -> Vec<String> {
    let mut c: Vec<String> = [
        "step",
        "time",
        "strain",
        "p",
        "tau",
        "temperature",
        "coordination",
        "kinetic_energy",
        "elastic_energy",
        "max_overlap",
        "shear_work",
        "contact_dissipation",
        "drag_dissipation",
        "control_work",
        "phi",
        "box_y",
        "shear_rate",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for suffix in ["", "_kin", "_con"] {
        for t in TENSOR {
            c.push(format!("s{t}{suffix}"));
        }
    }
    c
}

fn schema_of(columns: &[(&str, DataType)]) -> SchemaRef {
    Arc::new(Schema::new(
        columns
            .iter()
            .map(|(n, t)| Field::new(*n, t.clone(), false))
            .collect::<Vec<_>>(),
    ))
}

fn f64s(v: Vec<f64>) -> ArrayRef {
    Arc::new(Float64Array::from(v))
}

/// The key-value metadata of every part of a table of `kind` (particles,
/// contacts, series): the schema version, the parameters, the protocol,
/// the units and the conventions (docs/schema.md).
pub fn metadata(kind: &str, params: &Params, protocol: &Protocol) -> Vec<(String, String)> {
    vec![
        ("cg.schema".into(), SCHEMA_VERSION.into()),
        ("cg.kind".into(), kind.into()),
        ("cg.config".into(), params.to_json()),
        ("cg.protocol".into(), serde_json::to_string(protocol).expect("serialises")),
        (
            "cg.units".into(),
            serde_json::to_string(
                &cg_model::units::COLUMN_UNITS
                    .iter()
                    .copied()
                    .collect::<std::collections::BTreeMap<_, _>>(),
            )
            .expect("serialises"),
        ),
        (
            "cg.conventions".into(),
            "stress compression positive; tau = -sigma_xy > 0 for shear_rate > 0; velocities in the lab frame; \
             the image above is shifted by +le_offset in x"
                .into(),
        ),
    ]
}

/// The particle snapshot of `state`, rows in id order, velocities in the lab
/// frame whatever the drive.
pub fn particle_batch<D: Drive>(state: &State, drive: &D) -> RecordBatch {
    let p = &state.particles;
    let n = p.len();
    let mut slot = vec![0usize; n];
    for (k, &id) in p.id.iter().enumerate() {
        slot[id as usize] = k;
    }
    let b = state.sim_box;
    let lab: Vec<_> = slot
        .iter()
        .map(|&k| drive.lab_velocity(&b, p.pos[k].y, p.vel[k]))
        .collect();
    let col = |f: &dyn Fn(usize) -> f64| f64s(slot.iter().map(|&k| f(k)).collect());
    let constant = |v: f64| f64s(vec![v; n]);
    let columns: Vec<ArrayRef> = vec![
        Arc::new(Int64Array::from(vec![state.step as i64; n])),
        constant(state.time()),
        constant(state.strain()),
        Arc::new(UInt32Array::from((0..n as u32).collect::<Vec<_>>())),
        col(&|k| p.radius[k]),
        col(&|k| p.pos[k].x),
        col(&|k| p.pos[k].y),
        col(&|k| p.pos[k].z),
        f64s(lab.iter().map(|v| v.x).collect()),
        f64s(lab.iter().map(|v| v.y).collect()),
        f64s(lab.iter().map(|v| v.z).collect()),
        constant(b.lx),
        constant(b.ly),
        constant(b.lz),
        constant(b.offset),
        constant(b.shear_rate),
    ];
    RecordBatch::try_new(schema_of(PARTICLE_COLUMNS), columns).expect("columns match the schema")
}

/// The contact snapshot: one row per touching pair, ids in `i` and `j`.
pub fn contact_batch(state: &State, contacts: &[(usize, usize, PairContact)]) -> RecordBatch {
    let n = contacts.len();
    let id = &state.particles.id;
    let col =
        |f: &dyn Fn(&PairContact) -> f64| f64s(contacts.iter().map(|(_, _, c)| f(c)).collect());
    let columns: Vec<ArrayRef> = vec![
        Arc::new(Int64Array::from(vec![state.step as i64; n])),
        f64s(vec![state.time(); n]),
        f64s(vec![state.strain(); n]),
        Arc::new(UInt32Array::from(
            contacts.iter().map(|c| id[c.0]).collect::<Vec<_>>(),
        )),
        Arc::new(UInt32Array::from(
            contacts.iter().map(|c| id[c.1]).collect::<Vec<_>>(),
        )),
        col(&|c| c.force.x),
        col(&|c| c.force.y),
        col(&|c| c.force.z),
        col(&|c| c.branch.x),
        col(&|c| c.branch.y),
        col(&|c| c.branch.z),
        col(&|c| c.overlap),
    ];
    RecordBatch::try_new(schema_of(CONTACT_COLUMNS), columns).expect("columns match the schema")
}

/// Rows of the time series.
pub fn series_batch(rows: &[SeriesRow]) -> RecordBatch {
    let names = series_columns();
    let col = |f: &dyn Fn(&SeriesRow) -> f64| f64s(rows.iter().map(f).collect());
    let mut columns: Vec<ArrayRef> = vec![
        Arc::new(Int64Array::from(
            rows.iter().map(|r| r.step).collect::<Vec<_>>(),
        )),
        col(&|r| r.time),
        col(&|r| r.strain),
        col(&|r| r.pressure()),
        col(&|r| r.shear_stress()),
        col(&|r| r.temperature),
        col(&|r| r.coordination),
        col(&|r| r.kinetic_energy),
        col(&|r| r.elastic_energy),
        col(&|r| r.max_overlap),
        col(&|r| r.energy.shear_work),
        col(&|r| r.energy.contact_dissipation),
        col(&|r| r.energy.drag_dissipation),
        col(&|r| r.energy.control_work),
        col(&|r| r.phi),
        col(&|r| r.box_y),
        col(&|r| r.shear_rate),
    ];
    for part in 0..3 {
        for k in 0..6 {
            columns.push(col(&|r| match part {
                0 => r.kinetic[k] + r.contact[k],
                1 => r.kinetic[k],
                _ => r.contact[k],
            }));
        }
    }
    let fields: Vec<Field> = names
        .iter()
        .enumerate()
        .map(|(k, n)| {
            Field::new(
                n,
                if k == 0 {
                    DataType::Int64
                } else {
                    DataType::Float64
                },
                false,
            )
        })
        .collect();
    RecordBatch::try_new(Arc::new(Schema::new(fields)), columns).expect("columns match the schema")
}
