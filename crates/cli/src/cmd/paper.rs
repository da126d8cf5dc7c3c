//! `cg paper`: the paper's study in one command. `plan` prints the groups
//! of runs that cg_sweep::paper lays out, with the rule behind each and its
//! cost at the speed a short calibration measures here; `run` runs them as
//! sweeps (one folder a group) and extends the runs the steady-state rule
//! finds short; `figures` draws Figures 2 to 5 from such a folder or from
//! the committed summaries.

use std::path::{Path, PathBuf};

use cg_engine::bench::Bench;
use cg_model::params::Params;
use cg_sweep::paper::{self, Group, Model};
use cg_sweep::{Longer, SUMMARY, open_or_create};
use serde::Serialize;

use crate::args::{PaperFiguresArgs, PaperPlanArgs, PaperRunArgs};
use crate::cmd::sweep;
use crate::error::CliError;

/// The states the calibration times: each volume fraction at a slow rate
/// (lists rarely rebuilt) and a fast one.
const CALIBRATION_RATES: [f64; 2] = [1e-4, 0.1];

/// Nanoseconds per particle-step at each (phi, rate) of the calibration.
struct Speed(Vec<(f64, f64, f64)>);

impl Speed {
    /// Time 1000 steps of each calibration state at N = 4096 on one thread
    /// (after 500 to leave the start), under `model`.
    fn calibrate(model: Model) -> Result<Self, CliError> {
        let base = Params::from_toml(model.base())?;
        let mut out = Vec::new();
        for &phi in &paper::PHI {
            for &rate in &CALIBRATION_RATES {
                let mut p = base.clone();
                p.system.n = 4096;
                p.system.phi = phi;
                p.shear.rate = rate;
                let ns = Bench::new(&p, 500)?.time(1000, 1)?.ns_per_particle_step;
                eprintln!("calibrating: phi {phi}, rate {rate:e}: {ns:.0} ns a particle-step");
                out.push((phi, rate, ns));
            }
        }
        Ok(Self(out))
    }

    /// The speed at `phi` and `rate`: the calibration state of the nearest
    /// volume fraction and the nearest rate (in log).
    fn at(&self, phi: f64, rate: f64) -> f64 {
        self.0
            .iter()
            .min_by(|a, b| {
                let d = |s: &&(f64, f64, f64)| ((s.0 - phi).abs(), (s.1.ln() - rate.ln()).abs());
                d(a).partial_cmp(&d(b)).unwrap_or(std::cmp::Ordering::Equal)
            })
            .map_or(f64::NAN, |s| s.2)
    }
}

/// One run of the plan with its cost.
#[derive(Serialize)]
struct Costed {
    group: &'static str,
    rule: paper::Rule,
    name: String,
    phi: f64,
    rate: f64,
    seed: u64,
    n: usize,
    steps_per_contact: f64,
    /// The time step, time units.
    dt: f64,
    strain: f64,
    /// Time steps at the starting strain.
    steps: f64,
    /// Nanoseconds per particle-step assumed.
    ns: f64,
    /// Core-hours at the starting strain.
    core_hours: f64,
    /// Core-hours if the steady-state rule doubles its strain to the most.
    core_hours_at_most: f64,
}

fn costed(model: Model, speed: &dyn Fn(f64, f64) -> f64) -> Result<Vec<Costed>, CliError> {
    let mut out = Vec::new();
    for g in paper::groups() {
        for p in g.points(model)? {
            let (phi, rate) = (p.params.system.phi, p.params.shear.rate);
            let steps = paper::steps(&p.params);
            let ns = speed(phi, rate);
            let core_hours = ns * 1e-9 * g.n as f64 * steps / 3600.0;
            out.push(Costed {
                group: g.name,
                rule: g.rule,
                name: p.name,
                phi,
                rate,
                seed: p.params.system.seed,
                n: g.n,
                steps_per_contact: g.steps_per_contact,
                dt: p.params.derived().dt,
                strain: g.strain,
                steps,
                ns,
                core_hours,
                core_hours_at_most: core_hours * g.max_strain() / g.strain,
            });
        }
    }
    Ok(out)
}

/// Wall hours of `jobs` (core-hours each) on `cores` cores, one core a
/// run, the longest first (a sweep's or a Slurm array's queue).
fn wall_hours(jobs: &[f64], cores: usize) -> f64 {
    let mut sorted = jobs.to_vec();
    sorted.sort_by(|a, b| b.total_cmp(a));
    let mut load = vec![0.0f64; cores.max(1)];
    for j in sorted {
        let k = (0..load.len())
            .min_by(|&a, &b| load[a].total_cmp(&load[b]))
            .expect("at least one core");
        load[k] += j;
    }
    load.into_iter().fold(0.0, f64::max)
}

