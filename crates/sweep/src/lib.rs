//! Sweeps: the cartesian product of volume fractions, shear rates, seeds and
//! drives over a base configuration, one run folder per point, and the
//! manifest that records them so the same sweep can be resumed, inspected
//! or farmed out to a cluster.
//!
//! A sweep file is a run configuration (the sections of `data/paper.toml`,
//! all optional) plus a `[sweep]` section:
//!
//! ```toml
//! [sweep]
//! phi = [0.55, 0.62]            # required, non-empty
//! rate = [1e-3, 1e-2, 0.1]      # required, non-empty
//! seed = [1, 2]                 # optional (default: system.seed)
//! drive = ["boundary"]          # optional: boundary, affine
//! background_drag = [0.0, 216] # optional: drag coefficients C (mass/time), under every drive
//! pressure = [5.0, 50.0]        # optional: imposed pressures (stress units); phi is then where each starts
//! shear_stress = [0.5, 1.0]     # optional: imposed shear stresses (stress units); rate is then where each starts
//! strain = 10.0                 # optional (default: shear.strain)
//! strain_by_rate = [[1.0, 15.0]]  # optional: from rate 1 on, 15 strain units
//! longer = [{ phi = 0.55, rate = 1e-3, strain = 40.0 }]  # optional: these runs (of one seed with `seed = 2`) go further
//! chain = true                  # optional: each point starts from the last state of the one before
//! ```
//!
//! A chained sweep (`chain = true`) is an up- or down-sweep: its one axis
//! with more than one value (rate, shear stress, pressure, drive or drag)
//! is followed in the order given, values may repeat (`shear_stress =
//! [0.01, 0.02, 0.04, 0.02, 0.01]` goes up and comes back), and each point
//! after the first continues from the last checkpoint of the one before it
//! (`prepare.from = "../<that point>"`). Its points run one at a time, in
//! order; their names begin with their place (`k00_`, `k01_`, ...).
//!
//! The model lives here, beside the run folders it is made of: what a sweep
//! is ([`parse`]), its folder ([`create`], [`open`]), where each point stands
//! ([`liveness`]), what one task does ([`run_point`]) and the cluster's
//! scripts ([`slurm`]). Running tasks as processes, progress and printing
//! are the command line's.

pub mod error;
pub mod liveness;
pub mod paper;
pub mod slurm;

pub use error::SweepError;

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use cg_engine::run::{self, Monitor, RunReport};
use cg_format::FormatError;
use cg_format::files;
use cg_model::ModelError;
use cg_model::params::{Control, DriveKind, Params};
use liveness::{HEARTBEAT, Marker, PointState, RUNNING, heartbeat, state};

/// The `[sweep]` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// Volume fractions.
    pub phi: Vec<f64>,
    /// Shear rates.
    pub rate: Vec<f64>,
    /// Seeds (default: the base configuration's).
    #[serde(default)]
    pub seed: Vec<u64>,
    /// Drives (default: the base configuration's).
    #[serde(default)]
    pub drive: Vec<DriveKind>,
    /// Background drag coefficients, mass/time (default: the base's).
    #[serde(default)]
    pub background_drag: Vec<f64>,
    /// Imposed pressures, stress units (default: the base's control): each
    /// point holds its pressure with the box height, starting from its phi.
    #[serde(default)]
    pub pressure: Vec<f64>,
    /// Imposed shear stresses, stress units (default: the base's): each
    /// point holds its stress with the shear rate, starting from its rate.
    #[serde(default)]
    pub shear_stress: Vec<f64>,
    /// Total strain of every run (default: the base's).
    #[serde(default)]
    pub strain: Option<f64>,
    /// `[min_rate, strain]` pairs: runs at or above `min_rate` use `strain`
    /// (the last matching pair wins).
    #[serde(default)]
    pub strain_by_rate: Vec<[f64; 2]>,
    /// Runs that go further than `strain` and `strain_by_rate` say: each
    /// entry's phi and rate (and seed, where given) pick them. How a rule
    /// such as `cg paper run`'s steady-state rule extends some runs of a
    /// sweep and not the others, in the sweep file where it can be read.
    #[serde(default)]
    pub longer: Vec<Longer>,
    /// Whether each point starts from the last state of the one before
    /// (an up- or down-sweep along the one axis that varies). Default false.
    #[serde(default)]
    pub chain: bool,
}

