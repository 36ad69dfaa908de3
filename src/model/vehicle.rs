//! The high-speed vehicle of the paper's §2 (DESIGN.md §2): a flexible car body, two bogies
//! (bounce, pitch), four wheelsets (bounce) on the wheel–rail contact, secondary suspensions
//! (spring + damper) and primary springs that are either massless (`static`) or chains of `N`
//! rigid blocks (`dispersed`), with the cubic hardening as two nonlinear elements per spring.
//!
//! Coordinates: x runs along the car body from its front end (m); every displacement is
//! vertical, upwards (m); pitch angles are slopes `dz/dx` (rad). DOFs, in order: the car body
//! (beam nodes `(w, θ)`, or modal coordinates when it is given as modal data), bogie 1 `(z, φ)`,
//! bogie 2 `(z, φ)`, wheelsets 1–4, then the blocks of springs 1–4 from the wheelset up.
//! Bogie 1 and wheelsets 1, 2 are at the front; wheelset 1 is at `x_b1 − l_w`.
//!
//! The user gives the paper's dimensionless parameters: `omega_s` = ω̄/ω_c3 (the first surge
//! frequency of the fixed–fixed chain over the third vehicle bending frequency), `beta` =
//! K_p3 x0²/(8 K_pz) (Eq. 3), `alpha` = P/W and `xi0`. The builder derives
//! - ω_c3 from the static-spring vehicle (the mode with the most kinetic energy in the third
//!   free–free bending shape of the car body), so that it does not depend on the spring mass;
//! - `m_s = N (N+1) K_pz [2 sin(π/(2(N+1))) / ω̄]²`, from ω̄ = 2 √(K_pzn/m_sn) sin(π/(2(N+1)));
//! - `x0 = (M_c/4 + M_b/2 + m_s/2) g / K_pz`, the static compression of one primary spring;
//! - `W = (M_c/4 + M_b/2 + M_w + m_s) g`, the axle load, and `P = α W`;
//! - `K_p3 = 8 β K_pz / x0²`.

use super::beam::Beam;
use super::{Model, Output};
use crate::model::nonlinear::{NonlinearElement, NonlinearKind};
use crate::modes::modal::{ModalBasis, ModeSelection};
use crate::structure::system::{Damping, LinearSystem, ModalDamping, SparseVector};
use faer::Mat;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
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
    pub modal_data: Option<super::fe_body::ModalDataFiles>,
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
    /// The coil geometry (`[vehicle.primary.coil]`, see [`super::coil`]); when given it sets
    /// K_pz and the spring mass m_s, replacing `stiffness` and `omega_s`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub coil: Option<super::coil::CoilParams>,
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

pub use super::excitation::ExcitationParams;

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

/// Quantities the builder derives from the dimensionless parameters.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Derived {
    /// ω_c3, the third bending frequency of the (static-spring) vehicle system (rad/s).
    pub omega_c3: f64,
    /// ω̄ = ω_s ω_c3, the first surge frequency of the fixed–fixed chain (rad/s); zero for the
    /// static spring.
    pub omega_bar: f64,
    /// m_s, the mass of one primary spring (kg); zero for the static spring.
    pub spring_mass: f64,
    /// π √(K_pz/m_s), the continuous spring's first surge frequency (rad/s); zero for static.
    pub continuous_surge: f64,
    /// x0, the static compression of one primary spring (m).
    pub x0: f64,
    /// W, the axle load (N).
    pub axle_load: f64,
    /// P = α W, the excitation amplitude per wheelset (N).
    pub amplitude: f64,
    /// K_p3 = 8 β K_pz / x0² (N/m³).
    pub cubic: f64,
    /// The coils of one wheelset, when their geometry is given.
    pub coil: Option<super::coil::CoilSet>,
}

/// How the car body is represented.
#[derive(Debug, Clone)]
pub enum BodyModel {
    /// The beam's nodal DOFs.
    Beam(Beam),
    /// Modal coordinates `[bounce, pitch, B1, …]`; `shapes` holds the mass-normalised beam mode
    /// shapes that give the displacement at a point.
    Modal {
        /// The beam the mode shapes come from.
        beam: Beam,
        /// Mass-normalised beam mode shapes `[bounce, pitch, B1, …]`, beam DOFs × modes.
        shapes: Mat<f64>,
        /// Free–free bending frequencies ω of B1, B2, … (rad/s, from the Hz given).
        frequencies: Vec<f64>,
    },
    /// Modal coordinates `[bounce, pitch, elastic…]` of FE modal data, known at the pivots and
    /// the centre only.
    Fe(super::fe_body::FeBody),
}

