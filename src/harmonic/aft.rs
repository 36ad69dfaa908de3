//! The alternating frequency–time (AFT) scheme: Fourier coefficients → samples over one
//! period → nonlinear law at each sample → Fourier coefficients of the force, with the
//! analytic Jacobian from the same samples.
//!
//! With `τ_i = 2π i / N`, `i = 0..N`, and the basis of the crate docs
//! (`[1, cos τ, sin τ, …, cos Hτ, sin Hτ]`), the forward projection is
//! `f₀ = (1/N) Σ f_i`, `f_{c,k} = (2/N) Σ f_i cos kτ_i`, `f_{s,k} = (2/N) Σ f_i sin kτ_i`.
//! It is exact for trigonometric polynomials of degree < N − H, so a law of polynomial
//! degree `d` is resolved exactly when `N ≥ (d+1)·H + 1`.
//!
//! The Jacobian `∂F/∂Q` of one element is `P(s) + Ω P(d) D`, where `s_i = ∂f/∂q`,
//! `d_i = ∂f/∂q̇` at the samples, `D` is `d/dτ` in coefficient space and `P(s)` is the matrix
//! of "multiply by `s(τ)` on the grid, then project". `P(s)` is filled from one real FFT of
//! `s` by the product-to-sum identities, which hold exactly on the grid; so the Jacobian is the
//! exact derivative of the discrete AFT map (no aliasing error between F and J).
//! [`dft_element_forces`] is the slow, explicit reference used in the tests.

use crate::model::nonlinear::NonlinearElement;
use num_complex::Complex64;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use std::sync::Arc;
use thiserror::Error;

/// Errors in setting up the AFT.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum AftError {
    /// Fewer AFT samples per period than 2H + 1.
    #[error("time_samples = {samples} is too few for {harmonics} harmonics: at least 2·H+1 = {min} are needed")]
    TooFewSamples {
        /// Samples per period asked for.
        samples: usize,
        /// Harmonics H.
        harmonics: usize,
        /// The least sample count allowed, 2H + 1.
        min: usize,
    },
}

/// Number of real coefficients of one signal with `h` harmonics: `2h + 1`.
#[inline]
pub fn coefficient_count(h: usize) -> usize {
    2 * h + 1
}

/// Index of the harmonic that coefficient `j` belongs to (0 for the mean).
#[inline]
pub fn harmonic_of(j: usize) -> usize {
    j.div_ceil(2)
}

/// `d/dτ` in coefficient space: `(q_τ)_{c,k} = k q_{s,k}`, `(q_τ)_{s,k} = −k q_{c,k}`.
pub fn derivative_coefficients(q: &[f64], out: &mut [f64]) {
    out[0] = 0.0;
    let h = (q.len() - 1) / 2;
    for k in 1..=h {
        let kf = k as f64;
        out[2 * k - 1] = kf * q[2 * k];
        out[2 * k] = -kf * q[2 * k - 1];
    }
}

/// Evaluates the signal with coefficients `q` at phase `τ` (direct sum).
pub fn evaluate_at(q: &[f64], tau: f64) -> f64 {
    let h = (q.len() - 1) / 2;
    let mut v = q[0];
    for k in 1..=h {
        let (s, c) = (k as f64 * tau).sin_cos();
        v += q[2 * k - 1] * c + q[2 * k] * s;
    }
    v
}

/// The smallest sample count for which the AFT is exact for a law of the given polynomial
/// degree with `h` harmonics: `(degree + 1)·h + 1`, and never below `2h + 1`.
pub fn exact_sample_count(h: usize, degree: usize) -> usize {
    ((degree + 1) * h + 1).max(2 * h + 1)
}

