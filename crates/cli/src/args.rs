//! Command-line flags, and their conversion into a validated configuration
//! before any work starts.

use std::path::PathBuf;

use cg_model::Params;
use cg_model::drag::{DragFrame, DragLaw};
use cg_model::params::{AffineDashpot, Control, DriveKind, Valid};
use clap::{Args, Parser, Subcommand, ValueEnum};

use crate::error::CliError;

/// Steady simple shear of frictionless soft spheres: simulate, coarse-grain,
/// detect structure, plot.
#[derive(Debug, Parser)]
#[command(name = "cg", version, about, long_about = None, propagate_version = true)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run one shear simulation into a folder (or resume one).
    #[command(allow_negative_numbers = true)]
    Run(RunArgs),
    /// Show the contact law's parameters and check them on a simulated
    /// head-on collision.
    #[command(allow_negative_numbers = true)]
    Contact(ContactArgs),
    /// Time the simulator: prepare a packing, then time shear steps without
    /// output.
    Bench(BenchArgs),
    /// Coarse-grain a run into profiles along y (density, velocity, stress,
    /// temperature), written to Parquet.
    Profile(ProfileArgs),
    /// Detect layering, bond order and shear bands in a run.
    Layers(LayersArgs),
    /// Steady-state averages of a run with error bars, dimensionless numbers
    /// and structure verdicts.
    Analyse(AnalyseArgs),
    /// Fit a constitutive model to a sweep's flow curves (weighted least
    /// squares, parameters with standard errors, residuals), or say why it
    /// does not fit.
    Fit(FitArgs),
    /// Check every file of one or more run folders: whole, in order, in
    /// agreement with the checkpoint. Exit 0 when all are sound, 1 when any
    /// file is damaged or lost.
    Check(CheckArgs),
    /// Run a sweep over volume fractions and shear rates (locally or on
    /// Slurm), report where it stands, or summarise it.
    Sweep(SweepArgs),
    /// Write a run's snapshots for a particle viewer or another code:
    /// extended XYZ (OVITO, ASE), a LAMMPS text dump or HOOMD's GSD, in the
    /// sheared cell.
    Export(ExportArgs),
    /// Make a run folder from another code's output, for cg analyse,
    /// profile, layers, plot and export.
    #[command(subcommand)]
    Import(ImportCommand),
    /// Draw figures: flow curves of a sweep, a snapshot, profiles.
    #[command(subcommand)]
    Plot(PlotCommand),
    /// The demo: a small sweep that ends in the paper's figures.
    Demo(DemoArgs),
    /// The paper's study: its runs planned with their cost, run with the
    /// rules that set each one's size, time step and strain, and its
    /// Figures 2 to 5 drawn.
    #[command(subcommand)]
    Paper(PaperCommand),
    /// Studies of the method itself.
    #[command(subcommand)]
    Study(StudyCommand),
}

/// Parameter overrides shared by every command that builds a run
/// configuration: a TOML file first, then the flags on top.
#[derive(Debug, Args, Clone, Default)]
pub struct ParamFlags {
    /// TOML configuration (see data/paper.toml); flags override it.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Volume fraction phi.
    #[arg(long)]
    pub phi: Option<f64>,
    /// Shear rate, 1/time units (1/us).
    #[arg(long)]
    pub rate: Option<f64>,
    /// Number of particles.
    #[arg(long)]
    pub n: Option<usize>,
    /// Total shear strain.
    #[arg(long)]
    pub strain: Option<f64>,
    /// Seed of the radii and the random insertion.
    #[arg(long)]
    pub seed: Option<u64>,
    /// How the shear is driven.
    #[arg(long, value_enum)]
    pub drive: Option<DriveKind>,
    /// Under the affine drive, what the dashpot sees.
    #[arg(long, value_enum)]
    pub affine_dashpot: Option<AffineDashpot>,
    /// Background drag coefficient C on each particle's velocity relative
    /// to the imposed profile, or to the local mean flow with --drag-frame
    /// local (force -C c), mass/time units, under either drive. The
    /// paper's drivers: 0.1 gamma_n (about 216). Default 0.
    #[arg(long, value_name = "C")]
    pub background_drag: Option<f64>,
    /// How the drag depends on the particle: the same C for all (uniform,
    /// default) or C m/<m> (mass, one rate for all).
    #[arg(long, value_enum)]
    pub drag_law: Option<DragLaw>,
    /// Relative to what the drag acts: the imposed profile (imposed,
    /// default, as the paper's drivers) or the local mean flow of each
    /// slab of the height (local).
    #[arg(long, value_enum)]
    pub drag_frame: Option<DragFrame>,
    /// Impose the pressure p = tr(sigma)/3 instead of the volume: the box
    /// height follows a servo to this target, stress units, starting from
    /// --phi; the volume fraction becomes an output (shear.control =
    /// "pressure").
    #[arg(long, value_name = "P")]
    pub pressure: Option<f64>,
    /// Impose the shear stress tau = -sigma_xy, stress units: the shear
    /// rate follows a servo to this target, starting from --rate (which
    /// also sets the run's clock: it lasts --strain / --rate time units);
    /// the rate becomes an output (shear.shear_stress).
    #[arg(long, value_name = "TAU")]
    pub shear_stress: Option<f64>,
    /// Start from the last checkpoint of this run instead of preparing a
    /// packing (prepare.from): its particles, box and offset, under this
    /// run's shear; its [system] must be this run's.
    #[arg(long, value_name = "RUN")]
    pub from: Option<PathBuf>,
    /// The servos' time in strain units (default 5): larger settles slower
    /// and steadier.
    #[arg(long, value_name = "STRAIN")]
    pub servo_strain: Option<f64>,
    /// Strain between snapshots (and checkpoints).
    #[arg(long, value_name = "STRAIN")]
    pub snapshot_every: Option<f64>,
    /// Time steps per contact duration (dt = t_c / this).
    #[arg(long)]
    pub steps_per_contact: Option<f64>,
    /// Verlet skin, length units.
    #[arg(long)]
    pub skin: Option<f64>,
}

