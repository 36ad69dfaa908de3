//! Files and the terminal summary of `verify --shooting`: the exact periodic orbit beside the
//! harmonic-balance solution, harmonic by harmonic.

use super::frc::num;
use super::FileSet;
use crate::reference::shooting::{ShootingCheck, ShootingSettings};

/// A human-readable summary of each check (for the terminal).
pub fn summary(checks: &[ShootingCheck]) -> String {
    let mut s = String::new();
    for (i, c) in checks.iter().enumerate() {
        let o = &c.orbit;
        s += &format!(
            "solution {i} (branch {}): shooting {} after {} {} iterations (|y(T) − y(0)| = {:.1e}), {:.2} s, {} steps\n",
            c.branch,
            if o.converged { "converged" } else { "NOT converged" },
            o.iterations,
            match o.jacobian {
                crate::reference::shooting::JacobianKind::Exact => "Newton",
                crate::reference::shooting::JacobianKind::Chord => "chord",
            },
            o.residuals.last().copied().unwrap_or(f64::NAN),
            o.time_s,
            o.stats.steps,
        );
        s += &format!(
            "  exact orbit: max |μ| = {:.9} ({}); harmonic balance: max |μ| = {:.9}\n",
            c.max_multiplier,
            if c.stable { "stable" } else { "unstable" },
            c.hb_max_multiplier
        );
        s += &format!(
            "  {:<12} {:>3} {:>14} {:>14} {:>9} {:>9} {:>10}\n",
            "output", "k", "HB amplitude", "exact ampl.", "HB phase", "ex. phase", "difference"
        );
        for h in &c.comparisons {
            let peak = c
                .comparisons
                .iter()
                .filter(|x| x.output == h.output)
                .map(|x| x.hb_amplitude)
                .fold(0.0, f64::max);
            if h.harmonic > 0 && h.hb_amplitude < 1e-6 * peak {
                continue;
            }
            s += &format!(
                "  {:<12} {:>3} {:>14.6e} {:>14.6e} {:>9.4} {:>9.4} {:>10.2e}\n",
                h.output,
                h.harmonic,
                h.hb_amplitude,
                h.td_amplitude,
                h.hb_phase,
                h.td_phase,
                h.difference
            );
        }
        s += &format!(
            "  HB truncation error (worst harmonic, relative to the first): {:.3e}{}; harmonics above H in the exact orbit: {:.1e}\n",
            c.hb_error,
            c.hb_all_modes_error
                .map(|e| format!(" ({e:.3e} against HB with every mode)"))
                .unwrap_or_default(),
            o.neglected_harmonics
        );
    }
    s
}

/// `verify_shooting.csv` (one row per output and harmonic) and `verify_shooting.json`.
pub fn add_files(
    files: &mut FileSet,
    checks: &[ShootingCheck],
    settings: &ShootingSettings,
    echo: &toml::Table,
) -> Result<(), Box<dyn std::error::Error>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        "omega",
        "solution",
        "branch",
        "stable",
        "output",
        "harmonic",
        "hb_amplitude",
        "exact_amplitude",
        "hb_phase",
        "exact_phase",
        "difference",
    ])?;
    for (i, c) in checks.iter().enumerate() {
        for h in &c.comparisons {
            w.write_record([
                num(c.omega),
                i.to_string(),
                c.branch.to_string(),
                u8::from(c.stable).to_string(),
                h.output.clone(),
                h.harmonic.to_string(),
                num(h.hb_amplitude),
                num(h.td_amplitude),
                num(h.hb_phase),
                num(h.td_phase),
                num(h.difference),
            ])?;
        }
    }
    files.add("verify_shooting.csv", w.into_inner()?);
    let solutions: Vec<serde_json::Value> = checks
        .iter()
        .map(|c| {
            let mut v = serde_json::to_value(c).unwrap_or_default();
            v["multipliers"] = c
                .multipliers
                .iter()
                .map(|m| serde_json::json!([m.re, m.im]))
                .collect();
            v
        })
        .collect();
    let json = serde_json::json!({
        "config": echo,
        "shooting_settings": settings,
        "units": {"omega": "rad/s", "amplitude": "output units (m)", "phase": "rad", "time_s": "s"},
        "solutions": solutions,
    });
    files.add("verify_shooting.json", serde_json::to_vec_pretty(&json)?);
    Ok(())
}
