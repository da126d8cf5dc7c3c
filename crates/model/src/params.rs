//! Run parameters: the paper's Table 1 built in, every field documented with
//! its meaning, unit, default and when to change it, and one validation pass
//! that turns a parsed file or flag set into something the simulator can run.

use serde::{Deserialize, Serialize};

use crate::contact::LinearSpringDashpot;
use crate::drag::{Drag, DragFrame, DragLaw};
use crate::error::ModelError;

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
/// JSON in the files' metadata. Files written before the drag became a
/// coefficient (`shear.background_damping`, a rate) still load: see
/// [`ShearParams::background_drag`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(try_from = "ParamsFile")]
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
    /// Relative side lengths `[x, y, z]` of the box, scaled together to
    /// hold the particles at `phi`; only their ratios matter. Default `[1,
    /// 1, 1]`, a cube (the paper). Change it to shear a box of another
    /// shape at the same N and phi: `[1, a, 1]` makes the height `L_y`
    /// `a^(2/3)` times the cube's, to test whether the layers along y are
    /// set by how many fit in the height. Every side must stay wider than
    /// twice the neighbour cutoff (checked).
    #[serde(skip_serializing_if = "is_cube", deserialize_with = "three_sides")]
    pub box_shape: [f64; 3],
}

/// The most one side of `system.box_shape` may exceed another: far beyond
/// any shape a shear study needs, and within what the sides' arithmetic
/// holds exactly.
pub const MAX_BOX_RATIO: f64 = 100.0;

/// `box_shape` as three numbers exactly (serde's fixed-size arrays let
/// longer lists through, cut to their first three).
fn three_sides<'de, D: serde::Deserializer<'de>>(d: D) -> Result<[f64; 3], D::Error> {
    let v = Vec::<f64>::deserialize(d)?;
    <[f64; 3]>::try_from(v.as_slice()).map_err(|_| {
        serde::de::Error::custom(format!(
            "box_shape takes three relative side lengths [x, y, z], not {}",
            v.len()
        ))
    })
}

/// Whether `shape` is the default cube (left out of written configurations,
/// so that those of earlier versions read and compare unchanged).
fn is_cube(shape: &[f64; 3]) -> bool {
    *shape == [1.0; 3]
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
    /// Background drag coefficient `C`, mass/time: a force `-C c_i` on each
    /// particle's fluctuating velocity `c_i` (its velocity relative to the
    /// imposed profile `shear_rate (y - ly/2)`), under either drive. Default
    /// 0 (off). The paper's MercuryDPM drivers use `0.1 gamma_n`, about 216
    /// (`data/mercury_model.toml`): a drag time `m/C` of about 39 for the
    /// mean particle, which makes flows slower than a shear rate of about
    /// 1e-2 overdamped (docs/physics.md). Files that give the older
    /// `background_damping = zeta` (a rate, 1/time, which acted only under
    /// the affine drive) load as `background_drag = zeta * <m>` with
    /// `drag_law = "mass"`, the same force, and as no drag under the
    /// boundary drive, which ignored it.
    pub background_drag: f64,
    /// How the drag depends on the particle. Default `uniform` (the same `C`
    /// for every particle, as the paper's drivers); `mass` scales it with
    /// the mass at the same mean (`C m_i / <m>`, `<m>` the expected mean
    /// mass), a drag of one rate `C / <m>` for all.
    pub drag_law: DragLaw,
    /// Relative to what the drag acts. Default `imposed` (the linear
    /// profile, as the paper's drivers); `local` takes the local mean flow
    /// instead, the imposed profile plus the mean fluctuation of the
    /// particle's slab of the height (one mean diameter thick): the drag
    /// then damps the fluctuations about the flow there, and no longer
    /// holds the flow to the imposed profile. Change it to test whether a
    /// result (layering, no shear band) is the drag frame's. Needs a drag.
    pub drag_frame: DragFrame,
    /// What holds the box height `L_y`. Default `volume` (fixed, the
    /// paper's ensemble); `pressure` lets a servo move it so that
    /// `p = tr(sigma)/3` holds at `shear.pressure` (docs/physics.md,
    /// "Imposed pressure"), and the volume fraction becomes an output.
    pub control: Control,
    /// Target pressure under `control = "pressure"`, stress units (the
    /// paper's `p`, kinetic plus contact). Default 0 (unset; required, and
    /// only allowed, with the pressure control). Starting from
    /// `system.phi`, the box follows the servo to the volume fraction that
    /// holds it.
    pub pressure: f64,
    /// Servo time of the pressure control, in strain units: the box height
    /// changes at the rate `d ln L_y / dt = e / t_s` with `e = (p - P) /
    /// P` clamped to [-1, 1] and `t_s = servo_strain / rate`. Default 5.
    /// Larger is steadier and slower to settle: a packing whose pressure
    /// changes by `G` times the relative volume change settles in about
    /// `servo_strain / G` strain units, and rings when `t_s` is below
    /// about `4 G` times the time its pressure takes to follow a volume
    /// change (docs/physics.md has the measured settling). The
    /// shear-stress control uses it too, in the same units: the rate
    /// changes as `d ln rate / d strain = e / servo_strain`.
    pub servo_strain: f64,
    /// Target shear stress `tau = -sigma_xy`, stress units: a servo moves
    /// the shear rate so that tau holds at it (docs/physics.md, "Imposed
    /// shear stress"), at fixed volume or with the pressure control.
    /// Default 0: the rate is imposed. With a target, `shear.rate` is the
    /// starting rate and sets the run's clock: the run lasts `shear.strain
    /// / shear.rate` time units with snapshots every `output.snapshot_every
    /// / shear.rate`, and the strain it reaches and the rate are outputs.
    pub shear_stress: f64,
}

