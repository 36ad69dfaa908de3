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

pub mod vehicle;

use crate::continuation::ContinuationSettings;
use crate::hb::HbSettings;
use crate::limits::ReadError;
use crate::load::HarmonicLoad;
use crate::modal::ModeSelection;
use crate::model::vehicle::VehicleError;
use crate::model::{Model, Output};
use crate::nonlinear::{NonlinearElement, NonlinearKind, StopSide};
use crate::receptance::ReceptanceMethod;
use crate::system::{Damping, EigenSolver, LinearSystem, ModalDamping, SparseVector, SystemError};
use faer::Mat;
use num_complex::Complex64;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// An error in a configuration, naming the file and the key; [`ConfigProblem`] says what is
/// wrong, with the numbers.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigError {
    /// The file the error is in.
    pub file: String,
    /// The offending key, dotted (`continuation.omega_end`, `nonlinear[1].dofs`); empty when
    /// the error concerns the whole file.
    pub key: String,
    /// What is wrong and what is allowed (boxed, to keep the error small).
    pub problem: Box<ConfigProblem>,
}

/// What is wrong with a configuration value, with the values involved and what is allowed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigProblem {
    /// The file could not be read.
    #[error("cannot read the file: {source}")]
    Read {
        /// Why.
        source: ReadError,
    },
    /// The text is not TOML.
    #[error("invalid TOML: {}", source.to_string().trim_end())]
    Parse {
        /// The TOML parser's error (with the line and column).
        source: toml::de::Error,
    },
    /// The TOML does not fit the file's layout: an unknown key, a missing one, a value of the
    /// wrong type. The message names the key and, when the file's own text was read, the line.
    #[error("{}", source.to_string().trim_end())]
    Layout {
        /// The deserialiser's error.
        source: toml::de::Error,
    },
    /// A `key=value` override is malformed or addresses nothing.
    #[error(transparent)]
    Override(#[from] OverrideError),
    /// An integer outside the closed range `min..=max`; `why` (may be empty) says where the
    /// bound comes from, rendered in parentheses.
    #[error("must lie in {min}..={max}{}, got {value}", parenthesised(why))]
    OutOfRange {
        /// The value given.
        value: i64,
        /// Smallest allowed value.
        min: i64,
        /// Largest allowed value.
        max: i64,
        /// Where the range comes from (`the model has 12 DOFs`), or empty.
        why: String,
    },
    /// An integer below its least value (no upper bound); `why` (may be empty) is rendered in
    /// parentheses.
    #[error("must be at least {min}{}, got {value}", parenthesised(why))]
    TooSmall {
        /// The value given.
        value: i64,
        /// Smallest allowed value.
        min: i64,
        /// What the bound means (`0 is a constant force`), or empty.
        why: &'static str,
    },
    /// A number that must be finite and > 0 was not.
    #[error("must be a finite {quantity} > 0 {unit}, got {value}")]
    NotPositive {
        /// The value given.
        value: f64,
        /// What it is (`frequency`).
        quantity: &'static str,
        /// Its unit (`rad/s`).
        unit: &'static str,
    },
    /// A number that must be ≥ 0 was negative.
    #[error("must be ≥ 0 {unit}, got {value}")]
    Negative {
        /// The value given.
        value: f64,
        /// Its unit (`m`).
        unit: &'static str,
    },
    /// A list with a number of entries outside `min..=max`.
    #[error("must have {min} to {max} entries, got {got}")]
    EntryCount {
        /// Entries given.
        got: usize,
        /// Fewest allowed.
        min: usize,
        /// Most allowed.
        max: usize,
    },
    /// A DOF index outside `0..dofs`.
    #[error(
        "DOF {dof} is out of range: DOFs are numbered from 0 to {} (0-based)",
        dofs.saturating_sub(1)
    )]
    DofOutOfRange {
        /// The index given.
        dof: i64,
        /// Number of DOFs of the structure.
        dofs: usize,
    },
    /// A number that must be finite was not.
    #[error("{what} must be a finite number, got {value}")]
    NotFinite {
        /// What the number is (`a weight`, `the amplitude`).
        what: String,
        /// The value given (∞ or NaN).
        value: f64,
    },
    /// A name that is not one of those allowed.
    #[error("unknown {what} `{given}`; allowed: {}", allowed.join(", "))]
    UnknownName {
        /// What is named (`kind`, `preset`).
        what: &'static str,
        /// The name given.
        given: String,
        /// The names allowed.
        allowed: Vec<String>,
    },
    /// A value of the wrong TOML type.
    #[error("must be {expected}, got {got}")]
    WrongType {
        /// What is expected (`a number (ω/ω_c3)`).
        expected: &'static str,
        /// The value given, as TOML.
        got: String,
    },
    /// Two keys that exclude each other were both given.
    #[error("give either {one} or {other}, not both")]
    Exclusive {
        /// The first key, with what it means.
        one: &'static str,
        /// The second key, with what it means.
        other: &'static str,
    },
    /// Neither of two keys, one of which is required, was given.
    #[error("give exactly one of {one} or {other}; neither is given")]
    NeitherGiven {
        /// The first key.
        one: &'static str,
        /// The second key.
        other: &'static str,
    },
    /// A key that this `kind` of element requires is missing.
    #[error("is required for kind = \"{kind}\"{hint}")]
    MissingForKind {
        /// The element's kind.
        kind: String,
        /// What the key means for the kind (` (f = Σ c_p q^p, p = 1, 2, …)`), or empty.
        hint: &'static str,
    },
    /// A key that this `kind` of element does not use was given.
    #[error("is not used by kind = \"{kind}\"")]
    UnusedForKind {
        /// The element's kind.
        kind: String,
    },
    /// An element without DOFs.
    #[error("must list at least one DOF")]
    NoDofs,
    /// `weights` with a number of entries other than that of `dofs`.
    #[error("has {got} entries but dofs has {expected}")]
    LengthMismatch {
        /// Entries of `dofs`.
        expected: usize,
        /// Entries of `weights`.
        got: usize,
    },
    /// More than two DOFs without their weights.
    #[error("must be given when more than two DOFs are listed (dofs has {dofs})")]
    WeightsRequired {
        /// Entries of `dofs`.
        dofs: usize,
    },
    /// `weights` beside a single `dof`.
    #[error("goes with dofs = [...], not with dof")]
    WeightsWithSingleDof,
    /// A DOF listed twice in one weighted sum.
    #[error("lists DOF {dof} twice; list each DOF once with its total weight")]
    DuplicateDof {
        /// The DOF (0-based).
        dof: usize,
    },
    /// Every weight of a weighted sum is zero.
    #[error("every weight is zero, so the {what} acts on q = 0 and does nothing")]
    ZeroWeights {
        /// What the sum belongs to (`element`, `output`).
        what: &'static str,
    },
    /// No `[[output]]`.
    #[error(
        "at least one [[output]] is required: every result (frc.csv, the plots, verify, \
         sweep) is given in output coordinates; add, for example, [[output]] name = \"x0\" \
         dof = 0"
    )]
    NoOutputs,
    /// An output name that is empty or uses other characters than letters, digits, `_`, `-`.
    #[error("`{name}` must be non-empty and use only letters, digits, `_` and `-`")]
    InvalidName {
        /// The name given.
        name: String,
    },
    /// Two outputs of one name.
    #[error("`{name}` is used by two outputs")]
    DuplicateName {
        /// The name.
        name: String,
    },
    /// Per-mode damping ratios whose count is not the number of modes.
    #[error(
        "lists {given} ratios but the system has {modes} modes: give exactly one per mode (in \
         ascending frequency), or one number for every mode"
    )]
    RatioCount {
        /// Ratios given.
        given: usize,
        /// Modes of the structure (its DOFs).
        modes: usize,
    },
    /// A loaded harmonic above the harmonics of the balance.
    #[error(
        "is {harmonics}, but load '{load}' acts at harmonic {harmonic}; raise harmonics to at \
         least {harmonic}"
    )]
    HarmonicsBelowLoad {
        /// Harmonics H given.
        harmonics: usize,
        /// The load's name.
        load: String,
        /// The harmonic it acts at.
        harmonic: usize,
    },
    /// A vehicle excitation above the harmonics of the balance.
    #[error(
        "is {harmonics}, but {source_key} excites harmonic {highest} of the base frequency; \
         allowed: harmonics ≥ {highest} (≥ {} leaves room above it)",
        highest + 2
    )]
    HarmonicsBelowExcitation {
        /// Harmonics H given.
        harmonics: usize,
        /// The excitation key that sets the highest harmonic.
        source_key: String,
        /// The highest excited harmonic.
        highest: usize,
    },
    /// A matrix file that cannot be read or parsed.
    #[error(transparent)]
    MatrixFile(#[from] MatrixFileError),
    /// A Matrix Market file that cannot be read or parsed.
    #[error(transparent)]
    Mtx(#[from] crate::sparse::mtx::MtxError),
    /// A matrix without rows.
    #[error("the matrix is empty")]
    EmptyMatrix,
    /// A dense matrix with a row of the wrong length.
    #[error("the matrix must be square: it has {rows} rows but row {row} has {entries} entries")]
    RaggedMatrix {
        /// Rows of the matrix.
        rows: usize,
        /// The first row of another length (0-based).
        row: usize,
        /// Its entries.
        entries: usize,
    },
    /// A dense matrix too large for this machine.
    #[error("the matrix {0}")]
    TooLarge(crate::limits::LimitError),
    /// A sparse matrix whose size differs from the stiffness matrix's.
    #[error(
        "the {matrix} matrix ({matrix_file}) is {rows}×{cols}, but the stiffness matrix \
         ({stiffness_file}) is {dofs}×{dofs}: the matrices must all have the same size"
    )]
    SizeMismatch {
        /// Which matrix (`mass`, `damping`).
        matrix: &'static str,
        /// Where it came from.
        matrix_file: String,
        /// Its rows.
        rows: usize,
        /// Its columns.
        cols: usize,
        /// Where the stiffness matrix came from.
        stiffness_file: String,
        /// The stiffness matrix's size.
        dofs: usize,
    },
    /// The structure's matrices are inconsistent.
    #[error(transparent)]
    System(SystemError),
    /// The structure's matrices are inconsistent, found in a matrix that came from a file.
    #[error("{matrix_file}: {source}")]
    SystemInFile {
        /// The file the offending matrix came from.
        matrix_file: String,
        /// What is wrong.
        source: SystemError,
    },
    /// An invalid `[continuation]` setting.
    #[error(transparent)]
    Continuation(crate::continuation::SettingsProblem),
    /// A vehicle parameter out of its range (its key is the error's key).
    #[error("{}", .0.message)]
    Vehicle(VehicleError),
    /// The model of a valid file cannot be turned into a harmonic-balance problem.
    #[error(transparent)]
    Setup(crate::hb::BuildError),
}

