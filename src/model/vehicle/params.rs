//! The parameters of the vehicle as the user gives them (`[vehicle.*]`), their defaults (the
//! paper preset) and their validation, with errors that name the key and the allowed range.

use crate::model::fe_body::ModalDataFiles;
use serde::{Deserialize, Serialize};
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

/// The paper's Table 1: ω_ci/ω_c3 of the first five bending modes of the vehicle system.
pub const TABLE1_RATIOS: [f64; 5] = [0.33, 0.66, 1.0, 1.41, 1.98];

/// A vehicle parameter out of its allowed range.
#[derive(Debug, Error, Clone, PartialEq)]
#[error("{key}: {message}")]
pub struct VehicleError {
    /// Dotted key under `[vehicle]`, such as `primary.omega_s`.
    pub key: String,
    /// What is wrong and the allowed range.
    pub message: String,
}

fn positive(key: &str, v: f64, unit: &str) -> Result<(), VehicleError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(VehicleError {
            key: key.into(),
            message: format!("must be a finite value > 0{}, got {v}", with_unit(unit)),
        })
    }
}

fn non_negative(key: &str, v: f64, unit: &str) -> Result<(), VehicleError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(VehicleError {
            key: key.into(),
            message: format!("must be a finite value ≥ 0{}, got {v}", with_unit(unit)),
        })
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
            return Err(VehicleError {
                key: "body.pivot_half_distance".into(),
                message: format!(
                    "must lie in (0, {half}) m so that the pivots are inside the car body, got {a}"
                ),
            });
        }
        if !(3..=2000).contains(&b.elements) {
            return Err(VehicleError {
                key: "body.elements".into(),
                message: format!("must lie in 3..=2000, got {}", b.elements),
            });
        }
        if let Some(md) = &b.modal_data {
            if b.bending_frequencies.is_some() {
                return Err(VehicleError {
                    key: "body.modal_data".into(),
                    message: "and body.bending_frequencies both describe the car body's modes: \
                              give one of them"
                        .into(),
                });
            }
            if md.loaded.is_none() {
                return Err(VehicleError {
                    key: "body.modal_data".into(),
                    message: "has not been read: load the vehicle through railvib::config, or \
                              fill `loaded` with FeBody::read"
                        .into(),
                });
            }
        }
        if let Some(f) = &b.bending_frequencies {
            if f.is_empty() || f.len() > 20 {
                return Err(VehicleError {
                    key: "body.bending_frequencies".into(),
                    message: format!("must list 1 to 20 frequencies (Hz), got {}", f.len()),
                });
            }
            for (i, &v) in f.iter().enumerate() {
                positive(&format!("body.bending_frequencies[{i}]"), v, "Hz")?;
                if i > 0 && v <= f[i - 1] {
                    return Err(VehicleError {
                        key: "body.bending_frequencies".into(),
                        message: "must be strictly ascending".into(),
                    });
                }
            }
            if f.len() + 2 > 2 * (b.elements + 1) - 2 {
                return Err(VehicleError {
                    key: "body.bending_frequencies".into(),
                    message: format!(
                        "lists {} modes but the beam of {} elements that gives their shapes has only {}",
                        f.len(),
                        b.elements,
                        2 * (b.elements + 1) - 4
                    ),
                });
            }
        }
        positive("bogie.mass", self.bogie.mass, "kg")?;
        positive("bogie.pitch_inertia", self.bogie.pitch_inertia, "kg·m²")?;
        positive("bogie.half_wheelbase", self.bogie.half_wheelbase, "m")?;
        let lw = self.bogie.half_wheelbase;
        if a - lw <= 0.0 || half + a + lw >= b.length {
            return Err(VehicleError {
                key: "bogie.half_wheelbase".into(),
                message: format!("puts a wheelset outside the car body's length (l_w = {lw} m)"),
            });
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
                return Err(VehicleError {
                    key: "primary.blocks".into(),
                    message: format!(
                        "must lie in 1..={MAX_BLOCKS}, got {}: beyond {MAX_BLOCKS} blocks the \
                         chain's first surge frequency changes by less than 2e-6 relative, while \
                         the dense modal solve of the 4·N extra DOFs grows as N³ in time and N² \
                         in memory",
                        p.blocks
                    ),
                });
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
            return Err(VehicleError {
                key: "damping.xi0".into(),
                message: format!("must lie in [0, 1), got {xi}"),
            });
        }
        if xi == 0.0 && self.damping.model == DampingModel::Modal {
            return Err(VehicleError {
                key: "damping.xi0".into(),
                message: "must be > 0 with damping.model = \"modal\": with ξ0 = 0 every mode is \
                          undamped, so the response at each resonance in the range is unbounded \
                          and a frequency-response curve does not exist there (the paper uses \
                          0.001 to 0.003)"
                    .into(),
            });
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
