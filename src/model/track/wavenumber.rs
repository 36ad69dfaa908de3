//! The rail on a continuous layered foundation, by the wavenumber integral.
//!
//! With `w(x) e^{iωt}` and the transform `W(k) = ∫ w e^{−ikx} dx`, a unit force at the origin
//! on one rail gives `W(k) = 1/D(k, ω)`, and the receptance at distance `x` is
//!
//! ```text
//! α(x, ω) = (1/2π) ∫ e^{ikx} / D(k, ω) dk
//! ```
//!
//! The rail's dynamic stiffness is, per metre,
//!
//! ```text
//! Euler–Bernoulli:  D = EI k⁴ − m ω² + K(k, ω)
//! Timoshenko:       D = κGA k² (EI k² − ρI ω²) / (EI k² + κGA − ρI ω²) − m ω² + K(k, ω)
//! ```
//!
//! (the second from eliminating the section rotation ψ from `−mω²W = −κGA(k²W + ikΨ) − KW + F`
//! and `−ρIω²Ψ = −EIk²Ψ + κGA(ikW − Ψ)`). The foundation `K` is the pad layer `p = (k_pad +
//! iωc_pad)/d` in series with what is under it:
//!
//! ```text
//! rigid:    K = p
//! slab:     K = p S / (p + S),   S = EI_s k⁴ − m_s ω² + k_m + iωc_m   (a second beam)
//! ballast:  K = p B / (p + B),   B = (k_b + iωc_b − M_s ω²)/d           (sleepers smeared)
//! ```
//!
//! A load moving at speed `v` (towards decreasing position, so that a position is a distance
//! behind the leading wheelset, as [`crate::model::excitation::wheelset_positions`] gives it)
//! has, in the frame that moves with it, the receptance with `ω − kv` in place of `ω` inside
//! `D` (Knothe & Grassie 1993, §4; with `ξ = x − vt` the distance ahead of the load):
//!
//! ```text
//! α_v(ξ, ω) = (1/2π) ∫ e^{ikξ} / D(k, ω − kv) dk
//! ```
//!
//! which is the stationary one at `v = 0`.
//!
//! # Numerical method
//! The integral runs over `[−K_max, K_max]`, `K_max = 60 k_s` with `k_s` the largest of the
//! track's characteristic wavenumbers, by adaptive Gauss–Kronrod quadrature
//! ([`super::quadrature`]) to an absolute error of `1e-10 |α(0)|`. The slowly decaying tail
//! (`1/(κGA k²)` for the Timoshenko rail) is taken out first: the even part of `1/D` is fitted
//! at `K_max` and `2 K_max` by `c₁/(k² + q²) + e/(k² + q²)²`, whose transforms
//! `c₁ e^{−q|x|}/(2q)` and `e (1 + q|x|) e^{−q|x|}/(4q³)` are added exactly, so what is
//! truncated decays as `k⁻⁶`. The derivative `∂α/∂ω` comes from the same quadrature with
//! `∂(1/D)/∂ω = −(∂D/∂ω)/D²`, its tail handled alike.

use super::quadrature::{integrate, QuadratureStats};
use super::TrackReceptance;
use faer::Mat;
use num_complex::Complex64;

/// The rail's beam theory and its data (one rail).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RailBeam {
    /// Euler–Bernoulli: EI (N·m²), m (kg/m).
    EulerBernoulli {
        /// EI (N·m²).
        bending_stiffness: f64,
        /// m (kg/m).
        mass_per_length: f64,
    },
    /// Timoshenko: EI (N·m²), m (kg/m), κGA (N), ρI (kg·m).
    Timoshenko {
        /// EI (N·m²).
        bending_stiffness: f64,
        /// m (kg/m).
        mass_per_length: f64,
        /// κGA (N).
        shear_stiffness: f64,
        /// ρI (kg·m).
        rotary_inertia: f64,
    },
}

impl RailBeam {
    /// EI (N·m²).
    pub fn bending_stiffness(&self) -> f64 {
        match *self {
            Self::EulerBernoulli {
                bending_stiffness, ..
            }
            | Self::Timoshenko {
                bending_stiffness, ..
            } => bending_stiffness,
        }
    }

    /// m (kg/m).
    pub fn mass_per_length(&self) -> f64 {
        match *self {
            Self::EulerBernoulli {
                mass_per_length, ..
            }
            | Self::Timoshenko {
                mass_per_length, ..
            } => mass_per_length,
        }
    }

