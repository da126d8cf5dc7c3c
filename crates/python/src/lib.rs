//! `cgkit._native`: the toolkit's libraries as a Python extension module,
//! the native half of the `cgkit` package (`python/cgkit` wraps it with
//! docstrings, dicts and progress bars).
//!
//! It holds no physics and no analysis of its own: every number comes from
//! the library function the `cg` command line calls for the same request
//! (`cg_fields::io::profile_run` for `cg profile`, `cg_analysis::analyse`
//! for `cg analyse`, `cg_engine::run::start` for `cg run`, ...). Tables
//! cross into Python through the Arrow C data interface, without a copy.
//! What it owns is the boundary: numpy arrays checked before they become a
//! snapshot (a bad one raises `ValueError` naming the argument), library
//! errors raised as `cgkit.CgError` with their one-line message, and Ctrl-C
//! during a run turned into a stop at the last checkpoint.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use arrow_array::RecordBatch;
use arrow_pyarrow::IntoPyArrow;
use cg_engine::run::{self, Control, Progress, RunReport};
use cg_fields::io::{Material, ProfileRequest, profile_batch, profile_run};
use cg_fields::profile::{average, snapshot_profile};
use cg_fields::{Fluctuation, Kernel, KernelKind, ProfileSpec};
use cg_format::read::{ContactSnapshot, Snapshot};
use cg_model::boundary::LeesEdwardsBox;
use cg_model::params::Params;
use glam::DVec3;
use numpy::{PyReadonlyArray1, PyReadonlyArray2};
use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

create_exception!(
    _native,
    CgError,
    PyException,
    "What the cg libraries refuse or fail with: a request that cannot be met (the message says what to \
     change) or a file that cannot be read."
);

/// A library error as a `CgError` with its message.
fn cg_err(e: impl std::fmt::Display) -> PyErr {
    CgError::new_err(e.to_string())
}

/// A table's batches as one `pyarrow.Table`, with the file's metadata
/// (`cg.config`, `cg.units`, ...) on its schema.
fn to_pyarrow(
    py: Python<'_>,
    batches: Vec<RecordBatch>,
    metadata: std::collections::HashMap<String, String>,
    what: &Path,
) -> PyResult<Py<PyAny>> {
    let first = batches
        .first()
        .ok_or_else(|| cg_err(format!("{}: the table holds no rows", what.display())))?;
    // Parquet's own copy of the Arrow schema is the reader's business
    let metadata: std::collections::HashMap<String, String> = metadata
        .into_iter()
        .filter(|(k, _)| !k.starts_with("ARROW:"))
        .collect();
    let schema = Arc::new(first.schema().as_ref().clone().with_metadata(metadata));
    let batches = batches
        .into_iter()
        .map(|b| b.with_schema(schema.clone()))
        .collect::<Result<Vec<_>, _>>()
        .map_err(cg_err)?;
    let table = arrow_pyarrow::Table::try_new(batches, schema).map_err(cg_err)?;
    Ok(table.into_pyarrow(py)?.unbind())
}

/// One batch as a `pyarrow.Table`.
fn batch_to_pyarrow(py: Python<'_>, batch: RecordBatch) -> PyResult<Py<PyAny>> {
    let schema = batch.schema();
    let table = arrow_pyarrow::Table::try_new(vec![batch], schema).map_err(cg_err)?;
    Ok(table.into_pyarrow(py)?.unbind())
}

/// The parameters of the run at `path` (its folder or one of its tables),
/// as the JSON its tables carry; `None` for a table made elsewhere.
#[pyfunction]
fn params_json(path: PathBuf) -> PyResult<Option<String>> {
    let paths = cg_format::open::RunPaths::open(&path).map_err(cg_err)?;
    // the metadata of the newest part, not the table's rows
    let p = cg_format::read::embedded_params(&paths.particles).map_err(cg_err)?;
    Ok(p.map(|p| serde_json::to_string(&p).expect("parameters serialise")))
}

