//! The labels of a point from its multipliers, and the location of the bifurcations
//! between neighbouring points.

use num_complex::Complex64;
use serde::Serialize;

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
    /// `|Δ max|μ|| / (4^{k+1} − 1)` against the same extrapolation one level coarser. The
    /// deepest k whose estimate still decreases is reported (see `Romberg::best`).
    pub error: f64,
    /// Estimated error of the largest |μ| from the modes treated quasi-statically: the sum over
    /// those modes of `(HΩ/ω_j)²` times their share of the flexibility at the elements.
    pub truncation: f64,
    /// Steps per period of the finest integration (0 for a model without elements, whose
    /// multipliers are the closed-form `exp(λ_j T)`).
    pub steps: usize,
    /// True when the steps the point needs exceed [`StabilitySettings::max_steps`]: the
    /// multipliers were computed with fewer, and the label is not to be trusted.
    pub capped: bool,
    /// Real multipliers above 1 + margin.
    pub real_above_one: usize,
    /// Real multipliers below −1 − margin.
    pub real_below_minus_one: usize,
    /// Complex multipliers with |μ| > 1 + margin (counted singly, so pairs count 2).
    pub complex_outside: usize,
    /// True when the orbit is symmetric and the monodromy was split into the invariant
    /// subsystems of the model's symmetry ([`FloquetProblem::with_symmetry`]).
    pub by_symmetry: bool,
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
