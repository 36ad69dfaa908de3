//! `verify`: the harmonic-balance solution against direct time integration of the full model.
//!
//! At a frequency Ω every solution of the traced branches is taken in turn. Its orbit is first
//! refined with every mode retained (so that the time integration starts on the full model's
//! own periodic orbit, not merely near it — with ξ0 = 0.001 a start that is off by the modal
//! truncation would need thousands of periods to settle), then integrated with HHT-α until the
//! outputs repeat from one period to the next. The last period's harmonics are compared with
//! the harmonic-balance solution as traced.

use crate::analysis::stability::{FloquetProblem, Stability, StabilitySettings};
use crate::continuation::{distinct_solutions_at, solve_at, Branch};
use crate::harmonic::hb::{
    build_condensed, full_response, CondensedHb, HbError, HbProblem, HbSettings,
};
use crate::harmonic::newton::{NewtonError, NewtonSettings};
use crate::harmonic::response::PeriodicResponse;
use crate::model::Model;
use crate::modes::modal::{ModalBasis, ModeSelection};
use crate::reference::compare::{compare, HarmonicComparison};
use crate::reference::timedomain::{
    state_from_coefficients, steady_state, State, SteadyState, StepConvergence, TimeSettings,
};
use serde::Serialize;

/// The check of one harmonic-balance solution.
#[derive(Debug, Clone, Serialize)]
pub struct Verification {
    /// The excitation frequency Ω (rad/s).
    pub omega: f64,
    /// The branch the solution lies on.
    pub branch: usize,
    /// Floquet label of the harmonic-balance solution: `None` when its multipliers could not
    /// be computed ([`crate::analysis::stability::FloquetFailure`]).
    pub stable: Option<bool>,
    /// Largest Floquet multiplier modulus `|μ|` of the harmonic-balance solution
    /// (dimensionless), when the multipliers were computed.
    pub max_multiplier: Option<f64>,
    /// Excitation periods integrated to reach the steady state.
    pub periods: usize,
    /// True when the change per period fell below the time-domain tolerance.
    pub converged: bool,
    /// How the implicit steps' Newton iterations ended.
    pub step_newton: StepConvergence,
    /// Where the integration started.
    pub start: StartOrigin,
    /// The last change per period (fraction of the peak).
    pub change: f64,
    /// Relative difference of the first-harmonic amplitude, worst over the outputs.
    pub first_harmonic_error: f64,
    /// One comparison per harmonic of each user-visible output.
    pub comparisons: Vec<HarmonicComparison>,
    /// Seconds of time integration.
    pub time_s: f64,
}

/// The stage `verify` names when it refuses a flexible track.
pub const TIME_INTEGRATION: &str = "the time integration of verify";

/// The full model's viscous damping matrix (the same damping as the harmonic balance).
pub fn damping_of(model: &Model, modes: &ModalBasis) -> faer::Mat<f64> {
    modes.damping_matrix(&model.system)
}

/// Steady state of the full model at `omega` from `start`: in modal coordinates (every mode)
/// when the damping is proportional, in physical coordinates otherwise.
pub fn full_model_steady_state(
    model: &Model,
    modes: &ModalBasis,
    omega: f64,
    start: &State,
    harmonics: usize,
    settings: &TimeSettings,
) -> SteadyState {
    if modes.is_proportional() {
        crate::reference::timedomain::steady_state_modal(
            model, modes, omega, start, harmonics, settings,
        )
    } else {
        steady_state(
            model,
            &damping_of(model, modes),
            omega,
            start,
            harmonics,
            settings,
        )
    }
}

/// Why the refinement of a start orbit with every mode retained failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RefineFailure {
    /// The harmonic balance with every mode could not be built.
    #[error("the harmonic balance with every mode could not be built: {0}")]
    Build(crate::harmonic::hb::BuildError),
    /// Newton with every mode, from the traced solution, failed.
    #[error("Newton with every mode retained failed: {0}")]
    Solve(NewtonError<HbError>),
    /// The full response of the refined solution could not be rebuilt.
    #[error("the full response of the refined solution could not be rebuilt: {0}")]
    Response(HbError),
}

impl Serialize for RefineFailure {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

/// Where a time integration started.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum StartOrigin {
    /// At rest (`--from-rest`).
    Rest,
    /// On the harmonic-balance orbit refined with every mode retained.
    Refined,
    /// On the traced solution's own full response (its retained modes, with the residual
    /// correction when it is on), because the refinement failed for `reason`.
    Unrefined {
        /// Why the refinement failed.
        reason: RefineFailure,
    },
}

impl std::fmt::Display for StartOrigin {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Rest => write!(f, "from rest"),
            Self::Refined => write!(f, "from the orbit refined with every mode"),
            Self::Unrefined { reason } => {
                write!(
                    f,
                    "from the traced orbit, not refined with every mode ({reason})"
                )
            }
        }
    }
}

/// The solution `x` (of `problem`) refined with every mode retained: Newton at fixed `omega`
/// to `‖R‖∞ ≤ 1e-11` (relative, at most 20 updates), and its full-model response.
fn refined_start(
    model: &Model,
    hb: &HbSettings,
    x: &[f64],
    omega: f64,
    scaling: crate::continuation::Scaling,
) -> Result<State, RefineFailure> {
    let mut all = hb.clone();
    all.modes = ModeSelection::All;
    let (mut pa, ma) = build_condensed(model, &all).map_err(RefineFailure::Build)?;
    let tight = NewtonSettings {
        max_iterations: 20,
        tolerance: 1e-11,
    };
    let (xa, _) = solve_at(&mut pa, omega, x, scaling, &tight).map_err(RefineFailure::Solve)?;
    let full =
        full_response(&mut pa, model, &ma, false, &xa, omega).map_err(RefineFailure::Response)?;
    Ok(state_from_coefficients(&full, omega))
}