/// The points where the vehicle attaches to the car body or observes it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BodyPoint {
    /// The front secondary-suspension point (pivot) of the car body.
    FrontPivot,
    /// The rear secondary-suspension point (pivot) of the car body.
    RearPivot,
    /// The car body's mid-length point.
    Centre,
}

impl BodyModel {
    /// Weights `(body DOF, w)` such that the car body's deflection at station `x` (m from the
    /// front end) is `Σ w·u_DOF`; `None` for FE modal data, which is known only at its points.
    pub fn point_weights(&self, x: f64) -> Option<Vec<(usize, f64)>> {
        match self {
            BodyModel::Beam(beam) => Some(beam.deflection_weights(x)),
            BodyModel::Modal { beam, shapes, .. } => {
                let w = beam.deflection_weights(x);
                Some(
                    (0..shapes.ncols())
                        .map(|j| (j, w.iter().map(|&(d, c)| c * shapes[(d, j)]).sum::<f64>()))
                        .collect(),
                )
            }
            BodyModel::Fe(_) => None,
        }
    }

    /// The weights of the deflection at `point`, which lies at station `x` (m).
    pub fn weights_at(&self, point: BodyPoint, x: f64) -> Vec<(usize, f64)> {
        match self {
            BodyModel::Fe(fe) => fe.point_weights(point as usize),
            _ => self
                .point_weights(x)
                .expect("a beam body is known everywhere"),
        }
    }
}

/// Where the parts of the vehicle sit in the DOF vector.
#[derive(Debug, Clone)]
pub struct DofMap {
    /// Number of car-body DOFs (first in the vector).
    pub body: usize,
    /// `[z, φ]` of bogies 1 and 2.
    pub bogie: [[usize; 2]; 2],
    /// Wheelsets 1–4.
    pub wheelset: [usize; 4],
    /// First block of each spring (none for the static spring).
    pub spring_start: [usize; 4],
    /// Blocks per spring (0 for the static spring).
    pub blocks: usize,
    /// Total DOFs.
    pub total: usize,
}

/// A built vehicle: the solver's model plus everything needed to interpret it.
#[derive(Debug, Clone)]
pub struct Vehicle {
    /// The parameters it was built from, as validated.
    pub params: VehicleParams,
    /// The solver's model: structure, nonlinear elements, loads and outputs.
    pub model: Model,
    /// Quantities derived from the parameters (x0, m_s, K_p3, ω_c3, …).
    pub derived: Derived,
    /// Where each part sits in the DOF vector.
    pub dofs: DofMap,
    /// How the car body is represented.
    pub body: BodyModel,
    /// Car-body free–free mode shapes over the body DOFs, mass-normalised:
    /// `[bounce, pitch, B1, B2, …]` (for the modal body these are unit vectors).
    pub body_modes: Mat<f64>,
    /// Mass matrix of the car body alone (for energy shares).
    pub body_mass: Mat<f64>,
}

/// Longitudinal stations of the vehicle (m from the front end).
struct Stations {
    pivots: [f64; 2],
    centroid: f64,
}

fn stations(p: &VehicleParams) -> Stations {
    let c = p.body.length / 2.0;
    let a = p.body.pivot_half_distance;
    Stations {
        pivots: [c - a, c + a],
        centroid: c,
    }
}

