//! The standard extended system of a fold of the frequency response, continued in the second
//! parameter `p`:
//!
//! ```text
//!   R(x; Ω, p) / s_x        = 0     (n)   the harmonic-balance residual
//!   ∂R/∂x (x; Ω, p) · v     = 0     (n)   v spans the null space of the Jacobian
//!   (vᵀv − 1) / 2           = 0     (1)   its normalisation
//! ```
//!
//! in the `2n + 1` unknowns `z = (y, v, w)`, `y = x/s_x`, `w = Ω/s_Ω`, with `p` the
//! continuation parameter. A regular point of this system is a quadratic fold of `R(·; ·, p)`
//! in Ω; the curve of its solutions over `p` is the fold curve in the (p, Ω) plane, and a
//! turning point of that curve in `p` where `dΩ/ds` vanishes too is a cusp, where a pair of
//! folds is born.
//!
//! The Jacobian of the first and last blocks is analytic. The second block's derivatives are
//! directional differences of the analytic `∂R/∂x` (central, step `ε = 1e-5` in the scaled
//! unknowns):
//! `∂(J v)/∂y = s_x ∂_x(J v) = [J(x + ε s_x v) − J(x − ε s_x v)] / 2ε` (the Hessian is
//! symmetric, so the derivative of `J v` along `e_k` is column `k` of the derivative of `J`
//! along `v`), `∂(J v)/∂w = [J(Ω + ε s_Ω) − J(Ω − ε s_Ω)] v / 2ε`, and `∂(J v)/∂p` from the
//! family when it is exact ([`Family::jacobian_p_times`]), by differences in `p` otherwise.
//! For polynomial element laws of degree ≤ 3 `J` is at most quadratic in `x`, and the central
//! difference in `y` is exact to round-off (`≈ ε_mach/ε = 2e-11`).

use super::family::Family;
use crate::continuation::ContinuationProblem;
use crate::harmonic::hb::{HbError, Resonance};
use faer::Mat;

/// The step of the directional differences, in scaled units.
const EPS: f64 = 1e-5;

/// `Pᵀ M Q` for dense `P` (n × a), `M` (n × n), `Q` (n × b).
fn project(p: &Mat<f64>, m: &Mat<f64>, q: &Mat<f64>) -> Mat<f64> {
    p.transpose() * (m * q)
}

/// `Pᵀ u`.
fn project_vec(p: &Mat<f64>, u: &[f64]) -> Vec<f64> {
    (0..p.ncols())
        .map(|k| (0..p.nrows()).map(|i| p[(i, k)] * u[i]).sum())
        .collect()
}

/// `P a`.
fn expand_vec(p: &Mat<f64>, a: &[f64]) -> Vec<f64> {
    (0..p.nrows())
        .map(|i| (0..p.ncols()).map(|k| p[(i, k)] * a[k]).sum())
        .collect()
}

/// `M u`.
fn times(m: &Mat<f64>, u: &[f64]) -> Vec<f64> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)] * u[j]).sum())
        .collect()
}

/// The extended fold system over a two-parameter family, optionally restricted to invariant
/// subspaces: `x = s_x P_x a` (the solution in the span of `P_x`, orthonormal columns) and
/// `v = P_v b` (the null vector in the span of `P_v`), with the residual projected,
/// `P_xᵀ R = 0`, `P_vᵀ J P_v b = 0`, `|b| = 1`. On the symmetric solutions of a symmetric
/// structure `R` lies in the symmetric subspace and `J` maps each symmetry block to itself, so
/// the projected equations are the full ones; with `P_v` the symmetric block the solutions
/// are the folds of the symmetric branch, with an antisymmetric block its branch points.
/// Without restriction both are the identity.
pub struct FoldSystem<F> {
    /// The family `R(x; Ω, p)` whose folds are sought.
    pub family: F,
    n: usize,
    /// `s_x`, the scale of the unknowns.
    pub sx: f64,
    /// `s_Ω` (rad/s), the scale of Ω.
    pub sw: f64,
    px: Mat<f64>,
    pv: Mat<f64>,
    x: Vec<f64>,
    xs: Vec<f64>,
    r: Vec<f64>,
    rs: Vec<f64>,
    jx: Mat<f64>,
    jplus: Mat<f64>,
    jminus: Mat<f64>,
    jw: Vec<f64>,
    jws: Vec<f64>,
    jp: Vec<f64>,
    tmp: Vec<f64>,
}

impl<F: Family> FoldSystem<F> {
    /// The unrestricted system over `family`, with the scales of the unknowns and of Ω.
    pub fn new(family: F, sx: f64, sw: f64) -> Self {
        let n = family.unknowns();
        Self {
            family,
            n,
            sx,
            sw,
            px: Mat::identity(n, n),
            pv: Mat::identity(n, n),
            x: vec![0.0; n],
            xs: vec![0.0; n],
            r: vec![0.0; n],
            rs: vec![0.0; n],
            jx: Mat::zeros(n, n),
            jplus: Mat::zeros(n, n),
            jminus: Mat::zeros(n, n),
            jw: vec![0.0; n],
            jws: vec![0.0; n],
            jp: vec![0.0; n],
            tmp: vec![0.0; n],
        }
    }

