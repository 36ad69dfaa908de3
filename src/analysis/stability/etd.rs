//! The monodromy by the exponential trapezoidal rule: exact in the linear modal part, with
//! the element forces interpolated linearly over each step.
//!
//! The perturbation obeys `ṡ = A s + E u(t)` with `s` the modal state (block j of `A` on rows j
//! and h + j: `[[0, 1], [−ω_j², −c_j]]`, or a block of the real normal form of the coupled
//! modal state matrix, module [`super::state`]), `E` the input of the element forces and
//! `u = −k̃(t) q − c(t) q̇` the element force perturbation, `q = W_x s`, `q̇ = W_v s`. Over a
//! step of length `Δt` the variation of constants with `u` linear between its values at the
//! step's ends is exact for the linear part:
//!
//! `s_{n+1} = e^{ΔtA} s_n + Δt (φ₁ − φ₂)(ΔtA) E u_n + Δt φ₂(ΔtA) E u_{n+1}`,
//!
//! `φ₁(z) = (e^z − 1)/z`, `φ₂(z) = (e^z − 1 − z)/z²`. The end value `u_{n+1}` depends on
//! `s_{n+1}` through the element laws, so it solves the N_e × N_e system
//! `(I + k̃ P_x + c P_v) u_{n+1} = −(k̃ W_x + c W_v) ŝ` with `ŝ` the state before the last
//! term and `P_{x,v} = W_{x,v} Δt φ₂(ΔtA) E`.
//!
//! Unlike the kick of the Strang splitting, whose error grows with `ω_j Δt` for every mode the
//! elements touch, the error here is the interpolation error of the element forces, which are
//! smooth wherever the modes respond to the orbit's harmonics (a stiff mode follows its
//! forcing quasi-statically, and `Δt φ₁(ΔtA) → −A⁻¹` reproduces that response, damping
//! included). The rule is symmetric (the linear interpolant is), so on the resolved part its
//! error is a series in `Δt²` and the Richardson extrapolation of [`super::Floquet`] applies.

use super::{gemm, OrbitLaws};
use crate::linalg::LuError;
use faer::{Accum, Mat};
use num_complex::Complex64;

/// `φ_k(z)` for k = 0..=3 (`φ₀ = e^z`, `φ_k(z) = (φ_{k−1}(z) − 1/(k−1)!)/z`), by the Taylor
/// series where the recurrence would cancel (|z| < 1).
pub(super) fn phi(z: Complex64) -> [Complex64; 4] {
    if z.norm() < 1.0 {
        let mut out = [Complex64::new(0.0, 0.0); 4];
        for (k, o) in out.iter_mut().enumerate() {
            // Σ_m z^m / (m + k)!
            let mut fact = (1..=k).map(|i| i as f64).product::<f64>();
            let mut term = Complex64::new(1.0 / fact, 0.0);
            let mut sum = term;
            for m in 1..40 {
                fact = (m + k) as f64;
                term = term * z / fact;
                sum += term;
                if term.norm() < 1e-18 * sum.norm() {
                    break;
                }
            }
            *o = sum;
        }
        out
    } else {
        let p0 = z.exp();
        let p1 = (p0 - 1.0) / z;
        let p2 = (p1 - 1.0) / z;
        let p3 = (p2 - 0.5) / z;
        [p0, p1, p2, p3]
    }
}

