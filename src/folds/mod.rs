//! `folds`: two-parameter continuation of the folds of the frequency response in (p, Ω), for
//! any numeric configuration key `p`, and the cusps where a pair of folds is born.
//!
//! 1. The condensed problem is seen as a family `R(x; Ω, p)` over the frequency and the key
//!    ([`family`]: exact for element coefficients, loads and modal damping ∝ `p`, rebuilt
//!    otherwise).
//! 2. At `seeds` values of `p` (the two ends of the range and evenly spaced values between),
//!    `frc`'s branch search ([`crate::frc::trace_branches`], and on a symmetric structure
//!    [`crate::frc::switch_branches`] for the branches that break the symmetry) traces the
//!    frequency response and locates its folds.
//! 3. Each fold that does not already lie on a traced fold curve is converged on the standard
//!    extended system ([`extended`]: `R = 0`, `∂R/∂x·v = 0`, `|v| = 1`) at its `p` from the
//!    null vector of the Jacobian, and continued by the pseudo-arclength driver of
//!    [`crate::continuation`] with `p` as the parameter, both ways from an interior seed, until
//!    it leaves the range of `p`, leaves the frequency band of the configuration
//!    (`continuation.omega_start…omega_end`), closes, or stops.
//! 4. The driver's turning points in `p` are the turning points of the fold curve; where the
//!    tangent's Ω part vanishes with its `p` part the curve has a cusp in the (p, Ω) plane:
//!    two folds meet and disappear there, and the bistable band (between the two folds at each
//!    `p`) closes.
//! 5. On a symmetric structure the symmetry-breaking branch points of the symmetric branches
//!    (located as `frc` locates them) are traced the same way, as [`CurveKind::BranchPoint`]
//!    curves: the solution restricted to the symmetric block and the null vector to the
//!    antisymmetric block whose determinant vanishes.
//!
//! Units: `p` in its own units, Ω in rad/s, the unknowns in metres (element coordinates).

pub mod extended;
pub mod family;

use crate::config::{ConfigError, FrcJob};
use crate::continuation::{
    self, bordered, Branch, BranchPoint, ContinuationError, ContinuationObserver,
    ContinuationSettings, ContinuationStats, Event, FrequencyLens, Outcome, PointKind,
    PseudoArclength, Scaling, StopReason,
};
use crate::frc::{self, BranchSearch};
use crate::hb::{condensed_from_modes, BuildError, CondensedHb, HbError, HbProblem, RebuildError};
use crate::modal::ModalBasis;
use crate::newton::NewtonError;
use crate::parameter::{ParamRange, Rebuilder};
use crate::response::PeriodicResponse;
use extended::{null_vector, FoldSystem};
use faer::Mat;
use family::{Family, FamilyKind, RebuildFamily, ScaledFamily};
use rayon::prelude::*;
use thiserror::Error;

/// The subspaces `(P_x, P_v)` a fold system is restricted to (see [`FoldSystem::restrict`]).
pub type Subspaces = (Mat<f64>, Mat<f64>);

/// A traced curve's subspaces and its points `(p, extended state)`.
type CurveStates = (Option<Subspaces>, Vec<(f64, Vec<f64>)>);

/// Why a `folds` job produced nothing.
#[derive(Debug, Error)]
pub enum FoldsError {
    /// The model cannot be built at a value of the range (an unknown or non-numeric key, or a
    /// value the key does not admit).
    #[error("--param {key}={start}:{end}: cannot set up the problem at {key} = {value}: {cause}")]
    Setup {
        /// The configuration key `p` (dotted, as given to `--param`).
        key: String,
        /// Start of the range of `p`, in the key's units.
        start: f64,
        /// End of the range of `p`, in the key's units.
        end: f64,
        /// The value of `p` at which the build failed, in the key's units.
        value: f64,
        /// Why the build failed (part of this error's text; boxed, to keep the error small).
        cause: Box<ConfigError>,
    },
    /// The range is not two distinct finite values.
    #[error("--param {key}={start}:{end}: the range must be two distinct finite values")]
    Range {
        /// The configuration key `p`.
        key: String,
        /// Start of the range, as given.
        start: f64,
        /// End of the range, as given.
        end: f64,
    },
    /// Building the condensed harmonic-balance problem failed.
    #[error("cannot set up the problem: {0}")]
    Build(#[from] BuildError),
    /// Evaluating the harmonic-balance residual or Jacobian failed.
    #[error("evaluation failed: {0}")]
    Evaluation(#[from] HbError),
    /// Fewer than 2 seed values were asked for.
    #[error("{key}: at least 2 seed values are needed (the range's ends), got {seeds}")]
    Seeds {
        /// The configuration key `p`.
        key: String,
        /// The number of seeds asked for.
        seeds: usize,
    },
}

/// A `folds` job: the key and its range, how to build the model at a value, and where to look
/// for folds.
pub struct FoldsJob<'a> {
    /// The key `p` and its range.
    pub range: ParamRange,
    /// Builds the job (model, settings) at a value of `p`.
    pub build: &'a Rebuilder<'a>,
    /// Values of `p` at which the frequency response is traced for folds: the two ends and
    /// `seeds − 2` evenly spaced values between (at least 2).
    pub seeds: usize,
    /// Force the rebuilt family (for checking the exact ones).
    pub force_rebuild: bool,
    /// Multiplies the continuation's `step`, `max_step` and `min_step` of the fold curves
    /// (1 by default; 0.5 halves every step, for a refinement study).
    pub step_factor: f64,
}

/// Why one half of a fold curve ended.
#[derive(Debug, Clone, PartialEq)]
pub enum CurveStop {
    /// The driver's normal stops: the end of the range of `p`, its other end, a closed loop,
    /// or `max_points`.
    Finished(StopReason),
    /// The curve left the frequency band at Ω (rad/s).
    LeftBand {
        /// Ω (rad/s) of the point found outside the band.
        omega: f64,
    },
    /// The continuation failed; the points before are kept.
    Failed(ContinuationError),
}

impl CurveStop {
    /// True for the stops that finish the curve (not a failure, not `max_points`).
    pub fn is_complete(&self) -> bool {
        match self {
            CurveStop::Finished(r) => *r != StopReason::MaxPoints,
            CurveStop::LeftBand { .. } => true,
            CurveStop::Failed(_) => false,
        }
    }
}

/// What a curve of the (p, Ω) plane traces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CurveKind {
    /// Folds of the frequency response: `∂R/∂x` singular with its null vector in the
    /// solution's own subspace (the whole space, or the symmetric block on a symmetric
    /// branch). Two of them bound a bistable band.
    Fold,
    /// Symmetry-breaking branch points of a symmetric structure's symmetric branch: the
    /// solution in the symmetric block, `∂R/∂x` singular on an antisymmetric block, where the
    /// branches that break the symmetry are born (pitchforks). They bound no bistable band by
    /// themselves.
    BranchPoint,
}

