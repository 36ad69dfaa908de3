//! The track under the wheels, as a receptance at the wheel–rail contacts.
//!
//! Conventions (those of the whole crate): upward positive, time factor `e^{iωt}`. `F_j` is the
//! contact force of wheelset `j`, up on the wheels and down on the rails; the rail displacement
//! under wheelset `i` is
//!
//! ```text
//! z_rail,i(ω) = − Σ_j A_ij(ω) F_j(ω)
//! ```
//!
//! so that a receptance with damping has `Im A < 0`, as any passive receptance in this
//! convention. `A` is per wheelset: in the vertical plane model a wheelset stands on two rails,
//! each carrying `F/2`, so `A = α / 2` with `α` the receptance of one rail under one wheel.
//!
//! [`ContinuousRail`] is the Euler–Bernoulli rail on a continuous viscoelastic layer over a
//! rigid base (the pads smeared over their spacing), whose point and transfer receptances have
//! the closed form (Timoshenko; Thompson, *Railway Noise and Vibration*, 2009, §3.3)
//!
//! ```text
//! α(x, ω) = e^{−β|x|} (cos β|x| + sin β|x|) / (8 EI β³),   β⁴ = (k_f + iωc_f − m ω²) / (4 EI)
//! ```
//!
//! with `k_f = k_pad / d`, `c_f = c_pad / d` (per metre of rail, `d` the pad spacing) and `β`
//! the principal fourth root, `|arg β| ≤ π/4`, the root whose waves decay away from the load.

pub mod cache;
pub mod coupling;
pub mod discrete;
pub mod finite;
pub mod params;
pub mod quadrature;
pub mod wavenumber;

pub use coupling::{CouplingError, FlexibleTrackUnsupported, TrackCoupling};
pub use params::{
    BallastParams, Beam, Foundation, PadParams, RailParams, SlabParams, Support, TrackParams,
};

use faer::Mat;
use num_complex::Complex64;

/// Name of the output that is the rail displacement under wheel `j` (1-based), upward
/// positive (m), which [`crate::model::Model::couple_track`] adds: `rail_j`.
pub fn rail_output_name(j: usize) -> String {
    format!("rail_{j}")
}

/// A model of the track that gives the receptance matrix between wheel contacts.
pub trait TrackReceptance: std::fmt::Debug + Send + Sync {
    /// `A(ω)` (m/N) between the contacts at `positions` (m along the track; any order, any
    /// origin): `A[(i, j)]` is the rail displacement under contact `i` (downward positive)
    /// per newton of contact force at `j`, for a wheelset on two rails. `omega` (rad/s) may be
    /// complex, for the exponents of the stability analysis (`ω → ω − iλ`).
    fn matrix(&self, omega: Complex64, positions: &[f64]) -> Mat<Complex64>;

    /// `dA/dω` (m/N per rad/s) at `omega`, same layout as [`TrackReceptance::matrix`]: the
    /// continuation's tangent needs the derivative of the condensed receptance in Ω.
    fn derivative(&self, omega: Complex64, positions: &[f64]) -> Mat<Complex64>;

    /// `(A(ω), dA/dω)` together, as [`TrackReceptance::matrix`] and
    /// [`TrackReceptance::derivative`] give them; models that compute both from one
    /// quadrature or one factorisation override it to do so once.
    fn matrix_and_derivative(
        &self,
        omega: Complex64,
        positions: &[f64],
    ) -> (Mat<Complex64>, Mat<Complex64>) {
        (
            self.matrix(omega, positions),
            self.derivative(omega, positions),
        )
    }
}

/// An Euler–Bernoulli rail on a continuous viscoelastic layer over a rigid base.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContinuousRail {
    /// Bending stiffness EI of one rail (N·m²).
    pub bending_stiffness: f64,
    /// Mass per length of one rail (kg/m).
    pub mass_per_length: f64,
    /// Layer stiffness per metre of rail, `k_pad / spacing` (N/m²).
    pub foundation_stiffness: f64,
    /// Layer damping per metre of rail, `c_pad / spacing` (N·s/m²).
    pub foundation_damping: f64,
}

