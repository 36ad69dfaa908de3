//! Exact propagation of the linear modal part when the damping couples the modes.
//!
//! With the retained elastic modes `η` (h of them), modal stiffness `Λ = diag(ω_j²)` and the
//! full modal damping `C_m = Φ_rᵀ C Φ_r`, the linear part of the perturbation equation is
//! `ṡ = A s` with `s = (η, η̇)` and `A = [[0, I], [−Λ, −C_m]]`. Its real block-diagonal form
//! `A = T D T⁻¹` (from the eigen-decomposition: a complex pair `α ± iβ` with eigenvector
//! `p + iq` gives the columns `p`, `q` of `T` and the block `[[α, β], [−β, α]]` of `D`; real
//! eigenvalues pair up into diagonal 2 × 2 blocks) is propagated exactly block by block,
//! `exp(τ D)`, exactly as the proportional case propagates each mode. In the coordinates
//! `w = T⁻¹ s` the element coordinates are `Bφ η = W_x w` and `Bφ η̇ = W_v w`
//! (`W_x = Bφ T_x`, `W_v = Bφ T_v`, `T_x`, `T_v` the upper and lower halves of `T`), and a
//! velocity kick `Δη̇ = Bφᵀ u` is `Δw = E u` with `E = T⁻¹ [0; Bφᵀ]`. The layout follows the
//! proportional case: block j acts on the rows j and h + j of `w`.

use faer::linalg::solvers::DenseSolveCore;
use faer::Mat;

/// The generator of one 2 × 2 block of `D`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Pair {
    /// A complex pair `α ± iβ`: the block `[[α, β], [−β, α]]`.
    Complex { re: f64, im: f64 },
    /// Two real eigenvalues: the block `diag(λ₁, λ₂)`.
    Real(f64, f64),
}

impl Pair {
    /// `exp(τ D_j)` as `[a, b, c, d]` (row-major).
    pub(super) fn propagator(&self, tau: f64) -> [f64; 4] {
        match *self {
            Pair::Complex { re, im } => {
                let e = (re * tau).exp();
                let (s, c) = (im * tau).sin_cos();
                [e * c, e * s, -e * s, e * c]
            }
            Pair::Real(a, b) => [(a * tau).exp(), 0.0, 0.0, (b * tau).exp()],
        }
    }

    /// The largest |λ| of the block (rad/s).
    pub(super) fn rate(&self) -> f64 {
        match *self {
            Pair::Complex { re, im } => re.hypot(im),
            Pair::Real(a, b) => a.abs().max(b.abs()),
        }
    }
}

/// The real block-diagonal form of the modal state matrix, with the element maps.
#[derive(Debug, Clone)]
pub(super) struct StateBasis {
    /// The blocks of `D`, block j on rows j and h + j.
    pub pairs: Vec<Pair>,
    /// `W_x = Bφ T_x` (N_e × 2h).
    pub wx: Mat<f64>,
    /// `W_v = Bφ T_v` (N_e × 2h).
    pub wv: Mat<f64>,
    /// `E = T⁻¹ [0; Bφᵀ]` (2h × N_e).
    pub e: Mat<f64>,
}

/// Largest condition number `‖T‖₁ ‖T⁻¹‖₁` accepted for the eigenvector basis; beyond it (a
/// nearly defective, critically damped pair) the block form loses more than 1e-6 of accuracy.
const MAX_CONDITION: f64 = 1e10;

