//! The command line of `railvib` (clap): one subcommand per command of
//! [`railvib::commands`], and the options every configured command shares.

use clap::{Args, Parser, Subcommand};
use railvib::commands::Source;
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "railvib",
    version,
    about = "Nonlinear steady-state vibration of railway vehicles by condensed harmonic balance and arc-length continuation",
    after_help = "Without CONFIG, every command uses the embedded CRH3-like default vehicle.\n\
                  Exit codes: 0 success; 1 bad input (a bad command line too) or I/O failure \
                  (nothing written); \
                  2 a continuation stopped early (the points computed so far are written)."
)]
pub(crate) struct Cli {
    #[command(subcommand)]
    pub(crate) command: Command,
}

#[derive(Args, Clone)]
pub(crate) struct Common {
    /// Configuration file (TOML): a general `[system]` or a vehicle; the default vehicle when
    /// omitted.
    pub(crate) config: Option<PathBuf>,
    /// Output directory (created if needed).
    #[arg(long, default_value = "out")]
    pub(crate) out: PathBuf,
    /// Override a configuration key: --set section.key=value (repeatable); a vehicle key may
    /// omit the leading `vehicle.` (--set primary.beta=7).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub(crate) set: Vec<String>,
    /// No progress bar.
    #[arg(long)]
    pub(crate) quiet: bool,
}