impl ParamFlags {
    /// Whether any parameter flag (besides --config) was given.
    pub fn params_given(&self) -> bool {
        let Self {
            config: _,
            phi,
            rate,
            n,
            strain,
            seed,
            drive,
            affine_dashpot,
            background_drag,
            drag_law,
            drag_frame,
            pressure,
            shear_stress,
            from,
            servo_strain,
            snapshot_every,
            steps_per_contact,
            skin,
        } = self;
        phi.is_some()
            || rate.is_some()
            || n.is_some()
            || strain.is_some()
            || seed.is_some()
            || drive.is_some()
            || affine_dashpot.is_some()
            || background_drag.is_some()
            || drag_law.is_some()
            || drag_frame.is_some()
            || pressure.is_some()
            || shear_stress.is_some()
            || from.is_some()
            || servo_strain.is_some()
            || snapshot_every.is_some()
            || steps_per_contact.is_some()
            || skin.is_some()
    }

    /// The configuration these flags describe, validated.
    pub fn params(&self) -> Result<Valid, CliError> {
        let mut p = match &self.config {
            Some(path) => {
                // a --config that cannot be read is a bad request
                let text = cg_format::atomic::read_text(path, cg_format::atomic::MAX_TEXT)
                    .map_err(|e| CliError::Usage(format!("--config {e}")))?
                    .map_err(|_| {
                        CliError::Usage(format!(
                            "{}: not a text file (TOML is UTF-8 text; see data/paper.toml)",
                            path.display()
                        ))
                    })?;
                Params::from_toml(&text)
                    .map_err(|e| CliError::Usage(format!("{}: {e}", path.display())))?
            }
            None => Params::default(),
        };
        if let Some(v) = self.phi {
            p.system.phi = v;
        }
        if let Some(v) = self.rate {
            p.shear.rate = v;
        }
        if let Some(v) = self.n {
            p.system.n = v;
        }
        if let Some(v) = self.strain {
            p.shear.strain = v;
        }
        if let Some(v) = self.seed {
            p.system.seed = v;
        }
        if let Some(v) = self.drive {
            p.shear.drive = v;
        }
        if let Some(v) = self.affine_dashpot {
            p.shear.affine_dashpot = v;
        }
        if let Some(v) = self.background_drag {
            p.shear.background_drag = v;
        }
        if let Some(v) = self.drag_law {
            p.shear.drag_law = v;
        }
        if let Some(v) = self.drag_frame {
            p.shear.drag_frame = v;
        }
        if let Some(v) = self.pressure {
            p.shear.control = Control::Pressure;
            p.shear.pressure = v;
        }
        if let Some(v) = self.shear_stress {
            p.shear.shear_stress = v;
        }
        if let Some(v) = self.servo_strain {
            p.shear.servo_strain = v;
        }
        if let Some(run) = &self.from {
            // absolute, so that run.toml names it from anywhere
            let full = std::fs::canonicalize(run).map_err(|e| {
                CliError::Usage(format!(
                    "--from {}: {e}; give the folder of the run to start from",
                    run.display()
                ))
            })?;
            p.prepare.from = Some(full.to_string_lossy().into_owned());
        }
        if let Some(v) = self.snapshot_every {
            p.output.snapshot_every = v;
            if p.output.series_every > v {
                p.output.series_every = v;
            }
        }
        if let Some(v) = self.steps_per_contact {
            p.numerics.steps_per_contact = v;
        }
        if let Some(v) = self.skin {
            p.numerics.skin = v;
        }
        Ok(p.validate()?)
    }
}