    /// The rail's own dynamic stiffness per metre at wavenumber `k` (rad/m) and frequency
    /// `w` (rad/s), without the foundation, and its derivative in `w`.
    fn stiffness(&self, k: f64, w: Complex64) -> (Complex64, Complex64) {
        match *self {
            Self::EulerBernoulli {
                bending_stiffness: ei,
                mass_per_length: m,
            } => (
                Complex64::new(ei * k.powi(4), 0.0) - m * w * w,
                -2.0 * m * w,
            ),
            Self::Timoshenko {
                bending_stiffness: ei,
                mass_per_length: m,
                shear_stiffness: s,
                rotary_inertia: r,
            } => {
                let k2 = k * k;
                let num = ei * k2 - r * w * w;
                let den = ei * k2 + s - r * w * w;
                // T = s k² num/den; dT/dw = s k² (−2rw den + 2rw num)/den² = −2rw s² k² / den²
                let t = s * k2 * num / den;
                let dt = -2.0 * r * w * s * s * k2 / (den * den);
                (t - m * w * w, dt - 2.0 * m * w)
            }
        }
    }
}

/// What is under the pads, per metre of one rail.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Layer {
    /// A rigid base.
    Rigid,
    /// A slab beam, EI_s (N·m²) and m_s (kg/m), on a layer k_m (N/m²), c_m (N·s/m²).
    Slab {
        /// m_s (kg/m).
        mass_per_length: f64,
        /// EI_s (N·m²).
        bending_stiffness: f64,
        /// k_m (N/m²).
        stiffness: f64,
        /// c_m (N·s/m²).
        damping: f64,
    },
    /// Sleepers smeared over the spacing: M_s/d (kg/m) on (k_b, c_b)/d (N/m², N·s/m²).
    Ballast {
        /// M_s/d (kg/m).
        mass_per_length: f64,
        /// k_b/d (N/m²).
        stiffness: f64,
        /// c_b/d (N·s/m²).
        damping: f64,
    },
}

/// A rail on a continuous layered foundation, stationary or under a moving load.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LayeredTrack {
    /// The rail.
    pub rail: RailBeam,
    /// The pad layer's stiffness per metre, k_pad/d (N/m²).
    pub pad_stiffness: f64,
    /// The pad layer's damping per metre, c_pad/d (N·s/m²).
    pub pad_damping: f64,
    /// What is under the pads.
    pub layer: Layer,
    /// The load's speed v (m/s); 0 for the stationary receptance.
    pub speed: f64,
}

/// Relative accuracy of the wavenumber integral, against the point receptance.
pub const RELATIVE_TOLERANCE: f64 = 1e-10;

/// Most panels of one adaptive integration.
pub const MAX_PANELS: usize = 4000;

/// The truncation point in units of the characteristic wavenumber.
pub const CUTOFF: f64 = 60.0;

impl LayeredTrack {
    /// `D(k, w)` and `∂D/∂w` for the local frequency `w` (rad/s).
    fn dynamic_stiffness(&self, k: f64, w: Complex64) -> (Complex64, Complex64) {
        let i = Complex64::i();
        let (r, dr) = self.rail.stiffness(k, w);
        let p = self.pad_stiffness + i * w * self.pad_damping;
        let dp = i * self.pad_damping;
        let under = match self.layer {
            Layer::Rigid => None,
            Layer::Slab {
                mass_per_length: ms,
                bending_stiffness: eis,
                stiffness: km,
                damping: cm,
            } => Some((
                eis * k.powi(4) - ms * w * w + km + i * w * cm,
                -2.0 * ms * w + i * cm,
            )),
            Layer::Ballast {
                mass_per_length: ms,
                stiffness: kb,
                damping: cb,
            } => Some((kb + i * w * cb - ms * w * w, i * cb - 2.0 * ms * w)),
        };
        let (f, df) = match under {
            None => (p, dp),
            Some((s, ds)) => {
                // K = p s/(p + s); dK = (dp s² + ds p²)/(p + s)²
                let sum = p + s;
                (p * s / sum, (dp * s * s + ds * p * p) / (sum * sum))
            }
        };
        (r + f, dr + df)
    }

    /// `1/D` and `∂(1/D)/∂ω` at wavenumber `k` for the load frequency `omega`.
    fn flexibility(&self, k: f64, omega: Complex64) -> (Complex64, Complex64) {
        let w = omega - k * self.speed;
        let (d, dd) = self.dynamic_stiffness(k, w);
        let g = 1.0 / d;
        (g, -dd * g * g)
    }

