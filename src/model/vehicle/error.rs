//! The errors of the vehicle's parameters: [`VehicleError`] names the key, [`VehicleProblem`]
//! says what is wrong with the values involved and what is allowed.

use crate::limits::Sig;
use crate::model::excitation::ExcitationKind;
use std::path::PathBuf;
use thiserror::Error;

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
    /// A number outside the range the model can represent, with why that range.
    #[error(
        "must lie in [{}, {}]{} ({reason}), got {}",
        Sig(*min),
        Sig(*max),
        with_unit(unit),
        Sig(*value)
    )]
    Implausible {
        /// The value given (in `unit`).
        value: f64,
        /// Smallest value the model represents.
        min: f64,
        /// Largest value the model represents.
        max: f64,
        /// Its unit, or empty.
        unit: &'static str,
        /// Where the range comes from.
        reason: &'static str,
    },
    /// A number that must be finite and > 0 was not.
    #[error("must be a finite {quantity} > 0{}, got {}", with_unit(unit), Sig(*value))]
    NotPositive {
        /// The value given (in `unit`).
        value: f64,
        /// What it is (`value`, `wavelength`, `radius`).
        quantity: &'static str,
        /// Its unit (`kg`, `N/m`), or empty when dimensionless.
        unit: &'static str,
    },
    /// A number that must be finite and ≥ 0 was not.
    #[error("must be a finite {quantity} ≥ 0{}, got {}", with_unit(unit), Sig(*value))]
    Negative {
        /// The value given (in `unit`).
        value: f64,
        /// What it is (`value`, `amplitude`).
        quantity: &'static str,
        /// Its unit (`N·s/m`, `mm`), or empty when dimensionless.
        unit: &'static str,
    },
    /// A number that must be finite was not.
    #[error("must be finite ({unit}), got {}", Sig(*value))]
    NotFinite {
        /// The value given (∞ or NaN).
        value: f64,
        /// Its unit (`rad`).
        unit: &'static str,
    },
    /// A number outside the half-open range `[min, max)`.
    #[error("must lie in [{min}, {max}), got {value}", min = crate::limits::Sig(*min), max = crate::limits::Sig(*max), value = crate::limits::Sig(*value))]
    NotInHalfOpen {
        /// The value given.
        value: f64,
        /// Smallest allowed value.
        min: f64,
        /// The bound the value must stay below.
        max: f64,
    },
    /// A number outside the open range `(min, max)`.
    #[error("must lie in ({min}, {max}), got {value}", min = crate::limits::Sig(*min), max = crate::limits::Sig(*max), value = crate::limits::Sig(*value))]
    NotInOpen {
        /// The value given.
        value: f64,
        /// The bound the value must stay above.
        min: f64,
        /// The bound the value must stay below.
        max: f64,
    },
    /// A coil's free length that does not leave room for its static compression above its
    /// solid length.
    #[error("must exceed the solid length (n_a + 2)·d = {solid_length} m plus the static \
         compression x0 = {static_compression} m, got {value} m", solid_length = crate::limits::Sig(*solid_length), static_compression = crate::limits::Sig(*static_compression), value = crate::limits::Sig(*value))]
    CoilTooShort {
        /// The free length given (m).
        value: f64,
        /// The solid length (n_a + 2)·d (m).
        solid_length: f64,
        /// The static compression x0 of the primary spring (m).
        static_compression: f64,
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
        /// Most allowed ([`MAX_BLOCKS`](super::MAX_BLOCKS)).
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
    #[error("must lie in (0, {half_length}) m so that the pivots are inside the car body, got {value}", half_length = crate::limits::Sig(*half_length), value = crate::limits::Sig(*value))]
    PivotOutsideBody {
        /// The pivot half-distance given (m).
        value: f64,
        /// Half the car body's length, the bound (m).
        half_length: f64,
    },
    /// A half wheelbase that puts a wheelset beyond an end of the car body.
    #[error("puts a wheelset outside the car body's length (l_w = {half_wheelbase} m)", half_wheelbase = crate::limits::Sig(*half_wheelbase))]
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
    #[error("gives a block mass m_s/N = {block_mass} kg that is below the range of floating point", block_mass = crate::limits::Sig(*block_mass))]
    BlockMassSubnormal {
        /// The mass m_s/N of one block (kg).
        block_mass: f64,
        /// Blocks N.
        blocks: usize,
    },
    /// A quantity derived from the parameters that is not finite and positive (or ≥ 0).
    #[error("gives a derived {quantity} of {value}, which is not a finite {} number; bring it \
         closer to the preset's value",
        if *zero_allowed { "non-negative" } else { "positive" }, value = crate::limits::Sig(*value))]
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
    /// The moving-load receptance asked for on a coupled track, which the coupling (a
    /// receptance of ω alone, at a fixed speed) does not take yet.
    #[error(
        "the moving-load receptance depends on the running speed, which changes along a curve; \
         the vehicle couples to the stationary receptance only: set moving = false"
    )]
    MovingNotCoupled,
    /// A flexible track under wheelsets that have no contact spring.
    #[error(
        "a flexible track needs the contact spring it couples through: set contact = \"hertz\" \
         (with contact_stiffness > 0, N/m)"
    )]
    TrackNeedsContact,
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
    #[error("must exceed the wire diameter (spring index C = D/d > 1 for the Wahl factor), got D = \
         {mean_diameter} m, d = {wire_diameter} m", mean_diameter = crate::limits::Sig(*mean_diameter), wire_diameter = crate::limits::Sig(*wire_diameter))]
    SpringIndex {
        /// Mean coil diameter D (m).
        mean_diameter: f64,
        /// Wire diameter d (m).
        wire_diameter: f64,
    },
    /// A given K_pz that differs from the coils' by more than the tolerance.
    #[error("is {given} N/m, but the coils of [vehicle.primary.coil] give K_pz = Σ count·G d⁴/(8 D³ \
         n_a) = {coils} N/m ({:.2} % apart; at most {} % allowed): give one of them, or make \
         them agree",
        100.0 * ((given - coils).abs() / coils),
        100.0 * tolerance, given = crate::limits::Sig(*given), coils = crate::limits::Sig(*coils))]
    CoilStiffness {
        /// K_pz given (N/m).
        given: f64,
        /// K_pz of the coils (N/m).
        coils: f64,
        /// Largest relative difference allowed ([`crate::model::coil::STIFFNESS_TOLERANCE`]).
        tolerance: f64,
    },
    /// A rail-seat spacing as long as the car or longer.
    #[error("must be shorter than the car ({car_length} m, body.length), got {value} m: rail seats \
         are spaced well under a metre on every track", car_length = crate::limits::Sig(*car_length), value = crate::limits::Sig(*value))]
    SpacingBeyondCar {
        /// The spacing given (m).
        value: f64,
        /// The car body's length (m).
        car_length: f64,
    },
    /// `track.foundation` names a foundation whose section is missing.
    #[error(
        "is needed with track.foundation = \"{foundation}\": give [vehicle.track.{foundation}] \
         with {keys}"
    )]
    FoundationWithoutParameters {
        /// The foundation (`slab` or `ballast`).
        foundation: &'static str,
        /// The keys the section must give, with their units.
        keys: &'static str,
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
    #[error("{} line {line}: modal_mass_kg of mode {label} must be > 0 kg, got {value}",
        path.display(), value = crate::limits::Sig(*value))]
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
    #[error("{} line {line}: frequency_hz of mode {label} is {value}: a negative frequency is \
         allowed only for a rigid mode (|f| < {rigid_hz} Hz)",
        path.display(), value = crate::limits::Sig(*value), rigid_hz = crate::limits::Sig(*rigid_hz))]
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
    #[error("node {node:?} is at x_m = {x} m in {}, but body.length and body.pivot_half_distance \
         put the {} at {station} m from the front end",
        path.display(),
        point.replace('_', " "), x = crate::limits::Sig(*x), station = crate::limits::Sig(*station))]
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
    #[error("{} has {found} rigid mode(s) that move the pivots vertically; the vertical car body \
         needs exactly two, bounce and pitch (|frequency_hz| < {rigid_hz})",
        path.display(), rigid_hz = crate::limits::Sig(*rigid_hz))]
    RigidModeCount {
        /// The modes file.
        path: PathBuf,
        /// Rigid modes found that move the pivots.
        found: usize,
        /// The rigid-mode bound ([`crate::model::fe_body::RIGID_HZ`], Hz).
        rigid_hz: f64,
    },
    /// A `body.mass` that differs from the mass of the rigid bounce mode.
    #[error("is {given} kg, but the rigid bounce mode of {} implies a car-body mass of \
         {implied} kg (1/ψ², ψ its mass-normalised displacement); they must agree within \
         {} %: set body.mass = {implied}",
        path.display(),
        tolerance * 100.0, given = crate::limits::Sig(*given), implied = crate::limits::Sig(*implied))]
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

/// ` unit`, or nothing for a dimensionless value.
fn with_unit(unit: &str) -> String {
    if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    }
}
