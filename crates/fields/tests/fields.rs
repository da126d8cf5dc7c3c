//! Coarse-graining tests with answers known in advance.

use cg_engine::run::{self, Control};
use cg_fields::grid::{GridSpec, snapshot_grid};
use cg_fields::io::{load_run, window};
use cg_fields::profile::{average, profiles, snapshot_profile};
use cg_fields::{Fluctuation, Kernel, KernelKind, ProfileSpec};
use cg_format::read::{ContactSnapshot, Snapshot, read_table};
use cg_model::LeesEdwardsBox;
use cg_model::rng::Rng;
use glam::DVec3;

const KINDS: [KernelKind; 3] = [KernelKind::Lucy, KernelKind::Gauss, KernelKind::Heaviside];
const DENSITY: f64 = 2000.0;

fn sheared_box(side: [f64; 3], offset: f64, rate: f64) -> LeesEdwardsBox {
    LeesEdwardsBox {
        lx: side[0],
        ly: side[1],
        lz: side[2],
        offset,
        shear_rate: rate,
    }
}

/// `n` particles at random positions, moving on the profile `rate (y - ly/2)`
/// plus `noise` times a random velocity.
fn random_snapshot(n: usize, b: LeesEdwardsBox, noise: f64, seed: u64) -> Snapshot {
    let mut rng = Rng::new(seed);
    let pos: Vec<DVec3> = (0..n)
        .map(|_| rng.point(DVec3::ZERO, DVec3::new(b.lx, b.ly, b.lz)))
        .collect();
    let vel = pos
        .iter()
        .map(|p| {
            DVec3::new(b.stream_velocity(p.y), 0.0, 0.0)
                + noise * DVec3::new(rng.normal(), rng.normal(), rng.normal())
        })
        .collect();
    Snapshot::new(b, (0..n).map(|_| rng.range(0.8, 1.2)).collect(), pos, vel)
}

fn spec(kind: KernelKind, width: f64, points: usize) -> ProfileSpec {
    ProfileSpec {
        kernel: Kernel::new(kind, width),
        points,
        fluctuation: Fluctuation::Local,
    }
}

fn mass_of(s: &Snapshot) -> f64 {
    s.radius
        .iter()
        .map(|r| DENSITY * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3))
        .sum()
}

#[test]
fn total_mass_is_conserved_for_every_kernel_and_width() {
    let b = sheared_box([12.0, 15.0, 9.0], 2.5, 0.1);
    let snap = random_snapshot(257, b, 0.0, 1);
    let total = mass_of(&snap);
    for kind in KINDS {
        // widths up to a third of the box (the Gaussian's cutoff then
        // reaches past the box and wraps onto itself)
        for width in [0.1, 0.5, 1.0, 2.5, b.ly / 3.0] {
            for points in [1, 2, 3, 255, 256, 257] {
                let p = snapshot_profile(&spec(kind, width, points), &snap, None, DENSITY).unwrap();
                let dy = b.ly / points as f64;
                let m: f64 = p.density.iter().sum::<f64>() * dy * b.lx * b.lz;
                // bins hold exact averages: the sum is exact but for the
                // round-off of a few thousand additions
                assert!(
                    (m / total - 1.0).abs() < 1e-12,
                    "{kind:?} w {width} n {points}: {m} vs {total}"
                );
            }
        }
    }
}

#[test]
fn a_uniform_lattice_gives_a_uniform_density() {
    // simple cubic lattice of spacing 1.5 in a 12 x 15 x 9 box
    let a = 1.5;
    let mut pos = Vec::new();
    for i in 0..8 {
        for j in 0..10 {
            for k in 0..6 {
                pos.push(DVec3::new(
                    (i as f64 + 0.5) * a,
                    (j as f64 + 0.5) * a,
                    (k as f64 + 0.5) * a,
                ));
            }
        }
    }
    let n = pos.len();
    let snap = Snapshot::new(
        sheared_box([12.0, 15.0, 9.0], 0.0, 0.0),
        vec![0.5; n],
        pos,
        vec![DVec3::ZERO; n],
    );
    let mean = mass_of(&snap) / snap.sim_box.volume();
    for kind in KINDS {
        let mut ripple = Vec::new();
        for width in [a, 2.0 * a] {
            let p = snapshot_profile(&spec(kind, width, 150), &snap, None, DENSITY).unwrap();
            let worst = p
                .density
                .iter()
                .map(|d| (d / mean - 1.0).abs())
                .fold(0.0, f64::max);
            ripple.push(worst);
        }
        // The layers of the lattice leave a ripple of the kernel's Fourier
        // transform at 2 pi / a: a few percent at w = a for the smooth
        // kernels, and it must shrink as the kernel widens (the box kernel,
        // whose transform decays slowest, is the test's weakest case).
        assert!(
            ripple[1] < ripple[0] || ripple[1] < 1e-10,
            "{kind:?}: {ripple:?}"
        );
        let limit = if kind == KernelKind::Heaviside {
            0.25
        } else {
            0.05
        };
        assert!(ripple[1] < limit, "{kind:?}: {ripple:?}");
    }
}