/// One of the run's tables (`particles`, `contacts` or `series`) as a
/// `pyarrow.Table`.
#[pyfunction]
fn read_table(py: Python<'_>, path: PathBuf, which: &str) -> PyResult<Py<PyAny>> {
    let paths = cg_format::open::RunPaths::open(&path).map_err(cg_err)?;
    let file = match which {
        "particles" => paths.particles,
        "contacts" => paths.contacts,
        "series" => paths.series,
        other => {
            return Err(PyValueError::new_err(format!(
                "which={other:?}: give 'particles', 'contacts' or 'series'"
            )));
        }
    };
    let t = py
        .detach(|| cg_format::read::read_table(&file))
        .map_err(cg_err)?;
    to_pyarrow(py, t.batches, t.metadata, &file)
}

/// `cg analyse --json`: the steady-state summary, as JSON.
#[pyfunction]
#[pyo3(signature = (path, from_strain=None, structure=true))]
fn analyse_json(
    py: Python<'_>,
    path: PathBuf,
    from_strain: Option<f64>,
    structure: bool,
) -> PyResult<String> {
    let s = py
        .detach(|| cg_analysis::analyse(&path, from_strain, structure))
        .map_err(cg_err)?;
    Ok(serde_json::to_string(&s).expect("a summary serialises"))
}

/// `cg layers --json`: the structure verdict, as JSON, with the note on
/// the window where the series was too short for the steady rule.
#[pyfunction]
#[pyo3(signature = (path, from_strain=None))]
fn layers_json(
    py: Python<'_>,
    path: PathBuf,
    from_strain: Option<f64>,
) -> PyResult<(String, Option<String>)> {
    let (r, note) = py
        .detach(|| cg_analysis::summary::layers(&path, from_strain))
        .map_err(cg_err)?;
    Ok((
        serde_json::to_string(&r).expect("a report serialises"),
        note,
    ))
}

/// A kernel family from its name.
fn kernel_kind(name: &str) -> PyResult<KernelKind> {
    name.parse()
        .map_err(|e: String| PyValueError::new_err(format!("kernel: {e}")))
}

/// `cg profile`: the coarse-grained profiles of a run, the window's mean
/// first (then each snapshot's with `per_snapshot`), as the table `cg
/// profile` writes.
#[pyfunction]
#[pyo3(signature = (path, kernel="lucy", width=None, points=200, imposed=false, from_strain=None, to_strain=None, density=None, per_snapshot=false, every=None))]
#[allow(clippy::too_many_arguments)]
fn profile(
    py: Python<'_>,
    path: PathBuf,
    kernel: &str,
    width: Option<f64>,
    points: usize,
    imposed: bool,
    from_strain: Option<f64>,
    to_strain: Option<f64>,
    density: Option<f64>,
    per_snapshot: bool,
    every: Option<f64>,
) -> PyResult<Py<PyAny>> {
    let request = ProfileRequest {
        kernel: kernel_kind(kernel)?,
        width,
        points,
        imposed,
        from_strain,
        to_strain,
        density,
        per_snapshot,
        every,
    };
    let r = py.detach(|| profile_run(&path, &request)).map_err(cg_err)?;
    batch_to_pyarrow(py, profile_batch(&r.windows, &r.material))
}

/// The rows of an `(n, 3)` array as vectors, refusing another shape or a
/// value that is not finite, naming the argument.
fn vectors(name: &str, a: &PyReadonlyArray2<'_, f64>, rows: Option<usize>) -> PyResult<Vec<DVec3>> {
    let a = a.as_array();
    let (n, c) = a.dim();
    if c != 3 || rows.is_some_and(|r| r != n) {
        return Err(PyValueError::new_err(format!(
            "{name}: shape ({n}, {c}); give an array of shape ({}, 3)",
            rows.map_or("n".to_string(), |r| r.to_string())
        )));
    }
    let v: Vec<DVec3> = a
        .rows()
        .into_iter()
        .map(|r| DVec3::new(r[0], r[1], r[2]))
        .collect();
    if let Some(k) = v.iter().position(|x| !x.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "{name}: row {k} is {:?}, not finite",
            v[k].to_array()
        )));
    }
    Ok(v)
}