/// `cg run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Folder to write the run into (must not hold a run yet).
    #[arg(
        long,
        value_name = "DIR",
        required_unless_present = "resume",
        conflicts_with = "resume"
    )]
    pub out: Option<PathBuf>,
    /// Continue the run in this folder from its last checkpoint.
    #[arg(long, value_name = "DIR")]
    pub resume: Option<PathBuf>,
    /// Worker threads (0: every core). While the run steps they wait for
    /// work awake, not asleep, so each keeps its core busy: give a run only
    /// the cores it may have to itself.
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Print the time spent in each stage of the step.
    #[arg(long, short)]
    pub verbose: bool,
    /// Parameters.
    #[command(flatten)]
    pub params: ParamFlags,
}

/// `cg contact`.
#[derive(Debug, Args)]
pub struct ContactArgs {
    /// Radius of the first particle (default: the smallest radius).
    #[arg(long)]
    pub r1: Option<f64>,
    /// Radius of the second particle (default: the smallest radius).
    #[arg(long)]
    pub r2: Option<f64>,
    /// Approach speed, length/time.
    #[arg(long, default_value_t = 0.1)]
    pub speed: f64,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Parameters (the contact law and time step are what matter here).
    #[command(flatten)]
    pub params: ParamFlags,
}

/// `cg bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Timed steps.
    #[arg(long, default_value_t = 2000)]
    pub steps: u64,
    /// Untimed shear steps before timing (to leave the start-up transient).
    #[arg(long, default_value_t = 1000)]
    pub warmup: u64,
    /// Worker threads (0: every core). Several values time each in turn on
    /// the same packing, e.g. --threads 1,2.
    #[arg(long, value_delimiter = ',', default_value = "1")]
    pub threads: Vec<usize>,
    /// Repeat each timing this many times (the JSON holds every repeat).
    #[arg(long, default_value_t = 1, value_parser = count_value)]
    pub repeat: usize,
    /// Print JSON (one object per timing, in an array).
    #[arg(long)]
    pub json: bool,
    /// The system to time (default: the paper's, N 4096, phi 0.62, shear
    /// rate 0.1), and further parameters (skin, steps per contact, drive).
    #[command(flatten)]
    pub params: ParamFlags,
}

/// `cg profile`.
#[derive(Debug, Args)]
pub struct ProfileArgs {
    /// The run: its folder or DIR/run.parquet.
    pub run: PathBuf,
    /// Kernel: lucy, gauss or heaviside.
    #[arg(long, default_value = "lucy")]
    pub kernel: String,
    /// Kernel width w, length units (Gaussian: standard deviation; Lucy:
    /// half the cutoff; Heaviside: the half-width). Default: half a diameter.
    #[arg(long)]
    pub width: Option<f64>,
    /// Number of bins along y.
    #[arg(long, default_value_t = 200)]
    pub points: usize,
    /// First strain of the averaging window (default: all snapshots).
    #[arg(long, allow_negative_numbers = true, value_parser = strain_value)]
    pub from_strain: Option<f64>,
    /// Last strain of the averaging window.
    #[arg(long)]
    pub to_strain: Option<f64>,
    /// Also write one window per snapshot (for transients).
    #[arg(long)]
    pub per_snapshot: bool,
    /// Also write windows of S strain units each, in order: the fields in
    /// time (`cg plot kymograph` draws them).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub every: Option<f64>,
    /// Measure velocity fluctuations about the imposed profile instead of
    /// the local fit.
    #[arg(long)]
    pub imposed: bool,
    /// Output Parquet file.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Particle density for runs without metadata.
    #[arg(long, allow_negative_numbers = true, value_parser = positive_value)]
    pub density: Option<f64>,
}

/// `cg layers`.
#[derive(Debug, Args)]
pub struct LayersArgs {
    /// The run: its folder or DIR/run.parquet.
    pub run: PathBuf,
    /// Start of the steady-state window (default: where `cg analyse` puts
    /// it, the end of the transient of p and T_g by MSER).
    #[arg(long, allow_negative_numbers = true, value_parser = strain_value)]
    pub from_strain: Option<f64>,
    /// Instead of the run's verdict, the order parameters of the one
    /// snapshot nearest this strain (q4, q6, the Fourier amplitudes, g(r)).
    #[arg(long, allow_negative_numbers = true, value_parser = strain_value)]
    pub at_strain: Option<f64>,
    /// Print JSON (with the order parameters of every snapshot).
    #[arg(long)]
    pub json: bool,
}