/// Free–free beam modes over the beam DOFs: explicit rigid bounce and pitch about the centre,
/// then the bending modes, all mass-normalised. Returns (shapes, bending ω in rad/s).
fn beam_modes(beam: &Beam) -> (Mat<f64>, Vec<f64>) {
    let (k, m) = beam.matrices();
    let n = beam.dofs();
    let sys = LinearSystem::new(m.clone(), k, Damping::None).expect("a beam's matrices are valid");
    let modes = ModalBasis::new(&sys, ModeSelection::All).expect("a beam's eigenproblem solves");
    let c = beam.length() / 2.0;
    let mut rigid = Mat::<f64>::zeros(n, 2);
    for (i, &x) in beam.nodes.iter().enumerate() {
        rigid[(2 * i, 0)] = 1.0;
        rigid[(2 * i, 1)] = x - c;
        rigid[(2 * i + 1, 1)] = 1.0;
    }
    for j in 0..2 {
        let col = rigid.col(j).to_owned();
        let mm = (col.transpose() * &m * &col).sqrt();
        for i in 0..n {
            rigid[(i, j)] /= mm;
        }
    }
    let mut shapes = Mat::<f64>::zeros(n, n);
    for i in 0..n {
        shapes[(i, 0)] = rigid[(i, 0)];
        shapes[(i, 1)] = rigid[(i, 1)];
    }
    let nb = n - modes.rigid;
    for j in 0..nb {
        // Fix the sign: positive deflection at the front end.
        let s = if modes.shapes[(0, modes.rigid + j)] < 0.0 {
            -1.0
        } else {
            1.0
        };
        for i in 0..n {
            shapes[(i, 2 + j)] = s * modes.shapes[(i, modes.rigid + j)];
        }
    }
    (shapes, modes.omega[modes.rigid..].to_vec())
}

/// The first surge frequency of the fixed–fixed chain: `2 √(K_pzn/m_sn) sin(π/(2(N+1)))`.
pub fn chain_surge_frequency(kpz: f64, spring_mass: f64, blocks: usize) -> f64 {
    let n = blocks as f64;
    2.0 * ((n + 1.0) * kpz / (spring_mass / n)).sqrt() * (PI / (2.0 * (n + 1.0))).sin()
}

/// The spring mass that puts the chain's first surge frequency at `omega_bar`.
pub fn spring_mass_for(kpz: f64, omega_bar: f64, blocks: usize) -> f64 {
    let n = blocks as f64;
    n * (n + 1.0) * kpz * (2.0 * (PI / (2.0 * (n + 1.0))).sin() / omega_bar).powi(2)
}

/// Linear-system assembly of the vehicle with a given spring mass (no nonlinear elements).
struct Assembly {
    mass: Mat<f64>,
    stiffness: Mat<f64>,
    damping: Mat<f64>,
    dofs: DofMap,
    body: BodyModel,
    body_modes: Mat<f64>,
    body_mass: Mat<f64>,
    /// Weights of the car-body deflection at the centroid.
    centroid_w: Vec<(usize, f64)>,
}

fn add_spring(k: &mut Mat<f64>, b: &[(usize, f64)], stiffness: f64) {
    for &(i, wi) in b {
        for &(j, wj) in b {
            k[(i, j)] += stiffness * wi * wj;
        }
    }
}

