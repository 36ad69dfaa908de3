//! The wheel–rail contact law of a wheelset, as the validity flags and the contact element
//! see it.
//!
//! Upward positive. The contact compression of wheelset k is `δ_k = u_k + r_k − z_w,k`
//! (m): `u_k` the rail's displacement under it (zero on a rigid rail), `r_k` the irregularity
//! met there (delayed per wheelset, [`crate::model::excitation::ExcitationParams::irregularity`])
//! and `z_w,k` the wheelset's bounce. Every displacement of the model is dynamic, measured
//! from the static equilibrium, so `δ_k` is the dynamic compression; the contact carries the
//! static wheel load W (the axle load of the 2-D model, `(M_c/4 + M_b/2 + M_w + m_s) g`) at
//! `δ = 0`.
//!
//! - `hertz` (linearised): `F(δ) = W + k_H δ`, which turns negative (the wheel would pull the
//!   rail) once `δ < −W/k_H`.
//! - `hertz_nonlinear`: Hertz's law `F(δ) = C_H (δ_s + δ)^{3/2}` while `δ_s + δ > 0`, and
//!   `F = 0` once the wheel lifts off (`δ ≤ −δ_s`), with `δ_s = (W/C_H)^{2/3}` the static
//!   compression. Its tangent at the static load is the linear spring
//!   `k_H = dF/dδ(0) = 1.5 C_H δ_s^{1/2} = 1.5 C_H^{2/3} W^{1/3}`, which the linear model keeps
//!   ([`crate::model::nonlinear::NonlinearKind::Hertz`] carries the rest).
//! - no contact (`contact = "none"`): no law, no contact force.
//!
//! # The Hertz coefficient
//!
//! Zhai's fit for a worn-profile (LM) wheel on a rail gives the contact flexibility
//! `G = 4.57 R^{−0.149} × 10⁻⁸ m N^{−2/3}` (R the wheel's rolling radius in m), so that one
//! wheel obeys `δ = G P^{2/3}`, that is `P = G^{−3/2} δ^{3/2}`. The 2-D model stands a wheelset
//! on two rails with one compression, so the wheelset's coefficient is `C_H = 2 G^{−3/2}` and
//! its static load the axle load W (each wheel carries W/2); its tangent is then
//! `k_H = 1.5 C_H^{2/3} W^{1/3} = 2 · 1.5 (W/2)^{1/3} / G`, the value the `crh3` preset gives
//! as `contact_stiffness` (2.44e9 N/m for R = 0.46 m, rounded from 2.436e9).
//!
//! # References
//! - W. Zhai, *Vehicle–Track Coupled Dynamics: Theory and Applications*, Springer 2020, §2.4
//!   (the wheel–rail normal contact, G for the LM tread).

/// The total (static + dynamic) wheel–rail force of one wheelset as a function of its
/// dynamic compression.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ContactLaw {
    /// The linearised Hertz spring: `F = W + k_H δ` (N).
    Linear {
        /// k_H (N/m).
        stiffness: f64,
        /// W, the static wheel load of the wheelset (N).
        static_load: f64,
    },
    /// Hertz's law `F = C_H (δ_s + δ)₊^{3/2}` (N), zero on lift-off.
    Hertz {
        /// C_H of the wheelset (N/m^{3/2}, [`wheelset_coefficient`]).
        coefficient: f64,
        /// W, the static wheel load of the wheelset (N).
        static_load: f64,
    },
}

/// Zhai's contact flexibility `G = 4.57 R^{−0.149} × 10⁻⁸` (m N^{−2/3}) of one wheel of rolling
/// radius `radius` (m).
pub fn zhai_flexibility(radius: f64) -> f64 {
    4.57e-8 * radius.powf(-0.149)
}

/// The Hertz coefficient `C_H = 2 G^{−3/2}` (N/m^{3/2}) of a wheelset on two rails, each wheel
/// of radius `radius` (m) following Zhai's `δ = G P^{2/3}` ([`zhai_flexibility`]).
pub fn wheelset_coefficient(radius: f64) -> f64 {
    2.0 * zhai_flexibility(radius).powf(-1.5)
}

impl ContactLaw {
    /// The static wheel load W (N).
    pub fn static_load(&self) -> f64 {
        match *self {
            ContactLaw::Linear { static_load, .. } | ContactLaw::Hertz { static_load, .. } => {
                static_load
            }
        }
    }