#[test]
fn a_linear_flow_gives_its_profile_exactly_and_no_temperature() {
    for &offset in &[0.0, 3.7] {
        let b = sheared_box([12.0, 15.0, 9.0], offset, 0.3);
        let snap = random_snapshot(400, b, 0.0, 2);
        for kind in KINDS {
            for width in [0.3, 1.0, 2.0, 4.0] {
                let p = snapshot_profile(&spec(kind, width, 64), &snap, None, DENSITY).unwrap();
                let vmax = 0.5 * b.shear_rate * b.ly;
                for k in 0..64 {
                    if p.density[k] == 0.0 {
                        continue;
                    }
                    let expect = b.stream_velocity(p.y[k]);
                    // right up to the Lees-Edwards boundaries, to round-off
                    assert!(
                        (p.velocity[k].x - expect).abs() < 1e-12 * vmax,
                        "{kind:?} w {width} bin {k}: {} vs {expect}",
                        p.velocity[k].x
                    );
                    assert!(
                        (p.shear_rate[k] - b.shear_rate).abs() < 1e-9 * b.shear_rate,
                        "{kind:?} w {width}: rate {}",
                        p.shear_rate[k]
                    );
                    // and the mean shear across the kernel is no temperature
                    assert!(
                        p.temperature(k) < 1e-20 * vmax * vmax,
                        "{kind:?} w {width}: T {}",
                        p.temperature(k)
                    );
                }
            }
        }
    }
}

#[test]
fn local_fluctuations_do_not_count_the_mean_shear() {
    // Velocity noise of known variance on top of a steep profile: the
    // temperature about the local fit recovers the noise; MercuryCG's
    // fluctuation about the local mean would add rho (gdot s)^2 ~ 20 % here.
    let b = sheared_box([20.0, 20.0, 20.0], 1.0, 0.4);
    let noise = 0.2;
    let snap = random_snapshot(4000, b, noise, 5);
    let p = snapshot_profile(&spec(KernelKind::Gauss, 1.0, 20), &snap, None, DENSITY).unwrap();
    let t: f64 = (0..20).map(|k| p.temperature(k)).sum::<f64>() / 20.0;
    // the estimate carries sampling noise of about sqrt(2/(3 * 4000)) ~ 1.3 %
    // of T plus the fit's two lost degrees of freedom per bin; 6 % is safe
    assert!(
        (t / (noise * noise) - 1.0).abs() < 0.06,
        "T {t} vs {}",
        noise * noise
    );
}

#[test]
fn the_y_average_of_the_stress_is_the_virial_stress() {
    let tmp = tempfile::tempdir().unwrap();
    let mut params = cg_model::Params::default();
    params.system.n = 300;
    params.system.phi = 0.62;
    params.shear.rate = 0.2;
    params.shear.strain = 0.5;
    params.output.snapshot_every = 0.25;
    params.prepare.relax_time = 5.0;
    let dir = tmp.path().join("r");
    run::start(&params, &dir, 0, &mut |_| Control::Continue).unwrap();
    let data = load_run(&dir.join("run.parquet")).unwrap();
    let series = read_table(&dir.join("series.parquet")).unwrap();
    let steps = series.i64s("step").unwrap();
    let cols: Vec<Vec<f64>> = [
        "sxx_kin", "syy_kin", "szz_kin", "sxy_kin", "sxz_kin", "syz_kin", "sxx_con", "syy_con",
        "szz_con", "sxy_con", "sxz_con", "syz_con",
    ]
    .iter()
    .map(|c| series.f64s(c).unwrap())
    .collect();
    for kind in KINDS {
        let mut sp = spec(kind, 1.3, 97);
        sp.fluctuation = Fluctuation::Imposed;
        for snap in &data.snapshots {
            let c = data.contacts.iter().find(|c| c.step == snap.step);
            let p = snapshot_profile(&sp, snap, c, DENSITY).unwrap();
            let row = steps
                .iter()
                .position(|&s| s == snap.step)
                .expect("a series row at every snapshot");
            for q in 0..6 {
                let kin = p.kinetic.iter().map(|s| s[q]).sum::<f64>() / 97.0;
                let con = p.contact.iter().map(|s| s[q]).sum::<f64>() / 97.0;
                let (kin_ref, con_ref) = (cols[q][row], cols[6 + q][row]);
                let scale = cols[6][row].abs().max(cols[0][row].abs()).max(1e-12);
                // exact bin averages: equal to round-off of the sums
                assert!(
                    (kin - kin_ref).abs() < 1e-10 * scale,
                    "{kind:?} kinetic {q}: {kin} vs {kin_ref}"
                );
                assert!(
                    (con - con_ref).abs() < 1e-10 * scale,
                    "{kind:?} contact {q}: {con} vs {con_ref}"
                );
            }
        }
    }
    // the window selection and averaging keep the same identity
    let chosen: Vec<_> = window(&data.snapshots, Some(0.2), None)
        .unwrap()
        .into_iter()
        .cloned()
        .collect();
    assert_eq!(chosen.len(), 2);
    let per = profiles(
        &spec(KernelKind::Lucy, 1.0, 50),
        &chosen,
        &data.contacts,
        DENSITY,
    )
    .unwrap();
    let avg = average(&per).unwrap();
    assert_eq!(avg.snapshots, 2);
    let e = window(&data.snapshots, Some(5.0), None).unwrap_err();
    assert!(e.to_string().contains("no snapshot"), "{e}");
}

