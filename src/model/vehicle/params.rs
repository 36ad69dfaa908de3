//! The parameters of the vehicle as the user gives them (`[vehicle.*]`), their defaults (the
//! paper preset) and their validation, with errors that name the key and the allowed range.

use crate::model::excitation::ExcitationKind;
use crate::model::fe_body::ModalDataFiles;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use thiserror::Error;

/// The car body: a uniform free–free Euler–Bernoulli beam, or modal data.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BodyParams {
    /// Mass M_c (kg). Default 44 000 (CRH3 trailer, Zeng et al. 2014).
    pub mass: f64,
    /// Length L (m). Default 24.775 (Velaro intermediate car).
    pub length: f64,
    /// Distance from the centre to each secondary-suspension point (m). Default 8.6875.
    pub pivot_half_distance: f64,
    /// Bending stiffness EI (N·m²). Default 5.2771e9: first free–free bending at 10.0 Hz.
    pub bending_stiffness: f64,
    /// Hermite beam elements. Default 20.
    pub elements: usize,
    /// If given, the car body is modal data: its free–free bending frequencies (Hz), with
    /// mode shapes taken from the beam; otherwise the beam itself is assembled.
    pub bending_frequencies: Option<Vec<f64>>,
    /// If given, the car body is FE modal data read from CSV files (`[vehicle.body.modal_data]`,
    /// docs/fe-modal-body.md); the beam keys other than `length`, `pivot_half_distance` and
    /// `mass` are then unused.
    pub modal_data: Option<ModalDataFiles>,
}

impl Default for BodyParams {
    fn default() -> Self {
        Self {
            mass: 44_000.0,
            length: 24.775,
            pivot_half_distance: 8.6875,
            bending_stiffness: 5.2771e9,
            elements: 20,
            bending_frequencies: None,
            modal_data: None,
        }
    }
}

/// The bogies (both alike).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BogieParams {
    /// Mass M_b (kg). Default 3 500.
    pub mass: f64,
    /// Pitch inertia (kg·m²). Default 1 715.
    pub pitch_inertia: f64,
    /// Half wheelbase l_w (m). Default 1.25.
    pub half_wheelbase: f64,
}

impl Default for BogieParams {
    fn default() -> Self {
        Self {
            mass: 3_500.0,
            pitch_inertia: 1_715.0,
            half_wheelbase: 1.25,
        }
    }
}

/// How a wheelset meets the rail.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Contact {
    /// A linearised Hertz spring to rigid ground.
    Hertz,
    /// No contact stiffness: the wheelsets are driven by the force alone (the vehicle then has
    /// rigid-body bounce and pitch).
    None,
}

/// The wheelsets (all alike).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WheelsetParams {
    /// Mass M_w (kg). Default 1 800.
    pub mass: f64,
    /// Wheel–rail contact model. Default hertz.
    pub contact: Contact,
    /// Linearised Hertz stiffness per wheelset (N/m). Default 2.44e9.
    pub contact_stiffness: f64,
}

impl Default for WheelsetParams {
    fn default() -> Self {
        Self {
            mass: 1_800.0,
            contact: Contact::Hertz,
            contact_stiffness: 2.44e9,
        }
    }
}

/// Primary spring model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PrimaryModel {
    /// A massless spring.
    Static,
    /// A chain of N rigid blocks and N+1 springs.
    Dispersed,
}

/// The primary suspension springs (one per wheelset).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PrimaryParams {
    /// `static` or `dispersed` (default).
    pub model: PrimaryModel,
    /// Linear stiffness K_pz per wheelset (N/m). Default 2.4e6.
    pub stiffness: f64,
    /// Blocks N of the dispersed chain. Default 50 (paper §2.2).
    pub blocks: usize,
    /// ω_s = ω̄/ω_c3. Default 0.98 (paper §4.2).
    pub omega_s: f64,
    /// β = K_p3 x0² / (8 K_pz) (paper Eq. 3). Default 5.
    pub beta: f64,
    /// Viscous damping across each spring (N·s/m), used with `damping.model = "physical"`.
    /// Default 2.0e4.
    pub damping: f64,
    /// The coil geometry (`[vehicle.primary.coil]`, see [`crate::model::coil`]); when given it sets
    /// K_pz and the spring mass m_s, replacing `stiffness` and `omega_s`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub coil: Option<crate::model::coil::CoilParams>,
}