#[derive(Subcommand)]
pub(crate) enum Command {
    /// Trace the frequency-response curve (every branch) and write frc.csv,
    /// frc_harmonics.csv, frc.json, frc.svg and frc.png.
    Frc {
        #[command(flatten)]
        common: Common,
        /// Trace only the branch that starts at omega_start.
        #[arg(long)]
        single: bool,
        /// Skip the Floquet stability of the points (no `stable` column, no dashed stretches).
        #[arg(long)]
        no_stability: bool,
        /// How the Floquet multipliers are computed: `exact` (the monodromy at every point) or
        /// `hill` (the Hill exponents of the condensed harmonic balance, audited by the
        /// monodromy every 32 points and at every event).
        #[arg(long, value_enum, default_value_t = MultipliersArg::Exact)]
        multipliers: MultipliersArg,
    },
    /// Print and write the natural frequencies (modes.csv, modes.json); for a vehicle each mode
    /// is labelled by where its kinetic energy sits, B1–B5 are set beside the paper's Table 1, and
    /// the car body's own free–free modes are written as FE modal data (carbody_modes.csv,
    /// carbody_shapes.csv, the layout that [vehicle.body.modal_data] reads).
    Modes {
        #[command(flatten)]
        common: Common,
    },
    /// Write an FE example: a 3-D beam-frame car body at about --dofs DOFs as mass.mtx and
    /// stiffness.mtx (Matrix Market), and fe.toml, a configuration with cubic springs at the
    /// four supports that uses them (docs/fe-scale.md).
    Fe {
        /// Approximate number of DOFs (16 nodes per ring, 6 DOFs per node).
        #[arg(long, default_value_t = 1056)]
        dofs: usize,
        /// Retained modes in fe.toml.
        #[arg(long, default_value_t = 50)]
        modes: usize,
        /// Leave the support springs out of K (a free-free body, six rigid-body modes).
        #[arg(long)]
        free: bool,
        /// Output directory.
        #[arg(long, default_value = "out/fe")]
        out: PathBuf,
    },
    /// Trace one curve per point of a parameter grid, in parallel, and overlay them
    /// (sweep.csv, sweep.json, sweep.svg, sweep.png, manifest.json; one result per point in
    /// points/). With --shard, run one shard only and leave the merge to `railvib merge`.
    Sweep {
        #[command(flatten)]
        common: Common,
        /// KEY=v1,v2,… or KEY=a:b:n (n values from a to b), repeatable; a vehicle key may omit
        /// the leading `vehicle.` (primary.beta=0:12:25).
        #[arg(
            long,
            value_name = "KEY=V1,V2,...|KEY=A:B:N",
            required_unless_present = "points"
        )]
        param: Vec<String>,
        /// Pair the i-th values of every --param instead of taking every combination.
        #[arg(long)]
        zip: bool,
        /// The points from a CSV file: a header of keys, then one point per row.
        #[arg(long, value_name = "FILE.csv", conflicts_with_all = ["param", "zip"])]
        points: Option<PathBuf>,
        /// Run only shard I of N (0 ≤ I < N): the contiguous slice of points ⌊I·P/N⌋..⌊(I+1)·P/N⌋.
        #[arg(long, value_name = "I/N")]
        shard: Option<String>,
        /// Skip the points whose result exists with the same config hash.
        #[arg(long)]
        resume: bool,
        /// When --out holds another study, move it aside (renamed DIR.superseded-HASH, never
        /// deleted) instead of refusing it.
        #[arg(long)]
        force: bool,
        /// Parallel jobs (default: every core).
        #[arg(long)]
        jobs: Option<usize>,
        /// Compute the Floquet stability of every point (dashed unstable stretches).
        #[arg(long)]
        stability: bool,
    },
    /// Check that every point of a sharded sweep is present in DIR... and write the combined
    /// files exactly as an unsharded sweep would.
    Merge {
        /// Output directories of the shards (one shared directory is enough).
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Where the combined files go.
        #[arg(long, default_value = "out")]
        out: PathBuf,
    },
    /// Continue the response at a fixed frequency (--at) in any numeric configuration key
    /// (--param KEY=START:END), through its folds, with stability; write continue.csv,
    /// continue.json, continue.svg and continue.png.
    Continue {
        #[command(flatten)]
        common: Common,
        /// The key and its range, e.g. primary.beta=0:12.
        #[arg(long, value_name = "KEY=START:END")]
        param: railvib::jobs::parameter::ParamRange,
        /// Frequency: ω/ω_c3 for a vehicle (rad/s with --rad-s), rad/s otherwise.
        #[arg(long, value_name = "OMEGA")]
        at: f64,
        /// Read --at in rad/s for a vehicle too.
        #[arg(long)]
        rad_s: bool,
        /// Skip the Floquet stability of the points.
        #[arg(long)]
        no_stability: bool,
        /// Rebuild the model at every value (the generic lens) even where an analytic one
        /// applies.
        #[arg(long)]
        rebuild: bool,
    },
    /// Trace the folds of the frequency response over any numeric configuration key
    /// (--param KEY=START:END) in the (key, Ω) plane, with the cusps where a pair of folds is
    /// born; write folds.csv, folds.json, folds.svg and folds.png.
    Folds {
        #[command(flatten)]
        common: Common,
        /// The key and its range, e.g. primary.beta=2:12.
        #[arg(long, value_name = "KEY=START:END")]
        param: railvib::jobs::parameter::ParamRange,
        /// Values of the key where the frequency response is searched for folds: the two
        /// ends and evenly spaced values between.
        #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u16).range(2..=64))]
        seeds: u16,
        /// Multiplies the fold curves' continuation steps (0.5 halves them).
        #[arg(long, default_value_t = 1.0)]
        step_factor: f64,
        /// Rebuild the model at every value even where an exact family applies.
        #[arg(long)]
        rebuild: bool,
    },
    /// Check harmonic-balance solutions against direct time integration of the full model:
    /// at one frequency (--at) every solution there, or a stepped-frequency sweep (--sweep).
    Verify {
        #[command(flatten)]
        common: Common,
        /// Frequency to check: ω/ω_c3 for a vehicle (rad/s with --rad-s), rad/s otherwise.
        #[arg(long, value_name = "OMEGA")]
        at: Option<f64>,
        /// Read --at in rad/s for a vehicle too.
        #[arg(long)]
        rad_s: bool,
        /// Start the integration from rest instead of the harmonic-balance orbit.
        #[arg(long)]
        from_rest: bool,
        /// A stepped-frequency time simulation over the configured range, `up` or `down`,
        /// carrying the state from step to step, overlaid on the harmonic-balance curve.
        #[arg(long, value_name = "up|down")]
        sweep: Option<String>,
        /// Frequencies of the sweep.
        #[arg(long, default_value_t = 41)]
        points: usize,
        /// Time steps per period.
        #[arg(long)]
        steps: Option<usize>,
        /// With --at: find the exact periodic orbit of the full model by shooting (Newton on
        /// the period map) from each solution, and compare it with the harmonic balance.
        #[arg(long)]
        shooting: bool,
        /// Most periods per frequency.
        #[arg(long)]
        periods: Option<usize>,
    },
    /// Trace the response over running speed (km/h) with every branch and stability, and mark
    /// where a harmonic of the base frequency meets B1–B5 or a surge mode (speed.csv,
    /// speed_harmonics.csv, speed.json, speed.svg, speed.png); vehicles only.
    Speed {
        #[command(flatten)]
        common: Common,
        /// Lowest speed (km/h).
        #[arg(long, default_value_t = 100.0)]
        from: f64,
        /// Highest speed (km/h).
        #[arg(long, default_value_t = 450.0)]
        to: f64,
        /// Trace only the branch that starts at --from.
        #[arg(long)]
        single: bool,
        /// Skip the Floquet stability of the points.
        #[arg(long)]
        no_stability: bool,
        /// How the Floquet multipliers are computed: `exact` (the monodromy at every point) or
        /// `hill` (the Hill exponents of the condensed harmonic balance, audited by the
        /// monodromy every 32 points and at every event).
        #[arg(long, value_enum, default_value_t = MultipliersArg::Exact)]
        multipliers: MultipliersArg,
    },
    /// Map an output's amplitude over speed × wavelength (or × wheel order), in parallel, with
    /// the bistable cells marked (map.csv, map.json, map.svg, map.png); vehicles only.
    Map {
        #[command(flatten)]
        common: Common,
        /// Speeds FROM:TO:N (km/h).
        #[arg(long, default_value = "100:450:100")]
        speed: String,
        /// Wavelengths FROM:TO:M (m), for kind = "track" or "force".
        #[arg(long)]
        wavelength: Option<String>,
        /// Wheel orders FROM:TO, for kind = "wheel".
        #[arg(long)]
        order: Option<String>,
        /// The output mapped (default spring1_mid, or spring1 for the static spring), or an
        /// engineering quantity: coil_stress, spring1_force_max, carbody_acc_max, carbody_wz, …
        #[arg(long)]
        output: Option<String>,
        /// `max` (max |x(t)|, default) or `a1` (|first harmonic|).
        #[arg(long, default_value = "max")]
        measure: String,
        /// Parallel jobs (default: every core).
        #[arg(long)]
        jobs: Option<usize>,
        /// 1 (default) evaluates the Floquet label of every solution of a multi-valued cell. N > 1
        /// is a survey: along each branch between its folds, labels at both ends, where
        /// neighbours differ and at least every N solutions; the ones between take the label of
        /// their evaluated neighbours (docs/railway.md says what it can miss).
        #[arg(long, default_value_t = railvib::jobs::map::LABEL_STRIDE as u64, value_parser = clap::value_parser!(u64).range(1..=10000))]
        label_stride: u64,
    },
    /// Write the track's receptance at the wheel contacts over frequency (track_receptance.csv,
    /// track_receptance.png: the point receptance and the cross receptances between the
    /// wheelsets, per wheelset) and print the static track stiffness and the P2 frequency of
    /// the configured wheelset; vehicles only ([vehicle.track], docs/track.md).
    Track {
        #[command(flatten)]
        common: Common,
        /// Lowest frequency (Hz).
        #[arg(long, default_value_t = 1.0)]
        from: f64,
        /// Highest frequency (Hz).
        #[arg(long, default_value_t = 1000.0)]
        to: f64,
        /// Frequencies, log-spaced.
        #[arg(long, default_value_t = 200)]
        points: usize,
    },
    /// Benchmark whole jobs against their alternatives and regenerate docs/performance.md
    /// (and docs/figures/scaling.{svg,png}).
    Bench {
        /// Fewer repetitions, frequencies and model sizes (about a minute).
        #[arg(long)]
        quick: bool,
        /// Run one section only and write it to `<out>/performance-<SECTION>.md` (no figure):
        /// `stability` (the curves without and with stability), `speed` (running speed:
        /// `speed` curves and a `map`), `track` (the same `speed` curve on the rigid rail and
        /// on the flexible track), `hill` (curves without stability, with the exact monodromy
        /// and with the Hill exponents, and their labels compared) or `fe` (the FE-scale car body at 10³, 10⁴, 10⁵ DOFs,
        /// written to `<out>/fe-bench.md`); performance.md is left alone.
        #[arg(long, value_name = "SECTION")]
        only: Option<String>,
        /// Directory of the report.
        #[arg(long, default_value = "docs")]
        out: PathBuf,
    },
    /// Regenerate the paper's Figs 3–10 on the `paper` preset (figNN.csv, figNN.svg,
    /// figNN.png) and summary.json with the numbers the paper states.
    Paper {
        /// Output directory (created if needed).
        #[arg(long, default_value = "out/paper")]
        out: PathBuf,
        /// Override a key of every curve: --set section.key=value (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
        /// Compute the Floquet stability of every point (dashed unstable stretches).
        #[arg(long)]
        stability: bool,
        /// How the Floquet multipliers are computed with --stability: `exact` (the monodromy
        /// at every point) or `hill` (the Hill exponents, audited by the monodromy).
        #[arg(long, value_enum, default_value_t = MultipliersArg::Exact)]
        multipliers: MultipliersArg,
    },
}

impl Common {
    /// The configuration and its overrides, as the commands take them.
    pub(crate) fn source(&self) -> Source {
        Source {
            config: self.config.clone(),
            set: self.set.clone(),
        }
    }
}

/// `--multipliers`: how the Floquet multipliers of a curve are computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum MultipliersArg {
    /// The exact monodromy at every point.
    Exact,
    /// The Hill exponents, audited by the exact monodromy.
    Hill,
}

impl From<MultipliersArg> for railvib::analysis::stability::Multipliers {
    fn from(m: MultipliersArg) -> Self {
        match m {
            MultipliersArg::Exact => Self::Exact,
            MultipliersArg::Hill => Self::Hill,
        }
    }
}
