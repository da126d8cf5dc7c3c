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
//! strain = 10.0                 # optional (default: shear.strain)
//! strain_by_rate = [[1.0, 15.0]]  # optional: from rate 1 on, 15 strain units
//! ```

use std::path::{Path, PathBuf};

use cg_sim::Params;
use cg_sim::params::DriveKind;
use serde::{Deserialize, Serialize};

use crate::error::CliError;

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
    /// Total strain of every run (default: the base's).
    #[serde(default)]
    pub strain: Option<f64>,
    /// `[min_rate, strain]` pairs: runs at or above `min_rate` use `strain`
    /// (the last matching pair wins).
    #[serde(default)]
    pub strain_by_rate: Vec<[f64; 2]>,
}

/// One point of a sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Point {
    /// Folder name inside the sweep folder.
    pub name: String,
    /// The run's full parameters.
    pub params: Params,
}

/// What a sweep folder records about itself (`sweep.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// The sweep file as given.
    pub config: String,
    /// Every point, in task order.
    pub points: Vec<Point>,
}

/// File name of the manifest inside a sweep folder.
pub const MANIFEST: &str = "sweep.json";

/// Parse a sweep file into its points.
pub fn parse(text: &str, origin: &Path) -> Result<Vec<Point>, CliError> {
    let bad = |m: String| CliError::Usage(format!("{}: {m}", origin.display()));
    let mut table: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| bad(e.to_string()))?;
    let sweep = table
        .remove("sweep")
        .ok_or_else(|| bad("no [sweep] section (see data/demo.toml)".into()))?;
    let spec: SweepSpec = sweep
        .try_into()
        .map_err(|e: toml::de::Error| bad(format!("[sweep]: {e}")))?;
    let base = Params::from_toml(&toml::to_string(&table).expect("a table serialises"))
        .map_err(|e| bad(e.to_string()))?;
    for (key, empty) in [("phi", spec.phi.is_empty()), ("rate", spec.rate.is_empty())] {
        if empty {
            return Err(bad(format!(
                "[sweep] {key} is an empty list: give at least one value"
            )));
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
    let mut points = Vec::new();
    for &phi in &spec.phi {
        for &rate in &spec.rate {
            for &seed in &seeds {
                for &drive in &drives {
                    for &drag in &drags {
                        let mut p = base.clone();
                        p.system.phi = phi;
                        p.shear.rate = rate;
                        p.system.seed = seed;
                        p.shear.drive = drive;
                        p.shear.background_drag = drag;
                        if let Some(s) = spec.strain {
                            p.shear.strain = s;
                        }
                        for &[min_rate, strain] in &spec.strain_by_rate {
                            if rate >= min_rate {
                                p.shear.strain = strain;
                            }
                        }
                        p.validate()
                            .map_err(|e| bad(format!("point phi {phi}, rate {rate}: {e}")))?;
                        points.push(Point {
                            name: point_name(&p, drives.len() > 1, drags.len() > 1),
                            params: p,
                        });
                    }
                }
            }
        }
    }
    let mut names: Vec<&str> = points.iter().map(|p| p.name.as_str()).collect();
    names.sort_unstable();
    names.dedup();
    if names.len() != points.len() {
        return Err(bad("[sweep] lists a value twice".into()));
    }
    Ok(points)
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
    name
}

/// Create (or reopen, if it holds the same sweep) the sweep folder `dir`.
pub fn create(config: &Path, dir: &Path) -> Result<Manifest, CliError> {
    let text = std::fs::read_to_string(config).map_err(|e| CliError::io(config, e))?;
    let points = parse(&text, config)?;
    let manifest = Manifest {
        config: text,
        points,
    };
    let path = dir.join(MANIFEST);
    if path.exists() {
        let old = open(dir)?;
        if old.points == manifest.points {
            return Ok(old);
        }
        if !longer_runs_of(&old, &manifest) {
            return Err(CliError::Usage(format!(
                "{} already holds a different sweep; choose another --out, or rerun `cg sweep {}` to continue it \
                 (a sweep file may only add strain to the runs of the sweep it started)",
                dir.display(),
                dir.display()
            )));
        }
        // the same points run longer: their runs are extended
    }
    std::fs::create_dir_all(dir).map_err(|e| CliError::io(dir, e))?;
    let tmp = dir.join(".sweep.json.tmp");
    std::fs::write(
        &tmp,
        serde_json::to_string_pretty(&manifest).expect("serialises"),
    )
    .map_err(|e| CliError::io(&tmp, e))?;
    std::fs::rename(&tmp, &path).map_err(|e| CliError::io(&path, e))?;
    Ok(manifest)
}

/// Whether `new` is `old` with some runs' strain raised and nothing else
/// changed.
fn longer_runs_of(old: &Manifest, new: &Manifest) -> bool {
    old.points.len() == new.points.len()
        && old.points.iter().zip(&new.points).all(|(a, b)| {
            let mut same = b.params.clone();
            same.shear.strain = a.params.shear.strain;
            a.name == b.name && a.params == same && b.params.shear.strain >= a.params.shear.strain
        })
}

/// Open an existing sweep folder.
pub fn open(dir: &Path) -> Result<Manifest, CliError> {
    let path = dir.join(MANIFEST);
    let text = std::fs::read_to_string(&path).map_err(|_| {
        CliError::Usage(format!("{} is not a sweep folder (no {MANIFEST}); start one with `cg sweep CONFIG.toml --out DIR`", dir.display()))
    })?;
    serde_json::from_str(&text)
        .map_err(|e| CliError::Failed(format!("{}: damaged manifest: {e}", path.display())))
}

/// The folder of a point.
pub fn run_dir(dir: &Path, point: &Point) -> PathBuf {
    dir.join(&point.name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_product_of_the_lists() {
        let text = "[system]\nn = 500\n[sweep]\nphi = [0.55, 0.6]\nrate = [0.01, 1.0]\nseed = [1, 2]\nstrain = 5\nstrain_by_rate = [[1.0, 12.0]]\n";
        let pts = parse(text, Path::new("s.toml")).unwrap();
        assert_eq!(pts.len(), 8);
        assert!(pts.iter().all(|p| p.params.system.n == 500));
        let fast = pts.iter().find(|p| p.params.shear.rate == 1.0).unwrap();
        assert_eq!(fast.params.shear.strain, 12.0);
        let slow = pts.iter().find(|p| p.params.shear.rate == 0.01).unwrap();
        assert_eq!(slow.params.shear.strain, 5.0);
        assert_eq!(slow.name, "phi0.550_rate1em2_seed1");
    }

    #[test]
    fn drag_varies_under_every_drive() {
        let text = "[sweep]\nphi = [0.55]\nrate = [0.001]\ndrive = [\"boundary\", \"affine\"]\nbackground_drag = [0.0, 216.0]\n";
        let pts = parse(text, Path::new("s.toml")).unwrap();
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
        let pts = parse(text, Path::new("s.toml")).unwrap();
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
            let e = parse(text, Path::new("s.toml")).unwrap_err().to_string();
            assert!(e.contains(needle), "expected '{needle}' in: {e}");
        }
    }
}