impl ContinuousRail {
    /// The wavenumber `β` (1/m) at `omega`: the principal fourth root of
    /// `(k_f + iωc_f − mω²)/(4EI)`, the root with `|arg β| ≤ π/4`.
    pub fn wavenumber(&self, omega: Complex64) -> Complex64 {
        let i = Complex64::i();
        let beta4 = (self.foundation_stiffness + i * omega * self.foundation_damping
            - self.mass_per_length * omega * omega)
            / (4.0 * self.bending_stiffness);
        beta4.powf(0.25)
    }

    /// The receptance of one rail at distance `x` (m) from a unit force on it (m/N).
    pub fn rail_receptance(&self, omega: Complex64, x: f64) -> Complex64 {
        let beta = self.wavenumber(omega);
        let bx = beta * x.abs();
        (-bx).exp() * (bx.cos() + bx.sin()) / (8.0 * self.bending_stiffness * beta.powi(3))
    }

    /// `∂α/∂ω` at distance `x` (m/N per rad/s). With `u = β|x|`,
    /// `∂α/∂β = −2|x| e^{−u} sin u / (8EIβ³) − 3α/β` and
    /// `∂β/∂ω = (i c_f − 2mω) / (16 EI β³)`.
    pub fn rail_receptance_derivative(&self, omega: Complex64, x: f64) -> Complex64 {
        let beta = self.wavenumber(omega);
        let beta3 = beta.powi(3);
        let bx = beta * x.abs();
        let alpha = (-bx).exp() * (bx.cos() + bx.sin()) / (8.0 * self.bending_stiffness * beta3);
        let dalpha_dbeta = -2.0 * x.abs() * (-bx).exp() * bx.sin()
            / (8.0 * self.bending_stiffness * beta3)
            - 3.0 * alpha / beta;
        let dbeta_domega = (Complex64::i() * self.foundation_damping
            - 2.0 * self.mass_per_length * omega)
            / (16.0 * self.bending_stiffness * beta3);
        dalpha_dbeta * dbeta_domega
    }
}

impl TrackReceptance for ContinuousRail {
    fn matrix(&self, omega: Complex64, positions: &[f64]) -> Mat<Complex64> {
        let n = positions.len();
        Mat::from_fn(n, n, |i, j| {
            0.5 * self.rail_receptance(omega, positions[i] - positions[j])
        })
    }

    fn derivative(&self, omega: Complex64, positions: &[f64]) -> Mat<Complex64> {
        let n = positions.len();
        Mat::from_fn(n, n, |i, j| {
            0.5 * self.rail_receptance_derivative(omega, positions[i] - positions[j])
        })
    }
}

