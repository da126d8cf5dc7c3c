//! `cg bench`: particle-steps per second of the shear loop.

use cg_engine::bench::Bench;

use crate::args::BenchArgs;
use crate::error::CliError;

/// Prepare once, then time each requested thread count.
pub fn run(a: BenchArgs) -> Result<(), CliError> {
    let params = a.params.params()?;
    if a.steps == 0 {
        return Err(CliError::Usage("--steps must be at least 1".into()));
    }
    let mut bench = Bench::new(&params, a.warmup)?;
    let mut reports = Vec::new();
    for _ in 0..a.repeat.max(1) {
        for &t in &a.threads {
            let r = bench.time(a.steps, t)?;
            if !a.json {
                println!(
                    "n {} phi {} rate {} threads {}: {:.3e} particle-steps/s ({:.1} ns each), {} steps in {:.2} s, \
                     {} list builds, {:.1} neighbours/particle, {:.0} bytes/particle; integrate {:.2} s, broad {:.2} s, narrow {:.2} s",
                    r.n,
                    r.phi,
                    r.rate,
                    r.threads,
                    r.particle_steps_per_second,
                    r.ns_per_particle_step,
                    r.steps,
                    r.seconds,
                    r.neighbor_rebuilds,
                    r.neighbors_per_particle,
                    r.bytes_per_particle,
                    r.stage_seconds[0],
                    r.stage_seconds[1],
                    r.stage_seconds[2]
                );
            }
            reports.push(r);
        }
    }
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&reports).expect("serialises")
        );
    }
    Ok(())
}
