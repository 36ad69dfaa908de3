//! The results of `railvib verify`: harmonic-balance solutions against time integration of
//! the full model.
//!
//! - At one frequency: a table per solution for the terminal, `verify.csv` (one row per
//!   output and harmonic: the amplitudes and phases of both, and their difference) and
//!   `verify.json` (every comparison, the time settings).
//! - A stepped-frequency sweep: `verify_sweep.csv` (the first-harmonic amplitude of every
//!   output at each frequency), `verify_sweep.json`, and the curve with the time
//!   integration's amplitudes as crosses (`verify_sweep.svg`, `verify_sweep.png`).

use super::frc::{self as frc_out, num};
use super::plot::{MarkerShape, Markers};
use super::{vehicle as veh_out, FileSet, TableError};
use crate::jobs::frc::FrcResult;
use crate::jobs::verify::{SweepStep, Verification};
use crate::model::vehicle::Vehicle;
use crate::reference::timedomain::TimeSettings;
use std::fmt::Write;

/// A harmonic above 0 is left out of the table when its HB amplitude is below this share of
/// the output's largest one: it is round-off, and its phase means nothing.
const NEGLIGIBLE_HARMONIC: f64 = 1e-6;

/// The table for the terminal and `verify.csv`, `verify.json` of the solutions `res` at
/// `omega` (rad/s); `echo` is the configuration echoed into the JSON.
pub fn at(
    res: &[Verification],
    omega: f64,
    settings: &TimeSettings,
    from_rest: bool,
    echo: &toml::Table,
) -> Result<(String, FileSet), TableError> {
    let mut text = String::new();
    let mut files = FileSet::new();
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        "omega",
        "solution",
        "branch",
        "stable",
        "output",
        "harmonic",
        "hb_amplitude",
        "td_amplitude",
        "hb_phase",
        "td_phase",
        "difference",
    ])?;
    for (si, v) in res.iter().enumerate() {
        let _ = writeln!(
            text,
            "solution {si} (branch {}, {}): {} periods, change per period {:.1e}{}, {:.2} s",
            v.branch,
            match v.stable {
                Some(true) => "stable",
                Some(false) => "unstable",
                None => "stability not computed",
            },
            v.periods,
            v.change,
            if v.converged { "" } else { " (not converged)" },
            v.time_s
        );
        let _ = writeln!(text, "  start: {}", v.start);
        if !v.step_newton.all_converged() {
            let _ = writeln!(text, "  warning: {}", v.step_newton);
        }
        let _ = writeln!(
            text,
            "  {:<12} {:>3} {:>14} {:>14} {:>9} {:>9} {:>10}",
            "output", "k", "HB amplitude", "TD amplitude", "HB phase", "TD phase", "difference"
        );
        for h in &v.comparisons {
            if h.harmonic > 0
                && h.hb_amplitude
                    < NEGLIGIBLE_HARMONIC
                        * v.comparisons
                            .iter()
                            .filter(|x| x.output == h.output)
                            .map(|x| x.hb_amplitude)
                            .fold(0.0, f64::max)
            {
                continue;
            }
            let _ = writeln!(
                text,
                "  {:<12} {:>3} {:>14.6e} {:>14.6e} {:>9.4} {:>9.4} {:>10.2e}",
                h.output,
                h.harmonic,
                h.hb_amplitude,
                h.td_amplitude,
                h.hb_phase,
                h.td_phase,
                h.difference
            );
            w.write_record([
                num(v.omega),
                si.to_string(),
                v.branch.to_string(),
                v.stable
                    .map_or_else(|| "not computed".to_string(), |s| u8::from(s).to_string()),
                h.output.clone(),
                h.harmonic.to_string(),
                num(h.hb_amplitude),
                num(h.td_amplitude),
                num(h.hb_phase),
                num(h.td_phase),
                num(h.difference),
            ])?;
        }
        let _ = writeln!(
            text,
            "  first-harmonic amplitude: worst relative difference {:.3e}",
            v.first_harmonic_error
        );
    }
    files.add("verify.csv", w.into_inner().map_err(|e| e.into_error())?);
    let json = serde_json::json!({"config": echo, "omega": omega, "time_settings": settings, "from_rest": from_rest, "solutions": res});
    files.add("verify.json", serde_json::to_vec_pretty(&json)?);
    Ok((text, files))
}

/// What a stepped sweep is drawn on and how it was run.
pub struct SweepContext<'a> {
    /// The configuration echoed into the JSON.
    pub echo: &'a toml::Table,
    /// `"up"` or `"down"`.
    pub direction: &'a str,
    /// The time integration's settings.
    pub settings: &'a TimeSettings,
    /// Seconds of time integration.
    pub wall_time: f64,
    /// The vehicle, whose curve is drawn as γ_c over ω/ω_c3; `None` for a general system,
    /// whose first output is drawn over Ω.
    pub vehicle: Option<&'a Vehicle>,
    /// The plot's title.
    pub title: &'a str,
}

/// `verify_sweep.csv`, `verify_sweep.json` and the plots of the stepped sweep `steps` over
/// the harmonic-balance curve `hb`; `names` are the outputs, in order.
pub fn sweep(
    steps: &[SweepStep],
    hb: &FrcResult,
    names: &[String],
    cx: &SweepContext,
) -> Result<FileSet, TableError> {
    let mut files = FileSet::new();
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header = vec!["omega".to_string(), "periods".into(), "converged".into()];
    header.extend(names.iter().map(|n| format!("{n}_a1")));
    w.write_record(&header)?;
    for s in steps {
        let mut rec = vec![
            num(s.omega),
            s.periods.to_string(),
            u8::from(s.converged).to_string(),
        ];
        rec.extend(s.amplitudes.iter().map(|&x| num(x)));
        w.write_record(&rec)?;
    }
    files.add(
        "verify_sweep.csv",
        w.into_inner().map_err(|e| e.into_error())?,
    );
    let json = serde_json::json!({"config": cx.echo, "direction": cx.direction, "time_settings": cx.settings, "wall_time_s": cx.wall_time, "steps": steps});
    files.add("verify_sweep.json", serde_json::to_vec_pretty(&json)?);
    let (xs, ys, label) = match cx.vehicle {
        Some(v) => (v.derived.omega_c3, v.derived.x0, "γ_c"),
        None => (1.0, 1.0, names[0].as_str()),
    };
    let mut fig = match cx.vehicle {
        Some(v) => veh_out::figures(hb, v, cx.title).remove(0),
        None => frc_out::frc_figure(hb, cx.title),
    };
    if cx.vehicle.is_none() {
        fig.series.retain(|s| s.label.starts_with(&names[0]));
    }
    fig.markers.push(Markers {
        label: format!("time integration, sweep {} ({label})", cx.direction),
        points: steps
            .iter()
            .map(|s| (s.omega / xs, s.amplitudes[0] / ys))
            .collect(),
        shape: MarkerShape::Cross,
    });
    frc_out::add_plots(&mut files, "verify_sweep", &[fig])?;
    Ok(files)
}
