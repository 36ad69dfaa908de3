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
    /// Regularised Coulomb friction `f = μN tanh(q̇/ε)` (μN in N, ε in m/s): the force tends
    /// to `μN sign(q̇)` as `ε → 0`. `∂f/∂q̇ = (μN/ε)(1 − tanh²(q̇/ε))`. Smooth but not a
    /// polynomial, so the AFT converges fast in N without being exact.
    TanhFriction {
        /// Friction limit force μN (N, > 0).
        limit_force: f64,
        /// Regularising velocity ε (m/s, > 0).
        epsilon: f64,
    },
    /// One-sided spring beyond a signed gap: `f = k (q − g)` for `q > g` (`side` positive) or
    /// for `q < g` (`side` negative), zero otherwise (k in N/m, g in m, any sign: a negative
    /// gap on the positive side is a contact preloaded by `k|g|` at `q = 0`). NLvib's
    /// `unilateralSpring` is the positive side. A kink in the slope, as for the stop.
    UnilateralSpring {
        /// Contact stiffness k (N/m, > 0).
        stiffness: f64,
        /// Position g of the contact (m).
        gap: f64,
        /// `Positive` or `Negative` ([`StopSide::Both`] is the [`NonlinearKind::Stop`]).
        side: StopSide,
    },
    /// Hydraulic damper with a blow-off knee, continuous and piecewise linear in `q̇`:
    /// `f = c₁ q̇` for `|q̇| ≤ v_k`, `f = sign(q̇)(c₁ v_k + c₂ (|q̇| − v_k))` above
    /// (c in N·s/m, v_k in m/s). `∂f/∂q̇` is c₁ or c₂; a kink at `|q̇| = v_k`.
    HydraulicDamper {
        /// Damping c₁ below the knee (N·s/m, > 0).
        damping_low: f64,
        /// Damping c₂ above the knee, after the blow-off valve opens (N·s/m, ≥ 0).
        damping_high: f64,
        /// Knee velocity v_k (m/s, > 0).
        knee_velocity: f64,
    },
    /// Jenkins element (elastic dry friction): a spring k_t in series with a Coulomb slider of
    /// limit force μN. Its force depends on the history: while the slider sticks,
    /// `ḟ = k_t q̇`; it slips, with `|f| = μN`, when the spring force would exceed the limit.
    /// The harmonic balance marches it over the period (`crate::harmonic::hysteretic`);
    /// [`NonlinearKind::evaluate`] gives only its virgin curve (monotonic loading from an
    /// unstressed slider at `q = 0`), and the stages that evaluate laws one instant at a time
    /// (time integration, Floquet multipliers) refuse it with
    /// [`HystereticUnsupported`].
    ElasticFriction {
        /// Tangential stiffness k_t of the spring (N/m, > 0).
        stiffness: f64,
        /// Slip limit force μN of the slider (N, > 0).
        limit_force: f64,
    },
    /// Hydraulic damper (the blow-off law of [`NonlinearKind::HydraulicDamper`] on its stroke
    /// `d`) in series with a rubber stiffness k_s: `f = k_s (q − d) = g(ḋ)`, so the force is an
    /// internal state, `ḟ = k_s (q̇ − g⁻¹(f))`. The harmonic balance solves its periodic
    /// internal equation on the AFT grid (`crate::harmonic::maxwell`);
    /// [`NonlinearKind::evaluate`] gives the limit of a rigid rubber, `g(q̇)`, and the stages
    /// that evaluate laws one instant at a time refuse it with [`HystereticUnsupported`].
    SeriesHydraulicDamper {
        /// Damping c₁ below the knee (N·s/m, > 0).
        damping_low: f64,
        /// Damping c₂ above the knee (N·s/m, > 0: the stroke rate must follow from the force).
        damping_high: f64,
        /// Knee velocity v_k (m/s, > 0).
        knee_velocity: f64,
        /// Series (rubber bushing) stiffness k_s (N/m, > 0).
        series_stiffness: f64,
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

/// A stage that evaluates the element laws one instant at a time was given a hysteretic
/// element, whose force needs the history of the slider.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "{stage} cannot take the element `{element}` ({kind}): its force depends on an internal \
     state (a slider's position or a damper's stroke), which {stage} does not carry"
)]
pub struct HystereticUnsupported {
    /// The stage that refuses (`the time integration of verify`).
    pub stage: &'static str,
    /// The name of the first element with an internal state.
    pub element: String,
    /// Its kind (`elastic_dry_friction`, `hydraulic_damper`).
    pub kind: &'static str,
}

