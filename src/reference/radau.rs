//! An adaptive, L-stable integrator of the full model in physical coordinates: the three-stage
//! Radau IIA collocation method (order 5) with embedded error estimate and step-size control,
//! after E. Hairer and G. Wanner, *Solving Ordinary Differential Equations II*, 2nd ed.,
//! Springer 1996, §IV.8 (the code RADAU5).
//!
//! The equations are those of every DOF of the structure, with its physical mass, damping and
//! stiffness matrices, written in first order with a mass matrix,
//!
//! `𝓜 ẏ = f(t, y)`, `y = [x; v]`, `𝓜 = diag(I, M)`,
//! `f = [v; p(t) − K x − C v − Σ_l b_l f_l(b_lᵀx, b_lᵀv)]`,
//!
//! for one or several columns at once (a state, the columns of a fundamental matrix, or both).
//! Its linearisation about a trajectory is `J(t) = [[0, I], [−K − B k(t) Bᵀ, −C − B c(t) Bᵀ]]`
//! with `k_l = ∂f_l/∂q`, `c_l = ∂f_l/∂q̇` (B = [b_1 … b_{N_e}], n × N_e).
//!
//! A step of length h solves the collocation equations for the stage increments
//! `Z_i ≈ y(t₀ + c_i h) − y₀` (i = 1..3),
//! `G_i(Z) = Σ_j (A⁻¹)_{ij} 𝓜 Z_j − h f(t₀ + c_i h, y₀ + Z_i) = 0`,
//! by simplified Newton iterations with the matrix `A⁻¹ ⊗ 𝓜 − h I ⊗ J̄`, `J̄` the
//! linearisation at the middle of the step. The eigen-decomposition `T⁻¹ A⁻¹ T = diag(γ, λ, λ̄)`
//! splits it into one real and one complex system `(λ 𝓜 − h J̄) w = r`; eliminating the
//! velocity (`w_v = (λ w_x − r_x)/h`) leaves the n × n matrix `λ² M + λ h C̄ + h² K̄`. Its
//! constant part `λ² M + λ h C + h² K` is factored by dense LU once per step size (a step is
//! kept unchanged unless the controller asks for a change beyond ×1.2, and an interval is
//! divided evenly), and the element part `B diag(λ h c̄ + h² k̄) Bᵀ`, of rank N_e, is added by
//! the Woodbury identity at every step. Iterations continue until the increment is below 1 % of the
//! tolerance, so the collocation equations are solved, not approximated. The solution is
//! `y₁ = y₀ + Z₃` (stiffly accurate).
//!
//! The local error estimate is Hairer's: `e = (γ 𝓜 − h J̄)⁻¹ [h f(t₀, y₀) + 𝓜 Σ d_i Z_i]`,
//! `d = (−(13 + 7√6)/3, (−13 + 7√6)/3, −1/3)`, recomputed once from `f(t₀, y₀ + e)` after a
//! rejection (which filters the stiff components). It is measured column by column, the
//! displacement and velocity blocks of a column each relative to the larger of their own size
//! and the other block's size converted by the rate `ω_s` (`v ~ ω_s x`), in the root mean
//! square over the rows, and the worst column decides. A step is accepted when the estimate is
//! at most the tolerance, and the next step is `h · clamp(0.9 err^(−1/4), 0.2, 4)`.
//! Nothing is modal, nothing is split, no step is fixed.

use faer::linalg::matmul::matmul;
use faer::linalg::solvers::Solve;
use faer::reborrow::ReborrowMut;
use faer::{Accum, Mat, MatMut, MatRef, Par};
use num_complex::Complex64;
use thiserror::Error;

/// The linear structure in physical coordinates, with the nonlinear elements' weight vectors.
#[derive(Debug, Clone)]
pub struct Structure {
    /// Number of DOFs n.
    pub n: usize,
    /// Mass matrix M, n × n (SI units: kg, kg·m² on rotational DOFs).
    pub mass: Mat<f64>,
    /// Stiffness matrix K, n × n (SI units: N/m, N·m/rad on rotational DOFs).
    pub stiffness: Mat<f64>,
    /// The viscous damping matrix C (dense).
    pub damping: Mat<f64>,
    /// `B` (n × N_e): column l is the weight vector of element l.
    pub b: Mat<f64>,
}

