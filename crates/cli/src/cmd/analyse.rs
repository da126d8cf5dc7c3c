//! `cg analyse`: one run's steady state, as JSON or a table.

use crate::args::AnalyseArgs;
use crate::error::CliError;
use cg_analysis::analyse;

/// Analyse and print.
pub fn run(a: AnalyseArgs) -> Result<(), CliError> {
    let s = analyse(&a.run, a.from_strain, !a.no_structure)?;
    super::note_unreadable_checkpoint(std::path::Path::new(&s.dir));
    if a.json {
        println!("{}", serde_json::to_string_pretty(&s).expect("serialises"));
        return Ok(());
    }
    let pm = |v: f64, e: f64| format!("{v:.5e} +- {e:.1e}");
    // what was imposed heads the report; what a servo made of it follows
    let volume = match s.pressure_target {
        Some(p) => format!("pressure {p}"),
        None => format!("phi {}", s.phi),
    };
    let flow = match s.shear_stress_target {
        Some(t) => format!("shear stress {t}"),
        None => format!("shear rate {}", s.shear_rate),
    };
    println!(
        "{} ({volume}, {flow}, N {}, status {})",
        s.dir, s.n, s.status
    );
    if let Some(err) = s.phi_err {
        println!("  phi           {}", pm(s.phi, err));
    }
    if let Some(err) = s.shear_rate_err {
        println!("  shear rate    {}", pm(s.shear_rate, err));
    }
    println!("  model         {}", s.model);
    println!(
        "  window        strain {:.3} to {:.3}: {}",
        s.strain_discarded,
        s.strain_total,
        if s.steady {
            "steady".to_string()
        } else {
            format!("NOT steady ({})", s.steady_note)
        }
    );
    println!("  p             {}", pm(s.p, s.p_err));
    println!("  tau           {}", pm(s.tau, s.tau_err));
    println!("  eta           {}", pm(s.eta, s.eta_err));
    println!("  mu = tau/p    {}", pm(s.mu, s.mu_err));
    println!("  I             {}", pm(s.I, s.I_err));
    println!("  p*            {:.5e}", s.p_star);
    println!(
        "  T_g           {:.5e}   T* {}",
        s.temperature,
        pm(s.T_star, s.T_star_err)
    );
    println!("  coordination  {:.3}", s.coordination);
    if let (Some(n1), Some(e1), Some(n2), Some(e2)) = (s.n1, s.n1_err, s.n2, s.n2_err) {
        println!(
            "  N1 = sxx-syy  {}   N2 = syy-szz {}",
            pm(n1, e1),
            pm(n2, e2)
        );
    }
    if let (Some(a), Some(s1), Some(s2), Some(s3)) = (s.stress_angle, s.s1, s.s2, s.s3) {
        println!(
            "  principal     stresses {s1:.5e} {s2:.5e} {s3:.5e}; major at {a:.2} deg (Newtonian 45)"
        );
    }
    if let (Some(a), Some(e), Some(t)) =
        (s.fabric_anisotropy, s.fabric_anisotropy_err, s.fabric_angle)
    {
        println!(
            "  fabric        anisotropy |R'| {}; major at {t:.2} deg; alignment with the stress {:.4}",
            pm(a, e),
            s.stress_fabric_alignment.unwrap_or(f64::NAN)
        );
    }
    if let (Some(r), Some(d)) = (s.energy_residual, s.drag_share) {
        println!(
            "  energy        balance residual {r:.1e} of the shear's work; the drag takes {:.1} % of the dissipation",
            100.0 * d
        );
    }
    println!(
        "  errors from {} blocks of {} series rows ({}, the slowest to decorrelate{})",
        s.blocks,
        s.block,
        s.blocks_of,
        if s.errors_reliable {
            ""
        } else {
            "; fewer than 8 blocks: rough, run longer"
        }
    );
    match (s.layered, s.shear_band) {
        (Some(l), Some(b)) => println!(
            "  structure     layered {l} ({} layers, order {:.3}{}), shear band {b} (localisation {:.2}{})",
            s.layer_count.unwrap_or(0),
            s.layer_order.unwrap_or(0.0),
            s.onset_strain
                .map_or(String::new(), |o| format!(", onset at strain {o:.2}")),
            s.localisation.unwrap_or(0.0),
            s.band_noise_floor
                .map_or(String::new(), |f| format!(", noise floor {f:.2}"))
        ),
        _ => println!("  structure     no verdict (too few snapshots in the window)"),
    }
    Ok(())
}