/// One point of a fold curve.
#[derive(Debug, Clone)]
pub struct FoldPoint {
    /// The parameter's value.
    pub value: f64,
    /// The fold's frequency Ω (rad/s).
    pub omega: f64,
    /// The harmonic-balance unknowns at the fold (m).
    pub unknowns: Vec<f64>,
    /// The extended unknowns `(a, b, Ω/s_Ω)` (see [`extended::FoldSystem`]).
    pub state: Vec<f64>,
    /// `|t_Ω| / |t_a|` of the driver's unit tangent (scaled): ≈ 0 at a cusp.
    pub omega_rate: f64,
    /// Regular, start, end; `Fold` marks a turning point of the curve in `p`.
    pub kind: PointKind,
    /// Newton iterations of the corrector at this point.
    pub iterations: usize,
    /// `‖R‖₂` of the extended fold system at the point, as the driver reports it.
    pub residual: f64,
    /// One response per output at the fold.
    pub outputs: Vec<PeriodicResponse>,
}

/// A fold curve in the (p, Ω) plane, in order along its arclength.
#[derive(Debug, Clone)]
pub struct FoldCurve {
    /// Folds or branch points.
    pub kind: CurveKind,
    /// The seed it was started from: `p` and Ω.
    pub seed: (f64, f64),
    /// The symmetry block of the null vector: `symmetric` for the folds of a symmetric
    /// structure's symmetric branch, the antisymmetric block for its branch points (the
    /// solution is then in the symmetric block), none without symmetry.
    pub block: Option<String>,
    /// Its subspaces `(P_x, P_v)`.
    pub subspaces: Option<(Mat<f64>, Mat<f64>)>,
    /// The points, in order along the curve (a backward half is reversed and put first).
    pub points: Vec<FoldPoint>,
    /// How each half ended: one entry when it was traced one way from an end of the range,
    /// two (backward first) from an interior seed.
    pub stops: Vec<CurveStop>,
    /// Continuation counters summed over both halves.
    pub stats: ContinuationStats,
}

/// What a turning point of a fold curve in `p` is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum TurnKind {
    /// Ω is stationary too: a cusp, where a pair of folds is born.
    Cusp,
    /// The curve turns in `p` with Ω still moving: a pair of folds of different branches
    /// meets (a transition, not a cusp).
    Turning,
}

/// A located turning point of a fold curve in `p`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Cusp {
    /// Cusp or smooth turning point.
    pub kind: TurnKind,
    /// Index of the curve and of the point on it.
    pub curve: usize,
    /// Index of the point on that curve.
    pub point: usize,
    /// The parameter's value `p` there, in the key's units.
    pub value: f64,
    /// Ω (rad/s).
    pub omega: f64,
    /// `|t_Ω| / |t_x|` of the tangent there (scaled): ≈ 0 at a cusp.
    pub omega_rate: f64,
}

/// What the frequency response at one seed value gave.
#[derive(Debug, Clone)]
pub struct SeedReport {
    /// The parameter's value `p` of this seed, in the key's units.
    pub value: f64,
    /// Folds `frc` located there.
    pub folds: usize,
    /// Symmetry-breaking branch points located on its symmetric branches.
    pub branch_points: usize,
    /// Of the folds and branch points, those that started a new curve.
    pub started: usize,
    /// Of which lay on a curve already traced.
    pub covered: usize,
    /// Of which could not be converged on the extended system, or located (with why).
    pub failed: Vec<SeedFailure>,
    /// Why the frequency response could not be traced there, if it could not.
    pub error: Option<ContinuationError>,
    /// How its branches ended, for those that stopped early (their folds may be missing).
    pub early_stops: Vec<Outcome>,
}

/// Why a fold or branch point of a seed's frequency response started no curve.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SeedFailure {
    /// The symmetry-breaking branch points of the seed's branches could not be located.
    #[error("branch points: {0}")]
    BranchPoints(HbError),
    /// The residual or the Jacobian at the fold could not be evaluated.
    #[error("at Ω = {omega} rad/s: {source}")]
    Evaluation {
        /// The fold's Ω (rad/s).
        omega: f64,
        /// Why.
        source: HbError,
    },
    /// The Jacobian at the fold has no computable null vector.
    #[error("at Ω = {omega} rad/s: the Jacobian's null vector could not be computed")]
    NullVector {
        /// The fold's Ω (rad/s).
        omega: f64,
    },
    /// Newton on the extended system at the seed's `p` did not converge.
    #[error("at Ω = {omega} rad/s: {source}")]
    NotConverged {
        /// The fold's Ω (rad/s).
        omega: f64,
        /// The last Newton failure.
        source: NewtonError<HbError>,
    },
    /// The curve from the converged seed could not be traced.
    #[error("at Ω = {omega} rad/s: {source}")]
    Trace {
        /// The fold's Ω (rad/s).
        omega: f64,
        /// The continuation's error.
        source: ContinuationError,
    },
}