impl Structure {
    /// The structure of `model` with the damping matrix `damping`.
    pub fn new(model: &crate::model::Model, damping: Mat<f64>) -> Self {
        let n = model.system.dofs();
        let ne = model.elements.len();
        let mut b = Mat::<f64>::zeros(n, ne);
        for (l, e) in model.elements.iter().enumerate() {
            for &(i, w) in e.weights.entries() {
                b[(i, l)] += w;
            }
        }
        Self {
            n,
            mass: model.system.mass().clone(),
            stiffness: model.system.stiffness().clone(),
            damping,
            b,
        }
    }

    /// Number of nonlinear elements.
    pub fn elements(&self) -> usize {
        self.b.ncols()
    }

    /// `[v; −K x − C v]` of the columns of `y` into `out`.
    pub fn linear_part(&self, y: MatRef<'_, f64>, mut out: MatMut<'_, f64>) {
        let n = self.n;
        out.rb_mut().subrows_mut(0, n).copy_from(y.subrows(n, n));
        matmul(
            out.rb_mut().subrows_mut(n, n),
            Accum::Replace,
            self.stiffness.as_ref(),
            y.subrows(0, n),
            -1.0,
            Par::Seq,
        );
        matmul(
            out.rb_mut().subrows_mut(n, n),
            Accum::Add,
            self.damping.as_ref(),
            y.subrows(n, n),
            -1.0,
            Par::Seq,
        );
    }

    /// Adds `−B (k ∘ Bᵀ x + c ∘ Bᵀ v)` to the velocity rows of `out`, for the columns of `y`
    /// (the element part of the linearisation).
    pub fn add_element_rates(
        &self,
        k: &[f64],
        c: &[f64],
        y: MatRef<'_, f64>,
        mut out: MatMut<'_, f64>,
    ) {
        let n = self.n;
        let ne = self.elements();
        if ne == 0 {
            return;
        }
        let bt = self.b.transpose();
        let mut q = bt * y.subrows(0, n);
        let qd = bt * y.subrows(n, n);
        for j in 0..q.ncols() {
            for l in 0..ne {
                q[(l, j)] = k[l] * q[(l, j)] + c[l] * qd[(l, j)];
            }
        }
        matmul(
            out.rb_mut().subrows_mut(n, n),
            Accum::Add,
            self.b.as_ref(),
            q.as_ref(),
            -1.0,
            Par::Seq,
        );
    }

    /// `𝓜 y`: the displacement rows unchanged, `M v` in the velocity rows.
    fn apply_mass(&self, y: MatRef<'_, f64>) -> Mat<f64> {
        let n = self.n;
        let mut out = y.to_owned();
        matmul(
            out.as_mut().subrows_mut(n, n),
            Accum::Replace,
            self.mass.as_ref(),
            y.subrows(n, n),
            1.0,
            Par::Seq,
        );
        out
    }
}

/// The right-hand side of `𝓜 ẏ = f(t, y)` on the structure.
pub trait Dynamics {
    /// The element rates `(k, c)` of the linearisation `J̄` for the Newton matrix of a step
    /// from `(t, y)` (one entry per element).
    fn newton_rates(&self, t: f64, y: MatRef<'_, f64>) -> (Vec<f64>, Vec<f64>);
    /// `f(t, y)` into `out` (2n × columns of `y`).
    fn eval(&self, t: f64, y: MatRef<'_, f64>, out: MatMut<'_, f64>);
}

/// Settings of the integrator.
#[derive(Debug, Clone, PartialEq)]
pub struct RadauSettings {
    /// Local error tolerance per step (relative, in the column-block norm). Default 1e-10.
    pub tolerance: f64,
    /// Most steps (accepted and rejected) per call before giving up. Default 200 000.
    pub max_steps: usize,
}

impl Default for RadauSettings {
    fn default() -> Self {
        Self {
            tolerance: 1e-10,
            max_steps: 200_000,
        }
    }
}

/// What the integrator did.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct RadauStats {
    /// Accepted steps.
    pub steps: usize,
    /// Rejected steps (error too large or Newton not converging).
    pub rejected: usize,
    /// Newton iterations, in total.
    pub newton_iterations: usize,
    /// Factorisations of the constant part (one real and one complex n × n LU each), made
    /// whenever the step size changes.
    pub factorizations: usize,
    /// Evaluations of `f` (per block of columns).
    pub evaluations: usize,
    /// Largest accepted local error estimate, as a fraction of the tolerance.
    pub max_error: f64,
    /// Smallest and largest accepted step (s).
    pub min_step: f64,
    /// Largest accepted step (s).
    pub max_step: f64,
}

