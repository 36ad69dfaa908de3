//! The column-carrying kernel of the exponential rule for a small state: the columns of `Z`
//! go through the whole period a few at a time, each state entry holding one value per
//! column, so that the operators and the columns stay in cache and every operation runs across
//! the columns in vector registers.
//!
//! One step of the rule on the carried state `ŝ` (module [`super`]) is
//!
//! `u_{n+1} = G_{n+1} ŝ_n` (the element-force map of node n + 1), then
//! `ŝ_{n+1} = e^{ΔtA} ŝ_n + w̃ u_{n+1}`,
//!
//! block by block of `e^{ΔtA}` (2 × 2 on `(x_j, v_j)`). Each product is written as a pass over
//! the state with the columns in the innermost place, so that its multiply-adds are
//! independent across columns; the map's sums run over two accumulators, so that more
//! independent chains are in flight than one sum of `h` terms would allow.
//!
//! The arithmetic is written once, over [`Quad`] (four doubles); on x86-64 with AVX2 and FMA
//! it runs on 256-bit registers with fused multiply-adds, elsewhere on plain arrays.

use super::Step;
use faer::Mat;

/// Four doubles and the operations of the kernel on them.
trait Quad: Copy {
    fn zero() -> Self;
    /// The quad `[1 if k == lane, else 0]`.
    fn unit(lane: usize) -> Self;
    fn to_array(self) -> [f64; 4];
    /// `self · s`.
    fn scale(self, s: f64) -> Self;
    /// `self · s + acc`.
    fn mul_add(self, s: f64, acc: Self) -> Self;
    fn add(self, other: Self) -> Self;
}

impl Quad for [f64; 4] {
    #[inline(always)]
    fn zero() -> Self {
        [0.0; 4]
    }
    #[inline(always)]
    fn unit(lane: usize) -> Self {
        std::array::from_fn(|k| f64::from(u8::from(k == lane)))
    }
    #[inline(always)]
    fn to_array(self) -> [f64; 4] {
        self
    }
    #[inline(always)]
    fn scale(self, s: f64) -> Self {
        self.map(|x| x * s)
    }
    #[inline(always)]
    fn mul_add(self, s: f64, acc: Self) -> Self {
        std::array::from_fn(|k| self[k] * s + acc[k])
    }
    #[inline(always)]
    fn add(self, other: Self) -> Self {
        std::array::from_fn(|k| self[k] + other[k])
    }
}

/// The columns of the monodromy `Z` (2h × 2h) along the element-force maps `g` of the nodes
/// 0..=N (one after the other, row-major d × `gcols` each: node 0 explicit, the others
/// implicit), with the step operators of `step`.
pub(super) fn carry(step: &Step, g: &[f64], d: usize, gcols: usize) -> Mat<f64> {
    let cols = 2 * step.prop.len();
    let mut z = Mat::<f64>::zeros(cols, cols);
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        // SAFETY: the CPU supports AVX2 and FMA, checked just above.
        unsafe { avx::carry(step, g, d, gcols, &mut z) };
        return z;
    }
    if cols <= 4 {
        carry_lanes::<[f64; 4], 1>(step, g, d, gcols, &mut z);
    } else {
        carry_lanes::<[f64; 4], 2>(step, g, d, gcols, &mut z);
    }
    z
}

/// [`carry`] with `R` quads of columns at a time.
#[inline(always)]
fn carry_lanes<Q: Quad, const R: usize>(
    step: &Step,
    g: &[f64],
    d: usize,
    gcols: usize,
    z: &mut Mat<f64>,
) {
    let h = step.prop.len();
    let cols = 2 * h;
    let size = d * gcols;
    let n_steps = g.len() / size.max(1) - 1;
    let node = |n: usize| &g[n * size..(n + 1) * size];
    let mut s = vec![[Q::zero(); R]; cols];
    let mut u = vec![[Q::zero(); R]; d];
    let lanes = 4 * R;
    for first in (0..cols).step_by(lanes) {
        let width = lanes.min(cols - first);
        s.fill([Q::zero(); R]);
        for k in 0..width {
            s[first + k][k / 4] = Q::unit(k % 4);
        }
        // u_0 = G_0 s, ŝ_0 = e^{ΔtA} s + w1 u_0.
        map(node(0), gcols, &s, &mut u);
        propagate_with_input(step, &step.w1, &u, &mut s);
        for n in 0..n_steps {
            map(node(n + 1), gcols, &s, &mut u);
            if n + 1 < n_steps {
                propagate_with_input(step, &step.carried, &u, &mut s);
            } else {
                add_input(&step.w2, &u, &mut s);
            }
        }
        for k in 0..width {
            for (i, v) in s.iter().enumerate() {
                z[(i, first + k)] = v[k / 4].to_array()[k % 4];
            }
        }
    }
}

