//! The commands of the `railvib` binary, one file per command: each `run` loads its
//! configuration, calls the jobs of the library, and returns an [`Outcome`] with the typed
//! result, the files to write and the lines to print. The binary only parses the command
//! line into the arguments here, shows the progress that a [`Monitor`] receives, writes the
//! files, prints, and turns the [`Status`] or the [`CommandError`] into an exit code.
//!
//! Nothing here writes to a terminal, and only the sweep's study ([`sweep::study`]) writes files
//! itself (each point's result as it finishes, so that a killed or sharded study resumes): a
//! caller that is not the binary (a test, a notebook) gets the same outcome and decides what
//! to do with it.

pub mod continue_at;
pub mod fe;
pub mod folds;
pub mod frc;
pub mod map;
pub mod modes;
pub mod paper;
pub mod speed;
pub mod sweep;
pub mod track;
pub mod verify;

use crate::config::{ConfigError, Loaded};
use crate::continuation::{ContinuationObserver, Silent};
use crate::output::FileSet;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// How a command that returned an outcome ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// Everything asked for was computed (exit code 0).
    Complete,
    /// The run stopped early: every point computed so far is in the files, and the reason is
    /// among the summary lines (exit code 2).
    Partial,
}

/// What a command produced: its typed result, the files to write (all or nothing, see
/// [`FileSet::commit`]), the text for standard output (tables, printed before the files are
/// written), the summary for the user (printed after), and how it ended.
#[derive(Debug)]
pub struct Outcome<R> {
    /// The command's result, for a caller that wants the numbers.
    pub result: R,
    /// The files, relative to the output directory; empty when the command wrote its own (the
    /// points of a sweep are written as they finish).
    pub files: FileSet,
    /// Text for standard output: the tables of `modes` and `verify`.
    pub stdout: String,
    /// Lines for the user after the files are written: counts, timings, why a run stopped.
    pub summary: Vec<String>,
    /// Complete, or stopped early.
    pub status: Status,
}

impl<R> Outcome<R> {
    /// An outcome with `result` and `files`, nothing to print yet, complete.
    pub fn new(result: R, files: FileSet) -> Self {
        Self {
            result,
            files,
            stdout: String::new(),
            summary: Vec::new(),
            status: Status::Complete,
        }
    }
}

/// Receives a command's progress: the points of its continuations, counted stages (curves of
/// a sweep, rows of a map, frequencies of a stepped sweep) and notes meant for the user
/// while the command runs (the vehicle's derived quantities, warnings). Every method does
/// nothing by default, so [`Silent`] is a monitor too.
pub trait Monitor: ContinuationObserver + Sync {
    /// A line for the user, now (before the command ends).
    fn note(&self, _line: &str) {}
    /// A line of progress detail, for a user who watches the progress (the CLI drops it with
    /// `--quiet`).
    fn detail(&self, _line: &str) {}
    /// A counted stage starts: `total` items, named `unit` in the plural ("points", "curves").
    fn stage(&self, _total: usize, _unit: &str) {}
    /// `done` items of the current stage are finished.
    fn done(&self, _done: usize) {}
    /// The current stage (or the continuation) is over.
    fn finish(&self) {}
}

impl Monitor for Silent {}

