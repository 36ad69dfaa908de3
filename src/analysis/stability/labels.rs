//! The labels of a point from its multipliers, and the location of the bifurcations
//! between neighbouring points.

use crate::linalg::{EigenError, LuError};
use num_complex::Complex64;
use serde::Serialize;
use thiserror::Error;

/// The Floquet multipliers of one periodic solution.
#[derive(Debug, Clone, PartialEq)]
pub struct Floquet {
    /// Every multiplier (2h of them), from the finer integration.
    pub multipliers: Vec<Complex64>,
    /// Largest |μ|.
    pub max_abs: f64,
    /// Estimated time-discretisation error of the largest |μ|. The multipliers come from the
    /// Richardson–Romberg extrapolation of the monodromy over N/4, N/2, N, … steps (both
    /// integrators are symmetric, so their error is a series in Δt²): the k-fold
    /// extrapolation is of order 2k + 2, k = 1..=3, and its error is estimated as
    /// `|Δ max|μ|| / (4^{k+1} − 1)` against the same extrapolation one level coarser. A
    /// table of four or more levels reports its deepest k when that settles the point;
    /// otherwise the deepest k whose estimate still decreases is reported (see
    /// `Romberg::best`).
    pub error: f64,
    /// Estimated time-discretisation error of every |μ|: the largest over the ranks of the
    /// moduli (sorted in descending order) of the change of the r-th largest |μ| from the
    /// extrapolation one level coarser, scaled as [`Self::error`] (infinite when capped, 0
    /// without elements).
    pub moduli_error: f64,
    /// True when the side of the unit circle of every multiplier is decided: each |μ| lies
    /// farther from `1 + margin` than three times its rank's error estimate and the truncation
    /// estimate, so that the counts outside the circle (which classify a bifurcation) are
    /// trustworthy. False when capped.
    pub counts_decided: bool,
    /// Estimated error of the largest |μ| from the modes treated quasi-statically: the sum over
    /// those modes of `(HΩ/ω_j)²` times their share of the flexibility at the elements.
    pub truncation: f64,
    /// Steps per period of the finest integration (0 for a model without elements, whose
    /// multipliers are the closed-form `exp(λ_j T)`).
    pub steps: usize,
    /// True when the steps the point needs exceed
    /// [`StabilitySettings::max_steps`](super::StabilitySettings::max_steps): the
    /// multipliers were computed with fewer, and the label is not to be trusted.
    pub capped: bool,
    /// Real multipliers above 1 + margin.
    pub real_above_one: usize,
    /// Real multipliers below −1 − margin.
    pub real_below_minus_one: usize,
    /// Complex multipliers with |μ| > 1 + margin (counted singly, so pairs count 2).
    pub complex_outside: usize,
    /// True when the orbit is symmetric and the monodromy was split into the invariant
    /// subsystems of the model's symmetry
    /// ([`FloquetProblem::with_symmetry`](super::FloquetProblem::with_symmetry)).
    pub by_symmetry: bool,
    /// At a point of a curve labelled by the Hill exponents and audited by the exact monodromy
    /// (these multipliers), `|max|μ|_Hill − max|μ|_exact|`; `None` elsewhere.
    pub audit: Option<f64>,
}

impl Floquet {
    /// True when no multiplier lies outside the unit circle by more than the margin.
    pub fn is_stable(&self) -> bool {
        self.real_above_one + self.real_below_minus_one + self.complex_outside == 0
    }

    /// True when the label is trustworthy: the largest |μ| lies farther from 1 than three times
    /// its error estimate.
    pub fn is_confident(&self) -> bool {
        !self.capped && (self.max_abs - 1.0).abs() > 3.0 * (self.error + self.truncation)
    }
}

