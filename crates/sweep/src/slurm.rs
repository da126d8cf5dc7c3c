//! Slurm: a sweep as a job array (one task per unfinished point, reading
//! its point from the manifest), plus a dependent job that summarises the
//! sweep and draws the figures when the array is done.
//!
//! A task that runs into the wall-time limit loses at most the work since
//! its last snapshot: with `requeue` the array asks Slurm for a signal two
//! minutes before the limit and requeues itself, and the requeued task
//! resumes from the checkpoint; without it, submitting the sweep again
//! (`cg sweep DIR --slurm`) sends only the points not yet finished.
//!
//! This module writes the scripts; submitting them (`sbatch`) is the
//! command line's.

use std::path::{Path, PathBuf};

use crate::error::SweepError;
use cg_format::FormatError;
use cg_model::ModelError;

/// Folder of the scripts and the jobs' logs, inside the sweep folder.
pub use cg_format::files::sweep::SCRIPTS as FOLDER;

/// What the scripts ask Slurm for.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Options {
    /// `--cpus-per-task`; each task runs on that many threads. Default 1.
    pub cpus_per_task: Option<usize>,
    /// `--partition`, if any.
    pub partition: Option<String>,
    /// `--time` (Slurm's own syntax, e.g. `2:00:00`), if any.
    pub time: Option<String>,
    /// Requeue a task that reaches its time limit (it resumes from its
    /// checkpoint).
    pub requeue: bool,
    /// Run the array's tasks one at a time, in order (`%1`): a chained
    /// sweep's points start from each other.
    pub one_at_a_time: bool,
}

/// The two scripts of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Scripts {
    /// The job array: one task per point of `tasks` (none if there are
    /// no tasks).
    pub array: Option<String>,
    /// The summary job, to run after the array.
    pub summary: String,
}

/// `s` as one word of a POSIX shell, whatever it holds: in single quotes,
/// each single quote written as `'\''`.
fn shell_word(s: &str) -> String {
    format!("'{}'", s.replace('\'', "'\\''"))
}

/// `s` as one argument of an `#SBATCH` line, which sbatch splits at white
/// space and cuts at a `#` outside quotes: in double quotes. (Slurm 22's
/// parser takes no backslash escapes, so `s` must hold no `"` or `\`,
/// which [`scriptable`] refuses.)
fn sbatch_word(s: &str) -> String {
    debug_assert!(!s.contains(['"', '\\']), "{s}");
    format!("\"{s}\"")
}

/// `path` as text a script can carry, or why it cannot: it must be UTF-8
/// and free of control characters (a newline would end the line it is on),
/// of `%`, which Slurm's output file names read as a pattern, and of `"`
/// and `\`, which an `#SBATCH` line cannot quote.
fn scriptable<'a>(what: &str, path: &'a Path) -> Result<&'a str, SweepError> {
    let refuse = |why: &str| FormatError::Output {
        path: path.to_path_buf(),
        message: format!(
            "cannot go into a Slurm script as the {what}: {why}; choose a folder without it"
        ),
    };
    let s = path.to_str().ok_or_else(|| refuse("it is not UTF-8"))?;
    if let Some(c) = s.chars().find(|c| c.is_control()) {
        return Err(refuse(&format!(
            "it holds the control character {}",
            c.escape_default()
        ))
        .into());
    }
    if s.contains('%') {
        return Err(refuse("it holds '%', which Slurm's file names take for a pattern").into());
    }
    if let Some(c) = s.chars().find(|c| matches!(c, '"' | '\\')) {
        return Err(refuse(&format!(
            "it holds '{c}', which an #SBATCH line cannot quote"
        ))
        .into());
    }
    Ok(s)
}

/// Refuse, before anything is written, a `cg` binary or a sweep folder
/// (as an absolute path) that no script can carry.
pub fn check_paths(cg: &Path, dir: &Path) -> Result<(), SweepError> {
    scriptable("cg binary", cg)?;
    scriptable("sweep folder", dir)?;
    Ok(())
}