/// Runs of a sweep given a longer strain (`[sweep] longer`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Longer {
    /// The runs' volume fraction.
    pub phi: f64,
    /// Their shear rate, 1/time units.
    pub rate: f64,
    /// Their seed (default: every seed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// Their total strain.
    pub strain: f64,
}

impl Longer {
    fn picks(&self, p: &Params) -> bool {
        p.system.phi == self.phi
            && p.shear.rate == self.rate
            && self.seed.is_none_or(|s| s == p.system.seed)
    }
}

/// One point of a sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Point {
    /// Folder name inside the sweep folder.
    pub name: String,
    /// The run's full parameters.
    pub params: Params,
    /// In a chained sweep, the point this one starts from (its
    /// `prepare.from`): it must be finished before this one starts.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub after: Option<usize>,
}

/// What a sweep folder records about itself (`sweep.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// The sweep file as given.
    pub config: String,
    /// Every point, in task order.
    pub points: Vec<Point>,
}

pub use cg_format::files::sweep::{LOG, MANIFEST, SUMMARY};

/// The most points a sweep may have unless asked for more
/// (`max_points`): a manifest costs about a kilobyte a point, the paper's
/// Table 2 is 91.
pub const MAX_POINTS: usize = 10_000;

/// Parse a sweep file into its points, refusing more than `max_points`
/// before any is made.
pub fn parse(text: &str, origin: &Path, max_points: usize) -> Result<Vec<Point>, SweepError> {
    let bad = |m: String| ModelError::Config(format!("{}: {m}", origin.display()));
    let mut table: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| bad(cg_model::excerpt::toml_error(text, &e)))?;
    let sweep = table
        .remove("sweep")
        .ok_or_else(|| bad("no [sweep] section (see data/demo.toml)".into()))?;
    let spec: SweepSpec = sweep.try_into().map_err(|e: toml::de::Error| {
        bad(format!(
            "[sweep]: {}",
            e.to_string().trim().replace('\n', " ")
        ))
    })?;
    if let Some(l) = spec
        .longer
        .iter()
        .find(|l| !(l.strain.is_finite() && l.strain > 0.0))
    {
        return Err(bad(format!(
            "[sweep] longer: strain {} for phi {}, rate {}: give a positive strain",
            l.strain, l.phi, l.rate
        ))
        .into());
    }
    let base =
        Params::from_toml(&toml::to_string(&table).expect("a table serialises")).map_err(|e| {
            match e {
                ModelError::Config(what) => bad(what),
                other => bad(other.to_string()),
            }
        })?;
    for (key, empty) in [("phi", spec.phi.is_empty()), ("rate", spec.rate.is_empty())] {
        if empty {
            return Err(bad(format!(
                "[sweep] {key} is an empty list: give at least one value"
            ))
            .into());
        }
    }
    let seeds = if spec.seed.is_empty() {
        vec![base.system.seed]
    } else {
        spec.seed.clone()
    };
    let drives = if spec.drive.is_empty() {
        vec![base.shear.drive]
    } else {
        spec.drive.clone()
    };
    let drags = if spec.background_drag.is_empty() {
        vec![base.shear.background_drag]
    } else {
        spec.background_drag.clone()
    };
    // None: the base's control, whatever it is
    let pressures: Vec<Option<f64>> = if spec.pressure.is_empty() {
        vec![None]
    } else {
        spec.pressure.iter().copied().map(Some).collect()
    };
    let stresses = if spec.shear_stress.is_empty() {
        vec![base.shear.shear_stress]
    } else {
        spec.shear_stress.clone()
    };
    let count = [
        spec.phi.len(),
        spec.rate.len(),
        seeds.len(),
        drives.len(),
        drags.len(),
        pressures.len(),
        stresses.len(),
    ]
    .iter()
    .try_fold(1usize, |a, &b| a.checked_mul(b));
    if count.is_none_or(|c| c > max_points) {
        return Err(bad(format!(
            "[sweep] makes {} points, more than the {max_points} allowed: split the sweep, or raise the \
             limit with --max-points",
            count.map_or_else(|| "too many".to_string(), |c| c.to_string())
        )).into());
    }
    let mut points = Vec::new();
    for &phi in &spec.phi {
        for &rate in &spec.rate {
            for &seed in &seeds {
                for &drive in &drives {
                    for ((&drag, &pressure), &stress) in drags
                        .iter()
                        .flat_map(|d| pressures.iter().map(move |p| (d, p)))
                        .flat_map(|dp| stresses.iter().map(move |s| (dp, s)))
                    {
                        let mut p = base.clone();
                        p.system.phi = phi;
                        p.shear.rate = rate;
                        p.system.seed = seed;
                        p.shear.drive = drive;
                        p.shear.background_drag = drag;
                        if let Some(target) = pressure {
                            p.shear.control = Control::Pressure;
                            p.shear.pressure = target;
                        }
                        p.shear.shear_stress = stress;
                        if let Some(s) = spec.strain {
                            p.shear.strain = s;
                        }
                        for &[min_rate, strain] in &spec.strain_by_rate {
                            if rate >= min_rate {
                                p.shear.strain = strain;
                            }
                        }
                        if let Some(l) = spec.longer.iter().rfind(|l| l.picks(&p)) {
                            if l.strain < p.shear.strain {
                                return Err(bad(format!(
                                    "[sweep] longer: strain {} for phi {phi}, rate {rate} is below the {} \
                                     the sweep gives it: longer entries only lengthen runs",
                                    l.strain, p.shear.strain
                                ))
                                .into());
                            }
                            p.shear.strain = l.strain;
                        }
                        p.validate()
                            .map_err(|e| bad(format!("point phi {phi}, rate {rate}: {e}")))?;
                        let name = point_name(&p, drives.len() > 1, drags.len() > 1);
                        debug_assert!(plain_name(&name), "{name}");
                        points.push(Point {
                            name,
                            params: p,
                            after: None,
                        });
                    }
                }
            }
        }
    }
    if spec.chain {
        chain(
            &mut points,
            &spec,
            [
                seeds.len(),
                pressures.len(),
                stresses.len(),
                drives.len(),
                drags.len(),
            ],
        )
        .map_err(bad)?;
    }
    if let Some(l) = spec
        .longer
        .iter()
        .find(|l| !points.iter().any(|p| l.picks(&p.params)))
    {
        return Err(bad(format!(
            "[sweep] longer: phi {}, rate {}{} picks no point of the sweep: give a phi, rate (and seed) \
             it lists",
            l.phi,
            l.rate,
            l.seed.map_or_else(String::new, |s| format!(", seed {s}"))
        ))
        .into());
    }
    let mut names: Vec<&str> = points.iter().map(|p| p.name.as_str()).collect();
    names.sort_unstable();
    names.dedup();
    if names.len() != points.len() {
        return Err(bad("[sweep] lists a value twice".into()).into());
    }
    Ok(points)
}

