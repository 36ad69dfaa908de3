//! `railvib frc`: every branch of one frequency-response curve (`frc.csv`,
//! `frc_harmonics.csv`, `frc.json`, `frc.svg`, `frc.png`).

use super::{
    frc_options, stopped_lines, vehicle_line, CommandError, Monitor, Outcome, Source, Status,
};
use crate::jobs::frc::FrcResult;

/// The arguments of `railvib frc`.
#[derive(Debug, Clone, Default)]
pub struct FrcArgs {
    /// The configuration.
    pub source: Source,
    /// Only the branch from `omega_start`.
    pub single: bool,
    /// The Floquet stability of every point.
    pub stability: bool,
    /// How the multipliers are computed (default: the exact monodromy at every point).
    pub multipliers: crate::analysis::stability::Multipliers,
}

/// Traces the curve of the configuration and builds its files; the summary counts branches,
/// points, folds and Newton iterations. Stopped early when a continuation failed or reached
/// `continuation.max_points`.
pub fn run(args: &FrcArgs, monitor: &mut impl Monitor) -> Result<Outcome<FrcResult>, CommandError> {
    let loaded = args.source.load()?;
    super::check_frequency_range(&loaded)?;
    if let Some(v) = loaded.vehicle() {
        monitor.note(&vehicle_line(v));
    }
    let result = crate::jobs::frc::run(
        loaded.job(),
        &frc_options(args.single, args.stability).with_multipliers(args.multipliers),
        monitor,
    )?;
    monitor.finish();
    let files = crate::output::frc_job::files(&loaded, &result, &args.source.title(&loaded))?;
    let mut out = Outcome::new(result, files);
    let r = &out.result;
    let points: usize = r.branches.iter().map(|b| b.rows.len()).sum();
    let folds: usize = r.branches.iter().map(|b| b.branch.stats.folds).sum();
    let newton: usize = r
        .branches
        .iter()
        .map(|b| b.branch.stats.newton_iterations)
        .sum();
    out.summary.push(format!(
        "{} branch(es), {points} points, {folds} folds, {newton} Newton iterations in {:.3} s ({} receptance, {} unknowns)",
        r.branches.len(),
        r.wall_time,
        r.info.receptance,
        r.info.unknowns
    ));
    for (i, b) in r.branches.iter().enumerate() {
        out.summary.push(format!(
            "  branch {i}: {} points, {}",
            b.rows.len(),
            b.origin.describe()
        ));
    }
    if let Some(v) = loaded.vehicle() {
        let w = v.derived.omega_c3;
        if let Some(line) =
            crate::output::validity::warning(r, v, &|row| row.omega / w, "ω/ω_c3", "frc.csv")
        {
            out.summary.push(line);
        }
    }
    match r.failure() {
        None if r.branches.iter().all(|b| b.branch.outcome.is_complete()) => {}
        None => {
            out.summary
                .push("railvib: a continuation stopped at continuation.max_points".into());
            out.summary
                .push("railvib: every point computed before is written".into());
            out.status = Status::Partial;
        }
        Some(e) => {
            let lines = stopped_lines("a continuation", e);
            out.summary.extend(lines);
            out.status = Status::Partial;
        }
    }
    Ok(out)
}