/// Coarse-grain one frame given as arrays, from any code: profiles along y
/// of a Lees-Edwards box `box = (lx, ly, lz)` whose image above is
/// displaced by `offset` in x and moves at `shear_rate * ly`. Positions
/// lie in `[0, L)` on every axis; velocities are lab-frame; `contacts` are
/// pairs of row indices with `forces` the force on the first by the second;
/// their branch vectors (from the second's image to the first) are
/// `branches` where given, else the box's minimum images, the one rule the
/// simulator uses. `diameter` (default: the mean of the diameters) scales
/// the default kernel width and the dimensionless columns. Returns the
/// table `cg profile` writes.
#[pyfunction]
#[pyo3(signature = (positions, velocities, radii, r#box, density, offset=0.0, shear_rate=0.0, contacts=None, forces=None, branches=None, kernel="lucy", width=None, points=200, imposed=false, stiffness=None, diameter=None))]
#[allow(clippy::too_many_arguments)]
fn coarse_grain(
    py: Python<'_>,
    positions: PyReadonlyArray2<'_, f64>,
    velocities: PyReadonlyArray2<'_, f64>,
    radii: PyReadonlyArray1<'_, f64>,
    r#box: PyReadonlyArray1<'_, f64>,
    density: f64,
    offset: f64,
    shear_rate: f64,
    contacts: Option<PyReadonlyArray2<'_, i64>>,
    forces: Option<PyReadonlyArray2<'_, f64>>,
    branches: Option<PyReadonlyArray2<'_, f64>>,
    kernel: &str,
    width: Option<f64>,
    points: usize,
    imposed: bool,
    stiffness: Option<f64>,
    diameter: Option<f64>,
) -> PyResult<Py<PyAny>> {
    let bad = |m: String| Err(PyValueError::new_err(m));
    let sides = r#box.as_array();
    if sides.len() != 3 || !sides.iter().all(|l| l.is_finite() && *l > 0.0) {
        return bad(format!(
            "box: {:?}; give the three sides (lx, ly, lz), each positive and finite",
            sides.to_vec()
        ));
    }
    let sim_box = LeesEdwardsBox {
        lx: sides[0],
        ly: sides[1],
        lz: sides[2],
        offset,
        shear_rate,
    };
    if let Some(k) = stiffness.filter(|k| !(k.is_finite() && *k > 0.0)) {
        return bad(format!(
            "stiffness: {k}; give the contact stiffness, positive (or leave it out)"
        ));
    }
    for (name, v) in [
        ("offset", offset),
        ("shear_rate", shear_rate),
        ("density", density),
    ] {
        if !v.is_finite() {
            return bad(format!("{name}: {v} is not finite"));
        }
    }
    if density <= 0.0 {
        return bad(format!(
            "density: {density}; give the particles' mass density, positive"
        ));
    }
    if offset.abs() > 0.5 * sim_box.lx {
        return bad(format!(
            "offset: {offset}; give the image's displacement folded into [-lx/2, lx/2] (lx = {})",
            sim_box.lx
        ));
    }
    let pos = vectors("positions", &positions, None)?;
    let n = pos.len();
    if n == 0 {
        return bad("positions: no particles".into());
    }
    let vel = vectors("velocities", &velocities, Some(n))?;
    let radius = radii.as_array().to_vec();
    if radius.len() != n {
        return bad(format!("radii: {} values for {n} particles", radius.len()));
    }
    if let Some(k) = radius.iter().position(|r| !(r.is_finite() && *r > 0.0)) {
        return bad(format!(
            "radii: row {k} is {}; radii are positive and finite",
            radius[k]
        ));
    }
    let l = [sim_box.lx, sim_box.ly, sim_box.lz];
    if let Some(k) = pos
        .iter()
        .position(|p| (0..3).any(|a| !(p[a] >= 0.0 && p[a] < l[a])))
    {
        return bad(format!(
            "positions: row {k} is {:?}, outside the box [0, {})x[0, {})x[0, {}): wrap the positions into it",
            pos[k].to_array(),
            l[0],
            l[1],
            l[2]
        ));
    }
    let contacts = match (contacts, forces) {
        (None, None) => None,
        (Some(c), Some(f)) => {
            let c = c.as_array();
            let (m, two) = c.dim();
            if two != 2 {
                return bad(format!(
                    "contacts: shape ({m}, {two}); give pairs of row indices, shape (m, 2)"
                ));
            }
            let force = vectors("forces", &f, Some(m))?;
            let given = branches
                .as_ref()
                .map(|b| vectors("branches", b, Some(m)))
                .transpose()?;
            let (mut i, mut j, mut branch, mut overlap) = (
                Vec::with_capacity(m),
                Vec::with_capacity(m),
                Vec::with_capacity(m),
                Vec::with_capacity(m),
            );
            for (k, pair) in c.rows().into_iter().enumerate() {
                let (a, b) = (pair[0], pair[1]);
                if !(0..n as i64).contains(&a) || !(0..n as i64).contains(&b) || a == b {
                    return bad(format!(
                        "contacts: row {k} is ({a}, {b}); give two different row indices of positions, 0 to {}",
                        n - 1
                    ));
                }
                let (a, b) = (a as usize, b as usize);
                let d = given
                    .as_ref()
                    .map_or_else(|| sim_box.minimum_image(pos[a] - pos[b]).d, |g| g[k]);
                i.push(a as u32);
                j.push(b as u32);
                branch.push(d);
                overlap.push(radius[a] + radius[b] - d.length());
            }
            Some(ContactSnapshot {
                step: 0,
                i,
                j,
                force,
                branch,
                overlap,
            })
        }
        _ => return bad("contacts and forces: give both or neither".into()),
    };
    if contacts.is_none() && branches.is_some() {
        return bad("branches: given without contacts and forces".into());
    }
    let snap = Snapshot {
        step: 0,
        time: 0.0,
        strain: 0.0,
        sim_box,
        id: (0..n as u32).collect(),
        radius,
        pos,
        vel,
    };
    let mean_diameter = diameter.unwrap_or(2.0 * snap.radius.iter().sum::<f64>() / n as f64);
    if !(mean_diameter.is_finite() && mean_diameter > 0.0) {
        return bad(format!(
            "diameter: {mean_diameter}; give the mean diameter, positive"
        ));
    }
    let spec = ProfileSpec {
        kernel: Kernel::new(kernel_kind(kernel)?, width.unwrap_or(0.5 * mean_diameter)),
        points,
        fluctuation: if imposed {
            Fluctuation::Imposed
        } else {
            Fluctuation::Local
        },
    };
    // the profile and its mean: a few dozen columns of `points` rows each,
    // as `cg profile` counts them
    cg_model::limits::check_memory(points as f64 * 40.0 * 8.0 * 2.0, "points", points)
        .map_err(cg_err)?;
    let material = Material {
        density,
        diameter: mean_diameter,
        stiffness: stiffness.unwrap_or(f64::NAN),
    };
    // a window of one snapshot, as `cg profile` makes of a one-snapshot
    // window: the same operations, so the same numbers to the last bit
    let p = py
        .detach(|| average(&[snapshot_profile(&spec, &snap, contacts.as_ref(), density)?]))
        .map_err(cg_err)?;
    batch_to_pyarrow(py, profile_batch(&[p], &material))
}

