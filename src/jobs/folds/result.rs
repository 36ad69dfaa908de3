//! The typed result of a `folds` job: its fold and branch-point curves (points in (p, Ω),
//! Ω in rad/s, `p` in the key's units), the cusps and turning points on them, the report of
//! each seed, and the errors that stop a job.

use super::family::FamilyKind;
use crate::config::ConfigError;
use crate::continuation::{ContinuationError, ContinuationStats, Outcome, PointKind, StopReason};
use crate::harmonic::hb::{BuildError, HbError};
use crate::harmonic::newton::NewtonError;
use crate::harmonic::response::PeriodicResponse;
use crate::jobs::parameter::{ParamRange, Rebuilder};
use crate::limits::Sig;
use faer::Mat;
use thiserror::Error;

/// The subspaces `(P_x, P_v)` a fold system is restricted to (see [`super::extended::FoldSystem::restrict`]).
pub type Subspaces = (Mat<f64>, Mat<f64>);

/// Why a `folds` job produced nothing.
#[derive(Debug, Error)]
pub enum FoldsError {
    /// The model cannot be built at a value of the range (an unknown or non-numeric key, or a
    /// value the key does not admit).
    #[error("--param {key}={start}:{end}: cannot set up the problem at {key} = {value}: {cause}", start = crate::limits::Sig(*start), end = crate::limits::Sig(*end), value = crate::limits::Sig(*value))]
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
    #[error("--param {key}={start}:{end}: the range must be two distinct finite values", start = crate::limits::Sig(*start), end = crate::limits::Sig(*end))]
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
    /// The extended unknowns `(a, b, Ω/s_Ω)` (see [`super::extended::FoldSystem`]).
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
    #[error("at Ω = {omega} rad/s: {source}", omega = crate::limits::Sig(*omega))]
    Evaluation {
        /// The fold's Ω (rad/s).
        omega: f64,
        /// Why.
        source: HbError,
    },
    /// The Jacobian at the fold has no computable null vector.
    #[error("at Ω = {omega} rad/s: the Jacobian's null vector could not be computed", omega = crate::limits::Sig(*omega))]
    NullVector {
        /// The fold's Ω (rad/s).
        omega: f64,
    },
    /// Newton on the extended system at the seed's `p` did not converge.
    #[error("at Ω = {omega} rad/s: {source}", omega = crate::limits::Sig(*omega))]
    NotConverged {
        /// The fold's Ω (rad/s).
        omega: f64,
        /// The last Newton failure.
        source: NewtonError<HbError>,
    },
    /// The curve from the converged seed could not be traced.
    #[error("at Ω = {omega} rad/s: {source}", omega = crate::limits::Sig(*omega))]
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
            "the step fell below min_step = {} at {key} = {} (last corrector: {last})",
            Sig(*min_step),
            Sig(*omega)
        ),
        ContinuationError::SingularTangent { omega, pivot } => format!(
            "the tangent could not be computed at {key} = {} (singular bordered Jacobian: \
             {pivot})",
            Sig(*omega)
        ),
        ContinuationError::Interrupted { omega } => {
            format!("interrupted at {key} = {}", Sig(*omega))
        }
        ContinuationError::StartNotConverged { omega, failure } => {
            format!(
                "the seed at {key} = {} did not converge: {failure}",
                Sig(*omega)
            )
        }
        ContinuationError::EndNotConverged { omega, failure } => format!(
            "the end point at the range's boundary {key} = {} did not converge: {failure}",
            Sig(*omega)
        ),
        // Evaluation errors name their key already.
        other => other.to_string(),
    }
}