fn assemble(p: &VehicleParams, model: PrimaryModel, spring_mass: f64) -> Assembly {
    let st = stations(p);
    let b = &p.body;
    let beam = Beam::with_stations(
        b.length,
        b.elements,
        &st.pivots,
        b.bending_stiffness,
        b.mass / b.length,
    );
    let (beam_k, beam_m) = beam.matrices();
    let (beam_shapes, _) = beam_modes(&beam);
    let fe = b.modal_data.as_ref().and_then(|md| md.loaded.clone());
    // The car body's own DOFs and matrices.
    let (body, body_k, body_m, body_modes) = match (&b.bending_frequencies, fe) {
        (_, Some(fe)) => {
            let nm = fe.modes();
            let k = Mat::from_fn(
                nm,
                nm,
                |i, j| if i == j { fe.omega[i].powi(2) } else { 0.0 },
            );
            (
                BodyModel::Fe(fe),
                k,
                Mat::<f64>::identity(nm, nm),
                Mat::<f64>::identity(nm, nm),
            )
        }
        (None, None) => (BodyModel::Beam(beam.clone()), beam_k, beam_m, beam_shapes),
        (Some(freqs), None) => {
            let nm = 2 + freqs.len();
            let shapes = beam_shapes.subcols(0, nm).to_owned();
            let omegas: Vec<f64> = freqs.iter().map(|f| 2.0 * PI * f).collect();
            let k = Mat::from_fn(nm, nm, |i, j| {
                if i == j && i >= 2 {
                    omegas[i - 2].powi(2)
                } else {
                    0.0
                }
            });
            let body = BodyModel::Modal {
                beam: beam.clone(),
                shapes,
                frequencies: omegas,
            };
            (
                body,
                k,
                Mat::<f64>::identity(nm, nm),
                Mat::<f64>::identity(nm, nm),
            )
        }
    };
    let nbody = body_k.nrows();
    let blocks = if model == PrimaryModel::Dispersed {
        p.primary.blocks
    } else {
        0
    };
    let bogie = [[nbody, nbody + 1], [nbody + 2, nbody + 3]];
    let wheelset = [nbody + 4, nbody + 5, nbody + 6, nbody + 7];
    let first_block = nbody + 8;
    let spring_start = [0, 1, 2, 3].map(|s| first_block + s * blocks);
    let total = first_block + 4 * blocks;
    let dofs = DofMap {
        body: nbody,
        bogie,
        wheelset,
        spring_start,
        blocks,
        total,
    };
    let mut m = Mat::<f64>::zeros(total, total);
    let mut k = Mat::<f64>::zeros(total, total);
    let mut c = Mat::<f64>::zeros(total, total);
    for i in 0..nbody {
        for j in 0..nbody {
            m[(i, j)] = body_m[(i, j)];
            k[(i, j)] = body_k[(i, j)];
        }
    }
    for g in 0..2 {
        m[(bogie[g][0], bogie[g][0])] = p.bogie.mass;
        m[(bogie[g][1], bogie[g][1])] = p.bogie.pitch_inertia;
    }
    let pivot_w = [
        body.weights_at(BodyPoint::FrontPivot, st.pivots[0]),
        body.weights_at(BodyPoint::RearPivot, st.pivots[1]),
    ];
    let centroid_w = body.weights_at(BodyPoint::Centre, st.centroid);
    // Secondary suspension: bogie centre ↔ car-body pivot.
    for g in 0..2 {
        let mut bvec = vec![(bogie[g][0], 1.0)];
        bvec.extend(pivot_w[g].iter().map(|&(d, w)| (d, -w)));
        add_spring(&mut k, &bvec, p.secondary.stiffness);
        add_spring(&mut c, &bvec, p.secondary.damping);
    }
    let lw = p.bogie.half_wheelbase;
    for s in 0..4 {
        let w = wheelset[s];
        m[(w, w)] = p.wheelset.mass;
        if p.wheelset.contact == Contact::Hertz {
            k[(w, w)] += p.wheelset.contact_stiffness;
        }
        let g = s / 2;
        let arm = if s % 2 == 0 { -lw } else { lw };
        let bogie_point = [(bogie[g][0], 1.0), (bogie[g][1], arm)];
        // Chain nodes from the wheelset up: wheelset, blocks…, bogie point.
        let mut chain: Vec<Vec<(usize, f64)>> = vec![vec![(w, 1.0)]];
        for j in 0..blocks {
            let d = spring_start[s] + j;
            m[(d, d)] = spring_mass / blocks as f64;
            chain.push(vec![(d, 1.0)]);
        }
        chain.push(bogie_point.to_vec());
        let kn = (blocks + 1) as f64 * p.primary.stiffness;
        for pair in chain.windows(2) {
            let mut bvec = pair[0].clone();
            bvec.extend(pair[1].iter().map(|&(d, v)| (d, -v)));
            add_spring(&mut k, &bvec, kn);
        }
        let mut across = vec![(w, 1.0)];
        across.extend(bogie_point.iter().map(|&(d, v)| (d, -v)));
        add_spring(&mut c, &across, p.primary.damping);
    }
    Assembly {
        mass: m,
        stiffness: k,
        damping: c,
        dofs,
        body,
        body_modes,
        body_mass: body_m,
        centroid_w,
    }
}

