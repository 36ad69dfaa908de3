//! `railvib paper`: the paper's Figs 3–10 on the `paper` preset (`figNN.csv`, `figNN.svg`,
//! `figNN.png`) and `summary.json` with the numbers the paper states.

use super::{CommandError, Monitor, Outcome, Status};
use crate::jobs::paper::PaperFigure;

/// The arguments of `railvib paper`.
#[derive(Debug, Clone, Default)]
pub struct PaperArgs {
    /// Overrides of every curve's configuration.
    pub set: Vec<String>,
    /// The Floquet stability of every point.
    pub stability: bool,
    /// How the multipliers are computed (default: the exact monodromy at every point).
    pub multipliers: crate::analysis::stability::Multipliers,
}

/// Traces every curve of every figure, in parallel, and builds the files; the summary states
/// Fig. 3's peak ratio and Fig. 5's branches beside the paper's. Stopped early when a curve's
/// continuation failed.
pub fn run(
    args: &PaperArgs,
    monitor: &mut impl Monitor,
) -> Result<Outcome<Vec<PaperFigure>>, CommandError> {
    let t0 = std::time::Instant::now();
    monitor.stage(1, "curves");
    let m = &*monitor;
    let figs = crate::jobs::paper::regenerate(
        &args.set,
        args.stability
            .then(|| crate::analysis::stability::StabilitySettings {
                multipliers: args.multipliers,
                ..Default::default()
            }),
        &|done, total| {
            m.stage(total, "curves");
            m.done(done);
        },
    )?;
    monitor.finish();
    let wall = t0.elapsed().as_secs_f64();
    let files = crate::output::paper::files(&figs, wall)?;
    let s = crate::jobs::paper::summary(&figs);
    let line = format!(
        "Fig. 3 peak ratio at ω_s = 1.004: {:.1} (paper: about 15); Fig. 5 at β = 5: {} connected branch(es), {} folds; {:.1} s",
        s.fig3_peak_ratio.value,
        s.fig5_branches.connected_branches,
        s.fig5_branches.folds,
        wall
    );
    let failed = figs
        .iter()
        .flat_map(|f| &f.curves)
        .any(|c| c.result.failure().is_some());
    let mut out = Outcome::new(figs, files);
    out.summary.push(line);
    if failed {
        out.status = Status::Partial;
    }
    Ok(out)
}