/// A malformed `section.key=value` override, or one whose path addresses nothing.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OverrideError {
    /// No `=`.
    #[error("an override must have the form section.key=value")]
    NoEquals,
    /// A value that opens an array, a table or a quoted string but is not valid TOML.
    #[error("the value `{value}` is not valid TOML: {}", source.message().trim_end())]
    InvalidValue {
        /// The value given.
        value: String,
        /// The TOML parser's error.
        source: toml::de::Error,
    },
    /// An empty segment (`a..b`).
    #[error("empty segment in the key path")]
    EmptySegment,
    /// A segment under an array that is not an index.
    #[error("`{segment}` must be an index into the array `{parent}`")]
    NotAnIndex {
        /// The segment given.
        segment: String,
        /// The array's key.
        parent: String,
    },
    /// An index past the end of an array.
    #[error("index {index} is out of range: `{parent}` has {len} entries")]
    IndexOutOfRange {
        /// The index given.
        index: usize,
        /// The array's key.
        parent: String,
        /// The array's length.
        len: usize,
    },
    /// A path that continues below a value that is not a table.
    #[error("`{parent}` is a value, not a table")]
    NotATable {
        /// The key of the value.
        parent: String,
    },
}

/// Why a whitespace-separated matrix file could not be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MatrixFileError {
    /// The file could not be read.
    #[error("cannot read matrix file {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// Why.
        source: ReadError,
    },
    /// A token that is not a number.
    #[error("{path}: line {line}: `{token}` is not a number")]
    NotANumber {
        /// The file.
        path: String,
        /// The line (1-based).
        line: usize,
        /// The token.
        token: String,
    },
}