/// Make `points` a chain: each after the first starts from the one before.
/// `lens` are the lengths of the seed, pressure, shear stress, drive and
/// drag axes.
fn chain(points: &mut [Point], spec: &SweepSpec, lens: [usize; 5]) -> Result<(), String> {
    if spec.phi.len() > 1 || lens[0] > 1 {
        return Err(
            "[sweep] chain = true cannot follow phi or seed: a run continues only from a run of its own \
             particles ([system]); chain along rate, shear_stress, pressure, drive or background_drag"
                .into(),
        );
    }
    let varying = [spec.rate.len(), lens[1], lens[2], lens[3], lens[4]]
        .iter()
        .filter(|&&n| n > 1)
        .count();
    if varying > 1 {
        return Err(
            "[sweep] chain = true follows one axis: give more than one value to only one of rate, \
             shear_stress, pressure, drive and background_drag"
                .into(),
        );
    }
    let width = (points.len().saturating_sub(1)).to_string().len().max(2);
    for (k, p) in points.iter_mut().enumerate() {
        p.name = format!("k{k:0width$}_{}", p.name);
    }
    for k in 1..points.len() {
        let before = format!("../{}", points[k - 1].name);
        points[k].params.prepare.from = Some(before);
        points[k].after = Some(k - 1);
    }
    Ok(())
}