/// The full-model orbit to start the time integration from: the solution `x` (of `problem`),
/// refined with every mode retained when possible, and where it came from (with the reason when
/// the refinement failed and the traced orbit's own full response is used instead).
///
/// # Errors
/// The traced orbit's full response failed too.
pub fn start_state(
    model: &Model,
    hb: &HbSettings,
    problem: &mut CondensedHb,
    modes: &ModalBasis,
    x: &[f64],
    omega: f64,
    scaling: crate::continuation::Scaling,
) -> Result<(State, StartOrigin), HbError> {
    match refined_start(model, hb, x, omega, scaling) {
        Ok(s) => Ok((s, StartOrigin::Refined)),
        Err(reason) => {
            let full = full_response(problem, model, modes, hb.residual_correction, x, omega)?;
            Ok((
                state_from_coefficients(&full, omega),
                StartOrigin::Unrefined { reason },
            ))
        }
    }
}

/// Verifies every solution of `branches` at `omega` (only the stable ones with
/// `stable_only`).
#[allow(clippy::too_many_arguments)]
pub fn verify_at(
    model: &Model,
    hb: &HbSettings,
    problem: &mut CondensedHb,
    modes: &ModalBasis,
    branches: &[Branch],
    omega: f64,
    settings: &TimeSettings,
    from_rest: bool,
    stable_only: bool,
) -> Result<Vec<Verification>, HbError> {
    model.refuse_track(
        TIME_INTEGRATION,
        "check the harmonic balance without verify",
    )?;
    crate::model::nonlinear::refuse_hysteresis(&model.elements, TIME_INTEGRATION)?;
    let names: Vec<String> = model.outputs.iter().map(|o| o.name.clone()).collect();
    let fp = FloquetProblem::for_condensed(
        modes,
        problem.receptance(),
        &model.attachments(),
        &model.elements,
        hb.harmonics,
    )
    .with_quasi_static_above(omega, StabilitySettings::default().cut_tolerance);
    let newton = NewtonSettings {
        max_iterations: 20,
        tolerance: 1e-11,
    };
    let mut out = Vec::new();
    for (bi, x) in distinct_solutions_at(problem, branches, omega, &newton) {
        let b = &branches[bi];
        let hbo: Vec<PeriodicResponse> = problem
            .outputs(&x, omega)?
            .into_iter()
            .map(|c| PeriodicResponse {
                coefficients: c,
                omega,
            })
            .collect();
        let fl = Stability::from(fp.floquet(&x, omega, &StabilitySettings::default()));
        if stable_only && fl.stable() != Some(true) {
            continue;
        }
        let (start, origin) = if from_rest {
            (
                State {
                    x: vec![0.0; model.system.dofs()],
                    v: vec![0.0; model.system.dofs()],
                },
                StartOrigin::Rest,
            )
        } else {
            start_state(model, hb, problem, modes, &x, omega, b.scaling)?
        };
        let t0 = std::time::Instant::now();
        let ss: SteadyState =
            full_model_steady_state(model, modes, omega, &start, hb.harmonics, settings);
        let time_s = t0.elapsed().as_secs_f64();
        let (comparisons, first_harmonic_error) = compare(&names, &hbo, &ss.outputs);
        out.push(Verification {
            omega,
            branch: bi,
            stable: fl.stable(),
            max_multiplier: fl.computed().map(|f| f.max_abs),
            periods: ss.periods,
            converged: ss.converged,
            step_newton: ss.newton,
            start: origin,
            change: ss.change,
            first_harmonic_error,
            comparisons,
            time_s,
        });
    }
    Ok(out)
}

/// One step of a stepped-frequency sweep in the time domain.
#[derive(Debug, Clone, Serialize)]
pub struct SweepStep {
    /// The excitation frequency Ω of the step (rad/s).
    pub omega: f64,
    /// Excitation periods integrated at this step.
    pub periods: usize,
    /// True when the change per period fell below the time-domain tolerance.
    pub converged: bool,
    /// How the implicit steps' Newton iterations ended at this frequency.
    pub step_newton: StepConvergence,
    /// First-harmonic amplitude of each output.
    pub amplitudes: Vec<f64>,
}

/// A stepped-frequency time simulation over `omegas` (in order), carrying the state from
/// each frequency to the next and starting from rest; `progress` is called after each step.
pub fn stepped_sweep(
    model: &Model,
    modes: &ModalBasis,
    omegas: &[f64],
    harmonics: usize,
    settings: &TimeSettings,
    progress: &mut dyn FnMut(usize, usize),
) -> Vec<SweepStep> {
    let n = model.system.dofs();
    let mut state = State {
        x: vec![0.0; n],
        v: vec![0.0; n],
    };
    let mut out = Vec::new();
    for (i, &w) in omegas.iter().enumerate() {
        let ss = full_model_steady_state(model, modes, w, &state, harmonics, settings);
        out.push(SweepStep {
            omega: w,
            periods: ss.periods,
            converged: ss.converged,
            step_newton: ss.newton,
            amplitudes: ss.outputs.iter().map(|o| o.amplitude(1)).collect(),
        });
        state = ss.state;
        progress(i + 1, omegas.len());
    }
    out
}