/// `cg import`'s sources.
#[derive(Debug, Subcommand)]
pub enum ImportCommand {
    /// A LAMMPS text dump (`dump custom` with id, radius or diameter, x y
    /// z, vx vy vz, any order) of a packing sheared by `fix deform xy`.
    /// With --contacts, the contact forces are LAMMPS's own (a `dump
    /// local`); without, contacts and stresses are rebuilt from the
    /// positions, the velocities and the contact law given (--config and
    /// flags, as for cg run). n and phi come from the dump.
    #[command(allow_negative_numbers = true)]
    Lammps(ImportLammpsArgs),
    /// A MercuryDPM run NAME: NAME.data (particles, required), NAME.fstat
    /// (contact forces, used where present) and NAME.restart (time step,
    /// shear rate, species, used where present). The .data file holds no
    /// Lees-Edwards shift: it is taken as rate * ly * time (a shear from
    /// time 0), which the .restart's shift must agree with. Without an
    /// .fstat, contacts and stresses are rebuilt from the contact law.
    #[command(allow_negative_numbers = true)]
    Mercury(ImportMercuryArgs),
}

/// `cg import mercury`.
#[derive(Debug, Args)]
pub struct ImportMercuryArgs {
    /// The run's NAME (or NAME.data, NAME.fstat, NAME.restart).
    pub data: PathBuf,
    /// New folder for the run.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// The MercuryDPM run's time step, time units (default: the
    /// .restart's, else the configuration's, t_c /
    /// numerics.steps_per_contact); steps are time / dt.
    #[arg(long, value_parser = positive_value)]
    pub dt: Option<f64>,
    /// Which frame the file's velocities are in.
    #[arg(long, value_enum, default_value_t = FrameFlag::Centre)]
    pub frame: FrameFlag,
    /// The parameters: contact law, density, shear rate, ...
    #[command(flatten)]
    pub params: ParamFlags,
}

/// The velocity frame flag's values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FrameFlag {
    /// The lower boundary at rest: LAMMPS under `fix deform ... remap v`,
    /// started from rest or from `velocity ... ramp` (default).
    Lower,
    /// The box centre at rest, as cg writes them (the default for
    /// MercuryDPM files).
    Centre,
}

/// `cg import lammps`.
#[derive(Debug, Args)]
pub struct ImportLammpsArgs {
    /// The dump file.
    pub dump: PathBuf,
    /// New folder for the run.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// The LAMMPS run's time step, time units (default: the
    /// configuration's, t_c / numerics.steps_per_contact).
    #[arg(long, value_parser = positive_value)]
    pub dt: Option<f64>,
    /// Which frame the dump's velocities are in.
    #[arg(long, value_enum, default_value_t = FrameFlag::Lower)]
    pub frame: FrameFlag,
    /// LAMMPS's own contacts: a `dump local` of `compute property/local
    /// patom1 patom2` and `compute pair/local fx fy fz` at the dump's
    /// steps. Its forces, whatever law made them, become the contact table
    /// and the contact stress.
    #[arg(long, value_name = "LOCAL_DUMP")]
    pub contacts: Option<PathBuf>,
    /// Our names for the contact dump's ENTRIES columns, in order: id1,
    /// id2, fx, fy, fz, and - for a column to skip (LAMMPS names them
    /// after the computes, c_pl[1] ...). E.g. id1,id2,-,fx,fy,fz for
    /// `c_pl[1] c_pl[2] c_pf[1] c_pf[2] c_pf[3] c_pf[4]` of `pair/local
    /// dist fx fy fz`.
    #[arg(
        long,
        value_name = "NAMES",
        value_delimiter = ',',
        requires = "contacts"
    )]
    pub contact_columns: Option<Vec<String>>,
    /// The parameters: contact law, density, shear rate, ...
    #[command(flatten)]
    pub params: ParamFlags,
}

/// The formats of `cg export`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ExportFormat {
    /// Extended XYZ: the Lattice, radius, velocity and y-layer index.
    Xyz,
    /// LAMMPS text dump with a triclinic box (xy tilt = the offset).
    Lammps,
    /// HOOMD's GSD (single precision): box with tilt factor, diameter,
    /// velocity, y-layer index.
    Gsd,
}

/// `cg export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// The run: its folder or DIR/run.parquet.
    pub run: PathBuf,
    /// Format to write.
    #[arg(long, value_enum)]
    pub format: ExportFormat,
    /// Write every K-th snapshot (the first and then each K-th).
    #[arg(long, value_name = "K", default_value_t = 1, value_parser = count_value)]
    pub every: usize,
    /// Output file (all frames in one file).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
}

/// `cg fit`'s models.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FitModel {
    /// tau = B gdot^2 per volume fraction (Bagnold's inertial scaling).
    Bagnold,
    /// mu(I, p*) of Shi et al. over the points given, the paper's
    /// constants printed beside.
    Shi,
    /// eta = A (phi_J - phi)^-beta at each volume fraction's lowest rate.
    Jamming,
    /// eta = a C per volume fraction, over runs with a background drag C.
    DragPlateau,
    /// phi = phi_c (1 - I / I_phi) (1 + p* / p*_phi) over the
    /// pressure-controlled runs given.
    Dilatancy,
}

