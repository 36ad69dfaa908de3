//! What a run produces: the points of a branch, why the run ended (a typed outcome that
//! carries the numbers), the work it took, and the scaling its step lengths are measured in.

use crate::harmonic::hb::HbError;
use crate::harmonic::newton::NewtonError;
use serde::Serialize;
use thiserror::Error;

/// What kind of point a branch point is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum PointKind {
    /// The first point of the branch.
    Start,
    /// An ordinary continuation point.
    Regular,
    /// A located fold (turning point in the continuation parameter).
    Fold,
    /// The last point, solved exactly at a boundary of the range.
    End,
}

/// One converged point of a branch.
#[derive(Debug, Clone, PartialEq)]
pub struct BranchPoint {
    /// The continuation parameter: the excitation frequency Ω (rad/s) for a frequency
    /// response, the parameter's value in its own units otherwise.
    pub omega: f64,
    /// The unknowns of the problem (for the condensed problem, element coefficients in m).
    pub unknowns: Vec<f64>,
    /// Unit tangent in scaled units, oriented along the branch; its last entry is the
    /// parameter's part.
    pub tangent: Vec<f64>,
    /// `‖R‖₂` at the point, in the residual's units.
    pub residual: f64,
    /// Newton updates that the point took.
    pub iterations: usize,
    /// Arclength step (scaled) that led to the point.
    pub step: f64,
    /// Start, regular, fold or end.
    pub kind: PointKind,
}

/// Why a run stopped normally.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "reason", rename_all = "snake_case")]
pub enum StopReason {
    /// The branch reached `omega_end`.
    ReachedEnd,
    /// The branch turned back and left the range through `omega_start`.
    LeftRange {
        /// The boundary it left through (`omega_start`), in the parameter's units (rad/s for Ω).
        omega: f64,
    },
    /// `max_points` points were computed.
    MaxPoints,
    /// The branch is a closed loop (an isola): it came back to its first point.
    ClosedLoop,
    /// The branch came back onto a stretch of itself that it had already traced, away from its
    /// first point (it entered a loop after a tail: after a jump between two sheets that pass
    /// closer than a step); it stops there rather than going round again. `omega` is where.
    Retraced {
        /// The parameter's value where it stopped (rad/s for Ω).
        omega: f64,
    },
}

/// Why the corrector's last attempt at a step was rejected.
#[derive(Debug, Clone, PartialEq)]
pub enum CorrectorFailure {
    /// Newton on the arclength hyperplane failed.
    Newton(NewtonError<HbError>),
    /// Newton converged, but the tangent turned by `angle` (rad), more than the settings'
    /// `max_angle`.
    Turned {
        /// Angle between the old and new unit tangents (rad, scaled units).
        angle: f64,
        /// The settings' limit `max_angle` (rad).
        max_angle: f64,
    },
}

impl CorrectorFailure {
    /// The corrector's last residual norm `‖R‖∞` (scaled), when Newton reported one: not
    /// converged or diverged. `None` for a turn, a singular Jacobian or a failed evaluation.
    pub fn residual(&self) -> Option<f64> {
        match self {
            Self::Newton(
                NewtonError::NotConverged { residual, .. } | NewtonError::Diverged { residual, .. },
            ) => Some(*residual),
            _ => None,
        }
    }
}

impl std::fmt::Display for CorrectorFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Newton(e) => write!(f, "{e}"),
            Self::Turned { angle, .. } => write!(f, "tangent turned by {angle:.3} rad"),
        }
    }
}

