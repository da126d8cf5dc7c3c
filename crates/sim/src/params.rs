//! Run parameters: the paper's Table 1 built in, every field documented with
//! its meaning, unit, default and when to change it, and one validation pass
//! that turns a parsed file or flag set into something the simulator can run.

use serde::{Deserialize, Serialize};

use crate::contact::LinearSpringDashpot;
use crate::error::SimError;

/// Largest volume fraction the preparation accepts. Random close packing of
/// this size distribution is near 0.65; compressing soft spheres further only
/// buys overlap, and above about 0.72 the mean overlap exceeds a few percent
/// of a radius, where the linear contact law stops meaning anything.
pub const PHI_MAX: f64 = 0.72;

/// Fewest time steps per contact duration accepted. Velocity Verlet on one
/// contact is unstable at `omega dt > 2`, i.e. below `pi/2` steps per contact
/// (`omega t_c = pi`): no packing can be stable there. Dense packings break
/// somewhat earlier (measured: between 2.0 and 1.8 steps per contact at phi
/// = 0.62, docs/benchmarks.md), which the run's guards catch and report.
pub const MIN_STEPS_PER_CONTACT: f64 = std::f64::consts::FRAC_PI_2;

/// Everything that defines a run. Serialised as the run's `run.toml` and as
/// JSON in the files' metadata.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Params {
    /// The particles and the box.
    pub system: SystemParams,
    /// The contact law.
    pub contact: ContactParams,
    /// The imposed flow.
    pub shear: ShearParams,
    /// Time step, neighbour lists and guards.
    pub numerics: NumericsParams,
    /// How the initial packing is made.
    pub prepare: PrepareParams,
    /// What is written and how often.
    pub output: OutputParams,
}

/// The particles and the box.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SystemParams {
    /// Number of particles. Default 4096 (the paper). Smaller systems are
    /// faster and noisier; the box must stay at least about five diameters
    /// wide for the neighbour search, which the validation checks.
    pub n: usize,
    /// Target solid volume fraction `phi = sum V_p / V_box`, in (0, 0.72].
    /// Default 0.62.
    pub phi: f64,
    /// Mean particle diameter `d_p`, length units. Default 2 (so the mean
    /// radius is the length unit).
    pub mean_diameter: f64,
    /// Polydispersity `w = r_max / r_min`; radii are uniform in
    /// `[d_p/(1+w), d_p w/(1+w)]`. Default 1.4; 1 gives monodisperse spheres
    /// (which crystallise under shear).
    pub polydispersity: f64,
    /// Particle material density `rho_p`, mass/length^3. Default 2000.
    pub density: f64,
    /// Seed of the radii and the random insertion. The same parameters and
    /// seed give the same trajectory, whatever the thread count.
    pub seed: u64,
}

/// The linear spring-dashpot normal contact law `f_n = k_n delta + gamma_n
/// d(delta)/dt`, with `gamma_n` set by `restitution` for the smallest pair.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ContactParams {
    /// Normal stiffness `k_n`, mass/time^2. Default 1e5. Stiffer contacts
    /// mean smaller overlaps and a proportionally shorter time step.
    pub stiffness: f64,
    /// Normal restitution coefficient `e_n` of a collision between two of the
    /// smallest particles, in (0, 1]. Default 0.804. Larger pairs, being
    /// heavier under the same dashpot, rebound slightly more elastically.
    pub restitution: f64,
}

/// How the shear is imposed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ShearParams {
    /// Shear rate `gdot = d v_x / d y`, 1/time. Default 0.1. Must be > 0.
    pub rate: f64,
    /// Total shear strain `gdot * t` to run, dimensionless. Default 10.
    pub strain: f64,
    /// How the velocity profile is driven. Default `boundary`.
    pub drive: DriveKind,
    /// Under the affine drive, whether the dashpot sees the mean shear's
    /// relative velocity. Default `full`. Ignored by the boundary drive, whose
    /// particles carry their whole velocity anyway.
    pub affine_dashpot: AffineDashpot,
    /// Under the affine drive, a background drag `-m * rate * c` on each
    /// particle's fluctuating velocity `c`, 1/time. Default 0 (off); values
    /// well below the shear rate damp fluctuations without fixing them.
    pub background_damping: f64,
}