    /// The tangent stiffness `dF/dδ` at the static load (N/m): `k_H` for both laws
    /// (`1.5 C_H^{2/3} W^{1/3}` for Hertz's).
    pub fn tangent(&self) -> f64 {
        match *self {
            ContactLaw::Linear { stiffness, .. } => stiffness,
            ContactLaw::Hertz {
                coefficient,
                static_load,
            } => crate::model::nonlinear::hertz_tangent(coefficient, static_load),
        }
    }

    /// True when the law itself models the lift-off (`F = 0` below [`ContactLaw::lift_off`]):
    /// a point that loses contact is then still an answer of the model, not an extrapolation.
    pub fn models_lift_off(&self) -> bool {
        matches!(self, ContactLaw::Hertz { .. })
    }

    /// The total contact force (N, positive in compression) at the dynamic compression `delta`
    /// (m).
    pub fn force(&self, delta: f64) -> f64 {
        match *self {
            ContactLaw::Linear {
                stiffness,
                static_load,
            } => static_load + stiffness * delta,
            ContactLaw::Hertz {
                coefficient,
                static_load,
            } => {
                let total =
                    crate::model::nonlinear::hertz_static_compression(coefficient, static_load)
                        + delta;
                if total > 0.0 {
                    coefficient * total * total.sqrt()
                } else {
                    0.0
                }
            }
        }
    }

    /// The dynamic compression (m) at which the force reaches zero: the wheel lifts off below
    /// it (`−W/k_H` for the linear law, whose force goes negative there; `−δ_s` for Hertz's,
    /// whose force stays zero there).
    pub fn lift_off(&self) -> f64 {
        match *self {
            ContactLaw::Linear {
                stiffness,
                static_load,
            } => -static_load / stiffness,
            ContactLaw::Hertz {
                coefficient,
                static_load,
            } => -crate::model::nonlinear::hertz_static_compression(coefficient, static_load),
        }
    }
}

/// The Fourier coefficients of the contact compression `δ = u + r − z_w` (m) from those of
/// the rail displacement `u` (all zero on a rigid rail), the irregularity `r` and the
/// wheelset's bounce `z_w`, all of the same length.
///
/// # Panics
/// If the lengths differ (a programming error).
pub fn compression(rail: &[f64], irregularity: &[f64], wheelset: &[f64]) -> Vec<f64> {
    assert_eq!(rail.len(), wheelset.len());
    assert_eq!(irregularity.len(), wheelset.len());
    rail.iter()
        .zip(irregularity)
        .zip(wheelset)
        .map(|((u, r), z)| u + r - z)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The preset's `contact_stiffness = 2.44e9` N/m is, within 1 %, the tangent of Zhai's law
    /// at R = 0.46 m under the crh3 axle load: W = (M_c/4 + M_b/2 + M_w + m_s) g with the
    /// preset's masses (44 000, 3 500, 1 800 kg and the spring mass m_s = 209.6 kg that
    /// `railvib` prints for it) is 144.8 kN, G = 5.131e-8 m N^{−2/3} and
    /// `2 · 1.5 (W/2)^{1/3}/G` (Zhai 2020, §2.4) gives 2.436e9 N/m by hand.
    #[expect(
        clippy::float_cmp,
        reason = "the clipped law returns the literal 0.0 on lift-off"
    )]
    #[test]
    fn zhai_tangent_is_the_preset_stiffness() {
        let w = (44_000.0 / 4.0 + 3_500.0 / 2.0 + 1_800.0 + 209.6) * 9.81;
        let law = ContactLaw::Hertz {
            coefficient: wheelset_coefficient(0.46),
            static_load: w,
        };
        let by_hand = 2.0 * 1.5 * (w / 2.0).cbrt() / zhai_flexibility(0.46);
        assert!((law.tangent() - by_hand).abs() < 1e-9 * by_hand);
        assert!(
            (law.tangent() - 2.44e9).abs() < 0.01 * 2.44e9,
            "{}",
            law.tangent()
        );
        // The force is W at δ = 0, zero at and below lift-off, and grows as δ^{3/2}.
        assert!((law.force(0.0) - w).abs() < 1e-9 * w);
        assert_eq!(law.force(law.lift_off()), 0.0);
        assert_eq!(law.force(2.0 * law.lift_off()), 0.0);
        let ds = -law.lift_off();
        assert!((law.force(ds) - w * 2f64.powf(1.5)).abs() < 1e-9 * w);
    }
}
