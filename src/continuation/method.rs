//! The pseudo-arclength method: the fixed-parameter and arclength correctors (Newton on
//! `R(y) = 0` and on `R(y) = 0, dᵀ(y − y_i) = Δs`), the tangent, the fold locator and the
//! step control. Every workspace is allocated once per run, when the method is made.

use super::bordered::{self, ordered};
use super::branch::{BranchPoint, ContinuationError, ContinuationStats, PointKind, Scaling};
use super::problem::ContinuationProblem;
use super::roots::{illinois, Bracketed};
use super::settings::ContinuationSettings;
use crate::harmonic::hb::{HbError, Resonance};
use crate::harmonic::newton::{self, NewtonError, NewtonSettings, NewtonSystem, NewtonWorkspace};
use crate::linalg::DenseLu;
use faer::Mat;

/// A corrected point in scaled units with its tangent.
#[derive(Debug, Clone)]
pub struct Corrected {
    /// `(x/s_x, p/s_p)`.
    pub y: Vec<f64>,
    /// Unit tangent, oriented along the branch.
    pub tangent: Vec<f64>,
    /// Newton updates the point took.
    pub iterations: usize,
    /// `‖R‖₂` at the point, when the corrector already has it.
    pub residual: Option<f64>,
}

/// The buffers that a residual-and-Jacobian evaluation writes.
#[derive(Debug)]
struct Buffers {
    x: Vec<f64>,
    r: Vec<f64>,
    jx: Mat<f64>,
    jp: Vec<f64>,
    direction: Vec<f64>,
    origin: Vec<f64>,
    border: Vec<f64>,
    bordered: Mat<f64>,
    rhs: Mat<f64>,
    /// Storage of the bordered matrix's factorisation for a tangent.
    lu: DenseLu,
    /// Zero unknowns, and the residual there (the load, see [`point_scale`]).
    zero: Vec<f64>,
    r0: Vec<f64>,
    /// The reference scale σ of the last evaluation (residual units).
    sigma: f64,
}

impl Buffers {
    fn new(n: usize) -> Self {
        Self {
            x: vec![0.0; n],
            r: vec![0.0; n],
            jx: Mat::zeros(n, n),
            jp: vec![0.0; n],
            direction: vec![0.0; n + 1],
            origin: vec![0.0; n + 1],
            border: vec![0.0; n + 1],
            bordered: Mat::zeros(n + 1, n + 1),
            rhs: Mat::zeros(n + 1, 1),
            lu: DenseLu::new(n + 1),
            zero: vec![0.0; n],
            r0: vec![0.0; n],
            sigma: 1.0,
        }
    }
}

/// The residual at zero response, `‖R(0; p)‖∞` (residual units): the size of the load.
/// Call it before evaluating at `x`, so that any state the problem keeps (its receptance at
/// `p`) ends at the point.
fn load_norm<L: ContinuationProblem>(
    lens: &mut L,
    b: &mut Buffers,
    p: f64,
) -> Result<f64, HbError> {
    lens.residual(&b.zero, p, &mut b.r0)?;
    Ok(b.r0.iter().fold(0.0f64, |m, v| m.max(v.abs())))
}

/// Rounding of a residual evaluation, in units of `ε·‖∂R/∂x‖∞‖x‖∞`: a residual row sums the
/// operator's terms (a few per element and harmonic, and the time-sample sums of the
/// alternating frequency–time transform), each rounded to ε of its size; 64 covers element
/// counts and transform lengths well beyond the vehicle's.
pub const ROUNDING_TERMS: f64 = 64.0;

