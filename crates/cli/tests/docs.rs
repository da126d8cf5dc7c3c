//! The commands of the docs run as written: every `cg` command in the `sh`
//! blocks of README.md, docs/fields.md and docs/analysis.md (and, behind
//! `--ignored`, docs/reproduction.md) runs in a temporary folder holding a
//! copy of data/, in the order written, and must succeed. Long work is cut
//! down, never the command's shape: run lengths scaled by [`CUT`] (in the
//! flags and in the copied sweep files, where they are also capped at
//! [`SWEEP_STRAIN`]; a servo's strain is physics, and kept), runs and
//! sweeps at [`N`] particles, Slurm submissions made `--dry-run`. `cg fit`
//! may end with its verdict that the cut-down runs cannot be fitted (exit
//! 1, not a bad request's 2). A block whose first line is a comment starting with
//! "# with your own files" is a template for the reader's data, and one
//! starting "# hours of compute" is the real thing at full size (both
//! named so in the docs): neither is run.

mod common;

use common::*;

use std::path::Path;

/// The factor on every strain.
const CUT: f64 = 0.02;
/// The most strain a copied sweep file's runs get.
const SWEEP_STRAIN: f64 = 0.1;
/// Particles of every run.
const N: usize = 200;

fn root() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The commands of the `sh` blocks of `doc`, continuation lines joined,
/// comments dropped, `&&` chains split, with their line numbers.
fn commands(doc: &str) -> Vec<(usize, String)> {
    let text = std::fs::read_to_string(root().join(doc)).unwrap();
    let mut out = Vec::new();
    let (mut inside, mut skip, mut first, mut pending) = (false, false, false, String::new());
    for (k, line) in text.lines().enumerate() {
        let t = line.trim();
        if t.starts_with("```") {
            inside = !inside && matches!(t, "```sh" | "```bash");
            (skip, first) = (false, true);
            continue;
        }
        if !inside {
            continue;
        }
        if std::mem::take(&mut first)
            && (t.starts_with("# with your own files") || t.starts_with("# hours of compute"))
        {
            skip = true;
        }
        if skip {
            continue;
        }
        let joined = format!("{pending} {t}");
        if let Some(head) = joined.strip_suffix('\\') {
            pending = head.to_string();
            continue;
        }
        pending.clear();
        let command = joined.split(" #").next().unwrap().trim().to_string();
        if command.is_empty() || command.starts_with('#') {
            continue;
        }
        for part in command.split(" && ") {
            out.push((k + 1, part.trim().to_string()));
        }
    }
    out
}

/// `v` scaled by [`CUT`], as a flag's value.
fn cut(v: &str) -> String {
    let x: f64 = v.parse().unwrap_or_else(|_| panic!("a strain: {v}"));
    format!("{}", x * CUT)
}

/// The arguments of a `cg` command line with its long work cut down, or
/// None for a line that is not a `cg` command.
fn cut_down(command: &str) -> Option<Vec<String>> {
    let mut words = command.split_whitespace();
    let head = words.next()?;
    if !matches!(head, "cg" | "target/release/cg" | "target/debug/cg") {
        return None;
    }
    let mut args: Vec<String> = Vec::new();
    let mut words = words.peekable();
    while let Some(w) = words.next() {
        let w = w.replace("/scratch/", "scratch/");
        if matches!(
            w.as_str(),
            "--strain" | "--from-strain" | "--to-strain" | "--every"
        ) {
            let v = words.next().expect("a flag's value");
            args.push(w);
            args.push(cut(v));
        } else {
            args.push(w);
        }
    }
    fn has(args: &[String], f: &str) -> bool {
        args.iter().any(|a| a == f)
    }
    if args[0] == "run" && !has(&args, "--resume") {
        if !has(&args, "--n") {
            args.extend(["--n".into(), N.to_string()]);
        }
        if !has(&args, "--snapshot-every")
            && let Some(k) = args.iter().position(|a| a == "--strain")
        {
            let s: f64 = args[k + 1].parse().unwrap();
            args.extend(["--snapshot-every".into(), format!("{}", s / 10.0)]);
        }
    }
    if has(&args, "--slurm") && !has(&args, "--dry-run") {
        args.push("--dry-run".into());
    }
    Some(args)
}

