//! `continue`: the response against any numeric configuration key `p` at a fixed excitation
//! frequency Ω, through its folds, with Floquet stability.
//!
//! The continuation sees `p` through a lens (a [`ContinuationProblem`] over the condensed
//! problem at Ω). Three lenses exist; the job picks the fastest that is exact for the key, by
//! building the model at two values of the key and comparing them:
//! - [`LensKind::Elements`]: every nonlinear element's coefficients are proportional to `p`
//!   and nothing else changes (the vehicle's `primary.beta`, through `K_p3 = 8βK_pz/x0²`; a
//!   general system's element `coefficient`). With the forces homogeneous in their
//!   coefficients, `F(Q; p) = (p/p_r) F(Q; p_r)`, so from the problem at a reference `p_r`
//!   and its linear response `g = −R(0; p_r)`:
//!   `R(Q; p) = Q − g + s (R(Q; p_r) − Q + g)`, `s = p/p_r`,
//!   `∂R/∂Q = s J(p_r) + (1 − s) I` and `∂R/∂p = (R(Q; p_r) − Q + g)/p_r` — exact, at the cost
//!   of one evaluation at `p_r`.
//! - [`LensKind::Loads`]: every load is proportional to `p` and nothing else changes (the
//!   vehicle's `excitation.alpha`, `P = αW`): `R(Q; p) = R(Q; p_r) + (1 − s) g`,
//!   `∂R/∂p = −g/p_r`.
//! - [`LensKind::Rebuild`], the generic fallback for any other key (ξ0, ω_s, a mass, …): the
//!   model is rebuilt from the configuration with the key set to `p` (cached for the last
//!   value), and `∂R/∂p` is the central difference `(R(p+h) − R(p−h))/2h` with
//!   `h = 1e-5 |p_end − p_start|` (forward where `p − h` is not a valid value). Its truncation
//!   error is `O(h²)` ≈ 1e-10 of the span's curvature, below the corrector's tolerance; each
//!   Jacobian costs three model builds, so it is slow for large models.

use crate::analysis::stability::{FloquetProblem, Stability, StabilitySettings};
use crate::config::{ConfigError, FrcJob};
use crate::continuation::{
    self, Branch, ContinuationError, ContinuationObserver, ContinuationProblem,
    ContinuationSettings, Outcome, PointKind,
};
use crate::harmonic::hb::{
    build_condensed, condensed_from_modes, BuildError, CondensedHb, HbError, RebuildCause,
};
use crate::harmonic::hb::{HbProblem, Resonance};
use crate::harmonic::response::PeriodicResponse;
use crate::limits::Sig;
use crate::model::nonlinear::NonlinearKind;
use crate::model::Model;
use crate::modes::modal::ModalBasis;
use faer::Mat;
use rayon::prelude::*;
use thiserror::Error;

/// Why a model could not be rebuilt at a parameter value (the cause of
/// [`HbError::Rebuild`]).
#[derive(Debug, Error, Clone, PartialEq)]
pub enum RebuildError {
    /// The configuration with the key set to the value does not load.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The model loads but cannot be turned into a harmonic-balance problem.
    #[error(transparent)]
    Build(#[from] BuildError),
}

/// How the continuation sees the parameter (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum LensKind {
    /// The nonlinear elements' coefficients are proportional to the parameter.
    Elements,
    /// The loads are proportional to the parameter.
    Loads,
    /// The model is rebuilt at every value; `∂R/∂p` by central differences.
    Rebuild,
}

/// `--param KEY=START:END`.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamRange {
    /// The configuration key `p`, dotted (`primary.beta`).
    pub key: String,
    /// First value of `p`, where the continuation starts, in the key's units (finite).
    pub start: f64,
    /// Last value of `p`, in the key's units (finite, not equal to `start`).
    pub end: f64,
}

impl std::str::FromStr for ParamRange {
    type Err = String;
    #[expect(
        clippy::float_cmp,
        reason = "an empty range is one whose two ends are the same number"
    )]
    fn from_str(s: &str) -> Result<Self, String> {
        let (key, range) = s
            .split_once('=')
            .ok_or_else(|| format!("--param {s}: expected KEY=START:END"))?;
        let (a, b) = range
            .split_once(':')
            .ok_or_else(|| format!("--param {s}: expected KEY=START:END"))?;
        let num = |v: &str| {
            v.trim()
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| format!("--param {s}: `{v}` is not a finite number"))
        };
        if key.trim().is_empty() {
            return Err(format!("--param {s}: the key before `=` is empty"));
        }
        let (start, end) = (num(a)?, num(b)?);
        if start == end {
            return Err(format!("--param {s}: START and END must differ"));
        }
        Ok(Self {
            key: key.trim().to_string(),
            start,
            end,
        })
    }
}