/// Failures of the integrator.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum RadauError {
    /// The step size fell to `1e-14·max(|t₁ − t₀|, |t|)` or below.
    #[error("the step size fell to {step} s at t = {t} s (the solution is not smooth there or it diverges)", step = crate::limits::Sig(*step), t = crate::limits::Sig(*t))]
    StepTooSmall {
        /// Time at which it happened (s).
        t: f64,
        /// The step size reached (s).
        step: f64,
    },
    /// The step budget was used up over an interval.
    #[error("more than {max} steps between t = {from} s and {to} s", from = crate::limits::Sig(*from), to = crate::limits::Sig(*to))]
    TooManySteps {
        /// The step budget `max_steps` (attempts, rejected ones included).
        max: usize,
        /// Start of the interval (s).
        from: f64,
        /// End of the interval (s).
        to: f64,
    },
    /// A step's error estimate is NaN or infinite (the solution is not finite).
    #[error("a non-finite value appeared at t = {t} s", t = crate::limits::Sig(*t))]
    NonFinite {
        /// Time at which it appeared (s).
        t: f64,
    },
}

/// The Radau IIA coefficients and the eigen-decomposition of `A⁻¹`.
struct Tableau {
    c: [f64; 3],
    a_inv: [[f64; 3]; 3],
    /// Real eigenvalue γ of `A⁻¹` and the complex one λ (Im > 0).
    gamma: f64,
    lambda: Complex64,
    /// `T` (columns: eigenvectors of γ, λ, λ̄) and `T⁻¹`.
    t: [[Complex64; 3]; 3],
    t_inv: [[Complex64; 3]; 3],
    d: [f64; 3],
}

fn inverse3(m: &[[Complex64; 3]; 3]) -> [[Complex64; 3]; 3] {
    let c = |i: usize, j: usize| m[i % 3][j % 3];
    let mut adj = [[Complex64::new(0.0, 0.0); 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            // Cofactor of (j, i) placed at (i, j).
            adj[i][j] = c(j + 1, i + 1) * c(j + 2, i + 2) - c(j + 1, i + 2) * c(j + 2, i + 1);
        }
    }
    let det = m[0][0] * adj[0][0] + m[0][1] * adj[1][0] + m[0][2] * adj[2][0];
    let mut out = adj;
    for row in out.iter_mut() {
        for v in row.iter_mut() {
            *v /= det;
        }
    }
    out
}