impl Default for PrimaryParams {
    fn default() -> Self {
        Self {
            model: PrimaryModel::Dispersed,
            stiffness: 2.4e6,
            blocks: 50,
            omega_s: 0.98,
            beta: 5.0,
            damping: 2.0e4,
            coil: None,
        }
    }
}

/// The secondary suspension (one per bogie).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SecondaryParams {
    /// Stiffness per bogie (N/m). Default 7.0e5.
    pub stiffness: f64,
    /// Viscous damping per bogie (N·s/m), used with `damping.model = "physical"`. Default 4.0e4.
    pub damping: f64,
}

impl Default for SecondaryParams {
    fn default() -> Self {
        Self {
            stiffness: 7.0e5,
            damping: 4.0e4,
        }
    }
}

pub use crate::model::excitation::ExcitationParams;

/// How the vehicle is damped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DampingModel {
    /// Identical modal damping ξ0 on every mode (paper §2.4, §4).
    Modal,
    /// The physical primary and secondary dampers (non-proportional: direct receptance).
    Physical,
}

/// Damping of the vehicle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DampingParams {
    /// `modal` (default) or `physical`.
    pub model: DampingModel,
    /// ξ0, the modal damping ratio of every mode. Default 0.001.
    pub xi0: f64,
}

impl Default for DampingParams {
    fn default() -> Self {
        Self {
            model: DampingModel::Modal,
            xi0: 0.001,
        }
    }
}

fn default_gravity() -> f64 {
    9.81
}

/// Every parameter of the vehicle; the defaults are the CRH3-like set of
/// `vehicle-parameters.md`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleParams {
    /// `[vehicle.body]`: the car body.
    #[serde(default)]
    pub body: BodyParams,
    /// `[vehicle.bogie]`: the two bogies.
    #[serde(default)]
    pub bogie: BogieParams,
    /// `[vehicle.wheelset]`: the four wheelsets and their contact.
    #[serde(default)]
    pub wheelset: WheelsetParams,
    /// `[vehicle.primary]`: the primary suspension springs.
    #[serde(default)]
    pub primary: PrimaryParams,
    /// `[vehicle.secondary]`: the secondary suspension.
    #[serde(default)]
    pub secondary: SecondaryParams,
    /// `[vehicle.excitation]`: what drives the wheelsets (force, track profile or wheel).
    #[serde(default)]
    pub excitation: ExcitationParams,
    /// `[vehicle.damping]`: modal or physical damping.
    #[serde(default)]
    pub damping: DampingParams,
    /// Gravitational acceleration g (m/s²). Default 9.81.
    #[serde(default = "default_gravity")]
    pub gravity: f64,
}

impl Default for VehicleParams {
    fn default() -> Self {
        Self {
            body: BodyParams::default(),
            bogie: BogieParams::default(),
            wheelset: WheelsetParams::default(),
            primary: PrimaryParams::default(),
            secondary: SecondaryParams::default(),
            excitation: ExcitationParams::default(),
            damping: DampingParams::default(),
            gravity: default_gravity(),
        }
    }
}

/// Most blocks of the dispersed primary spring. The chain's first surge frequency differs from
/// the continuous spring's by the factor `2(N+1) sin(π/(2(N+1)))/π ≈ 1 − (π/(2(N+1)))²/6`, which
/// is 1.6e-6 at N = 500; more blocks only make the dense modal solve (4N extra DOFs, O(N³) time
/// and O(N²) memory: 170 s and 4.7 GB at N = 2000) slower.
pub const MAX_BLOCKS: usize = 500;

/// Fewest Hermite elements of the car-body beam (`body.elements`).
pub const MIN_ELEMENTS: usize = 3;

/// Most Hermite elements of the car-body beam (`body.elements`).
pub const MAX_ELEMENTS: usize = 2000;

/// Most free–free bending frequencies of a modal car body (`body.bending_frequencies`).
pub const MAX_BENDING_FREQUENCIES: usize = 20;

/// The paper's Table 1: ω_ci/ω_c3 of the first five bending modes of the vehicle system.
pub const TABLE1_RATIOS: [f64; 5] = [0.33, 0.66, 1.0, 1.41, 1.98];

