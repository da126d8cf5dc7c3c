//! The paper's study as a plan (`cg paper`): its Table 2 (seven volume
//! fractions by thirteen shear rates) and the layering points at phi 0.55,
//! each given a size, seeds, a time step and a strain by a written rule,
//! in groups that are ordinary sweep files; and the steady-state rule that
//! extends a run until its window carries the error bars quoted from it.
//!
//! The rules, and why (the evidence is in docs/reproduction.md and
//! docs/benchmarks.md):
//! - [`Rule::Layering`]: phi 0.55 from 1e-4 to 5e-3, N = 4096 and 100
//!   strain units, since the layers set in after 16 to 24; two seeds at
//!   5e-4 and 1e-3.
//! - [`Rule::Paper`]: 5e-4 to 1, the paper's N = 4096 and dt = t_c/50.
//! - [`Rule::Fastest`]: rate 10, where a contact lasts five strain units:
//!   200 strain units (2000 steps) and the overlap guard at six radii.
//! - [`Rule::Low`]: 5e-5 and 1e-4 at dt = t_c/20, which moves p by 2.4e-3
//!   and T_g by 5.3e-3 relative, far below these runs' errors.
//! - [`Rule::Lowest`]: 5e-6 and 1e-5 at N = 1000 and t_c/20, backed by the
//!   finite-size check ([`Rule::FiniteSize`]) at 1e-4 and 1e-3.

use serde::Serialize;

use crate::{Point, SweepError};

/// Table 2's volume fractions.
pub const PHI: [f64; 7] = [0.55, 0.58, 0.59, 0.62, 0.63, 0.64, 0.65];

/// Table 2's shear rates, 1/time units.
pub const RATES: [f64; 13] = [
    5e-6, 1e-5, 5e-5, 1e-4, 5e-4, 1e-3, 5e-3, 1e-2, 5e-2, 0.1, 0.5, 1.0, 10.0,
];

/// The simulation model a plan runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Model {
    /// What the MercuryDPM drivers behind the paper add to its Table 1
    /// (data/mercury_model.toml): the affine drive, the dashpot on the
    /// fluctuating velocity and the background drag.
    Paper,
    /// Table 1 alone (data/paper.toml, the built-in defaults).
    Ours,
}

impl Model {
    /// The base configuration every group's sweep file starts from.
    pub fn base(self) -> &'static str {
        match self {
            Self::Paper => include_str!("../../../data/mercury_model.toml"),
            Self::Ours => "",
        }
    }

    /// Its name in folder names and output.
    pub fn name(self) -> &'static str {
        match self {
            Self::Paper => "paper",
            Self::Ours => "ours",
        }
    }
}

/// Why a point has the size, time step and strain it has.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Rule {
    /// phi 0.55 at 1e-4 to 5e-3: the layering.
    Layering,
    /// The paper's own settings.
    Paper,
    /// Shear rate 10.
    Fastest,
    /// 5e-5 and 1e-4.
    Low,
    /// 5e-6 and 1e-5.
    Lowest,
    /// N = 1000 beside N = 4096 points.
    FiniteSize,
}

impl Rule {
    /// Every rule, in the order the plan states them.
    pub const ALL: [Rule; 6] = [
        Rule::Layering,
        Rule::Paper,
        Rule::Fastest,
        Rule::Low,
        Rule::Lowest,
        Rule::FiniteSize,
    ];

    /// Its name, as the plan's JSON writes it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Layering => "layering",
            Self::Paper => "paper",
            Self::Fastest => "fastest",
            Self::Low => "low",
            Self::Lowest => "lowest",
            Self::FiniteSize => "finite_size",
        }
    }

    /// The rule in one sentence, with its reason.
    pub fn reason(self) -> &'static str {
        match self {
            Self::Layering => {
                "phi 0.55 layers after 16 to 24 strain units: N 4096, 100 strain units, seeds 1 and 2 at \
                 5e-4 and 1e-3, t_c/20 below 5e-4"
            }
            Self::Paper => "the paper's N 4096 and dt t_c/50, 20 strain units",
            Self::Fastest => {
                "a contact lasts 5 strain units at rate 10: 200 strain units (2000 steps), the overlap \
                 guard at 6 radii as the paper ran it"
            }
            Self::Low => {
                "dt t_c/20 (2.4e-3 in p, 5.3e-3 in T_g from t_c/50, docs/benchmarks.md), N 4096, 20 strain \
                 units"
            }
            Self::Lowest => {
                "N 1000 (4.6 to 9 core-hours a point at N 4096), as the finite-size check allows; dt t_c/20, \
                 10 strain units"
            }
            Self::FiniteSize => {
                "N 1000 at the dt, seed and strain of N 4096 points: the finite-size check behind the \
                 lowest rates"
            }
        }
    }
}

