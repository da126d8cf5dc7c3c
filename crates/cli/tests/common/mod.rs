//! Helpers the end-to-end test files share: the `cg` binary, its outcomes,
//! and the state and bytes of a run folder.

#![allow(dead_code)] // each test file uses its own subset

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The `cg` binary under test.
pub fn cg() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cg"))
}

/// Its stdout, asserting it succeeded.
pub fn ok(out: Output) -> String {
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "cg failed:\nstdout: {stdout}\nstderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

/// Its stderr, asserting it failed with a message: no panic, no backtrace.
pub fn fails(out: Output) -> String {
    assert!(!out.status.success(), "cg should have failed");
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(
        !err.contains("panicked") && !err.contains("internal error"),
        "a panic is not an error message: {err}"
    );
    assert!(!err.contains("RUST_BACKTRACE"), "{err}");
    err
}

/// The bytes of every part of `table` in run folder `dir`, in order.
pub fn parts(dir: &Path, table: &str) -> Vec<Vec<u8>> {
    let mut p: Vec<PathBuf> = std::fs::read_dir(dir.join(table))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "parquet"))
        .collect();
    p.sort();
    p.iter().map(|p| std::fs::read(p).unwrap()).collect()
}

/// A run's status.json, or null while it has none.
pub fn status(run: &Path) -> serde_json::Value {
    std::fs::read_to_string(run.join("status.json"))
        .ok()
        .and_then(|s| serde_json::from_str(&s).ok())
        .unwrap_or_default()
}

/// Whether the run's status says finished.
pub fn finished(run: &Path) -> bool {
    status(run)["phase"] == "finished"
}

/// Copy a folder and everything in it.
pub fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let dest = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &dest);
        } else {
            std::fs::copy(e.path(), dest).unwrap();
        }
    }
}

/// Whether python3 can import `modules`; where CG_REQUIRE_PYTHON is set (CI)
/// it must. A test that needs them returns early without them, saying so.
pub fn python_has(modules: &[&str]) -> bool {
    let have = Command::new("python3")
        .args(["-c", &format!("import {}", modules.join(", "))])
        .output()
        .is_ok_and(|o| o.status.success());
    if !have {
        assert!(
            std::env::var_os("CG_REQUIRE_PYTHON").is_none(),
            "CG_REQUIRE_PYTHON is set but python3 lacks one of {modules:?}"
        );
        eprintln!(
            "skipped: python3 cannot import {modules:?} (pip install -r tests/python/requirements.txt)"
        );
    }
    have
}

/// Run `tests/python/SCRIPT` with `args`; its standard output, the test
/// failing (with its standard error) where it exits non-zero.
pub fn python_check<S: AsRef<std::ffi::OsStr>>(script: &str, args: &[S]) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/python")
        .join(script);
    ok(Command::new("python3")
        .arg(path)
        .args(args)
        .output()
        .unwrap())
}