/// A vehicle parameter out of its allowed range: the key and what is wrong with it.
#[derive(Debug, Error, Clone, PartialEq)]
#[error("{key}: {problem}")]
pub struct VehicleError {
    /// Dotted key under `[vehicle]`, such as `primary.omega_s`.
    pub key: String,
    /// What is wrong and what is allowed, with the numbers.
    pub problem: VehicleProblem,
}

impl VehicleError {
    /// The error for `key`.
    pub fn new(key: impl Into<String>, problem: VehicleProblem) -> Self {
        Self {
            key: key.into(),
            problem,
        }
    }
}

/// What is wrong with a vehicle parameter (or with the modal data it names), with the values
/// involved and what is allowed. Units are those of the key; a `unit` field gives them as
/// text, empty for a dimensionless value.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum VehicleProblem {
    /// A number that must be finite and > 0 was not.
    #[error("must be a finite {quantity} > 0{}, got {value}", with_unit(unit))]
    NotPositive {
        /// The value given (in `unit`).
        value: f64,
        /// What it is (`value`, `wavelength`, `radius`).
        quantity: &'static str,
        /// Its unit (`kg`, `N/m`), or empty when dimensionless.
        unit: &'static str,
    },
    /// A number that must be finite and ≥ 0 was not.
    #[error("must be a finite {quantity} ≥ 0{}, got {value}", with_unit(unit))]
    Negative {
        /// The value given (in `unit`).
        value: f64,
        /// What it is (`value`, `amplitude`).
        quantity: &'static str,
        /// Its unit (`N·s/m`, `mm`), or empty when dimensionless.
        unit: &'static str,
    },
    /// A number that must be finite was not.
    #[error("must be finite ({unit}), got {value}")]
    NotFinite {
        /// The value given (∞ or NaN).
        value: f64,
        /// Its unit (`rad`).
        unit: &'static str,
    },
    /// A number outside the half-open range `[min, max)`.
    #[error("must lie in [{min}, {max}), got {value}")]
    NotInHalfOpen {
        /// The value given.
        value: f64,
        /// Smallest allowed value.
        min: f64,
        /// The bound the value must stay below.
        max: f64,
    },
    /// A count outside the closed range `min..=max`.
    #[error("must lie in {min}..={max}{}, got {value}", with_unit(unit))]
    CountOutOfRange {
        /// The count given.
        value: usize,
        /// Smallest allowed count.
        min: usize,
        /// Largest allowed count.
        max: usize,
        /// What is counted (`coils per wheelset`), or empty.
        unit: &'static str,
    },
    /// An integer (a harmonic order, a wheelset number) outside the closed range `min..=max`.
    #[error("must lie in {min}..={max}, got {value}")]
    OutOfRange {
        /// The value given.
        value: i64,
        /// Smallest allowed value.
        min: i64,
        /// Largest allowed value.
        max: i64,
    },
    /// Blocks of the dispersed primary spring outside `min..=max`.
    #[error(
        "must lie in {min}..={max}, got {value}: beyond {max} blocks the chain's first surge \
         frequency changes by less than 2e-6 relative, while the dense modal solve of the 4·N \
         extra DOFs grows as N³ in time and N² in memory"
    )]
    BlocksOutOfRange {
        /// Blocks N given.
        value: usize,
        /// Fewest allowed.
        min: usize,
        /// Most allowed ([`MAX_BLOCKS`]).
        max: usize,
    },
    /// A list with a number of entries outside `min..=max`.
    #[error("must list {min} to {max} {items}, got {len}")]
    ListLength {
        /// Entries given.
        len: usize,
        /// Fewest allowed.
        min: usize,
        /// Most allowed.
        max: usize,
        /// What the entries are, with their unit (`frequencies (Hz)`, `kinds of coil`).
        items: &'static str,
    },
    /// An empty list that must have an entry.
    #[error("must list at least one {item}")]
    EmptyList {
        /// What an entry is, with what is allowed (`wheelset (1–4)`).
        item: &'static str,
    },
    /// A value listed twice in a list of distinct values.
    #[error("{item} {value} is listed twice")]
    ListedTwice {
        /// What the value is (`order`, `wheelset`).
        item: &'static str,
        /// The value.
        value: i64,
    },
    /// A list of frequencies that is not strictly ascending.
    #[error("must be strictly ascending")]
    NotAscending {
        /// The first entry not above its predecessor (0-based).
        index: usize,
        /// Its value (Hz).
        value: f64,
        /// The predecessor's value (Hz).
        previous: f64,
    },
    /// Two keys that exclude each other were both given.
    #[error("give either {one} or {other}, not both")]
    Exclusive {
        /// The first key (or group of keys).
        one: &'static str,
        /// The second.
        other: &'static str,
    },
    /// `body.modal_data` beside another description of the car body's modes.
    #[error("and {other} both describe the car body's modes: give one of them")]
    BodyModesTwice {
        /// The other key (`body.bending_frequencies`).
        other: &'static str,
    },
    /// `body.modal_data` whose files have not been read into `loaded`.
    #[error(
        "has not been read: load the vehicle through railvib::config, or fill `loaded` with \
         FeBody::read"
    )]
    ModalDataNotRead,
    /// The secondary-suspension pivots outside the car body.
    #[error(
        "must lie in (0, {half_length}) m so that the pivots are inside the car body, got {value}"
    )]
    PivotOutsideBody {
        /// The pivot half-distance given (m).
        value: f64,
        /// Half the car body's length, the bound (m).
        half_length: f64,
    },
    /// A half wheelbase that puts a wheelset beyond an end of the car body.
    #[error("puts a wheelset outside the car body's length (l_w = {half_wheelbase} m)")]
    WheelsetOutsideBody {
        /// The half wheelbase l_w given (m).
        half_wheelbase: f64,
        /// The pivot half-distance a (m): the wheelsets lie at a ± l_w from the centre.
        pivot_half_distance: f64,
        /// The car body's length L (m).
        length: f64,
    },
    /// More bending modes than the beam that gives their shapes has.
    #[error(
        "lists {modes} modes but the beam of {elements} elements that gives their shapes has \
         only {available}"
    )]
    BeamTooCoarse {
        /// Bending frequencies given.
        modes: usize,
        /// Elements of the beam (`body.elements`).
        elements: usize,
        /// Bending modes the beam has, 2·(elements + 1) − 4.
        available: usize,
    },
    /// Modal damping ξ0 = 0: every mode undamped.
    #[error(
        "must be > 0 with damping.model = \"modal\": with ξ0 = 0 every mode is undamped, so the \
         response at each resonance in the range is unbounded and a frequency-response curve \
         does not exist there (the paper uses 0.001 to 0.003)"
    )]
    UndampedModal,
    /// A dispersed spring whose blocks are lighter than the normal floating-point range.
    #[error(
        "gives a block mass m_s/N = {block_mass:e} kg that is below the range of floating point"
    )]
    BlockMassSubnormal {
        /// The mass m_s/N of one block (kg).
        block_mass: f64,
        /// Blocks N.
        blocks: usize,
    },
    /// A quantity derived from the parameters that is not finite and positive (or ≥ 0).
    #[error(
        "gives a derived {quantity} of {value:e}, which is not a finite {} number; bring it \
         closer to the preset's value",
        if *zero_allowed { "non-negative" } else { "positive" }
    )]
    Derived {
        /// What is derived, with its unit (`ω_c3 (rad/s)`).
        quantity: &'static str,
        /// Its value (in that unit).
        value: f64,
        /// True when 0 is allowed.
        zero_allowed: bool,
    },
    /// The assembled matrices do not make a linear system.
    #[error(
        "gives a vehicle whose assembled matrices are unusable ({source}); bring it closer to \
         the preset's value"
    )]
    UnusableMatrices {
        /// Why.
        source: crate::structure::system::SystemError,
    },
    /// The vehicle's modes could not be computed.
    #[error("the vehicle's eigenproblem failed: {source}")]
    Eigenproblem {
        /// Why.
        source: crate::modes::modal::ModalError,
    },
    /// Fewer than three bending modes, so no ω_c3 to normalise by.
    #[error("needs at least three bending modes: frequencies are normalised by the third")]
    TooFewBendingModes {
        /// Bending modes the car body has.
        modes: usize,
    },
    /// An excitation that needs a contact spring with `wheelset.contact = "none"`.
    #[error(
        "kind = \"{}\" needs wheelset.contact = \"hertz\": with contact = \"none\" no contact \
         spring passes the {} into the model; use kind = \"force\" or set wheelset.contact = \
         \"hertz\"",
        kind_name(*kind),
        kind_input(*kind)
    )]
    NeedsContact {
        /// The excitation's kind (track or wheel).
        kind: ExcitationKind,
    },
    /// A track or wheel excitation without harmonics.
    #[error(
        "kind = \"{}\" needs at least one harmonic, such as harmonics = [{{ order = 1, amplitude \
         = 0.1, phase = 0.0 }}] (amplitude in mm)",
        kind_name(*kind)
    )]
    NoHarmonics {
        /// The excitation's kind (track or wheel).
        kind: ExcitationKind,
    },
    /// `[vehicle.primary.coil]` with an incomplete single geometry and no list.
    #[error(
        "give wire_diameter, mean_diameter and active_coils (m, m, –), or a list \
         [[vehicle.primary.coil.coils]]"
    )]
    IncompleteCoil {
        /// How many of the three keys were given.
        given: usize,
    },
    /// A coil whose mean diameter does not exceed its wire diameter.
    #[error(
        "must exceed the wire diameter (spring index C = D/d > 1 for the Wahl factor), got D = \
         {mean_diameter} m, d = {wire_diameter} m"
    )]
    SpringIndex {
        /// Mean coil diameter D (m).
        mean_diameter: f64,
        /// Wire diameter d (m).
        wire_diameter: f64,
    },
    /// A given K_pz that differs from the coils' by more than the tolerance.
    #[error(
        "is {given} N/m, but the coils of [vehicle.primary.coil] give K_pz = Σ count·G d⁴/(8 D³ \
         n_a) = {coils:.6e} N/m ({:.2} % apart; at most {} % allowed): give one of them, or make \
         them agree",
        100.0 * ((given - coils).abs() / coils),
        100.0 * tolerance
    )]
    CoilStiffness {
        /// K_pz given (N/m).
        given: f64,
        /// K_pz of the coils (N/m).
        coils: f64,
        /// Largest relative difference allowed ([`crate::model::coil::STIFFNESS_TOLERANCE`]).
        tolerance: f64,
    },
    /// A modal-data file that cannot be read or parsed as CSV.
    #[error("{}: {error}", path.display())]
    CsvRead {
        /// The file.
        path: PathBuf,
        /// The I/O or CSV parser's error text.
        error: String,
    },
    /// A modal-data path that is not a regular file.
    #[error("{}: not a regular file", path.display())]
    NotAFile {
        /// The path.
        path: PathBuf,
    },
    /// A modal-data file with a header and no rows.
    #[error("{}: has a header but no rows", path.display())]
    NoRows {
        /// The file.
        path: PathBuf,
    },
    /// A cell of a modal-data file that is not a finite number.
    #[error("{} line {line}, column {column}: {text:?} is not a finite number", path.display())]
    NotANumber {
        /// The file.
        path: PathBuf,
        /// The line (1-based).
        line: u64,
        /// The column's header.
        column: String,
        /// The cell's text.
        text: String,
    },
    /// A modes file without the `mode` or `frequency_hz` column.
    #[error(
        "{}: the header must have the columns mode and frequency_hz (and optionally \
         modal_mass_kg), got {}",
        path.display(),
        header.join(",")
    )]
    ModesHeader {
        /// The modes file.
        path: PathBuf,
        /// Its header's columns.
        header: Vec<String>,
    },
    /// A shapes file without the `node` column.
    #[error("{}: the header has no node column", path.display())]
    NoNodeColumn {
        /// The shapes file.
        path: PathBuf,
    },
    /// A mode label listed twice in the modes file.
    #[error("{} line {line}: mode {label} is listed twice", path.display())]
    DuplicateMode {
        /// The modes file.
        path: PathBuf,
        /// The line of the second listing (1-based).
        line: u64,
        /// The mode's label.
        label: String,
    },
    /// A modal mass that is not > 0.
    #[error(
        "{} line {line}: modal_mass_kg of mode {label} must be > 0 kg, got {value}",
        path.display()
    )]
    ModalMassNotPositive {
        /// The modes file.
        path: PathBuf,
        /// The line (1-based).
        line: u64,
        /// The mode's label.
        label: String,
        /// The modal mass given (kg).
        value: f64,
    },
    /// A negative frequency of a mode that is not rigid.
    #[error(
        "{} line {line}: frequency_hz of mode {label} is {value}: a negative frequency is \
         allowed only for a rigid mode (|f| < {rigid_hz} Hz)",
        path.display()
    )]
    NegativeFrequency {
        /// The modes file.
        path: PathBuf,
        /// The line (1-based).
        line: u64,
        /// The mode's label.
        label: String,
        /// The frequency given (Hz).
        value: f64,
        /// The rigid-mode bound ([`crate::model::fe_body::RIGID_HZ`], Hz).
        rigid_hz: f64,
    },
    /// Mode columns of the shapes file that are not those of the modes file.
    #[error(
        "{}: the mode columns do not match the modes of {}: expected {} (one per mode, in its \
         order), got {}",
        shapes.display(),
        modes.display(),
        expected.join(","),
        got.join(",")
    )]
    ModeColumns {
        /// The shapes file.
        shapes: PathBuf,
        /// The modes file.
        modes: PathBuf,
        /// The columns expected, `mode_<label>` in the modes file's order.
        expected: Vec<String>,
        /// The mode columns found.
        got: Vec<String>,
    },
    /// A point's node that is not in the shapes file.
    #[error("names node {node:?}, which is not in the node column of {}", path.display())]
    UnknownNode {
        /// The node named.
        node: String,
        /// The shapes file.
        path: PathBuf,
    },
    /// A point whose `x_m` is not where the vehicle's geometry puts it.
    #[error(
        "node {node:?} is at x_m = {x} m in {}, but body.length and body.pivot_half_distance \
         put the {} at {station} m from the front end",
        path.display(),
        point.replace('_', " ")
    )]
    StationMismatch {
        /// The node.
        node: String,
        /// Its station in the file (m).
        x: f64,
        /// The shapes file.
        path: PathBuf,
        /// The point (`front_pivot`, `rear_pivot`, `centre`).
        point: &'static str,
        /// Its station from the vehicle parameters (m from the front end).
        station: f64,
        /// The largest distance allowed between the two (m):
        /// [`crate::model::fe_body::STATION_TOLERANCE`] × `body.length`.
        tolerance: f64,
    },
    /// Modal data whose rigid modes that move the pivots are not exactly two.
    #[error(
        "{} has {found} rigid mode(s) that move the pivots vertically; the vertical car body \
         needs exactly two, bounce and pitch (|frequency_hz| < {rigid_hz})",
        path.display()
    )]
    RigidModeCount {
        /// The modes file.
        path: PathBuf,
        /// Rigid modes found that move the pivots.
        found: usize,
        /// The rigid-mode bound ([`crate::model::fe_body::RIGID_HZ`], Hz).
        rigid_hz: f64,
    },
    /// A `body.mass` that differs from the mass of the rigid bounce mode.
    #[error(
        "is {given} kg, but the rigid bounce mode of {} implies a car-body mass of \
         {implied:.6e} kg (1/ψ², ψ its mass-normalised displacement); they must agree within \
         {} %: set body.mass = {implied:.6e}",
        path.display(),
        tolerance * 100.0
    )]
    BodyMass {
        /// `body.mass` given (kg).
        given: f64,
        /// The mass implied by the modal data (kg).
        implied: f64,
        /// The modes file.
        path: PathBuf,
        /// Largest relative difference allowed ([`crate::model::fe_body::MASS_TOLERANCE`]).
        tolerance: f64,
    },
}

