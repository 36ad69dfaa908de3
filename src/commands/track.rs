//! `railvib track`: the track's receptance at the wheel contacts over frequency
//! (`track_receptance.csv`, `track_receptance.png`), with the static track stiffness and the
//! P2 frequency of the configured wheelset; vehicles only.

use super::{CommandError, Monitor, Outcome, Source};
use crate::model::excitation::wheelset_positions;
use crate::model::track::{build, p2_frequency};
use num_complex::Complex64;
use thiserror::Error;

/// Most frequencies of one `railvib track`.
pub const MAX_POINTS: usize = 10_000;

/// The arguments of `railvib track`.
#[derive(Debug, Clone, Default)]
pub struct TrackArgs {
    /// The configuration (a vehicle).
    pub source: Source,
    /// Lowest frequency (Hz).
    pub from: f64,
    /// Highest frequency (Hz).
    pub to: f64,
    /// Frequencies, log-spaced from `from` to `to`.
    pub points: usize,
}

/// A frequency range of `railvib track` that cannot be used.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum TrackRangeError {
    /// `--from` or `--to` not a finite number > 0.
    #[error("--{option}: must be a finite frequency > 0 Hz, got {value}", value = crate::limits::Sig(*value))]
    NotPositive {
        /// `from` or `to`.
        option: &'static str,
        /// The value given (Hz).
        value: f64,
    },
    /// `--from` not below `--to`.
    #[error("--from ({from} Hz) must be below --to ({to} Hz)", from = crate::limits::Sig(*from), to = crate::limits::Sig(*to))]
    Reversed {
        /// `--from` (Hz).
        from: f64,
        /// `--to` (Hz).
        to: f64,
    },
    /// `--points` outside 2..=MAX_POINTS.
    #[error("--points: must lie in 2..={max}, got {value}")]
    Points {
        /// The count given.
        value: usize,
        /// [`MAX_POINTS`].
        max: usize,
    },
}

pub use crate::jobs::track::TrackResult;

/// The log-spaced frequencies, or why the range cannot be used.
pub fn frequencies(from: f64, to: f64, points: usize) -> Result<Vec<f64>, TrackRangeError> {
    for (option, value) in [("from", from), ("to", to)] {
        if !(value.is_finite() && value > 0.0) {
            return Err(TrackRangeError::NotPositive { option, value });
        }
    }
    if from >= to {
        return Err(TrackRangeError::Reversed { from, to });
    }
    if !(2..=MAX_POINTS).contains(&points) {
        return Err(TrackRangeError::Points {
            value: points,
            max: MAX_POINTS,
        });
    }
    let (a, b) = (from.ln(), to.ln());
    Ok((0..points)
        .map(|j| (a + (b - a) * j as f64 / (points - 1) as f64).exp())
        .collect())
}

/// Evaluates the track of the configuration (whether or not `track.enabled`) at the
/// frequencies and builds the files; the summary gives the static stiffness and P2.
pub fn run(
    args: &TrackArgs,
    monitor: &mut impl Monitor,
) -> Result<Outcome<TrackResult>, CommandError> {
    let f_hz = frequencies(args.from, args.to, args.points)?;
    let loaded = args.source.load()?;
    let title = args.source.title(&loaded);
    let v = match loaded {
        crate::config::Loaded::Vehicle(v) => v,
        crate::config::Loaded::System(_) => return Err(CommandError::NeedsVehicle),
    };
    monitor.note(&super::vehicle_line(&v.vehicle));
    let p = &v.vehicle.params;
    let positions = wheelset_positions(p);
    let track = build(&p.track, 0.0);
    monitor.stage(f_hz.len(), "frequencies");
    let start = std::time::Instant::now();
    let mut matrices = Vec::with_capacity(f_hz.len());
    for (j, &f) in f_hz.iter().enumerate() {
        let a = track.matrix(
            Complex64::new(2.0 * std::f64::consts::PI * f, 0.0),
            &positions,
        );
        let mut m = [Complex64::new(0.0, 0.0); 16];
        for r in 0..4 {
            for c in 0..4 {
                m[4 * r + c] = a[(r, c)];
            }
        }
        matrices.push(m);
        monitor.done(j + 1);
    }
    let seconds_per_matrix = start.elapsed().as_secs_f64() / f_hz.len() as f64;
    monitor.finish();
    let static_stiffness = crate::model::track::static_stiffness(track.as_ref());
    let p2 = p2_frequency(
        track.as_ref(),
        p.wheelset.mass,
        p.wheelset.contact_stiffness,
    );
    let result = TrackResult {
        params: p.track.clone(),
        positions,
        f_hz,
        matrices,
        static_stiffness,
        p2,
        seconds_per_matrix,
    };
    let files = crate::output::track::files(&result, &title)?;
    let mut out = Outcome::new(result, files);
    let r = &out.result;
    out.summary.push(format!(
        "track: static stiffness {:.4e} N/m under one wheelset ({:.3} nm/N; {:.4e} N/m, {:.3} nm/N under one wheel)",
        r.static_stiffness,
        1e9 / r.static_stiffness,
        r.static_stiffness / 2.0,
        2e9 / r.static_stiffness
    ));
    out.summary.push(format!(
        "track: P2 {:.2} Hz (two-mass formula: wheelset {} kg on the contact spring {:.3e} N/m on the track's {:.1} kg and {:.4e} N/m){}",
        r.p2.two_mass_hz,
        p.wheelset.mass,
        p.wheelset.contact_stiffness,
        r.p2.track_mass,
        r.p2.track_stiffness,
        match r.p2.receptance_hz {
            Some(f) => format!("; {f:.2} Hz with the full point receptance"),
            None => String::new(),
        }
    ));
    out.summary.push(format!(
        "track: {} frequencies, {:.3} ms per 4 × 4 receptance matrix{}",
        r.f_hz.len(),
        1e3 * r.seconds_per_matrix,
        if p.track.enabled {
            ""
        } else {
            " (track.enabled = false: the vehicle runs on the rigid rail)"
        }
    ));
    Ok(out)
}