/// The track model that `p` describes: the wavenumber integral ([`wavenumber::LayeredTrack`])
/// for `support = "continuous"`, the finite model ([`discrete::DiscreteTrack`], averaged over
/// the bay) for `support = "discrete"`. `speed` (m/s) is the running speed, used by the
/// continuous model when `p.moving` (the discrete model is stationary).
pub fn build(p: &TrackParams, speed: f64) -> Box<dyn TrackReceptance> {
    use wavenumber::{Layer, RailBeam};
    let r = &p.rail;
    let rail = match r.beam {
        Beam::EulerBernoulli => RailBeam::EulerBernoulli {
            bending_stiffness: r.bending_stiffness,
            mass_per_length: r.mass_per_length,
        },
        Beam::Timoshenko => RailBeam::Timoshenko {
            bending_stiffness: r.bending_stiffness,
            mass_per_length: r.mass_per_length,
            shear_stiffness: r.shear_stiffness,
            rotary_inertia: r.rotary_inertia,
        },
    };
    let d = p.pad.spacing;
    let slab = p.slab.clone().unwrap_or_default();
    let ballast = p.ballast.clone().unwrap_or_default();
    match p.support {
        Support::Continuous => Box::new(wavenumber::LayeredTrack {
            rail,
            pad_stiffness: p.pad.stiffness / d,
            pad_damping: p.pad.damping / d,
            layer: match p.foundation {
                Foundation::Rigid => Layer::Rigid,
                Foundation::Slab => Layer::Slab {
                    mass_per_length: slab.mass_per_length,
                    bending_stiffness: slab.bending_stiffness,
                    stiffness: slab.stiffness,
                    damping: slab.damping,
                },
                Foundation::Ballast => Layer::Ballast {
                    mass_per_length: ballast.sleeper_mass / d,
                    stiffness: ballast.stiffness / d,
                    damping: ballast.damping / d,
                },
            },
            speed: if p.moving { speed } else { 0.0 },
        }),
        Support::Discrete => Box::new(discrete::DiscreteTrack {
            rail,
            pad_stiffness: p.pad.stiffness,
            pad_damping: p.pad.damping,
            spacing: d,
            foundation: match p.foundation {
                Foundation::Rigid => discrete::SeatFoundation::Rigid,
                Foundation::Slab => discrete::SeatFoundation::Slab {
                    mass_per_length: slab.mass_per_length,
                    bending_stiffness: slab.bending_stiffness,
                    stiffness: slab.stiffness,
                    damping: slab.damping,
                },
                Foundation::Ballast => discrete::SeatFoundation::Ballast {
                    sleeper_mass: ballast.sleeper_mass,
                    stiffness: ballast.stiffness,
                    damping: ballast.damping,
                },
            },
            position: discrete::BayPosition::Average,
            margin: discrete::MARGIN,
            elements_per_bay: discrete::ELEMENTS_PER_BAY,
        }),
    }
}

/// The static stiffness of the track under one wheelset, `1/A(0)` (N/m; two rails).
pub fn static_stiffness(track: &dyn TrackReceptance) -> f64 {
    1.0 / track.matrix(Complex64::new(0.0, 0.0), &[0.0])[(0, 0)].re
}

/// The P2 resonance of a wheelset of mass `mass` (kg) on its contact spring `contact` (N/m)
/// on the track, two ways (Hz).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct P2 {
    /// The two-mass formula: the wheelset on the contact spring on the track's effective mass
    /// `m_t` on its static stiffness `k_t` (both from the point receptance at low frequency,
    /// `1/A(ω) ≈ k_t − m_t ω²`); P2 is the lower root of
    /// `M m_t ω⁴ − (k_H (M + m_t) + k_t M) ω² + k_H k_t = 0`.
    pub two_mass_hz: f64,
    /// The frequency where the real part of the wheelset's total dynamic stiffness vanishes,
    /// `Re[1/(1/k_H + A₁₁(ω))] = M ω²`, with the full point receptance; `None` without such
    /// a root in 1–500 Hz.
    pub receptance_hz: Option<f64>,
    /// The track's effective mass m_t (kg).
    pub track_mass: f64,
    /// The track's static stiffness k_t (N/m).
    pub track_stiffness: f64,
}