impl SeedFailure {
    /// The fold's Ω (rad/s), where the failure concerns one fold.
    pub fn omega(&self) -> Option<f64> {
        match self {
            SeedFailure::BranchPoints(_) => None,
            SeedFailure::Evaluation { omega, .. }
            | SeedFailure::NullVector { omega }
            | SeedFailure::NotConverged { omega, .. }
            | SeedFailure::Trace { omega, .. } => Some(*omega),
        }
    }
}

/// The result of a `folds` job.
#[derive(Debug, Clone)]
pub struct FoldsResult {
    /// The configuration key `p`.
    pub key: String,
    /// `(start, end)` of the range of `p`, in the key's units.
    pub range: (f64, f64),
    /// How the family sees `p` (exact scaling or rebuild).
    pub family: FamilyKind,
    /// The frequency band (rad/s) of the configuration.
    pub band: (f64, f64),
    /// One report per seed value traced, from the start of the range to its end (fewer when
    /// interrupted).
    pub seeds: Vec<SeedReport>,
    /// The traced fold and branch-point curves.
    pub curves: Vec<FoldCurve>,
    /// The turning points of the fold curves in `p` (cusps and turnings).
    pub cusps: Vec<Cusp>,
    /// Names of the model's outputs, in the order of each point's `outputs`.
    pub output_names: Vec<String>,
    /// True when the run was stopped by the observer (an interrupt).
    pub interrupted: bool,
    /// Seconds tracing the fold curves (without the seeds' frequency responses).
    pub trace_time: f64,
    /// Seconds for the whole job.
    pub wall_time: f64,
}

impl FoldsResult {
    /// True when every seed was traced and every curve finished normally.
    pub fn is_complete(&self) -> bool {
        !self.interrupted
            && self
                .seeds
                .iter()
                .all(|s| s.error.is_none() && s.failed.is_empty() && s.early_stops.is_empty())
            && self
                .curves
                .iter()
                .all(|c| c.stops.iter().all(CurveStop::is_complete))
    }

    /// When no fold was found anywhere, why that is the answer and how it was reached, as a
    /// sentence naming the key, the range and the band; `None` when there are fold curves.
    pub fn no_folds(&self) -> Option<String> {
        if !self.curves.is_empty() {
            return None;
        }
        let values: Vec<String> = self.seeds.iter().map(|s| format!("{}", s.value)).collect();
        Some(format!(
            "no fold of the frequency response for {} in {}:{} within Ω = {}…{} rad/s: the \
             response is single-valued at every seed value ({}); a fold region that lies \
             entirely between two seeds would be missed (raise --seeds)",
            self.key,
            self.range.0,
            self.range.1,
            self.band.0,
            self.band.1,
            values.join(", ")
        ))
    }

    /// The first reason the run is incomplete, as a sentence.
    pub fn first_problem(&self) -> Option<String> {
        if self.interrupted {
            return Some("interrupted".into());
        }
        for s in &self.seeds {
            if let Some(e) = &s.error {
                return Some(format!(
                    "the frequency response at {} = {} could not be traced: {e}",
                    self.key, s.value
                ));
            }
            if let Some(o) = s.early_stops.first() {
                let why = match o {
                    Outcome::Failed(e) => e.to_string(),
                    Outcome::Finished(_) => "it reached continuation.max_points".into(),
                };
                return Some(format!(
                    "a branch of the frequency response at {} = {} stopped early: {why}",
                    self.key, s.value
                ));
            }
            if let Some(f) = s.failed.first() {
                return Some(match f {
                    SeedFailure::BranchPoints(e) => format!(
                        "the branch points of the frequency response at {} = {} could not be \
                         located: {e}",
                        self.key, s.value
                    ),
                    _ => format!(
                        "a fold at {} = {} did not converge on the extended system: {f}",
                        self.key, s.value
                    ),
                });
            }
        }
        for (i, c) in self.curves.iter().enumerate() {
            for s in &c.stops {
                match s {
                    CurveStop::Failed(e) => {
                        let last = c
                            .points
                            .last()
                            .map(|q| {
                                format!(
                                    "; its {} points up to {} = {}, Ω = {} rad/s are kept",
                                    c.points.len(),
                                    self.key,
                                    q.value,
                                    q.omega
                                )
                            })
                            .unwrap_or_default();
                        return Some(format!(
                            "fold curve {i} (from {} = {}, Ω = {} rad/s): {}{last}",
                            self.key,
                            c.seed.0,
                            c.seed.1,
                            curve_failure(e, &self.key)
                        ));
                    }
                    CurveStop::Finished(StopReason::MaxPoints) => {
                        return Some(format!("fold curve {i} reached continuation.max_points"))
                    }
                    _ => {}
                }
            }
        }
        None
    }
}