/// Particles on a line along x at height `y` (spacing 1), each touching
/// the next, and pairs stacked along y at `x`: contacts along x at `y`,
/// along y around `x`'s column.
fn two_fabrics(b: LeesEdwardsBox) -> (Snapshot, ContactSnapshot) {
    let mut pos = Vec::new();
    // a row along x at y = 2.5 (8 contacts, the last across the x boundary)
    for k in 0..8 {
        pos.push(DVec3::new(0.5 + k as f64, 2.5, 3.0));
    }
    // a column along y from y = 6.5 to 11.5 at x = 4 (5 contacts)
    for k in 0..6 {
        pos.push(DVec3::new(4.0, 6.5 + k as f64, 6.0));
    }
    let snap = Snapshot::new(b, vec![0.5; pos.len()], pos, vec![DVec3::ZERO; 14]);
    let mut pairs: Vec<(u32, u32)> = (0..8).map(|k| ((k + 1) % 8, k)).collect();
    pairs.extend((8..13).map(|k| (k + 1, k)));
    let branch: Vec<DVec3> = pairs
        .iter()
        .map(|&(i, j)| {
            b.minimum_image(snap.pos[i as usize] - snap.pos[j as usize])
                .d
        })
        .collect();
    let contacts = ContactSnapshot {
        step: 0,
        i: pairs.iter().map(|p| p.0).collect(),
        j: pairs.iter().map(|p| p.1).collect(),
        force: branch.iter().map(|d| -10.0 * *d).collect(),
        overlap: vec![0.0; branch.len()],
        branch,
    };
    (snap, contacts)
}

#[test]
fn the_fabric_of_each_bin_integrates_to_the_contacts() {
    // The bins integrate the contact count and sum n n exactly, as they do
    // the stress: for every kernel and bin count (awkward ones included),
    // sum over bins of density x bin volume is the number of contacts and
    // of the fabric moment the sum of n n, to round-off.
    let b = sheared_box([8.0, 14.0, 9.0], 1.5, 0.1);
    let (snap, contacts) = two_fabrics(b);
    for kind in KINDS {
        for points in [1, 2, 3, 97, 256, 257] {
            let p = snapshot_profile(&spec(kind, 1.2, points), &snap, Some(&contacts), DENSITY)
                .unwrap();
            let bin = b.lx * b.lz * b.ly / points as f64;
            let count: f64 = p.contact_density.iter().sum::<f64>() * bin;
            assert!((count - 13.0).abs() < 1e-10, "{kind:?} {points}: {count}");
            for (q, exact) in [(0, 8.0), (1, 5.0), (2, 0.0), (3, 0.0)] {
                let m: f64 = p.fabric_moment.iter().map(|s| s[q]).sum::<f64>() * bin;
                assert!((m - exact).abs() < 1e-10, "{kind:?} {points} [{q}]: {m}");
            }
        }
    }
}