/// The P2 frequency of a wheelset of `mass` (kg) on the contact spring `contact` (N/m) on
/// `track`, by the two-mass formula and from the point receptance (the root searched in
/// 1–500 Hz, 1 Hz steps, then bisected to 1e-6 Hz).
pub fn p2_frequency(track: &dyn TrackReceptance, mass: f64, contact: f64) -> P2 {
    let two_pi = 2.0 * std::f64::consts::PI;
    let kt = static_stiffness(track);
    let w1 = two_pi * 2.0;
    let z1 = 1.0 / track.matrix(Complex64::new(w1, 0.0), &[0.0])[(0, 0)];
    let mt = ((kt - z1.re) / (w1 * w1)).max(0.0);
    let b = contact * (mass + mt) + kt * mass;
    let two_mass = if mt > 0.0 {
        let disc = (b * b - 4.0 * mass * mt * contact * kt).sqrt();
        ((b - disc) / (2.0 * mass * mt)).sqrt()
    } else {
        (contact * kt / b).sqrt()
    };
    let g = |f: f64| {
        let w = two_pi * f;
        let a = track.matrix(Complex64::new(w, 0.0), &[0.0])[(0, 0)];
        (1.0 / (1.0 / contact + a)).re - mass * w * w
    };
    let mut root = None;
    let mut prev = (1.0, g(1.0));
    for f in 2..=500 {
        let cur = (f as f64, g(f as f64));
        if prev.1 > 0.0 && cur.1 <= 0.0 {
            let (mut lo, mut hi) = (prev.0, cur.0);
            while hi - lo > 1e-6 {
                let mid = 0.5 * (lo + hi);
                if g(mid) > 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            root = Some(0.5 * (lo + hi));
            break;
        }
        prev = cur;
    }
    P2 {
        two_mass_hz: two_mass / two_pi,
        receptance_hz: root,
        track_mass: mt,
        track_stiffness: kt,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A UIC60-class rail (EI = 6.4 MN·m², 60 kg/m) on pads of 60 MN/m every 0.65 m.
    fn rail() -> ContinuousRail {
        ContinuousRail {
            bending_stiffness: 6.4e6,
            mass_per_length: 60.0,
            foundation_stiffness: 60e6 / 0.65,
            foundation_damping: 30e3 / 0.65,
        }
    }

    /// At ω = 0 the point receptance of a beam on a Winkler foundation is β/(2k_f) (Hetényi,
    /// *Beams on Elastic Foundation*, 1946, eq. 11), and the pair per wheelset halves it.
    #[test]
    fn static_point_receptance_is_hetenyis() {
        let r = rail();
        let beta = (r.foundation_stiffness / (4.0 * r.bending_stiffness)).powf(0.25);
        let a = r.matrix(Complex64::new(0.0, 0.0), &[0.0]);
        let expected = beta / (2.0 * r.foundation_stiffness) / 2.0;
        assert!((a[(0, 0)].re - expected).abs() < 1e-12 * expected);
        assert!(a[(0, 0)].im.abs() < 1e-12 * expected);
    }

    /// The analytic derivative against a central difference, for the point and the transfer
    /// receptances 2.5 m and 17.5 m away, at real and complex frequencies. The difference has
    /// a truncation error of order h² |A'''| and a rounding error of order ε|A|/h; with
    /// h = 1e-4·|ω| both lie below 1e-6 of |A'| here.
    #[test]
    fn derivative_is_the_difference_quotient() {
        let r = rail();
        let positions = [0.0, 2.5, 17.5];
        for omega in [
            Complex64::new(2.0 * std::f64::consts::PI * 5.0, 0.0),
            Complex64::new(2.0 * std::f64::consts::PI * 60.0, 0.0),
            Complex64::new(2.0 * std::f64::consts::PI * 300.0, -40.0),
        ] {
            let h = 1e-4 * omega.norm();
            let d = r.derivative(omega, &positions);
            let plus = r.matrix(omega + h, &positions);
            let minus = r.matrix(omega - h, &positions);
            for i in 0..3 {
                for j in 0..3 {
                    let fd = (plus[(i, j)] - minus[(i, j)]) / (2.0 * h);
                    let scale = d[(0, 0)].norm();
                    assert!(
                        (fd - d[(i, j)]).norm() < 1e-6 * scale,
                        "ω = {omega}, ({i}, {j}): analytic {} against {fd}",
                        d[(i, j)]
                    );
                }
            }
        }
    }

    /// A damped passive receptance in the e^{iωt} convention has a negative imaginary part.
    #[test]
    fn damped_point_receptance_has_negative_imaginary_part() {
        let r = rail();
        for f in [1.0, 10.0, 100.0, 1000.0] {
            let a = r.matrix(Complex64::new(2.0 * std::f64::consts::PI * f, 0.0), &[0.0]);
            assert!(a[(0, 0)].im < 0.0, "f = {f} Hz: A = {}", a[(0, 0)]);
        }
    }
}