/// The point's own scale of the residual,
/// `σ(x, p) = ρ‖x‖∞ + ‖R(0; p)‖∞ + (64 ε / τ)·(‖∂R/∂x‖∞‖x‖∞ + ‖∂R/∂p‖∞|p|)` (residual units;
/// `ρ` the problem's residual scale, τ the Newton tolerance), from the load `load` and the
/// Jacobian just evaluated at `x` (in `b`). The correctors converge when `‖R(x; p)‖∞ ≤ τ·σ`: relative to the point's own
/// solution (`ρ‖x‖∞`) and load (the residual at zero response), so its error is at most
/// `‖J⁻¹‖∞·τ·σ` — not relative to the largest linear response over the range, which for a
/// lightly damped structure is its resonance peak and accepted far-off points elsewhere. The
/// last term is the rounding of the residual itself, which no tolerance can go below: where a
/// harmonic `kΩ` meets a lightly damped mode, the round-off of the element forces is amplified
/// by `1/(2ξ)`, and the rounding of Ω itself (ε|p|) by `∂R/∂p ∝ 1/ξ` (ξ = 1e-7 on the vehicle at
/// its third bending mode: a floor of 1.2e-10 of `ρ‖x‖∞ + ‖R(0)‖∞`). Elsewhere it is
/// 64 ε/τ ≈ 1.4e-4 of the first two terms times `‖J‖/ρ`, and negligible.
fn point_scale(b: &Buffers, p: f64, residual_scale: f64, load: f64, floor: f64) -> f64 {
    let jx = &b.jx;
    let jnorm = (0..jx.nrows())
        .map(|i| (0..jx.ncols()).map(|j| jx[(i, j)].abs()).sum::<f64>())
        .fold(0.0f64, f64::max);
    let inf = |v: &[f64]| v.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let xn = inf(&b.x);
    let sigma = residual_scale * xn + load + floor * (jnorm * xn + inf(&b.jp) * p.abs());
    // A zero solution of a zero load: any finite scale will do (the residual is zero there).
    if sigma.is_finite() && sigma > 0.0 {
        sigma
    } else if sigma.is_finite() {
        1.0
    } else {
        f64::MAX
    }
}

/// `64 ε / τ`: the rounding term's weight in [`point_scale`].
fn rounding_floor(newton: &NewtonSettings) -> f64 {
    ROUNDING_TERMS * f64::EPSILON / newton.tolerance
}

/// `R(x; p) = 0` at fixed `p`, in scaled unknowns.
struct Fixed<'b, L> {
    lens: &'b mut L,
    buf: &'b mut Buffers,
    scaling: Scaling,
    p: f64,
    /// [`rounding_floor`] of the solve's tolerance.
    floor: f64,
}

impl<L: ContinuationProblem> NewtonSystem for Fixed<'_, L> {
    type Error = HbError;
    fn dimension(&self) -> usize {
        self.buf.x.len()
    }
    fn evaluate(&mut self, y: &[f64], f: &mut [f64], jac: &mut Mat<f64>) -> Result<(), HbError> {
        let b = &mut *self.buf;
        for (xi, yi) in b.x.iter_mut().zip(y) {
            *xi = yi * self.scaling.unknowns;
        }
        let load = load_norm(self.lens, b, self.p)?;
        self.lens
            .residual_and_jacobian(&b.x, self.p, f, &mut b.jx, &mut b.jp)?;
        b.sigma = point_scale(b, self.p, self.lens.residual_scale(), load, self.floor);
        let rs = 1.0 / b.sigma;
        for v in f.iter_mut() {
            *v *= rs;
        }
        let local = Scaling {
            residual: b.sigma,
            ..self.scaling
        };
        bordered::fill(jac, &b.jx, None, None, &local);
        Ok(())
    }
}

/// `R(y) − c·R(y₀) = 0` at fixed `p`: a Newton homotopy step (`c = 1 − λ`); `offset` is
/// `R(y₀)` in residual units, divided like `R` by the point's scale.
struct Homotopy<'b, 'o, L> {
    inner: Fixed<'b, L>,
    offset: &'o [f64],
    factor: f64,
}

impl<L: ContinuationProblem> NewtonSystem for Homotopy<'_, '_, L> {
    type Error = HbError;
    fn dimension(&self) -> usize {
        self.inner.dimension()
    }
    fn evaluate(&mut self, y: &[f64], f: &mut [f64], jac: &mut Mat<f64>) -> Result<(), HbError> {
        self.inner.evaluate(y, f, jac)?;
        let c = self.factor / self.inner.buf.sigma;
        for (fi, oi) in f.iter_mut().zip(self.offset) {
            *fi -= c * oi;
        }
        Ok(())
    }
}

/// `R(y) = 0`, `dᵀ(y − y₀) = s`, in scaled unknowns `y = (x/s_x, p/s_p)`.
struct Arclength<'b, L> {
    lens: &'b mut L,
    buf: &'b mut Buffers,
    scaling: Scaling,
    length: f64,
    /// [`rounding_floor`] of the solve's tolerance.
    floor: f64,
}

