//! Runs whose tables another tool rewrote read as the run itself: every
//! compression and encoding pyarrow, polars and DuckDB write, single files
//! in place of folders of parts, another writer's folder of parts, columns
//! reordered, rows reordered, an extra column.

mod common;

use std::path::Path;
use std::process::Command;

use common::*;

/// A run of `n` particles at `phi`, shear rate 0.1, to `strain`, a
/// snapshot every `every` strain, in `dir`.
fn small_run(dir: &Path, n: usize, phi: f64, strain: f64, every: f64) {
    ok(cg()
        .args(["run", "--out", dir.to_str().unwrap(), "--rate", "0.1"])
        .args(["--n", &n.to_string(), "--phi", &phi.to_string()])
        .args([
            "--strain",
            &strain.to_string(),
            "--snapshot-every",
            &every.to_string(),
        ])
        .output()
        .unwrap());
}

/// `cg export RUN --format FORMAT [extra] --out FILE`, which must succeed.
fn export(run: &Path, format: &str, extra: &[&str], out: &Path) {
    ok(cg()
        .args(["export", run.to_str().unwrap(), "--format", format])
        .args(extra)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap());
}

/// Every Float64 column of the profile tables `a` and `b`, paired.
fn profile_columns(a: &Path, b: &Path) -> Vec<(String, Vec<f64>, Vec<f64>)> {
    let (ta, tb) = (
        cg_format::read::read_table(a).unwrap(),
        cg_format::read::read_table(b).unwrap(),
    );
    let schema = ta.batches[0].schema();
    schema
        .fields()
        .iter()
        .filter(|f| f.data_type().to_string() == "Float64")
        .map(|f| {
            let name = f.name().clone();
            (
                name.clone(),
                ta.f64s(&name).unwrap(),
                tb.f64s(&name).unwrap(),
            )
        })
        .collect()
}

/// Equal to round-off: the rewritten tables hold the same numbers, and the
/// only arithmetic that can differ is the order of the sums over the
/// particles of a snapshot (rows reordered), a few ulps of each term.
fn close(a: f64, b: f64) -> bool {
    a == b || (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1e-300)
}

