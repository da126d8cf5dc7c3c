//! The workspace's shape, held by tests: crates depend on one another in
//! the direction of the data flow, and no crate's modules import one
//! another in a circle.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn crates() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Every `.rs` file under `dir`.
fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// A crate's top-level modules and the modules each names through
/// `crate::`, outside its tests and comments.
fn module_graph(src: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let mut files = Vec::new();
    sources(src, &mut files);
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for f in files {
        let rel = f.strip_prefix(src).unwrap();
        let top = rel
            .components()
            .next()
            .unwrap()
            .as_os_str()
            .to_string_lossy();
        let module = top.trim_end_matches(".rs").to_string();
        if module == "lib" || module == "main" {
            continue;
        }
        let text = std::fs::read_to_string(&f).unwrap();
        let code = text.split("#[cfg(test)]\nmod tests").next().unwrap();
        let deps = graph.entry(module.clone()).or_default();
        for line in code.lines().filter(|l| !l.trim_start().starts_with("//")) {
            for (k, _) in line.match_indices("crate::") {
                let before = line[..k].chars().last();
                if before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == '$') {
                    continue;
                }
                let name: String = line[k + 7..]
                    .chars()
                    .take_while(|c| c.is_ascii_lowercase() || *c == '_' || c.is_ascii_digit())
                    .collect();
                if !name.is_empty() && name != module {
                    deps.insert(name);
                }
            }
        }
    }
    graph
}

/// A circle through `start`, if the graph has one.
fn circle(graph: &BTreeMap<String, BTreeSet<String>>, start: &str) -> Option<Vec<String>> {
    fn walk(
        g: &BTreeMap<String, BTreeSet<String>>,
        at: &str,
        start: &str,
        path: &mut Vec<String>,
        seen: &mut BTreeSet<String>,
    ) -> bool {
        for next in g.get(at).into_iter().flatten() {
            if next == start {
                return true;
            }
            if g.contains_key(next) && seen.insert(next.clone()) {
                path.push(next.clone());
                if walk(g, next, start, path, seen) {
                    return true;
                }
                path.pop();
            }
        }
        false
    }
    let mut path = vec![start.to_string()];
    walk(graph, start, start, &mut path, &mut BTreeSet::new()).then_some(path)
}

#[test]
fn no_crate_imports_its_own_modules_in_a_circle() {
    let mut found = Vec::new();
    for e in std::fs::read_dir(crates()).unwrap() {
        let src = e.unwrap().path().join("src");
        if !src.is_dir() {
            continue;
        }
        let mut files = Vec::new();
        sources(&src, &mut files);
        if files.len() == 1 {
            // one file (the Python module's lib.rs): no modules to circle
            continue;
        }
        let graph = module_graph(&src);
        assert!(graph.len() > 2, "{}: no modules found", src.display());
        for m in graph.keys() {
            if let Some(c) = circle(&graph, m) {
                found.push(format!("{}: {}", src.display(), c.join(" -> ")));
                break;
            }
        }
    }
    assert!(found.is_empty(), "import circles:\n{}", found.join("\n"));
}

/// The workspace crates a crate's Cargo.toml depends on (dev-dependencies
/// aside).
fn depends_on(krate: &str) -> BTreeSet<String> {
    let text = std::fs::read_to_string(crates().join(krate).join("Cargo.toml")).unwrap();
    let deps = text
        .split("[dependencies]")
        .nth(1)
        .unwrap()
        .split("\n[")
        .next()
        .unwrap();
    deps.lines()
        .filter_map(|l| l.trim().strip_prefix("cg-"))
        .map(|l| l.split(['.', ' ']).next().unwrap().to_string())
        .collect()
}

/// The data flow: the model depends on no workspace crate, the format on
/// the model alone, the engine on both; the coarse-graining, structure and
/// analysis crates read runs through the format, without the engine.
#[test]
fn crates_depend_in_the_direction_of_the_data_flow() {
    let allowed: [(&str, &[&str]); 9] = [
        ("model", &[]),
        ("format", &["model"]),
        ("engine", &["model", "format"]),
        ("sweep", &["model", "format", "engine"]),
        ("fields", &["model", "format"]),
        ("structure", &["model", "format", "fields"]),
        ("analysis", &["model", "format", "structure"]),
        (
            "cli",
            &[
                "model",
                "format",
                "engine",
                "sweep",
                "fields",
                "structure",
                "analysis",
            ],
        ),
        // the Python module: the libraries a notebook calls, not the sweeps
        (
            "python",
            &["model", "format", "engine", "fields", "analysis"],
        ),
    ];
    for (krate, may) in allowed {
        let extra: Vec<String> = depends_on(krate)
            .into_iter()
            .filter(|d| !may.contains(&d.as_str()))
            .collect();
        assert!(extra.is_empty(), "cg-{krate} depends on {extra:?}");
    }
    let uses_engine = |dir: &str| {
        let mut files = Vec::new();
        sources(&crates().join(dir).join("src"), &mut files);
        files
            .into_iter()
            .filter(|f| std::fs::read_to_string(f).unwrap().contains("cg_engine::"))
            .map(|f| f.file_name().unwrap().to_string_lossy().into_owned())
            .collect::<Vec<_>>()
    };
    for krate in ["fields", "structure", "analysis"] {
        assert!(
            uses_engine(krate).is_empty(),
            "cg-{krate}: {:?}",
            uses_engine(krate)
        );
    }
}