impl<L: ContinuationProblem> NewtonSystem for Arclength<'_, L> {
    type Error = HbError;
    fn dimension(&self) -> usize {
        self.buf.x.len() + 1
    }
    fn evaluate(&mut self, y: &[f64], f: &mut [f64], jac: &mut Mat<f64>) -> Result<(), HbError> {
        let n = y.len() - 1;
        let b = &mut *self.buf;
        for i in 0..n {
            b.x[i] = y[i] * self.scaling.unknowns;
        }
        let p = y[n] * self.scaling.omega;
        let load = load_norm(self.lens, b, p)?;
        self.lens
            .residual_and_jacobian(&b.x, p, &mut f[..n], &mut b.jx, &mut b.jp)?;
        b.sigma = point_scale(b, p, self.lens.residual_scale(), load, self.floor);
        let rs = 1.0 / b.sigma;
        for v in f[..n].iter_mut() {
            *v *= rs;
        }
        // Rows scaled by the point's own σ: the Newton update and the tangent are unchanged by
        // a row scaling; only the convergence test becomes relative to the point.
        let local = Scaling {
            residual: b.sigma,
            ..self.scaling
        };
        bordered::fill(jac, &b.jx, Some(&b.jp), Some(&b.direction), &local);
        let mut c = -self.length;
        for j in 0..=n {
            c += b.direction[j] * (y[j] - b.origin[j]);
        }
        f[n] = c;
        Ok(())
    }
}

/// `‖v‖₂`.
pub fn norm2(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// `aᵀb`.
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The pseudo-arclength method on one problem: its correctors, tangent, fold locator and
/// step control, with the run's workspaces and work counters.
pub struct PseudoArclength<'s, L> {
    /// The problem, seen through the lens that names its parameter.
    pub lens: L,
    /// The run's settings (range, steps, tolerances).
    pub settings: &'s ContinuationSettings,
    /// The scaling of unknowns, parameter and residual that steps are measured in.
    pub scaling: Scaling,
    /// Work counted so far.
    pub stats: ContinuationStats,
    /// Number of unknowns `x` (the augmented vector has `n + 1` entries, the parameter last).
    pub n: usize,
    newton: NewtonSettings,
    buf: Buffers,
    ws: NewtonWorkspace,
    ws_fixed: NewtonWorkspace,
}

/// The buffers of a [`PseudoArclength`] (evaluation buffers, the two Newton workspaces with
/// their LU storage), kept from one method to the next on problems of the same size so that
/// building a method allocates nothing: see [`PseudoArclength::with_workspace`].
#[derive(Debug)]
pub struct MethodWorkspace {
    buf: Buffers,
    ws: NewtonWorkspace,
    ws_fixed: NewtonWorkspace,
}

impl MethodWorkspace {
    /// Buffers for a problem of `n` unknowns (`n + 1` with the parameter).
    pub fn new(n: usize) -> Self {
        Self {
            buf: Buffers::new(n),
            ws: NewtonWorkspace::new(n + 1),
            ws_fixed: NewtonWorkspace::new(n),
        }
    }

    /// Number of unknowns the buffers are sized for.
    pub fn unknowns(&self) -> usize {
        self.buf.x.len()
    }
}

impl<'s, L: ContinuationProblem> PseudoArclength<'s, L> {
    /// The method on `lens`, with the settings' Newton corrector.
    pub fn new(lens: L, settings: &'s ContinuationSettings, scaling: Scaling) -> Self {
        Self::with_newton(lens, settings, scaling, settings.newton)
    }

    /// The method with another Newton corrector than the settings'.
    pub fn with_newton(
        lens: L,
        settings: &'s ContinuationSettings,
        scaling: Scaling,
        newton: NewtonSettings,
    ) -> Self {
        let n = lens.unknowns();
        Self::with_workspace(lens, settings, scaling, newton, MethodWorkspace::new(n))
    }

    /// The method with another Newton corrector than the settings', on the buffers `work`
    /// (regrown if they were sized for another number of unknowns); [`Self::into_workspace`]
    /// gives them back.
    pub fn with_workspace(
        lens: L,
        settings: &'s ContinuationSettings,
        scaling: Scaling,
        newton: NewtonSettings,
        work: MethodWorkspace,
    ) -> Self {
        let n = lens.unknowns();
        let work = if work.unknowns() == n {
            work
        } else {
            MethodWorkspace::new(n)
        };
        Self {
            lens,
            settings,
            scaling,
            stats: ContinuationStats::default(),
            n,
            newton,
            buf: work.buf,
            ws: work.ws,
            ws_fixed: work.ws_fixed,
        }
    }