#[test]
fn tables_rewritten_by_pyarrow_polars_and_duckdb_read_the_same() {
    if !python_has(&["pyarrow", "polars", "duckdb"]) {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("r");
    small_run(&run, 200, 0.6, 1.5, 0.25);
    let density =
        cg_model::Params::from_toml(&std::fs::read_to_string(run.join("run.toml")).unwrap())
            .unwrap()
            .system
            .density
            .to_string();
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/python/rewrite.py");
    let out = Command::new("python3")
        .args([
            script,
            run.to_str().unwrap(),
            tmp.path().join("rw").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let folders = ok(out);
    let folders: Vec<&str> = folders.lines().collect();
    assert!(folders.len() >= 24, "{folders:?}");
    let reference: serde_json::Value = serde_json::from_str(&ok(cg()
        .args(["analyse", run.to_str().unwrap(), "--json"])
        .output()
        .unwrap()))
    .unwrap();
    let ref_profile = tmp.path().join("ref.parquet");
    ok(cg()
        .args([
            "profile",
            run.to_str().unwrap(),
            "--out",
            ref_profile.to_str().unwrap(),
        ])
        .output()
        .unwrap());
    // what describes the folder, not the data: a rewritten folder has no
    // status.json, so it is not known to have finished
    let about = ["name", "dir", "status", "steady", "steady_note"];
    for folder in folders {
        let label = Path::new(folder).file_name().unwrap().to_string_lossy();
        let profile = tmp.path().join(format!("{label}.parquet"));
        ok(cg()
            .args(["profile", folder, "--out", profile.to_str().unwrap()])
            .args(["--density", &density])
            .output()
            .unwrap());
        for (name, a, b) in profile_columns(&ref_profile, &profile) {
            assert_eq!(a.len(), b.len(), "{label}: {name}");
            for (x, y) in a.iter().zip(&b) {
                assert!(
                    close(*x, *y),
                    "{label}: profile column {name}: {x} against {y}"
                );
            }
        }
        ok(cg().args(["layers", folder]).output().unwrap());
        if label.starts_with("pyarrow") {
            // pyarrow keeps the run's metadata: the whole analysis reads
            let got: serde_json::Value = serde_json::from_str(&ok(cg()
                .args(["analyse", folder, "--json"])
                .output()
                .unwrap()))
            .unwrap();
            for (key, want) in reference.as_object().unwrap() {
                if about.contains(&key.as_str()) {
                    continue;
                }
                let have = &got[key];
                let same = match (want.as_f64(), have.as_f64()) {
                    (Some(x), Some(y)) => close(x, y),
                    _ => want == have,
                };
                assert!(same, "{label}: {key}: {want} against {have}");
            }
        } else {
            // polars and DuckDB drop it: the analysis says what is missing
            let err = fails(cg().args(["analyse", folder]).output().unwrap());
            assert!(err.contains("cg.config"), "{label}: {err}");
        }
    }
}

/// `cg export` as ASE and the gsd package read it: the sheared cell, radii,
/// velocities and positions of every snapshot (the same points of the
/// periodic system, inside the cell), the layer index, the LAMMPS dump's
/// frames on the same cell and positions, and the GSD's the same in single
/// precision.
#[test]
fn exports_read_in_ase_as_the_run() {
    if !python_has(&["ase", "gsd", "numpy"]) {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("r");
    small_run(&run, 150, 0.55, 1.2, 0.3);
    let (xyz, dump, gsd) = (
        tmp.path().join("r.xyz"),
        tmp.path().join("r.dump"),
        tmp.path().join("r.gsd"),
    );
    export(&run, "gsd", &[], &gsd);
    export(&run, "xyz", &[], &xyz);
    export(&run, "lammps", &["--every", "2"], &dump);
    let (snaps, _) = cg_format::read::read_snapshots(&run.join("run.parquet")).unwrap();
    assert!(
        snaps.iter().any(|s| s.sim_box.offset.abs() > 0.1),
        "no sheared cell to test"
    );
    let frames: Vec<serde_json::Value> = snaps
        .iter()
        .map(|s| {
            let b = s.sim_box;
            serde_json::json!({
                "cell": [b.lx, b.offset, b.ly, b.lz],
                "radius": s.radius,
                "pos": s.pos.iter().map(|p| [p.x, p.y, p.z]).collect::<Vec<_>>(),
                "vel": s.vel.iter().map(|v| [v.x, v.y, v.z]).collect::<Vec<_>>(),
            })
        })
        .collect();
    let expected = tmp.path().join("expected.json");
    std::fs::write(
        &expected,
        serde_json::json!({"frames": frames, "dump_every": 2}).to_string(),
    )
    .unwrap();
    let script = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tests/python/check_export.py"
    );
    ok(Command::new("python3")
        .arg(script)
        .args([&expected, &xyz, &dump, &gsd])
        .output()
        .unwrap());
    // a run's own files are never an export's target
    let err = fails(
        cg().args(["export", run.to_str().unwrap(), "--format", "xyz", "--out"])
            .arg(run.join("run.toml"))
            .output()
            .unwrap(),
    );
    assert!(err.contains("run.toml"), "{err}");
}

/// OVITO imports both exports (the sheared cell, every particle, the
/// radii to its single precision) and renders a frame headless with its
/// Tachyon renderer: a picture of many colours, not a blank one. Rendering
/// needs a Vulkan driver (Debian's mesa-vulkan-drivers, which `tests/run`
/// installs where it can); it must render where CG_REQUIRE_RENDER is set.
#[test]
fn ovito_imports_and_renders_the_exports() {
    if !python_has(&["ovito", "PIL"]) {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("r");
    small_run(&run, 300, 0.55, 0.9, 0.3);
    let (snaps, _) = cg_format::read::read_snapshots(&run.join("run.parquet")).unwrap();
    let last = snaps.last().unwrap();
    let script = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tests/python/render_ovito.py"
    );
    for format in ["xyz", "lammps", "gsd"] {
        let file = tmp.path().join(format!("r.{format}"));
        export(&run, format, &[], &file);
        let png = tmp.path().join(format!("{format}.png"));
        let out = Command::new("python3")
            .arg(script)
            .args([&file, &png])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        if !out.status.success() && err.contains("Vulkan") {
            assert!(
                std::env::var_os("CG_REQUIRE_RENDER").is_none(),
                "CG_REQUIRE_RENDER is set but OVITO found no Vulkan driver: {err}"
            );
            eprintln!("skipped: OVITO cannot render without a Vulkan driver (mesa-vulkan-drivers)");
            return;
        }
        let seen: serde_json::Value = serde_json::from_str(&ok(out)).unwrap();
        assert_eq!(seen["frames"], snaps.len(), "{format}");
        assert_eq!(seen["particles"], last.pos.len(), "{format}");
        let b = last.sim_box;
        let cell = [[b.lx, b.offset, 0.0], [0.0, b.ly, 0.0], [0.0, 0.0, b.lz]];
        // the text formats carry every digit; GSD is single precision
        let tol = if format == "gsd" { 1e-6 } else { 1e-9 } * b.lx;
        for (r, row) in cell.iter().enumerate() {
            for (c, want) in row.iter().enumerate() {
                let got = seen["cell"][r][c].as_f64().unwrap();
                assert!(
                    (got - want).abs() < tol,
                    "{format}: cell[{r}][{c}] {got} against {want}"
                );
            }
        }
        if format != "lammps" {
            // OVITO keeps radii in single precision (and GSD stores them
            // so): 6e-8 relative
            for (got, want) in seen["radius"].as_array().unwrap().iter().zip(&last.radius) {
                assert!(
                    (got.as_f64().unwrap() / want - 1.0).abs() < 1e-6,
                    "{format}: radius"
                );
            }
        }
        assert!(png.exists(), "{format}: no picture");
        assert!(seen["drawn"].as_f64().unwrap() > 0.2, "{format}: {seen}");
        assert!(seen["colours"].as_u64().unwrap() > 100, "{format}: {seen}");
    }
}

/// A run exported as a LAMMPS dump and imported back is the same run: the
/// same box and Lees-Edwards offset, the same particles at the same points
/// with the same velocities (`--frame centre`: cg's own frame), the same
/// touching pairs; and what cg analyse, profile and layers need reads.
#[test]
fn a_lammps_dump_imports_as_the_run_it_came_from() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("r");
    small_run(&run, 300, 0.6, 1.0, 0.1);
    let dump = tmp.path().join("r.dump");
    export(&run, "lammps", &[], &dump);
    let imported = tmp.path().join("imported");
    ok(cg()
        .args(["import", "lammps"])
        .arg(&dump)
        .args([
            "--out",
            imported.to_str().unwrap(),
            "--frame",
            "centre",
            "--rate",
            "0.1",
        ])
        .output()
        .unwrap());
    let (a, _) = cg_format::read::read_snapshots(&run.join("run.parquet")).unwrap();
    let (b, _) = cg_format::read::read_snapshots(&imported.join("run.parquet")).unwrap();
    assert_eq!(a.len(), b.len());
    for (s, t) in a.iter().zip(&b) {
        assert_eq!(s.step, t.step);
        // the dump's text holds every digit (Display of f64 round-trips);
        // the offset and positions pass through a fold: a few ulps of lx
        let tol = 1e-12 * s.sim_box.lx;
        assert!((s.sim_box.offset - t.sim_box.offset).abs() < tol, "offset");
        assert!(
            (s.strain - t.strain).abs() < 1e-12,
            "{} {}",
            s.strain,
            t.strain
        );
        for k in 0..s.pos.len() {
            let d = s.sim_box.minimum_image(s.pos[k] - t.pos[k]).d;
            assert!(
                d.length() < tol,
                "particle {k}: {} against {}",
                s.pos[k],
                t.pos[k]
            );
            assert_eq!(s.vel[k], t.vel[k]);
            assert_eq!(s.radius[k], t.radius[k]);
        }
    }
    let pairs = |dir: &Path| {
        let t = cg_format::read::read_table(&dir.join("contacts.parquet")).unwrap();
        let (step, i, j) = (
            t.i64s("step").unwrap(),
            t.u32s("i").unwrap(),
            t.u32s("j").unwrap(),
        );
        let mut p: Vec<(i64, u32, u32)> = (0..step.len())
            .map(|k| (step[k], i[k].min(j[k]), i[k].max(j[k])))
            .collect();
        p.sort_unstable();
        p
    };
    assert_eq!(pairs(&run), pairs(&imported));
    ok(cg()
        .args(["analyse", imported.to_str().unwrap()])
        .output()
        .unwrap());
    ok(cg()
        .args(["layers", imported.to_str().unwrap()])
        .output()
        .unwrap());
    // frames out of order are refused before anything is written
    let text = std::fs::read_to_string(&dump).unwrap();
    let twice = tmp.path().join("twice.dump");
    std::fs::write(&twice, format!("{text}{text}")).unwrap();
    let refused = tmp.path().join("refused");
    let import = |from: &Path| {
        fails(
            cg().args(["import", "lammps"])
                .arg(from)
                .args(["--out", refused.to_str().unwrap(), "--rate", "0.1"])
                .output()
                .unwrap(),
        )
    };
    let err = import(&twice);
    assert!(err.contains("steps must increase"), "{err}");
    // two particles at one place in the last frame: found while writing,
    // after the frames before were written, and still nothing is left
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let atoms = lines
        .iter()
        .rposition(|l| l.starts_with("ITEM: ATOMS"))
        .unwrap();
    let first: Vec<String> = lines[atoms + 1].split(' ').map(str::to_string).collect();
    let mut second: Vec<String> = lines[atoms + 2].split(' ').map(str::to_string).collect();
    second[3..6].clone_from_slice(&first[3..6]);
    lines[atoms + 2] = second.join(" ");
    let same = tmp.path().join("same_place.dump");
    std::fs::write(&same, lines.join("\n") + "\n").unwrap();
    let err = import(&same);
    assert!(err.contains("non-finite forces"), "{err}");
    let left: Vec<_> = std::fs::read_dir(tmp.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains("refused"))
        .collect();
    assert!(left.is_empty(), "left behind: {left:?}");
    // a dump is never written over a run
    let err = fails(
        cg().args(["import", "lammps"])
            .arg(&dump)
            .args(["--out", run.to_str().unwrap()])
            .output()
            .unwrap(),
    );
    assert!(err.contains("already holds a run"), "{err}");
}

/// `snaps` in MercuryDPM's documented 3D `.data` layout, at `path`.
fn write_mercury_data(snaps: &[cg_format::read::Snapshot], path: &Path) {
    let mut text = String::new();
    for s in snaps {
        let b = s.sim_box;
        text.push_str(&format!(
            "{} {} 0 0 0 {} {} {}\n",
            s.pos.len(),
            s.time,
            b.lx,
            b.ly,
            b.lz
        ));
        for k in 0..s.pos.len() {
            let (p, v) = (s.pos[k], s.vel[k]);
            text.push_str(&format!(
                "{} {} {} {} {} {} {} 0 0 0 0 0 0 0\n",
                p.x, p.y, p.z, v.x, v.y, v.z, s.radius[k]
            ));
        }
    }
    std::fs::write(path, text).unwrap();
}

/// A run written out as MercuryDPM's three files (by the test, to the
/// layouts MercuryDPM's source writes: `.data`, `.fstat` with each contact
/// from both sides, `.restart` with the time step, the species and the
/// Lees-Edwards boundary) imports with no flags: the rate, time step and
/// contact law from the `.restart`, the contacts from the `.fstat`. The
/// `.fstat` holds the contacts an import without it rebuilt, so both
/// imports must give the same stresses: the parsing, the two sides of each
/// contact and the image geometry checked against the rebuild.
#[test]
fn a_mercury_run_imports_with_its_own_contacts_and_species() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("r");
    small_run(&run, 300, 0.6, 1.0, 0.25);
    let (snaps, _) = cg_format::read::read_snapshots(&run.join("run.parquet")).unwrap();
    write_mercury_data(&snaps, &tmp.path().join("shear.data"));
    let p = cg_format::read::run_params(&run)
        .unwrap()
        .validate()
        .unwrap();
    let last = snaps.last().unwrap();
    let b = last.sim_box;
    let dt = last.time / last.step as f64;
    let restart = format!(
        "restart_version 1.0 name shear\n\
         xMin 0 xMax {} yMin 0 yMax {} zMin 0 zMax {}\n\
         timeStep {dt} time {} ntimeSteps {} timeMax 10\n\
         Species 1\n\
         LinearViscoelasticSpecies id 0 density {} stiffness {} dissipation {}\n\
         Boundaries 1\n\
         LeesEdwardsBoundary id 0 left 0 right {} down 0 up {} shift {} vel {}\n",
        b.lx,
        b.ly,
        b.lz,
        last.time,
        last.step,
        p.system.density,
        p.contact.stiffness,
        p.derived().damping,
        b.lx,
        b.ly,
        b.offset,
        0.1 * b.ly
    );
    std::fs::write(tmp.path().join("shear.restart"), restart).unwrap();
    let (rebuilt, own) = (tmp.path().join("rebuilt"), tmp.path().join("own"));
    // no .fstat yet: contacts rebuilt from the .restart's law; they then
    // become the .fstat of a second import
    ok(cg()
        .args(["import", "mercury"])
        .arg(tmp.path().join("shear"))
        .args(["--out", rebuilt.to_str().unwrap()])
        .output()
        .unwrap());
    let contacts = cg_format::read::read_contacts(&rebuilt.join("contacts.parquet")).unwrap();
    let mut fstat = String::new();
    for (s, c) in snaps.iter().zip(&contacts) {
        let b = s.sim_box;
        fstat.push_str(&format!(
            "# {} 1\n# 0 0 0 {} {} {}\n# 0.8 1.1 0 0 0 0\n",
            s.time, b.lx, b.ly, b.lz
        ));
        for k in 0..c.i.len() {
            // MercuryDPM's normal points from I to P; the force is fn n
            let n = c.branch[k].normalize();
            let f = c.force[k].dot(n);
            for (p, i, n) in [(c.i[k], c.j[k], n), (c.j[k], c.i[k], -n)] {
                fstat.push_str(&format!(
                    "{} {p} {i} 0 0 0 {} 0 {f} 0 {} {} {} 0 0 0\n",
                    s.time, c.overlap[k], n.x, n.y, n.z
                ));
            }
        }
    }
    std::fs::write(tmp.path().join("shear.fstat"), fstat).unwrap();
    let said = ok(cg()
        .args(["import", "mercury"])
        .arg(tmp.path().join("shear.data"))
        .args(["--out", own.to_str().unwrap()])
        .output()
        .unwrap());
    assert!(said.contains("contacts from"), "{said}");
    let series = |dir: &Path| cg_format::read::read_table(&dir.join("series.parquet")).unwrap();
    let (a, c) = (series(&rebuilt), series(&own));
    for col in ["p", "tau", "coordination"] {
        // the same contacts through text at full precision: round-off
        for (x, y) in a.f64s(col).unwrap().iter().zip(&c.f64s(col).unwrap()) {
            assert!(
                (x - y).abs() <= 1e-9 * x.abs().max(1e-12),
                "{col}: {x} vs {y}"
            );
        }
    }
    // the .restart's contact law and rate became the run's
    let q = cg_format::read::run_params(&rebuilt).unwrap();
    assert_eq!(
        (q.shear.rate, q.contact.stiffness),
        (0.1, p.contact.stiffness)
    );
    assert!((q.validate().unwrap().derived().damping / p.derived().damping - 1.0).abs() < 1e-12);
    let err = fails(
        cg().args(["import", "mercury"])
            .arg(tmp.path().join("shear"))
            .args([
                "--out",
                tmp.path().join("x").to_str().unwrap(),
                "--rate",
                "0.2",
            ])
            .output()
            .unwrap(),
    );
    assert!(
        err.contains("shear.rate") && err.contains("0.2") && err.contains("says 0.1"),
        "{err}"
    );
}

/// A run written out in MercuryDPM's documented 3D `.data` layout (here by
/// the test: no MercuryDPM can be built in CI) and imported back is the
/// same run: the Lees-Edwards offset recovered from the time and the rate,
/// the same particles, velocities and touching pairs.
#[test]
fn a_mercury_data_file_imports_as_the_run_it_came_from() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("r");
    small_run(&run, 300, 0.6, 1.0, 0.25);
    let (snaps, _) = cg_format::read::read_snapshots(&run.join("run.parquet")).unwrap();
    write_mercury_data(&snaps, &tmp.path().join("shear.data"));

    let dt = (snaps[1].time / snaps[1].step as f64).to_string();
    let imported = tmp.path().join("imported");
    ok(cg()
        .args(["import", "mercury"])
        .arg(tmp.path().join("shear"))
        .args([
            "--out",
            imported.to_str().unwrap(),
            "--rate",
            "0.1",
            "--dt",
            &dt,
        ])
        .output()
        .unwrap());
    let (back, _) = cg_format::read::read_snapshots(&imported.join("run.parquet")).unwrap();
    assert_eq!(back.len(), snaps.len());
    for (s, t) in snaps.iter().zip(&back) {
        assert_eq!(s.step, t.step);
        // the offset from rate, height and time: round-off of a few ulps
        let tol = 1e-12 * s.sim_box.lx;
        assert!(
            (s.sim_box.offset - t.sim_box.offset).abs() < tol,
            "{} {}",
            s.sim_box.offset,
            t.sim_box.offset
        );
        for k in 0..s.pos.len() {
            assert!(s.sim_box.minimum_image(s.pos[k] - t.pos[k]).d.length() < tol);
            assert_eq!((s.vel[k], s.radius[k]), (t.vel[k], t.radius[k]));
        }
    }
    let pairs = |dir: &Path| {
        cg_format::read::read_table(&dir.join("contacts.parquet"))
            .unwrap()
            .rows()
    };
    assert_eq!(pairs(&run), pairs(&imported));
}