impl Assembly {
    /// The linear system of the assembly. Its matrices are built from finite, validated
    /// parameters, but derived entries (the block masses m_s/N, the chain stiffnesses
    /// (N+1)·K_pz) can still overflow or underflow at extreme values; `key` names the
    /// parameter blamed in that case.
    fn linear_system(&self, p: &VehicleParams, key: &str) -> Result<LinearSystem, VehicleError> {
        let damping = match p.damping.model {
            DampingModel::Modal => Damping::Modal(ModalDamping::Uniform(p.damping.xi0)),
            DampingModel::Physical => Damping::Matrix(self.damping.clone()),
        };
        LinearSystem::new(self.mass.clone(), self.stiffness.clone(), damping).map_err(|e| {
            VehicleError {
                key: key.into(),
                message: format!(
                    "gives a vehicle whose assembled matrices are unusable ({e}); \
                     bring it closer to the preset's value"
                ),
            }
        })
    }
}

/// Checks that a quantity derived from the parameters is finite and positive (or ≥ 0 when
/// `zero_ok`), naming the parameter `key` that drives it.
fn derived(key: &str, what: &str, v: f64, zero_ok: bool) -> Result<f64, VehicleError> {
    if v.is_finite() && (v > 0.0 || (zero_ok && v == 0.0)) {
        Ok(v)
    } else {
        Err(VehicleError {
            key: key.into(),
            message: format!(
                "gives a derived {what} of {v:e}, which is not a finite {} number; \
                 bring it closer to the preset's value",
                if zero_ok { "non-negative" } else { "positive" }
            ),
        })
    }
}

/// The share of a mode's kinetic energy (`φᵀMφ = 1`) in each part of the vehicle.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EnergyShares {
    /// Car-body rigid bounce, rigid pitch, and each free–free bending shape B1, B2, ….
    pub body_bounce: f64,
    /// Car-body rigid pitch (dimensionless share, 0 to 1).
    pub body_pitch: f64,
    /// Each free–free bending shape B1, B2, … (dimensionless shares).
    pub body_bending: Vec<f64>,
    /// Bogie bounce and pitch (both bogies together).
    pub bogie_bounce: f64,
    /// Bogie pitch, both bogies (dimensionless share).
    pub bogie_pitch: f64,
    /// Wheelsets together.
    pub wheelsets: f64,
    /// Spring blocks together.
    pub springs: f64,
}

impl EnergyShares {
    /// The label of the part that holds the most energy, and that share.
    pub fn label(&self) -> (String, f64) {
        let mut best = ("car-body bounce".to_string(), self.body_bounce);
        let mut consider = |name: String, v: f64| {
            if v > best.1 {
                best = (name, v);
            }
        };
        consider("car-body pitch".into(), self.body_pitch);
        for (i, &v) in self.body_bending.iter().enumerate() {
            consider(format!("B{}", i + 1), v);
        }
        consider("bogie bounce".into(), self.bogie_bounce);
        consider("bogie pitch".into(), self.bogie_pitch);
        consider("wheelset".into(), self.wheelsets);
        consider("surge".into(), self.springs);
        best
    }
}