/// A run folder name that sorts by phi, then rate.
fn point_name(p: &Params, with_drive: bool, with_drag: bool) -> String {
    let mut name = format!(
        "phi{:.3}_rate{:e}_seed{}",
        p.system.phi, p.shear.rate, p.system.seed
    )
    .replace("e-", "em");
    if with_drive {
        name.push_str(&format!("_{:?}", p.shear.drive).to_lowercase());
    }
    if with_drag {
        name.push_str(&format!("_drag{}", p.shear.background_drag));
    }
    if p.shear.control == Control::Pressure {
        name.push_str(&format!("_p{:e}", p.shear.pressure).replace("e-", "em"));
    }
    if p.shear.shear_stress > 0.0 {
        name.push_str(&format!("_tau{:e}", p.shear.shear_stress).replace("e-", "em"));
    }
    name
}

/// Whether `name` can name a folder inside the sweep folder and nothing
/// else: one plain, visible path component.
fn plain_name(name: &str) -> bool {
    !name.is_empty()
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.' | '+'))
}

/// Create (or reopen, if it holds the same sweep) the sweep folder `dir`,
/// with at most `max_points` points. The same sweep file with some runs'
/// strain raised reopens it too: those runs are extended.
pub fn create(config: &Path, dir: &Path, max_points: usize) -> Result<Manifest, SweepError> {
    let text =
        cg_format::atomic::read_text(config, cg_format::atomic::MAX_TEXT)?.map_err(|_| {
            ModelError::Config(format!(
                "{}: not a text file (a sweep file is TOML, UTF-8 text)",
                config.display()
            ))
        })?;
    let points = parse(&text, config, max_points)?;
    let manifest = Manifest {
        config: text,
        points,
    };
    let path = dir.join(MANIFEST);
    if cg_format::files::holds_a_run(dir) {
        return Err(FormatError::Output {
            path: dir.to_path_buf(),
            message: "holds a run: a sweep needs a folder of its own (--out)".into(),
        }
        .into());
    }
    if path.exists() {
        let old = open(dir)?;
        if old.points == manifest.points {
            return Ok(old);
        }
        if !longer_runs_of(&old, &manifest) {
            return Err(FormatError::Output {
                path: dir.to_path_buf(),
                message: format!(
                    "already holds a different sweep; choose another --out, or rerun `cg sweep {}` to continue it \
                     (a sweep file may only add strain to the runs of the sweep it started, and not to a \
                     chain's)",
                    dir.display()
                ),
            }.into());
        }
    }
    std::fs::create_dir_all(dir).map_err(|e| FormatError::io(dir, e))?;
    cg_format::atomic::write(
        &path,
        serde_json::to_string_pretty(&manifest)
            .expect("serialises")
            .as_bytes(),
    )?;
    Ok(manifest)
}

/// Whether `new` is `old` with some runs' strain raised and nothing else
/// changed. A chain's runs cannot be extended: the later ones started from
/// the earlier ones' ends.
fn longer_runs_of(old: &Manifest, new: &Manifest) -> bool {
    old.points.len() == new.points.len()
        && old.points.iter().all(|p| p.after.is_none())
        && old.points.iter().zip(&new.points).all(|(a, b)| {
            let mut same = b.params.clone();
            same.shear.strain = a.params.shear.strain;
            a.name == b.name && a.params == same && b.params.shear.strain >= a.params.shear.strain
        })
}