fn parenthesised(why: &str) -> String {
    if why.is_empty() {
        String::new()
    } else {
        format!(" ({why})")
    }
}

impl ConfigError {
    /// What is wrong and what is allowed, as text (the error without its file and key).
    pub fn message(&self) -> String {
        self.problem.to_string()
    }
}

impl std::fmt::Display for ConfigError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.key.is_empty() {
            write!(f, "{}: {}", self.file, self.problem)
        } else {
            write!(f, "{}: key `{}`: {}", self.file, self.key, self.problem)
        }
    }
}

impl std::error::Error for ConfigError {}

impl MatrixSpec {
    /// True for a path ending in `.mtx` (a Matrix Market file).
    pub fn is_mtx(&self) -> bool {
        matches!(self, MatrixSpec::File(p) if p.to_ascii_lowercase().ends_with(".mtx"))
    }
}

/// A matrix given inline (rows), as a path to a whitespace-separated text file, or as a path
/// to a Matrix Market coordinate file (`.mtx`, real, general or symmetric), which keeps the
/// structure sparse from the file to the solver.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum MatrixSpec {
    /// The rows of the matrix, written inline in the file.
    Rows(Vec<Vec<f64>>),
    /// Path of a text or Matrix Market (`.mtx`) file, relative to the configuration file.
    File(String),
}

impl<'de> Deserialize<'de> for MatrixSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let v = toml::Value::deserialize(d)?;
        let expected =
            "expected an array of rows of numbers, such as [[1.0, 0.0], [0.0, 1.0]], or \
                        the path of a whitespace-separated text file";
        match v {
            toml::Value::String(s) => Ok(MatrixSpec::File(s)),
            toml::Value::Array(rows) => {
                let mut out = Vec::with_capacity(rows.len());
                for (i, row) in rows.iter().enumerate() {
                    let toml::Value::Array(row) = row else {
                        return Err(D::Error::custom(format!(
                            "row {i} is not an array; {expected}"
                        )));
                    };
                    let mut r = Vec::with_capacity(row.len());
                    for (j, x) in row.iter().enumerate() {
                        r.push(match x {
                            toml::Value::Float(f) => *f,
                            toml::Value::Integer(k) => *k as f64,
                            _ => {
                                return Err(D::Error::custom(format!(
                                    "entry ({i},{j}) is not a number; {expected}"
                                )))
                            }
                        });
                    }
                    out.push(r);
                }
                Ok(MatrixSpec::Rows(out))
            }
            _ => Err(D::Error::custom(expected)),
        }
    }
}

/// One damping ratio for all modes, or one per mode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum RatioSpec {
    /// One modal damping ratio ξ for every mode (dimensionless, 0 ≤ ξ < 1).
    Uniform(f64),
    /// One modal damping ratio ξ_j per mode, lowest mode first (dimensionless, each 0 ≤ ξ_j < 1).
    PerMode(Vec<f64>),
}

/// `[system]`: the linear structure as matrices.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SystemSection {
    /// Mass matrix M (kg, or the file's consistent units); symmetric positive definite.
    pub mass: MatrixSpec,
    /// Stiffness matrix K (N/m, or the file's consistent units); symmetric.
    pub stiffness: MatrixSpec,
    /// Viscous damping matrix C (N·s/m); exclusive with `modal_damping`.
    pub damping: Option<MatrixSpec>,
    /// Modal damping ratios ξ_j, which set ΦᵀCΦ = diag(2 ξ_j ω_j); exclusive with `damping`.
    pub modal_damping: Option<RatioSpec>,
}

/// `[modal]`: mode selection and receptance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModalSection {
    /// Number of retained modes (default: every mode).
    pub modes: Option<i64>,
    /// Alternatively, keep modes up to this frequency (rad/s).
    pub cutoff: Option<f64>,
    /// Static residual flexibility of the truncated modes. Default true.
    pub residual_correction: bool,
    /// "auto" (default), "modal" or "direct".
    pub receptance: ReceptanceMethod,
    /// "auto" (default: sparse for a Matrix Market structure of more than
    /// [`crate::system::SPARSE_AUTO_DOFS`] DOFs, dense otherwise), "dense" or "sparse".
    pub eigensolver: EigenSolver,
}

impl Default for ModalSection {
    fn default() -> Self {
        Self {
            modes: None,
            cutoff: None,
            residual_correction: true,
            receptance: ReceptanceMethod::Auto,
            eigensolver: EigenSolver::Auto,
        }
    }
}

fn one() -> i64 {
    1
}

/// `[[force]]`: `amplitude·cos(harmonic·Ω·t + phase)` on one DOF.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForceSection {
    /// Index of the loaded DOF (0-based, below the number of DOFs).
    pub dof: i64,
    /// Force amplitude (N, or the model's force unit); finite.
    pub amplitude: f64,
    /// Harmonic n of the excitation frequency Ω at which the force acts (default 1; ≥ 0, 0 is a
    /// constant force; at most `harmonic_balance.harmonics`).
    #[serde(default = "one")]
    pub harmonic: i64,
    /// Phase φ of `amplitude·cos(harmonic·Ω·t + φ)` (rad, default 0).
    #[serde(default)]
    pub phase: f64,
    /// Label of the load in the results (default `force[i]`).
    pub name: Option<String>,
}