/// An AFT plan: FFT plans and every buffer, made once and reused for every evaluation.
pub struct AftPlan {
    h: usize,
    n: usize,
    forward: Arc<dyn RealToComplex<f64>>,
    inverse: Arc<dyn ComplexToReal<f64>>,
    time: Vec<f64>,
    spectrum: Vec<Complex64>,
    scratch_forward: Vec<Complex64>,
    scratch_inverse: Vec<Complex64>,
    // Per-evaluation buffers (length n or 2h+1).
    q_samples: Vec<f64>,
    qtau_coeffs: Vec<f64>,
    qtau_samples: Vec<f64>,
    qd_samples: Vec<f64>,
    f_samples: Vec<f64>,
    s_samples: Vec<f64>,
    d_samples: Vec<f64>,
    product: Vec<f64>,
    cos_sums: Vec<f64>,
    sin_sums: Vec<f64>,
}

impl std::fmt::Debug for AftPlan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AftPlan")
            .field("harmonics", &self.h)
            .field("samples", &self.n)
            .finish()
    }
}

impl Clone for AftPlan {
    fn clone(&self) -> Self {
        Self::new(self.h, self.n).expect("a valid plan clones into a valid plan")
    }
}

impl AftPlan {
    /// Plans the transforms for `harmonics` harmonics on `samples` samples per period.
    pub fn new(harmonics: usize, samples: usize) -> Result<Self, AftError> {
        let min = 2 * harmonics + 1;
        if samples < min {
            return Err(AftError::TooFewSamples {
                samples,
                harmonics,
                min,
            });
        }
        let mut planner = RealFftPlanner::<f64>::new();
        let forward = planner.plan_fft_forward(samples);
        let inverse = planner.plan_fft_inverse(samples);
        let nc = coefficient_count(harmonics);
        Ok(Self {
            h: harmonics,
            n: samples,
            time: forward.make_input_vec(),
            spectrum: forward.make_output_vec(),
            scratch_forward: forward.make_scratch_vec(),
            scratch_inverse: inverse.make_scratch_vec(),
            forward,
            inverse,
            q_samples: vec![0.0; samples],
            qtau_coeffs: vec![0.0; nc],
            qtau_samples: vec![0.0; samples],
            qd_samples: vec![0.0; samples],
            f_samples: vec![0.0; samples],
            s_samples: vec![0.0; samples],
            d_samples: vec![0.0; samples],
            product: vec![0.0; nc * nc],
            cos_sums: vec![0.0; 2 * harmonics + 1],
            sin_sums: vec![0.0; 2 * harmonics + 1],
        })
    }

    /// Number of harmonics H.
    pub fn harmonics(&self) -> usize {
        self.h
    }

    /// Number of samples N per period.
    pub fn samples(&self) -> usize {
        self.n
    }

    /// Samples `out[i] = q(τ_i)` from the coefficients `q` (inverse real FFT).
    pub fn to_time(&mut self, q: &[f64], out: &mut [f64]) {
        debug_assert_eq!(q.len(), coefficient_count(self.h));
        self.spectrum.fill(Complex64::new(0.0, 0.0));
        self.spectrum[0] = Complex64::new(q[0], 0.0);
        for k in 1..=self.h {
            self.spectrum[k] = Complex64::new(0.5 * q[2 * k - 1], -0.5 * q[2 * k]);
        }
        self.inverse
            .process_with_scratch(&mut self.spectrum, out, &mut self.scratch_inverse)
            .expect("buffer sizes come from the plan");
    }

    /// Coefficients of the samples `x` (forward real FFT, normalised by the projection above).
    pub fn to_coefficients(&mut self, x: &[f64], out: &mut [f64]) {
        self.time.copy_from_slice(x);
        self.forward
            .process_with_scratch(
                &mut self.time,
                &mut self.spectrum,
                &mut self.scratch_forward,
            )
            .expect("buffer sizes come from the plan");
        let inv_n = 1.0 / self.n as f64;
        out[0] = self.spectrum[0].re * inv_n;
        for k in 1..=self.h {
            out[2 * k - 1] = 2.0 * self.spectrum[k].re * inv_n;
            out[2 * k] = -2.0 * self.spectrum[k].im * inv_n;
        }
    }