/// Refuse an empty folder name (it would be the current folder) for the
/// argument `name`.
fn folder_arg(name: &str, dir: &Path) -> PyResult<()> {
    if dir.as_os_str().is_empty() {
        return Err(PyValueError::new_err(format!(
            "{name}: an empty path; give the run's folder"
        )));
    }
    Ok(())
}

/// Refuse a thread count far past the cores (as `cg run` does), and warn
/// of one past them.
fn threads_arg(py: Python<'_>, threads: usize) -> PyResult<()> {
    let warning = cg_engine::threads::check_threads(threads).map_err(cg_err)?;
    if let Some(w) = warning {
        PyErr::warn(
            py,
            &py.get_type::<pyo3::exceptions::PyRuntimeWarning>(),
            &std::ffi::CString::new(w).expect("no NUL in the message"),
            1,
        )?;
    }
    Ok(())
}

/// What a run's report says, as a dict.
fn report(py: Python<'_>, r: &RunReport) -> PyResult<Py<PyAny>> {
    let d = PyDict::new(py);
    d.set_item("dir", r.dir.to_string_lossy())?;
    d.set_item("finished", r.finished)?;
    d.set_item("n", r.n)?;
    d.set_item("steps", r.steps)?;
    d.set_item("strain", r.strain)?;
    d.set_item("wall_s", r.wall.as_secs_f64())?;
    // a run that had nothing left to do took no steps
    d.set_item(
        "ns_per_particle_step",
        (r.steps > 0).then(|| 1e9 / r.particle_steps_per_second()),
    )?;
    d.set_item("notes", r.notes.clone())?;
    Ok(d.into_any().unbind())
}