/// Why a fold curve's continuation failed, in the words of the fold curve: its parameter is
/// the key (the continuation's errors speak of Ω, their parameter in `frc`).
pub fn curve_failure(e: &ContinuationError, key: &str) -> String {
    match e {
        ContinuationError::StepTooSmall {
            omega,
            min_step,
            last,
            ..
        } => format!(
            "the step fell below min_step = {min_step:e} at {key} = {omega} (last corrector: {last})"
        ),
        ContinuationError::SingularTangent { omega, pivot } => format!(
            "the tangent could not be computed at {key} = {omega} (singular bordered Jacobian: \
             {pivot})"
        ),
        ContinuationError::Interrupted { omega } => format!("interrupted at {key} = {omega}"),
        ContinuationError::StartNotConverged { omega, failure } => {
            format!("the seed at {key} = {omega} did not converge: {failure}")
        }
        ContinuationError::EndNotConverged { omega, failure } => format!(
            "the end point at the range's boundary {key} = {omega} did not converge: {failure}"
        ),
        // Evaluation errors name their key already.
        other => other.to_string(),
    }
}

/// The reference model, its modes and the family that sees the key.
struct Setup<'a> {
    key: String,
    kind: FamilyKind,
    reference: FrcJob,
    modes: ModalBasis,
    p_ref: f64,
    problem: CondensedHb,
    build: &'a Rebuilder<'a>,
    span: f64,
    scaling: Scaling,
    settings: ContinuationSettings,
}

impl<'a> Setup<'a> {
    #[expect(
        clippy::float_cmp,
        reason = "an empty range is one whose two ends are the same number; `p_ref` is one of p0, p1, copied: identity, not closeness"
    )]
    fn new(job: &FoldsJob<'a>) -> Result<Self, FoldsError> {
        let key = job.range.key.clone();
        let (p0, p1) = (job.range.start, job.range.end);
        if !(p0.is_finite() && p1.is_finite() && p0 != p1) {
            return Err(FoldsError::Range {
                key,
                start: p0,
                end: p1,
            });
        }
        let setup = |value: f64| {
            let key = key.clone();
            move |cause: ConfigError| FoldsError::Setup {
                key,
                start: p0,
                end: p1,
                value,
                cause: Box::new(cause),
            }
        };
        let p_ref = if p1.abs() >= p0.abs() { p1 } else { p0 };
        let p_other = if p_ref == p1 { p0 } else { p1 };
        let reference = (job.build)(p_ref).map_err(setup(p_ref))?;
        let other = (job.build)(p_other).map_err(setup(p_other))?;
        let modes = ModalBasis::new(&reference.model.system, reference.hb.modes)
            .map_err(BuildError::from)?;
        let kind = if job.force_rebuild {
            FamilyKind::Rebuild
        } else {
            family::detect(&reference, &other, &modes, p_ref, p_other)
        };
        let problem = condensed_from_modes(&reference.model, &modes, &reference.hb)?;
        // The unknowns' scale from the larger linear response of the two ends (the response
        // grows as the damping falls, so for a damping key the small end sets it; for the
        // element coefficients both ends share one linear response).
        let mut scaling = bordered::scaling_for(
            &mut FrequencyLens(&mut problem.clone()),
            &reference.continuation,
        )?;
        let mut at_other = match family::scaled_problem(
            &key,
            kind,
            &reference.model,
            &modes,
            &reference.hb,
            p_ref,
            p_other,
        ) {
            Some(c) => c?,
            None => crate::hb::build_condensed(&other.model, &other.hb)?.0,
        };
        let s_other =
            bordered::scaling_for(&mut FrequencyLens(&mut at_other), &reference.continuation)?;
        if s_other.unknowns > scaling.unknowns {
            scaling = s_other;
        }
        let mut settings = reference.continuation.clone();
        settings.omega_start = p0;
        settings.omega_end = p1;
        let f = job.step_factor;
        settings.step *= f;
        settings.max_step *= f;
        settings.min_step *= f;
        Ok(Self {
            key,
            kind,
            reference,
            modes,
            p_ref,
            problem,
            build: job.build,
            span: p1 - p0,
            scaling,
            settings,
        })
    }

    /// The condensed problem at `p`.
    #[expect(
        clippy::float_cmp,
        reason = "the reference problem is kept for the exact value it was built at"
    )]
    fn problem_at(&self, p: f64) -> Result<CondensedHb, HbError> {
        if p == self.p_ref {
            return Ok(self.problem.clone());
        }
        let r = &self.reference;
        if let Some(c) = family::scaled_problem(
            &self.key,
            self.kind,
            &r.model,
            &self.modes,
            &r.hb,
            self.p_ref,
            p,
        ) {
            return c;
        }
        let err = |e: RebuildError| HbError::Rebuild {
            key: self.key.clone(),
            value: p,
            cause: Box::new(e),
        };
        let job = (self.build)(p).map_err(|e| err(e.into()))?;
        crate::hb::build_condensed(&job.model, &job.hb)
            .map(|(c, _)| c)
            .map_err(|e| err(e.into()))
    }

    /// The outputs' Fourier coefficients at the fold `(x, Ω)` at `p`. With the elements ∝ `p`
    /// the outputs are `L − sN(x)` (`L` the linear response, `N` the elements' part at `p_r`),
    /// so `(1 − s) L + s y_r(x)` from the reference problem; with the loads ∝ `p`,
    /// `y_r(x) + (s − 1) L`; otherwise from the problem at `p`.
    fn outputs_at(&self, p: f64, x: &[f64], omega: f64) -> Result<Vec<Vec<f64>>, HbError> {
        let s = p / self.p_ref;
        let elements = match self.kind {
            FamilyKind::Elements => true,
            FamilyKind::Loads => false,
            _ => return self.problem_at(p)?.outputs(x, omega),
        };
        let mut c = self.problem.clone();
        let lin = c.outputs(&vec![0.0; x.len()], omega)?;
        let at = c.outputs(x, omega)?;
        Ok(lin
            .iter()
            .zip(&at)
            .map(|(l, y)| {
                l.iter()
                    .zip(y)
                    .map(|(l, y)| {
                        if elements {
                            (1.0 - s) * l + s * y
                        } else {
                            y + (s - 1.0) * l
                        }
                    })
                    .collect()
            })
            .collect())
    }

    fn band(&self) -> (f64, f64) {
        let c = &self.reference.continuation;
        bordered::ordered(c.omega_start, c.omega_end)
    }
}