/// `[[nonlinear]]`: one element. Which coefficient keys apply depends on `kind`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NonlinearSection {
    /// Element law: `cubic`, `polynomial`, `viscous`, `cubic_damper` or `stop`.
    pub kind: String,
    /// DOFs (0-based) whose weighted sum is the element coordinate q = Σ w_i x_i; at least one.
    pub dofs: Vec<i64>,
    /// Weights w_i of `dofs` (dimensionless; default `[1]` for one DOF, `[1, −1]` for two, required
    /// for more).
    pub weights: Option<Vec<f64>>,
    /// Label of the element in the results (default `nonlinear[i]`).
    pub name: Option<String>,
    /// Coefficient of `cubic` (N/m³), `viscous` (N·s/m) or `cubic_damper` (N·s³/m³); finite.
    pub coefficient: Option<f64>,
    /// Coefficients c_1, c_2, … of `polynomial`, f = Σ c_p q^p (N/m^p); 1 to 12 entries.
    pub coefficients: Option<Vec<f64>>,
    /// Contact stiffness of a `stop` (N/m).
    pub stiffness: Option<f64>,
    /// Clearance of a `stop` before contact (m, ≥ 0).
    pub gap: Option<f64>,
    /// Which side of a `stop` makes contact (default `both`).
    pub side: Option<StopSide>,
}

/// `[[output]]`: a named output coordinate, one DOF or a weighted combination.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    /// Name of the output in the results (non-empty; letters, digits, `_` and `-`; unique).
    pub name: String,
    /// Single DOF (0-based) observed; exclusive with `dofs`.
    pub dof: Option<i64>,
    /// DOFs (0-based) of a weighted output y = Σ w_i x_i; exclusive with `dof`.
    pub dofs: Option<Vec<i64>>,
    /// Weights w_i of `dofs` (dimensionless, default all 1); only with `dofs`.
    pub weights: Option<Vec<f64>>,
}

fn default_harmonics() -> i64 {
    5
}

/// `[harmonic_balance]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HbSection {
    /// Harmonics H (default 5).
    #[serde(default = "default_harmonics")]
    pub harmonics: i64,
    /// AFT samples per period (default: exact for the elements' polynomial degree).
    pub time_samples: Option<i64>,
}

impl Default for HbSection {
    fn default() -> Self {
        Self {
            harmonics: default_harmonics(),
            time_samples: None,
        }
    }
}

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

/// Applies `section.key=value` overrides to a parsed table. `value` is read as a TOML value
/// (`0.5`, `[1, 2]`, `"text"`, `true`); a bare word that is not valid TOML is taken as a string.
/// Array-of-table entries are addressed by index: `force.0.amplitude=2`.
pub fn apply_overrides(
    table: &mut toml::Table,
    overrides: &[String],
    file: &str,
) -> Result<(), ConfigError> {
    for ov in overrides {
        let err = |key: &str, e: OverrideError| ConfigError {
            file: file.to_string(),
            key: key.to_string(),
            problem: Box::new(ConfigProblem::Override(e)),
        };
        let Some((path, raw)) = ov.split_once('=') else {
            return Err(err(ov, OverrideError::NoEquals));
        };
        let path = path.trim();
        let value: toml::Value = match toml::from_str::<toml::Table>(&format!("v = {raw}")) {
            Ok(mut t) => t.remove("v").expect("the key was just written"),
            // A value that opens an array, a table or a quoted string was meant as TOML: say
            // why it does not parse rather than take it as a bare word (a matrix key would then
            // read it as a file path).
            Err(source) if raw.trim_start().starts_with(['[', '{', '"', '\'']) => {
                return Err(err(
                    path.trim(),
                    OverrideError::InvalidValue {
                        value: raw.trim().to_string(),
                        source,
                    },
                ));
            }
            Err(_) => toml::Value::String(raw.trim().to_string()),
        };
        let parts: Vec<&str> = path.split('.').collect();
        if parts.iter().any(|p| p.is_empty()) {
            return Err(err(path, OverrideError::EmptySegment));
        }
        set_in_table(table, &parts, value).map_err(|m| err(path, m))?;
    }
    Ok(())
}

fn set_in_table(t: &mut toml::Table, parts: &[&str], v: toml::Value) -> Result<(), OverrideError> {
    let (first, rest) = parts.split_first().expect("paths are non-empty");
    if rest.is_empty() {
        t.insert(first.to_string(), v);
        return Ok(());
    }
    let entry = t
        .entry(first.to_string())
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    set_in_value(entry, rest, v, first)
}

fn set_in_value(
    cur: &mut toml::Value,
    parts: &[&str],
    v: toml::Value,
    parent: &str,
) -> Result<(), OverrideError> {
    match cur {
        toml::Value::Table(t) => set_in_table(t, parts, v),
        toml::Value::Array(a) => {
            let idx: usize = parts[0].parse().map_err(|_| OverrideError::NotAnIndex {
                segment: parts[0].to_string(),
                parent: parent.to_string(),
            })?;
            let len = a.len();
            let slot = a
                .get_mut(idx)
                .ok_or_else(|| OverrideError::IndexOutOfRange {
                    index: idx,
                    parent: parent.to_string(),
                    len,
                })?;
            if parts.len() == 1 {
                *slot = v;
                Ok(())
            } else {
                set_in_value(slot, &parts[1..], v, parts[0])
            }
        }
        _ => Err(OverrideError::NotATable {
            parent: parent.to_string(),
        }),
    }
}

/// Reads a TOML file into a table and applies the overrides.
pub fn load_table(path: &Path, overrides: &[String]) -> Result<(toml::Table, String), ConfigError> {
    let file = path.display().to_string();
    let text =
        crate::limits::read_bounded(path, crate::limits::max_input_bytes()).map_err(|source| {
            ConfigError {
                file: file.clone(),
                key: String::new(),
                problem: Box::new(ConfigProblem::Read { source }),
            }
        })?;
    parse_table(&text, &file, overrides)
}

