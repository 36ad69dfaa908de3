//! Floquet exponents from the condensed harmonic balance (Hill's method on the element
//! coordinates), without integrating the monodromy.
//!
//! ## The condensed Hill problem
//!
//! The stability model is the one the monodromy integrates ([`FloquetProblem`]): the retained
//! elastic modes `η` (modal stiffness `Λ = diag(ω_j²)`, modal damping `C_m`, diagonal or full),
//! the element coordinates `q = Bφ η − G_res f` (with the static residual flexibility `G_res`
//! of the modes the harmonic balance or the quasi-static cut left out) and the element forces
//! `f(q, q̇)`. A perturbation of the orbit in Floquet form,
//! `δq = e^{λt} Σ_k Q_k e^{ikΩt}`, `δf = e^{λt} Σ_k F_k e^{ikΩt}`, has
//!
//! `F_k = Σ_m [K_q,(k−m) + (λ + imΩ) K_v,(k−m)] Q_m`,
//!
//! with `K_q,j`, `K_v,j` the complex Fourier coefficients (two-sided, `e^{ijΩt}`) of
//! `∂f/∂q` and `∂f/∂q̇` along the orbit (diagonal over the elements), and the linear part gives
//! `Q_k = −G(λ + ikΩ) F_k` with the condensed transfer function at the Laplace variable `s`
//!
//! `G(s) = Bφ (s² I + s C_m + Λ)⁻¹ Bφᵀ + G_res`   (m/N),
//!
//! which at `s = iω` is the receptance `Bᵀ H(ω) B` of the harmonic balance: `G(λ + ikΩ)` is the
//! receptance at the shifted, complex frequency `Ω_k = kΩ − iλ`. So the perturbation exists
//! where the condensed Hill matrix
//!
//! `M(λ) = I + R(λ) 𝒦(λ)`,  `R(λ) = blockdiag_k G(λ + ikΩ)`,
//! `𝒦(λ)_(k,m) = K_q,(k−m) + (λ + imΩ) K_v,(k−m)`,
//!
//! of size `N_e (2H + 1)` (harmonics `k = −H..H`) is singular. In the physical coordinates the
//! Hill matrix is `Z_Hill(λ) + B 𝒦 Bᵀ` with `Z_Hill(λ) = blockdiag_k Z(λ + ikΩ)`,
//! `Z(s) = M s² + C s + K`, and Sylvester's identity `det(Z + B𝒦Bᵀ) = det Z · det(I + Bᵀ Z⁻¹ B 𝒦)`
//! factors it: the exponents are the roots of `det M(λ)` and the exponents `p_r` of the linear
//! system for the modes that `B` does not see (those `B` sees are poles of `M` that cancel the
//! zeros of `det Z`). At `λ = 0`, `M` is the condensed harmonic-balance Jacobian in complex form,
//! so a fold of the branch is an exponent at 0 (Lazarus & Thomas, C. R. Mécanique 338 (2010)
//! 510–517, for Hill's method with harmonic balance; Guillot et al., J. Comput. Phys. 416 (2020)
//! 109477, for the exponents of a condensed harmonic-balance system).
//!
//! ## Which exponents, and which copy
//!
//! Each exponent `λ` has the copies `λ + ikΩ`, and the truncated Hill matrix resolves best the
//! copy whose eigenvector sits in the central harmonics: the one near its own modal eigenvalue
//! `p_r` (its full imaginary part), not the one folded into `|Im λ| ≤ Ω/2` (Bentvelsen &
//! Lazarus, Nonlinear Dyn. 91 (2018) 1349–1370, on the sorting of Hill exponents). So the whole
//! spectrum is never sorted: for the modes nearest the imaginary axis ([`HillSettings::tracked`]
//! of them, ranked by the first-order estimate below) the pair of roots next to `p_r` is sought
//! by the simultaneous Newton iteration of Aberth and Ehrlich on the bordered determinant
//! function of `M` (`g(λ)` from `[M b; cᵀ 0] [x; g] = [0; 1]`, `g' = −yᵀ M' x` with the left
//! solution `y`, the border turned towards the null vectors at every step: the minimally
//! augmented system of the fold curves), each iterate deflated by the other, by its copies
//! `+ ikΩ` and by the roots found before at the point, so that two near-degenerate modes do not
//! land on one root. It starts from the previous point's pair when the point follows one on a
//! branch, else from the first-order estimate `λ ≈ p_r − tr(W_r K̄ (I + G̃_r K̄)⁻¹)` (`W_r` the
//! residue of `G` at `p_r`, `G̃_r` the rest of `G` there, `K̄` the mean element stiffness) and
//! its mirror copy.
//!
//! A pair is either complex, `λ` and its mirror copy `conj(λ) + ijΩ` about the nearest line
//! `Im λ = jΩ/2`, or locked onto that line: two roots on it, two real multipliers
//! `(−1)^j e^{Re λ T}` (a fold or branch point when `j` is even and one crosses 1, a period
//! doubling when `j` is odd). The pair's second iterate starts a little off the mirror image
//! so that it can split along the line. The other exponents (untracked or overdamped modes,
//! and modes that `B` does not see) are taken as the modal `p_r` themselves: exact for the
//! modes `B` does not see, far inside the unit circle for the others.
//!
//! ## Accuracy: `multiplier_error`
//!
//! Each tracked pair is sought again with `H + 2` harmonics in the Hill matrix (the orbit's
//! element laws sampled the same way), started from the `H` pair. The multipliers reported are
//! the `H + 2` pair's, the better resolved; [`Floquet::error`] (the `multiplier_error` column) is
//! the change of the largest |μ| from the `H` pair's, and [`Floquet::moduli_error`] the largest
//! change of any |μ|. The exact monodromy integrates the orbit's linearisation in time with no
//! truncation in harmonics, so that change estimates the distance to it: on the Duffing
//! oscillator at H = 7 the estimate reached 1.5e-6 at the fold, where the Hill matrix at H
//! differs from the monodromy by about as much and the `H + 2` matrix by 9e-8.
//! Where a root cannot be found (Newton fails, two tracked modes land on one root, a locked pair
//! misses its second member), the point has no Hill result ([`HillFailure`]) and the caller
//! takes the exact monodromy ([`FloquetProblem::floquet`]).