/// One sweep of the plan: a product of volume fractions, rates and seeds
/// under one rule.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Group {
    /// Its name: the sweep file `NAME.toml` and the sweep folder `NAME/`.
    pub name: &'static str,
    /// Why its runs have the settings they have.
    pub rule: Rule,
    /// Particles.
    pub n: usize,
    /// `numerics.steps_per_contact`: dt = t_c / this.
    pub steps_per_contact: f64,
    /// The strain every run starts with, before the steady-state rule.
    pub strain: f64,
    /// `numerics.max_overlap`, where not the default.
    pub max_overlap: Option<f64>,
    /// Seeds.
    pub seeds: Vec<u64>,
    /// Volume fractions.
    pub phi: Vec<f64>,
    /// Shear rates, 1/time units.
    pub rate: Vec<f64>,
}

/// Most runs the steady-state rule lets a point have: its strain doubles
/// at most this many times.
pub const MAX_DOUBLINGS: u32 = 2;

/// The largest relative error of the viscosity that a finished point may
/// quote.
pub const MAX_RELATIVE_ERROR: f64 = 0.05;

/// The steady-state rule: a run needs more strain when its window drifts,
/// its errors are not reliable (too few independent blocks), or eta's
/// relative error is above [`MAX_RELATIVE_ERROR`]. Returns the reason.
pub fn needs_more(steady: bool, reliable: bool, eta: f64, eta_err: f64) -> Option<String> {
    if !steady {
        Some("no steady window".into())
    } else if !reliable {
        Some("errors not reliable (too few independent blocks)".into())
    } else if eta.is_nan() || eta_err.is_nan() || eta_err.abs() > MAX_RELATIVE_ERROR * eta.abs() {
        Some(format!(
            "eta's error {:.1} % is above {:.0} %",
            100.0 * eta_err / eta.abs(),
            100.0 * MAX_RELATIVE_ERROR
        ))
    } else {
        None
    }
}

/// The plan, in the order it runs: the most informative groups first (the
/// layering, then the cheap columns that fill Table 2), the costly low
/// rates last.
pub fn groups() -> Vec<Group> {
    let g = |name, rule, n, steps_per_contact, strain, seeds: &[u64], phi: &[f64], rate: &[f64]| {
        Group {
            name,
            rule,
            n,
            steps_per_contact,
            strain,
            max_overlap: None,
            seeds: seeds.to_vec(),
            phi: phi.to_vec(),
            rate: rate.to_vec(),
        }
    };
    let dense = &PHI[1..];
    vec![
        g(
            "layering",
            Rule::Layering,
            4096,
            50.0,
            100.0,
            &[1],
            &[0.55],
            &[5e-4, 1e-3, 2e-3, 5e-3],
        ),
        Group {
            max_overlap: Some(6.0),
            ..g(
                "fastest",
                Rule::Fastest,
                4096,
                50.0,
                200.0,
                &[1],
                &PHI,
                &[10.0],
            )
        },
        g(
            "paper_055",
            Rule::Paper,
            4096,
            50.0,
            20.0,
            &[1],
            &[0.55],
            &[1e-2, 5e-2, 0.1, 0.5, 1.0],
        ),
        g(
            "paper",
            Rule::Paper,
            4096,
            50.0,
            20.0,
            &[1],
            dense,
            &[5e-4, 1e-3, 5e-3, 1e-2, 5e-2, 0.1, 0.5, 1.0],
        ),
        g(
            "finite_size_1em3",
            Rule::FiniteSize,
            1000,
            50.0,
            20.0,
            &[1],
            &[0.58, 0.62],
            &[1e-3],
        ),
        g(
            "layering_seeds",
            Rule::Layering,
            4096,
            50.0,
            100.0,
            &[2],
            &[0.55],
            &[5e-4, 1e-3],
        ),
        g(
            "low_055",
            Rule::Low,
            4096,
            20.0,
            20.0,
            &[1],
            &[0.55],
            &[5e-5],
        ),
        g(
            "low",
            Rule::Low,
            4096,
            20.0,
            20.0,
            &[1],
            dense,
            &[5e-5, 1e-4],
        ),
        g(
            "finite_size_1em4",
            Rule::FiniteSize,
            1000,
            20.0,
            20.0,
            &[1],
            &[0.58, 0.62],
            &[1e-4],
        ),
        g(
            "layering_low",
            Rule::Layering,
            4096,
            20.0,
            100.0,
            &[1],
            &[0.55],
            &[1e-4, 2e-4],
        ),
        g(
            "lowest",
            Rule::Lowest,
            1000,
            20.0,
            10.0,
            &[1],
            &PHI,
            &[5e-6, 1e-5],
        ),
    ]
}