/// Parses TOML text into a table and applies the overrides.
pub fn parse_table(
    text: &str,
    file: &str,
    overrides: &[String],
) -> Result<(toml::Table, String), ConfigError> {
    let mut table: toml::Table = toml::from_str(text).map_err(|source| ConfigError {
        file: file.to_string(),
        key: String::new(),
        problem: Box::new(ConfigProblem::Parse { source }),
    })?;
    apply_overrides(&mut table, overrides, file)?;
    Ok((table, text.to_string()))
}

/// Deserialises a typed section set from a table; on error the message keeps the key that
/// serde names. When there are no overrides the original text is used, so the message also
/// points at the line.
pub fn typed<T: serde::de::DeserializeOwned>(
    table: &toml::Table,
    text: &str,
    file: &str,
    overridden: bool,
) -> Result<T, ConfigError> {
    let res = if overridden {
        toml::Value::Table(table.clone()).try_into::<T>()
    } else {
        toml::from_str::<T>(text)
    };
    res.map_err(|source| ConfigError {
        file: file.to_string(),
        key: String::new(),
        problem: Box::new(ConfigProblem::Layout { source }),
    })
}

/// Reads a whitespace-separated matrix file (one row per line; `#` and `%` start comments).
pub fn read_matrix_file(path: &Path) -> Result<Vec<Vec<f64>>, MatrixFileError> {
    let text =
        crate::limits::read_bounded(path, crate::limits::max_input_bytes()).map_err(|source| {
            MatrixFileError::Read {
                path: path.display().to_string(),
                source,
            }
        })?;
    let mut rows = Vec::new();
    for (ln, line) in text.lines().enumerate() {
        let line = line.split(['#', '%']).next().unwrap_or("");
        if line.trim().is_empty() {
            continue;
        }
        let mut row = Vec::new();
        for tok in line
            .split(|c: char| c.is_whitespace() || c == ',')
            .filter(|t| !t.is_empty())
        {
            let v: f64 = tok.parse().map_err(|_| MatrixFileError::NotANumber {
                path: path.display().to_string(),
                line: ln + 1,
                token: tok.to_string(),
            })?;
            row.push(v);
        }
        rows.push(row);
    }
    Ok(rows)
}

fn matrix(spec: &MatrixSpec, base: &Path, file: &str, key: &str) -> Result<Mat<f64>, ConfigError> {
    let err = |problem: ConfigProblem| ConfigError {
        file: file.to_string(),
        key: key.to_string(),
        problem: Box::new(problem),
    };
    let rows = match spec {
        MatrixSpec::Rows(r) => r.clone(),
        MatrixSpec::File(p) => {
            read_matrix_file(&base.join(p)).map_err(|e| err(ConfigProblem::MatrixFile(e)))?
        }
    };
    if rows.is_empty() {
        return Err(err(ConfigProblem::EmptyMatrix));
    }
    let n = rows.len();
    crate::limits::check_dense_dofs(n).map_err(|e| err(ConfigProblem::TooLarge(e)))?;
    for (i, r) in rows.iter().enumerate() {
        if r.len() != n {
            return Err(err(ConfigProblem::RaggedMatrix {
                rows: n,
                row: i,
                entries: r.len(),
            }));
        }
    }
    Ok(Mat::from_fn(n, n, |i, j| rows[i][j]))
}

fn dof_index(v: i64, n: usize, file: &str, key: &str) -> Result<usize, ConfigError> {
    if v < 0 || v as usize >= n {
        return Err(ConfigError {
            file: file.into(),
            key: key.into(),
            problem: Box::new(ConfigProblem::DofOutOfRange { dof: v, dofs: n }),
        });
    }
    Ok(v as usize)
}

/// Rejects a weight vector `Σ w_i x[d_i]` that lists a DOF twice or is identically zero: an
/// element or output on it would do nothing, silently.
fn acts_on_something(
    dofs: &[usize],
    weights: &[f64],
    file: &str,
    key: &str,
    what: &'static str,
) -> Result<(), ConfigError> {
    let err = |problem: ConfigProblem| ConfigError {
        file: file.into(),
        key: key.into(),
        problem: Box::new(problem),
    };
    for (i, d) in dofs.iter().enumerate() {
        if dofs[..i].contains(d) {
            return Err(err(ConfigProblem::DuplicateDof { dof: *d }));
        }
    }
    if weights.iter().all(|&w| w == 0.0) {
        return Err(err(ConfigProblem::ZeroWeights { what }));
    }
    Ok(())
}

fn finite(v: f64, file: &str, key: &str, what: &str) -> Result<f64, ConfigError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(ConfigError {
            file: file.into(),
            key: key.into(),
            problem: Box::new(ConfigProblem::NotFinite {
                what: what.into(),
                value: v,
            }),
        })
    }
}

fn system_error(e: SystemError, file: &str) -> ConfigError {
    let key = match &e {
        SystemError::NotSquare { matrix, .. }
        | SystemError::SizeMismatch { matrix, .. }
        | SystemError::NonFinite { matrix, .. }
        | SystemError::NotSymmetric { matrix, .. } => format!("system.{matrix}"),
        SystemError::SparseSizeMismatch { matrix, .. } => format!("system.{matrix}"),
        SystemError::MassNotPositiveDefinite | SystemError::Empty => "system.mass".into(),
        SystemError::BadDampingRatio { .. } => "system.modal_damping".into(),
    };
    ConfigError {
        file: file.into(),
        key,
        problem: Box::new(ConfigProblem::System(e)),
    }
}