/// `cg fit`.
#[derive(Debug, Args)]
pub struct FitArgs {
    /// The sweep folders (or their summary.parquet files), rows together.
    #[arg(required = true)]
    pub summaries: Vec<PathBuf>,
    /// The model.
    #[arg(long, value_enum)]
    pub model: FitModel,
    /// Only these volume fractions (comma-separated).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub phi: Option<Vec<f64>>,
    /// Only runs at this shear rate or above, 1/time.
    #[arg(long, value_parser = positive_value)]
    pub min_rate: Option<f64>,
    /// Only runs at this shear rate or below, 1/time.
    #[arg(long, value_parser = positive_value)]
    pub max_rate: Option<f64>,
    /// Print JSON: every fit with its parameters, errors, chi-square and
    /// points (phi, shear rate, x, y, sigma, model).
    #[arg(long)]
    pub json: bool,
    /// Also draw the data against the fitted model, beside the normalised
    /// residuals, as PLOT.png and PLOT.svg.
    #[arg(long, value_name = "PLOT")]
    pub plot: Option<PathBuf>,
    /// Fail (exit 1) where the model does not describe a group's data
    /// within their errors; by default such a fit is printed with that
    /// verdict beside its parameters.
    #[arg(long)]
    pub strict: bool,
}

/// `cg analyse`.
#[derive(Debug, Args)]
pub struct AnalyseArgs {
    /// The run: its folder or DIR/run.parquet.
    pub run: PathBuf,
    /// Discard the strain before this instead of detecting the transient.
    #[arg(long, allow_negative_numbers = true, value_parser = strain_value)]
    pub from_strain: Option<f64>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Skip the structure analysis (faster; no layering or band verdicts).
    #[arg(long)]
    pub no_structure: bool,
}

/// `cg check`.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// Run folders (a sweep's runs: `cg check SWEEP/*/`).
    #[arg(required = true)]
    pub runs: Vec<PathBuf>,
    /// Check footers, schemas, steps and the checksums the checkpoint
    /// recorded, without decoding every column (what every reader checks
    /// before it reads a run; faster, and as thorough where the checkpoint
    /// has checksums).
    #[arg(long)]
    pub quick: bool,
    /// List every file, not only those that are not as they should be.
    #[arg(long, short)]
    pub verbose: bool,
    /// Print JSON (every file, whatever --verbose says).
    #[arg(long)]
    pub json: bool,
}

/// `cg sweep`.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// A sweep file (with --out) to start or continue, or a sweep folder.
    pub path: PathBuf,
    /// Folder of the sweep's runs (for a new sweep).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Runs at a time (default: one per core, or one per point left when
    /// fewer: on two cores two one-thread runs got through a sweep 1.17
    /// times faster than one two-thread run; docs/benchmarks.md).
    #[arg(long, value_parser = count_value)]
    pub jobs: Option<usize>,
    /// Threads per run (default: the cores divided among the jobs).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Report done / running / failed / not started for every run.
    #[arg(long)]
    pub status: bool,
    /// Run (or resume) point K only: what each job does.
    #[arg(long, value_name = "K")]
    pub task: Option<usize>,
    /// Analyse every run with data into summary.parquet and draw the figures.
    #[arg(long)]
    pub summarise: bool,
    /// Submit the unfinished points as a Slurm job array, and a dependent
    /// job that summarises the sweep.
    #[arg(long)]
    pub slurm: bool,
    /// Slurm partition (letters, digits and `_ - . ,` only).
    #[arg(long, value_parser = partition_value)]
    pub partition: Option<String>,
    /// Slurm wall-time limit per task, `[D-]HH:MM:SS` or minutes.
    #[arg(long, value_parser = time_value)]
    pub time: Option<String>,
    /// Slurm CPUs per task (also the threads each run uses).
    #[arg(long, value_parser = count_value)]
    pub cpus_per_task: Option<usize>,
    /// Requeue tasks that reach the wall-time limit (they resume from their
    /// checkpoint).
    #[arg(long)]
    pub requeue: bool,
    /// Write the Slurm scripts but do not submit them.
    #[arg(long)]
    pub dry_run: bool,
    /// The most points a new sweep may have (a manifest costs about a
    /// kilobyte a point).
    #[arg(long, value_name = "N", value_parser = count_value, default_value_t = cg_sweep::MAX_POINTS)]
    pub max_points: usize,
}

