//! Configuration files (TOML) → library types, with errors that name the file, the key and the
//! allowed range.
//!
//! A general system is described by its matrices:
//!
//! ```toml
//! [system]
//! mass = [[1.0]]              # inline rows, or a path to a whitespace-separated text file
//! stiffness = [[1.0]]         # (what Octave's `save -ascii` writes), relative to this file
//! damping = [[0.05]]          # optional viscous matrix C, or instead:
//! # modal_damping = 0.01      # one ratio for every mode, or a list, one per mode
//!
//! [[force]]                   # amplitude·cos(harmonic·Ω·t + phase) on one DOF (0-based)
//! dof = 0
//! amplitude = 0.18
//!
//! [[nonlinear]]               # f = coefficient·q³ on q = Σ weights·x[dofs]
//! kind = "cubic"
//! dofs = [0]
//! coefficient = 0.1
//!
//! [[output]]
//! name = "q"
//! dof = 0
//!
//! [harmonic_balance]
//! harmonics = 7
//! time_samples = 29
//!
//! [continuation]
//! omega_start = 0.5
//! omega_end = 1.6
//! ```
//!
//! Nonlinear kinds and their keys: `cubic` (`coefficient`, N/m³: f = k q³), `polynomial`
//! (`coefficients = [c1, c2, …]`: f = Σ c_p q^p), `viscous` (`coefficient`, N·s/m: f = c q̇),
//! `cubic_damper` (`coefficient`, N·s³/m³: f = c q̇³) and `stop` (`stiffness` N/m, `gap` m ≥ 0,
//! optional `side = "both" | "positive" | "negative"`: f = k(q ∓ gap) beyond the gap).
//! `dofs = [i]` acts on `x_i` (weights default `[1]`); `dofs = [i, j]` on `x_i − x_j`
//! (weights default `[1, −1]`); any number of DOFs with explicit `weights` is allowed.

mod elements;
mod error;
mod friction;
mod read;
mod solver;
mod structure;
pub mod vehicle;

pub use elements::{nonlinear_element, ForceSection, NonlinearSection, OutputSection};
pub use error::{ConfigError, ConfigProblem, MatrixFileError, OverrideError};
pub use read::{apply_overrides, load_table, parse_table, typed};
pub use solver::{continuation_section, hb_section, modal_section, HbSection, ModalSection};
pub use structure::{read_matrix_file, system_job, MatrixSpec, RatioSpec, SystemSection};

use crate::continuation::ContinuationSettings;
use crate::harmonic::hb::HbSettings;
use crate::model::Model;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A general-system configuration file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SystemFile {
    /// `[system]`: the matrices and damping.
    pub system: SystemSection,
    /// `[modal]`: mode selection and receptance (default: every mode, residual correction on).
    #[serde(default)]
    pub modal: ModalSection,
    /// `[[force]]`: the harmonic loads.
    #[serde(default)]
    pub force: Vec<ForceSection>,
    /// `[[nonlinear]]`: the nonlinear elements.
    #[serde(default)]
    pub nonlinear: Vec<NonlinearSection>,
    /// `[[output]]`: the output coordinates (at least one).
    #[serde(default)]
    pub output: Vec<OutputSection>,
    /// `[harmonic_balance]`: harmonics and AFT samples.
    #[serde(default)]
    pub harmonic_balance: HbSection,
    /// `[continuation]`: frequency range and step control.
    pub continuation: ContinuationSettings,
}

/// Everything a frequency-response run needs, resolved from a file.
#[derive(Debug, Clone)]
pub struct FrcJob {
    /// The structure, its nonlinear elements, loads and outputs (SI units).
    pub model: Model,
    /// Harmonics H and AFT time samples of the harmonic balance.
    pub hb: HbSettings,
    /// The frequency range (rad/s) and the step control of the continuation.
    pub continuation: ContinuationSettings,
    /// Invariant subspaces of the element coordinates under the model's symmetry (the first
    /// holds the symmetric solutions), for locating symmetry-breaking branch points; empty
    /// when the model has no known symmetry.
    pub symmetry: Vec<crate::model::SymmetryBlock>,
    /// What kind of configuration the job came from.
    pub kind: JobKind,
    /// The configuration as read, overrides applied. Only an echo: it is copied into the
    /// results (frc.json's `config`) and never read back; what the job needs is in the typed
    /// fields above.
    pub echo: toml::Table,
    /// The file it came from.
    pub source: String,
}

/// The kind of configuration a job was built from, which decides the key a set-up error
/// names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JobKind {
    /// A general structure (`[system]`, `[[nonlinear]]`, …).
    System,
    /// A vehicle (`[vehicle]` or a `preset`).
    Vehicle,
    /// Built in code (tests, benchmarks), from no file.
    Program,
}

/// The top-level keys of a configuration file.
pub const TOP_LEVEL_KEYS: [&str; 9] = [
    "vehicle",
    "modal",
    "harmonic_balance",
    "continuation",
    "system",
    "force",
    "nonlinear",
    "output",
    "preset",
];

/// A vehicle key may omit its leading `vehicle.`: `primary.beta` is `vehicle.primary.beta`.
/// Returns `key` with the prefix added where its first segment is not a top-level key.
pub fn vehicle_key(key: &str) -> String {
    let key = key.trim();
    let first = key.split('.').next().unwrap_or("");
    if TOP_LEVEL_KEYS.contains(&first) {
        key.to_string()
    } else {
        format!("vehicle.{key}")
    }
}

/// [`vehicle_key`] applied to the key of every `key=value` override.
pub fn vehicle_overrides(overrides: &[String]) -> Vec<String> {
    overrides
        .iter()
        .map(|o| match o.split_once('=') {
            Some((k, v)) => format!("{}={v}", vehicle_key(k)),
            None => o.clone(),
        })
        .collect()
}

