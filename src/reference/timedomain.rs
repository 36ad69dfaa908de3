//! Direct time integration of the full model — every DOF, the same damping, the same
//! nonlinear elements — as an independent check of the harmonic-balance orbits.
//!
//! `M ẍ + C ẋ + K x + Σ_l b_l f_l(b_lᵀx, b_lᵀẋ) = p(t)` is integrated by the HHT-α method
//! (Hilber, Hughes & Taylor 1977) with `α ∈ [−1/3, 0]`, `β = (1 − α)²/4`, `γ = (1 − 2α)/2`:
//! second-order accurate, unconditionally stable, and with numerical damping of the
//! unresolved high-frequency modes (the spring chains' upper modes) for α < 0. Each step solves
//! the implicit equation by Newton; the constant part of its Jacobian,
//! `A = M/(βΔt²) + (1+α)(γ/(βΔt) C + K)`, is factored once per frequency, and the rank-N_e
//! nonlinear part is added by the Woodbury identity, so a step costs one triangular solve per
//! Newton iteration.

use crate::harmonic::response::PeriodicResponse;
use crate::model::Model;
use faer::linalg::solvers::Solve;
use faer::Mat;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

fn default_steps() -> usize {
    256
}
fn default_max_periods() -> usize {
    300
}
fn default_min_periods() -> usize {
    3
}
fn default_tolerance() -> f64 {
    1e-6
}
fn default_alpha() -> f64 {
    -0.05
}

/// Settings of the time integration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeSettings {
    /// Steps per excitation period. Default 256: the period error of the scheme is then
    /// about 5e-5, a small fraction of a lightly damped resonance's bandwidth.
    #[serde(default = "default_steps")]
    pub steps_per_period: usize,
    /// Most periods before giving up on steady state. Default 300.
    #[serde(default = "default_max_periods")]
    pub max_periods: usize,
    /// Fewest periods. Default 3.
    #[serde(default = "default_min_periods")]
    pub min_periods: usize,
    /// Steady state when the outputs change by less than this fraction of their peak from one
    /// period to the next. Default 1e-6.
    #[serde(default = "default_tolerance")]
    pub tolerance: f64,
    /// HHT α ∈ [−1/3, 0]. Default −0.05.
    #[serde(default = "default_alpha")]
    pub alpha: f64,
}

impl Default for TimeSettings {
    fn default() -> Self {
        Self {
            steps_per_period: default_steps(),
            max_periods: default_max_periods(),
            min_periods: default_min_periods(),
            tolerance: default_tolerance(),
            alpha: default_alpha(),
        }
    }
}

/// Most Newton iterations of one implicit step. The constant part of the step's Jacobian is
/// exact and the rank-N_e rest is updated at every iteration, so a step converges
/// quadratically, in 2–4 iterations from the constant-acceleration predictor; a dozen without
/// convergence means the step is too long for the nonlinearity.
pub const STEP_NEWTON_ITERATIONS: usize = 12;

/// A step's Newton iteration has converged when its last correction is at most this fraction
/// of the state, `‖δ‖∞ ≤ 1e-13 ‖x‖∞`: a few hundred times the double-precision round-off of the
/// update.
pub const STEP_NEWTON_TOLERANCE: f64 = 1e-13;

/// How the implicit steps' Newton iterations ended over an integration: a step whose iteration
/// stops at [`STEP_NEWTON_ITERATIONS`] with its last correction `‖δ‖∞ / ‖x‖∞` still above
/// [`STEP_NEWTON_TOLERANCE`] is kept (the integration goes on from it), and counted here.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct StepConvergence {
    /// Steps whose Newton iteration did not converge.
    pub unconverged_steps: usize,
    /// The first of them (0-based index among the steps of the run), if any.
    pub first_unconverged: Option<usize>,
    /// The largest last relative correction `‖δ‖∞ / ‖x‖∞` among them (0 when every step
    /// converged); a non-finite value means the iteration diverged.
    pub worst_correction: f64,
}

impl StepConvergence {
    /// True when every step's Newton iteration converged.
    pub fn all_converged(&self) -> bool {
        self.unconverged_steps == 0
    }

    /// Records a step `step` whose iteration ended with the relative correction `correction`.
    fn record(&mut self, step: usize, correction: f64) {
        self.unconverged_steps += 1;
        self.first_unconverged.get_or_insert(step);
        if correction.is_nan() || correction > self.worst_correction {
            self.worst_correction = correction;
        }
    }