/// The name of an excitation kind in the configuration.
fn kind_name(kind: ExcitationKind) -> &'static str {
    match kind {
        ExcitationKind::Force => "force",
        ExcitationKind::Track => "track",
        ExcitationKind::Wheel => "wheel",
    }
}

/// What an excitation kind passes through the contact spring.
fn kind_input(kind: ExcitationKind) -> &'static str {
    match kind {
        ExcitationKind::Track => "rail profile",
        _ => "wheel's out-of-roundness",
    }
}

fn positive(key: &str, v: f64, unit: &'static str) -> Result<(), VehicleError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(VehicleError::new(
            key,
            VehicleProblem::NotPositive {
                value: v,
                quantity: "value",
                unit,
            },
        ))
    }
}

fn non_negative(key: &str, v: f64, unit: &'static str) -> Result<(), VehicleError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(VehicleError::new(
            key,
            VehicleProblem::Negative {
                value: v,
                quantity: "value",
                unit,
            },
        ))
    }
}

impl VehicleParams {
    /// The `paper` preset: the assumptions under which the paper's §4 results are reproduced
    /// (see `docs/paper-reproduction.md`), on top of the CRH3-like values.
    pub fn paper() -> Self {
        let mut p = Self::default();
        p.body.pivot_half_distance = PAPER_PIVOT_HALF_DISTANCE;
        p.body.bending_frequencies = Some(PAPER_BENDING_HZ.to_vec());
        p.wheelset.contact = Contact::None;
        p
    }