    /// Restricts the solution to the span of `px` and the null vector to the span of `pv`
    /// (both `n × d`, orthonormal columns); `None` lifts the restriction.
    pub fn restrict(&mut self, subspaces: Option<(Mat<f64>, Mat<f64>)>) {
        let n = self.n;
        let (px, pv) = subspaces.unwrap_or_else(|| (Mat::identity(n, n), Mat::identity(n, n)));
        self.px = px;
        self.pv = pv;
    }

    /// `P_v`, the subspace the null vector is restricted to (`n × d_v`).
    pub fn null_space(&self) -> &Mat<f64> {
        &self.pv
    }

    /// Unknowns `n` of the harmonic balance.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Sizes `(d_x, d_v)` of the solution's and the null vector's coordinates: the state is
    /// `(a, b, w)` of length `d_x + d_v + 1`.
    pub fn dims(&self) -> (usize, usize) {
        (self.px.ncols(), self.pv.ncols())
    }

    /// The state of a point `(x, Ω)` with the null vector `v` (both projected, `b`
    /// normalised).
    pub fn pack(&self, x: &[f64], omega: f64, v: &[f64]) -> Vec<f64> {
        let a: Vec<f64> = project_vec(&self.px, x)
            .iter()
            .map(|v| v / self.sx)
            .collect();
        let mut b = project_vec(&self.pv, v);
        let nb = b.iter().map(|t| t * t).sum::<f64>().sqrt();
        if nb > 0.0 {
            b.iter_mut().for_each(|t| *t /= nb);
        }
        a.into_iter().chain(b).chain([omega / self.sw]).collect()
    }

    /// `(x, Ω)` of a state.
    pub fn unpack(&self, z: &[f64]) -> (Vec<f64>, f64) {
        let (da, db) = self.dims();
        let x = expand_vec(&self.px, &z[..da]);
        (
            x.into_iter().map(|v| v * self.sx).collect(),
            z[da + db] * self.sw,
        )
    }

    /// The distance of `x` from the span of `px`, relative to `|x|`.
    pub fn off_subspace(px: &Mat<f64>, x: &[f64]) -> f64 {
        let back = expand_vec(px, &project_vec(px, x));
        let d: f64 = back
            .iter()
            .zip(x)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        let nx: f64 = x.iter().map(|v| v * v).sum::<f64>().sqrt();
        d / nx.max(f64::MIN_POSITIVE)
    }

    /// Writes `F(z; p)`; leaves `x`, `J = ∂R/∂x`, `∂R/∂Ω` (and `∂R/∂p` when asked) in the
    /// buffers and returns `u = P_v b`.
    fn base(
        &mut self,
        z: &[f64],
        p: f64,
        f: &mut [f64],
        with_p: bool,
    ) -> Result<Vec<f64>, HbError> {
        let (da, db) = self.dims();
        let x = expand_vec(&self.px, &z[..da]);
        for (xi, v) in self.x.iter_mut().zip(x) {
            *xi = v * self.sx;
        }
        let omega = z[da + db] * self.sw;
        let jp = if with_p { Some(&mut self.jp[..]) } else { None };
        self.family.evaluate(
            &self.x,
            omega,
            p,
            &mut self.r,
            &mut self.jx,
            &mut self.jw,
            jp,
        )?;
        let b = &z[da..da + db];
        let u = expand_vec(&self.pv, b);
        let pr = project_vec(&self.px, &self.r);
        let pju = project_vec(&self.pv, &times(&self.jx, &u));
        for k in 0..da {
            f[k] = pr[k] / self.sx;
        }
        f[da..da + db].copy_from_slice(&pju);
        f[da + db] = 0.5 * (b.iter().map(|t| t * t).sum::<f64>() - 1.0);
        Ok(u)
    }

    /// `J` at `(x_s, Ω_s, p)` into `jplus` or `jminus`.
    fn jacobian_into(&mut self, omega: f64, p: f64, plus: bool) -> Result<(), HbError> {
        let target = if plus {
            &mut self.jplus
        } else {
            &mut self.jminus
        };
        self.family.evaluate(
            &self.xs,
            omega,
            p,
            &mut self.rs,
            target,
            &mut self.jws,
            None,
        )
    }
}