use super::{Floquet, FloquetProblem, StabilitySettings};
use faer::linalg::solvers::Solve;
use faer::Mat;
use num_complex::Complex64;
use std::f64::consts::PI;
use thiserror::Error;

/// Settings of the Hill exponents.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HillSettings {
    /// Modes whose exponents are tracked (those nearest the imaginary axis by the
    /// first-order estimate). Default 8.
    pub tracked: usize,
    /// Harmonics added to the Hill matrix for the accuracy check. Default 2.
    pub extra_harmonics: usize,
    /// Relative step `|δλ| / max(|λ|, Ω)` at which Newton's iteration has converged.
    /// Default 1e-12.
    pub newton_tolerance: f64,
    /// Most Newton iterations for one root. Default 40.
    pub max_iterations: usize,
}

impl Default for HillSettings {
    fn default() -> Self {
        Self {
            tracked: 8,
            extra_harmonics: 2,
            newton_tolerance: 1e-12,
            max_iterations: 40,
        }
    }
}

/// Why the Hill exponents of a point could not be had.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum HillFailure {
    /// Newton's iteration for the exponent of mode `mode` did not converge.
    #[error("Newton's iteration for the Floquet exponent of mode {mode} did not converge")]
    Newton {
        /// Index of the mode among the retained elastic modes.
        mode: usize,
    },
    /// Two tracked modes converged to the same root, or a locked pair misses its second
    /// member.
    #[error("the tracked Floquet exponents are not distinct (mode {mode})")]
    Duplicate {
        /// Index of the mode among the retained elastic modes.
        mode: usize,
    },
    /// The orbit's coefficients or a matrix entry are not finite.
    #[error("the condensed Hill matrix is not finite at Ω = {omega} rad/s", omega = crate::limits::Sig(*omega))]
    NonFinite {
        /// The orbit's frequency Ω (rad/s).
        omega: f64,
    },
}

/// One tracked exponent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Exponent {
    /// The retained elastic mode it continues (index into [`FloquetProblem::modes`]).
    pub mode: usize,
    /// The modal eigenvalue `p_r` of the linear part (1/s), `Im p_r > 0`.
    pub pole: Complex64,
    /// The root of `det M(λ)` near `p_r` (1/s).
    pub lambda: Complex64,
    /// The second member of the pair: `conj(λ)` shifted next to `λ` when the pair is complex,
    /// another root on the line `Im λ = jΩ/2` when it has locked there (1/s).
    pub partner: Complex64,
    /// True when the pair has locked onto the line `Im λ = jΩ/2`: two real multipliers.
    pub locked: bool,
    /// The same root with `H + 2` harmonics in the Hill matrix (1/s).
    pub refined: Complex64,
    /// The partner with `H + 2` harmonics (1/s).
    pub refined_partner: Complex64,
    /// [`Self::locked`] with `H + 2` harmonics.
    pub refined_locked: bool,
}

/// The Hill exponents of one point and the multipliers they give.
#[derive(Debug, Clone, PartialEq)]
pub struct HillExponents {
    /// The tracked exponents, one per tracked mode.
    pub tracked: Vec<Exponent>,
    /// The multipliers and labels, as the exact monodromy reports them ([`Floquet::steps`] is
    /// 0: nothing is integrated).
    pub floquet: Floquet,
    /// The bordering vectors (the null vectors' estimates) of each tracked root and its
    /// partner at `H`, which start the next point's iteration.
    borders: Vec<[Border; 2]>,
}

/// The element laws along the orbit as Fourier coefficients.
struct Laws {
    ne: usize,
    /// Largest |j| kept: `2 H_hill`.
    span: usize,
    /// `K_q,j` of element l at `[(j + span)·ne + l]` (N/m).
    kq: Vec<Complex64>,
    /// `K_v,j`, the same layout (N·s/m).
    kv: Vec<Complex64>,
}

impl Laws {
    /// The same coefficients up to `|j| ≤ span` (at most `self.span`).
    fn narrowed(&self, span: usize) -> Laws {
        let ne = self.ne;
        let from = (self.span - span) * ne;
        let to = from + (2 * span + 1) * ne;
        Laws {
            ne,
            span,
            kq: self.kq[from..to].to_vec(),
            kv: self.kv[from..to].to_vec(),
        }
    }
    fn kq(&self, j: isize, l: usize) -> Complex64 {
        self.kq[(j + self.span as isize) as usize * self.ne + l]
    }
    fn kv(&self, j: isize, l: usize) -> Complex64 {
        self.kv[(j + self.span as isize) as usize * self.ne + l]
    }
}

/// A condensed Hill problem at one orbit and one truncation.
struct Hill<'a> {
    fp: &'a FloquetProblem,
    laws: Laws,
    omega: f64,
    /// Harmonics `−hh..=hh`.
    hh: usize,
}

/// The bordering vectors of the determinant function, carried from one iteration to the next.
#[derive(Debug, Clone, PartialEq)]
struct Border {
    b: Vec<Complex64>,
    c: Vec<Complex64>,
}