impl Tableau {
    fn new() -> Self {
        let s6 = 6f64.sqrt();
        let a = [
            [
                (88.0 - 7.0 * s6) / 360.0,
                (296.0 - 169.0 * s6) / 1800.0,
                (-2.0 + 3.0 * s6) / 225.0,
            ],
            [
                (296.0 + 169.0 * s6) / 1800.0,
                (88.0 + 7.0 * s6) / 360.0,
                (-2.0 - 3.0 * s6) / 225.0,
            ],
            [(16.0 - s6) / 36.0, (16.0 + s6) / 36.0, 1.0 / 9.0],
        ];
        let ac: [[Complex64; 3]; 3] =
            std::array::from_fn(|i| std::array::from_fn(|j| Complex64::new(a[i][j], 0.0)));
        let ai = inverse3(&ac);
        let a_inv: [[f64; 3]; 3] = std::array::from_fn(|i| std::array::from_fn(|j| ai[i][j].re));
        let ev = crate::linalg::eigenvalues(&Mat::from_fn(3, 3, |i, j| a_inv[i][j]))
            .expect("eigenvalues of a 3 × 3 matrix");
        let gamma = ev
            .iter()
            .find(|z| z.im == 0.0)
            .expect("a real eigenvalue")
            .re;
        let lambda = *ev.iter().find(|z| z.im > 0.0).expect("a complex pair");
        // Eigenvector of μ: the cross product of two rows of A⁻¹ − μI (the best conditioned
        // pair), which is orthogonal to both and so spans the null space.
        let eigvec = |mu: Complex64| -> [Complex64; 3] {
            let r: [[Complex64; 3]; 3] = std::array::from_fn(|i| {
                std::array::from_fn(|j| {
                    ai[i][j] - if i == j { mu } else { Complex64::new(0.0, 0.0) }
                })
            });
            let cross = |p: &[Complex64; 3], q: &[Complex64; 3]| {
                [
                    p[1] * q[2] - p[2] * q[1],
                    p[2] * q[0] - p[0] * q[2],
                    p[0] * q[1] - p[1] * q[0],
                ]
            };
            let cands = [
                cross(&r[0], &r[1]),
                cross(&r[0], &r[2]),
                cross(&r[1], &r[2]),
            ];
            let norm = |v: &[Complex64; 3]| v.iter().map(|z| z.norm_sqr()).sum::<f64>();
            let best = cands
                .iter()
                .max_by(|x, y| norm(x).total_cmp(&norm(y)))
                .expect("three candidates");
            let s = norm(best).sqrt();
            best.map(|z| z / s)
        };
        let v1 = eigvec(Complex64::new(gamma, 0.0)).map(|z| Complex64::new(z.re, 0.0));
        let v2 = eigvec(lambda);
        let t: [[Complex64; 3]; 3] = std::array::from_fn(|i| [v1[i], v2[i], v2[i].conj()]);
        let t_inv = inverse3(&t);
        Self {
            c: [(4.0 - s6) / 10.0, (4.0 + s6) / 10.0, 1.0],
            a_inv,
            gamma,
            lambda,
            t,
            t_inv,
            d: [
                -(13.0 + 7.0 * s6) / 3.0,
                (-13.0 + 7.0 * s6) / 3.0,
                -1.0 / 3.0,
            ],
        }
    }
}

/// The constant part of the stage matrices for one step size h, factored once:
/// `E₀(μ) = μ² M + μ h C + h² K` for μ ∈ {γ, λ}, with `P₀(μ) = μ M + h C` and
/// `U(μ) = E₀(μ)⁻¹ B`, `Bᵀ U(μ)` for the Woodbury identity.
struct ConstantPart {
    h: f64,
    lu_real: faer::linalg::solvers::PartialPivLu<f64>,
    lu_complex: faer::linalg::solvers::PartialPivLu<Complex64>,
    p_real: Mat<f64>,
    p_complex: Mat<Complex64>,
    u_real: Mat<f64>,
    u_complex: Mat<Complex64>,
    btu_real: Mat<f64>,
    btu_complex: Mat<Complex64>,
}

impl ConstantPart {
    fn new(s: &Structure, h: f64, gamma: f64, lambda: Complex64) -> Self {
        let n = s.n;
        let (m, c, k) = (&s.mass, &s.damping, &s.stiffness);
        let e_real = Mat::from_fn(n, n, |i, j| {
            gamma * gamma * m[(i, j)] + gamma * h * c[(i, j)] + h * h * k[(i, j)]
        });
        let e_complex = Mat::from_fn(n, n, |i, j| {
            lambda * lambda * m[(i, j)] + lambda * (h * c[(i, j)]) + h * h * k[(i, j)]
        });
        let lu_real = e_real.partial_piv_lu();
        let lu_complex = e_complex.partial_piv_lu();
        let mut u_real = s.b.clone();
        lu_real.solve_in_place(u_real.as_mut());
        let bc = Mat::from_fn(n, s.elements(), |i, l| Complex64::new(s.b[(i, l)], 0.0));
        let mut u_complex = bc.clone();
        lu_complex.solve_in_place(u_complex.as_mut());
        Self {
            h,
            btu_real: s.b.transpose() * &u_real,
            btu_complex: bc.transpose() * &u_complex,
            lu_real,
            lu_complex,
            p_real: Mat::from_fn(n, n, |i, j| gamma * m[(i, j)] + h * c[(i, j)]),
            p_complex: Mat::from_fn(n, n, |i, j| lambda * m[(i, j)] + h * c[(i, j)]),
            u_real,
            u_complex,
        }
    }
}