    /// The largest characteristic wavenumber (rad/m) at `omega`: the rail's on its static
    /// foundation, its free bending wavenumber, the slab's, the crossover `√(κGA/EI)` of
    /// the Timoshenko rail, and `|ω|/v` of a moving load, at most `1/d`-like scales set by
    /// the caller.
    fn scale(&self, omega: Complex64) -> f64 {
        let ei = self.rail.bending_stiffness();
        let m = self.rail.mass_per_length();
        let (d0, _) = self.dynamic_stiffness(0.0, Complex64::new(0.0, 0.0));
        let mut s = (d0.norm() / ei)
            .powf(0.25)
            .max((m * omega.norm_sqr() / ei).powf(0.25));
        if let Layer::Slab {
            bending_stiffness: eis,
            stiffness: km,
            mass_per_length: ms,
            ..
        } = self.layer
        {
            s = s
                .max((km / eis).powf(0.25))
                .max((ms * omega.norm_sqr() / eis).powf(0.25));
        }
        if let RailBeam::Timoshenko {
            shear_stiffness, ..
        } = self.rail
        {
            s = s.max((shear_stiffness / ei).sqrt());
        }
        if self.speed > 0.0 {
            s = s.max(omega.norm() / self.speed);
        }
        s
    }

    /// The one-rail receptances `α(ξ_j, ω)` (m/N) and their ω-derivatives at the signed
    /// distances `xi` (m, ahead of the load), with the quadrature's statistics.
    pub fn receptances(
        &self,
        omega: Complex64,
        xi: &[f64],
    ) -> (Vec<Complex64>, Vec<Complex64>, QuadratureStats) {
        let n = xi.len();
        let ks = self.scale(omega);
        let kmax = CUTOFF * ks;
        let q = ks;
        // The tail fit: even parts of g and g' at K and 2K.
        let even = |k: f64| {
            let (a, da) = self.flexibility(k, omega);
            let (b, db) = self.flexibility(-k, omega);
            (0.5 * (a + b), 0.5 * (da + db))
        };
        let fit = |u1: Complex64, u2: Complex64| {
            // u(k) = k² g_e(k) = c1 + d4/k² at k = K and 2K.
            let d4 = (u1 - u2) / (1.0 / (kmax * kmax) - 1.0 / (4.0 * kmax * kmax));
            let c1 = u2 - d4 / (4.0 * kmax * kmax);
            (c1, d4 + c1 * q * q)
        };
        let (g1, dg1) = even(kmax);
        let (g2, dg2) = even(2.0 * kmax);
        let (c1, e) = fit(kmax * kmax * g1, 4.0 * kmax * kmax * g2);
        let (dc1, de) = fit(kmax * kmax * dg1, 4.0 * kmax * kmax * dg2);
        let asym = |k: f64, c: Complex64, e: Complex64| {
            let s = k * k + q * q;
            c / s + e / (s * s)
        };
        // Panels: fine where the response lives (up to a few k_s), then growing.
        let mut breaks = vec![0.0];
        let fine = 4.0 * ks;
        let x_max = xi.iter().fold(0.0f64, |a, &x| a.max(x.abs()));
        let width = (ks / 8.0).min(if x_max > 0.0 {
            std::f64::consts::PI / x_max
        } else {
            f64::INFINITY
        });
        let steps = (fine / width).ceil() as usize;
        for j in 1..=steps {
            breaks.push(fine * j as f64 / steps as f64);
        }
        let mut b = fine;
        while b < kmax {
            b = (b * 1.25).min(kmax);
            breaks.push(b);
        }
        // Components: for each distance, α and ∂α/∂ω.
        let scale0 = {
            let (g0, _) = self.flexibility(0.0, omega);
            g0.norm() * ks
        };
        let integrand = |k: f64, out: &mut [Complex64]| {
            let (gp, dgp) = self.flexibility(k, omega);
            let (gm, dgm) = self.flexibility(-k, omega);
            let ga = asym(k, c1, e);
            let dga = asym(k, dc1, de);
            for (j, &x) in xi.iter().enumerate() {
                let ph = Complex64::new(0.0, k * x).exp();
                let phm = ph.conj();
                out[j] = (gp - ga) * ph + (gm - ga) * phm;
                out[n + j] = (dgp - dga) * ph + (dgm - dga) * phm;
            }
        };
        let (v, stats) = integrate(
            integrand,
            2 * n,
            &breaks,
            RELATIVE_TOLERANCE * scale0,
            MAX_PANELS,
        );
        let two_pi = 2.0 * std::f64::consts::PI;
        let exact = |x: f64, c: Complex64, e: Complex64| {
            let ax = x.abs();
            let decay = (-q * ax).exp();
            c * decay / (2.0 * q) + e * (1.0 + q * ax) * decay / (4.0 * q.powi(3))
        };
        let alpha = (0..n)
            .map(|j| v[j] / two_pi + exact(xi[j], c1, e))
            .collect();
        let dalpha = (0..n)
            .map(|j| v[n + j] / two_pi + exact(xi[j], dc1, de))
            .collect();
        (alpha, dalpha, stats)
    }

