//! `cg demo`: the README's main job. A small built-in sweep (data/demo.toml)
//! run on every core, analysed, and drawn as the paper's flow curves and a
//! layering snapshot.

use std::time::Instant;

use cg_sweep::{MANIFEST, open_or_create, run_dir};

use crate::args::DemoArgs;
use crate::cmd::sweep;
use crate::error::CliError;

/// The built-in demo sweep.
const DEMO: &str = include_str!("../../../../data/demo.toml");

/// Run the demo sweep and draw its figures.
pub fn run(a: DemoArgs) -> Result<(), CliError> {
    let t = Instant::now();
    std::fs::create_dir_all(&a.out).map_err(|e| CliError::io(&a.out, e))?;
    let config = a.out.join("demo.toml");
    if !config.exists() {
        std::fs::write(&config, DEMO).map_err(|e| CliError::io(&config, e))?;
    }
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let runs = a.out.join("runs");
    eprintln!(
        "cg demo: sweep {} into {} ({} at a time)",
        config.display(),
        runs.display(),
        a.jobs.unwrap_or(cores)
    );
    // a demo run again continues its sweep
    let (runs, manifest) = if runs.join(MANIFEST).exists() {
        open_or_create(&runs, None, cg_sweep::MAX_POINTS)?
    } else {
        open_or_create(&config, Some(&runs), cg_sweep::MAX_POINTS)?
    };
    sweep::run_local(&runs, &manifest, Some(a.jobs.unwrap_or(cores)), Some(1))?;
    sweep::summarise(&runs, &manifest)?;
    // the paper's Figure 3: the loosest packing at the slowest rate
    let phi_min = manifest
        .points
        .iter()
        .map(|p| p.params.system.phi)
        .fold(f64::INFINITY, f64::min);
    let rate_min = manifest
        .points
        .iter()
        .map(|p| p.params.shear.rate)
        .fold(f64::INFINITY, f64::min);
    if let Some(p) = manifest
        .points
        .iter()
        .find(|p| p.params.system.phi == phi_min && p.params.shear.rate == rate_min)
    {
        let files = crate::plot::snapshot(
            &run_dir(&runs, p),
            None,
            &runs.join("figures").join("snapshot"),
        )?;
        for f in files {
            println!("  {}", f.display());
        }
    }
    println!(
        "demo done in {:.0} s; figures in {}",
        t.elapsed().as_secs_f64(),
        runs.join("figures").display()
    );
    Ok(())
}