    /// The method's buffers, for the next method on a problem of the same size.
    pub fn into_workspace(self) -> MethodWorkspace {
        MethodWorkspace {
            buf: self.buf,
            ws: self.ws,
            ws_fixed: self.ws_fixed,
        }
    }

    /// `(x, p)` of scaled `y`.
    pub fn unscale(&self, y: &[f64]) -> (Vec<f64>, f64) {
        let x = y[..self.n]
            .iter()
            .map(|v| v * self.scaling.unknowns)
            .collect();
        (x, y[self.n] * self.scaling.omega)
    }

    /// Scaled `y` of `(x, p)`.
    pub fn scale(&self, x: &[f64], p: f64) -> Vec<f64> {
        x.iter()
            .map(|v| v / self.scaling.unknowns)
            .chain([p / self.scaling.omega])
            .collect()
    }

    fn residual_norm(&mut self, x: &[f64], p: f64) -> Result<f64, HbError> {
        self.lens.residual(x, p, &mut self.buf.r)?;
        Ok(norm2(&self.buf.r))
    }

    /// The branch point of a corrected point.
    pub fn make_point(
        &mut self,
        c: &Corrected,
        step: f64,
        kind: PointKind,
    ) -> Result<BranchPoint, HbError> {
        let (x, omega) = self.unscale(&c.y);
        let residual = match c.residual {
            Some(r) => r,
            None => self.residual_norm(&x, omega)?,
        };
        Ok(BranchPoint {
            omega,
            unknowns: x,
            tangent: c.tangent.clone(),
            residual,
            iterations: c.iterations,
            step,
            kind,
        })
    }

    /// Newton at fixed `p` from `guess` (scaled unknowns, without `p`).
    pub fn solve_fixed(
        &mut self,
        guess: &[f64],
        p: f64,
    ) -> Result<(Vec<f64>, usize), NewtonError<HbError>> {
        let mut sys = Fixed {
            lens: &mut self.lens,
            buf: &mut self.buf,
            scaling: self.scaling,
            p,
            floor: rounding_floor(&self.newton),
        };
        let mut y = guess.to_vec();
        let res = newton::solve(&mut sys, &mut y, &self.newton, &mut self.ws_fixed);
        match &res {
            Ok(r) => {
                self.stats.newton_iterations += r.iterations;
                self.stats.jacobian_evaluations += r.iterations + 1;
                self.stats.factorizations += r.iterations;
            }
            Err(_) => self.stats.jacobian_evaluations += 1,
        }
        res.map(|r| (y, r.iterations))
    }

    /// The first point of a branch at fixed `p`, robustly: Newton from `guess`; failing that,
    /// Newton with four times the iterations (at least 50); failing that, the Newton homotopy
    /// `R(y) − (1 − λ) R(y₀) = 0` from `y₀ = guess` (solved at λ = 0), λ stepped to 1 with
    /// the step grown by 1.5 on success and halved on failure (down to 1e-4). A strongly
    /// nonlinear start (a large coefficient or load) is then reached from the linear response
    /// along a path of solutions. Returns the first error when all of them fail.
    pub fn solve_start(
        &mut self,
        guess: &[f64],
        p: f64,
    ) -> Result<(Vec<f64>, usize), NewtonError<HbError>> {
        let first = match self.solve_fixed(guess, p) {
            Ok(v) => return Ok(v),
            Err(e) => e,
        };
        let saved = self.newton;
        self.newton.max_iterations = (4 * saved.max_iterations).max(50);
        let longer = self.solve_fixed(guess, p);
        let result = match longer {
            Ok(v) => Ok(v),
            Err(_) => self.homotopy(guess, p).ok_or(first),
        };
        self.newton = saved;
        result
    }

