//! `railvib continue`: the response at a fixed frequency against any numeric configuration
//! key, through its folds, with stability (`continue.csv`, `continue.json`, `continue.svg`,
//! `continue.png`).

use super::{omega_of, stopped_lines, CommandError, Monitor, Outcome, Source, Status};
use crate::jobs::parameter::{ContinueJob, ContinueResult, ParamRange};

/// The arguments of `railvib continue`.
#[derive(Debug, Clone)]
pub struct ContinueArgs {
    /// The configuration.
    pub source: Source,
    /// The key and its range.
    pub param: ParamRange,
    /// The frequency: ω/ω_c3 for a vehicle unless `rad_s`, rad/s otherwise.
    pub at: f64,
    /// Read `at` in rad/s for a vehicle too.
    pub rad_s: bool,
    /// The Floquet stability of every point.
    pub stability: bool,
    /// Rebuild the model at every value even where an analytic lens applies.
    pub rebuild: bool,
}

/// Continues the response in the key at the fixed frequency and builds the files; the
/// summary counts points and folds and names the lens. Stopped early when the continuation
/// failed or reached `continuation.max_points`.
pub fn run(
    args: &ContinueArgs,
    monitor: &mut impl Monitor,
) -> Result<Outcome<ContinueResult>, CommandError> {
    let loaded = args.source.load()?;
    let omega = omega_of(&loaded, args.at, args.rad_s);
    if !(omega.is_finite() && omega > 0.0) {
        return Err(CommandError::AtNotPositive { at: args.at });
    }
    let r = crate::limits::MAX_FREQUENCY_RATIO;
    if let Some(v) = loaded.vehicle() {
        let ratio = omega / v.derived.omega_c3;
        if !(1.0 / r..=r).contains(&ratio) {
            return Err(CommandError::AtImplausible { at: ratio });
        }
    } else if let Some((lo, hi)) = diagonal_frequencies(&loaded.job().model.system) {
        if !(lo / r..=hi * r).contains(&omega) {
            return Err(CommandError::AtFarFromModes { omega, lo, hi });
        }
    }
    let build = |p: f64| {
        args.source
            .load_with(&args.param.key, p)
            .map(|l| l.job().clone())
    };
    let job = ContinueJob {
        range: args.param.clone(),
        omega,
        build: &build,
        force_rebuild: args.rebuild,
        stability: args
            .stability
            .then(crate::analysis::stability::StabilitySettings::default),
    };
    let result = crate::jobs::parameter::run(&job, monitor)?;
    monitor.finish();
    let files = crate::output::param::continue_files(&result, &args.source.title(&loaded))?;
    let mut out = Outcome::new(result, files);
    let r = &out.result;
    out.summary.push(format!(
        "{} points, {} folds in {:.3} s ({} lens; tracing {:.3} s)",
        r.rows.len(),
        r.branch.stats.folds,
        r.wall_time,
        serde_json::to_value(r.lens)?.as_str().unwrap_or("?"),
        r.trace_time
    ));
    match r.failure() {
        None if r.branch.outcome.is_complete() => {}
        None => {
            out.summary
                .push("railvib: the continuation stopped at continuation.max_points".into());
            out.summary
                .push("railvib: every point computed before is written".into());
            out.status = Status::Partial;
        }
        Some(e) => {
            let lines = stopped_lines("the continuation", e);
            out.summary.extend(lines);
            out.status = Status::Partial;
        }
    }
    Ok(out)
}

/// The range of the diagonal frequencies √(K_ii/M_ii) (rad/s) of a dense structure, over the
/// DOFs with K_ii > 0 and M_ii > 0: each is the frequency of DOF i with every other held, and
/// their range brackets the natural frequencies in order of magnitude. `None` for a sparse
/// structure or when no DOF has both.
pub(super) fn diagonal_frequencies(
    system: &crate::structure::system::LinearSystem,
) -> Option<(f64, f64)> {
    if system.sparse().is_some() {
        return None;
    }
    let (m, k) = (system.mass(), system.stiffness());
    let w: Vec<f64> = (0..system.dofs())
        .filter(|&i| m[(i, i)] > 0.0 && k[(i, i)] > 0.0)
        .map(|i| (k[(i, i)] / m[(i, i)]).sqrt())
        .filter(|w| w.is_finite() && *w > 0.0)
        .collect();
    let lo = w.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = w.iter().copied().fold(0.0, f64::max);
    (!w.is_empty()).then_some((lo, hi))
}