/// The stage systems `(μ 𝓜 − h J̄) w = r` of one step, μ ∈ {γ, λ}, with the element part
/// `B diag(k̄, c̄) Bᵀ` of `J̄` added to the constant part by the Woodbury identity:
/// `E(μ) = E₀(μ) + B D(μ) Bᵀ`, `D(μ) = diag(μ h c̄ + h² k̄)`, so
/// `E(μ)⁻¹ = E₀⁻¹ − U (I + D BᵀU)⁻¹ D Bᵀ E₀⁻¹`.
struct StageSolver<'a> {
    base: &'a ConstantPart,
    structure: &'a Structure,
    gamma: f64,
    lambda: Complex64,
    c: Vec<f64>,
    d_real: Vec<f64>,
    d_complex: Vec<Complex64>,
    /// `I + D BᵀU` (N_e × N_e), factored.
    s_real: Option<faer::linalg::solvers::PartialPivLu<f64>>,
    s_complex: Option<faer::linalg::solvers::PartialPivLu<Complex64>>,
}

impl<'a> StageSolver<'a> {
    fn new(
        structure: &'a Structure,
        base: &'a ConstantPart,
        k: &[f64],
        c: &[f64],
        gamma: f64,
        lambda: Complex64,
    ) -> Self {
        let h = base.h;
        let ne = structure.elements();
        let active = k.iter().chain(c).any(|&v| v != 0.0);
        let d_real: Vec<f64> = (0..ne).map(|l| gamma * h * c[l] + h * h * k[l]).collect();
        let d_complex: Vec<Complex64> = (0..ne)
            .map(|l| lambda * (h * c[l]) + h * h * k[l])
            .collect();
        let s_real = active.then(|| {
            Mat::from_fn(ne, ne, |i, j| {
                f64::from(i == j) + d_real[i] * base.btu_real[(i, j)]
            })
            .partial_piv_lu()
        });
        let s_complex = active.then(|| {
            Mat::from_fn(ne, ne, |i, j| {
                Complex64::new(f64::from(i == j), 0.0) + d_complex[i] * base.btu_complex[(i, j)]
            })
            .partial_piv_lu()
        });
        Self {
            base,
            structure,
            gamma,
            lambda,
            c: c.to_vec(),
            d_real,
            d_complex,
            s_real,
            s_complex,
        }
    }

    /// Solves `(γ 𝓜 − h J̄) w = r` (2n × m) in place.
    fn solve_real(&self, r: &mut Mat<f64>) {
        let b = &self.structure.b;
        let n = b.nrows();
        let h = self.base.h;
        let rx = r.subrows(0, n).to_owned();
        // rhs = h r_v + (P₀ + h B c̄ Bᵀ) r_x
        let mut wx = r.subrows(n, n) * h;
        matmul(
            wx.as_mut(),
            Accum::Add,
            self.base.p_real.as_ref(),
            rx.as_ref(),
            1.0,
            Par::Seq,
        );
        if let Some(sl) = &self.s_real {
            let mut q = b.transpose() * &rx;
            for j in 0..q.ncols() {
                for l in 0..q.nrows() {
                    q[(l, j)] *= h * self.c[l];
                }
            }
            matmul(
                wx.as_mut(),
                Accum::Add,
                b.as_ref(),
                q.as_ref(),
                1.0,
                Par::Seq,
            );
            self.base.lu_real.solve_in_place(wx.as_mut());
            let mut t = b.transpose() * &wx;
            for j in 0..t.ncols() {
                for l in 0..t.nrows() {
                    t[(l, j)] *= self.d_real[l];
                }
            }
            sl.solve_in_place(t.as_mut());
            matmul(
                wx.as_mut(),
                Accum::Add,
                self.base.u_real.as_ref(),
                t.as_ref(),
                -1.0,
                Par::Seq,
            );
        } else {
            self.base.lu_real.solve_in_place(wx.as_mut());
        }
        let inv_h = 1.0 / h;
        for j in 0..r.ncols() {
            for i in 0..n {
                r[(n + i, j)] = (self.gamma * wx[(i, j)] - rx[(i, j)]) * inv_h;
                r[(i, j)] = wx[(i, j)];
            }
        }
    }