/// `cg plot` subcommands.
#[derive(Debug, Subcommand)]
pub enum PlotCommand {
    /// The paper's Figures 2, 4 and 5 from a sweep's summary.parquet; with
    /// several sweeps, their runs are drawn together (points of the same
    /// volume fraction join one curve).
    FlowCurves {
        /// The sweep folders (or their summary.parquet files).
        #[arg(required = true, num_args = 1..)]
        sweeps: Vec<PathBuf>,
        /// Folder for the figures (PNG and SVG).
        #[arg(long, value_name = "FIGDIR")]
        out: PathBuf,
    },
    /// Particle positions projected on x-y, coloured by height: the first
    /// snapshot and the one nearest --strain (default the last).
    Snapshot {
        /// The run: its folder or DIR/run.parquet.
        run: PathBuf,
        /// Strain of the second panel.
        #[arg(long, allow_negative_numbers = true, value_parser = strain_value)]
        strain: Option<f64>,
        /// Output path without extension (PNG and SVG are written).
        #[arg(long, value_name = "FILE")]
        out: PathBuf,
    },
    /// Where layering happens: one point per volume fraction and shear
    /// rate of the sweeps' runs (of one model, size width and box shape),
    /// open where the run layered, coloured by whether its onset came
    /// within the paper's 20 strain units.
    Layering {
        /// The sweep folders (or their summary.parquet files).
        #[arg(required = true, num_args = 1..)]
        sweeps: Vec<PathBuf>,
        /// Output path without extension (PNG and SVG are written).
        #[arg(long, value_name = "FILE")]
        out: PathBuf,
    },
    /// The layers of a layered run against height: their velocity off the
    /// imposed profile, temperature, mean diameter over the bulk's, and
    /// particle count, over the steady window (or from --from-strain).
    Layers {
        /// The run: its folder or DIR/run.parquet.
        run: PathBuf,
        /// Start of the window (strain); default the steady window's start,
        /// else the second half of the snapshots, as `cg layers`.
        #[arg(long, allow_negative_numbers = true, value_parser = strain_value)]
        from_strain: Option<f64>,
        /// Output path without extension (PNG and SVG are written).
        #[arg(long, value_name = "FILE")]
        out: PathBuf,
    },
    /// Layer order against strain for one or more runs.
    Order {
        /// The runs (folders).
        runs: Vec<PathBuf>,
        /// Output path without extension (PNG and SVG are written).
        #[arg(long, value_name = "FILE")]
        out: PathBuf,
    },
    /// The speed-accuracy chart from a `cg study timestep` table.
    Timestep {
        /// The study's timestep.json.
        table: PathBuf,
        /// Output path without extension (PNG and SVG are written).
        #[arg(long, value_name = "FILE")]
        out: PathBuf,
    },
    /// Profiles from a `cg profile` file.
    Profiles {
        /// The profile Parquet file.
        profile: PathBuf,
        /// Output path without extension (PNG and SVG are written).
        #[arg(long, value_name = "FILE")]
        out: PathBuf,
    },
    /// One field over (strain, y) from a `cg profile --every S` file: the
    /// fields in time, e.g. layers growing as density bands.
    Kymograph {
        /// The profile Parquet file (made with --every).
        profile: PathBuf,
        /// The column to draw: volume_fraction, vx, temperature, tau, p, ...
        #[arg(long, default_value = "volume_fraction")]
        field: String,
        /// Output path without extension (PNG and SVG are written).
        #[arg(long, value_name = "FILE")]
        out: PathBuf,
    },
}

/// `cg demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Folder for the demo's runs and figures.
    #[arg(long, value_name = "DIR", default_value = "demo")]
    pub out: PathBuf,
    /// Runs at a time (default: the number of cores).
    #[arg(long, value_parser = count_value)]
    pub jobs: Option<usize>,
}

/// Which simulation model `cg paper` plans and runs.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum PaperModel {
    /// The paper's model (data/mercury_model.toml): affine drive, dashpot
    /// on the fluctuating velocity, background drag.
    Paper,
    /// Table 1 alone (data/paper.toml, the defaults).
    Ours,
}

impl From<PaperModel> for cg_sweep::paper::Model {
    fn from(m: PaperModel) -> Self {
        match m {
            PaperModel::Paper => Self::Paper,
            PaperModel::Ours => Self::Ours,
        }
    }
}

/// `cg paper` subcommands.
#[derive(Debug, Subcommand)]
pub enum PaperCommand {
    /// Every group of the paper's runs (Table 2 and the layering points at
    /// phi 0.55) with the rule that sets its size, seeds, time step and
    /// strain, and its cost: particle-steps, and core-hours at the speed
    /// measured by a short calibration on this machine.
    #[command(allow_negative_numbers = true)]
    Plan(PaperPlanArgs),
    /// Run or resume the plan (all of it, or --group) into a folder, one
    /// sweep a group; then extend the runs that the steady-state rule
    /// finds too short, and summarise.
    #[command(allow_negative_numbers = true)]
    Run(PaperRunArgs),
    /// The paper's Figures 2, 4 and 5 (and 3, from a run folder) in its
    /// layout, both models, from a `cg paper run` folder or from data/
    /// (the summaries data/paper_figures.txt lists).
    Figures(PaperFiguresArgs),
}