    /// Adds the counts of a later run of `offset` steps into `self`.
    fn absorb(&mut self, later: &StepConvergence, offset: usize) {
        if let Some(first) = later.first_unconverged {
            self.first_unconverged.get_or_insert(first + offset);
        }
        self.unconverged_steps += later.unconverged_steps;
        if later.worst_correction.is_nan() || later.worst_correction > self.worst_correction {
            self.worst_correction = later.worst_correction;
        }
    }
}

impl std::fmt::Display for StepConvergence {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.first_unconverged {
            None => write!(f, "every step's Newton iteration converged"),
            Some(first) => write!(
                f,
                "the Newton iteration of {} time step(s) did not converge in {} iterations \
                 (first at step {first}, worst last correction {:.1e} of the state)",
                self.unconverged_steps, STEP_NEWTON_ITERATIONS, self.worst_correction
            ),
        }
    }
}

/// The end state of an integration and how its steps' Newton iterations ended.
#[derive(Debug, Clone)]
pub struct Integrated {
    /// The state after the last step.
    pub state: State,
    /// The steps' Newton outcome.
    pub newton: StepConvergence,
}

/// A callback after each time step: step index, displacements, velocities.
pub type Sampler<'s> = dyn FnMut(usize, &[f64], &[f64]) + 's;

/// The state of the structure at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    /// Displacements x, one per DOF (m; rad on rotational DOFs).
    pub x: Vec<f64>,
    /// Velocities ẋ, one per DOF (m/s; rad/s on rotational DOFs).
    pub v: Vec<f64>,
}

/// The result of integrating to steady state at one frequency.
#[derive(Debug, Clone)]
pub struct SteadyState {
    /// Ω (rad/s).
    pub omega: f64,
    /// Periods integrated.
    pub periods: usize,
    /// True when the change per period fell below the tolerance.
    pub converged: bool,
    /// How the implicit steps' Newton iterations ended.
    pub newton: StepConvergence,
    /// The last change per period (fraction of the peak).
    pub change: f64,
    /// Fourier coefficients of each output over the last period (same layout as the harmonic
    /// balance), with `harmonics` harmonics.
    pub outputs: Vec<PeriodicResponse>,
    /// The state at the end (a whole number of periods, so phase 0 of the excitation).
    pub state: State,
    /// Total time steps taken.
    pub steps: usize,
}

/// An HHT-α integrator of a model at one excitation frequency.
pub struct Integrator<'a> {
    model: &'a Model,
    damping: Mat<f64>,
    omega: f64,
    dt: f64,
    alpha: f64,
    beta: f64,
    gamma: f64,
    lu: faer::linalg::solvers::PartialPivLu<f64>,
    /// `A⁻¹ B` (n × N_e).
    z: Mat<f64>,
    /// Dense element weight vectors, `B` (n × N_e).
    b: Mat<f64>,
    /// `Bᵀ A⁻¹ B` (N_e × N_e).
    btz: Mat<f64>,
    /// Load amplitudes per harmonic: (harmonic, dense complex vector).
    loads: Vec<(usize, Vec<num_complex::Complex64>)>,
}

impl<'a> Integrator<'a> {
    /// Prepares the integration of `model` with viscous damping `damping` at `omega` (rad/s).
    pub fn new(model: &'a Model, damping: Mat<f64>, omega: f64, settings: &TimeSettings) -> Self {
        let n = model.system.dofs();
        let alpha = settings.alpha.clamp(-1.0 / 3.0, 0.0);
        let beta = (1.0 - alpha) * (1.0 - alpha) / 4.0;
        let gamma = (1.0 - 2.0 * alpha) / 2.0;
        let dt = 2.0 * PI / omega / settings.steps_per_period as f64;
        let m = model.system.mass();
        let k = model.system.stiffness();
        let a = Mat::from_fn(n, n, |i, j| {
            m[(i, j)] / (beta * dt * dt)
                + (1.0 + alpha) * (gamma / (beta * dt) * damping[(i, j)] + k[(i, j)])
        });
        let lu = a.partial_piv_lu();
        let ne = model.elements.len();
        let mut b = Mat::<f64>::zeros(n, ne);
        for (l, e) in model.elements.iter().enumerate() {
            for &(i, w) in e.weights.entries() {
                b[(i, l)] += w;
            }
        }
        let mut z = b.clone();
        lu.solve_in_place(z.as_mut());
        let btz = b.transpose() * &z;
        let loads = model
            .attachments()
            .loads
            .into_iter()
            .map(|l| {
                let mut v = vec![num_complex::Complex64::new(0.0, 0.0); n];
                for (i, c) in l.vector {
                    v[i] += c;
                }
                (l.harmonic, v)
            })
            .collect();
        Self {
            model,
            damping,
            omega,
            dt,
            alpha,
            beta,
            gamma,
            lu,
            z,
            b,
            btz,
            loads,
        }
    }

