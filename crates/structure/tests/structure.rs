//! Structure verdicts on configurations made for the purpose.

use cg_format::read::Snapshot;
use cg_model::LeesEdwardsBox;
use cg_model::rng::Rng;
use cg_structure::Options;
use cg_structure::report::analyse_snapshots;
use glam::DVec3;

const SIDE: f64 = 30.0;

fn snapshot(pos: Vec<DVec3>, vel: Vec<DVec3>, strain: f64) -> Snapshot {
    let b = LeesEdwardsBox {
        shear_rate: 1.0,
        ..LeesEdwardsBox::cubic(SIDE)
    };
    Snapshot {
        step: (strain * 1000.0) as i64,
        time: strain,
        strain,
        ..Snapshot::new(b, vec![1.0; pos.len()], pos, vel)
    }
}

fn on_profile(pos: &[DVec3]) -> Vec<DVec3> {
    pos.iter()
        .map(|p| DVec3::new(p.y - 0.5 * SIDE, 0.0, 0.0))
        .collect()
}

/// Positions in `layers` planes (in-plane disorder, a small spread about
/// each plane) between heights `from` and `to`, random elsewhere.
fn partly_layered(n: usize, layers: usize, from: f64, to: f64, seed: u64) -> Vec<DVec3> {
    let mut rng = Rng::new(seed);
    let spacing = SIDE / layers as f64;
    (0..n)
        .map(|_| {
            let y = rng.range(0.0, SIDE);
            let y = if (from..to).contains(&y) {
                ((y / spacing).floor() + 0.5) * spacing + 0.05 * rng.normal()
            } else {
                y
            };
            DVec3::new(
                rng.range(0.0, SIDE),
                y.rem_euclid(SIDE),
                rng.range(0.0, SIDE),
            )
        })
        .collect()
}

fn verdict(snaps: &[Snapshot]) -> cg_structure::StructureReport {
    analyse_snapshots(
        snaps,
        2.0,
        &Options {
            from_strain: None,
            r_cut: None,
        },
    )
    .unwrap()
}

#[test]
fn perfect_layers_are_layered_with_the_right_count() {
    let pos = partly_layered(4096, 15, 0.0, SIDE, 1);
    let snaps: Vec<Snapshot> = (0..4)
        .map(|k| snapshot(pos.clone(), on_profile(&pos), k as f64))
        .collect();
    let r = verdict(&snaps);
    assert!(r.layered && !r.partially_layered, "{r:?}");
    assert_eq!(r.layer_count, 15);
    assert!(r.layer_order > 0.9, "order {}", r.layer_order);
    assert!((r.layer_spacing_diameters - 1.0).abs() < 1e-9);
    assert_eq!(r.layered_fraction, 1.0);
    assert_eq!(r.onset_strain, Some(0.0));
    assert!(!r.shear_band);
}

#[test]
fn random_packings_are_not_layered() {
    for seed in 0..4 {
        let mut rng = Rng::new(seed);
        let snaps: Vec<Snapshot> = (0..3)
            .map(|k| {
                let pos: Vec<DVec3> = (0..4096)
                    .map(|_| rng.point(DVec3::ZERO, DVec3::splat(SIDE)))
                    .collect();
                snapshot(pos.clone(), on_profile(&pos), k as f64)
            })
            .collect();
        let r = verdict(&snaps);
        // about sqrt(pi/4N) = 0.014 for N = 4096
        assert!(
            !r.layered && r.layer_order < 4.0 / 4096f64.sqrt(),
            "seed {seed}: {r:?}"
        );
        assert_eq!(r.layered_fraction, 0.0);
        assert_eq!(r.onset_strain, None);
    }
}

#[test]
fn layers_in_half_the_height_are_partial() {
    let pos = partly_layered(4096, 15, 0.0, 0.5 * SIDE, 2);
    let snaps: Vec<Snapshot> = (0..3)
        .map(|k| snapshot(pos.clone(), on_profile(&pos), k as f64))
        .collect();
    let r = verdict(&snaps);
    assert!(r.partially_layered, "{r:?}");
    assert!(
        (r.layered_fraction - 0.5).abs() < 1e-12,
        "{}",
        r.layered_fraction
    );
    assert_eq!(r.layer_count, 15);
}

#[test]
fn a_band_in_the_velocity_profile_is_found() {
    // the whole velocity rise of the box (shear_rate * L = 30) within a
    // fifth of the height, the rest moving as two rigid blocks
    let mut rng = Rng::new(3);
    let pos: Vec<DVec3> = (0..4096)
        .map(|_| rng.point(DVec3::ZERO, DVec3::splat(SIDE)))
        .collect();
    let (lo, hi) = (12.0, 18.0);
    let banded: Vec<DVec3> = pos
        .iter()
        .map(|p| {
            let v = if p.y < lo {
                -15.0
            } else if p.y > hi {
                15.0
            } else {
                -15.0 + 30.0 * (p.y - lo) / (hi - lo)
            };
            DVec3::new(v, 0.0, 0.0)
        })
        .collect();
    let snaps: Vec<Snapshot> = (0..3)
        .map(|k| snapshot(pos.clone(), banded.clone(), k as f64))
        .collect();
    let r = verdict(&snaps);
    assert!(r.shear_band, "{r:?}");
    // half the rise in about a tenth of the height (kernel smoothing widens it a little)
    assert!(r.localisation < 0.15, "{}", r.localisation);
    // the same particles on the linear profile: no band
    let snaps: Vec<Snapshot> = (0..3)
        .map(|k| snapshot(pos.clone(), on_profile(&pos), k as f64))
        .collect();
    let r = verdict(&snaps);
    assert!(
        !r.shear_band && (r.localisation - 0.5).abs() < 0.05,
        "{r:?}"
    );
}

/// A fluid whose particles wander (a new random packing each snapshot)
/// that then freezes into fixed layers: no layer changes after the onset,
/// and before it a particle lands in another of the would-be layers with
/// probability `1 - 1/n` per snapshot interval (here 15 layers, a unit of
/// strain apart: 14/15 per strain, to within the sampling of 4096
/// particles over 4 intervals, a few per cent).
#[test]
fn layer_changes_before_and_after_the_onset() {
    let layered = partly_layered(4096, 15, 0.0, SIDE, 1);
    let snaps: Vec<Snapshot> = (0..10)
        .map(|k| {
            let pos = if k < 5 {
                partly_layered(4096, 15, 0.0, 0.0, 100 + k)
            } else {
                layered.clone()
            };
            snapshot(pos.clone(), on_profile(&pos), k as f64)
        })
        .collect();
    let r = verdict(&snaps);
    assert!(r.layered, "{r:?}");
    assert_eq!(r.onset_strain, Some(5.0));
    assert_eq!(r.crossings_per_strain, Some(0.0));
    let before = r.crossings_before_onset.expect("counted before the onset");
    assert!((before - 14.0 / 15.0).abs() < 0.03, "{before}");
}
