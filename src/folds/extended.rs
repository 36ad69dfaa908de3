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
use crate::hb::{HbError, Resonance};
use faer::Mat;

/// The step of the directional differences, in scaled units.
const EPS: f64 = 1e-5;

/// The extended fold system over a two-parameter family.
pub struct FoldSystem<F> {
    pub family: F,
    n: usize,
    /// `s_x`, the scale of the unknowns.
    pub sx: f64,
    /// `s_Ω` (rad/s), the scale of Ω.
    pub sw: f64,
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
    /// The system over `family`, with the scales of the unknowns and of Ω.
    pub fn new(family: F, sx: f64, sw: f64) -> Self {
        let n = family.unknowns();
        Self {
            family,
            n,
            sx,
            sw,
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

    /// Unknowns `n` of the harmonic balance.
    pub fn n(&self) -> usize {
        self.n
    }

    /// `z` of a point `(x, Ω)` with the null vector `v` (scaled unknowns).
    pub fn pack(&self, x: &[f64], omega: f64, v: &[f64]) -> Vec<f64> {
        x.iter()
            .map(|xi| xi / self.sx)
            .chain(v.iter().copied())
            .chain([omega / self.sw])
            .collect()
    }

    /// `(x, Ω)` of `z`.
    pub fn unpack(&self, z: &[f64]) -> (Vec<f64>, f64) {
        let n = self.n;
        (
            z[..n].iter().map(|y| y * self.sx).collect(),
            z[2 * n] * self.sw,
        )
    }

    /// Writes `F(z; p)`; leaves `J = ∂R/∂x`, `∂R/∂Ω` (and `∂R/∂p` when asked) in the buffers.
    fn base(&mut self, z: &[f64], p: f64, f: &mut [f64], with_p: bool) -> Result<(), HbError> {
        let n = self.n;
        for i in 0..n {
            self.x[i] = z[i] * self.sx;
        }
        let omega = z[2 * n] * self.sw;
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
        let v = &z[n..2 * n];
        let mut vv = 0.0;
        for i in 0..n {
            f[i] = self.r[i] / self.sx;
            let mut acc = 0.0;
            for j in 0..n {
                acc += self.jx[(i, j)] * v[j];
            }
            f[n + i] = acc;
            vv += v[i] * v[i];
        }
        f[2 * n] = 0.5 * (vv - 1.0);
        Ok(())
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
        2 * self.n + 1
    }
    fn residual_scale(&self) -> f64 {
        1.0
    }
    fn residual(&mut self, z: &[f64], p: f64, f: &mut [f64]) -> Result<(), HbError> {
        self.base(z, p, f, false)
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
        let m = 2 * n + 1;
        self.base(z, p, f, true)?;
        let omega = z[2 * n] * self.sw;
        for j in 0..m {
            for i in 0..m {
                jz[(i, j)] = 0.0;
            }
        }
        let v: Vec<f64> = z[n..2 * n].to_vec();
        // Block 1: [J, 0, ∂R/∂Ω s_Ω/s_x], ∂R/∂p / s_x.
        for i in 0..n {
            for j in 0..n {
                jz[(i, j)] = self.jx[(i, j)];
                jz[(n + i, n + j)] = self.jx[(i, j)];
            }
            jz[(i, 2 * n)] = self.jw[i] * self.sw / self.sx;
            jpz[i] = self.jp[i] / self.sx;
            jz[(2 * n, n + i)] = v[i];
        }
        jpz[2 * n] = 0.0;
        // Block 2, ∂(Jv)/∂y: J differenced along v.
        for (sign, plus) in [(1.0, true), (-1.0, false)] {
            for i in 0..n {
                self.xs[i] = self.x[i] + sign * EPS * self.sx * v[i];
            }
            self.jacobian_into(omega, p, plus)?;
        }
        for j in 0..n {
            for i in 0..n {
                jz[(n + i, j)] = (self.jplus[(i, j)] - self.jminus[(i, j)]) / (2.0 * EPS);
            }
        }
        // ∂(Jv)/∂w: J differenced in Ω.
        self.xs.copy_from_slice(&self.x);
        let dw = EPS * self.sw;
        self.jacobian_into(omega + dw, p, true)?;
        self.jacobian_into(omega - dw, p, false)?;
        for i in 0..n {
            let mut acc = 0.0;
            for j in 0..n {
                acc += (self.jplus[(i, j)] - self.jminus[(i, j)]) * v[j];
            }
            jz[(n + i, 2 * n)] = acc / (2.0 * EPS);
        }
        // ∂(Jv)/∂p: exact from the family, or J differenced in p.
        let x = self.x.clone();
        let mut tmp = std::mem::take(&mut self.tmp);
        let exact = self.family.jacobian_p_times(&x, omega, p, &v, &mut tmp)?;
        if !exact {
            let h = self.family.p_step();
            self.jacobian_into(omega, p + h, true)?;
            let (lo, width) = match self.jacobian_into(omega, p - h, false) {
                Ok(()) => (false, 2.0 * h),
                Err(_) => (true, h),
            };
            for i in 0..n {
                let mut acc = 0.0;
                for j in 0..n {
                    let below = if lo {
                        self.jx[(i, j)]
                    } else {
                        self.jminus[(i, j)]
                    };
                    acc += (self.jplus[(i, j)] - below) * v[j];
                }
                tmp[i] = acc / width;
            }
        }
        jpz[n..2 * n].copy_from_slice(&tmp);
        self.tmp = tmp;
        Ok(())
    }
    fn linear_solution(&mut self, p: f64) -> Result<Vec<f64>, HbError> {
        // A fold has no linear guess: every fold curve starts from a located fold.
        Err(HbError::Rebuild {
            key: "fold system".into(),
            value: p,
            message: "a fold curve starts from a located fold, not from a linear response".into(),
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