/// `f(τA)` of a real 2 × 2 matrix `a = [a, b, c, d]` (row-major) for `f = φ_k`, k = 0..=2,
/// by `f(τA) = α I + β (A − sI)` with `s` the mean of the eigenvalues: for a complex pair
/// `s ± iw`, `α = Re f(τλ)`, `β = Im f(τλ)/w`; for real `s ± d`, the divided difference
/// `β = (f(τλ₁) − f(τλ₂))/(2d)` (its limit `τ f′(τs)`, `φ_k′ = φ_k − kφ_{k+1}`, for a nearly
/// critically damped block).
pub(super) fn block_functions(a: [f64; 4], tau: f64) -> [[f64; 4]; 3] {
    let s = 0.5 * (a[0] + a[3]);
    let half = 0.5 * (a[0] - a[3]);
    let disc = half * half + a[1] * a[2];
    let (alpha, beta): ([f64; 3], [f64; 3]) = if disc < 0.0 {
        let w = (-disc).sqrt();
        let f = phi(Complex64::new(s * tau, w * tau));
        (
            [f[0].re, f[1].re, f[2].re],
            [f[0].im / w, f[1].im / w, f[2].im / w],
        )
    } else {
        let d = disc.sqrt();
        let f1 = phi(Complex64::new((s + d) * tau, 0.0));
        let f2 = phi(Complex64::new((s - d) * tau, 0.0));
        let alpha = [
            0.5 * (f1[0].re + f2[0].re),
            0.5 * (f1[1].re + f2[1].re),
            0.5 * (f1[2].re + f2[2].re),
        ];
        let beta = if d * tau < 1e-6 {
            let f = phi(Complex64::new(s * tau, 0.0));
            [
                tau * f[0].re,
                tau * (f[1].re - f[2].re),
                tau * (f[2].re - 2.0 * f[3].re),
            ]
        } else {
            [
                (f1[0].re - f2[0].re) / (2.0 * d),
                (f1[1].re - f2[1].re) / (2.0 * d),
                (f1[2].re - f2[2].re) / (2.0 * d),
            ]
        };
        (alpha, beta)
    };
    std::array::from_fn(|k| {
        [
            alpha[k] + beta[k] * (a[0] - s),
            beta[k] * a[1],
            beta[k] * a[2],
            alpha[k] + beta[k] * (a[3] - s),
        ]
    })
}

/// `e^{ΔtA_j}` of the h blocks of the state, stored entry by entry (`a[j]`, `b[j]`; `c[j]`,
/// `d[j]` the rows of block j), so that a state's update runs over contiguous arrays.
pub(super) struct BlockPropagator {
    a: Vec<f64>,
    b: Vec<f64>,
    c: Vec<f64>,
    d: Vec<f64>,
}

impl BlockPropagator {
    fn new(blocks: &[[f64; 4]]) -> Self {
        Self {
            a: blocks.iter().map(|p| p[0]).collect(),
            b: blocks.iter().map(|p| p[1]).collect(),
            c: blocks.iter().map(|p| p[2]).collect(),
            d: blocks.iter().map(|p| p[3]).collect(),
        }
    }

    /// The number of blocks h.
    pub fn len(&self) -> usize {
        self.a.len()
    }

    /// `(x_j, v_j) ← e^{ΔtA_j} (x_j, v_j)` for every block j of a state `[x; v]` (2h entries).
    #[inline(always)]
    pub fn apply(&self, state: &mut [f64]) {
        let (x, v) = state.split_at_mut(self.a.len());
        for (((((x, v), a), b), c), d) in x
            .iter_mut()
            .zip(v.iter_mut())
            .zip(&self.a)
            .zip(&self.b)
            .zip(&self.c)
            .zip(&self.d)
        {
            let (xj, vj) = (*x, *v);
            *x = a * xj + b * vj;
            *v = c * xj + d * vj;
        }
    }
}

/// The operators of one step of the rule, for a state of h blocks and `d` element (or block)
/// coordinates.
pub(super) struct Step {
    /// `e^{ΔtA_j}` of each block.
    pub prop: BlockPropagator,
    /// `Δt (φ₁ − φ₂)(ΔtA) E` (2h × d).
    pub w1: Mat<f64>,
    /// `Δt φ₂(ΔtA) E` (2h × d).
    pub w2: Mat<f64>,
    /// `W_x w2` (d × d).
    pub px: Mat<f64>,
    /// `W_v w2` (d × d).
    pub pv: Mat<f64>,
}

