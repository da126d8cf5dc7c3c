//! Global observables: one row of the time series from the state and the
//! last force evaluation.
//!
//! Stress is compression positive: `sigma = (1/V) [sum_i m_i c_i (x) c_i +
//! sum_contacts f_ij (x) b_ij]`, with `c_i` the velocity fluctuation about the
//! imposed profile `shear_rate * (y - ly/2)`, `f_ij` the force on `i` by `j`
//! and `b_ij` the branch vector from `j`'s image to `i`. Then `p = tr(sigma)/3`
//! and `tau = -sigma_xy`, positive under a positive shear rate.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::drive::Drive;
use crate::narrow_phase::ForceSummary;
use crate::state::State;

const CHUNK: usize = 512;

/// A symmetric tensor as `[xx, yy, zz, xy, xz, yz]`.
pub type Sym = [f64; 6];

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
}

impl SeriesRow {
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

    /// Compute a row from `state` and the force evaluation `forces` of the
    /// same instant (which must have been made with `observe`).
    pub fn measure<D: Drive>(state: &State, drive: &D, forces: &ForceSummary) -> Self {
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
        }
    }
}