/// Builds the nonlinear element of one `[[nonlinear]]` entry on a structure with `n` DOFs.
pub fn nonlinear_element(
    s: &NonlinearSection,
    index: usize,
    n: usize,
    file: &str,
) -> Result<NonlinearElement, ConfigError> {
    let key = |k: &str| format!("nonlinear[{index}].{k}");
    let err = |k: &str, problem: ConfigProblem| ConfigError {
        file: file.into(),
        key: key(k),
        problem: Box::new(problem),
    };
    if s.dofs.is_empty() {
        return Err(err("dofs", ConfigProblem::NoDofs));
    }
    let dofs: Vec<usize> = s
        .dofs
        .iter()
        .map(|&d| dof_index(d, n, file, &key("dofs")))
        .collect::<Result<_, _>>()?;
    let weights = match (&s.weights, dofs.len()) {
        (Some(w), _) if w.len() != dofs.len() => {
            return Err(err(
                "weights",
                ConfigProblem::LengthMismatch {
                    expected: dofs.len(),
                    got: w.len(),
                },
            ))
        }
        (Some(w), _) => w.clone(),
        (None, 1) => vec![1.0],
        (None, 2) => vec![1.0, -1.0],
        (None, d) => return Err(err("weights", ConfigProblem::WeightsRequired { dofs: d })),
    };
    for &w in &weights {
        finite(w, file, &key("weights"), "each weight")?;
    }
    acts_on_something(&dofs, &weights, file, &key("dofs"), "element")?;
    let need = |k: &str, v: Option<f64>| -> Result<f64, ConfigError> {
        let v = v.ok_or_else(|| {
            err(
                k,
                ConfigProblem::MissingForKind {
                    kind: s.kind.clone(),
                    hint: "",
                },
            )
        })?;
        finite(v, file, &key(k), k)
    };
    let unused = |names: &[(&str, bool)]| -> Result<(), ConfigError> {
        for (k, present) in names {
            if *present {
                return Err(err(
                    k,
                    ConfigProblem::UnusedForKind {
                        kind: s.kind.clone(),
                    },
                ));
            }
        }
        Ok(())
    };
    let kind = match s.kind.as_str() {
        "cubic" | "viscous" | "cubic_damper" => {
            unused(&[
                ("coefficients", s.coefficients.is_some()),
                ("stiffness", s.stiffness.is_some()),
                ("gap", s.gap.is_some()),
                ("side", s.side.is_some()),
            ])?;
            let c = need("coefficient", s.coefficient)?;
            match s.kind.as_str() {
                "cubic" => NonlinearKind::Cubic { coefficient: c },
                "viscous" => NonlinearKind::ViscousDamper { coefficient: c },
                _ => NonlinearKind::CubicDamper { coefficient: c },
            }
        }
        "polynomial" => {
            unused(&[
                ("coefficient", s.coefficient.is_some()),
                ("stiffness", s.stiffness.is_some()),
                ("gap", s.gap.is_some()),
                ("side", s.side.is_some()),
            ])?;
            let c = s.coefficients.clone().ok_or_else(|| {
                err(
                    "coefficients",
                    ConfigProblem::MissingForKind {
                        kind: s.kind.clone(),
                        hint: " (f = Σ c_p q^p, p = 1, 2, …)",
                    },
                )
            })?;
            if c.is_empty() || c.len() > 12 {
                return Err(err(
                    "coefficients",
                    ConfigProblem::EntryCount {
                        got: c.len(),
                        min: 1,
                        max: 12,
                    },
                ));
            }
            for &v in &c {
                finite(v, file, &key("coefficients"), "each coefficient")?;
            }
            NonlinearKind::Polynomial { coefficients: c }
        }
        "stop" => {
            unused(&[
                ("coefficient", s.coefficient.is_some()),
                ("coefficients", s.coefficients.is_some()),
            ])?;
            let k = need("stiffness", s.stiffness)?;
            let g = need("gap", s.gap)?;
            if g < 0.0 {
                return Err(err(
                    "gap",
                    ConfigProblem::Negative {
                        value: g,
                        unit: "m",
                    },
                ));
            }
            NonlinearKind::Stop {
                stiffness: k,
                gap: g,
                side: s.side.unwrap_or(StopSide::Both),
            }
        }
        other => {
            return Err(err(
                "kind",
                ConfigProblem::UnknownName {
                    what: "kind",
                    given: other.to_string(),
                    allowed: ["cubic", "polynomial", "viscous", "cubic_damper", "stop"]
                        .map(String::from)
                        .to_vec(),
                },
            ))
        }
    };
    Ok(NonlinearElement {
        name: s
            .name
            .clone()
            .unwrap_or_else(|| format!("nonlinear[{index}]")),
        kind,
        weights: SparseVector::new(n, dofs.into_iter().zip(weights)),
    })
}

/// Validates `[harmonic_balance]` into the harmonics and optional sample count.
pub fn hb_section(s: &HbSection, file: &str) -> Result<(usize, Option<usize>), ConfigError> {
    let err = |k: &str, problem: ConfigProblem| ConfigError {
        file: file.into(),
        key: format!("harmonic_balance.{k}"),
        problem: Box::new(problem),
    };
    if !(1..=200).contains(&s.harmonics) {
        return Err(err(
            "harmonics",
            ConfigProblem::OutOfRange {
                value: s.harmonics,
                min: 1,
                max: 200,
                why: String::new(),
            },
        ));
    }
    let h = s.harmonics as usize;
    let samples = match s.time_samples {
        None => None,
        Some(n) if n < (2 * h + 1) as i64 || n > 1 << 16 => {
            return Err(err(
                "time_samples",
                ConfigProblem::OutOfRange {
                    value: n,
                    min: (2 * h + 1) as i64,
                    max: 1 << 16,
                    why: "at least 2·harmonics + 1".into(),
                },
            ))
        }
        Some(n) => Some(n as usize),
    };
    Ok((h, samples))
}

/// Validates `[modal]` into a mode selection.
pub fn modal_section(s: &ModalSection, file: &str) -> Result<ModeSelection, ConfigError> {
    let err = |k: &str, problem: ConfigProblem| ConfigError {
        file: file.into(),
        key: format!("modal.{k}"),
        problem: Box::new(problem),
    };
    match (s.modes, s.cutoff) {
        (Some(_), Some(_)) => Err(err(
            "cutoff",
            ConfigProblem::Exclusive {
                one: "modes",
                other: "cutoff",
            },
        )),
        (Some(m), None) if m < 1 => Err(err(
            "modes",
            ConfigProblem::TooSmall {
                value: m,
                min: 1,
                why: "",
            },
        )),
        (Some(m), None) => Ok(ModeSelection::Count(m as usize)),
        (None, Some(c)) if !(c.is_finite() && c > 0.0) => Err(err(
            "cutoff",
            ConfigProblem::NotPositive {
                value: c,
                quantity: "frequency",
                unit: "rad/s",
            },
        )),
        (None, Some(c)) => Ok(ModeSelection::Cutoff(c)),
        (None, None) => Ok(ModeSelection::All),
    }
}