/// What holds the box height.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Control {
    /// The box is fixed: volume-controlled shear at `system.phi`.
    #[default]
    Volume,
    /// The box height follows a servo on the pressure `shear.pressure`.
    Pressure,
}

/// The two shear drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum DriveKind {
    /// The profile enters only through the moving Lees-Edwards images;
    /// particles carry their full velocity, so bands and layers form freely.
    #[default]
    Boundary,
    /// Every particle is also advected by `gdot (y - ly/2)` each step and
    /// stores only its fluctuating velocity, as MercuryDPM's simple-shear
    /// drivers do: the mean profile is imposed everywhere.
    Affine,
}

/// What the dashpot sees under the affine drive.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum AffineDashpot {
    /// The true relative velocity, fluctuation plus `gdot * b_y` from the
    /// mean shear: the contact dissipates as it would under the boundary
    /// drive, so the two drives differ only in how the profile is imposed.
    #[default]
    Full,
    /// Only the fluctuating relative velocity, as MercuryDPM's drivers do:
    /// the mean shear across a contact is not damped.
    Fluctuating,
}

/// The arithmetic of a touching pair's force.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    /// Everything in f64.
    #[default]
    Double,
    /// Positions and velocities subtracted in f64; the distance, normal,
    /// overlap and force computed in f32, and the pair's force kept for the
    /// partner's gather in f32 (half the bytes); every sum over pairs in
    /// f64. The overlap (a small difference of two radii sums of order one)
    /// then carries a relative rounding of about 1e-5.
    Mixed,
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
    /// gap. Default 0.5 (a quarter diameter): at phi = 0.62, rate 0.1 it is
    /// faster than 0.3 or 0.4 and as fast as 0.6 or 0.7
    /// (docs/benchmarks.md).
    pub skin: f64,
    /// Stop the run when an overlap exceeds this fraction of the smallest
    /// radius. Default 1: beyond it a small sphere's centre can sit inside
    /// its partner and pairs start to pass through each other, so the shear
    /// rate is too high for this stiffness (the soft-sphere regime is left
    /// behind). Raise it only to explore that regime knowingly.
    pub max_overlap: f64,
    /// The arithmetic of the pair forces. Default "double"; "mixed" (f32
    /// where the digits allow, see [`Precision::Mixed`]) is on the
    /// speed-accuracy chart of docs/benchmarks.md: choose it only where
    /// that chart shows a gain on your system.
    pub precision: Precision,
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
    /// Start from the last checkpoint of this run folder instead of
    /// preparing a packing (flag `--from RUN`, which stores the absolute
    /// path): its particles, box and offset, under this run's shear (the
    /// lab velocities kept under the boundary drive, the fluctuations under
    /// the affine drive). Its `[system]` must be this run's. A relative
    /// path is read from this run's folder (a chained sweep's points give
    /// `../<the point before>`). Default none.
    /// The way to trace a flow curve up or down from one state, or to
    /// impose a stress on a structure another run grew.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub from: Option<String>,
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
            box_shape: [1.0; 3],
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
            background_drag: 0.0,
            drag_law: DragLaw::Uniform,
            drag_frame: DragFrame::Imposed,
            control: Control::Volume,
            pressure: 0.0,
            servo_strain: 5.0,
            shear_stress: 0.0,
        }
    }
}