/// The scripts that run points `tasks` of the sweep in folder `dir` (an
/// absolute path, as the nodes see it) with the `cg` binary `cg`, then
/// summarise it. Every path is quoted for the shell (and escaped for
/// sbatch in `#SBATCH` lines), so no folder name can add to a script; a
/// path that cannot be carried at all is refused.
pub fn scripts(cg: &Path, dir: &Path, tasks: &[usize], o: &Options) -> Result<Scripts, SweepError> {
    let (cg, d) = (
        scriptable("cg binary", cg)?,
        scriptable("sweep folder", dir)?,
    );
    for (flag, value) in [("--partition", &o.partition), ("--time", &o.time)] {
        if let Some(v) = value
            && (v.is_empty()
                || !v
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || "_-.,:".contains(c)))
        {
            return Err(ModelError::Config(format!(
                "{flag} {}: only letters, digits and _ - . , : may go into a Slurm script",
                cg_model::excerpt::quote(v)
            ))
            .into());
        }
    }
    let mut head = format!(
        "#!/bin/bash\n#SBATCH --job-name=cg-sweep\n#SBATCH --cpus-per-task={}\n",
        o.cpus_per_task.unwrap_or(1)
    );
    if let Some(p) = &o.partition {
        head.push_str(&format!("#SBATCH --partition={p}\n"));
    }
    if let Some(t) = &o.time {
        head.push_str(&format!("#SBATCH --time={t}\n"));
    }
    let requeue = if o.requeue {
        "#SBATCH --requeue\n#SBATCH --signal=B:USR1@120\n# at the limit: requeue; the requeued task resumes from its checkpoint\ntrap 'scontrol requeue \"$SLURM_JOB_ID\"; kill -TERM \"$child\" 2>/dev/null; exit 0' USR1\n"
    } else {
        ""
    };
    let list: Vec<String> = tasks.iter().map(usize::to_string).collect();
    let log = |name: &str| sbatch_word(&format!("{d}/{FOLDER}/{name}"));
    let (cg, d) = (shell_word(cg), shell_word(d));
    Ok(Scripts {
        array: (!tasks.is_empty()).then(|| format!(
            "{head}#SBATCH --array={}\n#SBATCH --output={}\n{requeue}{cg} sweep {d} --task \"$SLURM_ARRAY_TASK_ID\" --threads \"${{SLURM_CPUS_PER_TASK:-1}}\" &\nchild=$!\nwait \"$child\"\n",
            list.join(",") + if o.one_at_a_time { "%1" } else { "" },
            log("task_%A_%a.out")
        )),
        summary: format!(
            "{head}#SBATCH --output={}\nset -e\n{cg} sweep {d} --summarise\n",
            log("summary_%j.out")
        ),
    })
}