impl FloquetProblem {
    /// The modal eigenvalues `p_r` (1/s) of the linear part, one per retained elastic mode:
    /// `−c_j/2 + i√(ω_j² − c_j²/4)` with diagonal damping, the eigenvalues of the modal state
    /// matrix with full damping; `None` for an overdamped mode (a pair of real exponents).
    fn poles(&self) -> Vec<Option<Complex64>> {
        match &self.coupled {
            Some(c) => c
                .pairs
                .iter()
                .map(|p| match *p {
                    super::state::Pair::Complex { re, im } => Some(Complex64::new(re, im.abs())),
                    super::state::Pair::Real(..) => None,
                })
                .collect(),
            None => self
                .omega
                .iter()
                .zip(&self.damping)
                .map(|(&w, &c)| {
                    let disc = w * w - 0.25 * c * c;
                    (disc > 0.0).then(|| Complex64::new(-0.5 * c, disc.sqrt()))
                })
                .collect(),
        }
    }

    /// Every exponent of the linear part (1/s), both members of each pair.
    fn linear_exponents(&self) -> Vec<Complex64> {
        match &self.coupled {
            Some(c) => c
                .pairs
                .iter()
                .flat_map(|p| match *p {
                    super::state::Pair::Complex { re, im } => {
                        [Complex64::new(re, im), Complex64::new(re, -im)]
                    }
                    super::state::Pair::Real(a, b) => {
                        [Complex64::new(a, 0.0), Complex64::new(b, 0.0)]
                    }
                })
                .collect(),
            None => self
                .omega
                .iter()
                .zip(&self.damping)
                .flat_map(|(&w, &c)| {
                    let disc = w * w - 0.25 * c * c;
                    if disc > 0.0 {
                        let s = disc.sqrt();
                        [Complex64::new(-0.5 * c, s), Complex64::new(-0.5 * c, -s)]
                    } else {
                        let s = (-disc).sqrt();
                        [
                            Complex64::new(-0.5 * c + s, 0.0),
                            Complex64::new(-0.5 * c - s, 0.0),
                        ]
                    }
                })
                .collect(),
        }
    }

    /// `G(s)` and `G'(s)` (N_e × N_e, row-major, m/N and m·s/N): the condensed transfer
    /// function at the Laplace variable `s` (module docs).
    fn transfer(&self, s: Complex64, g: &mut [Complex64], dg: &mut [Complex64]) {
        let ne = self.bphi.nrows();
        let h = self.modes();
        for (i, v) in g.iter_mut().enumerate() {
            *v = Complex64::new(
                self.residual.as_ref().map_or(0.0, |r| r[(i / ne, i % ne)]),
                0.0,
            );
        }
        dg.fill(Complex64::new(0.0, 0.0));
        match &self.damping_matrix {
            None => {
                for j in 0..h {
                    let den = s * s + s * self.damping[j] + self.omega[j] * self.omega[j];
                    let inv = crate::condense::receptance::recip(den);
                    let dinv = -(2.0 * s + self.damping[j]) * inv * inv;
                    for l in 0..ne {
                        let bl = self.bphi[(l, j)];
                        if bl == 0.0 {
                            continue;
                        }
                        for m in 0..ne {
                            let p = bl * self.bphi[(m, j)];
                            g[l * ne + m] += inv * p;
                            dg[l * ne + m] += dinv * p;
                        }
                    }
                }
            }
            Some(cm) => {
                let d = Mat::<Complex64>::from_fn(h, h, |i, j| {
                    let diag = if i == j {
                        s * s + self.omega[i] * self.omega[i]
                    } else {
                        Complex64::new(0.0, 0.0)
                    };
                    diag + s * cm[(i, j)]
                });
                let mut x =
                    Mat::<Complex64>::from_fn(h, ne, |j, l| Complex64::new(self.bphi[(l, j)], 0.0));
                d.partial_piv_lu().solve_in_place(x.as_mut());
                // (2s I + C_m) X
                let y = Mat::<Complex64>::from_fn(h, ne, |i, l| {
                    2.0 * s * x[(i, l)] + (0..h).map(|j| cm[(i, j)] * x[(j, l)]).sum::<Complex64>()
                });
                for l in 0..ne {
                    for m in 0..ne {
                        g[l * ne + m] += (0..h)
                            .map(|j| self.bphi[(l, j)] * x[(j, m)])
                            .sum::<Complex64>();
                        dg[l * ne + m] -= (0..h).map(|j| x[(j, l)] * y[(j, m)]).sum::<Complex64>();
                    }
                }
            }
        }
    }