/// `cg paper plan`.
pub fn plan(a: PaperPlanArgs) -> Result<(), CliError> {
    let model: Model = a.model.into();
    if let Some(ns) = a.ns
        && !(1e-3..=1e9).contains(&ns)
    {
        return Err(CliError::Usage(format!(
            "--ns {ns}: give the nanoseconds a particle-step takes, between 1e-3 and 1e9"
        )));
    }
    let speed = match a.ns {
        Some(_) => None,
        None => Some(Speed::calibrate(model)?),
    };
    let at = |phi, rate| match (&speed, a.ns) {
        (Some(s), _) => s.at(phi, rate),
        (None, Some(ns)) => ns,
        (None, None) => unreachable!("one of the two is set"),
    };
    let runs = costed(model, &at)?;
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&runs).expect("serialises")
        );
        return Ok(());
    }
    let cores = a
        .cores
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    println!(
        "The paper's study under {} ({}): Table 2 and the layering points, {} runs",
        match model {
            Model::Paper => "the paper's model",
            Model::Ours => "our model",
        },
        paper::model_file(model),
        runs.len()
    );
    println!(
        "{:<18} {:<12} {:>5} {:>5} {:>7} {:>7} {:>11} {:>10} {:>10}",
        "group", "rule", "runs", "N", "dt", "strain", "part.-steps", "core-h", "at most"
    );
    let mut total = (0.0, 0.0);
    for g in paper::groups() {
        let mine: Vec<&Costed> = runs.iter().filter(|r| r.group == g.name).collect();
        let ch: f64 = mine.iter().map(|r| r.core_hours).sum();
        let most: f64 = mine.iter().map(|r| r.core_hours_at_most).sum();
        let ps: f64 = mine.iter().map(|r| r.steps * r.n as f64).sum();
        total = (total.0 + ch, total.1 + most);
        println!(
            "{:<18} {:<12} {:>5} {:>5} {:>7} {:>7} {:>11.2e} {:>10.3} {:>10.3}",
            g.name,
            g.rule.name(),
            mine.len(),
            g.n,
            format!("t_c/{}", g.steps_per_contact),
            g.strain,
            ps,
            ch,
            most
        );
    }
    let jobs: Vec<f64> = runs.iter().map(|r| r.core_hours).collect();
    println!(
        "total: {:.1} core-hours at the starting strains, {:.1} if every run doubles to the rule's limit; \
         {:.1} h wall on {cores} cores (one core a run, the longest first)",
        total.0,
        total.1,
        wall_hours(&jobs, cores)
    );
    match a.ns {
        Some(ns) => println!("speed: {ns} ns a particle-step, as given (--ns)"),
        None => println!(
            "speed: measured here just now (N 4096, one thread, each phi at rates {:?}; the nearest state \
             costs each point), so a loaded machine costs more",
            CALIBRATION_RATES
        ),
    }
    println!("\nrules:");
    for rule in paper::Rule::ALL {
        println!("  {}: {}", rule.name(), rule.reason());
    }
    println!(
        "  steady state: a run whose window drifts, whose errors are unreliable or whose eta error is above \
         {:.0} % doubles its strain, at most {} times (cg paper run)",
        100.0 * paper::MAX_RELATIVE_ERROR,
        paper::MAX_DOUBLINGS
    );
    Ok(())
}

/// The `longer` entries a group's sweep file already holds (the rule's
/// earlier extensions), none for a new file.
fn longer_of(file: &Path) -> Result<Vec<Longer>, CliError> {
    if !file.exists() {
        return Ok(Vec::new());
    }
    let text = cg_format::atomic::read_text(file, cg_format::atomic::MAX_TEXT)?.map_err(|_| {
        CliError::Usage(format!(
            "{}: not a text file: the folder holds something else than a cg paper run",
            file.display()
        ))
    })?;
    let one_line = |m: String| m.trim().replace('\n', " ");
    let table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
        CliError::Usage(format!(
            "{}: {}",
            file.display(),
            one_line(cg_model::excerpt::toml_error(&text, &e))
        ))
    })?;
    let Some(list) = table.get("sweep").and_then(|s| s.get("longer")) else {
        return Ok(Vec::new());
    };
    list.clone().try_into().map_err(|e: toml::de::Error| {
        CliError::Usage(format!(
            "{}: [sweep] longer: {}",
            file.display(),
            one_line(e.to_string())
        ))
    })
}