/// `u_l = Σ_i G_{l,i} s_i` over the first `gcols` entries (`g` row-major d × `gcols`), the
/// even and odd terms in two accumulators.
#[inline(always)]
fn map<Q: Quad, const R: usize>(g: &[f64], gcols: usize, s: &[[Q; R]], u: &mut [[Q; R]]) {
    for (ul, gl) in u.iter_mut().zip(g.chunks_exact(gcols)) {
        let mut even = [Q::zero(); R];
        let mut odd = [Q::zero(); R];
        let mut pairs = gl.chunks_exact(2).zip(s.chunks_exact(2));
        for (gi, si) in &mut pairs {
            for r in 0..R {
                even[r] = si[0][r].mul_add(gi[0], even[r]);
                odd[r] = si[1][r].mul_add(gi[1], odd[r]);
            }
        }
        if gcols % 2 == 1 {
            let (gi, si) = (gl[gcols - 1], &s[gcols - 1]);
            for r in 0..R {
                even[r] = si[r].mul_add(gi, even[r]);
            }
        }
        for r in 0..R {
            ul[r] = even[r].add(odd[r]);
        }
    }
}

/// `s ← e^{ΔtA} s + w u` (w: 2h × d) in one pass over the blocks `(x_j, v_j)`.
#[inline(always)]
fn propagate_with_input<Q: Quad, const R: usize>(
    step: &Step,
    w: &Mat<f64>,
    u: &[[Q; R]],
    s: &mut [[Q; R]],
) {
    let p = &step.prop;
    let h = p.len();
    let (x, v) = s.split_at_mut(h);
    let coefficients = p.a.iter().zip(&p.b).zip(&p.c).zip(&p.d);
    for (j, ((((a, b), c), dd), (xj, vj))) in
        coefficients.zip(x.iter_mut().zip(v.iter_mut())).enumerate()
    {
        let (x0, v0) = (*xj, *vj);
        let mut xn = [Q::zero(); R];
        let mut vn = [Q::zero(); R];
        for r in 0..R {
            xn[r] = v0[r].mul_add(*b, x0[r].scale(*a));
            vn[r] = v0[r].mul_add(*dd, x0[r].scale(*c));
        }
        for (l, ul) in u.iter().enumerate() {
            let col = w.col_as_slice(l);
            let (wx, wv) = (col[j], col[h + j]);
            for r in 0..R {
                xn[r] = ul[r].mul_add(wx, xn[r]);
                vn[r] = ul[r].mul_add(wv, vn[r]);
            }
        }
        *xj = xn;
        *vj = vn;
    }
}

/// `s += w u` (w: 2h × d).
#[inline(always)]
fn add_input<Q: Quad, const R: usize>(w: &Mat<f64>, u: &[[Q; R]], s: &mut [[Q; R]]) {
    for (l, ul) in u.iter().enumerate() {
        for (si, &wi) in s.iter_mut().zip(w.col_as_slice(l)) {
            for r in 0..R {
                si[r] = ul[r].mul_add(wi, si[r]);
            }
        }
    }
}

/// The kernel on 256-bit registers with fused multiply-adds.
#[cfg(target_arch = "x86_64")]
mod avx {
    use super::{carry_lanes, Quad, Step};
    use faer::Mat;
    use std::arch::x86_64::{
        __m256d, _mm256_add_pd, _mm256_fmadd_pd, _mm256_mul_pd, _mm256_set1_pd, _mm256_setr_pd,
        _mm256_setzero_pd, _mm256_storeu_pd,
    };

    /// Four doubles in one register. Only built inside [`carry`], which runs on a CPU with
    /// AVX2 and FMA; every operation is inlined into it.
    #[derive(Clone, Copy)]
    pub(super) struct Avx(__m256d);

    // SAFETY (every `unsafe` below): an `Avx` exists only within `carry`, whose caller has
    // checked that the CPU supports AVX2 and FMA, and these operations are inlined into it.
    impl Quad for Avx {
        #[inline(always)]
        fn zero() -> Self {
            Self(unsafe { _mm256_setzero_pd() })
        }
        #[inline(always)]
        fn unit(lane: usize) -> Self {
            let e = |k: usize| f64::from(u8::from(k == lane));
            Self(unsafe { _mm256_setr_pd(e(0), e(1), e(2), e(3)) })
        }
        #[inline(always)]
        fn to_array(self) -> [f64; 4] {
            let mut out = [0.0; 4];
            unsafe { _mm256_storeu_pd(out.as_mut_ptr(), self.0) };
            out
        }
        #[inline(always)]
        fn scale(self, s: f64) -> Self {
            Self(unsafe { _mm256_mul_pd(self.0, _mm256_set1_pd(s)) })
        }
        #[inline(always)]
        fn mul_add(self, s: f64, acc: Self) -> Self {
            Self(unsafe { _mm256_fmadd_pd(self.0, _mm256_set1_pd(s), acc.0) })
        }
        #[inline(always)]
        fn add(self, other: Self) -> Self {
            Self(unsafe { _mm256_add_pd(self.0, other.0) })
        }
    }

