//! Local nonlinear elements. Each acts on one relative coordinate `q = bᵀx` (m) and its rate
//! `q̇ = bᵀẋ` (m/s), and returns a force `f(q, q̇)` (N) that acts as `−b f` on the structure,
//! together with its two derivatives, which the analytic Jacobian of the harmonic balance uses.
//!
//! An element may also see a known signal added to its coordinate ([`KnownInput`], the
//! wheel–rail irregularity of a [`NonlinearKind::Hertz`] contact): its law is then evaluated at
//! `q + r(τ)`, `q̇ + Ω r′(τ)` with `τ = Ωt` ([`NonlinearElement::evaluate_at`]), and its
//! derivatives are those of the law there, with respect to the unknown `q` and `q̇` only.

use crate::structure::system::SparseVector;
use num_complex::Complex64;

/// A known periodic signal added to an element's coordinate (m):
/// `r(τ) = Σ_k Re(R_k e^{ikτ})`, `τ = Ωt`, with complex amplitudes `R_k` in the crate's
/// convention (`R_k = r_{c,k} − i r_{s,k}`). Its time derivative is `Ω r′(τ)`. Harmonic 0 is
/// allowed (a constant offset).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct KnownInput {
    /// `(k, R_k)`: harmonic and complex amplitude (m).
    pub harmonics: Vec<(usize, Complex64)>,
}

impl KnownInput {
    /// `(r(τ), r′(τ) = dr/dτ)` (m, m per radian).
    #[inline]
    pub fn at(&self, tau: f64) -> (f64, f64) {
        let mut r = 0.0;
        let mut dr = 0.0;
        for &(k, a) in &self.harmonics {
            let kf = k as f64;
            let (s, c) = (kf * tau).sin_cos();
            // Re(a e^{ikτ}) = a.re cos kτ − a.im sin kτ.
            r += a.re * c - a.im * s;
            dr += -kf * (a.re * s + a.im * c);
        }
        (r, dr)
    }

    /// Highest harmonic of the signal (0 when empty).
    pub fn highest_harmonic(&self) -> usize {
        self.harmonics.iter().map(|(k, _)| *k).max().unwrap_or(0)
    }
}

/// Which side of a [`NonlinearKind::Stop`] is active.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StopSide {
    /// Contact for `q > gap` and for `q < −gap`.
    Both,
    /// Contact for `q > gap` only.
    Positive,
    /// Contact for `q < −gap` only.
    Negative,
}

/// The constitutive law of a nonlinear element.
#[derive(Debug, Clone, PartialEq)]
pub enum NonlinearKind {
    /// Cubic spring `f = k₃ q³` (N/m³). The paper's hardening primary spring.
    Cubic {
        /// Cubic stiffness k₃ (N/m³): K_p3 on each half of a dispersed spring, K_p3/8 on a
        /// static one.
        coefficient: f64,
    },
    /// Polynomial spring `f = Σ_{p=1}^{P} c_p q^p`; `coefficients[p−1] = c_p` (N/m^p).
    Polynomial {
        /// `[c_1, c_2, …]`, c_p in N/m^p; 1 to 12 entries from a configuration.
        coefficients: Vec<f64>,
    },
    /// Linear viscous damper `f = c q̇` (N·s/m).
    ViscousDamper {
        /// Damping coefficient c (N·s/m).
        coefficient: f64,
    },
    /// Cubic damper `f = c₃ q̇³` (N·s³/m³).
    CubicDamper {
        /// Cubic damping coefficient c₃ (N·s³/m³).
        coefficient: f64,
    },
    /// Piecewise-linear stop (bump stop) with clearance: `f = k (q − g)` for `q > g`,
    /// `f = k (q + g)` for `q < −g` and zero in between (k in N/m, g in m). The force is
    /// continuous but its slope jumps, so the AFT is not exact for any finite sample count.
    Stop {
        /// Contact stiffness k (N/m).
        stiffness: f64,
        /// Clearance g before contact (m, ≥ 0).
        gap: f64,
        /// Which side makes contact.
        side: StopSide,
    },
    /// The difference between Hertz's wheel–rail law and its tangent at the static load, on
    /// the dynamic contact compression `δ = q + r(τ)` (m, [`crate::model::contact`]):
    ///
    /// `f(δ) = F_H(δ) − W − k_H δ`, `F_H(δ) = C_H (δ_s + δ)^{3/2}` for `δ_s + δ > 0`, else 0,
    ///
    /// with `δ_s = (W/C_H)^{2/3}` the static compression and `k_H = 1.5 C_H^{2/3} W^{1/3}` the
    /// tangent, which the linear structure carries as a spring; so `f(0) = f′(0) = 0` and the
    /// element carries only the curvature and the lift-off. Its coordinate is `q = u − z_w`
    /// (rail minus wheel), so that `−b f` pushes the wheel up and the rail down. `f` and `f′`
    /// are continuous at lift-off (`F_H′ → 0`), `f″` is not: the AFT is not exact.
    Hertz {
        /// C_H of the wheelset (N/m^{3/2}).
        coefficient: f64,
        /// W, the static wheel load of the wheelset (N).
        static_load: f64,
        /// The irregularity `r(τ)` under this wheelset (m), added to `q`.
        input: KnownInput,
    },
}