    /// Fills `cos_sums[m] = (1/N) Σ s_i cos mτ_i` and `sin_sums[m] = (1/N) Σ s_i sin mτ_i` for
    /// `m = 0..=2H` from one forward FFT of `s`.
    fn trig_sums(&mut self, s: &[f64]) {
        self.time.copy_from_slice(s);
        self.forward
            .process_with_scratch(
                &mut self.time,
                &mut self.spectrum,
                &mut self.scratch_forward,
            )
            .expect("buffer sizes come from the plan");
        let inv_n = 1.0 / self.n as f64;
        let half = self.n / 2;
        for m in 0..=2 * self.h {
            // Bins above N/2 are the conjugates of N − m (m ≤ 2H < N always holds).
            let (re, im) = if m <= half {
                (self.spectrum[m].re, self.spectrum[m].im)
            } else {
                let c = self.spectrum[self.n - m];
                (c.re, -c.im)
            };
            self.cos_sums[m] = re * inv_n;
            self.sin_sums[m] = -im * inv_n;
        }
    }

    /// Writes `P(s)` — "multiply by the sampled `s` and project" — into `out` (row-major,
    /// `(2H+1)²`), scaled by `scale` and *added* to what `out` holds when `accumulate`.
    fn product_matrix(&mut self, s: &[f64], scale: f64, out: &mut [f64], accumulate: bool) {
        self.trig_sums(s);
        let nc = coefficient_count(self.h);
        let cs = &self.cos_sums;
        let ss = &self.sin_sums;
        // C(m), S(m) for signed m: C even, S odd.
        let c = |m: isize| cs[m.unsigned_abs()];
        let sn = |m: isize| {
            if m >= 0 {
                ss[m as usize]
            } else {
                -ss[(-m) as usize]
            }
        };
        let mut put = |row: usize, col: usize, v: f64| {
            let idx = row * nc + col;
            if accumulate {
                out[idx] += scale * v;
            } else {
                out[idx] = scale * v;
            }
        };
        put(0, 0, c(0));
        for b in 1..=self.h {
            let bi = b as isize;
            put(0, 2 * b - 1, c(bi));
            put(0, 2 * b, sn(bi));
        }
        for a in 1..=self.h {
            let ai = a as isize;
            put(2 * a - 1, 0, 2.0 * c(ai));
            put(2 * a, 0, 2.0 * sn(ai));
            for b in 1..=self.h {
                let bi = b as isize;
                put(2 * a - 1, 2 * b - 1, c(ai - bi) + c(ai + bi));
                put(2 * a - 1, 2 * b, sn(ai + bi) - sn(ai - bi));
                put(2 * a, 2 * b - 1, sn(ai + bi) + sn(ai - bi));
                put(2 * a, 2 * b, c(ai - bi) - c(ai + bi));
            }
        }
    }

