//! Global observables: one row of the time series from the state and the
//! last force evaluation.
//!
//! Stress is compression positive: `sigma = (1/V) [sum_i m_i c_i (x) c_i +
//! sum_contacts f_ij (x) b_ij]`, with `c_i` the velocity fluctuation about the
//! imposed profile `shear_rate * (y - ly/2)`, `f_ij` the force on `i` by `j`
//! and `b_ij` the branch vector from `j`'s image to `i`. Then `p = tr(sigma)/3`
//! and `tau = -sigma_xy`, positive under a positive shear rate.
//!
//! The energy account ([`EnergyAccount`]) integrates, step by step, the
//! power the imposed shear puts in and the powers the dashpots and the
//! background drag take out, so that over any window
//! `d(kinetic_energy + elastic_energy) = d(shear_work) -
//! d(contact_dissipation) - d(drag_dissipation)` up to the integrator's
//! error (docs/physics.md derives it for both drives).

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::contact::ForceSummary;
use crate::drive::Drive;
use crate::state::State;

const CHUNK: usize = 512;

/// A symmetric tensor as `[xx, yy, zz, xy, xz, yz]`.
pub type Sym = [f64; 6];

/// The components of `a (x) b` a stress needs, `[xx, yy, zz, xy, xz,
/// yz]` (for a virial `f (x) b`, `xy` is `f_x b_y`; for `c (x) c` the
/// tensor is symmetric).
#[inline(always)]
pub fn outer(a: glam::DVec3, b: glam::DVec3) -> Sym {
    [
        a.x * b.x,
        a.y * b.y,
        a.z * b.z,
        a.x * b.y,
        a.x * b.z,
        a.y * b.z,
    ]
}

/// One row of the global time series.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SeriesRow {
    /// Step since the shear started.
    pub step: i64,
    /// Time since the shear started, time units.
    pub time: f64,
    /// Shear strain `shear_rate * time`.
    pub strain: f64,
    /// Kinetic stress `(1/V) sum m c (x) c`, stress units.
    pub kinetic: Sym,
    /// Contact stress `(1/V) sum f (x) b`, stress units.
    pub contact: Sym,
    /// Granular temperature `sum m |c|^2 / (3 sum m)`, velocity^2.
    pub temperature: f64,
    /// Contacts per particle, `2 N_contacts / N` (rattlers included).
    pub coordination: f64,
    /// Kinetic energy of the fluctuations `sum m |c|^2 / 2`, energy units.
    pub kinetic_energy: f64,
    /// Elastic energy stored in the contacts, energy units.
    pub elastic_energy: f64,
    /// Largest overlap, length units.
    pub max_overlap: f64,
    /// Solid volume fraction `sum V_p / V_box`: fixed at fixed volume, the
    /// controlled quantity's response under the pressure control.
    pub phi: f64,
    /// Box height `L_y`, length units.
    pub box_y: f64,
    /// The shear rate, 1/time: imposed, or the response under the
    /// shear-stress control.
    pub shear_rate: f64,
    /// The energy account since the shear started.
    pub energy: EnergyAccount,
}

/// The powers of one force evaluation, energy/time.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Powers {
    /// Put in by the imposed shear, `shear_rate V (tau_contact + k
    /// tau_kinetic)` with `k` the drive's
    /// [`crate::drive::Drive::kinetic_work`].
    pub shear: f64,
    /// Dissipated by the dashpots.
    pub contact: f64,
    /// Dissipated by the background drag.
    pub drag: f64,
}

impl Powers {
    /// The powers of the force evaluation `f`, which the drive `drive`
    /// made at shear rate `shear_rate`.
    pub fn of<D: Drive>(f: &ForceSummary, drive: &D, shear_rate: f64) -> Self {
        Self {
            shear: -shear_rate * (f.virial[3] + drive.kinetic_work() * f.kinetic_xy),
            contact: f.dissipation,
            drag: f.drag_power,
        }
    }
}

/// Energies put in and taken out since the shear started, energy units,
/// integrated by the trapezoid rule over the force evaluations (the same
/// forces velocity Verlet kicks with, so the account closes to the
/// scheme's second order).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct EnergyAccount {
    /// Work done by the imposed shear.
    pub shear_work: f64,
    /// Energy dissipated by the dashpots.
    pub contact_dissipation: f64,
    /// Energy dissipated by the background drag.
    pub drag_dissipation: f64,
    /// Work done by the servos: on the contacts by the box's stretches
    /// under the pressure control (`-sum (f - 1) W_yy` over the stretches
    /// by `f`, `W` the contact virial `sum f (x) b`), and on the
    /// fluctuations by the rate's changes under the shear-stress control
    /// (the change of their kinetic energy as the profile changes under
    /// the particles). Zero with neither; accounts written before it read
    /// as zero.
    #[serde(default)]
    pub control_work: f64,
    /// The powers of the last force evaluation.
    pub last: Powers,
}