/// `cg paper run`.
pub fn run(a: PaperRunArgs) -> Result<(), CliError> {
    let model: Model = a.model.into();
    let all = paper::groups();
    if let Some(bad) = a.group.iter().find(|g| !all.iter().any(|x| x.name == *g)) {
        return Err(CliError::Usage(format!(
            "--group {}: no such group; the plan's groups are {}",
            if bad.is_empty() { "(empty)" } else { bad },
            all.iter().map(|g| g.name).collect::<Vec<_>>().join(", ")
        )));
    }
    let kind = cg_format::files::kind_of(&a.out);
    if !matches!(kind, cg_format::files::Kind::Other) || a.out.is_file() {
        return Err(CliError::Usage(format!(
            "{}: {}; give --out a folder of its own for the plan's sweeps (new, or one cg paper run made)",
            a.out.display(),
            if a.out.is_file() {
                "is a file".to_string()
            } else {
                format!("holds a {kind:?} already").to_lowercase()
            }
        )));
    }
    let chosen: Vec<Group> = all
        .into_iter()
        .filter(|g| a.group.is_empty() || a.group.iter().any(|x| x == g.name))
        .map(|g| Group {
            n: a.n.unwrap_or(g.n),
            ..g
        })
        .collect();
    let dir = match a.n {
        Some(n) => a.out.join(format!("{}-n{n}", model.name())),
        None => a.out.join(model.name()),
    };
    cg_format::atomic::create_dir(&a.out)?;
    cg_format::atomic::create_dir(&dir)?;
    let mut short = Vec::new();
    let mut unsummarised = Vec::new();
    for g in &chosen {
        let file = dir.join(format!("{}.toml", g.name));
        let folder = dir.join(g.name);
        let mut longer = longer_of(&file)?;
        loop {
            let text = g.sweep_file(model, &longer);
            // what `cg sweep` would refuse is refused before it is written
            cg_sweep::parse(&text, &file, cg_sweep::MAX_POINTS)?;
            cg_format::atomic::write(&file, text.as_bytes())?;
            if a.write_only {
                println!("cg sweep {} --out {}", file.display(), folder.display());
                break;
            }
            if longer.is_empty() {
                eprintln!(
                    "paper: group {} ({} runs; {})",
                    g.name,
                    g.phi.len() * g.rate.len() * g.seeds.len(),
                    g.rule.reason()
                );
            } else {
                eprintln!(
                    "paper: group {}: {} runs extended by the steady-state rule",
                    g.name,
                    longer.len()
                );
            }
            let (folder, manifest) = open_or_create(&file, Some(&folder), cg_sweep::MAX_POINTS)?;
            sweep::run_local(&folder, &manifest, a.jobs, a.threads)?;
            if let Err(e) = sweep::summarise(&folder, &manifest) {
                eprintln!("paper: group {}: {e}", g.name);
                unsummarised.push(g.name);
            }
            let summary = folder.join(SUMMARY);
            if !summary.is_file() {
                break;
            }
            let (rows, _) = cg_analysis::table::read_all(&[summary])?;
            let mut extended = false;
            for p in &manifest.points {
                let Some(r) = rows.iter().find(|r| r.name == p.name) else {
                    continue;
                };
                let Some(why) = paper::needs_more(r.steady, r.errors_reliable, r.eta, r.eta_err)
                else {
                    continue;
                };
                let now = p.params.shear.strain;
                if now >= g.max_strain() {
                    short.push(format!(
                        "{}/{}: {why} at {now} strain units, the rule's limit",
                        g.name, p.name
                    ));
                    continue;
                }
                let strain = (2.0 * now).min(g.max_strain());
                eprintln!(
                    "paper: {}: {why}: extended from {now} to {strain} strain units",
                    p.name
                );
                longer.retain(|l| {
                    !(l.phi == p.params.system.phi
                        && l.rate == p.params.shear.rate
                        && l.seed == Some(p.params.system.seed))
                });
                longer.push(Longer {
                    phi: p.params.system.phi,
                    rate: p.params.shear.rate,
                    seed: Some(p.params.system.seed),
                    strain,
                });
                extended = true;
            }
            if !extended {
                break;
            }
        }
    }
    if !a.write_only {
        println!(
            "paper: {} groups in {}; draw the figures with `cg paper figures {}`",
            chosen.len(),
            dir.display(),
            a.out.display()
        );
        for s in &short {
            println!("  still short: {s}");
        }
    }
    if !unsummarised.is_empty() {
        return Err(CliError::Failed(format!(
            "paper: the summaries of {} left runs out or failed (see above)",
            unsummarised.join(", ")
        )));
    }
    Ok(())
}