    /// Force coefficients `F(Q, Ω)` of one element and, if asked, its Jacobian `∂F/∂Q`
    /// (row-major `(2H+1)²`) and `∂F/∂Ω` (length `2H+1`).
    ///
    /// `q` are the coefficients of the element coordinate (m), `omega` the fundamental
    /// frequency (rad/s); `q̇ = Ω dq/dτ`. An element with a known input `r(τ)`
    /// ([`crate::model::nonlinear::KnownInput`]) is evaluated at `q + r`, `q̇ + Ω r′` on the
    /// same samples; `∂F/∂Q` is with respect to `q` alone and `∂F/∂Ω` includes `r′`.
    pub fn element_forces(
        &mut self,
        element: &NonlinearElement,
        q: &[f64],
        omega: f64,
        f_out: &mut [f64],
        jacobian: Option<&mut [f64]>,
        d_omega: Option<&mut [f64]>,
    ) {
        if element.kind.is_hysteretic() {
            // An internal state: solved over the period.
            super::hysteretic::state_forces(
                self,
                &element.kind,
                q,
                omega,
                f_out,
                jacobian,
                d_omega,
            );
            return;
        }
        let mut q_samples = std::mem::take(&mut self.q_samples);
        let mut qtau_samples = std::mem::take(&mut self.qtau_samples);
        let mut qd = std::mem::take(&mut self.qd_samples);
        let mut fs = std::mem::take(&mut self.f_samples);
        let mut ss = std::mem::take(&mut self.s_samples);
        let mut ds = std::mem::take(&mut self.d_samples);
        let mut qtau = std::mem::take(&mut self.qtau_coeffs);

        self.to_time(q, &mut q_samples);
        derivative_coefficients(q, &mut qtau);
        self.to_time(&qtau, &mut qtau_samples);
        // A known input r(τ) (the irregularity of a contact) adds to the coordinate and to its
        // τ-rate; the derivatives stay those with respect to the unknown coefficients.
        if let Some(input) = element.kind.known_input() {
            let step = 2.0 * std::f64::consts::PI / self.n as f64;
            for i in 0..self.n {
                let (r, dr) = input.at(step * i as f64);
                q_samples[i] += r;
                qtau_samples[i] += dr;
            }
        }
        for i in 0..self.n {
            qd[i] = omega * qtau_samples[i];
        }
        element.evaluate_samples(&q_samples, &qd, &mut fs, &mut ss, &mut ds);
        self.to_coefficients(&fs, f_out);

        let velocity_dependent = ds.iter().any(|&v| v != 0.0);
        if let Some(jac) = jacobian {
            self.product_matrix(&ss, 1.0, jac, false);
            if velocity_dependent {
                // Ω P(d) D: column c_k of D is −k e_{s,k}, column s_k is k e_{c,k}.
                let nc = coefficient_count(self.h);
                let mut pd = std::mem::take(&mut self.product);
                self.product_matrix(&ds, 1.0, &mut pd, false);
                for row in 0..nc {
                    for k in 1..=self.h {
                        let kf = k as f64;
                        jac[row * nc + 2 * k - 1] += -omega * kf * pd[row * nc + 2 * k];
                        jac[row * nc + 2 * k] += omega * kf * pd[row * nc + 2 * k - 1];
                    }
                }
                self.product = pd;
            }
        }
        if let Some(dw) = d_omega {
            if velocity_dependent {
                for i in 0..self.n {
                    fs[i] = ds[i] * qtau_samples[i];
                }
                self.to_coefficients(&fs, dw);
            } else {
                dw.fill(0.0);
            }
        }

        self.q_samples = q_samples;
        self.qtau_samples = qtau_samples;
        self.qd_samples = qd;
        self.f_samples = fs;
        self.s_samples = ss;
        self.d_samples = ds;
        self.qtau_coeffs = qtau;
    }
}

