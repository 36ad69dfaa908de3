//! `railvib speed`: the response over running speed (km/h) with every branch and stability,
//! and where a harmonic of the base frequency meets B1–B5 or a surge mode (`speed.csv`,
//! `speed_harmonics.csv`, `speed.json`, `speed.svg`, `speed.png`); vehicles only.

use super::{frc_options, vehicle_line, CommandError, Monitor, Outcome, Source, Status};
use crate::config::vehicle::VehicleJob;
use crate::config::Loaded;
use crate::jobs::speed::SpeedResult;

/// The arguments of `railvib speed`.
#[derive(Debug, Clone, Default)]
pub struct SpeedArgs {
    /// The configuration (a vehicle).
    pub source: Source,
    /// Lowest speed (km/h).
    pub from: f64,
    /// Highest speed (km/h).
    pub to: f64,
    /// Only the branch from `from`.
    pub single: bool,
    /// The Floquet stability of every point.
    pub stability: bool,
    /// How the multipliers are computed (default: the exact monodromy at every point).
    pub multipliers: crate::analysis::stability::Multipliers,
}

/// The vehicle of `source`, its derived quantities and warnings sent to the monitor's notes;
/// an error for a general system.
pub fn vehicle_of(source: &Source, monitor: &impl Monitor) -> Result<VehicleJob, CommandError> {
    match source.load()? {
        Loaded::Vehicle(v) => {
            monitor.note(&vehicle_line(&v.vehicle));
            for w in &v.warnings {
                monitor.note(&format!("railvib: warning: {w}"));
            }
            Ok(*v)
        }
        Loaded::System(_) => Err(CommandError::NeedsVehicle),
    }
}

/// Traces the response over speed and builds the files; the summary lists the crossings of
/// the harmonics with the natural frequencies. Stopped early when a continuation failed.
pub fn run(
    args: &SpeedArgs,
    monitor: &mut impl Monitor,
) -> Result<Outcome<SpeedResult>, CommandError> {
    let v = vehicle_of(&args.source, monitor)?;
    let r = crate::jobs::speed::run(
        &v,
        args.from,
        args.to,
        &frc_options(args.single, args.stability).with_multipliers(args.multipliers),
        monitor,
    )?;
    monitor.finish();
    let title = match &args.source.config {
        Some(_) => args.source.title(&Loaded::Vehicle(Box::new(v.clone()))),
        None => "default vehicle".into(),
    };
    let files = crate::output::speed::files(&v, &r, &title)?;
    let mut out = Outcome::new(r, files);
    let r = &out.result;
    for x in &r.crossings {
        out.summary.push(format!(
            "  {:7.1} km/h: harmonic {} meets {} ({:.2} Hz){}",
            x.speed_kmh,
            x.harmonic,
            x.mode,
            x.frequency_hz,
            if x.excited { "" } else { " (not excited)" }
        ));
    }
    let points: usize = r.frc.branches.iter().map(|b| b.rows.len()).sum();
    out.summary.push(format!(
        "{} branch(es), {points} points in {:.3} s; symmetry split {}",
        r.frc.branches.len(),
        r.frc.wall_time,
        if v.job.symmetry.is_empty() {
            "off"
        } else {
            "on"
        }
    ));
    if let Some(w) = crate::output::validity::warning(
        &r.frc,
        &v.vehicle,
        &|row| r.speed_kmh(row.omega),
        "km/h",
        "speed.csv",
    ) {
        out.summary.push(w);
    }
    if let Some(e) = r.frc.failure() {
        out.summary
            .push(format!("railvib: a continuation stopped early: {e}"));
        out.status = Status::Partial;
    }
    Ok(out)
}