#[test]
fn each_bin_has_the_fabric_of_the_contacts_it_holds() {
    // Further than the kernel's cutoff from the other set, a bin
    // sees one set only: R = e_x e_x at the row (angle 0), e_y e_y in the
    // column (angle 90, folded into (-90, 90]), anisotropy sqrt(2/3) in
    // both; where no contact reaches there is no fabric. Exact, as every
    // contact of a set is along one axis.
    let b = sheared_box([8.0, 14.0, 9.0], 1.5, 0.1);
    let (snap, contacts) = two_fabrics(b);
    let p = snapshot_profile(
        // cutoff 1.5: the row reaches y = 1 to 4, the column 5 to 13
        &spec(KernelKind::Lucy, 0.75, 28),
        &snap,
        Some(&contacts),
        DENSITY,
    )
    .unwrap();
    let at = |y: f64| p.y.iter().position(|c| (c - y).abs() < 0.26).unwrap();
    let row = cg_fields::fabric::Fabric::of_tensor(p.fabric(at(2.5)).unwrap(), 8).unwrap();
    assert!((row.tensor.0[0] - 1.0).abs() < 1e-12 && row.angle.abs() < 1e-9);
    let column = cg_fields::fabric::Fabric::of_tensor(p.fabric(at(9.0)).unwrap(), 5).unwrap();
    assert!((column.tensor.0[1] - 1.0).abs() < 1e-12);
    assert!((column.angle.abs() - 90.0).abs() < 1e-9, "{}", column.angle);
    for f in [row, column] {
        assert!((f.anisotropy - (2.0f64 / 3.0).sqrt()).abs() < 1e-12);
    }
    assert!(p.fabric(at(4.25)).is_none());
}

#[test]
fn contacts_average_to_the_virial_on_the_3d_grid() {
    // One contact across the sheared boundary: the grid's contact stress,
    // integrated over the box, is f (x) b to within the quadrature error of
    // a point grid (spacing a quarter of the cutoff; the Lucy kernel is C2,
    // so the lattice sum converges fast).
    let b = sheared_box([10.0, 10.0, 10.0], 2.0, 0.1);
    let snap = Snapshot::new(
        b,
        vec![1.0, 1.0],
        vec![DVec3::new(5.0, 0.5, 5.0), DVec3::new(4.2, 9.3, 5.0)],
        vec![DVec3::ZERO; 2],
    );
    let branch = b.minimum_image(snap.pos[0] - snap.pos[1]).d;
    let contacts = ContactSnapshot {
        step: 0,
        i: vec![0],
        j: vec![1],
        force: vec![branch * 100.0],
        branch: vec![branch],
        overlap: vec![0.1],
    };
    let kernel = Kernel::new(KernelKind::Lucy, 1.0);
    let mut errors = Vec::new();
    for n in [20, 40] {
        let g = snapshot_grid(
            &GridSpec {
                kernel,
                n: [n, n, n],
            },
            &snap,
            Some(&contacts),
            DENSITY,
        )
        .unwrap();
        let dv = g.spacing[0] * g.spacing[1] * g.spacing[2];
        let xy: f64 = g.contact.iter().map(|s| s[3]).sum::<f64>() * dv;
        let exact = 100.0 * branch.x * branch.y;
        errors.push((xy / exact - 1.0).abs());
        let m: f64 = g.density.iter().sum::<f64>() * dv;
        assert!((m / mass_of(&snap) - 1.0).abs() < 1e-3, "mass {m}");
    }
    assert!(
        errors[0] < 1e-3 && errors[1] <= errors[0] + 1e-12,
        "{errors:?}"
    );
}

#[test]
fn bad_requests_are_refused() {
    let b = sheared_box([12.0, 15.0, 9.0], 0.0, 0.1);
    let snap = random_snapshot(10, b, 0.0, 1);
    let e = snapshot_profile(&spec(KernelKind::Lucy, 8.0, 10), &snap, None, DENSITY).unwrap_err();
    assert!(e.to_string().contains("exceeds half the box height"), "{e}");
    let e =
        snapshot_profile(&spec(KernelKind::Lucy, f64::NAN, 10), &snap, None, DENSITY).unwrap_err();
    assert!(e.to_string().contains("width"), "{e}");
    let e = snapshot_profile(&spec(KernelKind::Lucy, 1.0, 0), &snap, None, DENSITY).unwrap_err();
    assert!(e.to_string().contains("point"), "{e}");
    // a Parquet file that is not a run
    let tmp = tempfile::tempdir().unwrap();
    let foreign = tmp.path().join("foreign.parquet");
    let batch = arrow_array::RecordBatch::try_from_iter([(
        "a",
        std::sync::Arc::new(arrow_array::Float64Array::from(vec![1.0])) as arrow_array::ArrayRef,
    )])
    .unwrap();
    cg_format::output::write_file(&foreign, &batch, &[]).unwrap();
    let e = load_run(&foreign).unwrap_err();
    assert!(e.to_string().contains("missing column"), "{e}");
    // a truncated one
    let bytes = std::fs::read(&foreign).unwrap();
    std::fs::write(&foreign, &bytes[..bytes.len() / 2]).unwrap();
    let e = load_run(&foreign).unwrap_err();
    assert!(e.to_string().contains("not a readable Parquet file"), "{e}");
}