impl<F: Family> ContinuationProblem for &mut FoldSystem<F> {
    fn unknowns(&self) -> usize {
        let (da, db) = self.dims();
        da + db + 1
    }
    fn residual_scale(&self) -> f64 {
        1.0
    }
    fn residual(&mut self, z: &[f64], p: f64, f: &mut [f64]) -> Result<(), HbError> {
        self.base(z, p, f, false).map(|_| ())
    }
    fn residual_and_jacobian(
        &mut self,
        z: &[f64],
        p: f64,
        f: &mut [f64],
        jz: &mut Mat<f64>,
        jpz: &mut [f64],
    ) -> Result<(), HbError> {
        let n = self.n;
        let (da, db) = self.dims();
        let m = da + db + 1;
        let u = self.base(z, p, f, true)?;
        let omega = z[da + db] * self.sw;
        for j in 0..m {
            for i in 0..m {
                jz[(i, j)] = 0.0;
            }
        }
        // Block 1: [P_xᵀ J P_x, 0, P_xᵀ ∂R/∂Ω s_Ω/s_x], P_xᵀ ∂R/∂p / s_x.
        let a11 = project(&self.px, &self.jx, &self.px);
        let a22 = project(&self.pv, &self.jx, &self.pv);
        let rw = project_vec(&self.px, &self.jw);
        let rp = project_vec(&self.px, &self.jp);
        for i in 0..da {
            for j in 0..da {
                jz[(i, j)] = a11[(i, j)];
            }
            jz[(i, da + db)] = rw[i] * self.sw / self.sx;
            jpz[i] = rp[i] / self.sx;
        }
        for i in 0..db {
            for j in 0..db {
                jz[(da + i, da + j)] = a22[(i, j)];
            }
            jz[(da + db, da + i)] = z[da + i];
        }
        jpz[da + db] = 0.0;
        // Block 2, ∂(P_vᵀ J u)/∂a = P_vᵀ (D_u J) P_x s_x: J differenced along u.
        for (sign, plus) in [(1.0, true), (-1.0, false)] {
            for i in 0..n {
                self.xs[i] = self.x[i] + sign * EPS * self.sx * u[i];
            }
            self.jacobian_into(omega, p, plus)?;
        }
        let mut dj = Mat::<f64>::zeros(n, n);
        for j in 0..n {
            for i in 0..n {
                dj[(i, j)] = (self.jplus[(i, j)] - self.jminus[(i, j)]) / (2.0 * EPS);
            }
        }
        let a21 = project(&self.pv, &dj, &self.px);
        for i in 0..db {
            for j in 0..da {
                jz[(da + i, j)] = a21[(i, j)];
            }
        }
        // ∂/∂w: J differenced in Ω.
        self.xs.copy_from_slice(&self.x);
        let dw = EPS * self.sw;
        self.jacobian_into(omega + dw, p, true)?;
        self.jacobian_into(omega - dw, p, false)?;
        let mut djw = vec![0.0; n];
        for (i, d) in djw.iter_mut().enumerate() {
            let mut acc = 0.0;
            for j in 0..n {
                acc += (self.jplus[(i, j)] - self.jminus[(i, j)]) * u[j];
            }
            *d = acc / (2.0 * EPS);
        }
        let a23 = project_vec(&self.pv, &djw);
        for i in 0..db {
            jz[(da + i, da + db)] = a23[i];
        }
        // ∂/∂p: exact from the family, or J differenced in p.
        let x = self.x.clone();
        let mut tmp = std::mem::take(&mut self.tmp);
        let exact = self.family.jacobian_p_times(&x, omega, p, &u, &mut tmp);
        let exact = match exact {
            Ok(e) => e,
            Err(e) => {
                self.tmp = tmp;
                return Err(e);
            }
        };
        if !exact {
            let h = self.family.p_step();
            let plus = self.jacobian_into(omega, p + h, true);
            if let Err(e) = plus {
                self.tmp = tmp;
                return Err(e);
            }
            let (lo, width) = match self.jacobian_into(omega, p - h, false) {
                Ok(()) => (false, 2.0 * h),
                Err(_) => (true, h),
            };
            for (i, t) in tmp.iter_mut().enumerate() {
                let mut acc = 0.0;
                for j in 0..n {
                    let below = if lo {
                        self.jx[(i, j)]
                    } else {
                        self.jminus[(i, j)]
                    };
                    acc += (self.jplus[(i, j)] - below) * u[j];
                }
                *t = acc / width;
            }
        }
        let a2p = project_vec(&self.pv, &tmp);
        self.tmp = tmp;
        jpz[da..da + db].copy_from_slice(&a2p);
        Ok(())
    }
    fn linear_solution(&mut self, p: f64) -> Result<Vec<f64>, HbError> {
        // A fold has no linear guess: every fold curve starts from a located fold.
        Err(HbError::NoLinearResponse {
            problem: "fold system",
            value: p,
        })
    }
    fn resonances(&self) -> Vec<Resonance> {
        Vec::new()
    }
}

/// The unit null vector of `J` (nearly singular at a located fold): three steps of inverse
/// iteration from the all-ones vector. `None` when `J` is exactly singular in LU (then any
/// pivot-free direction is unknown) or the iterate is not finite.
pub fn null_vector(jx: &Mat<f64>) -> Option<Vec<f64>> {
    use faer::linalg::solvers::Solve;
    let n = jx.nrows();
    let lu = jx.partial_piv_lu();
    let mut u = Mat::<f64>::from_fn(n, 1, |i, _| 1.0 + 0.1 * i as f64 / n as f64);
    for _ in 0..3 {
        lu.solve_in_place(u.as_mut());
        let norm = (0..n).map(|i| u[(i, 0)].powi(2)).sum::<f64>().sqrt();
        if !(norm.is_finite() && norm > 0.0) {
            return None;
        }
        for i in 0..n {
            u[(i, 0)] /= norm;
        }
    }
    Some((0..n).map(|i| u[(i, 0)]).collect())
}