/// The two shear drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DriveKind {
    /// The profile enters only through the moving Lees-Edwards images;
    /// particles carry their full velocity, so bands and layers form freely.
    Boundary,
    /// Every particle is also advected by `gdot (y - ly/2)` each step and
    /// stores only its fluctuating velocity, as MercuryDPM's simple-shear
    /// drivers do: the mean profile is imposed everywhere.
    Affine,
}

/// What the dashpot sees under the affine drive.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AffineDashpot {
    /// The true relative velocity, fluctuation plus `gdot * b_y` from the
    /// mean shear: the contact dissipates as it would under the boundary
    /// drive, so the two drives differ only in how the profile is imposed.
    Full,
    /// Only the fluctuating relative velocity, as MercuryDPM's drivers do:
    /// the mean shear across a contact is not damped.
    Fluctuating,
}

/// Time step, neighbour lists and guards.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NumericsParams {
    /// Time steps per contact duration `t_c` of the smallest pair:
    /// `dt = t_c / steps_per_contact`. Default 50 (the paper's practice).
    /// Fewer steps run faster with larger errors (see docs/benchmarks.md for
    /// the measured trade-off); below pi/2 no contact can be stable.
    pub steps_per_contact: f64,
    /// Verlet skin, length units: pairs closer than `r_i + r_j + skin` are
    /// listed, and the list is rebuilt when particles could have closed that
    /// gap. Default 0.5 (a quarter diameter; measured fastest at phi = 0.62,
    /// rate 0.1, docs/benchmarks.md).
    pub skin: f64,
    /// Stop the run when an overlap exceeds this fraction of the smallest
    /// radius. Default 1: beyond it a small sphere's centre can sit inside
    /// its partner and pairs start to pass through each other, so the shear
    /// rate is too high for this stiffness (the soft-sphere regime is left
    /// behind). Raise it only to explore that regime knowingly.
    pub max_overlap: f64,
}

/// How the initial packing is made: random non-overlapping insertion in a
/// dilute box, isotropic compression to `phi`, then relaxation at rest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PrepareParams {
    /// Volume fraction of the random insertion (capped at the target).
    /// Default 0.3; random sequential insertion jams near 0.38.
    pub insert_phi: f64,
    /// Compression rate: the box sides shrink as `L' = -rate L`, 1/time.
    /// Default 0.01, slow enough that particles approach at about 2 % of a
    /// diameter per time unit.
    pub compress_rate: f64,
    /// Background drag rate during preparation, 1/time. Default 1.
    pub damping: f64,
    /// Longest relaxation (FIRE energy minimisation) at the target density
    /// before shearing, time units; it stops earlier once the forces are
    /// balanced. Default 50 (about 100 contact durations).
    pub relax_time: f64,
}

/// What is written and how often.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputParams {
    /// Strain between particle (and contact) snapshots. Default 0.5; the
    /// checkpoint is written at the same cadence.
    pub snapshot_every: f64,
    /// Strain between rows of the global time series. Default 0.01, never
    /// less than one time step.
    pub series_every: f64,
    /// Whether contact snapshots are written. Default true.
    pub contacts: bool,
}

impl Default for SystemParams {
    fn default() -> Self {
        Self {
            n: 4096,
            phi: 0.62,
            mean_diameter: 2.0,
            polydispersity: 1.4,
            density: 2000.0,
            seed: 1,
        }
    }
}

impl Default for ContactParams {
    fn default() -> Self {
        Self {
            stiffness: 1e5,
            restitution: 0.804,
        }
    }
}

impl Default for ShearParams {
    fn default() -> Self {
        Self {
            rate: 0.1,
            strain: 10.0,
            drive: DriveKind::Boundary,
            affine_dashpot: AffineDashpot::Full,
            background_damping: 0.0,
        }
    }
}

