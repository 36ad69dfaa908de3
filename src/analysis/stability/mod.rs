//! Stability of periodic solutions by Floquet multipliers: the monodromy matrix of the
//! modal-truncated system, linearised about the harmonic-balance orbit.
//!
//! With the retained elastic modes `η` (h of them; rigid-body modes decouple because every
//! nonlinear element is orthogonal to them) and `Bφ = [b_lᵀφ_j]` (N_e × h), a perturbation
//! obeys
//!
//! `δη̈ + C_m δη̇ + Λ δη = −Bφᵀ [k(t) Bφ δη + c(t) Bφ δη̇]`,
//!
//! where `k_l(t) = ∂f_l/∂q` and `c_l(t) = ∂f_l/∂q̇` along the orbit and `C_m`, `Λ` are the modal
//! damping and stiffness. The monodromy matrix `Z(T)` (2h × 2h, `T = 2π/Ω`) is integrated by a
//! Strang splitting: the linear modal part is propagated exactly (2 × 2 per mode, so stiff
//! modes cost nothing in stability of the scheme), and the rank-N_e coupling is applied as a
//! kick at each step's midpoint (implicit midpoint in the velocity for dampers). The scheme is
//! second-order; its error is reported by repeating the integration with half the step.
//!
//! On a symmetric orbit of a symmetric model (the vehicle with in-phase excitation), `Z(T)` is
//! block-diagonal over the invariant subsystems of the symmetry; [`FloquetProblem::with_symmetry`]
//! integrates and solves each block on its own, which is the same result at a fraction of the
//! cost. A symmetry-breaking orbit that keeps part of the symmetry is split over the
//! subsystems it still keeps apart.
//!
//! The multipliers are the eigenvalues of `Z(T)`. A point is stable when every multiplier has
//! `|μ| ≤ 1`; a real multiplier leaving through +1 marks a fold or a branch point, one through
//! −1 a period doubling, a complex pair a Neimark–Sacker bifurcation.
//!
//! [`FloquetProblem::hill`] (module `hill`) finds the same model's exponents without
//! integrating: the roots of the condensed Hill determinant `det(I + R(λ) 𝒦(λ))`, tracked from
//! point to point, with the exact monodromy as the fall-back where a root is not found.

mod cut;
mod etd;
mod hill;
mod integrate;
mod labels;
mod problem;
mod resolution;
mod state;
mod symmetry;

use crate::model::nonlinear::NonlinearElement;
use faer::Mat;
use serde::{Deserialize, Serialize};
use state::StateBasis;
use symmetry::SymmetryReduction;

pub use hill::{Exponent, HillExponents, HillFailure, HillSettings};
use integrate::gemm;
pub use labels::{
    bifurcation_between, crossing_fraction, BifurcationKind, Floquet, FloquetFailure, Stability,
    StabilityLabel,
};
use symmetry::CLUSTER_GAP;

fn default_min_steps() -> usize {
    64
}
fn default_step_phase() -> f64 {
    0.25
}
fn default_exponential_step_phase() -> f64 {
    1.0
}
fn default_margin() -> f64 {
    1e-6
}
fn default_cut_tolerance() -> f64 {
    1e-7
}
fn default_max_steps() -> usize {
    1 << 17
}
fn default_tolerance() -> f64 {
    1e-8
}
fn default_decided_tolerance() -> f64 {
    1e-7
}
fn default_audit_every() -> usize {
    32
}
fn default_audit_band() -> f64 {
    1e-4
}

/// How the multipliers of a curve's points are computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Multipliers {
    /// The exact monodromy ([`FloquetProblem::floquet`]) at every point. The default.
    #[default]
    Exact,
    /// The Hill exponents of the condensed harmonic balance ([`FloquetProblem::hill`]),
    /// tracked from point to point, audited by the exact monodromy at the first point of
    /// every run of [`StabilitySettings::audit_every`] points (a new branch starts a run) and
    /// at every event: a point whose Hill label differs from its predecessor's, whose largest
    /// |μ| lies within [`StabilitySettings::audit_band`] of 1 or whose counts are not decided,
    /// and a point where the Hill roots are not found. An audited point reports the exact
    /// multipliers with the disagreement ([`Floquet::audit`]).
    Hill,
}