    /// The Fourier coefficients `K_q,j`, `K_v,j`, `|j| ≤ 2 hh`, of the element laws along the
    /// orbit `unknowns` (element-major, crate ordering) at `omega` (rad/s), from samples on a
    /// grid fine enough that a cubic law's coefficients are exact.
    fn laws(&self, unknowns: &[f64], omega: f64, hh: usize) -> Laws {
        let ne = self.elements.len();
        let nh = self.harmonics;
        let nc = crate::harmonic::aft::coefficient_count(nh);
        let span = 2 * hh;
        // Products of the orbit's harmonics reach 2H (a cubic law's derivative) and the
        // coefficients kept reach `span`: no aliasing below N > 2H + span; a margin for laws
        // that are not polynomial.
        let samples = (4 * (2 * nh + span + 1)).max(64);
        let mut kq = vec![Complex64::new(0.0, 0.0); (2 * span + 1) * ne];
        let mut kv = kq.clone();
        // The samples' phases are N-th roots of unity: `e^{ijτ_n}` is `roots[(j·n) mod N]`,
        // each computed once.
        let roots: Vec<Complex64> = (0..samples)
            .map(|m| Complex64::from_polar(1.0, 2.0 * PI * m as f64 / samples as f64))
            .collect();
        let mut dq = vec![0.0; nc];
        for l in 0..ne {
            let c = &unknowns[l * nc..(l + 1) * nc];
            crate::harmonic::aft::derivative_coefficients(c, &mut dq);
            for n in 0..samples {
                let at = |v: &[f64]| {
                    (1..=nh).fold(v[0], |a, k| {
                        let e = roots[(k * n) % samples];
                        a + v[2 * k - 1] * e.re + v[2 * k] * e.im
                    })
                };
                let (q, qd) = (at(c), omega * at(&dq));
                let tau = 2.0 * PI * n as f64 / samples as f64;
                let (_, k, d) = self.elements[l].evaluate_at(q, qd, tau, omega);
                let scale = 1.0 / samples as f64;
                for j in 0..=2 * span {
                    // e^{−i(j − span)τ_n}
                    let m = ((span * n) % samples + samples - (j * n) % samples) % samples;
                    let e = roots[m] * scale;
                    kq[j * ne + l] += e * k;
                    kv[j * ne + l] += e * d;
                }
            }
        }
        Laws { ne, span, kq, kv }
    }

