//! Local nonlinear elements. Each acts on one relative coordinate `q = bᵀx` (m) and its rate
//! `q̇ = bᵀẋ` (m/s), and returns a force `f(q, q̇)` (N) that acts as `−b f` on the structure,
//! together with its two derivatives, which the analytic Jacobian of the harmonic balance uses.

use crate::structure::system::SparseVector;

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
        }
    }

    /// Polynomial degree of `f` in `(q, q̇)`, or `None` for a non-smooth law. It sets the
    /// number of AFT samples at which the alternating scheme is exact: `(degree + 1)·H + 1`.
    pub fn degree(&self) -> Option<usize> {
        match self {
            NonlinearKind::Cubic { .. } | NonlinearKind::CubicDamper { .. } => Some(3),
            NonlinearKind::ViscousDamper { .. } => Some(1),
            NonlinearKind::Polynomial { coefficients } => Some(coefficients.len().max(1)),
            NonlinearKind::Stop { .. } => None,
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
        }
    }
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