    fn load(&self, t: f64, out: &mut [f64]) {
        harmonic_load(&self.loads, self.omega, t, out);
    }

    /// Internal force `C v + K x + Σ b f(bᵀx, bᵀv)` at time `t` (s, which an element's known
    /// input depends on) into `out`, and the elements' tangents.
    fn internal(
        &self,
        t: f64,
        x: &[f64],
        v: &[f64],
        out: &mut [f64],
        kt: &mut [f64],
        ct: &mut [f64],
    ) {
        let n = x.len();
        let k = self.model.system.stiffness();
        for i in 0..n {
            let mut s = 0.0;
            for j in 0..n {
                s += k[(i, j)] * x[j] + self.damping[(i, j)] * v[j];
            }
            out[i] = s;
        }
        for (l, e) in self.model.elements.iter().enumerate() {
            let q = e.weights.dot(x);
            let qd = e.weights.dot(v);
            let (f, dk, dc) = e.evaluate_at(q, qd, self.omega * t, self.omega);
            kt[l] = dk;
            ct[l] = dc;
            for &(i, w) in e.weights.entries() {
                out[i] += w * f;
            }
        }
    }

    /// The acceleration that satisfies the equation of motion at `(t, x, v)`.
    fn acceleration(&self, t: f64, x: &[f64], v: &[f64]) -> Vec<f64> {
        let n = x.len();
        let ne = self.model.elements.len();
        let mut f = vec![0.0; n];
        let mut p = vec![0.0; n];
        let (mut kt, mut ct) = (vec![0.0; ne], vec![0.0; ne]);
        self.internal(t, x, v, &mut f, &mut kt, &mut ct);
        self.load(t, &mut p);
        let mut rhs = Mat::from_fn(n, 1, |i, _| p[i] - f[i]);
        self.model
            .system
            .mass()
            .partial_piv_lu()
            .solve_in_place(rhs.as_mut());
        (0..n).map(|i| rhs[(i, 0)]).collect()
    }