/// Open an existing sweep folder.
pub fn open(dir: &Path) -> Result<Manifest, SweepError> {
    let path = dir.join(MANIFEST);
    if std::fs::symlink_metadata(&path).is_err() {
        return Err(FormatError::Output {
            path: dir.to_path_buf(),
            message: format!(
                "not a sweep folder (no {MANIFEST}); start one with `cg sweep CONFIG.toml --out DIR`"
            ),
        }.into());
    }
    let text = cg_format::atomic::read_text(&path, cg_format::atomic::MAX_MANIFEST)?
        .map_err(|_| FormatError::format(&path, "damaged manifest: not text"))?;
    let m: Manifest = serde_json::from_str(&text).map_err(|e| FormatError::Format {
        path: path.clone(),
        message: format!("damaged manifest: {e}"),
    })?;
    // the manifest is data: its points (their folder names above all) must
    // be what its own sweep file makes, or a name could point anywhere
    let bad = |message: String| FormatError::Format {
        path: path.clone(),
        message: format!(
            "{message}: the manifest was damaged or edited; start the sweep in a new folder"
        ),
    };
    if let Some(p) = m.points.iter().find(|p| !plain_name(&p.name)) {
        return Err(bad(format!(
            "point name {} is not a plain folder name",
            cg_model::excerpt::quote(&p.name)
        ))
        .into());
    }
    let made = parse(&m.config, &path, MAX_POINTS.max(m.points.len()))
        .map_err(|e| bad(format!("its sweep file is refused now ({e})")))?;
    if let Some(k) = (0..m.points.len().max(made.len())).find(|&k| m.points.get(k) != made.get(k)) {
        return Err(bad(format!(
            "point {k} ({}) is not what the manifest's own sweep file makes",
            m.points.get(k).map_or_else(
                || "missing".to_string(),
                |p| cg_model::excerpt::quote(&p.name)
            )
        ))
        .into());
    }
    Ok(m)
}

/// The sweep at `path`: a sweep folder to continue (`out` must then be
/// `None`), or a sweep file to start, or continue, in the folder `out`.
/// Returns the sweep folder and its manifest.
pub fn open_or_create(
    path: &Path,
    out: Option<&Path>,
    max_points: usize,
) -> Result<(PathBuf, Manifest), SweepError> {
    let refuse = |message: &str| FormatError::Output {
        path: path.to_path_buf(),
        message: message.into(),
    };
    if path.join(MANIFEST).exists() {
        if out.is_some() {
            return Err(refuse(
                "already a sweep folder; continue it without an output folder (drop --out)",
            )
            .into());
        }
        Ok((path.to_path_buf(), open(path)?))
    } else if path.is_file() {
        let dir = out
            .ok_or_else(|| refuse("a new sweep needs an output folder for its runs (--out DIR)"))?;
        Ok((dir.to_path_buf(), create(path, dir, max_points)?))
    } else {
        Err(refuse("neither a sweep file nor a sweep folder").into())
    }
}

/// The folder of a point.
pub fn run_dir(dir: &Path, point: &Point) -> PathBuf {
    dir.join(&point.name)
}

/// The points of `m` whose state satisfies `which`, by index.
pub fn points_where(dir: &Path, m: &Manifest, which: impl Fn(PointState) -> bool) -> Vec<usize> {
    (0..m.points.len())
        .filter(|&k| which(state(dir, &m.points[k]).0))
        .collect()
}

