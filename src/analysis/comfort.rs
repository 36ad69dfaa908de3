//! Ride comfort of a steady periodic vertical acceleration
//! `a(t) = Σ_k b_k cos(2π f_k t + φ_k)` (b_k in m/s², f_k in Hz).
//!
//! # Sperling's ride index Wz
//!
//! For one harmonic of amplitude b (cm/s²) at frequency f (Hz),
//! `Wz = 0.896 · (b³ F(f) / f)^(1/10)`, and several harmonics combine as
//! `Wz = (Σ_k Wz_k^10)^(1/10)`, which is the single-harmonic form itself when one harmonic
//! carries the response. F(f) is Sperling's frequency-correction factor for **vertical**
//! vibration, piecewise:
//!
//! | band | F(f) |
//! |---|---|
//! | 0.5 – 5.9 Hz | 0.325 f² |
//! | 5.9 – 20 Hz | 400 / f² |
//! | above 20 Hz | 1 |
//!
//! (V. K. Garg and R. V. Dukkipati, *Dynamics of Railway Vehicle Systems*, Academic Press
//! 1984, §12.3, "Sperling's ride index"; the same table is in S. Iwnicki (ed.), *Handbook of
//! Railway Vehicle Dynamics*, CRC 2006, ch. 12.) This is the classical table form with the
//! constant 0.896 and b in cm/s²; the continuous weighting B(f) and the rms forms with 4.42 or
//! 100^0.3 that some public code uses are *not* used here. Below 0.5 Hz, outside Sperling's
//! range, the first band's 0.325 f² is continued.
//!
//! # EN 12299 weighted rms acceleration (Wb)
//!
//! The vertical weighting Wb of EN 12299:2009 (Annex A) is the product, with s = iω and
//! ω_i = 2π f_i,
//! - band limiting high pass, f₁ = 0.4 Hz, Q₁ = 1/√2: `s² / (s² + ω₁ s/Q₁ + ω₁²)`;
//! - band limiting low pass, f₂ = 100 Hz, Q₂ = 1/√2: `ω₂² / (s² + ω₂ s/Q₂ + ω₂²)`;
//! - acceleration–velocity transition, f₃ = f₄ = 16 Hz, Q₄ = 0.63:
//!   `(1 + s/ω₃) / (1 + s/(Q₄ ω₄) + s²/ω₄²)`;
//! - upward step, f₅ = 2.5 Hz, Q₅ = 0.8, f₆ = 4 Hz, Q₆ = 0.8:
//!   `(s² + ω₅ s/Q₅ + ω₅²) / (s² + ω₆ s/Q₆ + ω₆²) · ω₆²/ω₅²`;
//! - gain K = 0.4.
//!
//! These are EN 12299's constants as `docs/railway-facts.md` lists them. ISO 2631-4 defines a
//! Wb of its own, which this module does not implement: the results are labelled EN 12299
//! alone.
//!
//! For a steady periodic signal the weighted rms over a period is exact from the harmonics:
//! `a_wb,rms = √(Σ_k |Wb(f_k)|² b_k² / 2)`; the mean (k = 0) is removed by the high pass.
//! EN 12299 averages over 5 s windows; a periodic response gives the same value in every
//! window that spans whole periods, and nearly so in any 5 s window above 1 Hz.

use num_complex::Complex64;
use std::f64::consts::PI;

/// Sperling's vertical frequency-correction factor F(f) (see the module docs), f in Hz.
pub fn sperling_weight(f: f64) -> f64 {
    if f < 5.9 {
        0.325 * f * f
    } else if f < 20.0 {
        400.0 / (f * f)
    } else {
        1.0
    }
}

/// Wz of one harmonic: `0.896 (b³ F(f)/f)^(1/10)` with b the amplitude in m/s² (converted to
/// cm/s²) and f in Hz; zero for b = 0 or f ≤ 0.
pub fn sperling_single(amplitude: f64, f: f64) -> f64 {
    if amplitude == 0.0 || f <= 0.0 {
        return 0.0;
    }
    let b = 100.0 * amplitude.abs();
    0.896 * (b.powi(3) * sperling_weight(f) / f).powf(0.1)
}

/// Wz of several harmonics `(f_k in Hz, b_k in m/s²)`: `(Σ Wz_k^10)^(1/10)`.
pub fn sperling(harmonics: &[(f64, f64)]) -> f64 {
    harmonics
        .iter()
        .map(|&(f, b)| sperling_single(b, f).powi(10))
        .sum::<f64>()
        .powf(0.1)
}

/// The EN 12299 Wb weighting (module docs) as a complex gain at f (Hz).
pub fn wb(f: f64) -> Complex64 {
    let s = Complex64::new(0.0, 2.0 * PI * f);
    let w = |hz: f64| 2.0 * PI * hz;
    let q = std::f64::consts::FRAC_1_SQRT_2;
    let (w1, w2, w3, w4, w5, w6) = (w(0.4), w(100.0), w(16.0), w(16.0), w(2.5), w(4.0));
    let (q4, q5, q6) = (0.63, 0.8, 0.8);
    let hp = s * s / (s * s + s * (w1 / q) + w1 * w1);
    let lp = Complex64::new(w2 * w2, 0.0) / (s * s + s * (w2 / q) + w2 * w2);
    let tr = (1.0 + s / w3) / (1.0 + s / (q4 * w4) + s * s / (w4 * w4));
    let st = (s * s + s * (w5 / q5) + w5 * w5) / (s * s + s * (w6 / q6) + w6 * w6)
        * (w6 * w6 / (w5 * w5));
    0.4 * hp * lp * tr * st
}