/// Validates continuation settings, naming the key.
pub fn continuation_section(c: &ContinuationSettings, file: &str) -> Result<(), ConfigError> {
    c.validate().map_err(|e| ConfigError {
        file: file.into(),
        key: format!("continuation.{}", e.key),
        problem: Box::new(ConfigProblem::Continuation(e.problem)),
    })
}

/// Builds a general-system job from a parsed file.
pub fn system_job(
    f: &SystemFile,
    echo: toml::Table,
    base: &Path,
    file: &str,
) -> Result<FrcJob, ConfigError> {
    let sparse_input = [
        Some(&f.system.mass),
        Some(&f.system.stiffness),
        f.system.damping.as_ref(),
    ]
    .into_iter()
    .flatten()
    .any(MatrixSpec::is_mtx);
    if sparse_input {
        return sparse_system_job(f, echo, base, file);
    }
    let mass = matrix(&f.system.mass, base, file, "system.mass")?;
    let stiffness = matrix(&f.system.stiffness, base, file, "system.stiffness")?;
    let n = mass.nrows();
    let damping = match (&f.system.damping, &f.system.modal_damping) {
        (Some(_), Some(_)) => {
            return Err(ConfigError {
                file: file.into(),
                key: "system.modal_damping".into(),
                problem: Box::new(ConfigProblem::Exclusive {
                    one: "damping (a matrix)",
                    other: "modal_damping (ratios)",
                }),
            })
        }
        (Some(c), None) => Damping::Matrix(matrix(c, base, file, "system.damping")?),
        (None, Some(RatioSpec::Uniform(x))) => Damping::Modal(ModalDamping::Uniform(*x)),
        (None, Some(RatioSpec::PerMode(v))) => {
            if v.len() != n {
                return Err(ConfigError {
                    file: file.into(),
                    key: "system.modal_damping".into(),
                    problem: Box::new(ConfigProblem::RatioCount {
                        given: v.len(),
                        modes: n,
                    }),
                });
            }
            Damping::Modal(ModalDamping::PerMode(v.clone()))
        }
        (None, None) => Damping::None,
    };
    let mut system =
        LinearSystem::new(mass, stiffness, damping).map_err(|e| system_error(e, file))?;
    system.set_eigensolver(f.modal.eigensolver);
    system_job_rest(f, system, echo, file)
}

/// A matrix key as a sparse matrix: a `.mtx` file is read as such, a dense text file or an
/// inline matrix is converted. Returns the matrix and the file it came from (for messages).
fn sparse_matrix(
    spec: &MatrixSpec,
    base: &Path,
    file: &str,
    key: &str,
) -> Result<(faer::sparse::SparseColMat<usize, f64>, String), ConfigError> {
    match spec {
        MatrixSpec::File(p) if spec.is_mtx() => {
            let path = base.join(p);
            let m = crate::sparse::mtx::read_mtx(&path).map_err(|e| ConfigError {
                file: file.into(),
                key: key.into(),
                problem: Box::new(ConfigProblem::Mtx(e)),
            })?;
            Ok((m.matrix, path.display().to_string()))
        }
        MatrixSpec::File(p) => Ok((
            crate::sparse::from_dense(&matrix(spec, base, file, key)?),
            base.join(p).display().to_string(),
        )),
        MatrixSpec::Rows(_) => Ok((
            crate::sparse::from_dense(&matrix(spec, base, file, key)?),
            "the inline matrix".into(),
        )),
    }
}

/// A general system whose matrices come (at least in part) from Matrix Market files: they
/// stay sparse ([`LinearSystem::new_sparse`]).
fn sparse_system_job(
    f: &SystemFile,
    echo: toml::Table,
    base: &Path,
    file: &str,
) -> Result<FrcJob, ConfigError> {
    let (stiffness, kfile) = sparse_matrix(&f.system.stiffness, base, file, "system.stiffness")?;
    let (mass, mfile) = sparse_matrix(&f.system.mass, base, file, "system.mass")?;
    let damping = f
        .system
        .damping
        .as_ref()
        .map(|c| sparse_matrix(c, base, file, "system.damping"))
        .transpose()?;
    let n = stiffness.nrows();
    let size_err =
        |matrix: &'static str, matrix_file: &str, rows: usize, cols: usize| ConfigError {
            file: file.into(),
            key: format!("system.{matrix}"),
            problem: Box::new(ConfigProblem::SizeMismatch {
                matrix,
                matrix_file: matrix_file.into(),
                rows,
                cols,
                stiffness_file: kfile.clone(),
                dofs: n,
            }),
        };
    // Both readers return square matrices (the Matrix Market reader and `matrix` refuse any
    // other), so only the sizes can differ.
    if mass.nrows() != n || mass.ncols() != n {
        return Err(size_err("mass", &mfile, mass.nrows(), mass.ncols()));
    }
    if let Some((c, cfile)) = &damping {
        if c.nrows() != n || c.ncols() != n {
            return Err(size_err("damping", cfile, c.nrows(), c.ncols()));
        }
    }
    let modal = match (&f.system.damping, &f.system.modal_damping) {
        (Some(_), Some(_)) => {
            return Err(ConfigError {
                file: file.into(),
                key: "system.modal_damping".into(),
                problem: Box::new(ConfigProblem::Exclusive {
                    one: "damping (a matrix)",
                    other: "modal_damping (ratios)",
                }),
            })
        }
        (None, Some(RatioSpec::Uniform(x))) => Damping::Modal(ModalDamping::Uniform(*x)),
        (None, Some(RatioSpec::PerMode(v))) => Damping::Modal(ModalDamping::PerMode(v.clone())),
        _ => Damping::None,
    };
    let mut system = LinearSystem::new_sparse(mass, stiffness, damping.map(|d| d.0), modal)
        .map_err(|e| {
            let mut ce = system_error(e, file);
            let which = match ce.key.as_str() {
                "system.mass" => Some(&mfile),
                "system.stiffness" => Some(&kfile),
                _ => None,
            };
            if let (Some(w), ConfigProblem::System(source)) = (which, ce.problem.as_ref()) {
                ce.problem = Box::new(ConfigProblem::SystemInFile {
                    matrix_file: w.clone(),
                    source: source.clone(),
                });
            }
            ce
        })?;
    system.set_eigensolver(f.modal.eigensolver);
    system_job_rest(f, system, echo, file)
}