/// Runs `f` on the fold system of the setup's family.
fn with_system<R>(
    setup: &Setup<'_>,
    f: impl for<'b> FnOnce(&mut FoldSystem<Box<dyn Family + 'b>>) -> R,
) -> R {
    let problem_at = |p: f64| setup.problem_at(p);
    let family: Box<dyn Family + '_> = match setup.kind {
        FamilyKind::Elements | FamilyKind::Loads => Box::new(ScaledFamily::new(
            setup.problem.clone(),
            setup.p_ref,
            setup.kind == FamilyKind::Elements,
            setup.span,
        )),
        FamilyKind::Damping | FamilyKind::Rebuild => Box::new(RebuildFamily::new(
            &problem_at,
            setup.span,
            (setup.p_ref, setup.problem.clone()),
        )),
    };
    let mut system = FoldSystem::new(family, setup.scaling.unknowns, setup.scaling.omega);
    f(&mut system)
}

impl<F: Family + ?Sized> Family for Box<F> {
    fn unknowns(&self) -> usize {
        (**self).unknowns()
    }
    fn evaluate(
        &mut self,
        x: &[f64],
        omega: f64,
        p: f64,
        r: &mut [f64],
        jx: &mut Mat<f64>,
        jw: &mut [f64],
        jp: Option<&mut [f64]>,
    ) -> Result<(), HbError> {
        (**self).evaluate(x, omega, p, r, jx, jw, jp)
    }
    fn jacobian_p_times(
        &mut self,
        x: &[f64],
        omega: f64,
        p: f64,
        v: &[f64],
        out: &mut [f64],
    ) -> Result<bool, HbError> {
        (**self).jacobian_p_times(x, omega, p, v, out)
    }
    fn p_step(&self) -> f64 {
        (**self).p_step()
    }
}

/// The scaling of the fold continuation: the extended unknowns are scaled already, `p` by its
/// span.
fn curve_scaling(setup: &Setup<'_>) -> Scaling {
    Scaling {
        unknowns: 1.0,
        omega: setup.span.abs(),
        residual: 1.0,
    }
}

/// Forwards events to the caller's observer and stops the run when the fold curve leaves the
/// frequency band.
struct BandObserver<'o> {
    inner: &'o mut dyn ContinuationObserver,
    /// Index of `w = Ω/s_Ω` in the state.
    w_index: usize,
    sw: f64,
    band: (f64, f64),
    left: Option<f64>,
}

impl ContinuationObserver for BandObserver<'_> {
    fn event(&mut self, event: &Event<'_>) {
        if let Event::Point { point, .. } = event {
            let omega = point.unknowns[self.w_index] * self.sw;
            if !(self.band.0..=self.band.1).contains(&omega) {
                self.left = Some(omega);
            }
        }
        self.inner.event(event);
    }
    fn stop_requested(&mut self) -> bool {
        self.left.is_some() || self.inner.stop_requested()
    }
}

/// The fold's extended state at `p` from the frequency-response fold `(x, Ω)`: the null vector
/// of the Jacobian there, then Newton on the extended system at fixed `p`.
fn converge_seed<F: Family>(
    system: &mut FoldSystem<F>,
    settings: &ContinuationSettings,
    scaling: Scaling,
    p: f64,
    x: &[f64],
    omega: f64,
) -> Result<Vec<f64>, SeedFailure> {
    let n = system.n();
    let mut r = vec![0.0; n];
    let mut jx = Mat::zeros(n, n);
    let mut jw = vec![0.0; n];
    system
        .family
        .evaluate(x, omega, p, &mut r, &mut jx, &mut jw, None)
        .map_err(|source| SeedFailure::Evaluation { omega, source })?;
    // The null vector within P_v: of the block P_vᵀ J P_v (the whole J without restriction).
    // At a branch point the full J has it too, but a nearby fold of the symmetric block
    // would compete for the smallest direction there.
    let pv = system.null_space();
    let block = pv.transpose() * &jx * pv;
    let b = null_vector(&block).ok_or(SeedFailure::NullVector { omega })?;
    let v: Vec<f64> = (0..n)
        .map(|i| (0..b.len()).map(|k| pv[(i, k)] * b[k]).sum())
        .collect();
    let z = system.pack(x, omega, &v);
    let mut m = PseudoArclength::new(&mut *system, settings, scaling);
    m.solve_fixed(&z, p)
        .map(|(z, _)| z)
        .map_err(|source| SeedFailure::NotConverged { omega, source })
}