/// Run `f` (a start or a resume) without the GIL, reporting progress to
/// `progress(phase, fraction, strain, strain_total)` where given, and
/// stopping at the last checkpoint on Ctrl-C (SIGINT) or when the callback
/// raises: the exception (KeyboardInterrupt for Ctrl-C) is raised once the
/// run has stopped.
///
/// The run's driver reports from one of its own threads, where Python
/// does not run signal handlers; so SIGINT also sets a flag of ours (the
/// interpreter's own handler still runs, and raises on the main thread).
fn supervised(
    py: Python<'_>,
    progress: Option<Py<PyAny>>,
    f: impl FnOnce(&mut run::Monitor<'_>) -> Result<RunReport, cg_engine::EngineError> + Send,
) -> PyResult<Py<PyAny>> {
    let interrupted = Arc::new(AtomicBool::new(false));
    let hook = signal_hook::flag::register(signal_hook::consts::SIGINT, interrupted.clone())
        .map_err(|e| cg_err(format!("cannot watch for Ctrl-C: {e}")))?;
    let mut raised: Option<PyErr> = None;
    let result = py.detach(|| {
        let mut monitor = |p: &Progress| {
            // a stop asked for while preparing is answered at the first
            // checkpoint; until then the callback that raised is not called
            // again, so its first exception is the one raised
            if interrupted.load(Ordering::Relaxed) || raised.is_some() {
                return Control::Stop;
            }
            let Some(cb) = progress.as_ref() else {
                return Control::Continue;
            };
            Python::attach(|py| {
                match cb.call1(py, (p.phase.as_str(), p.fraction, p.strain, p.strain_total)) {
                    Ok(_) if !interrupted.load(Ordering::Relaxed) => Control::Continue,
                    Ok(_) => Control::Stop,
                    Err(e) => {
                        raised = Some(e);
                        Control::Stop
                    }
                }
            })
        };
        f(&mut monitor)
    });
    signal_hook::low_level::unregister(hook);
    let r = result.map_err(cg_err)?;
    if let Some(e) = raised {
        return Err(e);
    }
    if interrupted.load(Ordering::Relaxed) {
        // the interpreter's own handler ran too: its bare KeyboardInterrupt
        // gives way to one that says where the run stopped
        let _ = py.check_signals();
        return Err(pyo3::exceptions::PyKeyboardInterrupt::new_err(format!(
            "stopped at strain {:.4}; cgkit.resume({:?}) goes on from its last checkpoint",
            r.strain,
            r.dir.display()
        )));
    }
    report(py, &r)
}

/// `cg run`: a run of the parameters in `config` (TOML text, the sections
/// of `data/paper.toml`) into the new folder `out`, on `threads` threads
/// (0: every core).
#[pyfunction]
#[pyo3(signature = (config, out, threads=0, progress=None))]
fn run_toml(
    py: Python<'_>,
    config: &str,
    out: PathBuf,
    threads: usize,
    progress: Option<Py<PyAny>>,
) -> PyResult<Py<PyAny>> {
    folder_arg("out", &out)?;
    threads_arg(py, threads)?;
    let params = Params::from_toml(config).map_err(cg_err)?;
    cg_format::folder::refuse_run_file(&out).map_err(cg_err)?;
    supervised(py, progress, |m| run::start(&params, &out, threads, m))
}

/// `cg run --resume`: continue the run in `dir` from its last checkpoint,
/// to its own strain or to `strain`.
#[pyfunction]
#[pyo3(signature = (dir, threads=0, strain=None, progress=None))]
fn resume(
    py: Python<'_>,
    dir: PathBuf,
    threads: usize,
    strain: Option<f64>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Py<PyAny>> {
    folder_arg("dir", &dir)?;
    threads_arg(py, threads)?;
    supervised(py, progress, |m| run::resume(&dir, threads, strain, m))
}

/// A frame name as the import functions take it.
fn import_frame(name: &str) -> PyResult<cg_engine::import::Frame> {
    match name {
        "lower" => Ok(cg_engine::import::Frame::Lower),
        "centre" | "center" => Ok(cg_engine::import::Frame::Centre),
        other => Err(PyValueError::new_err(format!(
            "frame={other:?}: give 'lower' (the lower boundary at rest, LAMMPS's) or 'centre' (the box centre, cg's and MercuryDPM's)"
        ))),
    }
}

/// The import's account as a dict.
fn import_report(py: Python<'_>, i: &cg_engine::import::source::Import) -> PyResult<Py<PyAny>> {
    let d = PyDict::new(py);
    d.set_item("frames", i.written.frames)?;
    d.set_item("n", i.written.n)?;
    d.set_item("phi", i.written.phi)?;
    d.set_item("strain", i.written.strain)?;
    d.set_item("notes", i.written.notes.clone())?;
    d.set_item(
        "contacts",
        i.contacts
            .as_ref()
            .map(|c| c.to_string_lossy().into_owned()),
    )?;
    Ok(d.into_any().unbind())
}

/// `cg import lammps`: a LAMMPS text dump (and its `dump local` of the
/// contacts) as the run folder `out`, under the parameters of `config`
/// (TOML text; empty for the defaults).
#[pyfunction]
#[pyo3(signature = (dump, out, config, contacts=None, contact_columns=None, dt=None, frame="lower"))]
#[allow(clippy::too_many_arguments)]
fn import_lammps(
    py: Python<'_>,
    dump: PathBuf,
    out: PathBuf,
    config: &str,
    contacts: Option<PathBuf>,
    contact_columns: Option<Vec<String>>,
    dt: Option<f64>,
    frame: &str,
) -> PyResult<Py<PyAny>> {
    folder_arg("out", &out)?;
    let params = Params::from_toml(config)
        .and_then(|p| p.validate())
        .map_err(cg_err)?;
    let frame = import_frame(frame)?;
    let done = py
        .detach(|| {
            cg_engine::import::source::lammps(
                &dump,
                contacts.as_deref(),
                contact_columns.as_deref(),
                &params,
                dt,
                frame,
                &out,
            )
        })
        .map_err(cg_err)?;
    import_report(py, &done)
}

/// `cg import mercury`: a MercuryDPM run NAME (NAME.data, with NAME.fstat
/// and NAME.restart where they are) as the run folder `out`. `rate` is the
/// shear rate where the files do not give it (a .restart's is the run's).
#[pyfunction]
#[pyo3(signature = (name, out, config, rate=None, dt=None, frame="centre"))]
fn import_mercury(
    py: Python<'_>,
    name: PathBuf,
    out: PathBuf,
    config: &str,
    rate: Option<f64>,
    dt: Option<f64>,
    frame: &str,
) -> PyResult<Py<PyAny>> {
    folder_arg("out", &out)?;
    let mut params = Params::from_toml(config).map_err(cg_err)?;
    if let Some(r) = rate {
        params.shear.rate = r;
    }
    let params = params.validate().map_err(cg_err)?;
    let frame = import_frame(frame)?;
    let done = py
        .detach(|| cg_engine::import::source::mercury(&name, &params, rate, dt, frame, &out))
        .map_err(cg_err)?;
    import_report(py, &done)
}

/// The module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("CgError", m.py().get_type::<CgError>())?;
    m.add_function(wrap_pyfunction!(params_json, m)?)?;
    m.add_function(wrap_pyfunction!(read_table, m)?)?;
    m.add_function(wrap_pyfunction!(analyse_json, m)?)?;
    m.add_function(wrap_pyfunction!(layers_json, m)?)?;
    m.add_function(wrap_pyfunction!(profile, m)?)?;
    m.add_function(wrap_pyfunction!(coarse_grain, m)?)?;
    m.add_function(wrap_pyfunction!(run_toml, m)?)?;
    m.add_function(wrap_pyfunction!(resume, m)?)?;
    m.add_function(wrap_pyfunction!(import_lammps, m)?)?;
    m.add_function(wrap_pyfunction!(import_mercury, m)?)?;
    Ok(())
}