/// The loads, elements, outputs and settings of a general system, on a built structure.
fn system_job_rest(
    f: &SystemFile,
    system: LinearSystem,
    echo: toml::Table,
    file: &str,
) -> Result<FrcJob, ConfigError> {
    let n = system.dofs();
    let mut loads = Vec::new();
    for (i, fs) in f.force.iter().enumerate() {
        let key = |k: &str| format!("force[{i}].{k}");
        let dof = dof_index(fs.dof, n, file, &key("dof"))?;
        let amp = finite(fs.amplitude, file, &key("amplitude"), "amplitude")?;
        let phase = finite(fs.phase, file, &key("phase"), "phase")?;
        if fs.harmonic < 0 {
            return Err(ConfigError {
                file: file.into(),
                key: key("harmonic"),
                problem: Box::new(ConfigProblem::TooSmall {
                    value: fs.harmonic,
                    min: 0,
                    why: "0 is a constant force",
                }),
            });
        }
        loads.push(HarmonicLoad {
            harmonic: fs.harmonic as usize,
            vector: vec![(dof, Complex64::from_polar(amp, phase))],
            name: fs.name.clone().unwrap_or_else(|| format!("force[{i}]")),
        });
    }
    let elements = f
        .nonlinear
        .iter()
        .enumerate()
        .map(|(i, s)| nonlinear_element(s, i, n, file))
        .collect::<Result<Vec<_>, _>>()?;
    let outputs = outputs(&f.output, n, file)?;
    let (harmonics, samples) = hb_section(&f.harmonic_balance, file)?;
    if let Some(l) = loads.iter().find(|l| l.harmonic > harmonics) {
        return Err(ConfigError {
            file: file.into(),
            key: "harmonic_balance.harmonics".into(),
            problem: Box::new(ConfigProblem::HarmonicsBelowLoad {
                harmonics,
                load: l.name.clone(),
                harmonic: l.harmonic,
            }),
        });
    }
    let modes = modal_section(&f.modal, file)?;
    continuation_section(&f.continuation, file)?;
    Ok(FrcJob {
        model: Model {
            system,
            elements,
            loads,
            outputs,
        },
        hb: HbSettings {
            harmonics,
            samples,
            modes,
            receptance: f.modal.receptance,
            residual_correction: f.modal.residual_correction,
        },
        continuation: f.continuation.clone(),
        symmetry: Vec::new(),
        kind: JobKind::System,
        echo,
        source: file.to_string(),
    })
}

fn outputs(list: &[OutputSection], n: usize, file: &str) -> Result<Vec<Output>, ConfigError> {
    if list.is_empty() {
        return Err(ConfigError {
            file: file.into(),
            key: "output".into(),
            problem: Box::new(ConfigProblem::NoOutputs),
        });
    }
    let mut out: Vec<Output> = Vec::new();
    for (i, o) in list.iter().enumerate() {
        let key = |k: &str| format!("output[{i}].{k}");
        let err = |k: &str, problem: ConfigProblem| ConfigError {
            file: file.into(),
            key: key(k),
            problem: Box::new(problem),
        };
        let valid_name = !o.name.is_empty()
            && o.name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
        if !valid_name {
            return Err(err(
                "name",
                ConfigProblem::InvalidName {
                    name: o.name.clone(),
                },
            ));
        }
        if out.iter().any(|p| p.name == o.name) {
            return Err(err(
                "name",
                ConfigProblem::DuplicateName {
                    name: o.name.clone(),
                },
            ));
        }
        let weights = match (o.dof, &o.dofs) {
            (Some(d), None) => {
                if o.weights.is_some() {
                    return Err(err("weights", ConfigProblem::WeightsWithSingleDof));
                }
                SparseVector::unit(n, dof_index(d, n, file, &key("dof"))?)
            }
            (None, Some(ds)) => {
                if ds.is_empty() {
                    return Err(err("dofs", ConfigProblem::NoDofs));
                }
                let w = o.weights.clone().unwrap_or_else(|| vec![1.0; ds.len()]);
                if w.len() != ds.len() {
                    return Err(err(
                        "weights",
                        ConfigProblem::LengthMismatch {
                            expected: ds.len(),
                            got: w.len(),
                        },
                    ));
                }
                let idx = ds
                    .iter()
                    .map(|&d| dof_index(d, n, file, &key("dofs")))
                    .collect::<Result<Vec<_>, _>>()?;
                for &x in &w {
                    finite(x, file, &key("weights"), "each weight")?;
                }
                acts_on_something(&idx, &w, file, &key("dofs"), "output")?;
                SparseVector::new(n, idx.into_iter().zip(w))
            }
            (Some(_), Some(_)) => {
                return Err(err(
                    "dof",
                    ConfigProblem::Exclusive {
                        one: "dof = i",
                        other: "dofs = [i, …]",
                    },
                ))
            }
            (None, None) => {
                return Err(err(
                    "dof",
                    ConfigProblem::NeitherGiven {
                        one: "dof = i",
                        other: "dofs = [i, …]",
                    },
                ))
            }
        };
        out.push(Output {
            name: o.name.clone(),
            weights,
        });
    }
    Ok(out)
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
    pub fn setup_error(&self, e: &crate::hb::BuildError) -> ConfigError {
        use crate::hb::BuildError as B;
        use crate::modal::ModalError as M;
        use crate::receptance::ReceptanceError as R;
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