/// Settings of the Floquet analysis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StabilitySettings {
    /// Fewest integration steps per period. Default 64.
    #[serde(default = "default_min_steps")]
    pub min_steps: usize,
    /// Largest phase advance `ω_j Δt` of the fastest retained mode per step (rad); with the
    /// harmonics it sets the steps per period. Default 0.25.
    #[serde(default = "default_step_phase")]
    pub max_step_phase: f64,
    /// The same for the exponential integrator ([`Integrator::Exponential`]), over the modes
    /// whose free multiplier stays above 1e-4 over the period. Its modal part is exact, and the
    /// phase only bounds the interpolation of the element forces that a lasting mode's own
    /// oscillation feeds back; the error estimate then doubles the steps where that is not
    /// enough. Default 1.0.
    #[serde(default = "default_exponential_step_phase")]
    pub exponential_step_phase: f64,
    /// `|μ| > 1 + margin` counts as unstable. Default 1e-6.
    #[serde(default = "default_margin")]
    pub margin: f64,
    /// Largest estimated error of treating the fastest modes quasi-statically (see
    /// [`FloquetProblem::with_quasi_static_above`]). Default 1e-7, a tenth of the 1e-6 in |μ|
    /// that the multipliers are checked to against the full-model reference: the estimate (the
    /// dynamic part at the highest harmonic) bounds the error measured on the FE cantilever
    /// example by a factor 2–12 (tests/variational.rs).
    #[serde(default = "default_cut_tolerance")]
    pub cut_tolerance: f64,
    /// Most integration steps per period. A point that would need more is integrated with
    /// this many and labelled not confident ([`Floquet::capped`]). Default 131 072.
    #[serde(default = "default_max_steps")]
    pub max_steps: usize,
    /// Target of the time-discretisation error estimate of the largest |μ|: a point whose
    /// estimate is larger is integrated again with twice the steps, up to `max_steps`.
    /// Default 1e-8.
    #[serde(default = "default_tolerance")]
    pub tolerance: f64,
    /// The same target at a point whose label the estimate already decides: the largest |μ|
    /// lies farther from the stability limit `1 + margin` than three times its error
    /// estimates (time discretisation and quasi-static cut). Such a point stops doubling the
    /// steps once its estimate is within this target. Default 1e-7, a tenth of the 1e-6 in
    /// |μ| that the multipliers are checked to against the full-model reference
    /// (tests/variational.rs); points near the unit circle, where folds and crossings are
    /// located, keep [`Self::tolerance`].
    #[serde(default = "default_decided_tolerance")]
    pub decided_tolerance: f64,
    /// When given, the target of every |μ|'s error estimate, not the largest alone: a point
    /// doubles its steps until the change of each ranked modulus (see
    /// [`Floquet::moduli_error`]) is within it. Off by default: the largest |μ| is held to
    /// [`Self::tolerance`] and every other to the side of the unit circle it lies on, which is
    /// all the labels and the bifurcation counts need; the lesser multipliers of lasting fast
    /// modes can need several times the steps to be accurate in themselves. Set 3e-7 to have
    /// every multiplier within the 1e-6 of the full-model reference checks
    /// (tests/variational.rs).
    #[serde(default)]
    pub every_tolerance: Option<f64>,
    /// Settle a point as soon as its label is decided: the largest |μ| lies farther from
    /// `1 + margin` than three times its change between the two resolutions compared (not
    /// divided by the extrapolation's gain) and the truncation estimate, whatever their size,
    /// on a table whose deeper extrapolations do not have larger estimates; the other
    /// multipliers are not looked at. For a job that reports labels alone (`railvib map`, whose
    /// cells count the stable solutions): the |μ| it computes may then be far less accurate
    /// than [`Self::tolerance`], and the counts outside the unit circle undecided. Off by
    /// default.
    #[serde(default)]
    pub label_only: bool,
    /// How the multipliers are computed along a curve ([`Multipliers`]). Default exact.
    #[serde(default)]
    pub multipliers: Multipliers,
    /// With [`Multipliers::Hill`], the points of a run between two routine audits by the exact
    /// monodromy (at least 1). Default 32: on a curve of a few hundred points, about ten
    /// audits, each the cost of one exact point.
    #[serde(default = "default_audit_every")]
    pub audit_every: usize,
    /// With [`Multipliers::Hill`], a point whose largest Hill |μ| lies within this of 1 is
    /// audited (its label is the exact monodromy's). Default 1e-4, a thousand times the
    /// largest disagreement measured between the two methods on the test models (1e-7).
    #[serde(default = "default_audit_band")]
    pub audit_band: f64,
}

impl Default for StabilitySettings {
    fn default() -> Self {
        Self {
            min_steps: default_min_steps(),
            max_step_phase: default_step_phase(),
            exponential_step_phase: default_exponential_step_phase(),
            margin: default_margin(),
            cut_tolerance: default_cut_tolerance(),
            max_steps: default_max_steps(),
            tolerance: default_tolerance(),
            decided_tolerance: default_decided_tolerance(),
            every_tolerance: None,
            label_only: false,
            multipliers: Multipliers::Exact,
            audit_every: default_audit_every(),
            audit_band: default_audit_band(),
        }
    }
}