    /// Checks every value; the error names the key and the allowed range.
    pub fn validate(&self) -> Result<(), VehicleError> {
        let b = &self.body;
        positive("body.mass", b.mass, "kg")?;
        positive("body.length", b.length, "m")?;
        positive("body.bending_stiffness", b.bending_stiffness, "N·m²")?;
        let half = b.length / 2.0;
        let a = b.pivot_half_distance;
        if !(a.is_finite() && a > 0.0 && a < half) {
            return Err(VehicleError::new(
                "body.pivot_half_distance",
                VehicleProblem::PivotOutsideBody {
                    value: a,
                    half_length: half,
                },
            ));
        }
        if !(MIN_ELEMENTS..=MAX_ELEMENTS).contains(&b.elements) {
            return Err(VehicleError::new(
                "body.elements",
                VehicleProblem::CountOutOfRange {
                    value: b.elements,
                    min: MIN_ELEMENTS,
                    max: MAX_ELEMENTS,
                    unit: "",
                },
            ));
        }
        if let Some(md) = &b.modal_data {
            if b.bending_frequencies.is_some() {
                return Err(VehicleError::new(
                    "body.modal_data",
                    VehicleProblem::BodyModesTwice {
                        other: "body.bending_frequencies",
                    },
                ));
            }
            if md.loaded.is_none() {
                return Err(VehicleError::new(
                    "body.modal_data",
                    VehicleProblem::ModalDataNotRead,
                ));
            }
        }
        if let Some(f) = &b.bending_frequencies {
            if f.is_empty() || f.len() > MAX_BENDING_FREQUENCIES {
                return Err(VehicleError::new(
                    "body.bending_frequencies",
                    VehicleProblem::ListLength {
                        len: f.len(),
                        min: 1,
                        max: MAX_BENDING_FREQUENCIES,
                        items: "frequencies (Hz)",
                    },
                ));
            }
            for (i, &v) in f.iter().enumerate() {
                positive(&format!("body.bending_frequencies[{i}]"), v, "Hz")?;
                if i > 0 && v <= f[i - 1] {
                    return Err(VehicleError::new(
                        "body.bending_frequencies",
                        VehicleProblem::NotAscending {
                            index: i,
                            value: v,
                            previous: f[i - 1],
                        },
                    ));
                }
            }
            if f.len() + 2 > 2 * (b.elements + 1) - 2 {
                return Err(VehicleError::new(
                    "body.bending_frequencies",
                    VehicleProblem::BeamTooCoarse {
                        modes: f.len(),
                        elements: b.elements,
                        available: 2 * (b.elements + 1) - 4,
                    },
                ));
            }
        }
        positive("bogie.mass", self.bogie.mass, "kg")?;
        positive("bogie.pitch_inertia", self.bogie.pitch_inertia, "kg·m²")?;
        positive("bogie.half_wheelbase", self.bogie.half_wheelbase, "m")?;
        let lw = self.bogie.half_wheelbase;
        if a - lw <= 0.0 || half + a + lw >= b.length {
            return Err(VehicleError::new(
                "bogie.half_wheelbase",
                VehicleProblem::WheelsetOutsideBody {
                    half_wheelbase: lw,
                    pivot_half_distance: a,
                    length: b.length,
                },
            ));
        }
        positive("wheelset.mass", self.wheelset.mass, "kg")?;
        if self.wheelset.contact == Contact::Hertz {
            positive(
                "wheelset.contact_stiffness",
                self.wheelset.contact_stiffness,
                "N/m",
            )?;
        }
        let p = &self.primary;
        positive("primary.stiffness", p.stiffness, "N/m")?;
        if p.model == PrimaryModel::Dispersed {
            if !(1..=MAX_BLOCKS).contains(&p.blocks) {
                return Err(VehicleError::new(
                    "primary.blocks",
                    VehicleProblem::BlocksOutOfRange {
                        value: p.blocks,
                        min: 1,
                        max: MAX_BLOCKS,
                    },
                ));
            }
            positive("primary.omega_s", p.omega_s, "")?;
        }
        non_negative("primary.beta", p.beta, "")?;
        non_negative("primary.damping", p.damping, "N·s/m")?;
        positive("secondary.stiffness", self.secondary.stiffness, "N/m")?;
        non_negative("secondary.damping", self.secondary.damping, "N·s/m")?;
        self.excitation
            .validate(self.wheelset.contact == Contact::None)?;
        let xi = self.damping.xi0;
        if !(xi.is_finite() && (0.0..1.0).contains(&xi)) {
            return Err(VehicleError::new(
                "damping.xi0",
                VehicleProblem::NotInHalfOpen {
                    value: xi,
                    min: 0.0,
                    max: 1.0,
                },
            ));
        }
        if xi == 0.0 && self.damping.model == DampingModel::Modal {
            return Err(VehicleError::new(
                "damping.xi0",
                VehicleProblem::UndampedModal,
            ));
        }
        positive("gravity", self.gravity, "m/s²")?;
        Ok(())
    }
}