/// The solutions of the extended system at `p` along the traced curves (each in its own
/// subspaces): for each pair of neighbouring points that brackets `p`, Newton at fixed `p`
/// from the interpolated state. Returns `(curve, Ω)` of each distinct solution, and the
/// states.
#[expect(
    clippy::float_cmp,
    reason = "guards the division by pb − pa against exactly zero"
)]
fn states_at<F: Family>(
    system: &mut FoldSystem<F>,
    settings: &ContinuationSettings,
    scaling: Scaling,
    curves: &[CurveStates],
    p: f64,
) -> Vec<(usize, f64, Vec<f64>)> {
    let mut out: Vec<(usize, f64, Vec<f64>)> = Vec::new();
    for (ci, (sub, pts)) in curves.iter().enumerate() {
        system.restrict(sub.clone());
        let (da, db) = system.dims();
        let sw = system.sw;
        let mut m = PseudoArclength::new(&mut *system, settings, scaling);
        let mut mine: Vec<Vec<f64>> = Vec::new();
        for w in pts.windows(2) {
            let ((pa, za), (pb, zb)) = (&w[0], &w[1]);
            let (lo, hi) = bordered::ordered(*pa, *pb);
            if p < lo || p > hi {
                continue;
            }
            let frac = if pb == pa { 0.0 } else { (p - pa) / (pb - pa) };
            let guess: Vec<f64> = za.iter().zip(zb).map(|(a, b)| a + frac * (b - a)).collect();
            if let Ok((z, _)) = m.solve_fixed(&guess, p) {
                if !mine.iter().any(|y| same_fold(y, &z, da, da + db)) {
                    out.push((ci, z[da + db] * sw, z.clone()));
                    mine.push(z);
                }
            }
        }
    }
    system.restrict(None);
    out
}

/// Two extended states are the same fold when their `(a, Ω/s_Ω)` agree to 1e-7 (the
/// corrector converges to 1e-10; the null vector may differ in sign). `da` is the length of
/// `a`, `w` the index of Ω.
fn same_fold(a: &[f64], b: &[f64], da: usize, w: usize) -> bool {
    a.len() == b.len()
        && a[..da]
            .iter()
            .zip(&b[..da])
            .chain([(&a[w], &b[w])])
            .all(|(x, y)| (x - y).abs() <= 1e-7)
}

/// `basis ⊗ I_nc` (element-major unknowns): the subspace of a symmetry block.
fn kron(basis: &Mat<f64>, nc: usize) -> Mat<f64> {
    let (ne, d) = (basis.nrows(), basis.ncols());
    Mat::from_fn(ne * nc, d * nc, |i, j| {
        if i % nc == j % nc {
            basis[(i / nc, j / nc)]
        } else {
            0.0
        }
    })
}

/// A traced curve before post-processing: its subspaces and its points, unpacked.
struct Traced {
    kind: CurveKind,
    seed: (f64, f64),
    block: Option<String>,
    subspaces: Option<(Mat<f64>, Mat<f64>)>,
    points: Vec<RawPoint>,
    stops: Vec<CurveStop>,
    stats: ContinuationStats,
}

struct RawPoint {
    value: f64,
    omega: f64,
    x: Vec<f64>,
    state: Vec<f64>,
    /// `|t_Ω| / |t_a|`.
    rate: f64,
    kind: PointKind,
    iterations: usize,
    residual: f64,
}

/// Traces one fold curve from the converged seed state `z` at `p` (in the system's current
/// subspaces), both ways from an interior seed; returns its points unpacked.
#[expect(
    clippy::float_cmp,
    reason = "the seed sits on a range end when it is that number, copied"
)]
fn trace_curve<F: Family>(
    system: &mut FoldSystem<F>,
    setup: &Setup<'_>,
    p: f64,
    z: &[f64],
    observer: &mut dyn ContinuationObserver,
) -> Result<(Vec<RawPoint>, Vec<CurveStop>, ContinuationStats), ContinuationError> {
    let s = &setup.settings;
    let ahead = if s.omega_end > s.omega_start {
        1.0
    } else {
        -1.0
    };
    let dirs: Vec<f64> = if p == s.omega_start {
        vec![ahead]
    } else if p == s.omega_end {
        vec![-ahead]
    } else {
        vec![-ahead, ahead]
    };
    let scaling = curve_scaling(setup);
    let (da, db) = system.dims();
    let sw = system.sw;
    let mut halves: Vec<(Branch, CurveStop)> = Vec::new();
    for d in dirs {
        let mut band = BandObserver {
            inner: &mut *observer,
            w_index: da + db,
            sw,
            band: setup.band(),
            left: None,
        };
        let branch = continuation::within(&mut *system, s, p, d, z, scaling, &mut band)?;
        let stop = match (&branch.outcome, band.left) {
            (Outcome::Failed(ContinuationError::Interrupted { .. }), Some(omega)) => {
                CurveStop::LeftBand { omega }
            }
            (Outcome::Failed(e), _) => CurveStop::Failed(e.clone()),
            (Outcome::Finished(r), _) => CurveStop::Finished(*r),
        };
        halves.push((branch, stop));
        if observer.stop_requested() {
            break;
        }
    }
    let mut stats = ContinuationStats::default();
    let mut points: Vec<BranchPoint> = Vec::new();
    let mut stops = Vec::new();
    let two = halves.len() == 2;
    for (i, (b, stop)) in halves.into_iter().enumerate() {
        let st = b.stats;
        stats.points += st.points;
        stats.folds += st.folds;
        stats.newton_iterations += st.newton_iterations;
        stats.jacobian_evaluations += st.jacobian_evaluations;
        stats.factorizations += st.factorizations;
        stats.rejected_steps += st.rejected_steps;
        if two && i == 0 {
            // The backward half, reversed (its start is the forward half's start).
            points = b.points.into_iter().rev().collect();
            points.pop();
        } else {
            points.extend(b.points);
        }
        stops.push(stop);
    }
    let raw = points
        .into_iter()
        .map(|q| {
            let (x, omega) = system.unpack(&q.unknowns);
            let ta = q.tangent[..da].iter().map(|t| t * t).sum::<f64>().sqrt();
            RawPoint {
                value: q.omega,
                omega,
                x,
                rate: q.tangent[da + db].abs() / ta.max(f64::MIN_POSITIVE),
                state: q.unknowns,
                kind: q.kind,
                iterations: q.iterations,
                residual: q.residual,
            }
        })
        .collect();
    Ok((raw, stops, stats))
}

