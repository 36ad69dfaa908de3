//! The errors of a configuration: the file and the key ([`ConfigError`]), what is wrong with
//! the values involved ([`ConfigProblem`]), and the errors of overrides and matrix files.

use crate::limits::ReadError;
use crate::model::vehicle::VehicleError;
use crate::structure::system::SystemError;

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
    #[error("must be a finite {quantity} > 0 {unit}, got {value}", value = crate::limits::Sig(*value))]
    NotPositive {
        /// The value given.
        value: f64,
        /// What it is (`frequency`).
        quantity: &'static str,
        /// Its unit (`rad/s`).
        unit: &'static str,
    },
    /// A number that must be ≥ 0 was negative.
    #[error("must be ≥ 0 {unit}, got {value}", value = crate::limits::Sig(*value))]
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
    #[error("{what} must be a finite number, got {value}", value = crate::limits::Sig(*value))]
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
    Mtx(#[from] crate::structure::mtx::MtxError),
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
    #[error("{}", .0.problem)]
    Vehicle(VehicleError),
    /// The model of a valid file cannot be turned into a harmonic-balance problem.
    #[error(transparent)]
    Setup(crate::harmonic::hb::BuildError),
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
