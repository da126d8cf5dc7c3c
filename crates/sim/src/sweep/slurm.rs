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

use crate::error::SimError;

/// Folder of the scripts and the jobs' logs, inside the sweep folder.
pub const FOLDER: &str = "slurm";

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

/// The scripts that run points `tasks` of the sweep in folder `dir` (an
/// absolute path, as the nodes see it) with the `cg` binary `cg`, then
/// summarise it.
pub fn scripts(cg: &Path, dir: &Path, tasks: &[usize], o: &Options) -> Scripts {
    let (cg, d) = (cg.display(), dir.display());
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
    Scripts {
        array: (!tasks.is_empty()).then(|| format!(
            "{head}#SBATCH --array={}\n#SBATCH --output={d}/{FOLDER}/task_%A_%a.out\n{requeue}{cg} sweep {d} --task \"$SLURM_ARRAY_TASK_ID\" --threads \"${{SLURM_CPUS_PER_TASK:-1}}\" &\nchild=$!\nwait \"$child\"\n",
            list.join(",")
        )),
        summary: format!(
            "{head}#SBATCH --output={d}/{FOLDER}/summary_%j.out\nset -e\n{cg} sweep {d} --summarise\n"
        ),
    }
}

/// Write `s` into `dir/slurm/` as `array.sh` (if it has tasks) and
/// `summary.sh`, each atomically. Returns their paths, array first.
pub fn write(dir: &Path, s: &Scripts) -> Result<(Option<PathBuf>, PathBuf), SimError> {
    let sdir = dir.join(FOLDER);
    std::fs::create_dir_all(&sdir).map_err(|e| SimError::io(&sdir, e))?;
    let summary = sdir.join("summary.sh");
    crate::atomic::write(&summary, s.summary.as_bytes())?;
    let array = match &s.array {
        Some(text) => {
            let path = sdir.join("array.sh");
            crate::atomic::write(&path, text.as_bytes())?;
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
        };
        let s = scripts(
            Path::new("/opt/cg"),
            Path::new("/scratch/sw"),
            &[0, 3, 7],
            &o,
        );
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
        assert!(array.contains(
            "/opt/cg sweep /scratch/sw --task \"$SLURM_ARRAY_TASK_ID\" --threads \"${SLURM_CPUS_PER_TASK:-1}\""
        ));
        assert!(!array.contains("--requeue"));
        assert!(
            s.summary
                .ends_with("/opt/cg sweep /scratch/sw --summarise\n")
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
        );
        let array = s.array.unwrap();
        assert!(array.contains("#SBATCH --requeue\n#SBATCH --signal=B:USR1@120\n"));
        assert!(array.contains("trap 'scontrol requeue"));
        assert!(array.lines().any(|l| l == "#SBATCH --cpus-per-task=1"));
        assert!(!array.contains("--partition") && !array.contains("--time"));
        // nothing to run: no array, still the summary
        let s = scripts(Path::new("cg"), Path::new("/s"), &[], &Options::default());
        assert!(s.array.is_none() && s.summary.contains("--summarise"));
    }

    #[test]
    fn written_scripts_land_in_the_slurm_folder_whole() {
        let tmp = tempfile::tempdir().unwrap();
        let s = scripts(Path::new("cg"), tmp.path(), &[0], &Options::default());
        let (a, b) = write(tmp.path(), &s).unwrap();
        assert_eq!(std::fs::read_to_string(a.unwrap()).ok(), s.array);
        assert_eq!(std::fs::read_to_string(b).unwrap(), s.summary);
        let left: Vec<_> = std::fs::read_dir(tmp.path().join(FOLDER))
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(left.len(), 2, "temporaries left: {left:?}");
    }
}