impl NonlinearKind {
    /// `(f, ∂f/∂q, ∂f/∂q̇)` at one instant.
    #[inline]
    pub fn evaluate(&self, q: f64, qd: f64) -> (f64, f64, f64) {
        match self {
            NonlinearKind::Cubic { coefficient: k } => (k * q * q * q, 3.0 * k * q * q, 0.0),
            NonlinearKind::Polynomial { coefficients } => {
                // Horner for f and f'.
                let mut f = 0.0;
                let mut df = 0.0;
                for &c in coefficients.iter().rev() {
                    df = df * q + f;
                    f = f * q + c;
                }
                // f so far is Σ c_p q^{p−1}; multiply by q.
                (f * q, df * q + f, 0.0)
            }
            NonlinearKind::ViscousDamper { coefficient: c } => (c * qd, 0.0, *c),
            NonlinearKind::CubicDamper { coefficient: c } => {
                (c * qd * qd * qd, 0.0, 3.0 * c * qd * qd)
            }
            NonlinearKind::Stop {
                stiffness: k,
                gap: g,
                side,
            } => {
                let pos = matches!(side, StopSide::Both | StopSide::Positive);
                let neg = matches!(side, StopSide::Both | StopSide::Negative);
                if pos && q > *g {
                    (k * (q - g), *k, 0.0)
                } else if neg && q < -g {
                    (k * (q + g), *k, 0.0)
                } else {
                    (0.0, 0.0, 0.0)
                }
            }
            NonlinearKind::Hertz {
                coefficient,
                static_load,
                ..
            } => {
                let (f, df) = hertz_difference(*coefficient, *static_load, q);
                (f, df, 0.0)
            }
        }
    }

    /// The known signal this kind adds to its coordinate, if any.
    pub fn known_input(&self) -> Option<&KnownInput> {
        match self {
            NonlinearKind::Hertz { input, .. } => Some(input),
            _ => None,
        }
    }

    /// Polynomial degree of `f` in `(q, q̇)`, or `None` for a non-smooth law. It sets the
    /// number of AFT samples at which the alternating scheme is exact: `(degree + 1)·H + 1`.
    pub fn degree(&self) -> Option<usize> {
        match self {
            NonlinearKind::Cubic { .. } | NonlinearKind::CubicDamper { .. } => Some(3),
            NonlinearKind::ViscousDamper { .. } => Some(1),
            NonlinearKind::Polynomial { coefficients } => Some(coefficients.len().max(1)),
            NonlinearKind::Stop { .. } | NonlinearKind::Hertz { .. } => None,
        }
    }

    /// True when the force depends on `q̇` (the dampers).
    pub fn depends_on_velocity(&self) -> bool {
        matches!(
            self,
            NonlinearKind::ViscousDamper { .. } | NonlinearKind::CubicDamper { .. }
        )
    }

    /// Short name of the kind, as used in configuration files.
    pub fn name(&self) -> &'static str {
        match self {
            NonlinearKind::Cubic { .. } => "cubic",
            NonlinearKind::Polynomial { .. } => "polynomial",
            NonlinearKind::ViscousDamper { .. } => "viscous",
            NonlinearKind::CubicDamper { .. } => "cubic_damper",
            NonlinearKind::Stop { .. } => "stop",
            NonlinearKind::Hertz { .. } => "hertz",
        }
    }
}