/// An error that stops a command before it produced an outcome: bad input, or a library
/// error that left nothing to write. Each message names the option, key or file and the
/// values involved.
#[derive(Debug, Error)]
pub enum CommandError {
    /// The configuration does not load.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A frequency-response curve failed before any point.
    #[error(transparent)]
    Frc(#[from] crate::jobs::frc::FrcError),
    /// Parameter continuation failed before any point.
    #[error(transparent)]
    Continue(#[from] crate::jobs::parameter::ContinueError),
    /// Fold continuation failed before any point.
    #[error(transparent)]
    Folds(#[from] crate::jobs::folds::FoldsError),
    /// The running-speed curve failed.
    #[error(transparent)]
    Speed(#[from] crate::jobs::speed::SpeedError),
    /// The map failed, or its ranges do not parse.
    #[error(transparent)]
    Map(#[from] crate::jobs::map::MapError),
    /// The sweep's grid does not parse.
    #[error(transparent)]
    Grid(#[from] crate::jobs::sweep::GridError),
    /// The sweep failed.
    #[error(transparent)]
    Sweep(#[from] sweep::study::SweepError),
    /// The paper's figures failed.
    #[error(transparent)]
    Paper(#[from] crate::jobs::paper::PaperError),
    /// Shooting failed.
    #[error(transparent)]
    Shooting(#[from] crate::reference::shooting::ShootingError),
    /// A harmonic-balance evaluation failed.
    #[error(transparent)]
    Hb(#[from] crate::harmonic::hb::HbError),
    /// The frequency range of `railvib track` cannot be used.
    #[error(transparent)]
    TrackRange(#[from] track::TrackRangeError),
    /// A plot could not be drawn.
    #[error(transparent)]
    Plot(#[from] crate::output::plot::PlotError),
    /// A table or a JSON document could not be serialised.
    #[error(transparent)]
    Table(#[from] crate::output::TableError),
    /// A CSV table could not be written.
    #[error(transparent)]
    Csv(#[from] csv::Error),
    /// A JSON document could not be written.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// A file could not be written (`fe`) or a table could not be finished.
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// An option is outside the range the machine or the method allows (the option, the
    /// value and the bound).
    #[error(transparent)]
    Limit(#[from] crate::limits::LimitError),
    /// The shooting files could not be written.
    #[error("{0}")]
    ShootingFiles(String),
    /// `--at` does not give a finite frequency above zero.
    #[error("--at must give a finite frequency > 0, got {}", crate::limits::Sig(*at))]
    AtNotPositive {
        /// The value given.
        at: f64,
    },
    /// `--at` beyond what the vehicle model represents.
    #[error(
        "--at must lie in [{}, {}] (ω/ω_c3: {}), got {}",
        crate::limits::Sig(1.0 / crate::limits::MAX_FREQUENCY_RATIO),
        crate::limits::Sig(crate::limits::MAX_FREQUENCY_RATIO),
        crate::limits::FREQUENCY_REASON,
        crate::limits::Sig(*at)
    )]
    AtImplausible {
        /// The value given (ω/ω_c3).
        at: f64,
    },
    /// `--at` of a general structure further than [`crate::limits::MAX_FREQUENCY_RATIO`] from
    /// its diagonal frequencies √(K_ii/M_ii).
    #[error(
        "--at {} rad/s lies more than a factor {} from the structure's diagonal frequencies \
         √(K_ii/M_ii) in [{}, {}] rad/s ({})",
        crate::limits::Sig(*omega),
        crate::limits::Sig(crate::limits::MAX_FREQUENCY_RATIO),
        crate::limits::Sig(*lo),
        crate::limits::Sig(*hi),
        crate::limits::FREQUENCY_REASON
    )]
    AtFarFromModes {
        /// The frequency (rad/s).
        omega: f64,
        /// The lowest diagonal frequency (rad/s).
        lo: f64,
        /// The highest (rad/s).
        hi: f64,
    },
    /// An end of the configured frequency range further than
    /// [`crate::limits::MAX_FREQUENCY_RATIO`] from the model's frequencies (ω_c3 for a
    /// vehicle, the diagonal frequencies √(K_ii/M_ii) of a general structure).
    #[error(
        "key `continuation.{key}`: Ω = {omega} rad/s must lie in [{lo}, {hi}] rad/s, a factor \
         {ratio} either side of the model's {what} ({FREQUENCY_REASON})",
        omega = crate::limits::Sig(*omega),
        lo = crate::limits::Sig(*lo),
        hi = crate::limits::Sig(*hi),
        ratio = crate::limits::Sig(crate::limits::MAX_FREQUENCY_RATIO),
        FREQUENCY_REASON = crate::limits::FREQUENCY_REASON
    )]
    FrequencyFarFromModes {
        /// The key (`omega_start` or `omega_end`; `omega_norm_*` of a vehicle sets them).
        key: &'static str,
        /// The frequency it gives (rad/s).
        omega: f64,
        /// The lowest allowed frequency (rad/s).
        lo: f64,
        /// The highest (rad/s).
        hi: f64,
        /// The model's frequencies the bounds come from, in words.
        what: String,
    },
    /// `--at` lies outside the configured continuation range.
    #[error("--at {at} (Ω = {omega} rad/s) lies outside the continuation range [{lo}, {hi}] rad/s", at = crate::limits::Sig(*at), omega = crate::limits::Sig(*omega), lo = crate::limits::Sig(*lo), hi = crate::limits::Sig(*hi))]
    AtOutsideRange {
        /// The value given.
        at: f64,
        /// The frequency it means (rad/s).
        omega: f64,
        /// The range's lower end (rad/s).
        lo: f64,
        /// The range's upper end (rad/s).
        hi: f64,
    },
    /// No harmonic-balance solution lies at the requested frequency.
    #[error("no harmonic-balance solution found at Ω = {omega} rad/s", omega = crate::limits::Sig(*omega))]
    NoSolution {
        /// The frequency (rad/s).
        omega: f64,
    },
    /// `--step-factor` outside (0, 1].
    #[error("--step-factor must lie in (0, 1], got {value}", value = crate::limits::Sig(*value))]
    StepFactor {
        /// The value given.
        value: f64,
    },
    /// `fe --dofs` outside its range.
    #[error("--dofs {dofs} is out of range 96..={max}")]
    FeDofs {
        /// The value given.
        dofs: usize,
        /// The largest size a Matrix Market file may have.
        max: usize,
    },
    /// `fe --modes` outside what the written `fe.toml` can retain.
    #[error(
        "--modes must lie in 1..={max} for the body of {dofs} DOFs (the modes railvib can \
         compute for it: every DOF up to {} DOFs, else what the sparse eigensolver's Lanczos \
         basis allows), got {modes}",
        crate::structure::system::SPARSE_AUTO_DOFS
    )]
    FeModes {
        /// The value given.
        modes: usize,
        /// The largest allowed.
        max: usize,
        /// DOFs of the body.
        dofs: usize,
    },
    /// `verify --sweep` is neither `up` nor `down`.
    #[error("--sweep must be `up` or `down`, got `{0}`")]
    SweepDirection(String),
    /// `verify` needs exactly one of `--at` and `--sweep`.
    #[error("give exactly one of --at OMEGA or --sweep up|down")]
    VerifyMode,
    /// `map` needs exactly one of `--wavelength` and `--order`.
    #[error("give exactly one of --wavelength FROM:TO:M or --order FROM:TO")]
    MapRows,
    /// The command works on vehicles only.
    #[error("this command needs a vehicle configuration")]
    NeedsVehicle,
    /// `verify` on a partial (sparse) modal basis.
    #[error(
        "{source_name}: verify rebuilds every DOF's response and integrates the full model in \
         time, which needs every mode of the structure, but the sparse eigensolver computed \
         only the lowest {computed} of its {dofs} DOFs; set [modal] eigensolver = \"dense\" \
         (up to {dense_max} DOFs on this machine) to verify it"
    )]
    PartialBasis {
        /// The configuration's source (file name or "default vehicle").
        source_name: String,
        /// Modes computed.
        computed: usize,
        /// DOFs of the structure.
        dofs: usize,
        /// The dense eigensolver's limit on this machine.
        dense_max: usize,
    },
    /// The thread pool could not start.
    #[error("cannot start the thread pool: {0}")]
    ThreadPool(#[from] rayon::ThreadPoolBuildError),
    /// A shard of a sweep had failed points.
    #[error("{failed} point(s) of the shard failed")]
    ShardFailed {
        /// How many points failed.
        failed: usize,
    },
}

/// The configuration file, the overrides and the output options every configured command
/// shares.
#[derive(Debug, Clone, Default)]
pub struct Source {
    /// The TOML file; the embedded default vehicle when `None`.
    pub config: Option<PathBuf>,
    /// `KEY=VALUE` overrides, in order.
    pub set: Vec<String>,
}

impl Source {
    /// Loads the configuration with its overrides.
    pub fn load(&self) -> Result<Loaded, ConfigError> {
        crate::config::load(self.config.as_deref(), &self.set)
    }

    /// The configuration with `key = p` added to the overrides: the model at another value of
    /// a continued parameter.
    pub fn load_with(&self, key: &str, p: f64) -> Result<Loaded, ConfigError> {
        let mut set = self.set.clone();
        set.push(format!("{key}={p:?}"));
        crate::config::load(self.config.as_deref(), &set)
    }

    /// The title of the plots: the file's stem; without a file "default vehicle", or "paper
    /// preset" when the overrides choose that preset; nothing for the (impossible) file-less
    /// system.
    pub fn title(&self, loaded: &Loaded) -> String {
        let preset = self
            .set
            .iter()
            .rev()
            .find_map(|kv| kv.split_once('=').filter(|(k, _)| k.trim() == "preset"))
            .map(|(_, v)| v.trim().trim_matches('"').to_string());
        match (&self.config, preset) {
            // `--set preset="paper"` on the embedded vehicle: say which preset it is.
            (None, Some(p)) if loaded.vehicle().is_some() && p != "crh3" => format!("{p} preset"),
            _ => title_of(self.config.as_deref(), loaded.vehicle().is_some()),
        }
    }
}

/// The plots' title for `config` (its stem), or "default vehicle" for the embedded vehicle.
fn title_of(config: Option<&Path>, vehicle: bool) -> String {
    match config {
        Some(p) => p
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
        None if vehicle => "default vehicle".into(),
        None => String::new(),
    }
}

/// The one-line summary of a vehicle's derived quantities: DOFs, ω_c3 (Hz), the spring's mass
/// m_s (kg), the static deflection x0 (mm), the axle load W (kN), the force amplitude P (N)
/// and the cubic stiffness K_p3 (N/m³).
pub fn vehicle_line(v: &crate::model::vehicle::Vehicle) -> String {
    let d = &v.derived;
    format!(
        "vehicle: {} DOFs, ω_c3 = {:.4} Hz, m_s = {:.2} kg, x0 = {:.3} mm, W = {:.1} kN, P = {:.1} N, K_p3 = {:.4e} N/m³",
        v.dofs.total,
        d.omega_c3 / (2.0 * std::f64::consts::PI),
        d.spring_mass,
        d.x0 * 1e3,
        d.axle_load / 1e3,
        d.amplitude,
        d.cubic
    )
}

/// The frequency in rad/s that `at` means: ω/ω_c3 for a vehicle unless `rad_s`, rad/s
/// otherwise.
fn omega_of(loaded: &Loaded, at: f64, rad_s: bool) -> f64 {
    let scale = loaded
        .vehicle()
        .map(|v| v.derived.omega_c3)
        .filter(|_| !rad_s)
        .unwrap_or(1.0);
    at * scale
}

/// Checks the ends of the configured continuation range against the model's frequencies: for
/// a vehicle Ω/ω_c3, for a dense general structure Ω against its diagonal frequencies
/// √(K_ii/M_ii), each within [`crate::limits::MAX_FREQUENCY_RATIO`] (no mode responds other
/// than statically or as a mass further out). A sparse structure is not checked (its modes are
/// not at hand before the run).
pub fn check_frequency_range(loaded: &Loaded) -> Result<(), CommandError> {
    let r = crate::limits::MAX_FREQUENCY_RATIO;
    let (lo, hi, what) = if let Some(v) = loaded.vehicle() {
        let w = v.derived.omega_c3;
        let what = format!(
            "ω_c3 = {} rad/s; omega_norm_start and omega_norm_end give Ω/ω_c3",
            crate::limits::Sig(w)
        );
        (w / r, w * r, what)
    } else if let Some((a, b)) = continue_at::diagonal_frequencies(&loaded.job().model.system) {
        (
            a / r,
            b * r,
            format!(
                "diagonal frequencies √(K_ii/M_ii) in [{}, {}] rad/s",
                crate::limits::Sig(a),
                crate::limits::Sig(b)
            ),
        )
    } else {
        return Ok(());
    };
    let c = &loaded.job().continuation;
    for (key, omega) in [("omega_start", c.omega_start), ("omega_end", c.omega_end)] {
        if !(lo..=hi).contains(&omega) {
            return Err(CommandError::FrequencyFarFromModes {
                key,
                omega,
                lo,
                hi,
                what,
            });
        }
    }
    Ok(())
}

/// The frc options of the command line: every branch or the one from omega_start, with or
/// without the default stability settings.
pub fn frc_options(single: bool, stability: bool) -> crate::jobs::frc::FrcOptions {
    crate::jobs::frc::FrcOptions {
        search: if single {
            crate::jobs::frc::BranchSearch::Single
        } else {
            crate::jobs::frc::BranchSearch::All
        },
        stability: stability.then(crate::analysis::stability::StabilitySettings::default),
    }
}

/// The two summary lines of a run that stopped early (`what` stopped: "a continuation").
fn stopped_lines(what: &str, why: &dyn std::fmt::Display) -> [String; 2] {
    [
        format!("railvib: {what} stopped early: {why}"),
        "railvib: every point computed before is written".into(),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The plots of the embedded vehicle say which preset an override chose.
    #[test]
    fn a_preset_chosen_by_an_override_names_the_plots() {
        let source = |set: &[&str]| Source {
            config: None,
            set: set.iter().map(|s| s.to_string()).collect(),
        };
        let title = |set: &[&str]| {
            let s = source(set);
            s.title(&s.load().expect("an embedded preset"))
        };
        assert_eq!(title(&[]), "default vehicle");
        assert_eq!(title(&["preset=\"paper\""]), "paper preset");
        assert_eq!(title(&["preset = \"crh3\""]), "default vehicle");
        assert_eq!(
            title(&["preset=\"paper\"", "preset=\"crh3\""]),
            "default vehicle"
        );
    }
}