    fn homotopy(&mut self, guess: &[f64], p: f64) -> Option<(Vec<f64>, usize)> {
        let n = self.n;
        let (x0, _) = self.unscale(&guess.iter().copied().chain([0.0]).collect::<Vec<_>>());
        let mut offset = vec![0.0; n];
        self.lens.residual(&x0, p, &mut offset).ok()?;
        let mut y = guess.to_vec();
        let (mut lambda, mut dl) = (0.0f64, 0.05f64);
        let mut total = 0;
        while lambda < 1.0 {
            let target = (lambda + dl).min(1.0);
            let mut sys = Homotopy {
                inner: Fixed {
                    lens: &mut self.lens,
                    buf: &mut self.buf,
                    scaling: self.scaling,
                    p,
                    floor: rounding_floor(&self.newton),
                },
                offset: &offset,
                factor: 1.0 - target,
            };
            let mut trial = y.clone();
            match newton::solve(&mut sys, &mut trial, &self.newton, &mut self.ws_fixed) {
                Ok(r) => {
                    self.stats.newton_iterations += r.iterations;
                    self.stats.jacobian_evaluations += r.iterations + 1;
                    self.stats.factorizations += r.iterations;
                    total += r.iterations;
                    y = trial;
                    lambda = target;
                    dl *= 1.5;
                }
                Err(_) => {
                    self.stats.jacobian_evaluations += 1;
                    dl *= 0.5;
                    if dl < 1e-4 {
                        return None;
                    }
                }
            }
        }
        Some((y, total))
    }

    /// The unit tangent at a converged fixed-`p` point, oriented towards `sign`·p.
    pub fn tangent_at(&mut self, y: &[f64], sign: f64) -> Result<Vec<f64>, ContinuationError> {
        let n = self.n;
        let (x, omega) = self.unscale(y);
        let b = &mut self.buf;
        self.lens
            .residual_and_jacobian(&x, omega, &mut b.r, &mut b.jx, &mut b.jp)?;
        self.stats.jacobian_evaluations += 1;
        self.stats.factorizations += 1;
        b.border.fill(0.0);
        b.border[n] = sign;
        bordered::fill(
            &mut b.bordered,
            &b.jx,
            Some(&b.jp),
            Some(&b.border),
            &self.scaling,
        );
        bordered::tangent(&b.bordered, &mut b.rhs, &mut b.lu)
            .map_err(|pivot| ContinuationError::SingularTangent { omega, pivot })
    }

    /// Corrects on the hyperplane `dᵀ(y − origin) = length` from `guess`, and returns the
    /// point with its tangent oriented along `d`.
    pub fn correct(
        &mut self,
        origin: &[f64],
        direction: &[f64],
        length: f64,
        guess: &[f64],
    ) -> Result<Corrected, NewtonError<HbError>> {
        let n = self.n;
        self.buf.direction.copy_from_slice(direction);
        self.buf.origin.copy_from_slice(origin);
        let mut sys = Arclength {
            lens: &mut self.lens,
            buf: &mut self.buf,
            scaling: self.scaling,
            length,
            floor: rounding_floor(&self.newton),
        };
        let mut y = guess.to_vec();
        let res = newton::solve(&mut sys, &mut y, &self.newton, &mut self.ws);
        match res {
            Ok(r) => {
                self.stats.newton_iterations += r.iterations;
                self.stats.jacobian_evaluations += r.iterations + 1;
                self.stats.factorizations += r.iterations;
                // The workspace Jacobian is [∂R/∂y; dᵀ] at the solution: the bordered matrix.
                // Its factorisation from the last update serves for the tangent.
                let tangent = if self.ws.last_lu.is_factored() {
                    bordered::tangent_lu(&mut self.ws.last_lu, &mut self.buf.rhs)
                } else {
                    self.stats.factorizations += 1;
                    bordered::tangent(&self.ws.jacobian, &mut self.buf.rhs, &mut self.buf.lu)
                }
                .map_err(|pivot| NewtonError::Singular {
                    iteration: r.iterations,
                    pivot,
                })?;
                let residual = norm2(&self.ws.residual[..n]) * self.buf.sigma;
                Ok(Corrected {
                    y,
                    tangent,
                    iterations: r.iterations,
                    residual: Some(residual),
                })
            }
            Err(e) => {
                self.stats.jacobian_evaluations += 1;
                Err(e)
            }
        }
    }

