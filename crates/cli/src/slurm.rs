//! Slurm: a sweep as a job array (one task per unfinished point, reading
//! its point from the manifest), plus a dependent job that summarises the
//! sweep and draws the figures when the array is done.
//!
//! A task that runs into the wall-time limit loses at most the work since
//! its last snapshot: with `--requeue` the array asks Slurm for a signal two
//! minutes before the limit and requeues itself, and the requeued task
//! resumes from the checkpoint; without it, submitting the sweep again
//! (`cg sweep DIR --slurm`) sends only the points not yet finished.

use std::path::Path;
use std::process::Command;

use crate::args::SweepArgs;
use crate::error::CliError;
use crate::liveness::{State, state};
use crate::sweep::Manifest;

/// Write the scripts into `DIR/slurm/` and, unless `--dry-run`, submit them.
pub fn submit(dir: &Path, m: &Manifest, a: &SweepArgs) -> Result<(), CliError> {
    let todo: Vec<usize> = (0..m.points.len())
        .filter(|&k| !matches!(state(dir, &m.points[k]).0, State::Finished | State::Running))
        .collect();
    let sdir = dir.join("slurm");
    std::fs::create_dir_all(&sdir).map_err(|e| CliError::io(&sdir, e))?;
    let exe = std::env::current_exe().map_err(|e| CliError::io("cg", e))?;
    let abs = std::fs::canonicalize(dir).map_err(|e| CliError::io(dir, e))?;
    let (cg, d) = (exe.display(), abs.display());
    let cpus = a.cpus_per_task.unwrap_or(1);
    let mut head =
        format!("#!/bin/bash\n#SBATCH --job-name=cg-sweep\n#SBATCH --cpus-per-task={cpus}\n");
    if let Some(p) = &a.partition {
        head.push_str(&format!("#SBATCH --partition={p}\n"));
    }
    if let Some(t) = &a.time {
        head.push_str(&format!("#SBATCH --time={t}\n"));
    }
    let write = |name: &str, text: String| -> Result<std::path::PathBuf, CliError> {
        let path = sdir.join(name);
        std::fs::write(&path, text).map_err(|e| CliError::io(&path, e))?;
        Ok(path)
    };
    let summary = write(
        "summary.sh",
        format!(
            "{head}#SBATCH --output={d}/slurm/summary_%j.out\nset -e\n{cg} sweep {d} --summarise\n"
        ),
    )?;
    if todo.is_empty() {
        println!(
            "{}: every point is finished or running; nothing to submit",
            dir.display()
        );
        return Ok(());
    }
    let list: Vec<String> = todo.iter().map(|k| k.to_string()).collect();
    let requeue = if a.requeue {
        "#SBATCH --requeue\n#SBATCH --signal=B:USR1@120\n# at the limit: requeue; the requeued task resumes from its checkpoint\ntrap 'scontrol requeue \"$SLURM_JOB_ID\"; kill -TERM \"$child\" 2>/dev/null; exit 0' USR1\n"
    } else {
        ""
    };
    let array = write(
        "array.sh",
        format!(
            "{head}#SBATCH --array={}\n#SBATCH --output={d}/slurm/task_%A_%a.out\n{requeue}{cg} sweep {d} --task \"$SLURM_ARRAY_TASK_ID\" --threads \"${{SLURM_CPUS_PER_TASK:-1}}\" &\nchild=$!\nwait \"$child\"\n",
            list.join(",")
        ),
    )?;
    if a.dry_run {
        println!(
            "wrote {} ({} tasks) and {}; not submitted (--dry-run)",
            array.display(),
            todo.len(),
            summary.display()
        );
        return Ok(());
    }
    let sbatch = |args: &[&str]| -> Result<String, CliError> {
        let out = Command::new("sbatch").args(args).output().map_err(|e| {
            CliError::Failed(format!(
                "cannot run sbatch ({e}): is Slurm installed? --dry-run writes the scripts only"
            ))
        })?;
        if !out.status.success() {
            return Err(CliError::Failed(format!(
                "sbatch failed: {}",
                String::from_utf8_lossy(&out.stderr).trim()
            )));
        }
        Ok(String::from_utf8_lossy(&out.stdout)
            .trim()
            .split(';')
            .next()
            .unwrap_or("")
            .to_string())
    };
    let job = sbatch(&["--parsable", &array.to_string_lossy()])?;
    let dep = format!("--dependency=afterany:{job}");
    let sjob = sbatch(&["--parsable", &dep, &summary.to_string_lossy()])?;
    println!(
        "submitted array job {job} ({} tasks) and summary job {sjob} (after it)",
        todo.len()
    );
    Ok(())
}