    /// The Hill exponents at the orbit `unknowns` (element-major, crate ordering) at `omega`
    /// (rad/s), tracked from `previous` (the exponents of the point before it on the branch)
    /// when given: the tracked roots of `det M(λ)` (module docs), their `H + 2` check and the
    /// multipliers `e^{λT}` labelled as [`Self::floquet`] labels them, with `s.margin`.
    ///
    /// # Errors
    /// [`HillFailure`] when a root cannot be found or the tracked roots are not distinct: the
    /// caller then takes the exact monodromy.
    pub fn hill(
        &self,
        unknowns: &[f64],
        omega: f64,
        s: &StabilitySettings,
        hs: &HillSettings,
        previous: Option<&HillExponents>,
    ) -> Result<HillExponents, HillFailure> {
        if !(unknowns.iter().all(|v| v.is_finite()) && omega.is_finite() && omega > 0.0) {
            return Err(HillFailure::NonFinite { omega });
        }
        let period = 2.0 * PI / omega;
        let hh = self.harmonics;
        // One sampling of the laws serves both truncations: the H matrix takes its central
        // coefficients.
        let wide = self.laws(unknowns, omega, hh + hs.extra_harmonics);
        let base = Hill {
            fp: self,
            laws: wide.narrowed(2 * hh),
            omega,
            hh,
        };
        let fine = Hill {
            fp: self,
            laws: wide,
            omega,
            hh: hh + hs.extra_harmonics,
        };
        if !base
            .laws
            .kq
            .iter()
            .chain(&base.laws.kv)
            .all(|v| v.re.is_finite() && v.im.is_finite())
        {
            return Err(HillFailure::NonFinite { omega });
        }
        let poles = self.poles();
        let ne = self.bphi.nrows();
        let mut g = vec![Complex64::new(0.0, 0.0); ne * ne];
        let mut dg = g.clone();
        // The residue W_r of G at each pole and the first-order estimate of its root.
        let mean: Vec<Complex64> = (0..ne).map(|l| base.laws.kq(0, l)).collect();
        let mut candidates: Vec<(usize, Complex64, Complex64, f64)> = Vec::new();
        let mut largest = 0.0f64;
        for (r, p) in poles.iter().enumerate() {
            let Some(p) = *p else { continue };
            let eps = Complex64::new(1e-7 * p.norm(), 0.0);
            self.transfer(p + eps, &mut g, &mut dg);
            let w: Vec<Complex64> = g.iter().map(|v| v * eps).collect();
            let size = w.iter().fold(0.0f64, |a, v| a.max(v.norm()));
            largest = largest.max(size);
            // G̃ = G(p + ε) − W/ε, then tr(W K̄ (I + G̃ K̄)⁻¹).
            let rest: Vec<Complex64> = g.iter().zip(&w).map(|(a, b)| a - b / eps).collect();
            let a = Mat::<Complex64>::from_fn(ne, ne, |i, j| {
                Complex64::new(f64::from(i == j), 0.0)
                    + rest[i * ne + j] * (mean[j] + p * base.laws.kv(0, j))
            });
            let wk = Mat::<Complex64>::from_fn(ne, ne, |i, j| {
                w[i * ne + j] * (mean[j] + p * base.laws.kv(0, j))
            });
            // tr(WK A⁻¹) = tr(A⁻¹ WK)
            let mut x = wk.clone();
            a.partial_piv_lu().solve_in_place(x.as_mut());
            let shift: Complex64 = (0..ne).map(|i| x[(i, i)]).sum();
            let estimate = if shift.re.is_finite() && shift.im.is_finite() {
                p - shift
            } else {
                p
            };
            candidates.push((r, p, estimate, size));
        }
        // Modes that B does not see have no pole in M: their exponents are p_r.
        let seen: Vec<(usize, Complex64, Complex64)> = candidates
            .iter()
            .filter(|c| c.3 > 1e-12 * largest)
            .map(|c| (c.0, c.1, c.2))
            .collect();
        let mut ranked = seen.clone();
        ranked.sort_by(|a, b| b.2.re.total_cmp(&a.2.re));
        ranked.truncate(hs.tracked);
        let mut found: Vec<Complex64> = Vec::new();
        let mut found_fine: Vec<Complex64> = Vec::new();
        let mut tracked = Vec::with_capacity(ranked.len());
        let mut borders = Vec::with_capacity(ranked.len());
        // Distinct from every root found before, modulo the copies.
        let distinct = |found: &[Complex64], lambda: Complex64, partner: Complex64| {
            let close = |a: Complex64, b: Complex64| {
                let d = a - b;
                let k = (d.im / omega).round();
                (d - Complex64::new(0.0, k * omega)).norm() <= 1e-7 * omega.max(a.norm())
            };
            !found
                .iter()
                .any(|&f| close(f, lambda) || close(f.conj(), lambda) || close(f, partner))
        };
        for &(r, p, estimate) in &ranked {
            let before = previous.and_then(|e| {
                let i = e.tracked.iter().position(|t| t.mode == r)?;
                Some((&e.tracked[i], e.borders.get(i)))
            });
            // Warm: from the previous point's roots and null vectors, one member of a complex
            // pair (the other is its mirror), both of a locked one.
            let warm = before.and_then(|(b, bd)| {
                let bd = bd?;
                let got = if b.locked {
                    base.pair(b.lambda, b.partner, &found, hs, Some(bd.clone()))
                } else {
                    base.follow(b.lambda, &found, hs, bd[0].clone())
                }?;
                distinct(&found, got.0, got.1).then_some(got)
            });
            let (lambda, partner, locked, bd) = match warm {
                Some(w) => w,
                None => {
                    // The pair from the previous point's, else from the estimate and its
                    // mirror, a little apart so that a pair that locks can split along the line.
                    let fresh = |z: Complex64| (z, split_mirror(z, omega));
                    let starts = match before.map(|b| b.0) {
                        Some(b) if b.locked => vec![(b.lambda, b.partner), fresh(estimate)],
                        Some(b) => {
                            // Also as a pair locked on the nearest line, should it lock here.
                            let half = 0.5 * omega;
                            let line = (b.lambda.im / half).round() * half;
                            let d = (b.lambda.im - line).abs();
                            vec![
                                fresh(b.lambda),
                                (
                                    Complex64::new(b.lambda.re + d, line),
                                    Complex64::new(b.lambda.re - d, line),
                                ),
                                fresh(estimate),
                            ]
                        }
                        None => vec![fresh(estimate)],
                    };
                    let got = starts
                        .iter()
                        .find_map(|&(z1, z2)| base.pair(z1, z2, &found, hs, None))
                        .ok_or(HillFailure::Newton { mode: r })?;
                    if !distinct(&found, got.0, got.1) {
                        return Err(HillFailure::Duplicate { mode: r });
                    }
                    got
                }
            };
            found.push(lambda);
            found.push(partner);
            // H + 2 from the H roots and their null vectors (zero on the added harmonics);
            // the whole pair search where that does not settle.
            let padded = [fine.pad(&bd[0], hh), fine.pad(&bd[1], hh)];
            let (refined, refined_partner, refined_locked) = fine
                .refine(lambda, partner, locked, &found_fine, hs, padded)
                .or_else(|| {
                    fine.pair(lambda, partner, &found_fine, hs, None)
                        .map(|(a, b, l, _)| (a, b, l))
                })
                .ok_or(HillFailure::Newton { mode: r })?;
            found_fine.push(refined);
            found_fine.push(refined_partner);
            tracked.push(Exponent {
                mode: r,
                pole: p,
                lambda,
                partner,
                locked,
                refined,
                refined_partner,
                refined_locked,
            });
            borders.push(bd);
        }
        // Every exponent: the tracked pairs, the untracked modes' p_r.
        let all = self.linear_exponents();
        let mut multipliers = Vec::with_capacity(all.len());
        let mut fine_moduli = Vec::with_capacity(all.len());
        for (r, pair) in all.chunks(2).enumerate() {
            match tracked.iter().find(|t| t.mode == r) {
                Some(t) => {
                    multipliers.push(multiplier(t.refined, period, t.refined_locked));
                    multipliers.push(if t.refined_locked {
                        multiplier(t.refined_partner, period, true)
                    } else {
                        multiplier(t.refined, period, false).conj()
                    });
                    fine_moduli.push((t.lambda.re * period).exp());
                    fine_moduli.push((t.partner.re * period).exp());
                }
                None => {
                    for &l in pair {
                        let m = (l * period).exp();
                        multipliers.push(if l.im == 0.0 {
                            Complex64::new(m.re, 0.0)
                        } else {
                            m
                        });
                        fine_moduli.push(m.norm());
                    }
                }
            }
        }
        let floquet = label(multipliers, &fine_moduli, self, omega, s);
        Ok(HillExponents {
            tracked,
            floquet,
            borders,
        })
    }
}

/// The multipliers' labels and error estimates, as [`FloquetProblem::floquet`] reports them:
/// the error of each |μ| is its change with `H + 2` harmonics (`fine_moduli`, in the same
/// order as `multipliers`).
fn label(
    multipliers: Vec<Complex64>,
    fine_moduli: &[f64],
    fp: &FloquetProblem,
    omega: f64,
    s: &StabilitySettings,
) -> Floquet {
    let lim = 1.0 + s.margin;
    let truncation = (fp.harmonics as f64 * omega).powi(2) * fp.cut_weight;
    let mut order: Vec<usize> = (0..multipliers.len()).collect();
    order.sort_by(|&a, &b| multipliers[b].norm().total_cmp(&multipliers[a].norm()));
    let errors: Vec<f64> = order
        .iter()
        .map(|&i| (multipliers[i].norm() - fine_moduli[i]).abs())
        .collect();
    let max_abs = order.first().map_or(0.0, |&i| multipliers[i].norm());
    let error = errors.first().copied().unwrap_or(0.0);
    let counts_decided = order.iter().zip(&errors).all(|(&i, &e)| {
        let m = multipliers[i].norm();
        (m - lim).abs() > 3.0 * (e + truncation)
    });
    let real = |m: &Complex64| m.im == 0.0;
    Floquet {
        real_above_one: multipliers.iter().filter(|m| real(m) && m.re > lim).count(),
        real_below_minus_one: multipliers
            .iter()
            .filter(|m| real(m) && m.re < -lim)
            .count(),
        complex_outside: multipliers
            .iter()
            .filter(|m| !real(m) && m.norm() > lim)
            .count(),
        max_abs,
        error,
        moduli_error: errors.iter().copied().fold(0.0, f64::max),
        counts_decided,
        truncation,
        steps: 0,
        capped: false,
        by_symmetry: false,
        audit: None,
        multipliers,
    }
}