/// The Floquet problem of a model: its retained elastic modes and element projections.
#[derive(Debug, Clone)]
pub struct FloquetProblem {
    omega: Vec<f64>,
    damping: Vec<f64>,
    /// `Bφ`, N_e × h.
    bphi: Mat<f64>,
    bphi_t: Mat<f64>,
    /// `G = Bφ Bφᵀ` (N_e × N_e), for the damper kick.
    gram: Mat<f64>,
    /// Static residual flexibility of the truncated modes at the elements, `Bᵀ G_res B`
    /// (N_e × N_e), or `None` without residual correction.
    residual: Option<Mat<f64>>,
    /// Residual correction was asked for on an incomplete basis, without the receptance that
    /// holds it ([`Self::new`]): [`Self::floquet`] refuses.
    residual_missing: bool,
    elements: Vec<NonlinearElement>,
    harmonics: usize,
    /// The split into invariant subsystems on symmetric orbits, if the model has one.
    reduction: Option<SymmetryReduction>,
    /// The full modal damping `C_m` (h × h, 1/s) of the retained modes when it is not
    /// diagonal; then [`Self::coupled`] propagates the modes together.
    damping_matrix: Option<Mat<f64>>,
    /// The block-diagonal form of the coupled modal state matrix (module [`state`]).
    coupled: Option<StateBasis>,
    /// `Σ share_j / ω_j²` over the modes moved to the residual flexibility (s²): the
    /// truncation estimate at Ω is `(HΩ)²` times this.
    cut_weight: f64,
    /// How the monodromy is integrated.
    integrator: Integrator,
    /// The exponential rule's operators of this problem ([`Self::exponential_form`]), built on
    /// first use; emptied wherever the modes change ([`Self::build_coupled`]).
    exponential: std::sync::OnceLock<etd::Form>,
}

/// The time integration of the monodromy.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Integrator {
    /// At each point the one that needs fewer steps ([`FloquetProblem::steps`]): the
    /// exponential rule when it needs at most half the splitting's steps (one of its steps
    /// costs up to twice as much), the splitting otherwise. The default.
    Auto,
    /// The exponential trapezoidal rule (module `etd`): the linear modal part exact, the
    /// element forces linear over each step. Its error does not grow with `ω_j Δt` for the
    /// modes that follow the orbit's harmonics, so the steps resolve the harmonics and the
    /// modes whose multipliers matter, not the fastest mode.
    Exponential,
    /// The Strang splitting: exact modal propagation with the element stiffness as a kick at
    /// each step's midpoint (error growing with `ω_j Δt` of the coupled modes).
    Splitting,
}

/// The linearised element laws along one period, at the midpoint of each step.
#[derive(Clone)]
struct OrbitLaws {
    /// Rows (and columns) of each stiffness matrix: N_e, or d_g in a projected part.
    dim: usize,
    /// `k̃_n = k_n (I + G_res k_n)⁻¹` (dim × dim, column-major) at step n, one after the
    /// other; `diag(k_n)` without residual correction.
    stiffness: Vec<f64>,
    /// `c_l = ∂f_l/∂q̇` at step n, element l: `damping[n·N_e + l]`.
    damping: Vec<f64>,
    has_damper: bool,
}

/// The derivatives of the element laws along one period, at the midpoint of each step.
struct ElementRates {
    /// `k_l = ∂f_l/∂q` at step n, element l: `stiffness[n·N_e + l]`.
    stiffness: Vec<f64>,
    /// `c_l = ∂f_l/∂q̇`, the same layout.
    damping: Vec<f64>,
    has_damper: bool,
}

impl OrbitLaws {
    fn steps(&self) -> usize {
        self.stiffness.len() / (self.dim * self.dim).max(1)
    }

    /// The laws at every `stride`-th step: those of the nodes of a `stride` times coarser
    /// integration when the laws are taken at the nodes `nΔt` (the exponential rule).
    fn every(&self, stride: usize) -> Self {
        let d2 = self.dim * self.dim;
        let steps = self.steps().max(1);
        let take = |v: &[f64], per_step: usize| -> Vec<f64> {
            if per_step == 0 {
                return Vec::new();
            }
            v.chunks_exact(per_step)
                .step_by(stride)
                .flatten()
                .copied()
                .collect()
        };
        Self {
            dim: self.dim,
            stiffness: take(&self.stiffness, d2),
            damping: take(&self.damping, self.damping.len() / steps),
            has_damper: self.has_damper,
        }
    }

    /// `k̃_n`.
    fn stiffness_at(&self, n: usize) -> faer::MatRef<'_, f64> {
        let d2 = self.dim * self.dim;
        faer::MatRef::from_column_major_slice(
            &self.stiffness[n * d2..(n + 1) * d2],
            self.dim,
            self.dim,
        )
    }
}