    /// Integrates `periods` periods from `state` (at phase 0), calling `sample` after each
    /// step with the step index and the state.
    pub fn integrate(
        &self,
        state: &State,
        periods: usize,
        steps_per_period: usize,
        sample: &mut Sampler<'_>,
    ) -> Integrated {
        let n = state.x.len();
        let ne = self.model.elements.len();
        let (al, be, ga, dt) = (self.alpha, self.beta, self.gamma, self.dt);
        let mut x = state.x.clone();
        let mut v = state.v.clone();
        let mut newton = StepConvergence::default();
        let mut a = self.acceleration(0.0, &x, &v);
        let (mut kt, mut ct) = (vec![0.0; ne], vec![0.0; ne]);
        let mut f_old = vec![0.0; n];
        self.internal(0.0, &x, &v, &mut f_old, &mut kt, &mut ct);
        let mut p_old = vec![0.0; n];
        self.load(0.0, &mut p_old);
        let mut p_new = vec![0.0; n];
        let mut f_new = vec![0.0; n];
        let m = self.model.system.mass();
        let total = periods * steps_per_period;
        for step in 0..total {
            let t_new = (step + 1) as f64 * dt;
            self.load(t_new, &mut p_new);
            // Predictor: constant acceleration.
            let mut xn: Vec<f64> = (0..n)
                .map(|i| x[i] + dt * v[i] + dt * dt * 0.5 * a[i])
                .collect();
            let mut an = vec![0.0; n];
            let mut vn = vec![0.0; n];
            let (mut converged, mut correction) = (false, f64::INFINITY);
            for _ in 0..STEP_NEWTON_ITERATIONS {
                for i in 0..n {
                    an[i] = (xn[i] - x[i] - dt * v[i]) / (be * dt * dt) - (0.5 / be - 1.0) * a[i];
                    vn[i] = v[i] + dt * ((1.0 - ga) * a[i] + ga * an[i]);
                }
                self.internal(t_new, &xn, &vn, &mut f_new, &mut kt, &mut ct);
                // g = M a + (1+α)(f_new − p_new) − α(f_old − p_old)
                let mut g = Mat::<f64>::zeros(n, 1);
                let mut gmax: f64 = 0.0;
                for i in 0..n {
                    let mut s = 0.0;
                    for j in 0..n {
                        s += m[(i, j)] * an[j];
                    }
                    let gi = s + (1.0 + al) * (f_new[i] - p_new[i]) - al * (f_old[i] - p_old[i]);
                    g[(i, 0)] = -gi;
                    gmax = gmax.max(gi.abs());
                }
                // Solve (A + B S Bᵀ) δ = −g, S = (1+α)(k + γ/(βΔt) c), by Woodbury.
                self.lu.solve_in_place(g.as_mut());
                let s: Vec<f64> = (0..ne)
                    .map(|l| (1.0 + al) * (kt[l] + ga / (be * dt) * ct[l]))
                    .collect();
                if s.iter().any(|&v| v != 0.0) {
                    // δ = y − Z (I + S BᵀZ)⁻¹ S Bᵀ y
                    let bty: Vec<f64> = (0..ne)
                        .map(|l| (0..n).map(|i| self.b[(i, l)] * g[(i, 0)]).sum())
                        .collect();
                    let small = Mat::<f64>::from_fn(
                        ne,
                        ne,
                        |l, mm| if l == mm { 1.0 } else { 0.0 } + s[l] * self.btz[(l, mm)],
                    );
                    let mut r = Mat::<f64>::from_fn(ne, 1, |l, _| s[l] * bty[l]);
                    small.partial_piv_lu().solve_in_place(r.as_mut());
                    for i in 0..n {
                        let mut c = 0.0;
                        for l in 0..ne {
                            c += self.z[(i, l)] * r[(l, 0)];
                        }
                        g[(i, 0)] -= c;
                    }
                }
                let mut dmax: f64 = 0.0;
                let mut xmax: f64 = 0.0;
                for i in 0..n {
                    xn[i] += g[(i, 0)];
                    dmax = dmax.max(g[(i, 0)].abs());
                    xmax = xmax.max(xn[i].abs());
                }
                // `gmax` is exactly zero only at an exact solution (a structure at rest).
                #[allow(clippy::float_cmp)]
                let exact = gmax == 0.0;
                correction = dmax / xmax.max(f64::MIN_POSITIVE);
                if dmax <= STEP_NEWTON_TOLERANCE * xmax.max(f64::MIN_POSITIVE) || exact {
                    converged = true;
                    break;
                }
            }
            if !converged {
                newton.record(step, correction);
            }
            for i in 0..n {
                an[i] = (xn[i] - x[i] - dt * v[i]) / (be * dt * dt) - (0.5 / be - 1.0) * a[i];
                vn[i] = v[i] + dt * ((1.0 - ga) * a[i] + ga * an[i]);
            }
            self.internal(t_new, &xn, &vn, &mut f_new, &mut kt, &mut ct);
            x = xn;
            v = vn;
            a = an;
            std::mem::swap(&mut f_old, &mut f_new);
            std::mem::swap(&mut p_old, &mut p_new);
            sample(step, &x, &v);
        }
        Integrated {
            state: State { x, v },
            newton,
        }
    }
}

/// Integrates `model` at `omega` from `start` until the outputs repeat from one period to the
/// next (or `max_periods`), and returns the last period's Fourier coefficients of each output
/// with `harmonics` harmonics.
///
/// # Panics
/// On a model with a flexible track, which the integration does not include yet: callers
/// check [`Model::refuse_track`] first (`verify` does).
pub fn steady_state(
    model: &Model,
    damping: &Mat<f64>,
    omega: f64,
    start: &State,
    harmonics: usize,
    settings: &TimeSettings,
) -> SteadyState {
    assert!(
        model.track.is_none(),
        "the time integration does not include a flexible track (check Model::refuse_track)"
    );
    let integ = Integrator::new(model, damping.clone(), omega, settings);
    let ns = settings.steps_per_period;
    let mut state = start.clone();
    let mut newton = StepConvergence::default();
    let mut done = 0;
    let run = periods_to_steady(
        model.outputs.len(),
        harmonics,
        omega,
        settings,
        &mut |hist| {
            let period = integ.integrate(&state, 1, ns, &mut |step, x, _| {
                for (o, out) in model.outputs.iter().enumerate() {
                    hist[o][step] = out.weights.dot(x);
                }
            });
            state = period.state;
            newton.absorb(&period.newton, done);
            done += ns;
        },
    );
    SteadyState {
        state,
        newton,
        ..run
    }
}