impl Vehicle {
    /// Builds the vehicle: validates the parameters, finds ω_c3 on the static-spring variant,
    /// derives m_s, x0, W, P and K_p3, and assembles the model with its nonlinear elements,
    /// loads and outputs.
    pub fn build(params: &VehicleParams) -> Result<Self, VehicleError> {
        // The coil geometry, when given, sets K_pz here and m_s (so ω_s) below.
        let coil = super::coil::resolve_into(params)?;
        let resolved = coil.as_ref().map(|(p, _)| p);
        let params = resolved.unwrap_or(params);
        params.validate()?;
        let omega_c3 = derived(
            "primary.stiffness",
            "ω_c3 (rad/s)",
            static_omega_c3(params)?,
            false,
        )?;
        let p = &params.primary;
        let (omega_bar, spring_mass) = match (p.model, &coil) {
            (PrimaryModel::Dispersed, Some((_, c))) => {
                (chain_surge_frequency(p.stiffness, c.mass, p.blocks), c.mass)
            }
            (PrimaryModel::Dispersed, None) => {
                let wb = derived("primary.omega_s", "ω̄ (rad/s)", p.omega_s * omega_c3, false)?;
                let ms = spring_mass_for(p.stiffness, wb, p.blocks);
                let ms = derived(
                    "primary.omega_s",
                    "spring mass m_s (kg, from primary.stiffness and primary.omega_s)",
                    ms,
                    false,
                )?;
                // Each block must carry a normal (not subnormal) mass, or the mass matrix
                // loses its positive definiteness in round-off.
                if !(ms / p.blocks as f64).is_normal() {
                    return Err(VehicleError {
                        key: "primary.omega_s".into(),
                        message: format!(
                            "gives a block mass m_s/N = {:e} kg that is below the range of \
                             floating point",
                            ms / p.blocks as f64
                        ),
                    });
                }
                (wb, ms)
            }
            (PrimaryModel::Static, _) => (0.0, 0.0),
        };
        let mut params = params.clone();
        if coil.is_some() && p.model == PrimaryModel::Dispersed {
            params.primary.omega_s = omega_bar / omega_c3;
        }
        let params = &params;
        let p = &params.primary;
        let g = params.gravity;
        let mc = params.body.mass;
        let mb = params.bogie.mass;
        let x0 = (mc / 4.0 + mb / 2.0 + spring_mass / 2.0) * g / p.stiffness;
        let x0 = derived("primary.stiffness", "static deflection x0 (m)", x0, false)?;
        let axle_load = (mc / 4.0 + mb / 2.0 + params.wheelset.mass + spring_mass) * g;
        let axle_load = derived("primary.omega_s", "axle load W (N)", axle_load, false)?;
        let amplitude = params.excitation.alpha * axle_load;
        let amplitude = derived("excitation.alpha", "amplitude P (N)", amplitude, true)?;
        let cubic = 8.0 * p.beta * p.stiffness / (x0 * x0);
        let cubic = derived("primary.beta", "cubic stiffness K_p3 (N/m³)", cubic, true)?;
        let asm = assemble(params, p.model, spring_mass);
        let system = asm.linear_system(params, "primary.omega_s")?;
        let n = asm.dofs.total;
        let d = &asm.dofs;
        let lw = params.bogie.half_wheelbase;
        let mut elements = Vec::new();
        for s in 0..4 {
            let gi = s / 2;
            let arm = if s % 2 == 0 { -lw } else { lw };
            let w = d.wheelset[s];
            let (zb, pb) = (d.bogie[gi][0], d.bogie[gi][1]);
            match p.model {
                PrimaryModel::Dispersed => {
                    let mid = d.spring_start[s] + middle_block(d.blocks);
                    elements.push(NonlinearElement {
                        name: format!("spring{}-lower", s + 1),
                        kind: NonlinearKind::Cubic { coefficient: cubic },
                        weights: SparseVector::new(n, [(w, 1.0), (mid, -1.0)]),
                    });
                    elements.push(NonlinearElement {
                        name: format!("spring{}-upper", s + 1),
                        kind: NonlinearKind::Cubic { coefficient: cubic },
                        weights: SparseVector::new(n, [(mid, 1.0), (zb, -1.0), (pb, -arm)]),
                    });
                }
                PrimaryModel::Static => elements.push(NonlinearElement {
                    name: format!("spring{}", s + 1),
                    kind: NonlinearKind::Cubic {
                        coefficient: cubic / 8.0,
                    },
                    weights: SparseVector::new(n, [(w, 1.0), (zb, -1.0), (pb, -arm)]),
                }),
            }
        }
        let loads = params.excitation.loads(
            d.wheelset,
            super::excitation::wheelset_positions(params),
            params.wheelset.contact_stiffness,
            amplitude,
        );
        let mut outputs = vec![
            Output {
                name: "carbody".into(),
                weights: SparseVector::new(n, asm.centroid_w.iter().copied()),
            },
            Output {
                name: "bogie1".into(),
                weights: SparseVector::unit(n, d.bogie[0][0]),
            },
            Output {
                name: "wheelset1".into(),
                weights: SparseVector::unit(n, d.wheelset[0]),
            },
            Output {
                name: "spring1".into(),
                weights: SparseVector::new(
                    n,
                    [
                        (d.wheelset[0], 1.0),
                        (d.bogie[0][0], -1.0),
                        (d.bogie[0][1], lw),
                    ],
                ),
            },
        ];
        if p.model == PrimaryModel::Dispersed {
            outputs.push(Output {
                name: "spring1_mid".into(),
                weights: SparseVector::unit(n, d.spring_start[0] + middle_block(d.blocks)),
            });
        }
        let st = stations(params);
        outputs.extend(super::coil::engineering_outputs(
            &asm.dofs,
            [
                asm.body.weights_at(BodyPoint::FrontPivot, st.pivots[0]),
                asm.body.weights_at(BodyPoint::RearPivot, st.pivots[1]),
            ],
            lw,
        ));
        Ok(Self {
            params: params.clone(),
            model: Model {
                system,
                elements,
                loads,
                outputs,
            },
            derived: Derived {
                omega_c3,
                omega_bar,
                spring_mass,
                continuous_surge: if spring_mass > 0.0 {
                    PI * (p.stiffness / spring_mass).sqrt()
                } else {
                    0.0
                },
                x0,
                axle_load,
                amplitude,
                cubic,
                coil: coil.map(|(_, c)| c),
            },
            dofs: asm.dofs,
            body: asm.body,
            body_modes: asm.body_modes,
            body_mass: asm.body_mass,
        })
    }