    /// [`super::carry`] on AVX2 registers.
    ///
    /// # Safety
    /// The CPU must support AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn carry(step: &Step, g: &[f64], d: usize, gcols: usize, z: &mut Mat<f64>) {
        if z.ncols() <= 4 {
            carry_lanes::<Avx, 1>(step, g, d, gcols, z);
        } else {
            carry_lanes::<Avx, 2>(step, g, d, gcols, z);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The recurrence of [`carry`] written with whole matrices: `Z` column block by column
    /// block is never formed, each product is a plain triple loop.
    fn dense(step: &Step, g: &[f64], d: usize, gcols: usize) -> Mat<f64> {
        let h = step.prop.len();
        let cols = 2 * h;
        let size = d * gcols;
        let n_steps = g.len() / size - 1;
        let map = |node: usize, s: &Mat<f64>| {
            Mat::from_fn(d, cols, |l, c| {
                (0..gcols)
                    .map(|i| g[node * size + l * gcols + i] * s[(i, c)])
                    .sum()
            })
        };
        let propagate = |s: &Mat<f64>| {
            Mat::from_fn(cols, cols, |i, c| {
                let j = i % h;
                let (x, v) = (s[(j, c)], s[(h + j, c)]);
                let p = &step.prop;
                if i < h {
                    p.a[j] * x + p.b[j] * v
                } else {
                    p.c[j] * x + p.d[j] * v
                }
            })
        };
        let input = |w: &Mat<f64>, u: &Mat<f64>| {
            Mat::from_fn(cols, cols, |i, c| {
                (0..d).map(|l| w[(i, l)] * u[(l, c)]).sum::<f64>()
            })
        };
        let mut s = Mat::<f64>::identity(cols, cols);
        let u = map(0, &s);
        s = propagate(&s) + input(&step.w1, &u);
        for n in 0..n_steps {
            let u = map(n + 1, &s);
            s = if n + 1 < n_steps {
                propagate(&s) + input(&step.carried, &u)
            } else {
                s + input(&step.w2, &u)
            };
        }
        s
    }

    /// Every variant of the kernel (one or two quads of columns, plain arrays or AVX2
    /// registers) gives the dense recurrence's `Z`, on states of 4 and 10 entries (10: a last
    /// group that is partly empty), with the positions alone or the whole state entering the
    /// element forces.
    #[test]
    fn every_variant_gives_the_dense_recurrence() {
        let mut seed = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = move || {
            seed = seed
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for (h, d, full) in [(2, 1, false), (5, 2, false), (5, 2, true)] {
            let gen: Vec<[f64; 4]> = (0..h)
                .map(|j| {
                    let w = 3.0 + 7.0 * j as f64;
                    [0.0, 1.0, -w * w, -0.1 * w]
                })
                .collect();
            let e = Mat::from_fn(2 * h, d, |_, _| next());
            let wx = Mat::from_fn(d, 2 * h, |_, c| if c < h || full { next() } else { 0.0 });
            let wv = Mat::from_fn(d, 2 * h, |_, _| next());
            let step = Step::new(&gen, &e, &wx, &wv, 0.05);
            let gcols = if full { 2 * h } else { h };
            let n_steps = 13;
            let g: Vec<f64> = (0..(n_steps + 1) * d * gcols).map(|_| next()).collect();
            let reference = dense(&step, &g, d, gcols);
            let scale = reference.norm_max();
            let check = |z: &Mat<f64>, what: &str| {
                let diff = (z - &reference).norm_max();
                assert!(
                    diff <= 1e-13 * scale,
                    "{what}, h = {h}: {diff:e} of {scale:e}"
                );
            };
            let cols = 2 * h;
            let mut z = Mat::<f64>::zeros(cols, cols);
            carry_lanes::<[f64; 4], 1>(&step, &g, d, gcols, &mut z);
            check(&z, "one quad");
            let mut z = Mat::<f64>::zeros(cols, cols);
            carry_lanes::<[f64; 4], 2>(&step, &g, d, gcols, &mut z);
            check(&z, "two quads");
            check(&carry(&step, &g, d, gcols), "dispatched");
        }
    }
}