/// Advances one period at a time (`advance` fills the outputs' samples of that period) until
/// they repeat from one period to the next, and returns the result with the last period's
/// harmonics; the caller fills in the final state.
fn periods_to_steady(
    no: usize,
    harmonics: usize,
    omega: f64,
    settings: &TimeSettings,
    advance: &mut dyn FnMut(&mut Vec<Vec<f64>>),
) -> SteadyState {
    let ns = settings.steps_per_period;
    let mut previous: Option<Vec<Vec<f64>>> = None;
    let mut periods = 0;
    let mut change = f64::INFINITY;
    let mut converged = false;
    let mut last: Vec<Vec<f64>> = vec![vec![0.0; ns]; no];
    while periods < settings.max_periods {
        let mut hist = vec![vec![0.0; ns]; no];
        advance(&mut hist);
        periods += 1;
        if let Some(prev) = &previous {
            let peak = hist
                .iter()
                .flatten()
                .fold(0.0f64, |m, v| m.max(v.abs()))
                .max(f64::MIN_POSITIVE);
            change = hist
                .iter()
                .flatten()
                .zip(prev.iter().flatten())
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()))
                / peak;
            if periods >= settings.min_periods && change <= settings.tolerance {
                converged = true;
                last = hist;
                break;
            }
        }
        last = hist.clone();
        previous = Some(hist);
    }
    // Samples are at t = (i+1)Δt, i = 0..ns, i.e. phases 2π(i+1)/ns; rotate to start at 0.
    let outputs = last
        .iter()
        .map(|h| {
            let mut samples = h.clone();
            samples.rotate_right(1);
            PeriodicResponse {
                coefficients: fourier(&samples, harmonics),
                omega,
            }
        })
        .collect();
    SteadyState {
        omega,
        periods,
        converged,
        newton: StepConvergence::default(),
        change,
        outputs,
        state: State {
            x: Vec::new(),
            v: Vec::new(),
        },
        steps: periods * ns,
    }
}

/// Fourier coefficients (crate layout) of `samples` taken at `τ_i = 2π i / N`.
pub fn fourier(samples: &[f64], harmonics: usize) -> Vec<f64> {
    let n = samples.len() as f64;
    let mut c = vec![0.0; 2 * harmonics + 1];
    for (i, &s) in samples.iter().enumerate() {
        let tau = 2.0 * PI * i as f64 / n;
        c[0] += s / n;
        for k in 1..=harmonics {
            let (sn, cs) = (k as f64 * tau).sin_cos();
            c[2 * k - 1] += 2.0 * s * cs / n;
            c[2 * k] += 2.0 * s * sn / n;
        }
    }
    c
}

/// The state at t = 0 of a periodic solution given by the Fourier coefficients of every DOF
/// (`coefficients[dof]`): `x(0) = x₀ + Σ x_{c,k}`, `ẋ(0) = Ω Σ k x_{s,k}`.
pub fn state_from_coefficients(coefficients: &[Vec<f64>], omega: f64) -> State {
    let x = coefficients
        .iter()
        .map(|c| c[0] + (1..=(c.len() - 1) / 2).map(|k| c[2 * k - 1]).sum::<f64>())
        .collect();
    let v = coefficients
        .iter()
        .map(|c| {
            omega
                * (1..=(c.len() - 1) / 2)
                    .map(|k| k as f64 * c[2 * k])
                    .sum::<f64>()
        })
        .collect();
    State { x, v }
}

