//! The parameters of the vehicle as the user gives them (`[vehicle.*]`), their defaults (the
//! paper preset) and their validation, with errors that name the key and the allowed range.

use super::error::{VehicleError, VehicleProblem};
use crate::model::fe_body::ModalDataFiles;
use serde::{Deserialize, Serialize};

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
    /// Hertz's law `F = C_H δ^{3/2}`, zero on lift-off ([`crate::model::contact`]): the tangent
    /// spring at the static load stays in the linear model and a nonlinear element per
    /// wheelset carries the difference ([`crate::model::nonlinear::NonlinearKind::Hertz`]).
    /// `C_H` comes from `wheel_radius` by Zhai's formula and `contact_stiffness` is derived as
    /// the tangent `1.5 C_H^{2/3} W^{1/3}` (a value given as well must agree within 1 %).
    #[serde(rename = "hertz_nonlinear")]
    HertzNonlinear,
    /// No contact stiffness: the wheelsets are driven by the force alone (the vehicle then has
    /// rigid-body bounce and pitch).
    None,
}

impl Contact {
    /// True for the contacts that put a spring between the wheelset and the rail (`hertz`,
    /// `hertz_nonlinear`).
    pub fn has_spring(self) -> bool {
        !matches!(self, Contact::None)
    }
}

/// The wheelsets (all alike).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WheelsetParams {
    /// Mass M_w (kg). Default 1 800.
    pub mass: f64,
    /// Wheel–rail contact model. Default hertz.
    pub contact: Contact,
    /// Linearised Hertz stiffness per wheelset (N/m). Default 2.44e9. With
    /// `contact = "hertz_nonlinear"` it is derived from `wheel_radius` (the tangent of Hertz's
    /// law at the axle load) and this value is replaced.
    pub contact_stiffness: f64,
    /// Rolling radius R of the wheels (m), for Zhai's Hertz coefficient under
    /// `contact = "hertz_nonlinear"`. Default 0.46 (a 920 mm CRH3 wheel). Allowed 0.2–0.8 m.
    pub wheel_radius: f64,
}

impl Default for WheelsetParams {
    fn default() -> Self {
        Self {
            mass: 1_800.0,
            contact: Contact::Hertz,
            contact_stiffness: 2.44e9,
            wheel_radius: 0.46,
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
pub use crate::model::track::TrackParams;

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
/// `docs/vehicle-parameters.md`.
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
    /// `[vehicle.validity]`: the limits of the validity flags of every computed point
    /// ([`crate::analysis::validity`]).
    #[serde(default)]
    pub validity: ValidityParams,
    /// Gravitational acceleration g (m/s²). Default 9.81.
    #[serde(default = "default_gravity")]
    pub gravity: f64,
    /// `[vehicle.track]`: the track under the wheels (disabled by default: a rigid rail).
    #[serde(default)]
    pub track: TrackParams,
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
            validity: ValidityParams::default(),
            gravity: default_gravity(),
            track: TrackParams::default(),
        }
    }
}

/// Default [`ValidityParams::truncation_tolerance`]: 1 %.
pub const TRUNCATION_TOLERANCE: f64 = 0.01;

/// `[vehicle.validity]`: the settings of the validity flags
/// ([`crate::analysis::validity`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ValidityParams {
    /// The largest share of the element motion that the harmonics H+1 and H+2 may carry
    /// before a point is flagged `truncation`: the H+2 estimate of the neglected harmonics
    /// ([`crate::harmonic::hb::HbProblem::truncation`]) over the largest dynamic amplitude of
    /// the element coordinates. In (0, 1). Default 0.01 (1 %): below it, a cubic spring's
    /// harmonics H+1, H+2 change the first harmonic by well under 1 % (they enter it only
    /// through the cube, at second order).
    pub truncation_tolerance: f64,
}

impl Default for ValidityParams {
    fn default() -> Self {
        Self {
            truncation_tolerance: TRUNCATION_TOLERANCE,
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

/// Smallest wheel radius (m) that `hertz_nonlinear` takes.
pub const MIN_WHEEL_RADIUS: f64 = 0.2;
/// Largest wheel radius (m) that `hertz_nonlinear` takes.
pub const MAX_WHEEL_RADIUS: f64 = 0.8;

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
        if self.wheelset.contact == Contact::HertzNonlinear {
            let r = self.wheelset.wheel_radius;
            if !(r.is_finite() && (MIN_WHEEL_RADIUS..=MAX_WHEEL_RADIUS).contains(&r)) {
                return Err(VehicleError::new(
                    "wheelset.wheel_radius",
                    VehicleProblem::Implausible {
                        value: r,
                        min: MIN_WHEEL_RADIUS,
                        max: MAX_WHEEL_RADIUS,
                        unit: "m",
                        reason: "railway wheels, the range of Zhai's contact-flexibility fit",
                    },
                ));
            }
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
        self.track.validate(b.length)?;
        let t = self.validity.truncation_tolerance;
        if !(t.is_finite() && t > 0.0 && t < 1.0) {
            return Err(VehicleError::new(
                "validity.truncation_tolerance",
                VehicleProblem::NotInOpen {
                    value: t,
                    min: 0.0,
                    max: 1.0,
                },
            ));
        }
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