/// Wb-weighted rms of a periodic acceleration given by its harmonics `(f_k in Hz, b_k in m/s²)`:
/// `√(Σ |Wb(f_k)|² b_k² / 2)` (m/s²).
pub fn wb_rms(harmonics: &[(f64, f64)]) -> f64 {
    harmonics
        .iter()
        .filter(|&&(f, _)| f > 0.0)
        .map(|&(f, b)| wb(f).norm_sqr() * b * b / 2.0)
        .sum::<f64>()
        .sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One frequency in each band of the weighting, by hand (b = 0.5 m/s² = 50 cm/s²,
    /// b³ = 125 000):
    /// - 2 Hz: F = 0.325·4 = 1.3, b³F/f = 81 250, Wz = 0.896·81 250^0.1 = 0.896·3.09729 = 2.77517;
    /// - 10 Hz: F = 400/100 = 4, b³F/f = 50 000, Wz = 0.896·50 000^0.1 = 0.896·2.95051 = 2.64366;
    /// - 50 Hz: F = 1, b³F/f = 2 500, Wz = 0.896·2 500^0.1 = 0.896·2.18672 = 1.95930.
    ///
    /// (The powers x^0.1 = e^(ln x / 10): ln 81 250 = 11.30529, ln 50 000 = 10.81978,
    /// ln 2 500 = 7.82405.) The tolerance is the 6 digits of the hand values.
    #[test]
    fn sperling_by_hand_in_each_band() {
        for (f, wz) in [(2.0, 2.77517), (10.0, 2.64366), (50.0, 1.95930)] {
            let got = sperling_single(0.5, f);
            assert!((got - wz).abs() < 1e-5, "f = {f} Hz: {got} against {wz}");
        }
        // The bands meet nearly continuously: 0.325·5.9² = 11.31 against 400/5.9² = 11.49.
        assert!((sperling_weight(5.9 - 1e-9) / sperling_weight(5.9) - 1.0).abs() < 0.02);
        assert!((sperling_weight(20.0 - 1e-9) - 1.0).abs() < 1e-9);
    }

    /// A sine test: one harmonic gives exactly the single form; two equal Wz combine as
    /// 2^(1/10) of one; a zero harmonic adds nothing.
    #[test]
    fn sperling_combines_to_the_tenth_power() {
        let one = sperling_single(0.3, 53.0);
        assert!((sperling(&[(53.0, 0.3)]) - one).abs() < 1e-15);
        assert!((sperling(&[(53.0, 0.3), (53.0, 0.3)]) / one - 2f64.powf(0.1)).abs() < 1e-14);
        assert!((sperling(&[(53.0, 0.3), (106.0, 0.0)]) - one).abs() < 1e-15);
    }

    /// Wb by hand at 8 Hz (s = iω, ω = 16π): high pass |·| = 0.999997 (f/f₁ = 20:
    /// 400/√(399² + 800)), low pass 0.99998 ((f/f₂)² small), transition
    /// |1 + 0.5i| / |0.75 + 0.7937i| = 1.11803/1.09196 = 1.02388, step
    /// |−57.75 + 25i| / |−48 + 40i| · 2.56 = 62.929/62.482 · 2.56 = 2.57832; times 0.4:
    /// |Wb(8 Hz)| = 1.05593. And at 1 Hz: hp 6.25/√(5.25² + 12.5) = 0.98744, transition ≈
    /// |1 + 0.0625i|/|0.99609 + 0.09921i| = 1.00195/1.00102 = 1.00093, step
    /// |5.25 + 3.125i|/|15 + 5i| · 2.56 = 6.1096/15.8114 · 2.56 = 0.98918: |Wb| = 0.39108.
    /// The tolerance is the 5–6 digits of these hand values.
    #[expect(
        clippy::float_cmp,
        reason = "a zero signal has exactly zero weighted r.m.s."
    )]
    #[test]
    fn wb_by_hand() {
        assert!(
            (wb(8.0).norm() - 1.05593).abs() < 5e-5,
            "{}",
            wb(8.0).norm()
        );
        assert!(
            (wb(1.0).norm() - 0.39108).abs() < 5e-5,
            "{}",
            wb(1.0).norm()
        );
        // A sine of amplitude 1 m/s² at 8 Hz: rms = |Wb|/√2.
        let r = wb_rms(&[(8.0, 1.0)]);
        assert!((r - wb(8.0).norm() / 2f64.sqrt()).abs() < 1e-15);
        assert_eq!(wb_rms(&[(0.0, 3.0)]), 0.0);
    }
}