/// Why the multipliers of a point could not be computed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FloquetFailure {
    /// The QR iteration for the eigenvalues of the monodromy matrix did not converge.
    #[error("the eigenvalues of the monodromy matrix: {0}")]
    Eigenvalues(EigenError),
    /// A matrix of the linearised element laws along the orbit is singular: `I + G_res k(t)`
    /// (the element stiffness seen through the residual flexibility), the implicit step of the
    /// exponential rule, or the damper kick's `I + Δt/2 G c`.
    #[error("a singular matrix in the linearised element laws along the orbit: {0}")]
    SingularLaw(LuError),
    /// A coefficient of the orbit is not finite, at the frequency Ω (rad/s).
    #[error("the orbit's coefficients are not finite at Ω = {omega} rad/s", omega = crate::limits::Sig(*omega))]
    NonFiniteOrbit {
        /// The orbit's frequency Ω (rad/s).
        omega: f64,
    },
    /// The monodromy matrix or a multiplier is not finite (a vanishing Ω, an overflowing
    /// state), at the frequency Ω (rad/s).
    #[error("the monodromy matrix is not finite at Ω = {omega} rad/s", omega = crate::limits::Sig(*omega))]
    NonFinite {
        /// The orbit's frequency Ω (rad/s).
        omega: f64,
    },
    /// The multipliers were computed but a multiplier or an error estimate is not finite (a
    /// point whose steps per period were capped has an infinite error estimate): its label
    /// cannot be trusted either way.
    #[error("the {quantity} is not finite ({value}){}",
        if *capped { ": the steps per period the point needs exceed stability.max_steps" } else { "" }, value = crate::limits::Sig(*value))]
    NonFiniteEstimate {
        /// Which (`largest multiplier`, `multiplier error estimate`, `truncation error
        /// estimate`, `multiplier`).
        quantity: &'static str,
        /// Its value (∞ or NaN).
        value: f64,
        /// The steps were capped.
        capped: bool,
    },
    /// Residual correction was asked for on an incomplete modal basis (the sparse
    /// eigensolver's), whose truncated modes are not at hand: build the problem with
    /// [`FloquetProblem::for_condensed`](super::FloquetProblem::for_condensed), which takes the
    /// residual flexibility from the receptance.
    #[error(
        "the residual flexibility of the truncated modes is not at hand on an incomplete modal \
         basis: build the Floquet problem from the receptance (FloquetProblem::for_condensed)"
    )]
    ResidualMissing,
    /// A hysteretic element (the Jenkins element) is in the model: its force depends on the
    /// slider's history, and the variational equations here evaluate each law at one instant.
    #[error(transparent)]
    Hysteretic(crate::model::nonlinear::HystereticUnsupported),
}

impl FloquetFailure {
    /// A short machine-readable name of the failure (`eigenvalues_not_converged`,
    /// `singular_element_law`, `non_finite_orbit`, `non_finite_monodromy`,
    /// `non_finite_estimate`, `residual_flexibility_missing`, `hysteretic_element`), for the
    /// JSON outputs.
    pub fn kind(&self) -> &'static str {
        match self {
            Self::Eigenvalues(_) => "eigenvalues_not_converged",
            Self::SingularLaw(_) => "singular_element_law",
            Self::NonFiniteOrbit { .. } => "non_finite_orbit",
            Self::NonFinite { .. } => "non_finite_monodromy",
            Self::NonFiniteEstimate { .. } => "non_finite_estimate",
            Self::ResidualMissing => "residual_flexibility_missing",
            Self::Hysteretic(_) => "hysteretic_element",
        }
    }
}

impl From<LuError> for FloquetFailure {
    fn from(e: LuError) -> Self {
        Self::SingularLaw(e)
    }
}

/// The stability label of a point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub enum StabilityLabel {
    /// No multiplier outside the unit circle by more than the margin.
    #[serde(rename = "stable")]
    Stable,
    /// A multiplier outside the unit circle by more than the margin.
    #[serde(rename = "unstable")]
    Unstable,
    /// The multipliers could not be computed ([`FloquetFailure`]): neither stable nor unstable.
    #[serde(rename = "not computed")]
    NotComputed,
}

impl StabilityLabel {
    /// The label as written in the CSV and JSON outputs: `stable`, `unstable`,
    /// `not computed`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Stable => "stable",
            Self::Unstable => "unstable",
            Self::NotComputed => "not computed",
        }
    }

    /// `Some(true)` when stable, `Some(false)` when unstable, `None` when not computed (a
    /// plot draws such a point as one without stability).
    pub fn stable(self) -> Option<bool> {
        match self {
            Self::Stable => Some(true),
            Self::Unstable => Some(false),
            Self::NotComputed => None,
        }
    }
}

/// The outcome of the Floquet analysis of one point: its multipliers, or why they could not be
/// computed.
#[derive(Debug, Clone, PartialEq)]
pub enum Stability {
    /// The multipliers and the label they give.
    Computed(Floquet),
    /// The multipliers could not be computed; the point is labelled
    /// [`StabilityLabel::NotComputed`], never stable.
    NotComputed(FloquetFailure),
}

impl From<Result<Floquet, FloquetFailure>> for Stability {
    /// Multipliers whose largest modulus, error estimates or any multiplier are not finite
    /// are not computed ([`FloquetFailure::NonFiniteEstimate`]), never stable.
    fn from(r: Result<Floquet, FloquetFailure>) -> Self {
        match r {
            Ok(f) => match non_finite(&f) {
                None => Self::Computed(f),
                Some((quantity, value)) => Self::NotComputed(FloquetFailure::NonFiniteEstimate {
                    quantity,
                    value,
                    capped: f.capped,
                }),
            },
            Err(e) => Self::NotComputed(e),
        }
    }
}