/// Builds the job with the key set to a value (the caller applies the configuration's
/// overrides and this one).
pub type Rebuilder<'a> = dyn Fn(f64) -> Result<FrcJob, ConfigError> + Sync + 'a;

/// The step of a continuation's start (at the range's first value `p₀`) that failed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StartStep {
    /// The linear response at `p₀`, the first point's guess.
    LinearResponse,
    /// The linear response over the range, on the 41 values from `p₀` to `end` (and at the
    /// resonances within), which scales the unknowns.
    Scaling {
        /// The range's other end, in the key's units.
        end: f64,
    },
    /// Newton at `p₀` from the linear response (or the first point's evaluation).
    FirstPoint,
    /// The tangent at the converged first point.
    FirstTangent,
}

impl StartStep {
    /// The step, with the key and its values, as a phrase.
    pub fn describe(&self, key: &str, value: f64) -> String {
        let value = Sig(value);
        match self {
            StartStep::LinearResponse => {
                format!("the linear response at {key} = {value} (the first point's guess)")
            }
            StartStep::Scaling { end } => format!(
                "the linear response over {key} = {value}…{} (which scales the unknowns)",
                Sig(*end)
            ),
            StartStep::FirstPoint => {
                format!("Newton at {key} = {value} from the linear response")
            }
            StartStep::FirstTangent => {
                format!("the tangent at the first point at {key} = {value}")
            }
        }
    }

    /// Advice for the step, as a line that starts with a newline (empty where there is none).
    pub fn hint(&self, key: &str, value: f64) -> String {
        let value = Sig(value);
        match self {
            StartStep::FirstPoint => format!(
                "\nhint: the first point is solved at {key} = {value} from the linear response; \
                 start the range where the response is mildly nonlinear (a smaller nonlinear \
                 coefficient or load), or continue in that parameter up to the value wanted"
            ),
            _ => String::new(),
        }
    }
}

/// Traces `lens` from the range's first value as [`continuation::trace_problem`] does, saying
/// which step of the start failed.
fn trace_from_start<L: ContinuationProblem>(
    mut lens: L,
    settings: &ContinuationSettings,
    observer: &mut dyn ContinuationObserver,
) -> Result<Branch, (StartStep, ContinuationError)> {
    let (p0, p1) = (settings.omega_start, settings.omega_end);
    let guess = lens
        .linear_solution(p0)
        .map_err(|e| (StartStep::LinearResponse, e.into()))?;
    let scaling = continuation::bordered::scaling_for(&mut lens, settings)
        .map_err(|e| (StartStep::Scaling { end: p1 }, e.into()))?;
    let direction = if p1 > p0 { 1.0 } else { -1.0 };
    continuation::within(lens, settings, p0, direction, &guess, scaling, observer).map_err(|e| {
        let step = match e {
            ContinuationError::SingularTangent { .. } => StartStep::FirstTangent,
            _ => StartStep::FirstPoint,
        };
        (step, e)
    })
}