impl Group {
    /// Its sweep file under `model`, with `longer` extensions (the
    /// steady-state rule's) after the group's own strain.
    pub fn sweep_file(&self, model: Model, longer: &[crate::Longer]) -> String {
        let list = |v: &[f64]| {
            v.iter()
                .map(|x| format!("{x:e}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let mut s = format!(
            "# cg paper: group {} of the plan under the {} model ({}).\n# Rule: {}.\n\n",
            self.name,
            model.name(),
            model_file(model),
            self.rule.reason()
        );
        // the model's own keys first, then this group's
        let base: toml::Table = model.base().parse().expect("the shipped model parses");
        let mut table = base;
        let section = |t: &mut toml::Table, name: &str| -> toml::Table {
            t.remove(name)
                .and_then(|v| v.as_table().cloned())
                .unwrap_or_default()
        };
        let mut system = section(&mut table, "system");
        system.insert("n".into(), toml::Value::Integer(self.n as i64));
        table.insert("system".into(), toml::Value::Table(system));
        let mut numerics = section(&mut table, "numerics");
        numerics.insert(
            "steps_per_contact".into(),
            toml::Value::Float(self.steps_per_contact),
        );
        if let Some(o) = self.max_overlap {
            numerics.insert("max_overlap".into(), toml::Value::Float(o));
        }
        table.insert("numerics".into(), toml::Value::Table(numerics));
        let mut output = section(&mut table, "output");
        output.insert(
            "snapshot_every".into(),
            toml::Value::Float(self.snapshot_every()),
        );
        table.insert("output".into(), toml::Value::Table(output));
        s.push_str(&toml::to_string(&table).expect("a table serialises"));
        s.push_str(&format!(
            "\n[sweep]\nphi = [{}]\nrate = [{}]\nseed = [{}]\nstrain = {:?}\n",
            list(&self.phi),
            list(&self.rate),
            self.seeds
                .iter()
                .map(u64::to_string)
                .collect::<Vec<_>>()
                .join(", "),
            self.strain
        ));
        if !longer.is_empty() {
            s.push_str("# the steady-state rule's extensions (cg paper run)\nlonger = [\n");
            for l in longer {
                s.push_str(&format!(
                    "  {{ phi = {:?}, rate = {:e}{}, strain = {:?} }},\n",
                    l.phi,
                    l.rate,
                    l.seed.map_or_else(String::new, |x| format!(", seed = {x}")),
                    l.strain
                ));
            }
            s.push_str("]\n");
        }
        s
    }

    /// Its points under `model`, as the sweep makes them.
    pub fn points(&self, model: Model) -> Result<Vec<Point>, SweepError> {
        crate::parse(
            &self.sweep_file(model, &[]),
            std::path::Path::new(self.name),
            crate::MAX_POINTS,
        )
    }

    /// Strain between snapshots: every 0.5 strain units in the layering
    /// runs (the onset to half a unit), forty snapshots a starting strain
    /// elsewhere (enough for the structure verdicts, and a run at rate 10
    /// would otherwise keep 1600 snapshots of 4096 particles).
    pub fn snapshot_every(&self) -> f64 {
        if self.rule == Rule::Layering {
            0.5
        } else {
            self.strain / 40.0
        }
    }

    /// The largest strain the steady-state rule gives one of its runs.
    pub fn max_strain(&self) -> f64 {
        self.strain * 2f64.powi(MAX_DOUBLINGS as i32)
    }
}

/// The data file a model's base configuration ships as.
pub fn model_file(model: Model) -> &'static str {
    match model {
        Model::Paper => "data/mercury_model.toml",
        Model::Ours => "data/paper.toml, the defaults",
    }
}

/// Time steps of one run of `p` (its strain at its rate and dt).
pub fn steps(p: &cg_model::params::Params) -> f64 {
    p.shear.strain / (p.shear.rate * p.derived().dt)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every point of Table 2 is run once, at N = 4096 unless its rule
    /// says otherwise, and the layering points are the list.
    #[test]
    fn the_plan_covers_table_2_once() {
        let groups = groups();
        let mut names: Vec<&str> = groups.iter().map(|g| g.name).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), groups.len(), "group names are unique");
        for &phi in &PHI {
            for &rate in &RATES {
                let holding: Vec<&Group> = groups
                    .iter()
                    .filter(|g| {
                        g.rule != Rule::FiniteSize
                            && g.seeds.contains(&1)
                            && g.phi.contains(&phi)
                            && g.rate.contains(&rate)
                    })
                    .collect();
                assert_eq!(holding.len(), 1, "phi {phi} rate {rate}: {holding:?}");
                let g = holding[0];
                assert_eq!(g.n == 1000, rate <= 1e-5, "phi {phi} rate {rate}");
                assert_eq!(g.steps_per_contact == 20.0, rate <= 2e-4);
            }
        }
        let at_055 = |seed| -> Vec<f64> {
            let mut r: Vec<f64> = groups
                .iter()
                .filter(|g| g.rule == Rule::Layering && g.seeds.contains(&seed))
                .flat_map(|g| g.rate.clone())
                .collect();
            r.sort_by(f64::total_cmp);
            r
        };
        assert_eq!(at_055(1), [1e-4, 2e-4, 5e-4, 1e-3, 2e-3, 5e-3]);
        assert_eq!(at_055(2), [5e-4, 1e-3]);
    }

    /// Each group's sweep file makes its points under both models, with
    /// the group's size, time step and overlap guard over the model's own
    /// keys; its extensions reach only the runs they name.
    #[test]
    fn group_files_are_sweeps_of_their_model() {
        for g in groups() {
            for model in [Model::Paper, Model::Ours] {
                let pts = g.points(model).unwrap();
                assert_eq!(pts.len(), g.phi.len() * g.rate.len() * g.seeds.len());
                for p in &pts {
                    assert_eq!(p.params.system.n, g.n);
                    assert_eq!(p.params.numerics.steps_per_contact, g.steps_per_contact);
                    assert_eq!(p.params.shear.strain, g.strain);
                    assert_eq!(p.params.numerics.max_overlap, g.max_overlap.unwrap_or(1.0));
                    assert!(p.params.shear.strain / p.params.output.snapshot_every <= 200.0);
                    assert_eq!(
                        p.params.shear.background_drag > 0.0,
                        model == Model::Paper,
                        "{}",
                        g.name
                    );
                }
            }
        }
        let g = &groups()[0];
        let longer = [crate::Longer {
            phi: 0.55,
            rate: 1e-3,
            seed: None,
            strain: 200.0,
        }];
        let pts = crate::parse(
            &g.sweep_file(Model::Paper, &longer),
            std::path::Path::new("g.toml"),
            crate::MAX_POINTS,
        )
        .unwrap();
        for p in pts {
            let expect = if p.params.shear.rate == 1e-3 {
                200.0
            } else {
                100.0
            };
            assert_eq!(p.params.shear.strain, expect, "{}", p.name);
        }
    }

    /// A rule's name is the word its JSON carries.
    #[test]
    fn rule_names_are_their_json() {
        for r in Rule::ALL {
            assert_eq!(serde_json::to_value(r).unwrap(), r.name());
        }
    }

    /// The steady-state rule asks for more strain exactly when a window
    /// drifts, its errors are unreliable or too large.
    #[test]
    fn the_steady_state_rule() {
        assert_eq!(needs_more(true, true, 10.0, 0.4), None);
        assert_eq!(needs_more(true, true, -10.0, 0.5), None);
        assert!(
            needs_more(false, true, 10.0, 0.1)
                .unwrap()
                .contains("steady")
        );
        assert!(
            needs_more(true, false, 10.0, 0.1)
                .unwrap()
                .contains("reliable")
        );
        assert!(needs_more(true, true, 10.0, 0.6).unwrap().contains("6.0 %"));
        assert!(needs_more(true, true, 10.0, f64::NAN).is_some());
    }
}
