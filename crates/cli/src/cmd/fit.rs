//! `cg fit`: a constitutive model fitted to a sweep's summaries
//! (`cg_analysis::fit`).

use cg_analysis::fit::{GroupFit, Model, SHI_PAPER};

use clap::ValueEnum;

use crate::args::{FitArgs, FitModel};
use crate::error::CliError;

/// Fit and print; fails (exit 1) when no group could be fitted, and with
/// `--strict` when a model does not describe a group within its errors.
pub fn run(a: FitArgs) -> Result<(), CliError> {
    let mut files = Vec::new();
    for path in &a.summaries {
        files.push(super::summary_of(path)?);
    }
    let (rows, repeated) = cg_analysis::table::read_all(&files)?;
    if repeated > 0 {
        eprintln!(
            "cg fit: {repeated} rows repeat rows given before (the same run twice) and are counted once"
        );
    }
    let rows: Vec<_> = rows
        .into_iter()
        .filter(|r| {
            a.phi
                .as_ref()
                .is_none_or(|p| p.iter().any(|x| (x - r.phi).abs() < 1e-9))
        })
        .filter(|r| a.min_rate.is_none_or(|m| r.shear_rate >= m * (1.0 - 1e-12)))
        .filter(|r| a.max_rate.is_none_or(|m| r.shear_rate <= m * (1.0 + 1e-12)))
        .collect();
    if rows.is_empty() {
        return Err(CliError::Usage(
            "no run of the summaries is left by --phi, --min-rate and --max-rate".into(),
        ));
    }
    let model = match a.model {
        FitModel::Bagnold => Model::Bagnold,
        FitModel::Shi => Model::Shi,
        FitModel::Jamming => Model::Jamming,
        FitModel::DragPlateau => Model::DragPlateau,
        FitModel::Dilatancy => Model::Dilatancy,
    };
    let fits = model.fit(&rows);
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&Json { model, fits: &fits }).expect("serialises")
        );
    } else {
        print(model, &fits);
    }
    if let Some(stem) = &a.plot {
        if let Some(dir) = stem.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| CliError::io(dir, e))?;
        }
        for f in crate::plot::fit_figure(model, &fits, stem)? {
            // the JSON keeps standard output to itself
            eprintln!("{}", f.display());
        }
    }
    let misfits: Vec<String> = fits
        .iter()
        .filter(|g| g.fit.as_ref().is_ok_and(|f| f.misfit.is_some()))
        .map(|g| {
            g.phi
                .map_or("all points".to_string(), |p| format!("phi {p}"))
        })
        .collect();
    if a.strict && !misfits.is_empty() {
        return Err(CliError::Failed(format!(
            "the model does not describe the data within their errors at {} (--strict)",
            misfits.join(", ")
        )));
    }
    if fits.iter().all(|g| g.fit.is_err()) {
        return Err(CliError::Failed(format!(
            "{}: no group of the summaries could be fitted (why is said for each group above{})",
            a.model
                .to_possible_value()
                .map_or("model".into(), |v| v.get_name().to_string()),
            if a.json { ", as its \"Err\"" } else { "" }
        )));
    }
    Ok(())
}

#[derive(serde::Serialize)]
struct Json<'a> {
    model: Model,
    fits: &'a [GroupFit],
}

fn print(model: Model, fits: &[GroupFit]) {
    for g in fits {
        let group = g
            .phi
            .map_or("all points".to_string(), |p| format!("phi {p}"));
        match &g.fit {
            Err(why) => println!("{group} ({} points): no fit: {why}", g.points),
            Ok(f) => {
                println!(
                    "{group} ({} points): chi-square {:.3} for {} degrees of freedom (reduced {:.3})",
                    g.points,
                    f.chi2,
                    f.dof,
                    f.reduced_chi2()
                );
                for k in 0..f.values.len() {
                    let paper = if model == Model::Shi {
                        format!("   (Shi et al. {})", SHI_PAPER[k])
                    } else {
                        String::new()
                    };
                    println!(
                        "  {:<7} {:.6e} +- {:.2e}{paper}",
                        f.names[k], f.values[k], f.errors[k]
                    );
                }
                if let Some(verdict) = &f.misfit {
                    println!(
                        "  {verdict}: the parameters describe the trend, not a law the data follow"
                    );
                }
                let worst = g
                    .data
                    .iter()
                    .max_by(|a, b| a.residual().abs().total_cmp(&b.residual().abs()));
                if let Some(w) = worst {
                    println!(
                        "  largest residual {:+.2} standard errors (phi {}, rate {:e}); all in --json",
                        w.residual(),
                        w.phi,
                        w.shear_rate
                    );
                }
            }
        }
    }
}
