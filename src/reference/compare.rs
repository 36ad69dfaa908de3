//! The harmonics of a time-domain orbit against those of the harmonic-balance solution: per
//! output and harmonic k, both amplitudes (in the output's units, m for the vehicle), both
//! phases (rad) and the complex difference relative to the first-harmonic amplitude.

use crate::harmonic::response::PeriodicResponse;
use serde::Serialize;

/// One harmonic of one output, harmonic balance against time domain.
#[derive(Debug, Clone, Serialize)]
pub struct HarmonicComparison {
    /// Name of the output.
    pub output: String,
    /// The harmonic k (0 is the mean).
    pub harmonic: usize,
    /// Harmonic-balance amplitude of harmonic k (`|x₀|` for k = 0), in the output's units
    /// (m for the vehicle).
    pub hb_amplitude: f64,
    /// Time-domain amplitude of harmonic k over the last integrated period, in the output's
    /// units (m for the vehicle).
    pub td_amplitude: f64,
    /// Phase of `a cos(kΩt + φ)` (rad).
    pub hb_phase: f64,
    /// Time-domain phase φ of harmonic k (rad), same convention as `hb_phase`.
    pub td_phase: f64,
    /// `|X_td − X_hb| / |X_hb,1|`: the complex difference relative to the output's
    /// first-harmonic amplitude.
    pub difference: f64,
}

/// Compares harmonic-balance outputs with time-domain ones.
pub fn compare(
    names: &[String],
    hb: &[PeriodicResponse],
    td: &[PeriodicResponse],
) -> (Vec<HarmonicComparison>, f64) {
    let mut out = Vec::new();
    let mut worst: f64 = 0.0;
    for ((name, a), b) in names.iter().zip(hb).zip(td) {
        // The spring chain's internal link coordinates serve the engineering outputs; the
        // comparison is over the outputs the user sees.
        if crate::model::Output::is_internal(name) {
            continue;
        }
        let a1 = a.amplitude(1).max(f64::MIN_POSITIVE);
        for k in 0..=a.harmonics() {
            let (ca, cb) = if k == 0 {
                ((a.coefficients[0], 0.0), (b.coefficients[0], 0.0))
            } else {
                (
                    (a.coefficients[2 * k - 1], a.coefficients[2 * k]),
                    (b.coefficients[2 * k - 1], b.coefficients[2 * k]),
                )
            };
            let diff = (ca.0 - cb.0).hypot(ca.1 - cb.1) / a1;
            out.push(HarmonicComparison {
                output: name.clone(),
                harmonic: k,
                hb_amplitude: a.amplitude(k),
                td_amplitude: b.amplitude(k),
                hb_phase: a.phase(k),
                td_phase: b.phase(k),
                difference: diff,
            });
        }
        worst = worst.max((b.amplitude(1) - a.amplitude(1)).abs() / a1);
    }
    (out, worst)
}