/// Write `s` into `dir/slurm/` as `array.sh` (if it has tasks) and
/// `summary.sh`, each atomically. Returns their paths, array first.
pub fn write(dir: &Path, s: &Scripts) -> Result<(Option<PathBuf>, PathBuf), SweepError> {
    let sdir = dir.join(FOLDER);
    cg_format::atomic::create_dir(&sdir)?;
    let summary = sdir.join("summary.sh");
    cg_format::atomic::write(&summary, s.summary.as_bytes())?;
    let array = match &s.array {
        Some(text) => {
            let path = sdir.join("array.sh");
            cg_format::atomic::write(&path, text.as_bytes())?;
            Some(path)
        }
        None => None,
    };
    Ok((array, summary))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_array_runs_the_listed_tasks_and_the_summary_the_sweep() {
        let o = Options {
            cpus_per_task: Some(4),
            partition: Some("short".into()),
            time: Some("2:00:00".into()),
            requeue: false,
            one_at_a_time: false,
        };
        let s = scripts(
            Path::new("/opt/cg"),
            Path::new("/scratch/sw"),
            &[0, 3, 7],
            &o,
        )
        .unwrap();
        let array = s.array.unwrap();
        for text in [&array, &s.summary] {
            assert!(text.starts_with("#!/bin/bash\n"));
            for line in [
                "#SBATCH --cpus-per-task=4",
                "#SBATCH --partition=short",
                "#SBATCH --time=2:00:00",
            ] {
                assert!(text.lines().any(|l| l == line), "{line} missing:\n{text}");
            }
        }
        assert!(array.lines().any(|l| l == "#SBATCH --array=0,3,7"));
        // a chain's tasks run one at a time
        let chain = Options {
            one_at_a_time: true,
            ..o.clone()
        };
        let s2 = scripts(
            Path::new("/opt/cg"),
            Path::new("/scratch/sw"),
            &[2, 3],
            &chain,
        )
        .unwrap();
        assert!(
            s2.array
                .unwrap()
                .lines()
                .any(|l| l == "#SBATCH --array=2,3%1")
        );
        assert!(array.contains(
            "'/opt/cg' sweep '/scratch/sw' --task \"$SLURM_ARRAY_TASK_ID\" --threads \"${SLURM_CPUS_PER_TASK:-1}\""
        ));
        assert!(
            array
                .lines()
                .any(|l| l == "#SBATCH --output=\"/scratch/sw/slurm/task_%A_%a.out\"")
        );
        assert!(!array.contains("--requeue"));
        assert!(
            s.summary
                .ends_with("'/opt/cg' sweep '/scratch/sw' --summarise\n")
        );
        // requeue: the signal before the limit, and a trap that requeues
        let s = scripts(
            Path::new("/opt/cg"),
            Path::new("/scratch/sw"),
            &[1],
            &Options {
                requeue: true,
                ..Options::default()
            },
        )
        .unwrap();
        let array = s.array.unwrap();
        assert!(array.contains("#SBATCH --requeue\n#SBATCH --signal=B:USR1@120\n"));
        assert!(array.contains("trap 'scontrol requeue"));
        assert!(array.lines().any(|l| l == "#SBATCH --cpus-per-task=1"));
        assert!(!array.contains("--partition") && !array.contains("--time"));
        // nothing to run: no array, still the summary
        let s = scripts(Path::new("cg"), Path::new("/s"), &[], &Options::default()).unwrap();
        assert!(s.array.is_none() && s.summary.contains("--summarise"));
    }

    #[test]
    fn written_scripts_land_in_the_slurm_folder_whole() {
        let tmp = tempfile::tempdir().unwrap();
        let s = scripts(Path::new("cg"), tmp.path(), &[0], &Options::default()).unwrap();
        let (a, b) = write(tmp.path(), &s).unwrap();
        assert_eq!(std::fs::read_to_string(a.unwrap()).ok(), s.array);
        assert_eq!(std::fs::read_to_string(b).unwrap(), s.summary);
        let left: Vec<_> = std::fs::read_dir(tmp.path().join(FOLDER))
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(left.len(), 2, "temporaries left: {left:?}");
    }

    /// The words sbatch makes of an `#SBATCH` line's argument, as its own
    /// parser does: a backslash takes the next character as it is, quotes
    /// group, white space splits, an unescaped `#` ends the line.
    fn sbatch_split(line: &str) -> Vec<String> {
        let (mut words, mut cur, mut quote, mut chars) =
            (Vec::new(), None::<String>, None, line.chars());
        while let Some(c) = chars.next() {
            match (c, quote) {
                ('\\', _) => cur.get_or_insert_default().extend(chars.next()),
                (q, Some(open)) if q == open => quote = None,
                (c, Some(_)) => cur.get_or_insert_default().push(c),
                ('"' | '\'', None) => {
                    quote = Some(c);
                    cur.get_or_insert_default();
                }
                ('#', None) => break,
                (c, None) if c.is_whitespace() => words.extend(cur.take()),
                (c, None) => cur.get_or_insert_default().push(c),
            }
        }
        words.extend(cur);
        words
    }

    #[test]
    fn hostile_folder_names_stay_one_word() {
        let tmp = tempfile::tempdir().unwrap();
        let pwned = tmp.path().join("PWNED");
        for name in [
            "x$(touch PWNED)y",
            "with space",
            "it's `touch PWNED`",
            "semi;touch PWNED;#hash",
        ] {
            let dir = tmp.path().join(name);
            // the shell: a fake cg that prints each argument on its line
            let s = scripts(
                Path::new("/usr/bin/printf"),
                &dir,
                &[0],
                &Options::default(),
            )
            .unwrap();
            let body = s.summary.replacen(
                "'/usr/bin/printf' sweep",
                "'/usr/bin/printf' '%s\\n' sweep",
                1,
            );
            let out = std::process::Command::new("bash")
                .arg("-c")
                .arg(&body)
                .current_dir(tmp.path())
                .output()
                .unwrap();
            let words: Vec<&str> = std::str::from_utf8(&out.stdout).unwrap().lines().collect();
            assert_eq!(words.first().copied(), Some("sweep"), "{name}: {body}");
            assert_eq!(words.get(1).copied(), dir.to_str(), "{name}: {body}");
            assert!(!pwned.exists(), "{name} ran a command: {body}");
            // sbatch: the output directive is one word, the folder whole
            let array = s.array.unwrap();
            let line = array
                .lines()
                .find(|l| l.starts_with("#SBATCH --output="))
                .unwrap();
            let words = sbatch_split(line.strip_prefix("#SBATCH ").unwrap());
            assert_eq!(
                words,
                [format!("--output={}/slurm/task_%A_%a.out", dir.display())],
                "{name}: {line}"
            );
        }
        // what no script can carry is refused, naming the folder
        for name in [
            "new\nline",
            "cr\rhere",
            "per%cent",
            "dou\"ble",
            "back\\slash",
        ] {
            let e = scripts(
                Path::new("cg"),
                &tmp.path().join(name),
                &[0],
                &Options::default(),
            )
            .unwrap_err()
            .to_string();
            assert!(e.contains("Slurm script"), "{e}");
        }
        for (partition, time) in [
            (Some("a\n#SBATCH --x"), None),
            (None, Some("1:00 ; rm")),
            (Some(""), None),
        ] {
            let o = Options {
                partition: partition.map(str::to_string),
                time: time.map(str::to_string),
                ..Options::default()
            };
            assert!(scripts(Path::new("cg"), Path::new("/s"), &[0], &o).is_err());
        }
    }
}