/// The static compression `δ_s = (W/C_H)^{2/3}` (m) of Hertz's law `F = C_H δ^{3/2}` under the
/// load `W` (N), `C_H` in N/m^{3/2}.
pub fn hertz_static_compression(coefficient: f64, static_load: f64) -> f64 {
    (static_load / coefficient).powf(2.0 / 3.0)
}

/// The tangent `k_H = dF/dδ = 1.5 C_H δ_s^{1/2} = 1.5 C_H^{2/3} W^{1/3}` (N/m) of Hertz's law at
/// the static load `W` (N).
pub fn hertz_tangent(coefficient: f64, static_load: f64) -> f64 {
    1.5 * coefficient.powf(2.0 / 3.0) * static_load.cbrt()
}

/// `(f, df/dδ)` of [`NonlinearKind::Hertz`] at the dynamic compression `δ` (m):
/// `f = C_H (δ_s + δ)₊^{3/2} − W − k_H δ` (N), `f′ = 1.5 C_H (δ_s + δ)₊^{1/2} − k_H` (N/m).
#[inline]
pub fn hertz_difference(coefficient: f64, static_load: f64, delta: f64) -> (f64, f64) {
    let ds = hertz_static_compression(coefficient, static_load);
    let kh = 1.5 * coefficient * ds.sqrt();
    let total = ds + delta;
    let (fh, dfh) = if total > 0.0 {
        let r = total.sqrt();
        (coefficient * total * r, 1.5 * coefficient * r)
    } else {
        (0.0, 0.0)
    };
    (fh - static_load - kh * delta, dfh - kh)
}

/// A nonlinear element: a law acting on `q = bᵀx`.
#[derive(Debug, Clone, PartialEq)]
pub struct NonlinearElement {
    /// Label used in messages and output.
    pub name: String,
    /// The constitutive law.
    pub kind: NonlinearKind,
    /// The weight vector `b`.
    pub weights: SparseVector,
}

impl NonlinearElement {
    /// `(f, ∂f/∂q, ∂f/∂q̇)` at the phase `τ = Ωt` (rad) of the fundamental `omega` (rad/s):
    /// the law at `q + r(τ)`, `q̇ + Ω r′(τ)` when the kind has a [`KnownInput`] `r`, else at
    /// `(q, q̇)`. The derivatives are with respect to the unknown `q` and `q̇`.
    #[inline]
    pub fn evaluate_at(&self, q: f64, qd: f64, tau: f64, omega: f64) -> (f64, f64, f64) {
        match self.kind.known_input() {
            Some(input) => {
                let (r, dr) = input.at(tau);
                self.kind.evaluate(q + r, qd + omega * dr)
            }
            None => self.kind.evaluate(q, qd),
        }
    }

    /// Evaluates the law at `n` samples: `f[i]`, `df_dq[i]`, `df_dqd[i]` from `q[i]`, `qd[i]`.
    pub fn evaluate_samples(
        &self,
        q: &[f64],
        qd: &[f64],
        f: &mut [f64],
        df_dq: &mut [f64],
        df_dqd: &mut [f64],
    ) {
        for i in 0..q.len() {
            let (a, b, c) = self.kind.evaluate(q[i], qd[i]);
            f[i] = a;
            df_dq[i] = b;
            df_dqd[i] = c;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every kind's derivatives against central differences, at points away from the kinks.
    #[test]
    fn derivatives_match_finite_differences() {
        let kinds = [
            NonlinearKind::Cubic { coefficient: 2.5 },
            NonlinearKind::Polynomial {
                coefficients: vec![1.0, -0.7, 0.3, 0.05],
            },
            NonlinearKind::ViscousDamper { coefficient: 0.4 },
            NonlinearKind::CubicDamper { coefficient: 1.3 },
            NonlinearKind::Stop {
                stiffness: 10.0,
                gap: 0.2,
                side: StopSide::Both,
            },
            // δ_s = (W/C)^{2/3} = 0.72; every test point has δ_s + q > 0.
            NonlinearKind::Hertz {
                coefficient: 3.0,
                static_load: 1.8,
                input: KnownInput::default(),
            },
        ];
        let h = 1e-6;
        for kind in &kinds {
            for &(q, qd) in &[(0.7, -0.3), (-0.9, 1.1), (0.05, 0.4)] {
                let (_, dq, dqd) = kind.evaluate(q, qd);
                let fq = (kind.evaluate(q + h, qd).0 - kind.evaluate(q - h, qd).0) / (2.0 * h);
                let fqd = (kind.evaluate(q, qd + h).0 - kind.evaluate(q, qd - h).0) / (2.0 * h);
                // Central differences of polynomials of degree ≤ 4 err by O(h²·f''') ~ 1e-11.
                assert!((dq - fq).abs() < 1e-8, "{} dq {dq} vs {fq}", kind.name());
                assert!(
                    (dqd - fqd).abs() < 1e-8,
                    "{} dqd {dqd} vs {fqd}",
                    kind.name()
                );
            }
        }
    }

    #[expect(
        clippy::float_cmp,
        reason = "small integers: the element law is exact in floating point here"
    )]
    #[test]
    fn polynomial_values() {
        let k = NonlinearKind::Polynomial {
            coefficients: vec![2.0, 0.0, 3.0],
        };
        let (f, df, _) = k.evaluate(2.0, 0.0);
        assert_eq!(f, 2.0 * 2.0 + 3.0 * 8.0);
        assert_eq!(df, 2.0 + 9.0 * 4.0);
    }