/// Pivot half-distance of the paper preset (m): the node of the second free–free bending mode
/// of the 24.775 m uniform beam, (0.5 − 0.1321)·L (paper §4.1: "the car-body rests on the
/// secondary suspension located exactly at the node of the second bending mode").
pub const PAPER_PIVOT_HALF_DISTANCE: f64 = 9.115;

/// Free–free bending frequencies of the paper preset's car body (Hz): Table 1 × 54.05 Hz, the
/// B3 of the CRH3-like vehicle system, so that frequencies stay comparable between presets.
pub const PAPER_BENDING_HZ: [f64; 5] = [17.8365, 35.673, 54.05, 76.2105, 107.019];

/// ` unit`, or nothing for a dimensionless value.
fn with_unit(unit: &str) -> String {
    if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The validation errors carry the value given and the bounds, as numbers.
    #[test]
    fn problems_carry_their_numbers() {
        let d = VehicleParams::default();
        let refused = |f: &dyn Fn(&mut VehicleParams)| {
            let mut p = d.clone();
            f(&mut p);
            p.validate().expect_err("the parameters are refused")
        };

        let e = refused(&|p| p.body.elements = MAX_ELEMENTS + 1);
        assert_eq!(e.key, "body.elements");
        assert_eq!(
            e.problem,
            VehicleProblem::CountOutOfRange {
                value: MAX_ELEMENTS + 1,
                min: MIN_ELEMENTS,
                max: MAX_ELEMENTS,
                unit: "",
            }
        );

        let e = refused(&|p| p.primary.blocks = MAX_BLOCKS + 1);
        assert_eq!(e.key, "primary.blocks");
        assert_eq!(
            e.problem,
            VehicleProblem::BlocksOutOfRange {
                value: MAX_BLOCKS + 1,
                min: 1, // a chain has at least one block
                max: MAX_BLOCKS,
            }
        );
        assert!(
            e.to_string().starts_with(&format!(
                "primary.blocks: must lie in 1..={MAX_BLOCKS}, got {}: beyond {MAX_BLOCKS} blocks",
                MAX_BLOCKS + 1
            )),
            "{e}"
        );

        // A pivot at the end of the default car body: the bound is half its length.
        let e = refused(&|p| p.body.pivot_half_distance = d.body.length);
        assert_eq!(
            e.problem,
            VehicleProblem::PivotOutsideBody {
                value: d.body.length,
                half_length: d.body.length / 2.0,
            }
        );

        let e = refused(&|p| p.body.mass = -d.body.mass);
        assert_eq!(e.key, "body.mass");
        assert_eq!(
            e.problem,
            VehicleProblem::NotPositive {
                value: -d.body.mass,
                quantity: "value",
                unit: "kg",
            }
        );

        // A half wheelbase as long as the default pivot half-distance puts the inner
        // wheelsets at the car body's centre (a − l_w = 0).
        let e = refused(&|p| p.bogie.half_wheelbase = d.body.pivot_half_distance);
        assert_eq!(
            e.problem,
            VehicleProblem::WheelsetOutsideBody {
                half_wheelbase: d.body.pivot_half_distance,
                pivot_half_distance: d.body.pivot_half_distance,
                length: d.body.length,
            }
        );
    }
}