    /// Locates the fold between `a` and `b` (whose tangents' parameter parts differ in sign),
    /// reached from `a` along `direction`: the root of `t_p(s)` on the arclength
    /// `s ∈ (0, s_b)`, each trial corrected on the hyperplane at `s` from the chord between
    /// the bracket's points.
    #[expect(
        clippy::float_cmp,
        reason = "guards the division by hi.s − lo.s against exactly zero"
    )]
    pub fn locate_fold(
        &mut self,
        a: &Corrected,
        b: &Corrected,
        direction: &[f64],
    ) -> Option<Corrected> {
        let n = self.n;
        let sb = dot(
            direction,
            &b.y.iter().zip(&a.y).map(|(p, q)| p - q).collect::<Vec<_>>(),
        );
        let lo = Bracketed {
            s: 0.0,
            g: a.tangent[n],
            state: a.clone(),
        };
        let hi = Bracketed {
            s: sb,
            g: b.tangent[n],
            state: b.clone(),
        };
        let origin = a.y.clone();
        illinois(
            lo,
            hi,
            40,
            |s, lo, hi| {
                let frac = if hi.s != lo.s {
                    (s - lo.s) / (hi.s - lo.s)
                } else {
                    0.5
                };
                let guess: Vec<f64> = lo
                    .state
                    .y
                    .iter()
                    .zip(&hi.state.y)
                    .map(|(p, q)| p + frac * (q - p))
                    .collect();
                let c = self.correct(&origin, direction, s, &guess).ok()?;
                Some((c.tangent[n], c))
            },
            |g, lo, hi| g.abs() < 1e-13 || (hi.s - lo.s).abs() < 1e-14 * sb.abs(),
        )
    }
}

/// The resonances inside `[lo, hi]`.
pub fn resonances_within<L: ContinuationProblem>(lens: &L, lo: f64, hi: f64) -> Vec<Resonance> {
    lens.resonances()
        .into_iter()
        .filter(|r| r.omega >= lo && r.omega <= hi)
        .collect()
}

/// Step control: the next step from the one `used`, by the Newton effort (aiming at
/// `target_iterations`) and the turning angle (aiming at half of `max_angle`), by at most a
/// factor of two either way, within `[min_step, max_step]` and under the resonance cap.
// The inputs are the step's own measurements and the run's fixed context; bundling them into a
// struct would only rename them.
#[allow(clippy::too_many_arguments)]
pub fn next_step(
    used: f64,
    iterations: usize,
    turn: f64,
    at: &Corrected,
    n: usize,
    resonances: &[Resonance],
    settings: &ContinuationSettings,
    scaling: Scaling,
) -> f64 {
    let f_iter = settings.target_iterations as f64 / iterations.max(1) as f64;
    let f_angle = if turn > 0.0 {
        0.5 * settings.max_angle / turn
    } else {
        2.0
    };
    let factor = f_iter.min(f_angle).clamp(0.5, 2.0);
    let ds = (used * factor).clamp(settings.min_step, settings.max_step);
    resonance_cap(ds, at, n, resonances, settings, scaling).max(settings.min_step)
}

/// Caps the step `ds` so that, moving along the tangent of `at`, the parameter changes by no
/// more than `resonance_resolution · max(b, |p − p_r|)` for the nearest resonance `p_r` of
/// half-width `b`.
pub fn resonance_cap(
    ds: f64,
    at: &Corrected,
    n: usize,
    resonances: &[Resonance],
    settings: &ContinuationSettings,
    scaling: Scaling,
) -> f64 {
    let omega = at.y[n] * scaling.omega;
    let t_omega = at.tangent[n].abs() * scaling.omega;
    if t_omega == 0.0 {
        return ds;
    }
    let floor_bw = |r: &Resonance| r.half_bandwidth.max(1e-6 * r.omega);
    let allowed = resonances
        .iter()
        .map(|r| settings.resonance_resolution * floor_bw(r).max((omega - r.omega).abs()))
        .fold(f64::INFINITY, f64::min);
    ds.min(allowed / t_omega)
}

/// True when `p` lies within a quarter of the chord's length of the chord from `a` to `b`
/// (with its foot inside the chord): the branch has come back to `p`.
pub fn passes_near(p: &[f64], a: &[f64], b: &[f64]) -> bool {
    let ab: Vec<f64> = b.iter().zip(a).map(|(x, y)| x - y).collect();
    let ap: Vec<f64> = p.iter().zip(a).map(|(x, y)| x - y).collect();
    let len2 = dot(&ab, &ab);
    if len2 == 0.0 {
        return false;
    }
    let t = dot(&ap, &ab) / len2;
    if !(0.0..=1.0).contains(&t) {
        return false;
    }
    let d2: f64 = ap.iter().zip(&ab).map(|(x, y)| (x - t * y).powi(2)).sum();
    d2 <= 0.0625 * len2
}

/// `(min, max)` of the settings' range.
pub fn range_of(settings: &ContinuationSettings) -> (f64, f64) {
    ordered(settings.omega_start, settings.omega_end)
}