/// `e^{λT}`, exactly real for a root on a line `Im λ = jΩ/2` (`locked`).
fn multiplier(lambda: Complex64, period: f64, locked: bool) -> Complex64 {
    let m = (lambda * period).exp();
    if locked {
        let j = (lambda.im * period / PI).round() as i64;
        let sign = if j % 2 == 0 { 1.0 } else { -1.0 };
        Complex64::new(sign * (lambda.re * period).exp(), 0.0)
    } else {
        m
    }
}

/// Distance below which a root counts as on a line `Im λ = jΩ/2` (relative to Ω).
const LINE: f64 = 1e-8;

fn on_line(lambda: Complex64, omega: f64) -> bool {
    let half = 0.5 * omega;
    (lambda.im - (lambda.im / half).round() * half).abs() <= LINE * omega
}

/// The root moved onto the nearest line `Im λ = jΩ/2` when it lies within [`LINE`] of it.
fn snap(lambda: Complex64, omega: f64) -> Complex64 {
    let half = 0.5 * omega;
    let line = (lambda.im / half).round() * half;
    if (lambda.im - line).abs() <= LINE * omega {
        Complex64::new(lambda.re, line)
    } else {
        lambda
    }
}

/// The conjugate root's copy nearest `λ`: its mirror image about the nearest line
/// `Im λ = jΩ/2`.
fn mirror(lambda: Complex64, omega: f64) -> Complex64 {
    let half = 0.5 * omega;
    let line = (lambda.im / half).round() * half;
    Complex64::new(lambda.re, 2.0 * line - lambda.im)
}