    fn matrices(&self, omega: Complex64, positions: &[f64]) -> (Mat<Complex64>, Mat<Complex64>) {
        let n = positions.len();
        // Distance ahead of the load at j of the contact i: positions count backwards.
        let mut xi: Vec<f64> = Vec::new();
        let index = |xi: &mut Vec<f64>, x: f64| -> usize {
            match xi
                .iter()
                .position(|&y| (y - x).abs() <= 1e-12 * (1.0 + x.abs()))
            {
                Some(p) => p,
                None => {
                    xi.push(x);
                    xi.len() - 1
                }
            }
        };
        let stationary = self.speed == 0.0;
        let mut at = vec![0usize; n * n];
        for i in 0..n {
            for j in 0..n {
                let d = positions[j] - positions[i];
                at[i * n + j] = index(&mut xi, if stationary { d.abs() } else { d });
            }
        }
        let (a, da, _) = self.receptances(omega, &xi);
        (
            Mat::from_fn(n, n, |i, j| 0.5 * a[at[i * n + j]]),
            Mat::from_fn(n, n, |i, j| 0.5 * da[at[i * n + j]]),
        )
    }
}

impl TrackReceptance for LayeredTrack {
    fn matrix(&self, omega: Complex64, positions: &[f64]) -> Mat<Complex64> {
        self.matrices(omega, positions).0
    }

    fn derivative(&self, omega: Complex64, positions: &[f64]) -> Mat<Complex64> {
        self.matrices(omega, positions).1
    }

    fn matrix_and_derivative(
        &self,
        omega: Complex64,
        positions: &[f64],
    ) -> (Mat<Complex64>, Mat<Complex64>) {
        self.matrices(omega, positions)
    }
}

#[cfg(test)]
mod tests {
    use super::super::ContinuousRail;
    use super::*;

    const EI: f64 = 2.06e11 * 3.217e-5;
    const M: f64 = 60.64;
    const KF: f64 = 5.0e7 / 0.65;
    const CF: f64 = 3.625e4 / 0.65;

    fn eb_rigid() -> LayeredTrack {
        LayeredTrack {
            rail: RailBeam::EulerBernoulli {
                bending_stiffness: EI,
                mass_per_length: M,
            },
            pad_stiffness: KF,
            pad_damping: CF,
            layer: Layer::Rigid,
            speed: 0.0,
        }
    }

    fn omega(f: f64) -> Complex64 {
        Complex64::new(2.0 * std::f64::consts::PI * f, 0.0)
    }

    /// The wavenumber integral of the Euler–Bernoulli rail on a rigid base against the closed
    /// form α(x) = e^{−β|x|}(cos β|x| + sin β|x|)/(8EIβ³) (Timoshenko; Thompson 2009, §3.3),
    /// relative to the point receptance, within 1e-6 from 1 to 1000 Hz, at the point and at
    /// the distances between the wheelsets (2.5 m to 19.875 m); and ∂α/∂ω against the closed
    /// form's analytic derivative.
    #[test]
    fn wavenumber_integral_equals_the_closed_form() {
        let t = eb_rigid();
        let closed = ContinuousRail {
            bending_stiffness: EI,
            mass_per_length: M,
            foundation_stiffness: KF,
            foundation_damping: CF,
        };
        let xs = [0.0, 2.5, 14.875, 17.375, 19.875];
        let mut worst: f64 = 0.0;
        let mut worst_d: f64 = 0.0;
        for j in 0..=30 {
            let f = 10f64.powf(3.0 * j as f64 / 30.0);
            let w = omega(f);
            let (a, da, _) = t.receptances(w, &xs);
            let a0 = closed.rail_receptance(w, 0.0).norm();
            let da0 = closed.rail_receptance_derivative(w, 0.0).norm();
            for (k, &x) in xs.iter().enumerate() {
                let e = (a[k] - closed.rail_receptance(w, x)).norm() / a0;
                let ed = (da[k] - closed.rail_receptance_derivative(w, x)).norm() / da0;
                worst = worst.max(e);
                worst_d = worst_d.max(ed);
            }
        }
        assert!(worst < 1e-6, "receptance: worst relative error {worst:.3e}");
        assert!(
            worst_d < 1e-6,
            "derivative: worst relative error {worst_d:.3e}"
        );
    }