impl Step {
    /// The operators for the blocks `gen` (generators, row-major), the input `e` (2h × d) and
    /// the outputs `wx`, `wv` (d × 2h), over a step `dt`.
    pub fn new(gen: &[[f64; 4]], e: &Mat<f64>, wx: &Mat<f64>, wv: &Mat<f64>, dt: f64) -> Self {
        let h = gen.len();
        let d = e.ncols();
        let mut prop = Vec::with_capacity(h);
        let mut w1 = Mat::<f64>::zeros(2 * h, d);
        let mut w2 = Mat::<f64>::zeros(2 * h, d);
        for (j, g) in gen.iter().enumerate() {
            let [f0, f1, f2] = block_functions(*g, dt);
            prop.push(f0);
            for c in 0..d {
                let (x, v) = (e[(j, c)], e[(h + j, c)]);
                let a = [dt * (f1[0] - f2[0]), dt * (f1[1] - f2[1])];
                let b = [dt * (f1[2] - f2[2]), dt * (f1[3] - f2[3])];
                w1[(j, c)] = a[0] * x + a[1] * v;
                w1[(h + j, c)] = b[0] * x + b[1] * v;
                w2[(j, c)] = dt * (f2[0] * x + f2[1] * v);
                w2[(h + j, c)] = dt * (f2[2] * x + f2[3] * v);
            }
        }
        let px = wx * &w2;
        let pv = wv * &w2;
        Self {
            prop: BlockPropagator::new(&prop),
            w1,
            w2,
            px,
            pv,
        }
    }
}

/// The monodromy `Z(T)` over the `laws` at the step nodes `t_n = nΔt` (n = 0..N−1, the last
/// step ending at `t_N = T`, where the laws repeat those of `t_0`).
///
/// # Errors
/// [`LuError`] when the implicit step's `I + k̃ P_x + c P_v` is singular at a node.
pub(super) fn monodromy(
    step: &Step,
    wx: &Mat<f64>,
    wv: &Mat<f64>,
    laws: &OrbitLaws,
) -> Result<Mat<f64>, LuError> {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        #[target_feature(enable = "avx2")]
        unsafe fn avx2(
            step: &Step,
            wx: &Mat<f64>,
            wv: &Mat<f64>,
            laws: &OrbitLaws,
        ) -> Result<Mat<f64>, LuError> {
            monodromy_kernel(step, wx, wv, laws)
        }
        // SAFETY: the CPU supports AVX2, checked just above.
        return unsafe { avx2(step, wx, wv, laws) };
    }
    monodromy_kernel(step, wx, wv, laws)
}

/// [`monodromy`], compiled into both variants.
#[inline(always)]
fn monodromy_kernel(
    step: &Step,
    wx: &Mat<f64>,
    wv: &Mat<f64>,
    laws: &OrbitLaws,
) -> Result<Mat<f64>, LuError> {
    let h = step.prop.len();
    if 2 * h <= BY_COLUMNS {
        return monodromy_by_columns(step, wx, wv, laws);
    }
    let d = laws.dim;
    let n_steps = laws.steps();
    let cols = 2 * h;
    let mut z = Mat::<f64>::identity(2 * h, cols);
    let mut ax = Mat::<f64>::zeros(d, cols);
    let mut av = Mat::<f64>::zeros(d, cols);
    let mut u = Mat::<f64>::zeros(d, cols);
    let mut rhs = Mat::<f64>::zeros(d, cols);
    let mut m = vec![0.0; d * d];
    let mut inv = vec![0.0; d * d];
    // u_0 = −(k̃ W_x + c W_v) s_0.
    element_force(
        laws, 0, wx, wv, &z, &mut ax, &mut av, &mut rhs, None, &mut m, &mut inv, &mut u,
    )?;
    for n in 0..n_steps {
        // ŝ = e^{ΔtA} s_n + w1 u_n.
        for col in 0..cols {
            step.prop.apply(z.col_as_slice_mut(col));
        }
        gemm(z.as_mut(), Accum::Add, step.w1.as_ref(), u.as_ref(), 1.0);
        let next = (n + 1) % n_steps;
        element_force(
            laws,
            next,
            wx,
            wv,
            &z,
            &mut ax,
            &mut av,
            &mut rhs,
            Some(step),
            &mut m,
            &mut inv,
            &mut u,
        )?;
        gemm(z.as_mut(), Accum::Add, step.w2.as_ref(), u.as_ref(), 1.0);
    }
    Ok(z)
}

/// Largest state (2h) whose monodromy [`monodromy`] integrates column by column.
const BY_COLUMNS: usize = 48;

