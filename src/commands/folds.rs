//! `railvib folds`: the folds of the frequency response over any numeric configuration key
//! in the (key, Ω) plane, with the cusps where a pair of folds is born (`folds.csv`,
//! `folds.json`, `folds.svg`, `folds.png`).

use super::{stopped_lines, CommandError, Monitor, Outcome, Source, Status};
use crate::jobs::folds::{CurveKind, FoldsJob, FoldsResult, TurnKind};
use crate::jobs::parameter::ParamRange;

/// The arguments of `railvib folds`.
#[derive(Debug, Clone)]
pub struct FoldsArgs {
    /// The configuration.
    pub source: Source,
    /// The key and its range.
    pub param: ParamRange,
    /// Values of the key where the frequency response is searched for folds (≥ 2).
    pub seeds: usize,
    /// Multiplies the fold curves' continuation steps, in (0, 1].
    pub step_factor: f64,
    /// Rebuild the model at every value even where an exact family applies.
    pub rebuild: bool,
}

/// Traces the fold curves and builds the files; the summary counts curves, points, cusps and
/// turning points and lists the cusps. Stopped early when a fold continuation failed.
pub fn run(
    args: &FoldsArgs,
    monitor: &mut impl Monitor,
) -> Result<Outcome<FoldsResult>, CommandError> {
    let step_factor = args.step_factor;
    if !(step_factor.is_finite() && step_factor > 0.0 && step_factor <= 1.0) {
        return Err(CommandError::StepFactor { value: step_factor });
    }
    let loaded = args.source.load()?;
    let omega_c3 = loaded.vehicle().map(|v| v.derived.omega_c3);
    let build = |p: f64| {
        args.source
            .load_with(&args.param.key, p)
            .map(|l| l.job().clone())
    };
    let job = FoldsJob {
        range: args.param.clone(),
        build: &build,
        seeds: args.seeds,
        force_rebuild: args.rebuild,
        step_factor,
    };
    let result = crate::jobs::folds::run(&job, monitor)?;
    monitor.finish();
    let title = args.source.title(&loaded);
    let files = crate::output::folds::folds_files(&result, &title, omega_c3)?;
    let mut out = Outcome::new(result, files);
    let r = &out.result;
    let points: usize = r.curves.iter().map(|k| k.points.len()).sum();
    let branch_point_curves = r
        .curves
        .iter()
        .filter(|k| k.kind == CurveKind::BranchPoint)
        .count();
    out.summary.push(format!(
        "{} fold curve(s), {branch_point_curves} branch-point curve(s), {points} points, {} cusp(s), {} turning point(s) in {:.3} s ({} family; curves {:.3} s)",
        r.curves.len() - branch_point_curves,
        r.cusps.iter().filter(|k| k.kind == TurnKind::Cusp).count(),
        r.cusps.iter().filter(|k| k.kind == TurnKind::Turning).count(),
        r.wall_time,
        serde_json::to_value(r.family)?.as_str().unwrap_or("?"),
        r.trace_time
    ));
    for k in &r.cusps {
        let norm = omega_c3
            .map(|s| format!(", ω/ω_c3 = {:.6}", k.omega / s))
            .unwrap_or_default();
        out.summary.push(format!(
            "  {:?} at {} = {:.9}, Ω = {:.6} rad/s{norm}",
            k.kind, r.key, k.value, k.omega
        ));
    }
    if let Some(m) = r.no_folds() {
        out.summary.push(format!("railvib: {m}"));
    }
    if let Some(e) = r.first_problem() {
        let lines = stopped_lines("the fold continuation", &e);
        out.summary.extend(lines);
        out.status = Status::Partial;
    }
    Ok(out)
}