/// The subspaces of a fold at `x`: the symmetric block for both the solution and the null
/// vector when the model has a symmetry and `x` is symmetric (to 1e-6), none otherwise.
fn subspaces_for(setup: &Setup<'_>, x: &[f64]) -> (Option<String>, Option<Subspaces>) {
    let Some(sym) = setup.reference.symmetry.first() else {
        return (None, None);
    };
    let nc = 2 * setup.problem.harmonics() + 1;
    let p = kron(&sym.basis, nc);
    if FoldSystem::<ScaledFamily>::off_subspace(&p, x) <= 1e-6 {
        (Some(sym.name.clone()), Some((p.clone(), p)))
    } else {
        (None, None)
    }
}

/// Where a curve of the (p, Ω) plane starts at one seed value: a fold or a branch point of the
/// frequency response, `(x, Ω)`, with the block of its null vector and its subspaces.
struct CurveSeed {
    kind: CurveKind,
    x: Vec<f64>,
    omega: f64,
    block: Option<String>,
    sub: Option<Subspaces>,
}

/// The symmetry-breaking branch points of the symmetric branches traced at one seed, as
/// seeds of branch-point curves, with `P_x` the symmetric block and `P_v` the antisymmetric
/// block whose determinant changes sign there (located by [`crate::branching::branch_points`],
/// as `frc` locates them before switching). Empty without symmetry.
fn symmetry_breaking_points(
    setup: &Setup<'_>,
    problem: &mut CondensedHb,
    branches: &[(frc::BranchOrigin, Branch)],
) -> Result<Vec<CurveSeed>, HbError> {
    let blocks = &setup.reference.symmetry;
    let Some(sym) = blocks.first() else {
        return Ok(Vec::new());
    };
    let nc = 2 * problem.harmonics() + 1;
    let px = kron(&sym.basis, nc);
    let mut out = Vec::new();
    for (_, b) in branches {
        let located = crate::branching::branch_points(
            problem,
            b,
            blocks,
            problem.harmonics(),
            &setup.reference.continuation.newton,
        )?;
        for bp in located {
            let Some(name) = bp.block else { continue };
            let Some(block) = blocks.iter().find(|k| k.name == name) else {
                continue;
            };
            let pv = kron(&block.basis, nc);
            out.push(CurveSeed {
                kind: CurveKind::BranchPoint,
                x: bp.point.unknowns.clone(),
                omega: bp.point.omega,
                block: Some(name),
                sub: Some((px.clone(), pv)),
            });
        }
    }
    Ok(out)
}