    /// The Hertz difference vanishes with its slope at the static load, equals −W − k_H δ on
    /// lift-off (F_H = 0), and adds to W + k_H δ to give C_H (δ_s + δ)^{3/2} (Hertz's law).
    #[test]
    fn hertz_difference_is_the_law_minus_its_tangent() {
        let (c, w) = (8.6e10, 7.0e4);
        let ds = hertz_static_compression(c, w);
        let kh = hertz_tangent(c, w);
        // k_H = 1.5 C_H δ_s^{1/2} and W = C_H δ_s^{3/2}, the two forms of the tangent.
        assert!((kh - 1.5 * c * ds.sqrt()).abs() < 1e-12 * kh);
        assert!((c * ds.powf(1.5) - w).abs() < 1e-9 * w);
        let (f0, d0) = hertz_difference(c, w, 0.0);
        assert!(f0.abs() < 1e-9 * w && d0.abs() < 1e-9 * kh, "{f0} {d0}");
        for &delta in &[0.3 * ds, -0.5 * ds, 2.0 * ds] {
            let (f, _) = hertz_difference(c, w, delta);
            let law = c * (ds + delta).powf(1.5);
            assert!((f + w + kh * delta - law).abs() < 1e-9 * w, "δ = {delta}");
        }
        let (f, df) = hertz_difference(c, w, -1.5 * ds);
        assert!((f - (-w + kh * 1.5 * ds)).abs() < 1e-9 * w);
        assert!((df + kh).abs() < 1e-12 * kh);
    }

    /// The known input shifts the coordinate: `evaluate_at(q, τ) = evaluate(q + r(τ))`, with
    /// r(τ) = Re(R e^{iτ}) written out by hand for R = 0.3 − 0.4i.
    #[test]
    fn known_input_shifts_the_coordinate() {
        let input = KnownInput {
            harmonics: vec![(1, Complex64::new(0.3, -0.4))],
        };
        let e = NonlinearElement {
            name: "contact".into(),
            kind: NonlinearKind::Hertz {
                coefficient: 3.0,
                static_load: 1.8,
                input,
            },
            weights: SparseVector::unit(1, 0),
        };
        let tau: f64 = 0.7;
        let r = 0.3 * tau.cos() + 0.4 * tau.sin();
        let dr = -0.3 * tau.sin() + 0.4 * tau.cos();
        let (rr, dd) = e.kind.known_input().unwrap().at(tau);
        assert!((rr - r).abs() < 1e-15 && (dd - dr).abs() < 1e-15);
        assert_eq!(
            e.evaluate_at(0.1, 0.0, tau, 2.0),
            e.kind.evaluate(0.1 + r, 0.0)
        );
    }

    #[test]
    fn one_sided_stop() {
        let k = NonlinearKind::Stop {
            stiffness: 4.0,
            gap: 0.5,
            side: StopSide::Positive,
        };
        assert_eq!(k.evaluate(1.0, 0.0), (2.0, 4.0, 0.0));
        assert_eq!(k.evaluate(-1.0, 0.0), (0.0, 0.0, 0.0));
    }
}
