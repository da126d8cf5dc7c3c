//! Where layering happens: the (shear rate, volume fraction) diagram of a
//! model's runs, each point marked by its layering verdict and onset.

use std::path::{Path, PathBuf};

use cg_analysis::Summary;
use cg_format::status::Phase;

use super::chart::*;
use crate::error::CliError;

/// The strain the paper's runs lasted: layers that set in later are
/// invisible to them, so the diagram tells them apart.
const PAPER_STRAIN: f64 = 20.0;

/// The run length issue 33's diagram asks of a point: a run without layers
/// that stopped sooner says less, and is drawn apart.
const LONG_STRAIN: f64 = 60.0;

/// What a point of the diagram shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Verdict {
    /// Layered along y, the onset within the paper's run length.
    Early,
    /// Layered along y, the onset after it.
    Late,
    /// Not layered along y, but along planes tilted toward z (their order
    /// above the layering threshold, set in after the run's start): layers
    /// all the same.
    Tilted,
    /// No layers along any direction the summary records, in a run of at
    /// least [`LONG_STRAIN`].
    None,
    /// No layers in a shorter run.
    NoneShort,
}

impl Verdict {
    const ALL: [Self; 5] = [
        Self::Early,
        Self::Late,
        Self::Tilted,
        Self::None,
        Self::NoneShort,
    ];

    fn of(r: &Summary) -> Option<Self> {
        // strains within rounding of 60 count as 60
        let long = r.strain_total >= LONG_STRAIN * (1.0 - 1e-6);
        // a layered run whose y order ends under the threshold (its layers
        // tilted) has no y onset: its planes' onset stands in; with
        // neither, it was layered from its first window: early
        let onset = r.onset_strain.or(r.plane_onset).unwrap_or(0.0);
        Some(match r.layered? {
            true if onset <= PAPER_STRAIN => Self::Early,
            true => Self::Late,
            false if r.tilted_layers() => Self::Tilted,
            false if long => Self::None,
            false => Self::NoneShort,
        })
    }

    fn label(self) -> &'static str {
        match self {
            Self::Early => "layers by strain 20",
            Self::Late => "layers after 20",
            Self::Tilted => "tilted layers only",
            Self::None => "none in 60+ strain",
            Self::NoneShort => "none, shorter run",
        }
    }

    /// Its colour in the palette: blue, orange, green, black, and pink for
    /// the short runs.
    fn colour(self) -> usize {
        match self {
            Self::Early => 0,
            Self::Late => 1,
            Self::Tilted => 2,
            Self::None => 6,
            Self::NoneShort => 3,
        }
    }

    fn layered(self) -> bool {
        matches!(self, Self::Early | Self::Late | Self::Tilted)
    }
}

/// A run's size width: a summary older than version 4 does not record it,
/// and its runs had the default (the key came later).
fn width(r: &Summary) -> f64 {
    r.polydispersity
        .unwrap_or(cg_model::params::Params::default().system.polydispersity)
}

/// Whether two runs may share one diagram: the same model (drive,
/// dashpot, drag), size width and box shape (a box a summary does not
/// record, which the migration leaves empty where it was not a cube, is
/// taken to match).
fn same_kind(a: &Summary, b: &Summary) -> bool {
    let known = |a: &str, b: &str| a.is_empty() || b.is_empty() || a == b;
    a.model == b.model && width(a) == width(b) && known(&a.box_shape, &b.box_shape)
}