impl StateBasis {
    /// The basis for modal frequencies `omega` (rad/s), modal damping `cm` (h × h, 1/s) and
    /// element projections `bphi` (N_e × h); `None` when the eigensolver fails or the basis is
    /// too ill-conditioned ([`MAX_CONDITION`]).
    pub(super) fn new(omega: &[f64], cm: &Mat<f64>, bphi: &Mat<f64>) -> Option<Self> {
        let h = omega.len();
        let a = Mat::from_fn(2 * h, 2 * h, |r, c| match (r < h, c < h) {
            (true, true) => 0.0,
            (true, false) => f64::from(c - h == r),
            (false, true) => {
                if r - h == c {
                    -omega[c] * omega[c]
                } else {
                    0.0
                }
            }
            (false, false) => -cm[(r - h, c - h)],
        });
        let evd = a.eigen().ok()?;
        let (u, s) = (evd.U(), evd.S());
        let mut t = Mat::<f64>::zeros(2 * h, 2 * h);
        let mut pairs = Vec::with_capacity(h);
        let mut reals: Vec<(f64, usize)> = Vec::new();
        let mut slot = 0;
        let unit = |k: usize, part: fn(f64, f64) -> f64| -> Vec<f64> {
            let v: Vec<f64> = (0..2 * h)
                .map(|r| part(u[(r, k)].re, u[(r, k)].im))
                .collect();
            let n = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            v.into_iter().map(|x| x / n).collect()
        };
        for k in 0..2 * h {
            let l = s[k];
            if !(l.re.is_finite() && l.im.is_finite()) {
                return None;
            }
            if l.im > 0.0 {
                if slot >= h {
                    return None;
                }
                // p + iq with ‖p + iq‖ = 1: scale both parts by one factor.
                let n = (0..2 * h).map(|r| u[(r, k)].norm_sqr()).sum::<f64>().sqrt();
                for r in 0..2 * h {
                    t[(r, slot)] = u[(r, k)].re / n;
                    t[(r, h + slot)] = u[(r, k)].im / n;
                }
                pairs.push(Pair::Complex { re: l.re, im: l.im });
                slot += 1;
            } else if l.im == 0.0 {
                reals.push((l.re, k));
            }
        }
        if reals.len() % 2 != 0 || slot + reals.len() / 2 != h {
            return None;
        }
        for w in reals.chunks(2) {
            let (p, q) = (unit(w[0].1, |re, _| re), unit(w[1].1, |re, _| re));
            for r in 0..2 * h {
                t[(r, slot)] = p[r];
                t[(r, h + slot)] = q[r];
            }
            pairs.push(Pair::Real(w[0].0, w[1].0));
            slot += 1;
        }
        let inv = t.partial_piv_lu().inverse();
        let norm1 = |m: &Mat<f64>| {
            (0..m.ncols())
                .map(|c| (0..m.nrows()).map(|r| m[(r, c)].abs()).sum::<f64>())
                .fold(0.0f64, f64::max)
        };
        let cond = norm1(&t) * norm1(&inv);
        if !cond.is_finite() || cond > MAX_CONDITION {
            return None;
        }
        let wx = bphi * t.subrows(0, h);
        let wv = bphi * t.subrows(h, h);
        let e = inv.subcols(h, h) * bphi.transpose();
        Some(Self { pairs, wx, wv, e })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `T exp(τD) T⁻¹` is `exp(τA)`: compared with a Taylor series of A on a two-mode system
    /// with coupling damping (one pair underdamped, one overdamped).
    #[test]
    fn block_form_reproduces_the_exponential() {
        let omega = [1.0, 3.0];
        let cm = Mat::from_fn(2, 2, |i, j| [[0.1, 0.4], [0.4, 7.0]][i][j]);
        let bphi = Mat::<f64>::identity(2, 2);
        let b = StateBasis::new(&omega, &cm, &bphi).expect("basis");
        assert!(matches!(b.pairs[0], Pair::Complex { .. }));
        assert!(matches!(b.pairs[1], Pair::Real(..)));
        let h = 2;
        let tau = 0.3;
        // T from W_x, W_v with Bφ = I; T⁻¹'s lower half from E with Bφ = I.
        let t = Mat::from_fn(2 * h, 2 * h, |r, c| {
            if r < h {
                b.wx[(r, c)]
            } else {
                b.wv[(r - h, c)]
            }
        });
        let mut d = Mat::<f64>::zeros(2 * h, 2 * h);
        for (j, p) in b.pairs.iter().enumerate() {
            let [a0, a1, a2, a3] = p.propagator(tau);
            d[(j, j)] = a0;
            d[(j, h + j)] = a1;
            d[(h + j, j)] = a2;
            d[(h + j, h + j)] = a3;
        }
        let tinv = t.partial_piv_lu().inverse();
        let prop = &t * &d * &tinv;
        let a = Mat::from_fn(2 * h, 2 * h, |r, c| match (r < h, c < h) {
            (true, true) => 0.0,
            (true, false) => f64::from(c - h == r),
            (false, true) => f64::from(r - h == c) * -omega[c] * omega[c],
            (false, false) => -cm[(r - h, c - h)],
        });
        let mut term = Mat::<f64>::identity(2 * h, 2 * h);
        let mut sum = term.clone();
        for k in 1..60 {
            term = &term * &a * (tau / k as f64);
            sum += &term;
        }
        for r in 0..2 * h {
            for c in 0..2 * h {
                assert!(
                    (prop[(r, c)] - sum[(r, c)]).abs() < 1e-12,
                    "{r},{c}: {} vs {}",
                    prop[(r, c)],
                    sum[(r, c)]
                );
            }
        }
        // E's rows: T⁻¹ [0; I].
        for r in 0..2 * h {
            for c in 0..h {
                assert!((b.e[(r, c)] - tinv[(r, h + c)]).abs() < 1e-14);
            }
        }
    }
}