/// Why a run failed after it had started; the points computed so far are kept.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ContinuationError {
    /// The first point did not converge, even after the retries.
    #[error("the first point at {omega} did not converge: {failure} (after more Newton iterations \
         and a homotopy from the linear response); try a start where the response is closer \
         to linear — a smaller load or nonlinear coefficient, or `railvib continue` in that \
         key from a small value — or more harmonics and time samples", omega = crate::limits::Sig(*omega))]
    StartNotConverged {
        /// The parameter at the first point (rad/s for Ω; the key's value otherwise).
        omega: f64,
        /// The last Newton failure (its text is part of this message, not a separate cause).
        failure: NewtonError<HbError>,
    },
    /// The step was halved below `min_step` without a converged corrector.
    #[error("the step fell below min_step = {min_step} at Ω = {omega} rad/s (last corrector: {last})", min_step = crate::limits::Sig(*min_step), omega = crate::limits::Sig(*omega))]
    StepTooSmall {
        /// The parameter at the last converged point (rad/s for Ω; the key's value otherwise).
        omega: f64,
        /// The settings' minimum step (scaled arclength).
        min_step: f64,
        /// The last step tried (scaled arclength), whose halving fell below `min_step`.
        step: f64,
        /// Why that step was rejected; [`CorrectorFailure::residual`] gives its residual.
        last: CorrectorFailure,
    },
    /// The point placed on the range's boundary did not converge.
    #[error("the end point at the range's boundary {omega} did not converge: {failure}; the branch \
         stops at its last converged point", omega = crate::limits::Sig(*omega))]
    EndNotConverged {
        /// The boundary value of the parameter (rad/s for Ω; the key's value otherwise).
        omega: f64,
        /// The last Newton failure (its text is part of this message, not a separate cause).
        failure: NewtonError<HbError>,
    },
    /// The bordered Jacobian was singular, so no tangent exists there.
    #[error("the tangent could not be computed at Ω = {omega} rad/s (singular bordered Jacobian: \
         {pivot})", omega = crate::limits::Sig(*omega))]
    SingularTangent {
        /// The parameter at the point (rad/s for Ω; the key's value otherwise).
        omega: f64,
        /// The factorisation's smallest pivot.
        pivot: crate::linalg::LuError,
    },
    /// The residual or its Jacobian could not be evaluated.
    #[error(transparent)]
    Evaluation(#[from] HbError),
    /// The observer asked the run to stop (an interrupt from the user, a time budget).
    #[error("interrupted at Ω = {omega} rad/s", omega = crate::limits::Sig(*omega))]
    Interrupted {
        /// The parameter at the last converged point (rad/s for Ω; the key's value otherwise).
        omega: f64,
    },
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// It stopped for a normal reason.
    Finished(StopReason),
    /// It failed; the branch holds every point computed before.
    Failed(ContinuationError),
}

/// Work counted over a run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct ContinuationStats {
    /// Points on the branch (folds and end points included).
    pub points: usize,
    /// Folds located.
    pub folds: usize,
    /// Newton updates over all corrector solves (rejected ones included).
    pub newton_iterations: usize,
    /// Residual-and-Jacobian evaluations.
    pub jacobian_evaluations: usize,
    /// LU factorisations (Newton updates and tangents).
    pub factorizations: usize,
    /// Steps rejected (corrector failure or excessive turn).
    pub rejected_steps: usize,
}

/// The scaling of unknowns, parameter and residual (see the module docs of [`super`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Scaling {
    /// `s_x`, in the unknowns' units.
    pub unknowns: f64,
    /// `s_p`, the parameter's span (rad/s for Ω).
    pub omega: f64,
    /// Residual divisor of the tangent and branch-point matrices: `s_x` times the problem's
    /// residual scale. (The correctors' convergence test divides by each point's own scale
    /// instead: `crate::continuation::method`.)
    pub residual: f64,
}

/// A traced branch: its points, in order, and how the run ended.
#[derive(Debug, Clone)]
pub struct Branch {
    /// The converged points, in the order traced.
    pub points: Vec<BranchPoint>,
    /// Why the run ended.
    pub outcome: Outcome,
    /// Work counted over the run.
    pub stats: ContinuationStats,
    /// The scaling the tangents and steps are measured in.
    pub scaling: Scaling,
}

impl Outcome {
    /// True when the run covered what it was asked to: it did not fail and did not stop at
    /// `max_points` (both are early stops, exit code 2 on the command line).
    pub fn is_complete(&self) -> bool {
        !matches!(
            self,
            Outcome::Failed(_) | Outcome::Finished(StopReason::MaxPoints)
        )
    }
}

impl Branch {
    /// Indices of the located folds.
    pub fn fold_indices(&self) -> Vec<usize> {
        self.points
            .iter()
            .enumerate()
            .filter(|(_, p)| p.kind == PointKind::Fold)
            .map(|(i, _)| i)
            .collect()
    }
}
