//! `cg check`: the state of every file of one or more run folders.

use cg_format::folder::{self, Depth, Health};

use crate::args::CheckArgs;
use crate::error::CliError;

/// Check each run, print what is not as it should be (or everything), and
/// fail when anything is damaged.
pub fn run(a: CheckArgs) -> Result<(), CliError> {
    let depth = if a.quick { Depth::Quick } else { Depth::Full };
    let mut checks = Vec::new();
    let mut unusable = Vec::new();
    for dir in &a.runs {
        match folder::check(dir, depth) {
            Ok(c) => checks.push(c),
            Err(e) => {
                eprintln!("error: {e}");
                unusable.push(dir.display().to_string());
            }
        }
    }
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&checks).expect("serialises")
        );
    } else {
        for c in &checks {
            let damaged = c.damaged().count();
            let notes = c.files.iter().filter(|f| f.health == Health::Note).count();
            println!(
                "{}: {}",
                c.dir.display(),
                match (damaged, notes) {
                    (0, 0) => format!("sound ({} files)", c.files.len()),
                    (0, n) => format!("sound ({} files, {n} to note)", c.files.len()),
                    (d, _) => format!("DAMAGED ({d} of {} files)", c.files.len()),
                }
            );
            for f in &c.files {
                if a.verbose || f.health != Health::Ok {
                    let tag = match f.health {
                        Health::Ok => "ok",
                        Health::Note => "note",
                        Health::Damaged => "DAMAGED",
                    };
                    let name = f.path.strip_prefix(&c.dir).unwrap_or(&f.path);
                    println!("  {tag:<8} {}: {}", name.display(), f.what);
                }
            }
        }
    }
    let bad: Vec<String> = checks
        .iter()
        .filter(|c| c.damaged().next().is_some())
        .map(|c| c.dir.display().to_string())
        .collect();
    if bad.is_empty() && unusable.is_empty() {
        Ok(())
    } else if bad.is_empty() {
        let sound = a.runs.len() - unusable.len();
        Err(CliError::Usage(format!(
            "{} of {} folders hold no run ({}){}",
            unusable.len(),
            a.runs.len(),
            unusable.join(", "),
            match sound {
                0 => String::new(),
                1 => "; the other is sound".into(),
                _ => "; the others are sound".into(),
            }
        )))
    } else {
        Err(CliError::Unsound(format!(
            "damaged or lost files in {} of {} run folders ({}): see above",
            bad.len(),
            checks.len(),
            bad.join(", ")
        )))
    }
}