/// HHT-α integration of the full model in its modal coordinates: with every mode kept and
/// proportional damping, `M`, `C` and `K` are diagonal there (`I`, `diag(c_j)`, `diag(ω_j²)`),
/// so the model is the same and a step costs O(n·N_e) instead of O(n²). The nonlinear
/// elements act through `Bφ = [b_lᵀφ_j]`.
pub struct ModalIntegrator<'a> {
    model: &'a Model,
    omega: f64,
    dt: f64,
    alpha: f64,
    beta: f64,
    gamma: f64,
    /// ω_j², c_j.
    w2: Vec<f64>,
    c: Vec<f64>,
    /// `1 / A_jj`, the inverse of the diagonal effective stiffness.
    a_inv: Vec<f64>,
    /// `Bφ` (N_e × n), row-major.
    bphi: Vec<f64>,
    /// `Bφ A⁻¹ Bφᵀ` (N_e × N_e).
    bab: Mat<f64>,
    /// Modal loads per harmonic: (k, φ_jᵀ P_k).
    loads: Vec<(usize, Vec<num_complex::Complex64>)>,
    /// `Oφ` per output (length n each).
    ophi: Vec<Vec<f64>>,
    /// `Φᵀ M` for the transformation of physical states (n × n).
    phit_m: Mat<f64>,
    shapes: Mat<f64>,
}

impl<'a> ModalIntegrator<'a> {
    /// Prepares the integration at `omega` (rad/s) with every mode of `modes`.
    pub fn new(
        model: &'a Model,
        modes: &crate::modes::modal::ModalBasis,
        omega: f64,
        settings: &TimeSettings,
    ) -> Self {
        let n = model.system.dofs();
        let ne = model.elements.len();
        let alpha = settings.alpha.clamp(-1.0 / 3.0, 0.0);
        let beta = (1.0 - alpha) * (1.0 - alpha) / 4.0;
        let gamma = (1.0 - 2.0 * alpha) / 2.0;
        let dt = 2.0 * PI / omega / settings.steps_per_period as f64;
        let w2: Vec<f64> = modes.omega.iter().map(|w| w * w).collect();
        let c = modes.modal_damping.clone();
        let a_inv: Vec<f64> = (0..n)
            .map(|j| {
                1.0 / (1.0 / (beta * dt * dt)
                    + (1.0 + alpha) * (gamma / (beta * dt) * c[j] + w2[j]))
            })
            .collect();
        let mut bphi = vec![0.0; ne * n];
        for (l, e) in model.elements.iter().enumerate() {
            for j in 0..n {
                bphi[l * n + j] = e.weights.dot_col(&modes.shapes, j);
            }
        }
        let bab = Mat::from_fn(ne, ne, |l, m| {
            (0..n)
                .map(|j| bphi[l * n + j] * a_inv[j] * bphi[m * n + j])
                .sum()
        });
        let loads = model
            .attachments()
            .loads
            .into_iter()
            .map(|l| {
                let v: Vec<num_complex::Complex64> = (0..n)
                    .map(|j| {
                        l.vector
                            .iter()
                            .map(|&(i, p)| p * modes.shapes[(i, j)])
                            .sum()
                    })
                    .collect();
                (l.harmonic, v)
            })
            .collect();
        let ophi = model
            .outputs
            .iter()
            .map(|o| {
                (0..n)
                    .map(|j| o.weights.dot_col(&modes.shapes, j))
                    .collect()
            })
            .collect();
        Self {
            model,
            omega,
            dt,
            alpha,
            beta,
            gamma,
            w2,
            c,
            a_inv,
            bphi,
            bab,
            loads,
            ophi,
            phit_m: modes.shapes.transpose() * model.system.mass(),
            shapes: modes.shapes.clone(),
        }
    }

    /// Modal coordinates of a physical state: `η = Φᵀ M x`.
    pub fn to_modal(&self, s: &State) -> State {
        let n = s.x.len();
        let mv = |v: &[f64]| {
            (0..n)
                .map(|j| (0..n).map(|i| self.phit_m[(j, i)] * v[i]).sum())
                .collect()
        };
        State {
            x: mv(&s.x),
            v: mv(&s.v),
        }
    }

    /// The physical state of modal coordinates: `x = Φ η`.
    pub fn to_physical(&self, s: &State) -> State {
        let n = s.x.len();
        let pv = |v: &[f64]| {
            (0..n)
                .map(|i| (0..n).map(|j| self.shapes[(i, j)] * v[j]).sum())
                .collect()
        };
        State {
            x: pv(&s.x),
            v: pv(&s.v),
        }
    }

    /// The outputs `oᵀΦη` of a modal state.
    pub fn outputs(&self, eta: &[f64]) -> Vec<f64> {
        self.ophi
            .iter()
            .map(|o| o.iter().zip(eta).map(|(a, b)| a * b).sum())
            .collect()
    }