impl Hill<'_> {
    fn size(&self) -> usize {
        self.laws.ne * (2 * self.hh + 1)
    }

    /// `M(λ)` and `M'(λ)`, both n × n.
    fn matrices(&self, lambda: Complex64) -> (Mat<Complex64>, Mat<Complex64>) {
        let ne = self.laws.ne;
        let n = self.size();
        let hh = self.hh as isize;
        let mut m = Mat::<Complex64>::zeros(n, n);
        let mut dm = Mat::<Complex64>::zeros(n, n);
        let mut g = vec![Complex64::new(0.0, 0.0); ne * ne];
        let mut dg = g.clone();
        for k in -hh..=hh {
            let sk = lambda + Complex64::new(0.0, k as f64 * self.omega);
            self.fp.transfer(sk, &mut g, &mut dg);
            let row0 = (k + hh) as usize * ne;
            for mh in -hh..=hh {
                let col0 = (mh + hh) as usize * ne;
                let j = k - mh;
                let sm = lambda + Complex64::new(0.0, mh as f64 * self.omega);
                for c in 0..ne {
                    let (kq, kv) = (self.laws.kq(j, c), self.laws.kv(j, c));
                    let kappa = kq + sm * kv;
                    if kappa == Complex64::new(0.0, 0.0) && kv == Complex64::new(0.0, 0.0) {
                        continue;
                    }
                    for l in 0..ne {
                        m[(row0 + l, col0 + c)] = g[l * ne + c] * kappa;
                        dm[(row0 + l, col0 + c)] = dg[l * ne + c] * kappa + g[l * ne + c] * kv;
                    }
                }
            }
        }
        for i in 0..n {
            m[(i, i)] += 1.0;
        }
        (m, dm)
    }

    /// `g(λ)` and `g'(λ)` of the bordered system `[M b; cᵀ 0] [x; g] = [0; 1]`, which vanishes
    /// where `M` is singular; the border is updated to the null vectors' estimates.
    fn step(&self, lambda: Complex64, border: &mut Border) -> Option<(Complex64, Complex64)> {
        let n = self.size();
        let (m, dm) = self.matrices(lambda);
        let a = Mat::<Complex64>::from_fn(n + 1, n + 1, |i, j| match (i < n, j < n) {
            (true, true) => m[(i, j)],
            (true, false) => border.b[i],
            (false, true) => border.c[j],
            (false, false) => Complex64::new(0.0, 0.0),
        });
        let lu = a.partial_piv_lu();
        let mut rhs = Mat::<Complex64>::zeros(n + 1, 2);
        rhs[(n, 0)] = Complex64::new(1.0, 0.0);
        rhs[(n, 1)] = Complex64::new(1.0, 0.0);
        let mut right = rhs.subcols(0, 1).to_owned();
        let mut left = rhs.subcols(1, 1).to_owned();
        lu.solve_in_place(right.as_mut());
        lu.solve_transpose_in_place(left.as_mut());
        let g = right[(n, 0)];
        // g' = −yᵀ M' x
        let x: Vec<Complex64> = (0..n).map(|i| right[(i, 0)]).collect();
        let y: Vec<Complex64> = (0..n).map(|i| left[(i, 0)]).collect();
        let mut dg = Complex64::new(0.0, 0.0);
        for j in 0..n {
            if x[j] == Complex64::new(0.0, 0.0) {
                continue;
            }
            for i in 0..n {
                dg -= y[i] * dm[(i, j)] * x[j];
            }
        }
        if !(g.re.is_finite() && g.im.is_finite() && dg.re.is_finite() && dg.im.is_finite()) {
            return None;
        }
        // The next border: the normalised estimates of the right and left null vectors.
        let norm = |v: &[Complex64]| v.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt();
        let (nx, ny) = (norm(&x), norm(&y));
        if nx > 0.0 && ny > 0.0 && nx.is_finite() && ny.is_finite() {
            border.c = x.iter().map(|v| v.conj() / nx).collect();
            border.b = y.iter().map(|v| v.conj() / ny).collect();
        }
        Some((g, dg))
    }

    /// The points near `start` (within 2Ω) among `points` and their copies `z + ikΩ`,
    /// `z̄ + ikΩ`, `|k| ≤ kmax`.
    fn copies_near(&self, start: Complex64, points: &[Complex64], kmax: isize) -> Vec<Complex64> {
        let reach = 2.0 * self.omega;
        let mut out = Vec::new();
        for &z in points {
            for base in [z, z.conj()] {
                for k in -kmax..=kmax {
                    let c = base + Complex64::new(0.0, k as f64 * self.omega);
                    if (c - start).norm() <= reach && !out.contains(&c) {
                        out.push(c);
                    }
                }
            }
        }
        out
    }

    /// The pair of roots of `det M(λ)` that the simultaneous Newton iteration of Aberth and
    /// Ehrlich reaches from `z1` and `z2` (each iterate's function deflated by the other and
    /// by the roots `deflate` found before, with their copies), as `(λ, partner, locked)`:
    /// either a complex pair (the partner is `λ`'s mirror copy, [`mirror`]) or two roots on
    /// one line `Im λ = jΩ/2` (locked, both snapped onto it). `None` when the iteration does
    /// not converge or the two roots are neither.
    fn pair(
        &self,
        z1: Complex64,
        z2: Complex64,
        deflate: &[Complex64],
        hs: &HillSettings,
        warm: Option<[Border; 2]>,
    ) -> Option<(Complex64, Complex64, bool, [Border; 2])> {
        let scale = self.omega;
        let near_roots = self.copies_near(z1, deflate, 2 * self.hh as isize + 2);
        let mut z = [z1, z2];
        let mut borders = match warm {
            Some(b) => b,
            None => {
                let mut b = [self.start_border(), self.start_border()];
                // The first evaluation only turns the arbitrary border towards the null
                // vectors: the Newton step of a border far from them is no guide.
                for i in 0..2 {
                    self.step(z[i], &mut b[i])?;
                }
                b
            }
        };
        let mut converged = [false, false];
        for _ in 0..hs.max_iterations {
            for i in 0..2 {
                if converged[i] {
                    continue;
                }
                let (g, dg) = self.step(z[i], &mut borders[i])?;
                if g == Complex64::new(0.0, 0.0) {
                    converged[i] = true;
                    continue;
                }
                let mut log = dg / g;
                // The other iterate and its copies z + ikΩ (not its mirror images, one of
                // which is this iterate's goal when the pair is complex).
                let kmax = 2 * self.hh as isize + 2;
                for k in -kmax..=kmax {
                    let other = z[1 - i] + Complex64::new(0.0, k as f64 * self.omega);
                    if (other - z[i]).norm() <= 2.0 * scale {
                        log -= (z[i] - other).inv();
                    }
                }
                for &r in &near_roots {
                    log -= (z[i] - r).inv();
                }
                let delta = -log.inv();
                if !(delta.re.is_finite() && delta.im.is_finite()) {
                    return None;
                }
                // A damped step: never more than a tenth of Ω at once.
                let limit = 0.1 * scale;
                let delta = if delta.norm() > limit {
                    delta * (limit / delta.norm())
                } else {
                    delta
                };
                z[i] += delta;
                converged[i] = delta.norm() <= hs.newton_tolerance * scale.max(z[i].norm());
            }
            if converged[0] && converged[1] {
                break;
            }
        }
        if !(converged[0] && converged[1]) {
            return None;
        }
        let tol = PAIR * scale;
        let (a, b) = (z[0], z[1]);
        if (mirror(a, self.omega) - b).norm() <= tol && !on_line(a, self.omega) {
            // A complex pair: the first and its mirror, the two iterates averaged.
            let m = mirror(b, self.omega);
            let lambda = 0.5 * (a + m);
            Some((lambda, mirror(lambda, self.omega), false, borders))
        } else {
            let (sa, sb) = (snap(a, self.omega), snap(b, self.omega));
            (on_line(sa, self.omega) && on_line(sb, self.omega) && (sa.im - sb.im).abs() <= tol)
                .then_some((sa, Complex64::new(sb.re, sa.im), true, borders))
        }
    }

    /// A fixed start border with no special direction.
    fn start_border(&self) -> Border {
        let n = self.size();
        let unit = |i: usize| Complex64::from_polar(1.0 / (n as f64).sqrt(), 0.7 * i as f64);
        Border {
            b: (0..n).map(unit).collect(),
            c: (0..n).map(|i| unit(i).conj()).collect(),
        }
    }

    /// A border of the problem with `from` harmonics as a border of this one, zero on the
    /// harmonics `from < |k| ≤ hh`.
    fn pad(&self, border: &Border, from: usize) -> Border {
        let ne = self.laws.ne;
        let extra = (self.hh - from) * ne;
        let widen = |v: &[Complex64]| {
            let mut w = vec![Complex64::new(0.0, 0.0); self.size()];
            w[extra..extra + v.len()].copy_from_slice(v);
            w
        };
        Border {
            b: widen(&border.b),
            c: widen(&border.c),
        }
    }

    /// Newton's iteration on the bordered determinant function from `z` with `border`, its
    /// logarithmic derivative deflated by the points `deflate` (roots found before and their
    /// copies, or a point near another root). It stops when the step is within the tolerance,
    /// or when the next step, `|δ|²/gap` for a root whose nearest neighbour lies `gap` away
    /// (quadratic convergence), is predicted to be a tenth of it.
    fn newton(
        &self,
        mut z: Complex64,
        mut border: Border,
        deflate: &[Complex64],
        gap: f64,
        hs: &HillSettings,
    ) -> Option<(Complex64, Border)> {
        let scale = self.omega;
        for _ in 0..hs.max_iterations {
            let (g, dg) = self.step(z, &mut border)?;
            if g == Complex64::new(0.0, 0.0) {
                return Some((z, border));
            }
            let mut log = dg / g;
            for &r in deflate {
                log -= (z - r).inv();
            }
            let delta = -log.inv();
            if !(delta.re.is_finite() && delta.im.is_finite()) {
                return None;
            }
            let limit = 0.1 * scale;
            let delta = if delta.norm() > limit {
                delta * (limit / delta.norm())
            } else {
                delta
            };
            z += delta;
            let bound = hs.newton_tolerance * scale.max(z.norm());
            let d = delta.norm();
            if d <= bound || d * d <= 0.1 * bound * gap {
                return Some((z, border));
            }
        }
        None
    }

    /// One member `λ` of a complex pair followed from the previous point's root `z` (its
    /// mirror [`mirror`] is the other member), with the previous null vectors as the border.
    /// `None` when `z` lies within [`WARM_GAP`] Ω of its line `Im λ = jΩ/2` (the pair may lock)
    /// or the root found is not `z`'s side of the line.
    fn follow(
        &self,
        z: Complex64,
        deflate: &[Complex64],
        hs: &HillSettings,
        border: Border,
    ) -> Option<(Complex64, Complex64, bool, [Border; 2])> {
        let d = line_distance(z, self.omega);
        if d <= WARM_GAP * self.omega {
            return None;
        }
        let near = self.copies_near(z, deflate, 2 * self.hh as isize + 2);
        let (root, border) = self.newton(z, border, &near, 2.0 * d, hs)?;
        let moved = (root - z).norm();
        (moved < 0.5 * d && line_distance(root, self.omega) > 0.5 * d).then(|| {
            (
                root,
                mirror(root, self.omega),
                false,
                [border.clone(), border],
            )
        })
    }

    /// The pair `(λ, partner)` found with fewer harmonics, refined with this truncation from
    /// the borders `padded`: `λ` alone when the pair is complex (the partner its mirror), both
    /// when it is locked. `None` when a root moves by more than a quarter of the pair's
    /// separation or the pair changes its kind, for the caller to search the pair afresh.
    fn refine(
        &self,
        lambda: Complex64,
        partner: Complex64,
        locked: bool,
        deflate: &[Complex64],
        hs: &HillSettings,
        padded: [Border; 2],
    ) -> Option<(Complex64, Complex64, bool)> {
        let gap = (lambda - partner).norm().min(self.omega);
        let [b0, b1] = padded;
        let near = self.copies_near(lambda, deflate, 2 * self.hh as isize + 2);
        if !locked {
            let (r, _) = self.newton(lambda, b0, &near, gap, hs)?;
            return ((r - lambda).norm() <= 0.25 * gap && !on_line(r, self.omega))
                .then(|| (r, mirror(r, self.omega), false));
        }
        let with = |other: Complex64| {
            let mut d = near.clone();
            d.push(other);
            d
        };
        let (ra, _) = self.newton(lambda, b0, &with(partner), gap, hs)?;
        let (rb, _) = self.newton(partner, b1, &with(lambda), gap, hs)?;
        let (sa, sb) = (snap(ra, self.omega), snap(rb, self.omega));
        let kept = (ra - lambda).norm() <= 0.25 * gap
            && (rb - partner).norm() <= 0.25 * gap
            && on_line(sa, self.omega)
            && on_line(sb, self.omega)
            && (sa.im - sb.im).abs() <= PAIR * self.omega;
        kept.then_some((sa, Complex64::new(sb.re, sa.im), true))
    }
}

/// Distance (relative to Ω) from its line `Im λ = jΩ/2` below which a complex pair is sought
/// as a pair, both members at once, since it may lock onto the line.
const WARM_GAP: f64 = 1e-3;

/// The distance of `λ` from the nearest line `Im λ = jΩ/2` (1/s).
fn line_distance(lambda: Complex64, omega: f64) -> f64 {
    let half = 0.5 * omega;
    (lambda.im - (lambda.im / half).round() * half).abs()
}

/// Distance (relative to Ω) within which two iterates count as one pair's mirror images.
const PAIR: f64 = 1e-7;

/// The mirror copy of `z` ([`mirror`]), moved off it along the real axis by 1e-3 of |Re z|
/// (at least 1e-6 Ω) so that a pair starting on a line can split along it.
fn split_mirror(z: Complex64, omega: f64) -> Complex64 {
    mirror(z, omega) + Complex64::new(1e-3 * z.re.abs().max(1e-3 * omega), 0.0)
}

#[cfg(test)]
mod tests;