/// Why a `continue` job produced nothing.
#[derive(Debug, Error)]
pub enum ContinueError {
    /// The job cannot be built at a value of the range.
    #[error("cannot set up the problem with {key} = {value}: {cause}", value = crate::limits::Sig(*value))]
    Setup {
        /// The configuration key `p`.
        key: String,
        /// The value of `p` at which the build failed, in the key's units.
        value: f64,
        /// Why the build failed (part of this error's text; boxed, to keep the error small).
        cause: Box<ConfigError>,
    },
    /// Building the condensed harmonic-balance problem failed.
    #[error("cannot set up the problem: {0}")]
    Build(#[from] BuildError),
    /// The continuation could not start at `start`: `step` says which step of the start
    /// failed.
    #[error(
        "the continuation in {key} could not start: {}: {cause}{}",
        step.describe(key, *value),
        step.hint(key, *value)
    )]
    Start {
        /// The configuration key `p`.
        key: String,
        /// The value `start` of `p`, in the key's units.
        value: f64,
        /// The step of the start that failed.
        step: StartStep,
        /// The continuation's error (part of this error's text, not a separate cause; boxed,
        /// to keep the error small).
        cause: Box<ContinuationError>,
    },
    /// The continuation failed.
    #[error(transparent)]
    Continuation(#[from] ContinuationError),
    /// Computing the outputs at the points failed.
    #[error("post-processing failed: {0}")]
    Post(#[from] HbError),
}

/// One point of the response against the parameter.
#[derive(Debug, Clone)]
pub struct ContinueRow {
    /// The parameter's value.
    pub value: f64,
    /// Regular point, start, end, or a fold (turning point in `p`).
    pub kind: PointKind,
    /// Newton iterations of the corrector at this point.
    pub iterations: usize,
    /// `‖R‖₂` at the point, in the units of the element coordinates.
    pub residual: f64,
    /// One response per output, in the order of the model's outputs (at Ω).
    pub outputs: Vec<PeriodicResponse>,
    /// The Floquet analysis of the point, when asked for: its multipliers and label, or why
    /// they could not be computed.
    pub floquet: Option<Stability>,
}

/// The result of a `continue` job.
#[derive(Debug, Clone)]
pub struct ContinueResult {
    /// The configuration key `p`.
    pub key: String,
    /// Ω (rad/s).
    pub omega: f64,
    /// How the continuation saw `p`.
    pub lens: LensKind,
    /// The traced branch, in the continuation's unknowns (`omega` holds `p`).
    pub branch: Branch,
    /// One row per point of `branch`, in order.
    pub rows: Vec<ContinueRow>,
    /// Names of the model's outputs, in the order of each row's `outputs`.
    pub output_names: Vec<String>,
    /// Seconds spent tracing the branch (without post-processing and stability).
    pub trace_time: f64,
    /// Seconds for the whole job.
    pub wall_time: f64,
}

/// A model whose every element coefficient is scaled by `s`.
pub fn scaled_elements(model: &Model, s: f64) -> Model {
    let mut m = model.clone();
    for e in &mut m.elements {
        e.kind = match &e.kind {
            NonlinearKind::Cubic { coefficient } => NonlinearKind::Cubic {
                coefficient: coefficient * s,
            },
            NonlinearKind::Polynomial { coefficients } => NonlinearKind::Polynomial {
                coefficients: coefficients.iter().map(|c| c * s).collect(),
            },
            NonlinearKind::ViscousDamper { coefficient } => NonlinearKind::ViscousDamper {
                coefficient: coefficient * s,
            },
            NonlinearKind::CubicDamper { coefficient } => NonlinearKind::CubicDamper {
                coefficient: coefficient * s,
            },
            NonlinearKind::Stop {
                stiffness,
                gap,
                side,
            } => NonlinearKind::Stop {
                stiffness: stiffness * s,
                gap: *gap,
                side: *side,
            },
            NonlinearKind::TanhFriction {
                limit_force,
                epsilon,
            } => NonlinearKind::TanhFriction {
                limit_force: limit_force * s,
                epsilon: *epsilon,
            },
            NonlinearKind::UnilateralSpring {
                stiffness,
                gap,
                side,
            } => NonlinearKind::UnilateralSpring {
                stiffness: stiffness * s,
                gap: *gap,
                side: *side,
            },
            NonlinearKind::HydraulicDamper {
                damping_low,
                damping_high,
                knee_velocity,
            } => NonlinearKind::HydraulicDamper {
                damping_low: damping_low * s,
                damping_high: damping_high * s,
                knee_velocity: *knee_velocity,
            },
            NonlinearKind::ElasticFriction {
                stiffness,
                limit_force,
            } => NonlinearKind::ElasticFriction {
                stiffness: stiffness * s,
                limit_force: limit_force * s,
            },
            NonlinearKind::SeriesHydraulicDamper {
                damping_low,
                damping_high,
                knee_velocity,
                series_stiffness,
            } => NonlinearKind::SeriesHydraulicDamper {
                damping_low: damping_low * s,
                damping_high: damping_high * s,
                knee_velocity: *knee_velocity,
                series_stiffness: series_stiffness * s,
            },
            // f(δ; sC_H, sW) = s f(δ; C_H, W): the Hertz difference law is homogeneous in its
            // coefficient and static load together (δ_s is unchanged, k_H scales by s).
            NonlinearKind::Hertz {
                coefficient,
                static_load,
                input,
            } => NonlinearKind::Hertz {
                coefficient: coefficient * s,
                static_load: static_load * s,
                input: input.clone(),
            },
        };
    }
    m
}

/// A model whose every load is scaled by `s`, the track's irregularity with them (its load on
/// the rail is `−k_H r`).
pub fn scaled_loads(model: &Model, s: f64) -> Model {
    let mut m = model.clone();
    for l in &mut m.loads {
        for (_, a) in &mut l.vector {
            *a *= s;
        }
    }
    if let Some(t) = &mut m.track {
        for (_, r) in &mut t.irregularity {
            for a in r {
                *a *= s;
            }
        }
    }
    m
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(b.abs())
}

fn same_numbers(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| close(*x, *y))
}