/// `cg paper plan`.
#[derive(Debug, Args)]
pub struct PaperPlanArgs {
    /// The model to cost.
    #[arg(long, value_enum, default_value = "paper")]
    pub model: PaperModel,
    /// Nanoseconds per particle-step to cost with, instead of calibrating
    /// (a cluster's figure, say).
    #[arg(long, value_name = "NS")]
    pub ns: Option<f64>,
    /// Cores for the wall-time estimate (default: this machine's).
    #[arg(long, value_parser = count_value)]
    pub cores: Option<usize>,
    /// Print JSON: every point with its group, rule, settings and cost.
    #[arg(long)]
    pub json: bool,
}

/// `cg paper run`.
#[derive(Debug, Args)]
pub struct PaperRunArgs {
    /// Folder of the plan's sweeps (one per group, in MODEL/GROUP).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// The model to run: paper or ours.
    #[arg(long, value_enum, default_value = "paper")]
    pub model: PaperModel,
    /// Only these groups (names as `cg paper plan` prints them).
    #[arg(long, value_delimiter = ',')]
    pub group: Vec<String>,
    /// Runs at a time (default: one per core; not with --write-only).
    #[arg(long, value_parser = count_value)]
    pub jobs: Option<usize>,
    /// Threads per run (default: the cores divided among the jobs; not
    /// with --write-only).
    #[arg(long, value_parser = count_value)]
    pub threads: Option<usize>,
    /// Write each group's sweep file and print the commands that run them
    /// (on Slurm, say), without running anything.
    #[arg(long)]
    pub write_only: bool,
    /// Every run at this many particles instead of its rule's: a trial of
    /// the whole pipeline in minutes, not a reproduction (its folder is
    /// DIR/MODEL-nN, apart from the real plan's).
    #[arg(long, value_parser = count_value)]
    pub n: Option<usize>,
}

/// `cg paper figures`.
#[derive(Debug, Args)]
pub struct PaperFiguresArgs {
    /// A `cg paper run` folder, or a folder with a paper_figures.txt
    /// listing its summaries (data/).
    pub source: PathBuf,
    /// Folder for the figures (PNG at 300 dpi in single- and double-column
    /// widths, and SVG).
    #[arg(long, value_name = "FIGDIR", default_value = "paper-figures")]
    pub out: PathBuf,
    /// The layering run for Figure 3 (phi 0.55, rate 1e-3): its first and
    /// last snapshots. Default: the one in a `cg paper run` folder.
    #[arg(long, value_name = "RUN")]
    pub snapshot_run: Option<PathBuf>,
}

/// `cg study` subcommands.
#[derive(Debug, Subcommand)]
pub enum StudyCommand {
    /// Speed against accuracy: the same steady state at several time steps
    /// and skins, and the largest time step that stays stable.
    Timestep(TimestepArgs),
    /// The coarse-graining width plateau: mean and spread over y of p(y)
    /// and tau(y) against the kernel width, for one run.
    Width(WidthArgs),
}

/// `cg study width`.
#[derive(Debug, Args)]
pub struct WidthArgs {
    /// The run: its folder or DIR/run.parquet.
    pub run: PathBuf,
    /// Kernel widths to compare, length units.
    #[arg(long, value_delimiter = ',', default_value = "0.1,0.25,0.5,1,2,4")]
    pub widths: Vec<f64>,
    /// Kernel: lucy, gauss or heaviside.
    #[arg(long, default_value = "lucy")]
    pub kernel: String,
    /// Bins along y.
    #[arg(long, default_value_t = 200)]
    pub points: usize,
    /// First strain of the window (default: the second half of the run).
    #[arg(long, allow_negative_numbers = true, value_parser = strain_value)]
    pub from_strain: Option<f64>,
    /// Folder for the table and the chart.
    #[arg(long, value_name = "DIR", default_value = "study-width")]
    pub out: PathBuf,
}