impl Default for NumericsParams {
    fn default() -> Self {
        Self {
            steps_per_contact: 50.0,
            skin: 0.5,
            max_overlap: 1.0,
        }
    }
}

impl Default for PrepareParams {
    fn default() -> Self {
        Self {
            insert_phi: 0.3,
            compress_rate: 0.01,
            damping: 1.0,
            relax_time: 50.0,
        }
    }
}

impl Default for OutputParams {
    fn default() -> Self {
        Self {
            snapshot_every: 0.5,
            series_every: 0.01,
            contacts: true,
        }
    }
}

/// Quantities that follow from the parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Derived {
    /// Smallest radius `d_p / (1 + w)`, length units.
    pub r_min: f64,
    /// Largest radius `d_p w / (1 + w)`, length units.
    pub r_max: f64,
    /// Mass of a particle of the mean diameter, `rho pi d_p^3 / 6`.
    pub mean_mass: f64,
    /// Mass of the smallest particle `m_s`.
    pub min_mass: f64,
    /// Normal damping `gamma_n`, mass/time.
    pub damping: f64,
    /// Contact duration of the smallest pair `t_c`, time units.
    pub contact_time: f64,
    /// Time step, time units.
    pub dt: f64,
}

impl Params {
    /// Parse a TOML configuration; missing keys take the defaults, unknown
    /// keys are an error (a typo must not silently fall back to a default).
    pub fn from_toml(text: &str) -> Result<Self, SimError> {
        toml::from_str(text).map_err(|e| SimError::Config(e.to_string()))
    }