fn element_numbers(m: &Model) -> Vec<f64> {
    let mut v = Vec::new();
    for e in &m.elements {
        match &e.kind {
            NonlinearKind::Cubic { coefficient }
            | NonlinearKind::ViscousDamper { coefficient }
            | NonlinearKind::CubicDamper { coefficient } => v.push(*coefficient),
            NonlinearKind::Polynomial { coefficients } => v.extend(coefficients),
            NonlinearKind::Stop { stiffness, gap, .. }
            | NonlinearKind::UnilateralSpring { stiffness, gap, .. } => {
                v.extend([*stiffness, *gap])
            }
            NonlinearKind::TanhFriction {
                limit_force,
                epsilon,
            } => v.extend([*limit_force, *epsilon]),
            NonlinearKind::HydraulicDamper {
                damping_low,
                damping_high,
                knee_velocity,
            } => v.extend([*damping_low, *damping_high, *knee_velocity]),
            NonlinearKind::ElasticFriction {
                stiffness,
                limit_force,
            } => v.extend([*stiffness, *limit_force]),
            NonlinearKind::SeriesHydraulicDamper {
                damping_low,
                damping_high,
                knee_velocity,
                series_stiffness,
            } => v.extend([
                *damping_low,
                *damping_high,
                *knee_velocity,
                *series_stiffness,
            ]),
            NonlinearKind::Hertz {
                coefficient,
                static_load,
                input,
            } => {
                v.extend([*coefficient, *static_load]);
                v.extend(input.harmonics.iter().flat_map(|(_, a)| [a.re, a.im]));
            }
        }
    }
    v
}

fn load_numbers(m: &Model) -> Vec<f64> {
    let track = m
        .track
        .iter()
        .flat_map(|t| t.irregularity.iter().flat_map(|(_, r)| r.iter()))
        .flat_map(|a| [a.re, a.im]);
    m.loads
        .iter()
        .flat_map(|l| l.vector.iter().flat_map(|(_, a)| [a.re, a.im]))
        .chain(track)
        .collect()
}

/// Which lens is exact for a key, from the model at `p_r` and at `p_2 ≠ p_r`: the model at
/// `p_2` must equal the model at `p_r` with the elements (or the loads) scaled by `p_2/p_r`.
pub fn detect_lens(at_ref: &FrcJob, at_other: &FrcJob, p_ref: f64, p_other: f64) -> LensKind {
    let (a, b) = (&at_ref.model, &at_other.model);
    let same_structure = format!("{:?}", a.system) == format!("{:?}", b.system)
        && a.outputs == b.outputs
        && a.elements.len() == b.elements.len()
        && a.elements
            .iter()
            .zip(&b.elements)
            .all(|(x, y)| x.weights == y.weights && x.name == y.name)
        && a.loads.len() == b.loads.len()
        && a.track.is_none()
        && b.track.is_none()
        && at_ref.hb == at_other.hb;
    if p_ref == 0.0 || !same_structure {
        return LensKind::Rebuild;
    }
    let s = p_other / p_ref;
    let loads_same = same_numbers(&load_numbers(a), &load_numbers(b));
    let elems_same = same_numbers(&element_numbers(a), &element_numbers(b));
    if loads_same
        && !elems_same
        && same_numbers(
            &element_numbers(&scaled_elements(a, s)),
            &element_numbers(b),
        )
    {
        return LensKind::Elements;
    }
    if elems_same
        && !loads_same
        && same_numbers(&load_numbers(&scaled_loads(a, s)), &load_numbers(b))
    {
        return LensKind::Loads;
    }
    LensKind::Rebuild
}