/// The summaries behind the figures: those `paper_figures.txt` lists in
/// `source` (data/), or every group's summary of a `cg paper run` folder.
fn sources(source: &Path) -> Result<Vec<PathBuf>, CliError> {
    let list = source.join("paper_figures.txt");
    if list.is_file() {
        let text = cg_format::atomic::read_text(&list, cg_format::atomic::MAX_TEXT)?
            .map_err(|_| CliError::Usage(format!("{}: not a text file", list.display())))?;
        return Ok(text
            .lines()
            .map(|l| l.split('#').next().unwrap_or("").trim())
            .filter(|l| !l.is_empty())
            .map(|l| source.join(l))
            .collect());
    }
    let mut out = Vec::new();
    for dir in model_folders(source) {
        for g in paper::groups() {
            let s = dir.join(g.name).join(SUMMARY);
            if s.is_file() {
                out.push(s);
            }
        }
    }
    if out.is_empty() {
        return Err(CliError::Usage(format!(
            "{}: neither a cg paper run folder with summaries nor a folder with a paper_figures.txt \
             (data/ has one)",
            source.display()
        )));
    }
    Ok(out)
}

/// The model folders of a `cg paper run` folder, in order: `paper/` and
/// `ours/`, then the trials at other sizes (`paper-nN/`, `ours-nN/`).
fn model_folders(source: &Path) -> Vec<PathBuf> {
    let mut trials: Vec<PathBuf> = std::fs::read_dir(source)
        .map(|d| {
            d.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| {
                    p.is_dir()
                        && p.file_name().and_then(|n| n.to_str()).is_some_and(|n| {
                            [Model::Paper, Model::Ours]
                                .iter()
                                .any(|m| n.starts_with(&format!("{}-n", m.name())))
                        })
                })
                .collect()
        })
        .unwrap_or_default();
    trials.sort();
    [Model::Paper, Model::Ours]
        .iter()
        .map(|m| source.join(m.name()))
        .chain(trials)
        .collect()
}

/// `cg paper figures`.
pub fn figures(a: PaperFiguresArgs) -> Result<(), CliError> {
    let t = std::time::Instant::now();
    if let Some(r) = &a.snapshot_run
        && !cg_format::files::holds_a_run(r)
    {
        return Err(CliError::Usage(format!(
            "--snapshot-run {}: holds no run; give the run folder of phi 0.55, rate 1e-3 for Figure 3",
            r.display()
        )));
    }
    if a.out.is_file() {
        return Err(CliError::Usage(format!(
            "{}: is a file; give --out a folder for the figures",
            a.out.display()
        )));
    }
    let files = sources(&a.source)?;
    let labels = [Model::Paper, Model::Ours].map(|m| {
        Params::from_toml(m.base())
            .expect("the shipped models parse")
            .model_label()
    });
    let mut written = crate::plot::paper_flow(&files, &labels, &a.out)?;
    let run = a.snapshot_run.clone().or_else(|| {
        model_folders(&a.source)
            .into_iter()
            .map(|d| d.join("layering").join("phi0.550_rate1em3_seed1"))
            .find(|r| cg_format::files::holds_a_run(r))
    });
    match run {
        Some(r) => written.extend(crate::plot::snapshot(&r, None, &a.out.join("fig3"))?),
        None => eprintln!(
            "paper: Figure 3 needs the layering run at phi 0.55, rate 1e-3: give it with --snapshot-run \
             RUN, or run it (`cg paper run --out DIR --group layering`)"
        ),
    }
    for f in &written {
        println!("  {}", f.display());
    }
    println!(
        "paper: {} figure files from {} summaries in {:.1} s",
        written.len(),
        files.len(),
        t.elapsed().as_secs_f64()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wall_time_puts_the_longest_runs_first() {
        // longest first, each to the least loaded core: 3 + 2 + 2 and 3 + 2
        // (not the best packing, 3 + 3 and 2 + 2 + 2: a queue's)
        assert_eq!(wall_hours(&[3.0, 3.0, 2.0, 2.0, 2.0], 2), 7.0);
        assert_eq!(wall_hours(&[5.0, 1.0], 8), 5.0);
        assert_eq!(wall_hours(&[1.0; 4], 1), 4.0);
        assert_eq!(wall_hours(&[], 4), 0.0);
    }

    #[test]
    fn the_calibration_costs_a_point_at_its_nearest_state() {
        let s = Speed(vec![
            (0.55, 1e-4, 60.0),
            (0.55, 0.1, 90.0),
            (0.65, 1e-4, 70.0),
            (0.65, 0.1, 110.0),
        ]);
        assert_eq!(s.at(0.55, 5e-6), 60.0);
        assert_eq!(s.at(0.56, 1.0), 90.0);
        assert_eq!(s.at(0.64, 1e-3), 70.0);
        assert_eq!(s.at(0.64, 1e-2), 110.0);
    }
}