/// Reference AFT by explicit sums (no FFT), `O(N·(2H+1)²)`: force coefficients, Jacobian
/// `∂F_a/∂Q_b = proj_a(∂f/∂q · ψ_b + ∂f/∂q̇ · Ω ψ_b')` and `∂F/∂Ω = proj(∂f/∂q̇ · q_τ)`,
/// with ψ the basis functions, the element's known input `r(τ)` added to `q` and `r′(τ)` to
/// `q_τ`. It is the oracle that the FFT path is tested against.
pub fn dft_element_forces(
    element: &NonlinearElement,
    q: &[f64],
    omega: f64,
    samples: usize,
) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let nc = q.len();
    let basis = |j: usize, tau: f64| -> (f64, f64) {
        // (ψ_j(τ), ψ_j'(τ))
        if j == 0 {
            (1.0, 0.0)
        } else {
            let k = harmonic_of(j) as f64;
            let (s, c) = (k * tau).sin_cos();
            if j % 2 == 1 {
                (c, -k * s)
            } else {
                (s, k * c)
            }
        }
    };
    let weight = |j: usize| if j == 0 { 1.0 } else { 2.0 };
    let mut f = vec![0.0; nc];
    let mut jac = vec![0.0; nc * nc];
    let mut dw = vec![0.0; nc];
    let inv_n = 1.0 / samples as f64;
    for i in 0..samples {
        let tau = 2.0 * std::f64::consts::PI * i as f64 * inv_n;
        let mut qv = 0.0;
        let mut qt = 0.0;
        for (j, &qj) in q.iter().enumerate() {
            let (p, dp) = basis(j, tau);
            qv += qj * p;
            qt += qj * dp;
        }
        if let Some(input) = element.kind.known_input() {
            let (r, dr) = input.at(tau);
            qv += r;
            qt += dr;
        }
        let (fv, s, d) = element.kind.evaluate(qv, omega * qt);
        for a in 0..nc {
            let (pa, _) = basis(a, tau);
            let wa = weight(a) * inv_n * pa;
            f[a] += wa * fv;
            dw[a] += wa * d * qt;
            for b in 0..nc {
                let (pb, dpb) = basis(b, tau);
                jac[a * nc + b] += wa * (s * pb + d * omega * dpb);
            }
        }
    }
    (f, jac, dw)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::nonlinear::{NonlinearKind, StopSide};
    use crate::structure::system::SparseVector;

    fn element(kind: NonlinearKind) -> NonlinearElement {
        NonlinearElement {
            name: "e".into(),
            kind,
            weights: SparseVector::unit(1, 0),
        }
    }

    #[test]
    fn round_trip_time_and_coefficients() {
        let h = 4;
        let mut plan = AftPlan::new(h, 13).unwrap();
        let q: Vec<f64> = (0..9).map(|j| 0.3 * j as f64 - 1.0).collect();
        let mut t = vec![0.0; 13];
        plan.to_time(&q, &mut t);
        for (i, &ti) in t.iter().enumerate() {
            let tau = 2.0 * std::f64::consts::PI * i as f64 / 13.0;
            assert!((ti - evaluate_at(&q, tau)).abs() < 1e-13);
        }
        let mut back = vec![0.0; 9];
        plan.to_coefficients(&t, &mut back);
        for j in 0..9 {
            assert!((back[j] - q[j]).abs() < 1e-13);
        }
    }

    /// cos³τ = ¾ cos τ + ¼ cos 3τ: the AFT with N ≥ 4H+1 reproduces it exactly.
    #[test]
    fn cubic_of_cosine_is_exact() {
        let h = 3;
        let mut plan = AftPlan::new(h, exact_sample_count(h, 3)).unwrap();
        let e = element(NonlinearKind::Cubic { coefficient: 1.0 });
        let mut q = vec![0.0; 7];
        q[1] = 2.0;
        let mut f = vec![0.0; 7];
        plan.element_forces(&e, &q, 1.0, &mut f, None, None);
        let expect = [0.0, 6.0, 0.0, 0.0, 0.0, 2.0, 0.0];
        for j in 0..7 {
            assert!((f[j] - expect[j]).abs() < 1e-13, "{j}: {}", f[j]);
        }
    }

    /// The FFT path equals the explicit DFT for every kind, forces, Jacobian and ∂F/∂Ω, with
    /// both odd and even sample counts (even N exercises the Nyquist bin).
    #[test]
    fn fft_matches_explicit_dft() {
        let kinds = [
            NonlinearKind::Cubic { coefficient: 0.7 },
            NonlinearKind::Polynomial {
                coefficients: vec![0.5, -1.0, 0.2],
            },
            NonlinearKind::ViscousDamper { coefficient: 0.3 },
            NonlinearKind::CubicDamper { coefficient: 0.9 },
            NonlinearKind::Stop {
                stiffness: 5.0,
                gap: 0.1,
                side: StopSide::Both,
            },
            NonlinearKind::TanhFriction {
                limit_force: 0.8,
                epsilon: 0.05,
            },
            NonlinearKind::UnilateralSpring {
                stiffness: 5.0,
                gap: -0.1,
                side: StopSide::Negative,
            },
            NonlinearKind::HydraulicDamper {
                damping_low: 2.0,
                damping_high: 0.3,
                knee_velocity: 0.2,
            },
            hertz_with_input(),
        ];
        for &(h, n) in &[(3usize, 16usize), (5, 21), (1, 3), (0, 4)] {
            let nc = coefficient_count(h);
            let q: Vec<f64> = (0..nc)
                .map(|j| ((j * 7 + 3) % 5) as f64 * 0.2 - 0.3)
                .collect();
            let mut plan = AftPlan::new(h, n).unwrap();
            for kind in &kinds {
                let e = element(kind.clone());
                let mut f = vec![f64::NAN; nc];
                let mut jac = vec![f64::NAN; nc * nc];
                let mut dw = vec![f64::NAN; nc];
                plan.element_forces(&e, &q, 1.7, &mut f, Some(&mut jac), Some(&mut dw));
                let (fr, jr, dr) = dft_element_forces(&e, &q, 1.7, n);
                let scale = 1.0 + fr.iter().chain(&jr).fold(0.0f64, |m, x| m.max(x.abs()));
                for (a, b) in f
                    .iter()
                    .zip(&fr)
                    .chain(jac.iter().zip(&jr))
                    .chain(dw.iter().zip(&dr))
                {
                    assert!(
                        (a - b).abs() < 1e-12 * scale,
                        "{} H={h} N={n}: {a} vs {b}",
                        kind.name()
                    );
                }
            }
        }
    }

    /// A Hertz difference law with an irregularity deep enough to lift the wheel off over part
    /// of the period: δ_s = (W/C_H)^{2/3} = 0.83, the input reaches −1.05.
    fn hertz_with_input() -> NonlinearKind {
        use crate::model::nonlinear::KnownInput;
        use num_complex::Complex64;
        NonlinearKind::Hertz {
            coefficient: 2.0,
            static_load: 1.5,
            input: KnownInput {
                harmonics: vec![
                    (1, Complex64::new(0.8, 0.2)),
                    (2, Complex64::new(0.1, -0.3)),
                ],
            },
        }
    }

    /// The analytic Jacobian of the Hertz element with a known input (the derivative with
    /// respect to the unknown coefficients only) against central differences of the AFT
    /// forces, on an orbit that lifts off. The law is C¹ with a jump of f″ at lift-off, so the
    /// differences err by O(h·f″-jump) at the one or two samples next to it: with h = 1e-7 and
    /// f″ ≤ 3·C_H/(4√δ) this stays below 1e-6 of the Jacobian's scale.
    #[test]
    fn hertz_jacobian_matches_finite_differences() {
        let e = element(hertz_with_input());
        let (h, n) = (4usize, 256usize);
        let nc = coefficient_count(h);
        let q: Vec<f64> = (0..nc)
            .map(|j| 0.05 * ((j * 3 + 1) % 4) as f64 - 0.07)
            .collect();
        let mut plan = AftPlan::new(h, n).unwrap();
        let mut f = vec![0.0; nc];
        let mut jac = vec![0.0; nc * nc];
        plan.element_forces(&e, &q, 1.3, &mut f, Some(&mut jac), None);
        // The orbit lifts off: some sample has δ_s + q + r ≤ 0.
        let (mut qs, mut lifted) = (vec![0.0; n], false);
        plan.to_time(&q, &mut qs);
        for (i, qi) in qs.iter().enumerate() {
            let tau = 2.0 * std::f64::consts::PI * i as f64 / n as f64;
            let r = e.kind.known_input().unwrap().at(tau).0;
            lifted |= crate::model::nonlinear::hertz_static_compression(2.0, 1.5) + qi + r <= 0.0;
        }
        assert!(lifted, "the test orbit must lift off");
        let step = 1e-7;
        let scale = jac.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        for b in 0..nc {
            let (mut qp, mut qm) = (q.clone(), q.clone());
            qp[b] += step;
            qm[b] -= step;
            let (mut fp, mut fm) = (vec![0.0; nc], vec![0.0; nc]);
            plan.element_forces(&e, &qp, 1.3, &mut fp, None, None);
            plan.element_forces(&e, &qm, 1.3, &mut fm, None, None);
            for a in 0..nc {
                let fd = (fp[a] - fm[a]) / (2.0 * step);
                assert!(
                    (jac[a * nc + b] - fd).abs() < 1e-6 * scale,
                    "J[{a},{b}] = {} vs {fd}",
                    jac[a * nc + b]
                );
            }
        }
    }

    #[test]
    fn too_few_samples_is_an_error() {
        assert!(matches!(
            AftPlan::new(4, 8),
            Err(AftError::TooFewSamples { min: 9, .. })
        ));
    }
}