    /// The Timoshenko rail tends to the Euler–Bernoulli closed form as κGA grows with ρI = 0:
    /// the difference falls in proportion to 1/κGA (the shear flexibility adds
    /// EIk²/κGA relative to the bending one).
    #[test]
    fn timoshenko_tends_to_euler_bernoulli() {
        let closed = ContinuousRail {
            bending_stiffness: EI,
            mass_per_length: M,
            foundation_stiffness: KF,
            foundation_damping: CF,
        };
        let w = omega(400.0);
        let exact = closed.rail_receptance(w, 0.0);
        let mut errors = Vec::new();
        for s in [3.3e8, 3.3e10, 3.3e12] {
            let t = LayeredTrack {
                rail: RailBeam::Timoshenko {
                    bending_stiffness: EI,
                    mass_per_length: M,
                    shear_stiffness: s,
                    rotary_inertia: 0.0,
                },
                ..eb_rigid()
            };
            let (a, _, _) = t.receptances(w, &[0.0]);
            errors.push((a[0] - exact).norm() / exact.norm());
        }
        assert!(
            errors[0] > 1e-3,
            "the default shear stiffness matters: {errors:?}"
        );
        for p in errors.windows(2) {
            let ratio = p[0] / p[1];
            assert!(
                (50.0..200.0).contains(&ratio),
                "1/κGA convergence: {errors:?}"
            );
        }
        assert!(errors[2] < 1.5e-4 * errors[0], "{errors:?}");
    }

    /// The ω-derivative of the layered and Timoshenko models, stationary and moving, against a
    /// fourth-order central difference with h = 1e-3 ω. The difference carries the
    /// quadrature's error (1e-10 |α(0)| per evaluation, so about 1e-10 |α(0)|/h ≈ 1e-7
    /// |α(0)|/ω) and the truncation h⁴ |∂⁵α/∂ω⁵|/30: the transfer receptance 17 m away turns
    /// its phase by kx ≈ 50 rad at 450 Hz, so it varies on the scale ω/50, and the truncation
    /// is about (50 h/ω)⁴/30 ≈ 2e-7 of |α'|. 1e-5 |α'(0)| bounds both.
    #[test]
    fn derivative_is_the_difference_quotient() {
        let models = [
            LayeredTrack {
                rail: RailBeam::Timoshenko {
                    bending_stiffness: EI,
                    mass_per_length: M,
                    shear_stiffness: 3.3e8,
                    rotary_inertia: 0.25,
                },
                layer: Layer::Slab {
                    mass_per_length: 600.0,
                    bending_stiffness: 2.88e7,
                    stiffness: 1.5e9,
                    damping: 8.3e4,
                },
                ..eb_rigid()
            },
            LayeredTrack {
                layer: Layer::Ballast {
                    mass_per_length: 118.5 / 0.6,
                    stiffness: 1.8e8 / 0.6,
                    damping: 5.88e4 / 0.6,
                },
                speed: 97.2,
                ..eb_rigid()
            },
        ];
        let xs = [0.0, 2.5, -2.5, 17.375];
        for t in models {
            for f in [8.0, 60.0, 450.0] {
                let w = omega(f);
                let h = 1e-3 * w.norm();
                let (_, d, _) = t.receptances(w, &xs);
                let (p, _, _) = t.receptances(w + h, &xs);
                let (m, _, _) = t.receptances(w - h, &xs);
                let (p2, _, _) = t.receptances(w + 2.0 * h, &xs);
                let (m2, _, _) = t.receptances(w - 2.0 * h, &xs);
                for k in 0..xs.len() {
                    let fd = (8.0 * (p[k] - m[k]) - (p2[k] - m2[k])) / (12.0 * h);
                    assert!(
                        (fd - d[k]).norm() < 1e-5 * d[0].norm(),
                        "{t:?} f = {f}, x = {}: {} against {fd}",
                        xs[k],
                        d[k]
                    );
                }
            }
        }
    }
}
