//! `cg contact`: the contact law's constants, analytic and measured.

use cg_engine::collision;

use crate::args::ContactArgs;
use crate::error::CliError;

/// Collide two particles and print what the contact law promised and did.
pub fn run(a: ContactArgs) -> Result<(), CliError> {
    let params = a.params.params()?;
    let d = params.derived();
    let c = collision::collide(
        &params,
        a.r1.unwrap_or(d.r_min),
        a.r2.unwrap_or(d.r_min),
        a.speed,
    )?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&c).expect("serialises"));
        return Ok(());
    }
    println!(
        "linear spring-dashpot, radii {} and {}, approach speed {}",
        c.r1, c.r2, c.speed
    );
    println!("  k_n      {:.6e}  (mass/time^2)", c.k_n);
    println!(
        "  gamma_n  {:.6e}  (mass/time, set by e_n = {} for the smallest pair)",
        c.gamma_n, params.contact.restitution
    );
    println!(
        "  dt       {:.6e}  (t_c of the smallest pair / {})",
        c.dt, params.numerics.steps_per_contact
    );
    println!("              analytic      measured      rel. difference");
    println!(
        "  t_c      {:>12.6} {:>12.6}  {:>12.2e}",
        c.t_c,
        c.t_c_measured,
        c.t_c_measured / c.t_c - 1.0
    );
    println!(
        "  e_n      {:>12.6} {:>12.6}  {:>12.2e}",
        c.e_n,
        c.e_n_measured,
        c.e_n_measured / c.e_n - 1.0
    );
    println!(
        "  largest overlap {:.4e} ({:.2} % of the smaller radius)",
        c.max_overlap,
        100.0 * c.max_overlap / c.r1.min(c.r2)
    );
    Ok(())
}