impl Default for NumericsParams {
    fn default() -> Self {
        Self {
            steps_per_contact: 50.0,
            skin: 0.5,
            max_overlap: 1.0,
            precision: Precision::Double,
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
            from: None,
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

/// Parameters that passed [`Params::validate`], with the quantities derived
/// from them; read the parameters through it (it dereferences to
/// [`Params`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Valid {
    params: Params,
    derived: Derived,
}

impl Valid {
    /// The derived quantities: radii, masses, damping, time step.
    pub fn derived(&self) -> &Derived {
        &self.derived
    }

    /// The parameters.
    pub fn params(&self) -> &Params {
        &self.params
    }
}

impl std::ops::Deref for Valid {
    type Target = Params;

    fn deref(&self) -> &Params {
        &self.params
    }
}

impl Params {
    /// Parse a TOML configuration; missing keys take the defaults, unknown
    /// keys are an error (a typo must not silently fall back to a default).
    pub fn from_toml(text: &str) -> Result<Self, ModelError> {
        toml::from_str(text).map_err(|e| ModelError::Config(crate::excerpt::toml_error(text, &e)))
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
    pub fn from_json(text: &str) -> Result<Self, ModelError> {
        serde_json::from_str(text).map_err(|e| ModelError::Config(e.to_string()))
    }

    /// The model in a few words (drive, dashpot, drag), for legends and
    /// tables: "boundary", or "affine, fluctuating dashpot, drag 215.7" (four
    /// significant digits).
    pub fn model_label(&self) -> String {
        let sh = &self.shear;
        let mut label = match (sh.drive, sh.affine_dashpot) {
            (DriveKind::Boundary, _) => "boundary".to_string(),
            (DriveKind::Affine, AffineDashpot::Full) => "affine".to_string(),
            (DriveKind::Affine, AffineDashpot::Fluctuating) => {
                "affine, fluctuating dashpot".to_string()
            }
        };
        if sh.background_drag > 0.0 {
            // four significant digits
            let scale = 10f64.powi(3 - sh.background_drag.log10().floor() as i32);
            let c = (sh.background_drag * scale).round() / scale;
            label.push_str(&format!(", drag {c}"));
            if sh.drag_law == DragLaw::Mass {
                label.push_str(" (mass)");
            }
            if sh.drag_frame == DragFrame::Local {
                label.push_str(", local frame");
            }
        }
        label
    }

    /// The contact law these parameters define.
    pub fn contact_model(&self) -> LinearSpringDashpot {
        let d = self.derived();
        LinearSpringDashpot {
            stiffness: self.contact.stiffness,
            damping: d.damping,
        }
    }

    /// Derived quantities. Meaningful only for validated parameters: from
    /// outside the crate, [`Valid::derived`] is the way to them.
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

    /// Check every parameter; the error names the key to change. The
    /// parameters that pass come back with their derived quantities.
    pub fn validate(&self) -> Result<Valid, ModelError> {
        self.check_system()?;
        self.check_contact_and_shear()?;
        self.check_numerics()?;
        self.check_preparation_and_output()?;
        let derived = self.derived();
        self.check_cost(&derived)?;
        self.check_box(&derived)?;
        Ok(Valid {
            params: self.clone(),
            derived,
        })
    }

    /// `[system]`: a count, sizes and a volume fraction a packing can have.
    fn check_system(&self) -> Result<(), ModelError> {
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
        if let Some(a) = s.box_shape.iter().find(|a| !(**a > 0.0 && a.is_finite())) {
            return Err(bad(
                "system.box_shape",
                format!("{:?}", s.box_shape),
                &format!(
                    "holds {a}: give three positive finite relative side lengths [x, y, z], such as \
                     [1.0, 1.0, 1.0] for a cube"
                ),
            ));
        }
        let (lo, hi) = s
            .box_shape
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(lo, hi), &a| {
                (lo.min(a), hi.max(a))
            });
        if hi / lo > MAX_BOX_RATIO {
            return Err(bad(
                "system.box_shape",
                format!("{:?}", s.box_shape),
                &format!(
                    "has sides {:.3e} times apart, more than the {MAX_BOX_RATIO} allowed: bring them \
                     closer (only their ratios matter)",
                    hi / lo
                ),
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
        Ok(())
    }

    /// `[contact]` and `[shear]`: each value in its range.
    fn check_contact_and_shear(&self) -> Result<(), ModelError> {
        positive("contact.stiffness", self.contact.stiffness)?;
        let e = self.contact.restitution;
        if !(e > 0.0 && e <= 1.0) {
            return Err(bad("contact.restitution", e, "must lie in (0, 1]"));
        }
        positive("shear.rate", self.shear.rate)?;
        nonnegative("shear.strain", self.shear.strain)?;
        nonnegative("shear.background_drag", self.shear.background_drag)?;
        if self.shear.drag_frame == DragFrame::Local && self.shear.background_drag == 0.0 {
            return Err(ModelError::Config(
                "shear.drag_frame = \"local\" sets the frame of the background drag, and there is none: \
                 give shear.background_drag, or drop drag_frame"
                    .into(),
            ));
        }
        self.check_control()
    }

    /// The servos: targets the contacts can hold within the overlap guard,
    /// and servos slower than the contacts.
    fn check_control(&self) -> Result<(), ModelError> {
        let sh = &self.shear;
        nonnegative("shear.shear_stress", sh.shear_stress)?;
        if sh.shear_stress > 0.0 {
            positive("shear.servo_strain", sh.servo_strain)?;
            self.check_servo_time()?;
        }
        match sh.control {
            Control::Volume => {
                if sh.pressure != 0.0 {
                    return Err(bad(
                        "shear.pressure",
                        sh.pressure,
                        "is a target for shear.control = \"pressure\" (flag --pressure); at fixed volume leave it \
                         out, or set the control",
                    ));
                }
                Ok(())
            }
            Control::Pressure => {
                positive("shear.pressure", sh.pressure)?;
                positive("shear.servo_strain", sh.servo_strain)?;
                let d = self.derived();
                let overlap = self.mean_overlap_at(sh.pressure);
                // the largest overlap of a sheared packing runs to a few
                // times the mean (3 to 5 near jamming)
                let limit = self.numerics.max_overlap * d.r_min;
                if 4.0 * overlap > limit {
                    return Err(bad(
                        "shear.pressure",
                        sh.pressure,
                        &format!(
                            "needs a mean overlap of about {overlap:.3} (z = 6 contacts at phi 0.64), so its \
                             largest would pass the guard's {limit:.3} (numerics.max_overlap of the smallest \
                             radius): lower the pressure below {:.4e} or stiffen the contacts",
                            sh.pressure * limit / (4.0 * overlap)
                        ),
                    ));
                }
                self.check_servo_time()
            }
        }
    }

    /// A servo time `servo_strain / rate` of at least 100 contact
    /// durations.
    fn check_servo_time(&self) -> Result<(), ModelError> {
        let sh = &self.shear;
        let t_c = self.derived().contact_time;
        let servo_time = sh.servo_strain / sh.rate;
        if servo_time < 100.0 * t_c {
            return Err(bad(
                "shear.servo_strain",
                sh.servo_strain,
                &format!(
                    "makes the servo time {servo_time:.3} at rate {}, under 100 contact durations ({:.3}): \
                     the servo would act faster than the contacts settle. Raise it to at least {:.3e}",
                    sh.rate,
                    100.0 * t_c,
                    100.0 * t_c * sh.rate
                ),
            ));
        }
        Ok(())
    }

    /// The mean overlap, length units, that a packing at volume fraction
    /// 0.64 with six contacts a particle needs to hold the pressure `p`:
    /// from `p = z phi k delta / (pi d^2)`, the contact virial of `z/2`
    /// pairs a particle at separation `d`.
    pub fn mean_overlap_at(&self, p: f64) -> f64 {
        let d = self.system.mean_diameter;
        std::f64::consts::PI * d * d * p / (6.0 * 0.64 * self.contact.stiffness)
    }

    /// `[numerics]`: a time step that can be stable, a skin and an overlap
    /// limit.
    fn check_numerics(&self) -> Result<(), ModelError> {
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
        Ok(())
    }

    /// `[prepare]` and `[output]`.
    fn check_preparation_and_output(&self) -> Result<(), ModelError> {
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
        if p.from.as_deref().is_some_and(str::is_empty) {
            return Err(bad(
                "prepare.from",
                "\"\"",
                "must name a run folder to start from (or be left out)",
            ));
        }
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
        Ok(())
    }

    /// The work the time step implies: at least one shear step, no run a
    /// machine cannot finish, a drag the time step can follow.
    fn check_cost(&self, d: &Derived) -> Result<(), ModelError> {
        let strain_per_step = self.shear.rate * d.dt;
        if self.shear.strain > 0.0 && (self.shear.strain / strain_per_step).round() < 1.0 {
            return Err(bad(
                "shear.rate",
                self.shear.rate,
                &format!(
                    "shears by {strain_per_step:.3e} in one time step (dt = {:.3e}), more than twice the requested \
                     shear.strain = {}: not one step would run. Lower the rate or ask for more strain",
                    d.dt, self.shear.strain
                ),
            ));
        }
        // a snapshot is a part of each table and a checkpoint: one a step
        // is no more data, only a hundred times the disk (series rows, a
        // few numbers each, are simply taken every step at most)
        let every = self.output.snapshot_every;
        if self.shear.strain > 0.0 && every < strain_per_step {
            return Err(bad(
                "output.snapshot_every",
                every,
                &format!(
                    "is less than the strain of one time step ({strain_per_step:.3e}): give at least that, or lower \
                     numerics.steps_per_contact"
                ),
            ));
        }
        // Work no machine finishes is refused before it starts: 1e10 steps
        // is ten times the paper's slowest runs (rate 1e-6 to strain 10) and
        // about two weeks at 1e4 steps per second.
        const MAX_STEPS: f64 = 1e10;
        let shear_steps = self.shear.strain / strain_per_step;
        if shear_steps > MAX_STEPS {
            return Err(bad(
                "shear.rate",
                self.shear.rate,
                &format!(
                    "needs {shear_steps:.2e} time steps to reach shear.strain = {} (dt = {:.3e}): more than {MAX_STEPS:e}, \
                     which no run finishes. Raise the rate, lower the strain or lower numerics.steps_per_contact",
                    self.shear.strain, d.dt
                ),
            ));
        }
        let prepare_steps = self.prepare.relax_time / d.dt;
        if prepare_steps > MAX_STEPS {
            return Err(bad(
                "numerics.steps_per_contact",
                self.numerics.steps_per_contact,
                &format!(
                    "makes dt = {:.3e}, so the preparation's relax_time = {} alone needs {prepare_steps:.2e} steps: more \
                     than {MAX_STEPS:e}, which no run finishes. Lower numerics.steps_per_contact",
                    d.dt, self.prepare.relax_time
                ),
            ));
        }
        // The drag is integrated with the dashpot's predictor, whose error
        // per step is (rate dt)^3 / 6 (docs/physics.md): a rate near 1/dt
        // would be neither accurate nor, from 2/dt, stable.
        let fastest = self.drag().rate(1.0 / d.min_mass);
        if fastest * d.dt > 0.1 {
            return Err(bad(
                "shear.background_drag",
                self.shear.background_drag,
                &format!(
                    "relaxes the lightest particle's velocity in {:.1} time steps (fewer than 10): the time step \
                     cannot follow it; lower the drag or raise numerics.steps_per_contact",
                    1.0 / (fastest * d.dt)
                ),
            ));
        }
        Ok(())
    }

    /// A box wide enough for the neighbour search.
    fn check_box(&self, d: &Derived) -> Result<(), ModelError> {
        // The neighbour search needs the box to be wider than twice the
        // largest list cutoff, so that a pair has at most one image in range.
        let (s, n) = (&self.system, &self.numerics);
        let sides = self.expected_box_sides();
        let side = sides.iter().copied().fold(f64::INFINITY, f64::min);
        let cutoff = 2.0 * d.r_max + n.skin;
        if side < 2.0 * cutoff {
            let shape = if is_cube(&s.box_shape) {
                String::new()
            } else {
                " or a box_shape nearer a cube".into()
            };
            return Err(ModelError::InvalidParam {
                key: "system.n".into(),
                value: s.n.to_string(),
                reason: format!(
                    "gives a box whose narrowest side is {side:.3} at phi = {}, narrower than {:.3}, twice \
                     the neighbour cutoff {cutoff:.3}: use more particles (at least {}), a lower phi, a \
                     smaller skin{shape}",
                    s.phi,
                    2.0 * cutoff,
                    // a side grows as the cube root of N
                    (s.n as f64 * (2.0 * cutoff / side).powi(3)).ceil() as usize
                ),
            });
        }
        Ok(())
    }

    /// The expected particle volume `4 pi <r^3> / 3`, length^3, for radii
    /// uniform in `[r_min, r_max]`.
    fn expected_volume(&self) -> f64 {
        let d = self.derived();
        // <r^3> for r uniform in [a, b] is (b^4 - a^4) / (4 (b - a)).
        let (a, b) = (d.r_min, d.r_max);
        let r3 = if b > a {
            (b.powi(4) - a.powi(4)) / (4.0 * (b - a))
        } else {
            a.powi(3)
        };
        4.0 / 3.0 * std::f64::consts::PI * r3
    }

    /// The expected mass of a particle `<m> = rho 4 pi <r^3> / 3`, mass
    /// units (8610 for Table 1; the mean-diameter particle weighs 8378).
    pub fn expected_mean_mass(&self) -> f64 {
        self.system.density * self.expected_volume()
    }

    /// The background drag these parameters describe: `shear.background_drag`
    /// under `shear.drag_law`, the mass law at the rate that gives the mean
    /// particle the same coefficient.
    pub fn drag(&self) -> Drag {
        Drag::new(
            self.shear.drag_law,
            self.shear.background_drag,
            self.expected_mean_mass(),
        )
    }

    /// The box sides `[L_x, L_y, L_z]`, length units, of the shape
    /// `system.box_shape` that holds particles of total volume `volume`
    /// (length^3) at volume fraction `phi`; only the shape's ratios count
    /// (it is divided by its largest side first, so that no product of
    /// sides overflows). A cube's side is `(volume / phi)^(1/3)` to the
    /// last bit.
    pub fn box_sides(&self, volume: f64, phi: f64) -> [f64; 3] {
        let shape = self.system.box_shape;
        let largest = shape.iter().copied().fold(0.0, f64::max);
        let a = shape.map(|a| a / largest);
        let scale = (volume / phi / (a[0] * a[1] * a[2])).cbrt();
        a.map(|a| a * scale)
    }

    /// Total particle volume for `n` particles is random; these are the
    /// sides for the *expected* volume, used only for the box-size check.
    fn expected_box_sides(&self) -> [f64; 3] {
        self.box_sides(
            self.system.n as f64 * self.expected_volume(),
            self.system.phi,
        )
    }
}

/// [`Params`] as files hold it: the same keys plus the older rate-based
/// drag, converted on reading.
#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
struct ParamsFile {
    system: SystemParams,
    contact: ContactParams,
    shear: ShearFile,
    numerics: NumericsParams,
    prepare: PrepareParams,
    output: OutputParams,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, default)]
struct ShearFile {
    rate: f64,
    strain: f64,
    drive: DriveKind,
    affine_dashpot: AffineDashpot,
    background_drag: Option<f64>,
    drag_law: Option<DragLaw>,
    drag_frame: DragFrame,
    /// Before the drag was a coefficient: a rate, 1/time, affine drive only.
    background_damping: Option<f64>,
    control: Control,
    pressure: f64,
    servo_strain: f64,
    shear_stress: f64,
}

impl Default for ShearFile {
    fn default() -> Self {
        let d = ShearParams::default();
        Self {
            rate: d.rate,
            strain: d.strain,
            drive: d.drive,
            affine_dashpot: d.affine_dashpot,
            background_drag: None,
            drag_law: None,
            drag_frame: d.drag_frame,
            background_damping: None,
            control: d.control,
            pressure: d.pressure,
            servo_strain: d.servo_strain,
            shear_stress: d.shear_stress,
        }
    }
}

impl TryFrom<ParamsFile> for Params {
    type Error = String;

    fn try_from(f: ParamsFile) -> Result<Self, String> {
        let s = f.shear;
        let mut p = Params {
            system: f.system,
            contact: f.contact,
            shear: ShearParams {
                rate: s.rate,
                strain: s.strain,
                drive: s.drive,
                affine_dashpot: s.affine_dashpot,
                background_drag: s.background_drag.unwrap_or(0.0),
                drag_law: s.drag_law.unwrap_or_default(),
                drag_frame: s.drag_frame,
                control: s.control,
                pressure: s.pressure,
                servo_strain: s.servo_strain,
                shear_stress: s.shear_stress,
            },
            numerics: f.numerics,
            prepare: f.prepare,
            output: f.output,
        };
        if let Some(zeta) = s.background_damping {
            if s.background_drag.is_some() || s.drag_law.is_some() {
                return Err("shear.background_damping (a rate, 1/time) is the older form of \
                            shear.background_drag (a coefficient, mass/time): give only background_drag"
                    .into());
            }
            // what the rate meant: -zeta m c under the affine drive, ignored
            // under the boundary drive
            if p.shear.drive == DriveKind::Affine && zeta != 0.0 {
                p.shear.background_drag = zeta * p.expected_mean_mass();
                p.shear.drag_law = DragLaw::Mass;
            }
        }
        Ok(p)
    }
}

fn bad(key: &str, value: impl std::fmt::Display, reason: &str) -> ModelError {
    ModelError::InvalidParam {
        key: key.into(),
        value: value.to_string(),
        reason: reason.into(),
    }
}

fn positive(key: &str, v: f64) -> Result<(), ModelError> {
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(bad(key, v, "must be a finite number > 0"))
    }
}

fn nonnegative(key: &str, v: f64) -> Result<(), ModelError> {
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
            // one step at 1e4 shears by 98, past the 10 asked for
            ("shear.rate", Box::new(|p| p.shear.rate = 1e4)),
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

    #[test]
    fn a_box_shape_sets_the_ratios_of_the_sides_at_the_same_volume() {
        let mut p = Params::default();
        p.system.box_shape = [1.0, 1.5, 0.8];
        let volume = 1234.5;
        let [x, y, z] = p.box_sides(volume, 0.6);
        // ratios and the volume to rounding (a few ulps of each product)
        assert!((y / x - 1.5).abs() < 1e-14 && (z / x - 0.8).abs() < 1e-14);
        assert!((x * y * z * 0.6 / volume - 1.0).abs() < 1e-14);
        // the cube's side is the plain cube root, to the last bit (earlier
        // versions' packings are reproduced exactly)
        let cube = Params::default().box_sides(volume, 0.6);
        assert_eq!(cube, [(volume / 0.6f64).cbrt(); 3]);
        // left out of written configurations while a cube, kept otherwise
        assert!(!Params::default().to_json().contains("box_shape"));
        assert_eq!(Params::from_json(&p.to_json()).unwrap(), p);
        let t = Params::from_toml("[system]\nbox_shape = [1.0, 1.5, 0.8]\n").unwrap();
        assert_eq!(t.system.box_shape, [1.0, 1.5, 0.8]);
    }

    #[test]
    fn a_box_shape_that_cannot_be_built_is_refused() {
        for bad in [
            [1.0, 0.0, 1.0],
            [1.0, -2.0, 1.0],
            [f64::NAN, 1.0, 1.0],
            [1.0, 1.0, f64::INFINITY],
        ] {
            let mut p = Params::default();
            p.system.box_shape = bad;
            let e = p.validate().unwrap_err().to_string();
            assert!(
                e.contains("system.box_shape") && e.contains("positive"),
                "{e}"
            );
        }
        // too flat for the neighbour search: its narrowest side is named,
        // with the way out
        let mut p = Params::default();
        p.system.n = 400;
        p.system.box_shape = [1.0, 0.05, 1.0];
        let e = p.validate().unwrap_err().to_string();
        assert!(
            e.contains("narrowest side") && e.contains("box_shape nearer a cube"),
            "{e}"
        );
        p.system.box_shape = [1.0, 1.5, 1.0];
        p.validate().unwrap();
        // sides too far apart, however many particles
        p.system.n = 1 << 20;
        for far in [[1.0, 101.0, 1.0], [5e-324, 1.0, 1.0], [1.7e308, 1.0, 1.0]] {
            p.system.box_shape = far;
            let e = p.validate().unwrap_err().to_string();
            assert!(
                e.contains("system.box_shape") && e.contains("ratios"),
                "{e}"
            );
        }
        // a cube of any scale is the cube, to the last bit (no overflow of
        // the sides' product)
        for scale in [1e-300, 0.01, 2.0, 1e150, 1.7e308] {
            p.system.box_shape = [scale; 3];
            p.validate().unwrap();
            assert_eq!(p.box_sides(1234.5, 0.6), [(1234.5f64 / 0.6).cbrt(); 3]);
        }
        // lists of other lengths than three are refused, not cut
        for list in ["[1.0, 2.0]", "[1.0, 2.0, 1.0, 5.0]", "[]"] {
            let e = Params::from_toml(&format!("[system]\nbox_shape = {list}\n")).unwrap_err();
            assert!(
                e.to_string().contains("three relative side lengths"),
                "{list}: {e}"
            );
        }
        // the narrow-box message names the limit it applies
        let mut p = Params::default();
        p.system.n = 10;
        let e = p.validate().unwrap_err().to_string();
        assert!(
            e.contains("narrower than 5.667, twice the neighbour cutoff 2.833"),
            "{e}"
        );
    }

    #[test]
    fn the_older_rate_drag_loads_as_the_same_force() {
        // affine: -zeta m c, now C = zeta <m> under the mass law
        let p =
            Params::from_toml("[shear]\ndrive = \"affine\"\nbackground_damping = 1e-4\n").unwrap();
        assert_eq!(p.shear.drag_law, DragLaw::Mass);
        let rate = p.drag().rate(1.0);
        assert!((rate / 1e-4 - 1.0).abs() < 1e-15, "{rate}");
        // the boundary drive ignored it, and still does
        let p = Params::from_toml("[shear]\nbackground_damping = 1e-4\n").unwrap();
        assert_eq!(p.shear.background_drag, 0.0);
        // and JSON (the files' metadata, checkpoints) takes the same path
        let j = r#"{"shear":{"drive":"affine","background_damping":0.01}}"#;
        assert_eq!(Params::from_json(j).unwrap().shear.drag_law, DragLaw::Mass);
        let e = Params::from_toml("[shear]\nbackground_damping = 1e-4\nbackground_drag = 2.0\n")
            .unwrap_err();
        assert!(e.to_string().contains("give only background_drag"), "{e}");
    }

    #[test]
    fn a_drag_the_time_step_cannot_follow_is_refused() {
        let mut p = Params::default();
        p.shear.background_drag = 215.7;
        p.validate().unwrap();
        // the lightest particle (4848) relaxing within ten steps of 0.0098
        p.shear.background_drag = 5e4;
        let e = p.validate().unwrap_err().to_string();
        assert!(
            e.contains("shear.background_drag") && e.contains("time steps"),
            "{e}"
        );
    }

    #[test]
    fn model_labels_name_drive_dashpot_and_drag() {
        let mut p = Params::default();
        assert_eq!(p.model_label(), "boundary");
        p.shear.drive = DriveKind::Affine;
        p.shear.affine_dashpot = AffineDashpot::Fluctuating;
        p.shear.background_drag = 215.7215;
        assert_eq!(p.model_label(), "affine, fluctuating dashpot, drag 215.7");
        p.shear.drag_law = DragLaw::Mass;
        p.shear.background_drag = 2.157;
        assert_eq!(
            p.model_label(),
            "affine, fluctuating dashpot, drag 2.157 (mass)"
        );
        p.shear.drag_frame = DragFrame::Local;
        assert_eq!(
            p.model_label(),
            "affine, fluctuating dashpot, drag 2.157 (mass), local frame"
        );
        assert!(p.validate().is_ok());
        // the frame of no drag is refused, naming the key
        p.shear.background_drag = 0.0;
        let e = p.validate().unwrap_err().to_string();
        assert!(
            e.contains("shear.drag_frame") && e.contains("background_drag"),
            "{e}"
        );
    }
}