/// A copy of data/ whose sweep files make short runs of [`N`] particles.
fn cut_data(to: &Path) {
    copy_dir(&root().join("data"), to);
    for e in std::fs::read_dir(to).unwrap() {
        let path = e.unwrap().path();
        if path.extension().is_none_or(|x| x != "toml") {
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap();
        let sweep = text.contains("[sweep]");
        let scale = |v: &str| -> String {
            let x: f64 = v.trim().parse().unwrap();
            let y = x * CUT;
            format!("{:?}", if sweep { y.min(SWEEP_STRAIN) } else { y })
        };
        let lines: Vec<String> = text
            .lines()
            .map(|l| {
                let (key, value) = match l.split_once('=') {
                    Some((k, v)) if !l.trim_start().starts_with('#') => (k.trim(), v.trim()),
                    _ => return l.to_string(),
                };
                match key {
                    "n" => format!("n = {N}"),
                    "strain" => format!("{key} = {}", scale(value)),
                    // a snapshot in the shorter runs (at least one step's
                    // strain at the fastest rate, 10)
                    "snapshot_every" if sweep => {
                        let x: f64 = value.parse().unwrap();
                        format!("{key} = {:?}", x.min(SWEEP_STRAIN))
                    }
                    "strain_by_rate" => {
                        // [[rate, strain], ...]: the strains scaled
                        let pairs: Vec<Vec<f64>> = toml::from_str::<toml::Table>(l).unwrap()[key]
                            .clone()
                            .try_into()
                            .unwrap();
                        let pairs: Vec<String> = pairs
                            .iter()
                            .map(|p| {
                                // fast runs keep a few hundred steps (one
                                // step shears 0.1 at rate 10)
                                let mut strain: f64 = scale(&p[1].to_string()).parse().unwrap();
                                if p[0] >= 0.5 {
                                    strain = strain.max(2.0);
                                }
                                format!("[{:?}, {strain:?}]", p[0])
                            })
                            .collect();
                        format!("{key} = [{}]", pairs.join(", "))
                    }
                    _ => l.to_string(),
                }
            })
            .collect();
        std::fs::write(&path, lines.join("\n") + "\n").unwrap();
    }
}

/// Run every `cg` command of `docs` in order in one temporary folder.
fn run_docs(docs: &[&str]) {
    let tmp = tempfile::tempdir().unwrap();
    cut_data(&tmp.path().join("data"));
    std::fs::create_dir_all(tmp.path().join("docs/figures")).unwrap();
    let mut ran = 0;
    for doc in docs {
        for (line, command) in commands(doc) {
            let Some(args) = cut_down(&command) else {
                continue;
            };
            let out = cg().args(&args).current_dir(tmp.path()).output().unwrap();
            // a fit of cut-down runs may find no steady group to fit: its
            // verdict on the data (exit 1), not a command gone wrong (2)
            let verdict = args[0] == "fit" && out.status.code() == Some(1);
            assert!(
                out.status.success() || verdict,
                "{doc}:{line}: `{command}` (run as `cg {}`) failed:\n{}",
                args.join(" "),
                String::from_utf8_lossy(&out.stderr)
            );
            ran += 1;
        }
    }
    assert!(ran >= 10, "only {ran} commands found in {docs:?}");
}

#[test]
fn the_tour_and_the_reference_docs_run_as_written() {
    run_docs(&["README.md", "docs/fields.md", "docs/analysis.md"]);
}

/// The reproduction's commands (its sweeps, cut down as above): a few
/// minutes, so behind `--ignored`:
/// `cargo test -p cg-cli --test docs -- --ignored`.
#[test]
#[ignore]
fn the_reproduction_runs_as_written() {
    run_docs(&["docs/reproduction.md"]);
}

#[test]
fn commands_are_read_as_a_shell_reads_them() {
    assert_eq!(
        cut_down("cg run --out r --rate 0.1 --strain 10").unwrap(),
        [
            "run",
            "--out",
            "r",
            "--rate",
            "0.1",
            "--strain",
            "0.2",
            "--n",
            "200",
            "--snapshot-every",
            "0.02"
        ]
    );
    assert_eq!(
        cut_down("cg sweep d.toml --out /scratch/p --slurm").unwrap(),
        [
            "sweep",
            "d.toml",
            "--out",
            "scratch/p",
            "--slurm",
            "--dry-run"
        ]
    );
    assert_eq!(cut_down("python3 x.py"), None);
    let readme = commands("README.md");
    assert!(
        readme
            .iter()
            .any(|(_, c)| c.starts_with("cg plot kymograph"))
    );
    assert!(
        !readme.iter().any(|(_, c)| c.contains("mine.toml")),
        "templates are not run"
    );
}
