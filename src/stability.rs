//! Stability of periodic solutions by Floquet multipliers: the monodromy matrix of the
//! modal-truncated system, linearised about the harmonic-balance orbit.
//!
//! With the retained elastic modes `η` (h of them; rigid-body modes decouple because every
//! nonlinear element is orthogonal to them) and `Bφ = [b_lᵀφ_j]` (N_e × h), a perturbation
//! obeys
//!
//! `δη̈ + C_m δη̇ + Λ δη = −Bφᵀ [k(t) Bφ δη + c(t) Bφ δη̇]`,
//!
//! where `k_l(t) = ∂f_l/∂q` and `c_l(t) = ∂f_l/∂q̇` along the orbit and `C_m`, `Λ` are the modal
//! damping and stiffness. The monodromy matrix `Z(T)` (2h × 2h, `T = 2π/Ω`) is integrated by a
//! Strang splitting: the linear modal part is propagated exactly (2 × 2 per mode, so stiff
//! modes cost nothing in stability of the scheme), and the rank-N_e coupling is applied as a
//! kick at each step's midpoint (implicit midpoint in the velocity for dampers). The scheme is
//! second-order; its error is reported by repeating the integration with half the step.
//!
//! The multipliers are the eigenvalues of `Z(T)`. A point is stable when every multiplier has
//! `|μ| ≤ 1`; a real multiplier leaving through +1 marks a fold or a branch point, one through
//! −1 a period doubling, a complex pair a Neimark–Sacker bifurcation.

use crate::aft::{coefficient_count, derivative_coefficients, evaluate_at};
use crate::modal::ModalBasis;
use crate::nonlinear::NonlinearElement;
use crate::receptance::Attachments;
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, Par};
use num_complex::Complex64;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

fn default_min_steps() -> usize {
    128
}
fn default_step_phase() -> f64 {
    0.25
}
fn default_margin() -> f64 {
    1e-6
}

/// Settings of the Floquet analysis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StabilitySettings {
    /// Fewest integration steps per period. Default 128 (16 per harmonic at H = 8 of the
    /// coefficients' products).
    #[serde(default = "default_min_steps")]
    pub min_steps: usize,
    /// Largest phase advance `ω_j Δt` of the fastest retained mode per step (rad); with the
    /// harmonics it sets the steps per period. Default 0.25.
    #[serde(default = "default_step_phase")]
    pub max_step_phase: f64,
    /// `|μ| > 1 + margin` counts as unstable. Default 1e-6.
    #[serde(default = "default_margin")]
    pub margin: f64,
}

impl Default for StabilitySettings {
    fn default() -> Self {
        Self {
            min_steps: default_min_steps(),
            max_step_phase: default_step_phase(),
            margin: default_margin(),
        }
    }
}

/// The Floquet multipliers of one periodic solution.
#[derive(Debug, Clone, PartialEq)]
pub struct Floquet {
    /// Every multiplier (2h of them), from the finer integration.
    pub multipliers: Vec<Complex64>,
    /// Largest |μ|.
    pub max_abs: f64,
    /// Estimated error of the largest |μ|: a third of its change between N/2 and N steps (the
    /// finer value is kept).
    pub error: f64,
    /// Steps per period of the finer integration.
    pub steps: usize,
    /// Real multipliers above 1 + margin.
    pub real_above_one: usize,
    /// Real multipliers below −1 − margin.
    pub real_below_minus_one: usize,
    /// Complex multipliers with |μ| > 1 + margin (counted singly, so pairs count 2).
    pub complex_outside: usize,
}

impl Floquet {
    /// True when no multiplier lies outside the unit circle by more than the margin.
    pub fn is_stable(&self) -> bool {
        self.real_above_one + self.real_below_minus_one + self.complex_outside == 0
    }