/// Runs the job (see the module docs).
pub fn run(
    job: &FoldsJob<'_>,
    observer: &mut dyn ContinuationObserver,
) -> Result<FoldsResult, FoldsError> {
    let t0 = std::time::Instant::now();
    if job.seeds < 2 {
        return Err(FoldsError::Seeds {
            key: job.range.key.clone(),
            seeds: job.seeds,
        });
    }
    let setup = Setup::new(job)?;
    let (p0, p1) = (job.range.start, job.range.end);
    let values: Vec<f64> = (0..job.seeds)
        .map(|i| {
            if i + 1 == job.seeds {
                p1
            } else {
                p0 + (p1 - p0) * i as f64 / (job.seeds - 1) as f64
            }
        })
        .collect();
    let scaling = curve_scaling(&setup);
    let mut trace_time = 0.0;
    let mut seeds = Vec::new();
    let mut raw: Vec<Traced> = Vec::new();
    let mut interrupted = false;
    with_system(&setup, |system| {
        for &p in &values {
            if observer.stop_requested() {
                interrupted = true;
                break;
            }
            let mut report = SeedReport {
                value: p,
                folds: 0,
                branch_points: 0,
                started: 0,
                covered: 0,
                failed: Vec::new(),
                error: None,
                early_stops: Vec::new(),
            };
            let mut problem = match setup.problem_at(p) {
                Ok(c) => c,
                Err(e) => {
                    report.error = Some(ContinuationError::Evaluation(e));
                    seeds.push(report);
                    continue;
                }
            };
            let branches = match frc::trace_branches(
                &mut problem,
                &setup.reference.continuation,
                BranchSearch::All,
                &mut *observer,
            ) {
                Ok(b) => b,
                Err(e) => {
                    report.error = Some(e);
                    seeds.push(report);
                    continue;
                }
            };
            // The branches that break the symmetry, switched onto at its branch points, as
            // `frc` traces them: their folds are folds of the asymmetric responses.
            let switched = if setup.reference.symmetry.is_empty() || observer.stop_requested() {
                Vec::new()
            } else {
                match frc::switch_branches(
                    &mut problem,
                    &setup.reference.continuation,
                    &branches,
                    &setup.reference.symmetry,
                    &mut *observer,
                ) {
                    Ok(b) => b,
                    Err(e) => {
                        report.error = Some(e);
                        seeds.push(report);
                        continue;
                    }
                }
            };
            report.early_stops = branches
                .iter()
                .chain(&switched)
                .filter(|(_, b)| !b.outcome.is_complete())
                .map(|(_, b)| b.outcome.clone())
                .collect();
            let mut starts: Vec<CurveSeed> = Vec::new();
            for q in branches
                .iter()
                .chain(&switched)
                .flat_map(|(_, b)| b.points.iter())
            {
                if q.kind == PointKind::Fold {
                    let (block, sub) = subspaces_for(&setup, &q.unknowns);
                    starts.push(CurveSeed {
                        kind: CurveKind::Fold,
                        x: q.unknowns.clone(),
                        omega: q.omega,
                        block,
                        sub,
                    });
                }
            }
            report.folds = starts.len();
            match symmetry_breaking_points(&setup, &mut problem, &branches) {
                Ok(bps) => {
                    report.branch_points = bps.len();
                    starts.extend(bps);
                }
                Err(e) => report.failed.push(SeedFailure::BranchPoints(e)),
            }
            for CurveSeed {
                kind,
                x,
                omega,
                block,
                sub,
            } in starts
            {
                if observer.stop_requested() {
                    interrupted = true;
                    break;
                }
                // Only curves of the same kind can already hold this seed (a branch point can
                // lie within rounding of a fold: with weakly coupled bogies each fold of the
                // symmetric branch is one).
                let traced: Vec<_> = raw
                    .iter()
                    .filter(|c| c.kind == kind)
                    .map(|c| {
                        (
                            c.subspaces.clone(),
                            c.points
                                .iter()
                                .map(|q| (q.value, q.state.clone()))
                                .collect(),
                        )
                    })
                    .collect();
                let known = states_at(system, &setup.settings, scaling, &traced, p);
                if known
                    .iter()
                    .any(|(_, w, _)| (w - omega).abs() <= 1e-7 * omega.abs())
                {
                    report.covered += 1;
                    continue;
                }
                system.restrict(sub.clone());
                let z = match converge_seed(system, &setup.settings, scaling, p, &x, omega) {
                    Ok(z) => z,
                    Err(f) => {
                        report.failed.push(f);
                        continue;
                    }
                };
                let t = std::time::Instant::now();
                match trace_curve(system, &setup, p, &z, &mut *observer) {
                    Ok((points, stops, stats)) => {
                        report.started += 1;
                        raw.push(Traced {
                            kind,
                            seed: (p, omega),
                            block,
                            subspaces: sub,
                            points,
                            stops,
                            stats,
                        });
                    }
                    Err(source) => report.failed.push(SeedFailure::Trace { omega, source }),
                }
                system.restrict(None);
                trace_time += t.elapsed().as_secs_f64();
            }
            seeds.push(report);
        }
    });
    // Post-processing: the outputs at every fold point, with the problem at its `p`.
    let mut curves = Vec::new();
    for t in raw {
        let rows: Vec<Result<FoldPoint, HbError>> = t
            .points
            .par_iter()
            .map(|q| {
                let outputs = setup
                    .outputs_at(q.value, &q.x, q.omega)?
                    .into_iter()
                    .map(|coefficients| PeriodicResponse {
                        coefficients,
                        omega: q.omega,
                    })
                    .collect();
                Ok(FoldPoint {
                    value: q.value,
                    omega: q.omega,
                    unknowns: q.x.clone(),
                    state: q.state.clone(),
                    omega_rate: q.rate,
                    kind: q.kind,
                    iterations: q.iterations,
                    residual: q.residual,
                    outputs,
                })
            })
            .collect();
        curves.push(FoldCurve {
            kind: t.kind,
            seed: t.seed,
            block: t.block,
            subspaces: t.subspaces,
            points: rows.into_iter().collect::<Result<Vec<_>, _>>()?,
            stops: t.stops,
            stats: t.stats,
        });
    }
    let cusps = turning_points(&curves);
    Ok(FoldsResult {
        key: setup.key.clone(),
        range: (p0, p1),
        family: setup.kind,
        band: setup.band(),
        seeds,
        curves,
        cusps,
        output_names: setup
            .reference
            .model
            .outputs
            .iter()
            .map(|o| o.name.clone())
            .collect(),
        interrupted,
        trace_time,
        wall_time: t0.elapsed().as_secs_f64(),
    })
}

/// `|t_Ω| / |t_x|` below which a turning point in `p` is a cusp. At a located turning point
/// `t_p` vanishes to 1e-13; at a cusp `t_Ω` vanishes at the same arclength (both `p` and Ω are
/// stationary there), so it is as small, while a smooth turn keeps `t_Ω` of order one.
const CUSP_RATE: f64 = 1e-3;

/// The turning points of the curves in `p`, classified.
fn turning_points(curves: &[FoldCurve]) -> Vec<Cusp> {
    let mut out = Vec::new();
    for (ci, c) in curves.iter().enumerate() {
        if c.kind != CurveKind::Fold {
            continue;
        }
        for (pi, q) in c.points.iter().enumerate() {
            if q.kind != PointKind::Fold {
                continue;
            }
            out.push(Cusp {
                kind: if q.omega_rate <= CUSP_RATE {
                    TurnKind::Cusp
                } else {
                    TurnKind::Turning
                },
                curve: ci,
                point: pi,
                value: q.value,
                omega: q.omega,
                omega_rate: q.omega_rate,
            });
        }
    }
    out
}

/// Every fold frequency (rad/s) of the traced curves at `p`, with the curve it lies on: the
/// extended system solved at fixed `p` from the curves' points around it (a check of the
/// curves against independently located folds).
pub fn folds_at(
    job: &FoldsJob<'_>,
    result: &FoldsResult,
    p: f64,
) -> Result<Vec<(usize, f64)>, FoldsError> {
    let setup = Setup::new(job)?;
    let scaling = curve_scaling(&setup);
    let curves: Vec<_> = result
        .curves
        .iter()
        .map(|c| {
            (
                c.subspaces.clone(),
                c.points
                    .iter()
                    .map(|q| (q.value, q.state.clone()))
                    .collect(),
            )
        })
        .collect();
    Ok(with_system(&setup, |system| {
        states_at(system, &setup.settings, scaling, &curves, p)
            .into_iter()
            .map(|(c, w, _)| (c, w))
            .collect()
    }))
}