/// Run (or resume) point `k` of the sweep in `dir` in this process, on
/// `threads` threads: what a local job or a Slurm array task does. A
/// finished point is left alone (`Ok(None)`); one that a live task is on is
/// refused. While it runs the point carries this process's marker
/// ([`liveness::RUNNING`]), its heartbeat refreshed from the progress
/// reports that `monitor` also receives. A run that `monitor` stopped
/// comes back as `Some` report with `finished == false`: it resumes from
/// its last checkpoint next time.
pub fn run_point(
    dir: &Path,
    m: &Manifest,
    k: usize,
    threads: usize,
    monitor: &mut Monitor<'_>,
) -> Result<Option<RunReport>, SweepError> {
    let p = m.points.get(k).ok_or_else(|| FormatError::Output {
        path: dir.to_path_buf(),
        message: format!(
            "task {k} does not exist: the sweep has {} points (0 to {})",
            m.points.len(),
            m.points.len().saturating_sub(1)
        ),
    })?;
    let rd = run_dir(dir, p);
    match state(dir, p).0 {
        PointState::Finished => return Ok(None),
        PointState::Running => {
            return Err(FormatError::Output {
                path: rd,
                message: "is being run by another process".into(),
            }
            .into());
        }
        PointState::Foreign => {
            return Err(FormatError::Output {
                path: rd,
                message: "holds another run than this point's (other parameters), or is not a folder: move it \
                          out of the sweep folder to run the point"
                    .into(),
            }.into());
        }
        PointState::Damaged => {
            return Err(FormatError::Output {
                path: rd,
                message: "is unfinished and its checkpoint.bin cannot be read or is gone, so it cannot go on: \
                          `cg check` it, then move it out of the sweep folder to run the point again"
                    .into(),
            }
            .into());
        }
        _ => {}
    }
    // before anything is written: a refused point leaves no trace
    if let Some(before) = p.after.filter(|_| !rd.join(files::CHECKPOINT).exists()) {
        let q = &m.points[before];
        let st = state(dir, q).0;
        if st != PointState::Finished {
            return Err(FormatError::Output {
                path: rd,
                message: format!(
                    "starts from the end of point {before} ({}), which is {}: a chain runs in order \
                     (`cg sweep {}` does)",
                    q.name,
                    st.label(),
                    dir.display()
                ),
            }
            .into());
        }
    }
    std::fs::create_dir_all(&rd).map_err(|e| FormatError::io(&rd, e))?;
    let marker = rd.join(RUNNING);
    cg_format::atomic::write(&marker, Marker::text().as_bytes())?;
    let mut beat = std::time::Instant::now();
    let mut beating = |progress: &run::Progress| {
        heartbeat(&marker, &mut beat, HEARTBEAT);
        monitor(progress)
    };
    let result = if rd.join(files::CHECKPOINT).exists() {
        run::resume(&rd, threads, Some(p.params.shear.strain), &mut beating)
    } else {
        // killed before its first checkpoint (during preparation): nothing
        // in it can be used, so start it again
        for f in [files::CONFIG, files::STATUS] {
            let _ = std::fs::remove_file(rd.join(f));
        }
        run::start(&p.params, &rd, threads, &mut beating)
    };
    let _ = std::fs::remove_file(&marker);
    Ok(result.map(Some)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_product_of_the_lists() {
        let text = "[system]\nn = 500\n[sweep]\nphi = [0.55, 0.6]\nrate = [0.01, 1.0]\nseed = [1, 2]\nstrain = 5\nstrain_by_rate = [[1.0, 12.0]]\n";
        let pts = parse(text, Path::new("s.toml"), MAX_POINTS).unwrap();
        assert_eq!(pts.len(), 8);
        assert!(pts.iter().all(|p| p.params.system.n == 500));
        let fast = pts.iter().find(|p| p.params.shear.rate == 1.0).unwrap();
        assert_eq!(fast.params.shear.strain, 12.0);
        let slow = pts.iter().find(|p| p.params.shear.rate == 0.01).unwrap();
        assert_eq!(slow.params.shear.strain, 5.0);
        assert_eq!(slow.name, "phi0.550_rate1em2_seed1");
    }

    /// `longer` entries extend the runs they pick (one seed, or every
    /// seed), leave the others, and one that picks nothing is refused.
    #[test]
    fn longer_entries_extend_the_runs_they_pick() {
        let base = "[sweep]\nphi = [0.55, 0.6]\nrate = [0.01, 1.0]\nseed = [1, 2]\nstrain = 5\n";
        let text = format!(
            "{base}longer = [{{ phi = 0.55, rate = 0.01, seed = 2, strain = 20.0 }}, {{ phi = 0.6, rate = 1.0, strain = 9.0 }}]\n"
        );
        let pts = parse(&text, Path::new("s.toml"), MAX_POINTS).unwrap();
        let strain = |name: &str| {
            pts.iter()
                .find(|p| p.name == name)
                .unwrap()
                .params
                .shear
                .strain
        };
        assert_eq!(strain("phi0.550_rate1em2_seed2"), 20.0);
        assert_eq!(strain("phi0.550_rate1em2_seed1"), 5.0);
        assert_eq!(strain("phi0.600_rate1e0_seed1"), 9.0);
        assert_eq!(strain("phi0.600_rate1e0_seed2"), 9.0);
        assert_eq!(strain("phi0.550_rate1e0_seed1"), 5.0);
        // a sweep folder made without them reopens with them: those runs
        // are extended
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("s.toml");
        std::fs::write(&file, base).unwrap();
        create(&file, &dir.path().join("out"), MAX_POINTS).unwrap();
        std::fs::write(&file, &text).unwrap();
        let m = create(&file, &dir.path().join("out"), MAX_POINTS).unwrap();
        assert_eq!(m.points, pts);
        let e = parse(
            &format!("{base}longer = [{{ phi = 0.58, rate = 0.01, strain = 9.0 }}]\n"),
            Path::new("s.toml"),
            MAX_POINTS,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("phi 0.58, rate 0.01 picks no point"), "{e}");
        for (entry, says) in [
            ("{ phi = 0.55, rate = 0.01, strain = 2.0 }", "only lengthen"),
            (
                "{ phi = 0.55, rate = 0.01, strain = nan }",
                "positive strain",
            ),
            (
                "{ phi = 0.55, rate = 0.01, strain = -1.0 }",
                "positive strain",
            ),
            (
                "{ phi = 0.55, rate = 0.01, strain = 9.0, extra = 1 }",
                "unknown field",
            ),
        ] {
            let e = parse(
                &format!("{base}longer = [{entry}]\n"),
                Path::new("s.toml"),
                MAX_POINTS,
            )
            .unwrap_err()
            .to_string();
            assert!(e.contains(says) && !e.contains('\n'), "{entry}: {e}");
        }
    }

    /// A pressure axis makes pressure-controlled points, each starting
    /// from its phi, named by their target; a target the contacts cannot
    /// hold is refused with its point.
    #[test]
    fn pressures_are_an_axis() {
        let text = "[sweep]\nphi = [0.6]\nrate = [0.01]\npressure = [5.0, 0.5]\n";
        let pts = parse(text, Path::new("s.toml"), MAX_POINTS).unwrap();
        let names: Vec<&str> = pts.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "phi0.600_rate1em2_seed1_p5e0",
                "phi0.600_rate1em2_seed1_p5em1"
            ]
        );
        for (p, target) in pts.iter().zip([5.0, 0.5]) {
            assert_eq!(p.params.shear.control, Control::Pressure);
            assert_eq!(p.params.shear.pressure, target);
        }
        let e = parse(
            "[sweep]\nphi = [0.6]\nrate = [0.01]\npressure = [1e6]\n",
            Path::new("s.toml"),
            MAX_POINTS,
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("shear.pressure") && e.contains("rate 0.01"),
            "{e}"
        );
    }

    /// A chain follows its one varying axis in the order given, repeats
    /// and all; each point after the first starts from the one before.
    #[test]
    fn a_chain_goes_up_and_down_its_axis() {
        let text = "[sweep]\nphi = [0.55]\nrate = [1e-3]\nshear_stress = [0.01, 0.02, 0.01]\nchain = true\n";
        let pts = parse(text, Path::new("s.toml"), MAX_POINTS).unwrap();
        let names: Vec<&str> = pts.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "k00_phi0.550_rate1em3_seed1_tau1em2",
                "k01_phi0.550_rate1em3_seed1_tau2em2",
                "k02_phi0.550_rate1em3_seed1_tau1em2"
            ]
        );
        assert_eq!(
            pts.iter().map(|p| p.after).collect::<Vec<_>>(),
            [None, Some(0), Some(1)]
        );
        assert_eq!(pts[0].params.prepare.from, None);
        assert_eq!(
            pts[2].params.prepare.from.as_deref(),
            Some("../k01_phi0.550_rate1em3_seed1_tau2em2")
        );
        // eleven points: the place keeps its width, so names sort in order
        let rates: Vec<String> = (1..=11).map(|k| format!("{k}e-3")).collect();
        let text = format!(
            "[sweep]\nphi = [0.55]\nrate = [{}]\nchain = true\n",
            rates.join(", ")
        );
        let pts = parse(&text, Path::new("s.toml"), MAX_POINTS).unwrap();
        assert!(pts[10].name.starts_with("k10_") && pts[9].name.starts_with("k09_"));
        // without the chain a repeat is refused
        let e = parse(
            &text.replace("chain = true", "").replace("2e-3", "1e-3"),
            Path::new("s.toml"),
            MAX_POINTS,
        )
        .unwrap_err();
        assert!(e.to_string().contains("twice"), "{e}");
    }

    #[test]
    fn a_chain_of_other_particles_or_two_axes_is_refused() {
        for (axes, needle) in [
            ("phi = [0.55, 0.6]\nrate = [1e-3]", "cannot follow phi"),
            (
                "phi = [0.55]\nrate = [1e-3]\nseed = [1, 2]",
                "cannot follow phi or seed",
            ),
            (
                "phi = [0.55]\nrate = [1e-3, 2e-3]\nshear_stress = [0.01, 0.02]",
                "follows one axis",
            ),
        ] {
            let text = format!("[sweep]\n{axes}\nchain = true\n");
            let e = parse(&text, Path::new("s.toml"), MAX_POINTS)
                .unwrap_err()
                .to_string();
            assert!(e.contains(needle), "expected '{needle}' in: {e}");
        }
    }

    #[test]
    fn drag_varies_under_every_drive() {
        let text = "[sweep]\nphi = [0.55]\nrate = [0.001]\ndrive = [\"boundary\", \"affine\"]\nbackground_drag = [0.0, 216.0]\n";
        let pts = parse(text, Path::new("s.toml"), MAX_POINTS).unwrap();
        let names: Vec<&str> = pts.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "phi0.550_rate1em3_seed1_boundary_drag0",
                "phi0.550_rate1em3_seed1_boundary_drag216",
                "phi0.550_rate1em3_seed1_affine_drag0",
                "phi0.550_rate1em3_seed1_affine_drag216"
            ]
        );
    }

    #[test]
    fn close_rates_get_distinct_names() {
        let text = "[sweep]\nphi = [0.55]\nrate = [0.1, 0.12, 0.15, 5e-4]\n";
        let pts = parse(text, Path::new("s.toml"), MAX_POINTS).unwrap();
        let names: Vec<&str> = pts.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "phi0.550_rate1em1_seed1",
                "phi0.550_rate1.2em1_seed1",
                "phi0.550_rate1.5em1_seed1",
                "phi0.550_rate5em4_seed1"
            ]
        );
    }

    #[test]
    fn bad_sweeps_are_refused_with_the_reason() {
        for (text, needle) in [
            ("[sweep]\nphi = []\nrate = [0.1]\n", "phi is an empty list"),
            ("[sweep]\nphi = [0.5]\nrate = [0.1]\nratez = 3\n", "ratez"),
            ("[sweep]\nphi = [0.9]\nrate = [0.1]\n", "system.phi"),
            ("[system]\nn = 500\n", "no [sweep] section"),
            ("[sweep]\nphi = [0.5, 0.5]\nrate = [0.1]\n", "twice"),
            (
                "[sytem]\nn = 5\n[sweep]\nphi = [0.5]\nrate = [0.1]\n",
                "sytem",
            ),
        ] {
            let e = parse(text, Path::new("s.toml"), MAX_POINTS)
                .unwrap_err()
                .to_string();
            assert!(e.contains(needle), "expected '{needle}' in: {e}");
        }
    }
}