/// `Err` naming the first hysteretic element of `elements`, for a stage that cannot march it.
pub fn refuse_hysteresis(
    elements: &[NonlinearElement],
    stage: &'static str,
) -> Result<(), HystereticUnsupported> {
    match elements.iter().find(|e| e.kind.is_hysteretic()) {
        Some(e) => Err(HystereticUnsupported {
            stage,
            element: e.name.clone(),
            kind: e.kind.name(),
        }),
        None => Ok(()),
    }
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
            NonlinearKind::TanhFriction {
                limit_force: mu_n,
                epsilon: eps,
            } => {
                let t = (qd / eps).tanh();
                (mu_n * t, 0.0, mu_n / eps * (1.0 - t * t))
            }
            NonlinearKind::UnilateralSpring {
                stiffness: k,
                gap: g,
                side,
            } => {
                let contact = match side {
                    StopSide::Negative => q < *g,
                    StopSide::Positive | StopSide::Both => q > *g,
                };
                if contact {
                    (k * (q - g), *k, 0.0)
                } else {
                    (0.0, 0.0, 0.0)
                }
            }
            NonlinearKind::HydraulicDamper {
                damping_low: c1,
                damping_high: c2,
                knee_velocity: vk,
            }
            | NonlinearKind::SeriesHydraulicDamper {
                damping_low: c1,
                damping_high: c2,
                knee_velocity: vk,
                ..
            } => {
                if qd.abs() <= *vk {
                    (c1 * qd, 0.0, *c1)
                } else {
                    let f = c1 * vk + c2 * (qd.abs() - vk);
                    (f.copysign(qd), 0.0, *c2)
                }
            }
            NonlinearKind::ElasticFriction {
                stiffness: k,
                limit_force: mu_n,
            } => {
                let f = k * q;
                if f.abs() < *mu_n {
                    (f, *k, 0.0)
                } else {
                    (mu_n.copysign(f), 0.0, 0.0)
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
            NonlinearKind::Stop { .. }
            | NonlinearKind::TanhFriction { .. }
            | NonlinearKind::UnilateralSpring { .. }
            | NonlinearKind::HydraulicDamper { .. }
            | NonlinearKind::ElasticFriction { .. }
            | NonlinearKind::SeriesHydraulicDamper { .. }
            | NonlinearKind::Hertz { .. } => None,
        }
    }

    /// True when the force depends on `q̇` (the dampers).
    pub fn depends_on_velocity(&self) -> bool {
        matches!(
            self,
            NonlinearKind::ViscousDamper { .. }
                | NonlinearKind::CubicDamper { .. }
                | NonlinearKind::TanhFriction { .. }
                | NonlinearKind::HydraulicDamper { .. }
                | NonlinearKind::SeriesHydraulicDamper { .. }
        )
    }

    /// True for a law whose force depends on an internal state (the Jenkins element, the
    /// damper with series rubber), which the AFT solves over the period instead of
    /// evaluating sample by sample.
    pub fn is_hysteretic(&self) -> bool {
        matches!(
            self,
            NonlinearKind::ElasticFriction { .. } | NonlinearKind::SeriesHydraulicDamper { .. }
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
            NonlinearKind::TanhFriction { .. } => "tanh_dry_friction",
            NonlinearKind::UnilateralSpring { .. } => "unilateral_spring",
            NonlinearKind::HydraulicDamper { .. } | NonlinearKind::SeriesHydraulicDamper { .. } => {
                "hydraulic_damper"
            }
            NonlinearKind::ElasticFriction { .. } => "elastic_dry_friction",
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
            NonlinearKind::TanhFriction {
                limit_force: 2.0,
                epsilon: 0.5,
            },
            NonlinearKind::UnilateralSpring {
                stiffness: 7.0,
                gap: -0.1,
                side: StopSide::Positive,
            },
            NonlinearKind::UnilateralSpring {
                stiffness: 7.0,
                gap: 0.1,
                side: StopSide::Negative,
            },
            NonlinearKind::HydraulicDamper {
                damping_low: 3.0,
                damping_high: 0.5,
                knee_velocity: 0.35,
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
                // Central differences err by O(h²·f'''/6): ≤ 1e-11 for these laws (tanh: μN/ε³ = 16).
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

    /// The hydraulic law is continuous at the knee and odd; the unilateral spring with a
    /// negative gap pushes with `k|g|` at `q = 0` (its preload).
    #[test]
    fn hydraulic_knee_and_unilateral_preload() {
        let d = NonlinearKind::HydraulicDamper {
            damping_low: 3.0,
            damping_high: 0.5,
            knee_velocity: 0.2,
        };
        for v in [0.2, -0.2] {
            let below = d.evaluate(0.0, v * (1.0 - 1e-12)).0;
            let above = d.evaluate(0.0, v * (1.0 + 1e-12)).0;
            assert!((below - above).abs() < 1e-10 && (below - 3.0 * v).abs() < 1e-10);
        }
        let (f, _, _) = d.evaluate(0.0, -1.2);
        // f = −(c₁ v_k + c₂ (1.2 − v_k)) = −(0.6 + 0.5).
        assert!((f + 1.1).abs() < 1e-12);
        let u = NonlinearKind::UnilateralSpring {
            stiffness: 4.0,
            gap: -0.25,
            side: StopSide::Positive,
        };
        assert!((u.evaluate(0.0, 0.0).0 - 1.0).abs() < 1e-15);
        assert_eq!(u.evaluate(-0.3, 0.0), (0.0, 0.0, 0.0));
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
