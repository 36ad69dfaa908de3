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

mod columns;

use super::{gemm, OrbitLaws};
use crate::linalg::LuError;
use faer::{Accum, Mat};
use num_complex::Complex64;

/// `φ_k(z)` for k = 0..=3 (`φ₀ = e^z`, `φ_k(z) = (φ_{k−1}(z) − 1/(k−1)!)/z`). Where the upward
/// recurrence would cancel (|z| < 1), `φ₃ = Σ_m z^m/(m + 3)!` is summed and the others follow
/// downwards, `φ_{k−1} = z φ_k + 1/(k−1)!`, which loses nothing for |z| < 1.
pub(super) fn phi(z: Complex64) -> [Complex64; 4] {
    if z.norm_sqr() < 1.0 {
        // Terms fall by at least 1/(m + 3) each; 24 of them reach 1e-30 of the sum.
        let mut term = Complex64::new(1.0 / 6.0, 0.0);
        let mut p3 = term;
        for m in 1..40 {
            term = term * z / (m + 3) as f64;
            p3 += term;
            if term.norm_sqr() < 1e-36 * p3.norm_sqr() {
                break;
            }
        }
        let p2 = z * p3 + 0.5;
        let p1 = z * p2 + 1.0;
        let p0 = z * p1 + 1.0;
        [p0, p1, p2, p3]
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

/// The operators of the rule that depend on the problem alone: the generators of the blocks of
/// `A` (row-major 2 × 2), the input `E` (2h × d) and the outputs `W_x`, `W_v` (d × 2h).
#[derive(Debug, Clone)]
pub(super) struct Form {
    pub generators: Vec<[f64; 4]>,
    pub input: Mat<f64>,
    pub wx: Mat<f64>,
    pub wv: Mat<f64>,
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
    /// `e^{ΔtA} w2 + w1` (2h × d): the input of `u_{n+1}` to the carried state `ŝ_{n+1}`
    /// ([`monodromy`]).
    pub carried: Mat<f64>,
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
        let mut prop = BlockPropagator {
            a: Vec::with_capacity(h),
            b: Vec::with_capacity(h),
            c: Vec::with_capacity(h),
            d: Vec::with_capacity(h),
        };
        let mut w1 = Mat::<f64>::zeros(2 * h, d);
        let mut w2 = Mat::<f64>::zeros(2 * h, d);
        let mut carried = Mat::<f64>::zeros(2 * h, d);
        for (j, g) in gen.iter().enumerate() {
            let [f0, f1, f2] = block_functions(*g, dt);
            prop.a.push(f0[0]);
            prop.b.push(f0[1]);
            prop.c.push(f0[2]);
            prop.d.push(f0[3]);
            for c in 0..d {
                let (x, v) = (e[(j, c)], e[(h + j, c)]);
                let a = [dt * (f1[0] - f2[0]), dt * (f1[1] - f2[1])];
                let b = [dt * (f1[2] - f2[2]), dt * (f1[3] - f2[3])];
                let (x1, v1) = (a[0] * x + a[1] * v, b[0] * x + b[1] * v);
                let (x2, v2) = (dt * (f2[0] * x + f2[1] * v), dt * (f2[2] * x + f2[3] * v));
                w1[(j, c)] = x1;
                w1[(h + j, c)] = v1;
                w2[(j, c)] = x2;
                w2[(h + j, c)] = v2;
                carried[(j, c)] = f0[0] * x2 + f0[1] * v2 + x1;
                carried[(h + j, c)] = f0[2] * x2 + f0[3] * v2 + v1;
            }
        }
        let mut px = Mat::<f64>::zeros(d, d);
        let mut pv = Mat::<f64>::zeros(d, d);
        gemm(px.as_mut(), Accum::Replace, wx.as_ref(), w2.as_ref(), 1.0);
        gemm(pv.as_mut(), Accum::Replace, wv.as_ref(), w2.as_ref(), 1.0);
        Self {
            prop,
            w1,
            w2,
            carried,
            px,
            pv,
        }
    }
}

/// The monodromy `Z(T)` over the `laws` at the step nodes `t_n = nΔt` (n = 0..N−1, the last
/// step ending at `t_N = T`, where the laws repeat those of `t_0`).
///
/// The rule is carried on the state before each step's last term, `ŝ_n = e^{ΔtA} s_n + w1 u_n`:
/// with `u_{n+1} = G_{n+1} ŝ_n` ([`node_map`]) and `s_{n+1} = ŝ_n + w2 u_{n+1}`,
///
/// `ŝ_{n+1} = e^{ΔtA} ŝ_n + w̃ u_{n+1}`, `w̃ = e^{ΔtA} w2 + w1`,
///
/// from `ŝ_0 = e^{ΔtA} + w1 G_0`, and `Z(T) = ŝ_{N−1} + w2 u_N`. A step is one product by
/// `G` (over the positions alone when the velocities do not enter the element forces) and one
/// by `w̃`, where the rule written on `s` takes three products of the same size.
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
    let gcols = force_columns(laws, wx, h);
    let mut scratch = NodeScratch::new(d, cols);
    let mut g = vec![0.0; d * gcols];
    // ŝ_0 = e^{ΔtA} + w1 G_0.
    node_map(laws, 0, wx, wv, None, &mut g, &mut scratch)?;
    let mut s = Mat::<f64>::identity(cols, cols);
    for col in 0..cols {
        step.prop.apply(s.col_as_slice_mut(col));
    }
    let mut u = Mat::<f64>::zeros(d, cols);
    for i in 0..d {
        for c in 0..gcols {
            u[(i, c)] = g[i * gcols + c];
        }
    }
    gemm(s.as_mut(), Accum::Add, step.w1.as_ref(), u.as_ref(), 1.0);
    for n in 0..n_steps {
        node_map(
            laws,
            (n + 1) % n_steps,
            wx,
            wv,
            Some(step),
            &mut g,
            &mut scratch,
        )?;
        let gn = faer::MatRef::from_row_major_slice(&g, d, gcols);
        gemm(u.as_mut(), Accum::Replace, gn, s.subrows(0, gcols), 1.0);
        if n + 1 < n_steps {
            for col in 0..cols {
                step.prop.apply(s.col_as_slice_mut(col));
            }
            gemm(
                s.as_mut(),
                Accum::Add,
                step.carried.as_ref(),
                u.as_ref(),
                1.0,
            );
        } else {
            gemm(s.as_mut(), Accum::Add, step.w2.as_ref(), u.as_ref(), 1.0);
        }
    }
    Ok(s)
}