impl EnergyAccount {
    /// An empty account whose first interval starts at powers `p`.
    pub fn start(p: Powers) -> Self {
        Self {
            last: p,
            ..Self::default()
        }
    }

    /// Add a step of `dt` that ended at powers `p`.
    pub fn add(&mut self, dt: f64, p: Powers) {
        let h = 0.5 * dt;
        self.shear_work += h * (self.last.shear + p.shear);
        self.contact_dissipation += h * (self.last.contact + p.contact);
        self.drag_dissipation += h * (self.last.drag + p.drag);
        self.last = p;
    }
}

/// The energy balance of a window, `(dE - W + D_contact + D_drag) / W`,
/// from the window's change in kinetic plus elastic energy `d_energy`, the
/// shear's work `work` and the dissipated energies (docs/physics.md): zero
/// but for the integrator's error.
pub fn balance_residual(d_energy: f64, work: f64, contact: f64, drag: f64) -> f64 {
    (d_energy - work + contact + drag) / work
}

impl SeriesRow {
    /// [`balance_residual`] from row `from` to this one.
    pub fn energy_residual_since(&self, from: &SeriesRow) -> f64 {
        let (a, b) = (&from.energy, &self.energy);
        balance_residual(
            self.kinetic_energy + self.elastic_energy - from.kinetic_energy - from.elastic_energy,
            b.shear_work - a.shear_work + b.control_work - a.control_work,
            b.contact_dissipation - a.contact_dissipation,
            b.drag_dissipation - a.drag_dissipation,
        )
    }

    /// Total stress, kinetic plus contact.
    pub fn stress(&self) -> Sym {
        std::array::from_fn(|k| self.kinetic[k] + self.contact[k])
    }

    /// Pressure `tr(sigma)/3`, stress units.
    pub fn pressure(&self) -> f64 {
        let s = self.stress();
        (s[0] + s[1] + s[2]) / 3.0
    }

    /// Shear stress `tau = -sigma_xy`, stress units.
    pub fn shear_stress(&self) -> f64 {
        -self.stress()[3]
    }

    /// Compute a row from `state`, the force evaluation `forces` of the
    /// same instant (which must have been made with `observe`) and the
    /// energy account up to it.
    pub fn measure<D: Drive>(
        state: &State,
        drive: &D,
        forces: &ForceSummary,
        energy: &EnergyAccount,
    ) -> Self {
        let p = &state.particles;
        let b = state.sim_box;
        let (kin, mass): (Sym, f64) = (
            p.pos.par_chunks(CHUNK),
            p.vel.par_chunks(CHUNK),
            p.mass.par_chunks(CHUNK),
        )
            .into_par_iter()
            .map(|(pos, vel, mass)| {
                let mut k = [0.0; 6];
                let mut m_tot = 0.0;
                for i in 0..pos.len() {
                    let c = drive.fluctuation(&b, pos[i].y, vel[i]);
                    let m = mass[i];
                    k[0] += m * c.x * c.x;
                    k[1] += m * c.y * c.y;
                    k[2] += m * c.z * c.z;
                    k[3] += m * c.x * c.y;
                    k[4] += m * c.x * c.z;
                    k[5] += m * c.y * c.z;
                    m_tot += m;
                }
                (k, m_tot)
            })
            .collect::<Vec<_>>()
            .into_iter()
            .fold(([0.0; 6], 0.0), |(a, m), (k, mk)| {
                (std::array::from_fn(|j| a[j] + k[j]), m + mk)
            });
        let v = b.volume();
        let n = p.len().max(1) as f64;
        let twice_ke = kin[0] + kin[1] + kin[2];
        Self {
            step: state.step as i64,
            time: state.time(),
            strain: state.strain(),
            kinetic: kin.map(|x| x / v),
            contact: forces.virial.map(|x| x / v),
            temperature: if mass > 0.0 {
                twice_ke / (3.0 * mass)
            } else {
                0.0
            },
            coordination: 2.0 * forces.contacts as f64 / n,
            kinetic_energy: 0.5 * twice_ke,
            elastic_energy: forces.elastic_energy,
            max_overlap: forces.max_overlap,
            phi: state.phi(),
            box_y: b.ly,
            shear_rate: b.shear_rate,
            energy: *energy,
        }
    }
}