/// [`monodromy`] for a small state: the element-force maps `G_n` (d × 2h,
/// `u_n = G_n ŝ`) are formed once per node, and each column of `Z` is carried through the
/// whole period on its own, so the operators and the column stay in cache and no matrix
/// product of the tiny sizes is dispatched per step. The same arithmetic as the general path.
///
/// # Errors
/// As [`monodromy`].
#[inline(always)]
fn monodromy_by_columns(
    step: &Step,
    wx: &Mat<f64>,
    wv: &Mat<f64>,
    laws: &OrbitLaws,
) -> Result<Mat<f64>, LuError> {
    let h = step.prop.len();
    let d = laws.dim;
    let n_steps = laws.steps();
    let cols = 2 * h;
    // G_0 = −(k̃_0 W_x + c_0 W_v) (explicit), G_n = −M_n⁻¹ (k̃_n W_x + c_n W_v) for n = 1..=N
    // (node N carries the laws of node 0), row-major d × 2h each.
    let mut g = vec![0.0; (n_steps + 1) * d * cols];
    let mut b = vec![0.0; d * cols];
    let mut m = vec![0.0; d * d];
    let mut inv = vec![0.0; d * d];
    for node in 0..=n_steps {
        let n = node % n_steps;
        let k = laws.stiffness_at(n);
        let cc = laws.has_damper.then(|| &laws.damping[n * d..(n + 1) * d]);
        for i in 0..d {
            let row = &mut b[i * cols..(i + 1) * cols];
            for (c, v) in row.iter_mut().enumerate() {
                let mut acc = 0.0;
                for l in 0..d {
                    acc += k[(i, l)] * wx[(l, c)];
                }
                if let Some(cc) = cc {
                    acc += cc[i] * wv[(i, c)];
                }
                *v = -acc;
            }
        }
        let out = &mut g[node * d * cols..(node + 1) * d * cols];
        if node == 0 {
            out.copy_from_slice(&b);
            continue;
        }
        for j in 0..d {
            for i in 0..d {
                let mut v = f64::from(i == j);
                for l in 0..d {
                    v += k[(i, l)] * step.px[(l, j)];
                }
                if let Some(cc) = cc {
                    v += cc[i] * step.pv[(i, j)];
                }
                m[j * d + i] = v;
            }
        }
        crate::linalg::invert_in_place(&mut m, d, &mut inv)?;
        for i in 0..d {
            let row = &mut out[i * cols..(i + 1) * cols];
            row.fill(0.0);
            for l in 0..d {
                let f = inv[l * d + i];
                for (r, &bv) in row.iter_mut().zip(&b[l * cols..(l + 1) * cols]) {
                    *r += f * bv;
                }
            }
        }
    }
    let w1: Vec<&[f64]> = (0..d).map(|l| step.w1.col_as_slice(l)).collect();
    let w2: Vec<&[f64]> = (0..d).map(|l| step.w2.col_as_slice(l)).collect();
    let apply = |gn: &[f64], s: &[f64], u: &mut [f64]| {
        for (i, ui) in u.iter_mut().enumerate() {
            *ui = dot(&gn[i * cols..(i + 1) * cols], s);
        }
    };
    let mut z = Mat::<f64>::zeros(cols, cols);
    let mut u = vec![0.0; d];
    for col in 0..cols {
        let s = z.col_as_slice_mut(col);
        s[col] = 1.0;
        apply(&g[..d * cols], s, &mut u);
        for n in 0..n_steps {
            step.prop.apply(s);
            for (l, &ul) in u.iter().enumerate() {
                for (si, &w) in s.iter_mut().zip(w1[l]) {
                    *si += w * ul;
                }
            }
            let node = n + 1;
            apply(&g[node * d * cols..(node + 1) * d * cols], s, &mut u);
            for (l, &ul) in u.iter().enumerate() {
                for (si, &w) in s.iter_mut().zip(w2[l]) {
                    *si += w * ul;
                }
            }
        }
    }
    Ok(z)
}