/// Largest state (2h) whose monodromy [`monodromy`] integrates column by column.
const BY_COLUMNS: usize = 48;

/// [`monodromy`] for a small state: the element-force maps `G_n` are formed once per node, and
/// the columns of `Z` are carried through the whole period a few at a time (module
/// [`columns`]), so that no matrix product of the tiny sizes is dispatched per step. The same
/// recurrence as the general path.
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
    let gcols = force_columns(laws, wx, h);
    let size = d * gcols;
    // G_0 explicit, G_n for n = 1..=N implicit (node N carries the laws of node 0).
    let mut g = vec![0.0; (n_steps + 1) * size];
    let mut scratch = NodeScratch::new(d, 2 * h);
    for (node, out) in g.chunks_exact_mut(size).enumerate() {
        let implicit = (node > 0).then_some(step);
        node_map(laws, node % n_steps, wx, wv, implicit, out, &mut scratch)?;
    }
    Ok(columns::carry(step, &g, d, gcols))
}

/// How many leading state entries the element forces read: the positions alone (h) when no
/// element depends on a velocity and `W_x` reads positions only (the modal basis), else all 2h.
fn force_columns(laws: &OrbitLaws, wx: &Mat<f64>, h: usize) -> usize {
    let velocities_enter =
        laws.has_damper || (0..wx.nrows()).any(|l| (h..2 * h).any(|c| wx[(l, c)] != 0.0));
    if velocities_enter {
        2 * h
    } else {
        h
    }
}

/// Work space of [`node_map`].
struct NodeScratch {
    /// `−(k̃ W_x + c W_v)`, row-major d × 2h.
    b: Vec<f64>,
    m: Vec<f64>,
    inv: Vec<f64>,
}

impl NodeScratch {
    fn new(d: usize, cols: usize) -> Self {
        Self {
            b: vec![0.0; d * cols],
            m: vec![0.0; d * d],
            inv: vec![0.0; d * d],
        }
    }
}

/// The element-force map of node `n`, `u_n = G_n ŝ`: `G_n = −M_n⁻¹ (k̃_n W_x + c_n W_v)` with
/// `M_n = I + k̃_n P_x + c_n P_v` (the implicit end of a step), or without `step` the explicit
/// `G_0 = −(k̃_0 W_x + c_0 W_v)`. Written row-major into `out` (d × g, over the first g state
/// entries, `g = out.len() / d`: the others must not enter, see [`force_columns`]).
///
/// # Errors
/// [`LuError`] when `M_n` is singular.
fn node_map(
    laws: &OrbitLaws,
    n: usize,
    wx: &Mat<f64>,
    wv: &Mat<f64>,
    step: Option<&Step>,
    out: &mut [f64],
    scratch: &mut NodeScratch,
) -> Result<(), LuError> {
    let d = laws.dim;
    let gcols = out.len() / d;
    let k = laws.stiffness_at(n);
    let cc = laws.has_damper.then(|| &laws.damping[n * d..(n + 1) * d]);
    let NodeScratch { b, m, inv } = scratch;
    for i in 0..d {
        let row = &mut b[i * gcols..(i + 1) * gcols];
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
    let Some(step) = step else {
        out.copy_from_slice(&b[..d * gcols]);
        return Ok(());
    };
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
    for i in 0..d {
        let row = &mut out[i * gcols..(i + 1) * gcols];
        row.fill(0.0);
        for l in 0..d {
            let f = inv[l * d + i];
            for (r, &bv) in row.iter_mut().zip(&b[l * gcols..(l + 1) * gcols]) {
                *r += f * bv;
            }
        }
    }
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
            Complex64::new(-0.6, -0.7),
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
        // Near zero the recurrence cancels; against Taylor's coefficients, to z⁷.
        for x in [1e-3, -2e-3] {
            let s = phi(Complex64::new(x, 0.0));
            let taylor = |k: usize| {
                let f = |m: usize| (1..=m + k).map(|i| i as f64).product::<f64>();
                (0..8).map(|m| x.powi(m as i32) / f(m)).sum::<f64>()
            };
            for (k, v) in s.iter().enumerate() {
                assert!(
                    (v.re - taylor(k)).abs() < 2e-16 && v.im == 0.0,
                    "φ{k}({x}) = {v}"
                );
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