    /// The configuration as TOML, every key written out.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("parameters always serialise")
    }

    /// The configuration as compact JSON (for Parquet metadata).
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("parameters always serialise")
    }

    /// Read back from [`Self::to_json`].
    pub fn from_json(text: &str) -> Result<Self, SimError> {
        serde_json::from_str(text).map_err(|e| SimError::Config(e.to_string()))
    }

    /// The contact law these parameters define.
    pub fn contact_model(&self) -> LinearSpringDashpot {
        let d = self.derived();
        LinearSpringDashpot {
            stiffness: self.contact.stiffness,
            damping: d.damping,
        }
    }

    /// Derived quantities. Meaningful only for validated parameters.
    pub fn derived(&self) -> Derived {
        let s = &self.system;
        let w = s.polydispersity;
        let r_min = s.mean_diameter / (1.0 + w);
        let r_max = s.mean_diameter * w / (1.0 + w);
        let mass = |r: f64| s.density * crate::state::sphere_volume(r);
        let min_mass = mass(r_min);
        let k = self.contact.stiffness;
        let damping =
            LinearSpringDashpot::damping_for_restitution(k, self.contact.restitution, min_mass);
        let model = LinearSpringDashpot {
            stiffness: k,
            damping,
        };
        let contact_time = model.contact_time(0.5 * min_mass);
        Derived {
            r_min,
            r_max,
            mean_mass: mass(0.5 * s.mean_diameter),
            min_mass,
            damping,
            contact_time,
            dt: contact_time / self.numerics.steps_per_contact,
        }
    }

    /// Check every parameter; the error names the key to change.
    pub fn validate(&self) -> Result<(), SimError> {
        let s = &self.system;
        if s.n == 0 {
            return Err(bad("system.n", s.n, "must be at least 1 (set it with --n)"));
        }
        if s.n > u32::MAX as usize {
            return Err(bad(
                "system.n",
                s.n,
                "particle ids are 32-bit; use fewer particles",
            ));
        }
        positive("system.mean_diameter", s.mean_diameter)?;
        positive("system.density", s.density)?;
        if !(s.polydispersity >= 1.0 && s.polydispersity.is_finite()) {
            return Err(bad(
                "system.polydispersity",
                s.polydispersity,
                "is r_max/r_min and must be a finite number >= 1",
            ));
        }
        if !(s.phi > 0.0 && s.phi <= PHI_MAX) {
            return Err(bad(
                "system.phi",
                s.phi,
                &format!(
                    "must lie in (0, {PHI_MAX}]: random close packing of these spheres is near 0.65 and \
                     beyond {PHI_MAX} only the overlaps grow (set it with --phi)"
                ),
            ));
        }
        positive("contact.stiffness", self.contact.stiffness)?;
        let e = self.contact.restitution;
        if !(e > 0.0 && e <= 1.0) {
            return Err(bad("contact.restitution", e, "must lie in (0, 1]"));
        }
        positive("shear.rate", self.shear.rate)?;
        nonnegative("shear.strain", self.shear.strain)?;
        nonnegative("shear.background_damping", self.shear.background_damping)?;
        let n = &self.numerics;
        if !(n.steps_per_contact >= MIN_STEPS_PER_CONTACT && n.steps_per_contact.is_finite()) {
            return Err(bad(
                "numerics.steps_per_contact",
                n.steps_per_contact,
                &format!(
                    "must be at least pi/2 = {MIN_STEPS_PER_CONTACT:.4}: a larger time step cannot be stable for this \
                     stiffness and the smallest particles' mass (50 is the usual choice)"
                ),
            ));
        }
        positive("numerics.skin", n.skin)?;
        if !(n.max_overlap > 0.0 && n.max_overlap.is_finite()) {
            return Err(bad(
                "numerics.max_overlap",
                n.max_overlap,
                "must be a positive fraction of the smallest radius",
            ));
        }
        let p = &self.prepare;
        if !(p.insert_phi > 0.0 && p.insert_phi <= 0.35) {
            return Err(bad(
                "prepare.insert_phi",
                p.insert_phi,
                "must lie in (0, 0.35]: random insertion cannot reach denser packings in reasonable time",
            ));
        }
        positive("prepare.compress_rate", p.compress_rate)?;
        nonnegative("prepare.damping", p.damping)?;
        nonnegative("prepare.relax_time", p.relax_time)?;
        let o = &self.output;
        positive("output.snapshot_every", o.snapshot_every)?;
        positive("output.series_every", o.series_every)?;
        if o.series_every > o.snapshot_every {
            return Err(bad(
                "output.series_every",
                o.series_every,
                "must not exceed output.snapshot_every (series rows are flushed with each snapshot)",
            ));
        }
        // The neighbour search needs the box to be wider than twice the
        // largest list cutoff, so that a pair has at most one image in range.
        let d = self.derived();
        let side = self.box_side();
        let cutoff = 2.0 * d.r_max + n.skin;
        if side < 2.0 * cutoff {
            return Err(SimError::InvalidParam {
                key: "system.n".into(),
                value: s.n.to_string(),
                reason: format!(
                    "gives a box of side {side:.3} at phi = {}, narrower than twice the neighbour cutoff \
                     {cutoff:.3}: use more particles (at least {}), a lower phi or a smaller skin",
                    s.phi,
                    min_particles(self, 2.0 * cutoff)
                ),
            });
        }
        Ok(())
    }

    /// Total particle volume for `n` particles is random; this is the cube
    /// side for the *expected* volume, used only for the box-size check.
    fn box_side(&self) -> f64 {
        let d = self.derived();
        // <r^3> for r uniform in [a, b] is (b^4 - a^4) / (4 (b - a)).
        let (a, b) = (d.r_min, d.r_max);
        let r3 = if b > a {
            (b.powi(4) - a.powi(4)) / (4.0 * (b - a))
        } else {
            a.powi(3)
        };
        let volume = self.system.n as f64 * 4.0 / 3.0 * std::f64::consts::PI * r3;
        (volume / self.system.phi).cbrt()
    }
}

fn min_particles(p: &Params, side: f64) -> usize {
    let per = p.box_side().powi(3) / p.system.n as f64;
    (side.powi(3) / per).ceil() as usize
}