    /// Solves `(λ 𝓜 − h J̄) w = r` (2n × m, complex) in place.
    fn solve_complex(&self, r: &mut Mat<Complex64>) {
        let b = &self.structure.b;
        let n = b.nrows();
        let ne = b.ncols();
        let h = self.base.h;
        let one = Complex64::new(1.0, 0.0);
        let rx = r.subrows(0, n).to_owned();
        let mut wx = Mat::from_fn(n, r.ncols(), |i, j| r[(n + i, j)] * h);
        matmul(
            wx.as_mut(),
            Accum::Add,
            self.base.p_complex.as_ref(),
            rx.as_ref(),
            one,
            Par::Seq,
        );
        if let Some(sl) = &self.s_complex {
            let btx = |x: &Mat<Complex64>| {
                Mat::from_fn(ne, x.ncols(), |l, j| {
                    (0..n)
                        .filter(|&i| b[(i, l)] != 0.0)
                        .map(|i| x[(i, j)] * b[(i, l)])
                        .sum::<Complex64>()
                })
            };
            let q = btx(&rx);
            for j in 0..r.ncols() {
                for l in 0..ne {
                    let v = q[(l, j)] * (h * self.c[l]);
                    for i in 0..n {
                        if b[(i, l)] != 0.0 {
                            wx[(i, j)] += v * b[(i, l)];
                        }
                    }
                }
            }
            self.base.lu_complex.solve_in_place(wx.as_mut());
            let mut t = btx(&wx);
            for j in 0..t.ncols() {
                for l in 0..ne {
                    t[(l, j)] *= self.d_complex[l];
                }
            }
            sl.solve_in_place(t.as_mut());
            matmul(
                wx.as_mut(),
                Accum::Add,
                self.base.u_complex.as_ref(),
                t.as_ref(),
                -one,
                Par::Seq,
            );
        } else {
            self.base.lu_complex.solve_in_place(wx.as_mut());
        }
        let inv_h = 1.0 / h;
        for j in 0..r.ncols() {
            for i in 0..n {
                r[(n + i, j)] = (self.lambda * wx[(i, j)] - rx[(i, j)]) * inv_h;
                r[(i, j)] = wx[(i, j)];
            }
        }
    }
}

/// The scales of the column blocks of `y0` and `y1` (displacement, velocity) for the error
/// norm: each block's largest entry, raised to the other block's converted by `rate`.
fn block_scales(y0: MatRef<'_, f64>, y1: MatRef<'_, f64>, n: usize, rate: f64) -> Vec<(f64, f64)> {
    (0..y0.ncols())
        .map(|j| {
            let mut sx: f64 = 0.0;
            let mut sv: f64 = 0.0;
            for i in 0..n {
                sx = sx.max(y0[(i, j)].abs()).max(y1[(i, j)].abs());
                sv = sv.max(y0[(n + i, j)].abs()).max(y1[(n + i, j)].abs());
            }
            (sx.max(sv / rate), sv.max(sx * rate))
        })
        .collect()
}

/// The worst column's root-mean-square of `e` relative to `tol` times its block scales.
fn scaled_norm(e: MatRef<'_, f64>, scales: &[(f64, f64)], n: usize, tol: f64) -> f64 {
    let mut worst: f64 = 0.0;
    for (j, &(sx, sv)) in scales.iter().enumerate() {
        if sx == 0.0 && sv == 0.0 {
            continue;
        }
        let mut s = 0.0;
        for i in 0..n {
            s += (e[(i, j)] / (tol * sx)).powi(2) + (e[(n + i, j)] / (tol * sv)).powi(2);
        }
        worst = worst.max((s / (2 * n) as f64).sqrt());
    }
    worst
}

