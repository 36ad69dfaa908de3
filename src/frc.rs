//! A frequency-response job: build the condensed problem of a model, trace the branch, and
//! post-process every point into the outputs' harmonics.

use crate::config::FrcJob;
use crate::continuation::{self, Branch, ContinuationError, ContinuationObserver, PointKind};
use crate::hb::{build_condensed, BuildError, HbError, HbProblem};
use crate::response::PeriodicResponse;
use thiserror::Error;

/// Facts about the problem that was solved, for the record.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ProblemInfo {
    /// DOFs of the structure.
    pub dofs: usize,
    /// Nonlinear elements N_e.
    pub elements: usize,
    /// Unknowns of the condensed problem, N_e·(2H+1).
    pub unknowns: usize,
    /// Harmonics H.
    pub harmonics: usize,
    /// AFT samples per period.
    pub time_samples: usize,
    /// Modes retained by the modal receptance.
    pub modes_retained: usize,
    /// Rigid-body modes found.
    pub rigid_body_modes: usize,
    /// "modal" or "direct".
    pub receptance: &'static str,
    /// Residual flexibility correction applied.
    pub residual_correction: bool,
    /// Natural frequencies of the retained modes (rad/s).
    pub natural_frequencies: Vec<f64>,
}

/// One post-processed point.
#[derive(Debug, Clone)]
pub struct FrcRow {
    pub omega: f64,
    pub kind: PointKind,
    pub iterations: usize,
    pub residual: f64,
    /// One response per output, in the order of the model's outputs.
    pub outputs: Vec<PeriodicResponse>,
}

/// The result of a frequency-response job.
#[derive(Debug, Clone)]
pub struct FrcResult {
    pub branch: Branch,
    pub rows: Vec<FrcRow>,
    pub output_names: Vec<String>,
    pub info: ProblemInfo,
    /// Seconds spent building the problem and tracing, post-processing included.
    pub wall_time: f64,
}

/// Why a job produced no branch at all.
#[derive(Debug, Error)]
pub enum FrcError {
    #[error("cannot set up the problem: {0}")]
    Build(#[from] BuildError),
    #[error(transparent)]
    Continuation(#[from] ContinuationError),
    #[error("post-processing failed: {0}")]
    Post(#[from] HbError),
}

/// Runs the job: builds the condensed problem, traces from `omega_start` to `omega_end` and
/// evaluates every output at every point.
pub fn run(job: &FrcJob, observer: &mut dyn ContinuationObserver) -> Result<FrcResult, FrcError> {
    let t0 = std::time::Instant::now();
    let (mut problem, modes) = build_condensed(&job.model, &job.hb)?;
    let info = ProblemInfo {
        dofs: job.model.system.dofs(),
        elements: job.model.elements.len(),
        unknowns: problem.unknowns(),
        harmonics: job.hb.harmonics,
        time_samples: problem.samples(),
        modes_retained: modes.retained,
        rigid_body_modes: modes.rigid,
        receptance: if problem.receptance().is_modal() {
            "modal"
        } else {
            "direct"
        },
        residual_correction: job.hb.residual_correction && problem.receptance().is_modal(),
        natural_frequencies: modes.omega[..modes.retained].to_vec(),
    };
    let branch = continuation::trace(&mut problem, &job.continuation, observer)?;
    let rows = post_process(&mut problem, &branch)?;
    Ok(FrcResult {
        branch,
        rows,
        output_names: job.model.outputs.iter().map(|o| o.name.clone()).collect(),
        info,
        wall_time: t0.elapsed().as_secs_f64(),
    })
}

/// Evaluates every output at every point of a branch.
pub fn post_process<P: HbProblem>(
    problem: &mut P,
    branch: &Branch,
) -> Result<Vec<FrcRow>, HbError> {
    branch
        .points
        .iter()
        .map(|p| {
            let outs = problem.outputs(&p.unknowns, p.omega)?;
            Ok(FrcRow {
                omega: p.omega,
                kind: p.kind,
                iterations: p.iterations,
                residual: p.residual,
                outputs: outs
                    .into_iter()
                    .map(|c| PeriodicResponse {
                        coefficients: c,
                        omega: p.omega,
                    })
                    .collect(),
            })
        })
        .collect()
}
