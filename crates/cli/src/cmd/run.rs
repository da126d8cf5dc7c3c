//! `cg run`: one simulation into a folder, or the continuation of one.

use cg_engine::run::{self, RunReport};

use crate::args::{ParamFlags, RunArgs};
use crate::error::CliError;
use crate::progress::RunBar;

/// Run or resume, then report.
pub fn run(a: RunArgs) -> Result<(), CliError> {
    if let Some(warning) = cg_engine::threads::check_threads(a.threads)? {
        eprintln!("warning: {warning}");
    }
    crate::signals::catch()?;
    let report = if let Some(dir) = &a.resume {
        let extend = a.params.strain;
        let others = ParamFlags {
            strain: None,
            ..a.params.clone()
        };
        if others.config.is_some() || others.params_given() {
            return Err(CliError::Usage(
                "--resume continues a run with its own parameters (DIR/run.toml); drop the parameter flags \
                 (only --strain S may be given, to extend the run to a total strain S)"
                    .into(),
            ));
        }
        let mut bar = RunBar::new(&dir.display().to_string());
        let r = run::resume(dir, a.threads, extend, &mut |p| {
            crate::signals::control(p, bar.update(p))
        });
        bar.finish();
        r?
    } else {
        let dir = a
            .out
            .as_ref()
            .expect("clap requires --out without --resume");
        cg_format::folder::refuse_run_file(dir)?;
        let params = a.params.params()?;
        let mut bar = RunBar::new(&dir.display().to_string());
        let r = run::start(&params, dir, a.threads, &mut |p| {
            crate::signals::control(p, bar.update(p))
        });
        bar.finish();
        r?
    };
    print_report(&report, a.verbose);
    if !report.finished {
        return Err(CliError::Interrupted(format!(
            "{}: stopped by a signal at strain {:.4}; `cg run --resume {}` goes on from its last checkpoint",
            report.dir.display(),
            report.strain,
            report.dir.display()
        )));
    }
    Ok(())
}

fn print_report(r: &RunReport, verbose: bool) {
    for note in &r.notes {
        eprintln!("note: {note}");
    }
    if r.steps == 0 {
        println!(
            "{}: already finished at strain {:.4}; nothing to do",
            r.dir.display(),
            r.strain
        );
        return;
    }
    let wall = r.wall.as_secs_f64();
    println!(
        "{}: {} steps to strain {:.4} in {:.1} s ({:.0} ns per particle-step; preparation {:.1} s, output {:.2} s)",
        r.dir.display(),
        r.steps,
        r.strain,
        wall,
        1e9 / r.particle_steps_per_second(),
        r.prepare_wall.as_secs_f64(),
        r.output.as_secs_f64()
    );
    if verbose {
        let t = &r.timers;
        let builds = format!(" ({} list builds)", r.list_builds);
        for (stage, d, extra) in [
            ("integrate", t.integrate, ""),
            ("broad phase", t.broad_phase, builds.as_str()),
            ("narrow phase", t.narrow_phase, ""),
            ("observe", t.observe, ""),
            ("output", r.output, ""),
        ] {
            let pct = 100.0 * d.as_secs_f64() / wall.max(1e-12);
            println!("  {stage:<12} {:8.3} s {pct:5.1} %{extra}", d.as_secs_f64());
        }
        println!(
            "  memory       {:8.0} bytes per particle",
            r.bytes_per_particle
        );
    }
}