/// The analytic lenses: the condensed problem at the reference value, at fixed Ω.
pub struct ScaledLens {
    problem: CondensedHb,
    omega: f64,
    p_ref: f64,
    kind: LensKind,
    /// The linear response `g = −R(0; p_r)`.
    g: Vec<f64>,
    r0: Vec<f64>,
    jw: Vec<f64>,
}

impl ScaledLens {
    /// The lens of `kind` (elements or loads) around the problem at `p_ref`.
    pub fn new(
        mut problem: CondensedHb,
        omega: f64,
        p_ref: f64,
        kind: LensKind,
    ) -> Result<Self, HbError> {
        let n = problem.unknowns();
        let mut r = vec![0.0; n];
        problem.residual(&vec![0.0; n], omega, &mut r)?;
        Ok(Self {
            problem,
            omega,
            p_ref,
            kind,
            g: r.iter().map(|v| -v).collect(),
            r0: vec![0.0; n],
            jw: vec![0.0; n],
        })
    }
}

impl ContinuationProblem for ScaledLens {
    fn unknowns(&self) -> usize {
        self.problem.unknowns()
    }
    fn residual_scale(&self) -> f64 {
        self.problem.residual_scale()
    }
    fn residual(&mut self, x: &[f64], p: f64, r: &mut [f64]) -> Result<(), HbError> {
        self.problem.residual(x, self.omega, &mut self.r0)?;
        let s = p / self.p_ref;
        for i in 0..r.len() {
            r[i] = match self.kind {
                LensKind::Elements => x[i] - self.g[i] + s * (self.r0[i] - x[i] + self.g[i]),
                _ => self.r0[i] + (1.0 - s) * self.g[i],
            };
        }
        Ok(())
    }
    fn residual_and_jacobian(
        &mut self,
        x: &[f64],
        p: f64,
        r: &mut [f64],
        jx: &mut Mat<f64>,
        jp: &mut [f64],
    ) -> Result<(), HbError> {
        self.problem
            .residual_and_jacobian(x, self.omega, &mut self.r0, jx, &mut self.jw)?;
        let s = p / self.p_ref;
        let n = r.len();
        match self.kind {
            LensKind::Elements => {
                for i in 0..n {
                    let force = self.r0[i] - x[i] + self.g[i];
                    r[i] = x[i] - self.g[i] + s * force;
                    jp[i] = force / self.p_ref;
                }
                for j in 0..n {
                    for i in 0..n {
                        jx[(i, j)] *= s;
                    }
                    jx[(j, j)] += 1.0 - s;
                }
            }
            _ => {
                for i in 0..n {
                    r[i] = self.r0[i] + (1.0 - s) * self.g[i];
                    jp[i] = -self.g[i] / self.p_ref;
                }
            }
        }
        Ok(())
    }
    fn linear_solution(&mut self, p: f64) -> Result<Vec<f64>, HbError> {
        let s = match self.kind {
            LensKind::Elements => 1.0,
            _ => p / self.p_ref,
        };
        Ok(self.g.iter().map(|v| v * s).collect())
    }
    fn resonances(&self) -> Vec<Resonance> {
        Vec::new()
    }
}

/// The generic lens: the model rebuilt at each value (see the module docs).
pub struct RebuildLens<'a> {
    key: String,
    build: &'a Rebuilder<'a>,
    omega: f64,
    h: f64,
    cache: Option<(f64, CondensedHb)>,
    r_plus: Vec<f64>,
    r_minus: Vec<f64>,
}

impl<'a> RebuildLens<'a> {
    /// The lens over `build`, differencing with `h = 1e-5·span`.
    pub fn new(
        key: &str,
        build: &'a Rebuilder<'a>,
        omega: f64,
        span: f64,
        at: (f64, CondensedHb),
    ) -> Self {
        let n = at.1.unknowns();
        Self {
            key: key.to_string(),
            build,
            omega,
            h: 1e-5 * span.abs(),
            cache: Some(at),
            r_plus: vec![0.0; n],
            r_minus: vec![0.0; n],
        }
    }