    fn modal_load(&self, t: f64, out: &mut [f64]) {
        harmonic_load(&self.loads, self.omega, t, out);
    }

    /// Element coordinates, forces and tangents at a modal state at time `t` (s).
    fn elements(
        &self,
        t: f64,
        eta: &[f64],
        etad: &[f64],
        f: &mut [f64],
        kt: &mut [f64],
        ct: &mut [f64],
    ) {
        let n = eta.len();
        for (l, e) in self.model.elements.iter().enumerate() {
            let row = &self.bphi[l * n..(l + 1) * n];
            let q: f64 = row.iter().zip(eta).map(|(a, b)| a * b).sum();
            let qd: f64 = row.iter().zip(etad).map(|(a, b)| a * b).sum();
            let (fv, k, c) = e.evaluate_at(q, qd, self.omega * t, self.omega);
            f[l] = fv;
            kt[l] = k;
            ct[l] = c;
        }
    }

    /// Integrates `periods` periods from the modal state `state` (at phase 0); `sample` is
    /// called after each step with the step index and the modal state.
    pub fn integrate(
        &self,
        state: &State,
        periods: usize,
        steps_per_period: usize,
        sample: &mut Sampler<'_>,
    ) -> Integrated {
        let n = state.x.len();
        let ne = self.model.elements.len();
        let (al, be, ga, dt) = (self.alpha, self.beta, self.gamma, self.dt);
        let mut x = state.x.clone();
        let mut v = state.v.clone();
        let mut newton = StepConvergence::default();
        let (mut f, mut kt, mut ct) = (vec![0.0; ne], vec![0.0; ne], vec![0.0; ne]);
        let mut p_old = vec![0.0; n];
        self.modal_load(0.0, &mut p_old);
        self.elements(0.0, &x, &v, &mut f, &mut kt, &mut ct);
        // Modal internal force g_j = c_j v_j + ω_j² x_j + (Bφᵀ f)_j, and a = p − g.
        let internal = |x: &[f64], v: &[f64], f: &[f64], out: &mut [f64]| {
            for j in 0..n {
                let mut s = self.c[j] * v[j] + self.w2[j] * x[j];
                for l in 0..ne {
                    s += self.bphi[l * n + j] * f[l];
                }
                out[j] = s;
            }
        };
        let mut g_old = vec![0.0; n];
        internal(&x, &v, &f, &mut g_old);
        let mut a: Vec<f64> = (0..n).map(|j| p_old[j] - g_old[j]).collect();
        let mut p_new = vec![0.0; n];
        let mut d = vec![0.0; n];
        let mut xn = vec![0.0; n];
        let mut an = vec![0.0; n];
        let mut vn = vec![0.0; n];
        let total = periods * steps_per_period;
        for step in 0..total {
            let t_new = (step + 1) as f64 * dt;
            self.modal_load(t_new, &mut p_new);
            // Linear part: A x − r with r collecting every known term, so that
            // g(x) = A x − r + (1+α) Bφᵀ f(x).
            for j in 0..n {
                let xa = (x[j] + dt * v[j]) / (be * dt * dt) + (0.5 / be - 1.0) * a[j];
                let vk = v[j] + dt * (1.0 - ga) * a[j] - dt * ga * xa;
                d[j] = xa - (1.0 + al) * self.c[j] * vk
                    + (1.0 + al) * p_new[j]
                    + al * (g_old[j] - p_old[j]);
                xn[j] = x[j] + dt * v[j] + 0.5 * dt * dt * a[j];
            }
            let (mut converged, mut correction) = (false, f64::INFINITY);
            for _ in 0..STEP_NEWTON_ITERATIONS {
                for j in 0..n {
                    an[j] = (xn[j] - x[j] - dt * v[j]) / (be * dt * dt) - (0.5 / be - 1.0) * a[j];
                    vn[j] = v[j] + dt * ((1.0 - ga) * a[j] + ga * an[j]);
                }
                self.elements(t_new, &xn, &vn, &mut f, &mut kt, &mut ct);
                // Newton step: (A + Bφᵀ S Bφ) δ = −g; with y = A⁻¹(−g) = A⁻¹(d − (1+α)Bφᵀf) − x,
                // δ = y − A⁻¹Bφᵀ (I + S Bφ A⁻¹ Bφᵀ)⁻¹ S Bφ y.
                let mut y: Vec<f64> = (0..n)
                    .map(|j| {
                        let mut s = d[j];
                        for l in 0..ne {
                            s -= (1.0 + al) * self.bphi[l * n + j] * f[l];
                        }
                        self.a_inv[j] * s - xn[j]
                    })
                    .collect();
                let s: Vec<f64> = (0..ne)
                    .map(|l| (1.0 + al) * (kt[l] + ga / (be * dt) * ct[l]))
                    .collect();
                if s.iter().any(|&v| v != 0.0) {
                    let small = Mat::<f64>::from_fn(
                        ne,
                        ne,
                        |l, m| if l == m { 1.0 } else { 0.0 } + s[l] * self.bab[(l, m)],
                    );
                    let mut r = Mat::<f64>::from_fn(ne, 1, |l, _| {
                        s[l] * (0..n).map(|j| self.bphi[l * n + j] * y[j]).sum::<f64>()
                    });
                    small.partial_piv_lu().solve_in_place(r.as_mut());
                    for j in 0..n {
                        let mut cor = 0.0;
                        for l in 0..ne {
                            cor += self.bphi[l * n + j] * r[(l, 0)];
                        }
                        y[j] -= self.a_inv[j] * cor;
                    }
                }
                let mut dmax: f64 = 0.0;
                let mut xmax: f64 = 0.0;
                for j in 0..n {
                    xn[j] += y[j];
                    dmax = dmax.max(y[j].abs());
                    xmax = xmax.max(xn[j].abs());
                }
                // Without elements the step is linear: one update solves it exactly.
                correction = dmax / xmax.max(f64::MIN_POSITIVE);
                if dmax <= STEP_NEWTON_TOLERANCE * xmax.max(f64::MIN_POSITIVE) || ne == 0 {
                    converged = true;
                    break;
                }
            }
            if !converged {
                newton.record(step, correction);
            }
            for j in 0..n {
                an[j] = (xn[j] - x[j] - dt * v[j]) / (be * dt * dt) - (0.5 / be - 1.0) * a[j];
                vn[j] = v[j] + dt * ((1.0 - ga) * a[j] + ga * an[j]);
            }
            self.elements(t_new, &xn, &vn, &mut f, &mut kt, &mut ct);
            internal(&xn, &vn, &f, &mut g_old);
            std::mem::swap(&mut x, &mut xn);
            std::mem::swap(&mut v, &mut vn);
            std::mem::swap(&mut a, &mut an);
            std::mem::swap(&mut p_old, &mut p_new);
            sample(step, &x, &v);
        }
        Integrated {
            state: State { x, v },
            newton,
        }
    }
}