/// A configuration, resolved: a general system or a vehicle.
#[derive(Debug, Clone)]
pub enum Loaded {
    /// A `[system]` file.
    System(Box<FrcJob>),
    /// A vehicle: a preset with overrides, or the embedded default.
    Vehicle(Box<vehicle::VehicleJob>),
}

impl Loaded {
    /// The frequency-response job.
    pub fn job(&self) -> &FrcJob {
        match self {
            Loaded::System(j) => j,
            Loaded::Vehicle(v) => &v.job,
        }
    }

    /// The vehicle, for a vehicle configuration.
    pub fn vehicle(&self) -> Option<&crate::model::vehicle::Vehicle> {
        match self {
            Loaded::System(_) => None,
            Loaded::Vehicle(v) => Some(&v.vehicle),
        }
    }
}

/// Loads any configuration: `None` is the embedded default vehicle; a file with `[vehicle]` or
/// `preset` is a vehicle; anything else is a general system.
pub fn load(path: Option<&Path>, overrides: &[String]) -> Result<Loaded, ConfigError> {
    let Some(path) = path else {
        return vehicle::load_vehicle_job(None, &vehicle_overrides(overrides))
            .map(|v| Loaded::Vehicle(Box::new(v)));
    };
    let file = path.display().to_string();
    let (raw, _) = load_table(path, &[])?;
    let overrides = if vehicle::is_vehicle(&raw) {
        vehicle_overrides(overrides)
    } else {
        overrides.to_vec()
    };
    let overrides = overrides.as_slice();
    let (table, text) = load_table(path, overrides)?;
    let base: PathBuf = path.parent().map(Path::to_path_buf).unwrap_or_default();
    if vehicle::is_vehicle(&table) {
        return vehicle::vehicle_job_in(&table, &file, &base).map(|v| Loaded::Vehicle(Box::new(v)));
    }
    let parsed: SystemFile = typed(&table, &text, &file, !overrides.is_empty())?;
    system_job(&parsed, table, &base, &file).map(|j| Loaded::System(Box::new(j)))
}

/// Loads a configuration from its text, as [`load`] does from a file: `file` names it in the
/// errors and `base` is the directory that matrix file paths are relative to.
pub fn load_str(text: &str, file: &str, base: &Path) -> Result<Loaded, ConfigError> {
    let (table, text) = parse_table(text, file, &[])?;
    if vehicle::is_vehicle(&table) {
        return vehicle::vehicle_job_in(&table, file, base).map(|v| Loaded::Vehicle(Box::new(v)));
    }
    let parsed: SystemFile = typed(&table, &text, file, false)?;
    system_job(&parsed, table, base, file).map(|j| Loaded::System(Box::new(j)))
}

/// Loads a general-system job from a file, with overrides.
pub fn load_system_job(path: &Path, overrides: &[String]) -> Result<FrcJob, ConfigError> {
    let file = path.display().to_string();
    let (table, text) = load_table(path, overrides)?;
    let parsed: SystemFile = typed(&table, &text, &file, !overrides.is_empty())?;
    let base: PathBuf = path.parent().map(Path::to_path_buf).unwrap_or_default();
    system_job(&parsed, table, &base, &file)
}

impl FrcJob {
    /// The error of turning this job into a harmonic-balance problem, as a configuration error
    /// that names the file and the key to change (the set-up errors are all consequences of
    /// the configuration).
    pub fn setup_error(&self, e: &crate::harmonic::hb::BuildError) -> ConfigError {
        use crate::condense::receptance::ReceptanceError as R;
        use crate::harmonic::hb::BuildError as B;
        use crate::modes::modal::ModalError as M;
        let vehicle = self.kind == JobKind::Vehicle;
        let key = match e {
            B::Modal(M::TooManyModes { .. }) | B::Modal(M::NoModes) => "modal.modes",
            B::Modal(M::NoModesBelowCutoff { .. }) => "modal.cutoff",
            B::Modal(M::SparseNeedsSelection { .. }) => "modal.modes",
            B::Modal(M::SparseTooSmall { .. }) | B::Modal(M::NotOrthonormal { .. }) => {
                "modal.eigensolver"
            }
            B::Modal(M::MassNotPositiveDefinite { .. }) => {
                if vehicle {
                    "vehicle"
                } else {
                    "system.mass"
                }
            }
            B::Modal(M::EigenFailed)
            | B::Modal(M::NegativeStiffness { .. })
            | B::Modal(M::FrequencyOverflow { .. }) => {
                if vehicle {
                    "vehicle"
                } else {
                    "system.stiffness"
                }
            }
            B::FlexibleTrack(_) => "vehicle.track.enabled",
            B::Receptance(R::NonProportionalDamping { .. }) => "modal.receptance",
            B::Receptance(R::RigidModesTruncated { .. }) => "modal.modes",
            B::Receptance(R::RigidBodyLoad { .. }) => "force",
            B::Receptance(R::SingularDynamic { .. }) => "continuation.omega_start",
            B::Receptance(R::DirectNeedsDense { .. }) => "modal.receptance",
            B::Receptance(R::SparseLu { .. }) => "modal.receptance",
            B::Receptance(R::Residual(_)) => "modal.residual_correction",
            B::Aft(_) => "harmonic_balance.time_samples",
            B::LoadAboveHarmonics { .. } => "harmonic_balance.harmonics",
        };
        ConfigError {
            file: self.source.clone(),
            key: key.into(),
            problem: Box::new(ConfigProblem::Setup(e.clone())),
        }
    }
}