    fn build_at(&self, p: f64) -> Result<CondensedHb, HbError> {
        let err = |e: RebuildError| HbError::Rebuild {
            key: self.key.clone(),
            value: p,
            cause: RebuildCause::new(e),
        };
        let job = (self.build)(p).map_err(|e| err(e.into()))?;
        build_condensed(&job.model, &job.hb)
            .map(|(c, _)| c)
            .map_err(|e| err(e.into()))
    }

    #[expect(
        clippy::float_cmp,
        reason = "a cache keyed by the exact parameter value it was built at"
    )]
    fn at(&mut self, p: f64) -> Result<&mut CondensedHb, HbError> {
        if self.cache.as_ref().is_none_or(|(q, _)| *q != p) {
            let c = self.build_at(p)?;
            self.cache = Some((p, c));
        }
        Ok(&mut self.cache.as_mut().expect("just set").1)
    }
}

impl ContinuationProblem for RebuildLens<'_> {
    fn unknowns(&self) -> usize {
        self.r_plus.len()
    }
    fn residual_scale(&self) -> f64 {
        1.0
    }
    fn residual(&mut self, x: &[f64], p: f64, r: &mut [f64]) -> Result<(), HbError> {
        let w = self.omega;
        self.at(p)?.residual(x, w, r)
    }
    fn residual_and_jacobian(
        &mut self,
        x: &[f64],
        p: f64,
        r: &mut [f64],
        jx: &mut Mat<f64>,
        jp: &mut [f64],
    ) -> Result<(), HbError> {
        let w = self.omega;
        let mut jw = vec![0.0; r.len()];
        self.at(p)?.residual_and_jacobian(x, w, r, jx, &mut jw)?;
        let h = self.h;
        let mut plus = self.build_at(p + h)?;
        plus.residual(x, w, &mut self.r_plus)?;
        let (lo, width) = match self.build_at(p - h) {
            Ok(mut minus) => {
                minus.residual(x, w, &mut self.r_minus)?;
                (self.r_minus.clone(), 2.0 * h)
            }
            Err(_) => (r.to_vec(), h),
        };
        for i in 0..r.len() {
            jp[i] = (self.r_plus[i] - lo[i]) / width;
        }
        Ok(())
    }
    fn linear_solution(&mut self, p: f64) -> Result<Vec<f64>, HbError> {
        let w = self.omega;
        self.at(p)?.linear_solution(w)
    }
    fn resonances(&self) -> Vec<Resonance> {
        Vec::new()
    }
}

/// A `continue` job: the key and its range, Ω, and how to build the model at a value.
pub struct ContinueJob<'a> {
    /// The configuration key `p` and its range.
    pub range: ParamRange,
    /// Ω (rad/s).
    pub omega: f64,
    /// Builds the job (model, settings) at a value of `p`.
    pub build: &'a Rebuilder<'a>,
    /// Force the generic lens (for checking the analytic ones).
    pub force_rebuild: bool,
    /// Floquet settings; `None` skips the stability analysis.
    pub stability: Option<StabilitySettings>,
}

/// The model of the job at `p`, with its modes: by scaling the reference model for the
/// analytic lenses, by rebuilding otherwise.
fn model_at(
    job: &ContinueJob<'_>,
    lens: LensKind,
    reference: &(FrcJob, ModalBasis, f64),
    p: f64,
) -> Result<(Model, Option<ModalBasis>), ContinueError> {
    let s = p / reference.2;
    Ok(match lens {
        LensKind::Elements => (scaled_elements(&reference.0.model, s), None),
        LensKind::Loads => (scaled_loads(&reference.0.model, s), None),
        LensKind::Rebuild => {
            let j = (job.build)(p).map_err(|cause| ContinueError::Setup {
                key: job.range.key.clone(),
                value: p,
                cause: Box::new(cause),
            })?;
            let modes = ModalBasis::new(&j.model.system, j.hb.modes).map_err(BuildError::from)?;
            (j.model, Some(modes))
        }
    })
}