/// As [`steady_state`], in modal coordinates (every mode of `modes`, proportional damping).
///
/// # Panics
/// On a model with a flexible track, as [`steady_state`].
pub fn steady_state_modal(
    model: &Model,
    modes: &crate::modes::modal::ModalBasis,
    omega: f64,
    start: &State,
    harmonics: usize,
    settings: &TimeSettings,
) -> SteadyState {
    assert!(
        model.track.is_none(),
        "the time integration does not include a flexible track (check Model::refuse_track)"
    );
    let integ = ModalIntegrator::new(model, modes, omega, settings);
    let ns = settings.steps_per_period;
    let mut state = integ.to_modal(start);
    let mut newton = StepConvergence::default();
    let mut done = 0;
    let run = periods_to_steady(
        model.outputs.len(),
        harmonics,
        omega,
        settings,
        &mut |hist| {
            let period = integ.integrate(&state, 1, ns, &mut |step, x, _| {
                for (o, val) in integ.outputs(x).into_iter().enumerate() {
                    hist[o][step] = val;
                }
            });
            state = period.state;
            newton.absorb(&period.newton, done);
            done += ns;
        },
    );
    SteadyState {
        state: integ.to_physical(&state),
        newton,
        ..run
    }
}

/// `Σ_k Re(v_k e^{ikΩt})` into `out`, for loads given per harmonic k as complex amplitudes.
fn harmonic_load(
    loads: &[(usize, Vec<num_complex::Complex64>)],
    omega: f64,
    t: f64,
    out: &mut [f64],
) {
    out.fill(0.0);
    for (k, v) in loads {
        let ph = num_complex::Complex64::from_polar(1.0, *k as f64 * omega * t);
        for (o, c) in out.iter_mut().zip(v) {
            *o += (c * ph).re;
        }
    }
}