/// The layering diagram of `summaries` into `stem` (.png, .svg): one point
/// per volume fraction and shear rate, open where the run layered (the
/// paper's convention; along y, or along tilted planes where the summary
/// records them), coloured by whether its onset came within the paper's 20
/// strain units; runs without layers filled, in another colour where they
/// lasted under 60 strain units. Of several finished runs of one point (seeds,
/// sizes, a run repeated longer) the largest N is drawn, then the longest.
/// Runs without a verdict (summaries written before the structure
/// measures) are left out; runs of different models, size widths or box
/// shapes are refused, since a diagram is of one of each (a width or shape
/// a summary does not record is taken to match).
pub fn layering_diagram(summaries: &[PathBuf], stem: &Path) -> Result<Vec<PathBuf>, CliError> {
    if summaries.is_empty() {
        return Err(CliError::Usage("no summary to plot".into()));
    }
    let (rows, _) = cg_analysis::table::read_all(summaries)?;
    let points = diagram(&rows)?;
    let series = Verdict::ALL
        .into_iter()
        .filter_map(|v| {
            let points: Vec<Pt> = points
                .iter()
                .filter(|p| p.verdict == v)
                .map(|p| Pt {
                    x: p.rate * seed_step().powf(p.slot as f64 - 0.5 * (p.of - 1) as f64),
                    y: p.phi,
                    err: 0.0,
                    mark: if v.layered() {
                        Mark::Open
                    } else {
                        Mark::Filled
                    },
                })
                .collect();
            (!points.is_empty()).then(|| Series {
                label: v.label().into(),
                points,
                model: Vec::new(),
                colour: v.colour(),
                style: 0,
                joined: false,
                faded: false,
            })
        })
        .collect();
    write_both(
        stem,
        &Chart {
            title: "",
            x_label: "shear rate γ̇  (1/tᵤ)",
            y_label: "volume fraction φ",
            log_x: true,
            log_y: false,
            series,
            note: "each point its\nlargest N, then\nits longest run,\nequals side by\nside; onset\nread along y",
            levels: &[],
            band: None,
            styles: &[],
            open: &["layered"],
            inset: None,
        },
    )
}

/// The factor in shear rate between seeds drawn side by side: a tenth of a
/// decade, apart at a glance yet nearer their own rate than any other.
fn seed_step() -> f64 {
    10f64.powf(0.1)
}

/// One marker of the diagram.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Point {
    verdict: Verdict,
    /// Shear rate, 1/t_u.
    rate: f64,
    phi: f64,
    /// Its place among the `of` runs drawn at this (phi, rate): seeds or
    /// repeats (another time step, say) of the largest N and the longest
    /// strain, in the order listed.
    slot: usize,
    of: usize,
}

/// The points of the diagram of `rows`: of the runs at each (phi, rate)
/// those of the largest N, then of the longest strain (to rounding), all of
/// them (seeds disagree, and the diagram shows it), in the order listed.
fn diagram(rows: &[Summary]) -> Result<Vec<Point>, CliError> {
    if rows.is_empty() {
        return Err(CliError::Usage("no run in these summaries".into()));
    }
    let odd: Vec<&str> = rows
        .iter()
        .filter(|r| !(r.phi.is_finite() && r.shear_rate.is_finite()))
        .map(|r| r.dir.as_str())
        .collect();
    if !odd.is_empty() {
        eprintln!(
            "cg plot layering: {} runs with a volume fraction or shear rate that is not a number left \
             out: {}",
            odd.len(),
            odd.join(", ")
        );
    }
    let rows: Vec<&Summary> = rows
        .iter()
        .filter(|r| {
            r.status == Phase::Finished
                && r.phi.is_finite()
                && r.shear_rate.is_finite()
                && r.shear_rate > 0.0
                && Verdict::of(r).is_some()
        })
        .collect();
    if rows.is_empty() {
        return Err(CliError::Usage(
            "no finished run with a layering verdict in these summaries (summaries older \
             than the structure measures have none: `cg sweep --resume` rewrites them)"
                .into(),
        ));
    }
    let clash = rows.iter().enumerate().find_map(|(k, a)| {
        rows[..k]
            .iter()
            .find(|b| !same_kind(a, b))
            .map(|b| (*a, *b))
    });
    if let Some((odd, first)) = clash {
        return Err(CliError::Usage(format!(
            "a layering diagram is of one model, size width and box shape: {} is {:?}, \
             polydispersity {}, box {} where {} is {:?}, polydispersity {}, box {}; \
             plot them apart",
            odd.dir,
            odd.model,
            width(odd),
            show_box(&odd.box_shape),
            first.dir,
            first.model,
            width(first),
            show_box(&first.box_shape),
        )));
    }
    let longer = |q: &Summary, r: &Summary| q.n > r.n || q.n == r.n && q.longer_than(r);
    let drawn: Vec<&Summary> = rows
        .iter()
        .filter(|r| {
            !rows
                .iter()
                .any(|q| q.phi == r.phi && q.shear_rate == r.shear_rate && longer(q, r))
        })
        .copied()
        .collect();
    Ok(drawn
        .iter()
        .filter_map(|r| {
            let twins = |q: &&&Summary| q.phi == r.phi && q.shear_rate == r.shear_rate;
            let slot = drawn
                .iter()
                .take_while(|q| !std::ptr::eq(**q, *r))
                .filter(twins)
                .count();
            Some(Point {
                verdict: Verdict::of(r)?,
                rate: r.shear_rate,
                phi: r.phi,
                slot,
                of: drawn.iter().filter(twins).count(),
            })
        })
        .collect())
}