/// Runs the job: chooses the lens, traces the branch from `range.start` to `range.end` at Ω,
/// then evaluates the outputs and the Floquet multipliers at every point (in parallel).
#[expect(
    clippy::float_cmp,
    reason = "`p_ref` is one of p0, p1, copied: identity, not closeness"
)]
pub fn run(
    job: &ContinueJob<'_>,
    observer: &mut dyn ContinuationObserver,
) -> Result<ContinueResult, ContinueError> {
    let t0 = std::time::Instant::now();
    let key = job.range.key.clone();
    let setup = |value: f64| {
        let key = key.clone();
        move |cause: ConfigError| ContinueError::Setup {
            key,
            value,
            cause: Box::new(cause),
        }
    };
    let (p0, p1) = (job.range.start, job.range.end);
    // The reference value: the end of the range farther from zero.
    let p_ref = if p1.abs() >= p0.abs() { p1 } else { p0 };
    let p_other = if p_ref == p1 { p0 } else { p1 };
    let at_ref = (job.build)(p_ref).map_err(setup(p_ref))?;
    if job.stability.is_some() {
        at_ref
            .model
            .refuse_track(crate::jobs::frc::STABILITY, crate::jobs::frc::NO_STABILITY)
            .map_err(|e| ContinueError::Build(e.into()))?;
    }
    let at_other = (job.build)(p_other).map_err(setup(p_other))?;
    let lens = if job.force_rebuild {
        LensKind::Rebuild
    } else {
        detect_lens(&at_ref, &at_other, p_ref, p_other)
    };
    let (problem, modes) = build_condensed(&at_ref.model, &at_ref.hb)?;
    let mut settings: ContinuationSettings = at_ref.continuation.clone();
    settings.omega_start = p0;
    settings.omega_end = p1;
    let t_trace = std::time::Instant::now();
    let traced = match lens {
        LensKind::Rebuild => {
            let start = build_condensed(&at_other.model, &at_other.hb)?.0;
            let start_at = if p_other == p0 {
                (p0, start)
            } else {
                (p_ref, problem.clone())
            };
            let l = RebuildLens::new(&key, job.build, job.omega, p1 - p0, start_at);
            trace_from_start(l, &settings, observer)
        }
        kind => {
            let l = ScaledLens::new(problem.clone(), job.omega, p_ref, kind)?;
            trace_from_start(l, &settings, observer)
        }
    };
    let branch = traced.map_err(|(step, cause)| ContinueError::Start {
        key: key.clone(),
        value: p0,
        step,
        cause: Box::new(cause),
    })?;
    let trace_time = t_trace.elapsed().as_secs_f64();
    let reference = (at_ref, modes, p_ref);
    let symmetry = reference.0.symmetry.clone();
    let rows: Vec<Result<ContinueRow, ContinueError>> = branch
        .points
        .par_iter()
        .map(|pt| {
            let (model, own_modes) = model_at(job, lens, &reference, pt.omega)?;
            let modes = own_modes.as_ref().unwrap_or(&reference.1);
            let hb = &reference.0.hb;
            let mut cond = condensed_from_modes(&model, modes, hb)?;
            let outputs = cond
                .outputs(&pt.unknowns, job.omega)?
                .into_iter()
                .map(|c| PeriodicResponse {
                    coefficients: c,
                    omega: job.omega,
                })
                .collect();
            let floquet = job.stability.as_ref().map(|s| {
                FloquetProblem::for_condensed(
                    modes,
                    cond.receptance(),
                    &model.attachments(),
                    &model.elements,
                    hb.harmonics,
                )
                .with_symmetry(&symmetry)
                .floquet(&pt.unknowns, job.omega, s)
                .into()
            });
            Ok(ContinueRow {
                value: pt.omega,
                kind: pt.kind,
                iterations: pt.iterations,
                residual: pt.residual,
                outputs,
                floquet,
            })
        })
        .collect();
    let rows = rows.into_iter().collect::<Result<Vec<_>, _>>()?;
    Ok(ContinueResult {
        key,
        omega: job.omega,
        lens,
        output_names: reference
            .0
            .model
            .outputs
            .iter()
            .map(|o| o.name.clone())
            .collect(),
        branch,
        rows,
        trace_time,
        wall_time: t0.elapsed().as_secs_f64(),
    })
}

impl ContinueResult {
    /// The failure that ended the branch early, if any.
    pub fn failure(&self) -> Option<&ContinuationError> {
        match &self.branch.outcome {
            Outcome::Failed(e) => Some(e),
            Outcome::Finished(_) => None,
        }
    }
}