/// `cg study timestep`.
#[derive(Debug, Args)]
pub struct TimestepArgs {
    /// Number of particles.
    #[arg(long, default_value_t = 4096)]
    pub n: usize,
    /// Volume fraction.
    #[arg(long, default_value_t = 0.62)]
    pub phi: f64,
    /// Shear rate.
    #[arg(long, default_value_t = 0.1)]
    pub rate: f64,
    /// Strain of each run (the first --discard of it is not measured).
    #[arg(long, default_value_t = 8.0)]
    pub strain: f64,
    /// Strain discarded as transient.
    #[arg(long, default_value_t = 2.0)]
    pub discard: f64,
    /// Time steps per contact duration to compare (the largest is the
    /// reference).
    #[arg(long, value_delimiter = ',', default_value = "10,20,50,100")]
    pub steps_per_contact: Vec<f64>,
    /// Verlet skins to compare.
    #[arg(long, value_delimiter = ',', default_value = "0.25,0.5")]
    pub skins: Vec<f64>,
    /// Time steps per contact duration at which a mixed-precision run
    /// (`numerics.precision = "mixed"`) is added, at the first skin
    /// (`--mixed` with no value: none).
    #[arg(long, value_delimiter = ',', num_args = 0.., default_value = "20,50")]
    pub mixed: Vec<f64>,
    /// Contact durations (of the smallest pair) over which each setting's
    /// trajectory is compared with the reference's, from one shared steady
    /// state. Settings whose steps per contact times this are not whole
    /// numbers are left out of that comparison.
    #[arg(long, value_name = "T/t_c", default_value_t = 5.0, value_parser = positive_value)]
    pub trajectory_time: f64,
    /// Steps per contact tried, in order, for the stability limit.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "8,5,4,3.2,2.8,2.4,2.0,1.8,1.6"
    )]
    pub stability: Vec<f64>,
    /// Threads per run.
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Folder for the table and the chart.
    #[arg(long, value_name = "DIR", default_value = "study-timestep")]
    pub out: PathBuf,
}

/// A strain flag's value: a finite number, at least 0.
fn strain_value(s: &str) -> Result<f64, String> {
    let v: f64 = s.trim().parse().map_err(|e| format!("{e}"))?;
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(format!("{v} is not a strain: give a finite number >= 0"))
    }
}

/// A physical value that must be a finite number above 0.
fn positive_value(s: &str) -> Result<f64, String> {
    let v: f64 = s.trim().parse().map_err(|e| format!("{e}"))?;
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(format!("{v}: give a finite number > 0"))
    }
}

/// A count of things to do: at least 1.
/// A Slurm partition name: what Slurm itself allows, so that nothing in it
/// can change the script it goes into.
fn partition_value(s: &str) -> Result<String, String> {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.' | ','))
    {
        Ok(s.to_string())
    } else {
        Err("a partition name is letters, digits and _ - . , only".into())
    }
}

/// A Slurm time limit in one of sbatch's forms: `M`, `M:S`, `H:M:S`,
/// `D-H`, `D-H:M`, `D-H:M:S`, with minutes and seconds below 60 and hours
/// below 24 after a day count.
fn time_value(s: &str) -> Result<String, String> {
    let bad = || {
        format!(
            "{}: give the limit as minutes, M:S, H:M:S, D-H, D-H:M or D-H:M:S",
            cg_model::excerpt::quote(s)
        )
    };
    let number = |t: &str| -> Result<u64, String> {
        if !t.is_empty() && t.len() <= 6 && t.chars().all(|c| c.is_ascii_digit()) {
            t.parse().map_err(|_| bad())
        } else {
            Err(bad())
        }
    };
    let (days, rest) = match s.split_once('-') {
        Some((d, r)) => (Some(number(d)?), r),
        None => (None, s),
    };
    let parts = rest
        .split(':')
        .map(number)
        .collect::<Result<Vec<u64>, String>>()?;
    // the bound of each field, by form
    let limits: &[u64] = match (days.is_some(), parts.len()) {
        (false, 1) => &[u64::MAX],
        (false, 2) => &[u64::MAX, 60],
        (false, 3) => &[u64::MAX, 60, 60],
        (true, 1) => &[24],
        (true, 2) => &[24, 60],
        (true, 3) => &[24, 60, 60],
        _ => return Err(bad()),
    };
    if parts.iter().zip(limits).all(|(v, l)| v < l) {
        Ok(s.to_string())
    } else {
        Err(bad())
    }
}

fn count_value(s: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(0) => Err("0: give at least 1".into()),
        Ok(v) => Ok(v),
        Err(e) => Err(format!("{e}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slurm_time_limits_take_sbatchs_forms_only() {
        for ok in [
            "90",
            "0",
            "30:00",
            "2:00:00",
            "1-0",
            "1-12",
            "1-12:30",
            "2-23:59:59",
        ] {
            assert!(time_value(ok).is_ok(), "{ok}");
        }
        for bad in [
            "",
            "1-",
            "1-2-3",
            "1-99:99:99",
            "1:60",
            "1:00:60",
            "1-24",
            "1:2:3:4",
            "-5",
            "a",
            "1 :00",
            "1234567",
        ] {
            assert!(time_value(bad).is_err(), "{bad}");
        }
    }

    /// clap's own consistency checks (unique names, valid defaults), which
    /// a release build skips and a debug build turns into a panic at run
    /// time.
    #[test]
    fn the_command_line_is_consistent() {
        use clap::CommandFactory;
        Cli::command().debug_assert();
    }
}