    /// The car body's free–free modes as FE modal data: the modes and shapes CSV files that
    /// `[vehicle.body.modal_data]` reads (docs/fe-modal-body.md), with mass-normalised shapes at
    /// the pivots, the centre and (for a beam) every beam node. Reading them back gives the same
    /// vehicle: the beam's full modal set is an exact change of coordinates.
    pub fn body_modal_data(&self) -> (Vec<u8>, Vec<u8>) {
        let st = stations(&self.params);
        let mut points: Vec<super::fe_body::ExportPoint> = [
            (BodyPoint::FrontPivot, st.pivots[0]),
            (BodyPoint::RearPivot, st.pivots[1]),
            (BodyPoint::Centre, st.centroid),
        ]
        .iter()
        .map(|&(p, x)| {
            (
                super::fe_body::POINTS[p as usize].to_string(),
                x,
                self.body.weights_at(p, x),
            )
        })
        .collect();
        let omega = match &self.body {
            BodyModel::Beam(beam) => {
                for (i, &x) in beam.nodes.iter().enumerate() {
                    points.push((format!("node_{i}"), x, vec![(2 * i, 1.0)]));
                }
                beam_modes(beam).1
            }
            BodyModel::Modal { frequencies, .. } => frequencies.clone(),
            BodyModel::Fe(fe) => fe.omega[2..].to_vec(),
        };
        super::fe_body::export_csv(&self.body_modes, &omega, &points)
    }

    /// Energy shares of mode `j` of `modes` (a basis of this vehicle's system).
    pub fn energy_shares(&self, modes: &ModalBasis, j: usize) -> EnergyShares {
        let m = self.model.system.mass();
        let phi = modes.shapes.col(j);
        let nb = self.dofs.body;
        let body = phi.subrows(0, nb).to_owned();
        // Projections onto the free–free body modes: c_i = ψ_iᵀ M_c φ_body.
        let mc_phi = &self.body_mass * &body;
        let coef = self.body_modes.transpose() * &mc_phi;
        let sq = |i: usize| coef[i] * coef[i];
        let nbend = self.body_modes.ncols().saturating_sub(2);
        let part =
            |idx: &[usize]| -> f64 { idx.iter().map(|&i| phi[i] * phi[i] * m[(i, i)]).sum() };
        let d = &self.dofs;
        let blocks: Vec<usize> = (0..4)
            .flat_map(|s| (0..d.blocks).map(move |j| d.spring_start[s] + j))
            .collect();
        EnergyShares {
            body_bounce: sq(0),
            body_pitch: sq(1),
            body_bending: (0..nbend).map(|i| sq(2 + i)).collect(),
            bogie_bounce: part(&[d.bogie[0][0], d.bogie[1][0]]),
            bogie_pitch: part(&[d.bogie[0][1], d.bogie[1][1]]),
            wheelsets: part(&d.wheelset),
            springs: part(&blocks),
        }
    }

    /// The system mode with the most energy in the car body's k-th free–free bending shape
    /// (k = 1 for B1), and that share.
    pub fn bending_mode(&self, modes: &ModalBasis, k: usize) -> Option<(usize, f64)> {
        (0..modes.dofs())
            .map(|j| {
                (
                    j,
                    self.energy_shares(modes, j)
                        .body_bending
                        .get(k - 1)
                        .copied()
                        .unwrap_or(0.0),
                )
            })
            .max_by(|a, b| a.1.total_cmp(&b.1))
    }