fn show_box(b: &str) -> &str {
    if b.is_empty() { "unknown" } else { b }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(phi: f64, n: i64, strain: f64, layered: Option<bool>, onset: Option<f64>) -> Summary {
        Summary {
            name: format!("phi{phi}_n{n}_s{strain}"),
            dir: format!("sweep/phi{phi}_n{n}_s{strain}"),
            phi,
            shear_rate: 1e-3,
            n,
            strain_total: strain,
            layered,
            onset_strain: onset,
            polydispersity: Some(1.4),
            box_shape: "1:1:1".into(),
            status: Phase::Finished,
            ..Default::default()
        }
    }

    #[test]
    fn the_verdict_reads_the_onset_against_the_papers_run_length() {
        let v = |layered, onset| Verdict::of(&run(0.55, 1000, 20.0, layered, onset));
        assert_eq!(v(None, None), None);
        assert_eq!(v(Some(false), None), Some(Verdict::NoneShort));
        assert_eq!(v(Some(true), None), Some(Verdict::Early));
        assert_eq!(v(Some(true), Some(20.0)), Some(Verdict::Early));
        assert_eq!(v(Some(true), Some(20.5)), Some(Verdict::Late));
        // no y onset (the y order ends under the threshold): the planes'
        let mut tilted = run(0.55, 4096, 100.0, Some(true), None);
        tilted.plane_onset = Some(27.0);
        assert_eq!(Verdict::of(&tilted), Some(Verdict::Late));
        // 60 strain units within rounding is a long run
        let mut long = run(0.55, 1000, 59.999_999_9, Some(false), None);
        assert_eq!(Verdict::of(&long), Some(Verdict::None));
        // planes tilted toward z above the threshold are layers; below it,
        // or along y (the y verdict's own), they change nothing
        long.plane_order = Some(0.5);
        long.plane_onset = Some(12.0);
        assert_eq!(Verdict::of(&long), Some(Verdict::Tilted));
        long.plane_order = Some(0.19);
        assert_eq!(Verdict::of(&long), Some(Verdict::None));
        // planes there from the start, or of a summary without their
        // onset, are not layers the shear made
        long.plane_order = Some(0.5);
        long.plane_onset = Some(0.0);
        assert_eq!(Verdict::of(&long), Some(Verdict::None));
        long.plane_onset = None;
        assert_eq!(Verdict::of(&long), Some(Verdict::None));
        long.layered = Some(true);
        long.onset_strain = Some(25.0);
        long.plane_order = Some(0.5);
        assert_eq!(Verdict::of(&long), Some(Verdict::Late));
    }

    #[test]
    fn a_point_shows_its_largest_run_then_its_longest() {
        let rows = [
            // phi 0.55: the N 1000 run layered early, the N 4096 late
            run(0.55, 1000, 100.0, Some(true), Some(10.0)),
            run(0.55, 4096, 60.0, Some(true), Some(30.0)),
            // phi 0.58: of two N 4096 runs the longer, which layered
            run(0.58, 4096, 60.0, Some(false), None),
            run(0.58, 4096, 120.0, Some(true), Some(90.0)),
            // phi 0.59: a short N 1000 run and a long N 4096 one, neither layered
            run(0.59, 1000, 20.0, Some(false), None),
            run(0.59, 4096, 60.0, Some(false), None),
            // no verdict: left out
            run(0.6, 4096, 200.0, None, None),
        ];
        let mut points = diagram(&rows).unwrap();
        points.sort_by(|a, b| a.phi.total_cmp(&b.phi));
        assert_eq!(
            points,
            vec![
                one(Verdict::Late, 0.55),
                one(Verdict::Late, 0.58),
                one(Verdict::None, 0.59)
            ]
        );
    }

    fn one(verdict: Verdict, phi: f64) -> Point {
        Point {
            verdict,
            rate: 1e-3,
            phi,
            slot: 0,
            of: 1,
        }
    }

    /// Seeds of one point at its largest N and longest strain are all drawn,
    /// side by side in the order listed; a shorter seed is not.
    #[test]
    fn seeds_of_a_point_are_drawn_side_by_side() {
        let mut second = run(0.55, 4096, 120.000_000_1, Some(true), Some(16.5));
        second.seed = 2;
        let rows = [
            run(0.55, 4096, 120.0, Some(true), Some(24.0)),
            run(0.55, 4096, 60.0, Some(false), None),
            second,
            run(0.58, 4096, 120.0, Some(false), None),
        ];
        let points = diagram(&rows).unwrap();
        assert_eq!(
            points,
            vec![
                Point {
                    slot: 0,
                    of: 2,
                    ..one(Verdict::Late, 0.55)
                },
                Point {
                    slot: 1,
                    of: 2,
                    ..one(Verdict::Early, 0.55)
                },
                one(Verdict::None, 0.58),
            ]
        );
    }

    #[test]
    fn runs_of_another_width_or_box_are_refused_by_name() {
        let mut wide = run(0.55, 4096, 60.0, Some(false), None);
        wide.polydispersity = Some(2.0);
        let rows = [run(0.55, 4096, 60.0, Some(true), Some(15.0)), wide];
        let e = diagram(&rows).unwrap_err().to_string();
        assert!(
            e.contains("sweep/phi0.55_n4096_s60") && e.contains("polydispersity 2"),
            "{e}"
        );
        // a summary that does not record the width had the default, 1.4
        let mut old = run(0.56, 1000, 20.0, Some(false), None);
        old.polydispersity = None;
        assert!(diagram(&[run(0.55, 4096, 60.0, Some(true), Some(15.0)), old.clone()]).is_ok());
        let mut wide = run(0.55, 4096, 60.0, Some(false), None);
        wide.polydispersity = Some(2.0);
        assert!(diagram(&[old, wide]).is_err());
        let mut tall = run(0.56, 4096, 60.0, Some(false), None);
        tall.box_shape = "1:1.0571:1".into();
        let rows = [run(0.55, 4096, 60.0, Some(true), Some(15.0)), tall];
        assert!(
            diagram(&rows)
                .unwrap_err()
                .to_string()
                .contains("box 1:1.0571:1")
        );
        assert!(diagram(&[run(0.6, 4096, 60.0, None, None)]).is_err());
        // a volume fraction that is not a number is left out, not drawn
        let bad = run(f64::NAN, 4096, 60.0, Some(true), Some(15.0));
        let points = diagram(&[bad, run(0.55, 4096, 60.0, Some(true), Some(15.0))]).unwrap();
        assert_eq!(points, vec![one(Verdict::Early, 0.55)]);
    }
}