/// The first quantity of `f` that is not finite, with its value.
fn non_finite(f: &Floquet) -> Option<(&'static str, f64)> {
    let bad_multiplier = f
        .multipliers
        .iter()
        .map(|m| if m.re.is_finite() { m.im } else { m.re })
        .find(|v| !v.is_finite());
    [
        ("largest multiplier", f.max_abs),
        ("multiplier error estimate", f.error),
        ("truncation error estimate", f.truncation),
    ]
    .into_iter()
    .find(|(_, v)| !v.is_finite())
    .or(bad_multiplier.map(|v| ("multiplier", v)))
}

impl Stability {
    /// The multipliers, when they were computed.
    pub fn computed(&self) -> Option<&Floquet> {
        match self {
            Self::Computed(f) => Some(f),
            Self::NotComputed(_) => None,
        }
    }

    /// Why the multipliers could not be computed, if they could not.
    pub fn failure(&self) -> Option<&FloquetFailure> {
        match self {
            Self::Computed(_) => None,
            Self::NotComputed(e) => Some(e),
        }
    }

    /// The label: stable, unstable, or not computed.
    pub fn label(&self) -> StabilityLabel {
        match self {
            Self::Computed(f) if f.is_stable() => StabilityLabel::Stable,
            Self::Computed(_) => StabilityLabel::Unstable,
            Self::NotComputed(_) => StabilityLabel::NotComputed,
        }
    }

    /// [`StabilityLabel::stable`] of the label: `None` when not computed.
    pub fn stable(&self) -> Option<bool> {
        self.label().stable()
    }

    /// True when the multipliers were computed and their label is trustworthy
    /// ([`Floquet::is_confident`]).
    pub fn is_confident(&self) -> bool {
        self.computed().is_some_and(Floquet::is_confident)
    }
}

/// What a change between two neighbouring points means.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BifurcationKind {
    /// A real multiplier crossed +1: a fold (turning point) or a branch point.
    RealPlusOne,
    /// A real multiplier crossed −1: period doubling.
    PeriodDoubling,
    /// A complex pair crossed the unit circle: Neimark–Sacker.
    NeimarkSacker,
}

/// The kinds of bifurcation between two neighbouring points, from their multiplier counts,
/// with how many multipliers crossed.
pub fn bifurcation_between(a: &Floquet, b: &Floquet) -> Vec<(BifurcationKind, usize)> {
    let mut out = Vec::new();
    let d = |x: usize, y: usize| x.abs_diff(y);
    if a.real_above_one != b.real_above_one {
        out.push((
            BifurcationKind::RealPlusOne,
            d(a.real_above_one, b.real_above_one),
        ));
    }
    if a.real_below_minus_one != b.real_below_minus_one {
        out.push((
            BifurcationKind::PeriodDoubling,
            d(a.real_below_minus_one, b.real_below_minus_one),
        ));
    }
    if a.complex_outside != b.complex_outside {
        out.push((
            BifurcationKind::NeimarkSacker,
            d(a.complex_outside, b.complex_outside),
        ));
    }
    out
}

/// Where between two points a multiplier reaches the unit circle: the fraction `f ∈ [0, 1]`
/// of the way from `a` to `b`, by linear interpolation of the multiplier closest to the
/// crossing (+1, −1, or |μ| = 1 for a complex pair).
#[expect(
    clippy::float_cmp,
    reason = "equal test-function values (including both exactly zero) give no crossing to interpolate"
)]
pub fn crossing_fraction(a: &Floquet, b: &Floquet, kind: BifurcationKind) -> f64 {
    let key = |f: &Floquet| -> f64 {
        let it = f.multipliers.iter();
        match kind {
            BifurcationKind::RealPlusOne => it
                .filter(|m| m.im == 0.0)
                .map(|m| m.re - 1.0)
                .min_by(|x, y| x.abs().total_cmp(&y.abs())),
            BifurcationKind::PeriodDoubling => it
                .filter(|m| m.im == 0.0)
                .map(|m| -m.re - 1.0)
                .min_by(|x, y| x.abs().total_cmp(&y.abs())),
            BifurcationKind::NeimarkSacker => it
                .filter(|m| m.im != 0.0)
                .map(|m| m.norm() - 1.0)
                .min_by(|x, y| x.abs().total_cmp(&y.abs())),
        }
        .unwrap_or(0.0)
    };
    let (ga, gb) = (key(a), key(b));
    if ga == gb || ga * gb > 0.0 {
        0.5
    } else {
        (ga / (ga - gb)).clamp(0.0, 1.0)
    }
}