/// Integrates `𝓜 ẏ = f(t, y)` from `t0` to `t1` in place. `h` is the first trial step and
/// returns the last proposed one (to carry into the next call); `rate` is the rate `ω_s`
/// (rad/s) that relates the displacement and velocity blocks in the error norm (the
/// excitation frequency, say).
#[expect(
    clippy::float_cmp,
    reason = "the constant part is rebuilt when the step changes at all"
)]
#[allow(clippy::too_many_arguments)]
pub fn integrate(
    s: &Structure,
    d: &dyn Dynamics,
    t0: f64,
    t1: f64,
    y: &mut Mat<f64>,
    h: &mut f64,
    rate: f64,
    settings: &RadauSettings,
    stats: &mut RadauStats,
) -> Result<(), RadauError> {
    let tab = Tableau::new();
    let n = s.n;
    let m = y.ncols();
    let tol = settings.tolerance;
    let mut t = t0;
    let mut first = true;
    let mut rejected_last = false;
    let mut attempts = 0;
    let span = t1 - t0;
    let mut base: Option<ConstantPart> = None;
    while t < t1 - 1e-14 * span.abs() {
        attempts += 1;
        if attempts > settings.max_steps {
            return Err(RadauError::TooManySteps {
                max: settings.max_steps,
                from: t0,
                to: t1,
            });
        }
        let proposed = *h;
        // Divide the rest of the interval evenly, so that the step (and its factorisation)
        // stays the same up to t1.
        let rest = t1 - t;
        let hh = rest / (rest / proposed * (1.0 - 1e-12)).ceil().max(1.0);
        if hh <= 1e-14 * span.abs().max(t.abs()) {
            return Err(RadauError::StepTooSmall { t, step: hh });
        }
        let (kr, cr) = d.newton_rates(t + 0.5 * hh, y.as_ref());
        if base.as_ref().is_none_or(|b| b.h != hh) {
            base = Some(ConstantPart::new(s, hh, tab.gamma, tab.lambda));
            stats.factorizations += 1;
        }
        let solver = StageSolver::new(
            s,
            base.as_ref().expect("factored above"),
            &kr,
            &cr,
            tab.gamma,
            tab.lambda,
        );
        let scales0 = block_scales(y.as_ref(), y.as_ref(), n, rate);
        // Simplified Newton iterations on the collocation equations.
        let mut z: Vec<Mat<f64>> = (0..3).map(|_| Mat::<f64>::zeros(2 * n, m)).collect();
        let mut f: Vec<Mat<f64>> = (0..3).map(|_| Mat::<f64>::zeros(2 * n, m)).collect();
        let mut converged = false;
        let mut previous = f64::INFINITY;
        for it in 0..12 {
            stats.newton_iterations += 1;
            let mz: Vec<Mat<f64>> = z.iter().map(|zi| s.apply_mass(zi.as_ref())).collect();
            let mut g: Vec<Mat<f64>> = Vec::with_capacity(3);
            for i in 0..3 {
                let yi = &*y + &z[i];
                d.eval(t + tab.c[i] * hh, yi.as_ref(), f[i].as_mut());
                stats.evaluations += 1;
                let mut gi = &f[i] * (-hh);
                for j in 0..3 {
                    gi += &mz[j] * tab.a_inv[i][j];
                }
                g.push(gi);
            }
            // Transformed residuals: (T⁻¹ G)_0 (real) and (T⁻¹ G)_1 (complex).
            let mut w0 = Mat::from_fn(2 * n, m, |r, c| {
                -(0..3)
                    .map(|i| tab.t_inv[0][i].re * g[i][(r, c)])
                    .sum::<f64>()
            });
            let mut w1 = Mat::from_fn(2 * n, m, |r, c| {
                -(0..3)
                    .map(|i| tab.t_inv[1][i] * g[i][(r, c)])
                    .sum::<Complex64>()
            });
            solver.solve_real(&mut w0);
            solver.solve_complex(&mut w1);
            let mut dn: f64 = 0.0;
            for i in 0..3 {
                let (ti0, ti1) = (tab.t[i][0].re, tab.t[i][1]);
                let dz = Mat::from_fn(2 * n, m, |r, c| {
                    ti0 * w0[(r, c)] + 2.0 * (ti1 * w1[(r, c)]).re
                });
                dn = dn.max(scaled_norm(dz.as_ref(), &scales0, n, tol));
                z[i] += &dz;
            }
            if !dn.is_finite() {
                break;
            }
            let theta = dn / previous;
            if it > 0 && theta >= 0.99 {
                break;
            }
            if dn <= 1e-2 || (it > 0 && theta / (1.0 - theta) * dn <= 1e-2) {
                converged = true;
                break;
            }
            previous = dn;
        }
        if !converged {
            stats.rejected += 1;
            rejected_last = true;
            *h = 0.5 * hh;
            continue;
        }
        // Error estimate.
        let mut dz = Mat::<f64>::zeros(2 * n, m);
        for i in 0..3 {
            dz += &z[i] * tab.d[i];
        }
        let mdz = s.apply_mass(dz.as_ref());
        let mut f0 = Mat::<f64>::zeros(2 * n, m);
        d.eval(t, y.as_ref(), f0.as_mut());
        stats.evaluations += 1;
        let mut e = &f0 * hh + &mdz;
        solver.solve_real(&mut e);
        let y1 = &*y + &z[2];
        let scales = block_scales(y.as_ref(), y1.as_ref(), n, rate);
        let mut err = scaled_norm(e.as_ref(), &scales, n, tol);
        if err >= 1.0 && (first || rejected_last) {
            let ye = &*y + &e;
            d.eval(t, ye.as_ref(), f0.as_mut());
            stats.evaluations += 1;
            let mut e2 = &f0 * hh + &mdz;
            solver.solve_real(&mut e2);
            err = scaled_norm(e2.as_ref(), &scales, n, tol);
        }
        if !err.is_finite() {
            return Err(RadauError::NonFinite { t });
        }
        let grow = if err == 0.0 {
            4.0
        } else {
            (0.9 * err.powf(-0.25)).clamp(0.2, 4.0)
        };
        if err <= 1.0 {
            *y = y1;
            t += hh;
            stats.steps += 1;
            stats.max_error = stats.max_error.max(err);
            stats.min_step = if stats.min_step == 0.0 {
                hh
            } else {
                stats.min_step.min(hh)
            };
            stats.max_step = stats.max_step.max(hh);
            let mut next = hh * if rejected_last { grow.min(1.0) } else { grow };
            // A small change is not worth a new factorisation.
            if (1.0..=1.2).contains(&(next / hh)) {
                next = hh;
            }
            // A step cut short to land on t1 keeps the proposal it was cut from.
            *h = if hh < proposed {
                next.max(proposed)
            } else {
                next
            };
            rejected_last = false;
            first = false;
        } else {
            stats.rejected += 1;
            rejected_last = true;
            *h = hh * grow.min(0.9);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The eigen-decomposition of A⁻¹ is right: T⁻¹ A⁻¹ T = diag(γ, λ, λ̄), with the
    /// published γ = 1/0.27488882959… (Hairer & Wanner, §IV.8: γ⁻¹ = (6 + 81^{1/3} − 9^{1/3})/30).
    #[test]
    fn tableau_diagonalises_a_inverse() {
        let tab = Tableau::new();
        let g = 30.0 / (6.0 + 81f64.cbrt() - 9f64.cbrt());
        assert!((tab.gamma - g).abs() < 1e-12 * g, "{} vs {g}", tab.gamma);
        let mu = [
            Complex64::new(tab.gamma, 0.0),
            tab.lambda,
            tab.lambda.conj(),
        ];
        for i in 0..3 {
            for j in 0..3 {
                let mut v = Complex64::new(0.0, 0.0);
                for k in 0..3 {
                    for l in 0..3 {
                        v += tab.t_inv[i][k] * tab.a_inv[k][l] * tab.t[l][j];
                    }
                }
                let want = if i == j {
                    mu[i]
                } else {
                    Complex64::new(0.0, 0.0)
                };
                assert!((v - want).norm() < 1e-12, "({i},{j}): {v} vs {want}");
            }
        }
        // d·c = −1, d·c² = d·c³ = 0: the estimate is O(h⁴).
        for p in 1..=3 {
            let s: f64 = (0..3).map(|i| tab.d[i] * tab.c[i].powi(p)).sum();
            let want = if p == 1 { -1.0 } else { 0.0 };
            assert!((s - want).abs() < 1e-13, "moment {p}: {s}");
        }
    }
}