    /// True when the label is trustworthy: the largest |μ| lies farther from 1 than three times
    /// its error estimate.
    pub fn is_confident(&self) -> bool {
        (self.max_abs - 1.0).abs() > 3.0 * self.error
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

/// The Floquet problem of a model: its retained elastic modes and element projections.
#[derive(Debug, Clone)]
pub struct FloquetProblem {
    omega: Vec<f64>,
    damping: Vec<f64>,
    /// `Bφ`, N_e × h.
    bphi: Mat<f64>,
    bphi_t: Mat<f64>,
    /// `G = Bφ Bφᵀ` (N_e × N_e), for the damper kick.
    gram: Mat<f64>,
    /// Static residual flexibility of the truncated modes at the elements, `Bᵀ G_res B`
    /// (N_e × N_e), or `None` without residual correction.
    residual: Option<Mat<f64>>,
    elements: Vec<NonlinearElement>,
    harmonics: usize,
}

impl FloquetProblem {
    /// The Floquet problem on the retained elastic modes of `modes`. With
    /// `residual_correction`, the static flexibility of the truncated modes acts at the
    /// elements as in the condensed harmonic balance: the element perturbation is
    /// `δq = (I + G_res k(t))⁻¹ Bφ δη`, so that the stability model and the harmonic-balance
    /// model are the same system (and a fold of the branch is a multiplier at +1). Dampers see
    /// the modal part of δq̇ only.
    pub fn new(
        modes: &ModalBasis,
        attachments: &Attachments,
        elements: &[NonlinearElement],
        harmonics: usize,
        residual_correction: bool,
    ) -> Self {
        let idx: Vec<usize> = (modes.rigid..modes.retained).collect();
        let h = idx.len();
        let ne = attachments.elements.len();
        let bphi = Mat::from_fn(ne, h, |l, j| {
            attachments.elements[l].dot_col(&modes.shapes, idx[j])
        });
        let residual = (residual_correction && modes.retained < modes.dofs()).then(|| {
            let mut g = Mat::<f64>::zeros(ne, ne);
            for j in modes.retained..modes.dofs() {
                if modes.omega[j] == 0.0 {
                    continue;
                }
                let w2 = modes.omega[j] * modes.omega[j];
                let b: Vec<f64> = (0..ne)
                    .map(|l| attachments.elements[l].dot_col(&modes.shapes, j))
                    .collect();
                for l in 0..ne {
                    for m in 0..ne {
                        g[(l, m)] += b[l] * b[m] / w2;
                    }
                }
            }
            g
        });
        Self {
            residual,
            omega: idx.iter().map(|&j| modes.omega[j]).collect(),
            damping: idx.iter().map(|&j| modes.modal_damping[j]).collect(),
            bphi_t: bphi.transpose().to_owned(),
            gram: &bphi * bphi.transpose(),
            bphi,
            elements: elements.to_vec(),
            harmonics,
        }
    }

    /// Number of modes h (the state has 2h entries).
    pub fn modes(&self) -> usize {
        self.omega.len()
    }

    /// Steps per period at `omega` (rad/s).
    pub fn steps(&self, omega: f64, s: &StabilitySettings) -> usize {
        let period = 2.0 * PI / omega;
        let wmax = self.omega.iter().fold(0.0f64, |a, &w| a.max(w));
        let by_phase = (wmax * period / s.max_step_phase).ceil() as usize;
        let by_harmonics = 32 * self.harmonics.max(1);
        // Small systems are cheap: give them more steps (4096 / h) for accuracy.
        let by_budget = 4096 / self.modes().max(1);
        s.min_steps.max(by_phase).max(by_harmonics).max(by_budget)
    }

    /// The monodromy matrix `Z(T)` for the orbit whose element coefficients are `unknowns`
    /// (element-major, crate ordering) at `omega`, with `steps` steps.
    pub fn monodromy(&self, unknowns: &[f64], omega: f64, steps: usize) -> Mat<f64> {
        let h = self.modes();
        let ne = self.elements.len();
        let nc = coefficient_count(self.harmonics);
        let period = 2.0 * PI / omega;
        let dt = period / steps as f64;
        // Exact half-step propagators of each mode: [[a, b], [c, d]] on (η, η̇).
        let half: Vec<[f64; 4]> = (0..h)
            .map(|j| oscillator_propagator(self.omega[j], self.damping[j], 0.5 * dt))
            .collect();
        let mut z = Mat::<f64>::identity(2 * h, 2 * h);
        let mut p = Mat::<f64>::zeros(ne, 2 * h);
        let mut pv = Mat::<f64>::zeros(ne, 2 * h);
        let mut dq = vec![0.0; nc];
        let derivs: Vec<Vec<f64>> = (0..ne)
            .map(|l| {
                derivative_coefficients(&unknowns[l * nc..(l + 1) * nc], &mut dq);
                dq.clone()
            })
            .collect();
        let has_damper = self.elements.iter().any(|e| e.kind.depends_on_velocity());
        let mut kk = vec![0.0; ne];
        let mut cc = vec![0.0; ne];
        for n in 0..steps {
            apply_propagators(&mut z, &half, h);
            // Coefficients at the midpoint.
            let tau = omega * (n as f64 + 0.5) * dt;
            for l in 0..ne {
                let q = evaluate_at(&unknowns[l * nc..(l + 1) * nc], tau);
                let qd = omega * evaluate_at(&derivs[l], tau);
                let (_, k, c) = self.elements[l].kind.evaluate(q, qd);
                kk[l] = k;
                cc[l] = c;
            }
            // Stiffness kick: η̇ −= Δt Bφᵀ k̃ Bφ η, with k̃ = k (I + G_res k)⁻¹ = (I + k G_res)⁻¹ k.
            matmul(
                p.as_mut(),
                Accum::Replace,
                self.bphi.as_ref(),
                z.subrows(0, h),
                1.0,
                Par::Seq,
            );
            if let Some(g) = &self.residual {
                // p ← (I + G_res k)⁻¹ p, then p ← k p.
                let a = Mat::from_fn(
                    ne,
                    ne,
                    |l, m| if l == m { 1.0 } else { 0.0 } + g[(l, m)] * kk[m],
                );
                crate::newton::lu_solve_in_place(&a, &mut p);
            }
            for l in 0..ne {
                for col in 0..2 * h {
                    p[(l, col)] *= -dt * kk[l];
                }
            }
            if has_damper {
                // Implicit midpoint in the velocity: (I + Δt/2 W) η̇⁺ = (I − Δt/2 W) η̇ + kick,
                // W = Bφᵀ c Bφ, solved by the Woodbury form on the N_e × N_e system.
                matmul(
                    pv.as_mut(),
                    Accum::Replace,
                    self.bphi.as_ref(),
                    z.subrows(h, h),
                    1.0,
                    Par::Seq,
                );
                // rhs_e = Bφ[(I − Δt/2 W) η̇ + Bφᵀ p] = pv − Δt/2 G c pv + G p, with G = Bφ Bφᵀ.
                let g = &self.gram;
                let mut rhs = pv.clone();
                for col in 0..2 * h {
                    for l in 0..ne {
                        let mut v = 0.0;
                        for m in 0..ne {
                            v += g[(l, m)] * (-0.5 * dt * cc[m] * pv[(m, col)] + p[(m, col)]);
                        }
                        rhs[(l, col)] += v;
                    }
                }
                // (I + Δt/2 G c) y = rhs gives y = Bφ η̇⁺.
                let a = Mat::from_fn(
                    ne,
                    ne,
                    |l, m| if l == m { 1.0 } else { 0.0 } + 0.5 * dt * g[(l, m)] * cc[m],
                );
                let mut y = rhs;
                crate::newton::lu_solve_in_place(&a, &mut y);
                // η̇⁺ = η̇ + Bφᵀ [p − Δt/2 c (pv + y)].
                for col in 0..2 * h {
                    for l in 0..ne {
                        p[(l, col)] -= 0.5 * dt * cc[l] * (pv[(l, col)] + y[(l, col)]);
                    }
                }
            }
            matmul(
                z.subrows_mut(h, h),
                Accum::Add,
                self.bphi_t.as_ref(),
                p.as_ref(),
                1.0,
                Par::Seq,
            );
            apply_propagators(&mut z, &half, h);
        }
        z
    }

    /// The Floquet multipliers at an orbit, with an error estimate from a second integration
    /// with half the steps: the scheme is second-order, so the error of the finer result is
    /// about a third of the difference (Richardson).
    pub fn floquet(&self, unknowns: &[f64], omega: f64, s: &StabilitySettings) -> Floquet {
        let n = self.steps(omega, s);
        let coarse = self.multipliers(&self.monodromy(unknowns, omega, n.div_ceil(2)));
        let fine = self.multipliers(&self.monodromy(unknowns, omega, n));
        let max_of = |v: &[Complex64]| v.iter().map(|m| m.norm()).fold(0.0, f64::max);
        let max_abs = max_of(&fine);
        let error = (max_abs - max_of(&coarse)).abs() / 3.0;
        let lim = 1.0 + s.margin;
        let real = |m: &Complex64| m.im == 0.0;
        Floquet {
            real_above_one: fine.iter().filter(|m| real(m) && m.re > lim).count(),
            real_below_minus_one: fine.iter().filter(|m| real(m) && m.re < -lim).count(),
            complex_outside: fine.iter().filter(|m| !real(m) && m.norm() > lim).count(),
            multipliers: fine,
            max_abs,
            error,
            steps: n,
        }
    }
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

impl FloquetProblem {
    /// Eigenvalues of a monodromy matrix, after the similarity `(η, η̇) → (η, η̇/ω_j)` that
    /// brings both halves of the state to one scale. A QR iteration that does not converge
    /// yields NaN multipliers, which count as neither stable nor unstable.
    fn multipliers(&self, z: &Mat<f64>) -> Vec<Complex64> {
        let h = self.modes();
        let mut m = z.clone();
        for j in 0..h {
            let w = self.omega[j];
            for c in 0..2 * h {
                m[(h + j, c)] /= w;
            }
            for r in 0..2 * h {
                m[(r, h + j)] *= w;
            }
        }
        crate::linalg::eigenvalues(&m)
            .unwrap_or_else(|_| vec![Complex64::new(f64::NAN, 0.0); 2 * h])
    }
}

/// `exp(τ [[0, 1], [−ω², −c]])` as `[a, b, c, d]` (row-major).
fn oscillator_propagator(omega: f64, c: f64, tau: f64) -> [f64; 4] {
    let s = -0.5 * c;
    let disc = omega * omega - 0.25 * c * c;
    let e = (s * tau).exp();
    // e^{sτ}[cos(wτ) I + sin(wτ)/w (A − s I)], with cos/sin → cosh/sinh when overdamped.
    let (co, si_over_w) = if disc > 0.0 {
        let w = disc.sqrt();
        ((w * tau).cos(), (w * tau).sin() / w)
    } else if disc < 0.0 {
        let w = (-disc).sqrt();
        ((w * tau).cosh(), (w * tau).sinh() / w)
    } else {
        (1.0, tau)
    };
    // A − sI = [[−s, 1], [−ω², −c − s]]
    [
        e * (co - s * si_over_w),
        e * si_over_w,
        e * (-omega * omega * si_over_w),
        e * (co + (-c - s) * si_over_w),
    ]
}

fn apply_propagators(z: &mut Mat<f64>, props: &[[f64; 4]], h: usize) {
    let cols = z.ncols();
    for (j, p) in props.iter().enumerate() {
        for col in 0..cols {
            let (x, v) = (z[(j, col)], z[(h + j, col)]);
            z[(j, col)] = p[0] * x + p[1] * v;
            z[(h + j, col)] = p[2] * x + p[3] * v;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The propagator is the matrix exponential: compared with a fine explicit Taylor series.
    #[test]
    fn oscillator_propagator_is_the_exponential() {
        for &(w, c, t) in &[
            (3.0, 0.2, 0.7),
            (1.0, 3.0, 0.4),
            (2.0, 4.0, 0.3),
            (5.0, 0.0, 1.1),
        ] {
            let p = oscillator_propagator(w, c, t);
            // exp by Taylor with scaling and squaring.
            let a = [[0.0, 1.0], [-w * w, -c]];
            let s = 2f64.powi(10);
            let mut term = [[1.0, 0.0], [0.0, 1.0]];
            let mut sum = term;
            for k in 1..30 {
                let mut nt = [[0.0; 2]; 2];
                for i in 0..2 {
                    for j in 0..2 {
                        nt[i][j] = (term[i][0] * a[0][j] + term[i][1] * a[1][j]) * t / s / k as f64;
                    }
                }
                term = nt;
                for i in 0..2 {
                    for j in 0..2 {
                        sum[i][j] += term[i][j];
                    }
                }
            }
            for _ in 0..10 {
                let mut sq = [[0.0; 2]; 2];
                for i in 0..2 {
                    for j in 0..2 {
                        sq[i][j] = sum[i][0] * sum[0][j] + sum[i][1] * sum[1][j];
                    }
                }
                sum = sq;
            }
            let flat = [sum[0][0], sum[0][1], sum[1][0], sum[1][1]];
            for k in 0..4 {
                assert!(
                    (p[k] - flat[k]).abs() < 1e-10 * (1.0 + flat[k].abs()),
                    "ω={w} c={c}: {p:?} vs {flat:?}"
                );
            }
        }
    }
}