/// `Σ a_i b_i` with four partial sums (a single running sum does not vectorise).
#[inline(always)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        for k in 0..4 {
            acc[k] += x[k] * y[k];
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// `u = −(I + k̃ P_x + c P_v)⁻¹ (k̃ W_x + c W_v) s` at node `n` (without `step`, the explicit
/// `u = −(k̃ W_x + c W_v) s`).
///
/// # Errors
/// [`LuError`] when `I + k̃ P_x + c P_v` is singular.
#[allow(clippy::too_many_arguments)]
fn element_force(
    laws: &OrbitLaws,
    n: usize,
    wx: &Mat<f64>,
    wv: &Mat<f64>,
    s: &Mat<f64>,
    ax: &mut Mat<f64>,
    av: &mut Mat<f64>,
    rhs: &mut Mat<f64>,
    step: Option<&Step>,
    m: &mut [f64],
    inv: &mut [f64],
    u: &mut Mat<f64>,
) -> Result<(), LuError> {
    let d = laws.dim;
    let k = laws.stiffness_at(n);
    gemm(ax.as_mut(), Accum::Replace, wx.as_ref(), s.as_ref(), 1.0);
    gemm(rhs.as_mut(), Accum::Replace, k, ax.as_ref(), -1.0);
    let cc = laws.has_damper.then(|| &laws.damping[n * d..(n + 1) * d]);
    if let Some(cc) = cc {
        gemm(av.as_mut(), Accum::Replace, wv.as_ref(), s.as_ref(), 1.0);
        for col in 0..rhs.ncols() {
            for l in 0..d {
                rhs[(l, col)] -= cc[l] * av[(l, col)];
            }
        }
    }
    let Some(step) = step else {
        u.copy_from(&*rhs);
        return Ok(());
    };
    // M = I + k̃ P_x + c P_v (column-major).
    for j in 0..d {
        for i in 0..d {
            let mut v = f64::from(i == j);
            for l in 0..d {
                v += k[(i, l)] * step.px[(l, j)];
            }
            if let Some(cc) = cc {
                v += cc[i] * step.pv[(i, j)];
            }
            m[j * d + i] = v;
        }
    }
    crate::linalg::invert_in_place(m, d, inv)?;
    let minv = faer::MatRef::from_column_major_slice(inv, d, d);
    gemm(u.as_mut(), Accum::Replace, minv, rhs.as_ref(), 1.0);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `φ_k` by the recurrence and by the series agree where both are accurate, and the
    /// 2 × 2 functions reproduce the closed-form propagator.
    #[test]
    fn phi_functions_are_consistent() {
        for &z in &[
            Complex64::new(0.9, 0.3),
            Complex64::new(-0.99, 0.0),
            Complex64::new(0.0, 0.999),
        ] {
            let s = phi(z);
            let p0 = z.exp();
            let p1 = (p0 - 1.0) / z;
            let p2 = (p1 - 1.0) / z;
            let p3 = (p2 - 0.5) / z;
            for (a, b) in s.iter().zip([p0, p1, p2, p3]) {
                assert!((a - b).norm() < 1e-13, "{z}: {a} vs {b}");
            }
        }
        for &(w, c, t) in &[(3.0, 0.2, 0.7), (1.0, 3.0, 0.4), (2.0, 4.0, 0.3)] {
            let a = [0.0, 1.0, -w * w, -c];
            let [e, f1, f2] = block_functions(a, t);
            let p = super::super::problem::oscillator_propagator(w, c, t);
            for k in 0..4 {
                assert!((e[k] - p[k]).abs() < 1e-12, "{e:?} vs {p:?}");
            }
            // φ₁(τA) τA = e^{τA} − I and φ₂(τA) τA = φ₁(τA) − I.
            let mul = |x: [f64; 4], y: [f64; 4]| {
                [
                    x[0] * y[0] + x[1] * y[2],
                    x[0] * y[1] + x[1] * y[3],
                    x[2] * y[0] + x[3] * y[2],
                    x[2] * y[1] + x[3] * y[3],
                ]
            };
            let ta = a.map(|v| v * t);
            let (l1, l2) = (mul(f1, ta), mul(f2, ta));
            let id = [1.0, 0.0, 0.0, 1.0];
            for k in 0..4 {
                assert!((l1[k] - (e[k] - id[k])).abs() < 1e-12);
                assert!((l2[k] - (f1[k] - id[k])).abs() < 1e-12);
            }
        }
    }
}