    /// The invariant subspaces of the element coordinates under the vehicle's symmetry, when
    /// every load acts alike on the four wheelsets (otherwise none: axle delays, unequal phases
    /// or a defect on some wheels break the symmetry). Elements are ordered spring by
    /// spring (lower, upper for the dispersed spring). The group is generated by the flip of
    /// each bogie about its centre (springs 1↔2, 3↔4, bogie pitch reversed) and the fore–aft
    /// mirror (1↔4, 2↔3); its subspaces over the four springs are: symmetric (1, 1, 1, 1)/2,
    /// bogie-antisymmetric (1, 1, −1, −1)/2, and the pitch of each bogie (1, −1, 0, 0)/√2 and
    /// (0, 0, 1, −1)/√2; each is taken for every element of a spring.
    pub fn symmetry_blocks(&self) -> Vec<super::SymmetryBlock> {
        if !super::excitation::in_phase(&self.model.loads, self.dofs.wheelset) {
            return Vec::new();
        }
        let per = self.model.elements.len() / 4;
        let ne = self.model.elements.len();
        let r2 = std::f64::consts::FRAC_1_SQRT_2;
        let patterns: [(&str, [f64; 4]); 4] = [
            ("symmetric", [0.5, 0.5, 0.5, 0.5]),
            ("bogie_antisymmetric", [0.5, 0.5, -0.5, -0.5]),
            ("bogie1_pitch", [r2, -r2, 0.0, 0.0]),
            ("bogie2_pitch", [0.0, 0.0, r2, -r2]),
        ];
        patterns
            .iter()
            .map(|(name, w)| super::SymmetryBlock {
                name: name.to_string(),
                basis: Mat::from_fn(ne, per, |l, k| if l % per == k { w[l / per] } else { 0.0 }),
            })
            .collect()
    }

    /// DOF of the middle block of spring `s` (0-based), or `None` for the static spring.
    pub fn middle_block_dof(&self, s: usize) -> Option<usize> {
        (self.dofs.blocks > 0).then(|| self.dofs.spring_start[s] + middle_block(self.dofs.blocks))
    }
}

/// The block where the two cubic elements meet: block N/2 (1-based) for even N, as the paper's
/// `x_{s n/2}`, and the exact middle (N+1)/2 for odd N; returned 0-based.
pub fn middle_block(blocks: usize) -> usize {
    if blocks % 2 == 0 {
        blocks / 2 - 1
    } else {
        blocks / 2
    }
}

/// ω_c3 of the static-spring variant of the vehicle (rad/s).
fn static_omega_c3(params: &VehicleParams) -> Result<f64, VehicleError> {
    let asm = assemble(params, PrimaryModel::Static, 0.0);
    let sys = asm.linear_system(params, "primary.stiffness")?;
    let modes = ModalBasis::new(&sys, ModeSelection::All).map_err(|e| VehicleError {
        key: "body".into(),
        message: format!("the vehicle's eigenproblem failed: {e}"),
    })?;
    let v = Vehicle {
        params: params.clone(),
        model: Model {
            system: sys,
            elements: vec![],
            loads: vec![],
            outputs: vec![],
        },
        derived: Derived {
            omega_c3: 0.0,
            omega_bar: 0.0,
            spring_mass: 0.0,
            continuous_surge: 0.0,
            x0: 0.0,
            axle_load: 0.0,
            amplitude: 0.0,
            cubic: 0.0,
            coil: None,
        },
        dofs: asm.dofs,
        body: asm.body,
        body_modes: asm.body_modes,
        body_mass: asm.body_mass,
    };
    let nbend = v.body_modes.ncols().saturating_sub(2);
    if nbend < 3 {
        let key = if params.body.modal_data.is_some() {
            "body.modal_data.modes"
        } else {
            "body.bending_frequencies"
        };
        return Err(VehicleError {
            key: key.into(),
            message: "needs at least three bending modes: frequencies are normalised by the third"
                .into(),
        });
    }
    let (j, _) = v.bending_mode(&modes, 3).expect("the vehicle has modes");
    Ok(modes.omega[j])
}

/// ` unit`, or nothing for a dimensionless value.
fn with_unit(unit: &str) -> String {
    if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    }
}