fn bad(key: &str, value: impl std::fmt::Display, reason: &str) -> SimError {
    SimError::InvalidParam {
        key: key.into(),
        value: value.to_string(),
        reason: reason.into(),
    }
}

fn positive(key: &str, v: f64) -> Result<(), SimError> {
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(bad(key, v, "must be a finite number > 0"))
    }
}

fn nonnegative(key: &str, v: f64) -> Result<(), SimError> {
    if v >= 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(bad(key, v, "must be a finite number >= 0"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_reproduce_table_1() {
        let p = Params::default();
        p.validate().unwrap();
        let d = p.derived();
        // Table 1 quotes gamma_n = 2159 and t_c = 0.49 to the digits shown;
        // the formula gives 2157.6 (the paper rounds m_s), so 0.1 % is the
        // precision of the table, not of our arithmetic.
        assert!(
            (d.damping / 2159.0 - 1.0).abs() < 1e-3,
            "gamma {}",
            d.damping
        );
        assert!(
            (d.contact_time - 0.49).abs() < 0.005,
            "t_c {}",
            d.contact_time
        );
        assert!((d.r_min - 2.0 / 2.4).abs() < 1e-12);
        assert!((d.r_max - 2.8 / 2.4).abs() < 1e-12);
        // m_s = m_p / ((1 + w)/2)^3 as the paper writes it
        assert!((d.min_mass - d.mean_mass / 1.2f64.powi(3)).abs() < 1e-9 * d.min_mass);
        assert!((d.dt - d.contact_time / 50.0).abs() < 1e-15);
    }

    #[test]
    fn toml_round_trip_and_partial_files() {
        let p = Params::default();
        let back = Params::from_toml(&p.to_toml()).unwrap();
        assert_eq!(p, back);
        let partial = Params::from_toml("[system]\nphi = 0.55\n").unwrap();
        assert_eq!(partial.system.phi, 0.55);
        assert_eq!(partial.system.n, 4096);
        assert_eq!(Params::from_json(&p.to_json()).unwrap(), p);
    }

    #[test]
    fn the_shipped_paper_config_is_the_default() {
        let text = include_str!("../../../data/paper.toml");
        assert_eq!(Params::from_toml(text).unwrap(), Params::default());
    }

    #[test]
    fn unknown_keys_are_refused() {
        let e = Params::from_toml("[system]\nphii = 0.55\n").unwrap_err();
        assert!(e.to_string().contains("phii"), "{e}");
        let e = Params::from_toml("[sytem]\nphi = 0.55\n").unwrap_err();
        assert!(e.to_string().contains("sytem"), "{e}");
    }

    #[test]
    fn impossible_values_name_the_key() {
        type Edit = Box<dyn Fn(&mut Params)>;
        let cases: Vec<(&str, Edit)> = vec![
            ("system.phi", Box::new(|p| p.system.phi = 0.9)),
            ("system.phi", Box::new(|p| p.system.phi = f64::NAN)),
            ("system.phi", Box::new(|p| p.system.phi = 0.0)),
            ("shear.rate", Box::new(|p| p.shear.rate = f64::NAN)),
            ("shear.rate", Box::new(|p| p.shear.rate = -1.0)),
            (
                "numerics.steps_per_contact",
                Box::new(|p| p.numerics.steps_per_contact = 1.5),
            ),
            (
                "contact.restitution",
                Box::new(|p| p.contact.restitution = 1.5),
            ),
            ("system.n", Box::new(|p| p.system.n = 0)),
            ("system.n", Box::new(|p| p.system.n = 20)),
            (
                "output.series_every",
                Box::new(|p| p.output.series_every = 1.0),
            ),
        ];
        for (key, f) in cases {
            let mut p = Params::default();
            f(&mut p);
            let e = p.validate().unwrap_err();
            assert!(e.to_string().contains(key), "expected {key} in: {e}");
        }
    }

    #[test]
    fn the_smallest_valid_box_is_accepted() {
        let mut p = Params::default();
        p.system.n = 200;
        p.system.phi = 0.3;
        p.validate().unwrap();
    }
}
