//! A frequency-response job: build the condensed problem of a model, trace every branch over
//! the frequency range, and post-process every point into the outputs' harmonics.
//!
//! One continuation from the low-frequency end can miss branches: a branch that is cut off by
//! folds from the low end, or a closed loop (an isola) that touches neither end. So, with
//! [`BranchSearch::All`], three kinds of start are tried in turn: the low end, the high end,
//! and every resonance of the linear structure inside the range (Newton at that frequency from
//! the linear response). A start whose solution already lies on a traced branch is dropped;
//! from a resonance the branch is traced both ways until it leaves the range or closes.

use crate::analysis::stability::{
    bifurcation_between, crossing_fraction, BifurcationKind, FloquetProblem, Stability,
    StabilitySettings,
};
use crate::config::FrcJob;
use crate::continuation::{
    self, Branch, ContinuationError, ContinuationObserver, ContinuationSettings, Outcome,
    PointKind, Scaling, StopReason,
};
use crate::harmonic::hb::{build_condensed, BuildError, CondensedHb, HbError, HbProblem};
use crate::harmonic::response::PeriodicResponse;
use crate::modes::modal::ModalBasis;
use thiserror::Error;

mod stability;
pub use stability::stability_of;

/// The stage the Floquet stability names when it refuses a flexible track.
pub const STABILITY: &str = "the Floquet stability (monodromy of the modal system)";
/// What to do instead of the stability on a flexible track.
pub const NO_STABILITY: &str = "run without stability (--no-stability)";

/// Facts about the problem that was solved, for the record.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ProblemInfo {
    /// DOFs of the structure.
    pub dofs: usize,
    /// Nonlinear elements N_e.
    pub elements: usize,
    /// Unknowns of the condensed problem, N_e·(2H+1).
    pub unknowns: usize,
    /// Harmonics H.
    pub harmonics: usize,
    /// AFT samples per period.
    pub time_samples: usize,
    /// Modes retained by the modal receptance.
    pub modes_retained: usize,
    /// Rigid-body modes found.
    pub rigid_body_modes: usize,
    /// "modal" or "direct".
    pub receptance: &'static str,
    /// Residual flexibility correction applied.
    pub residual_correction: bool,
    /// Natural frequencies of the retained modes (rad/s).
    pub natural_frequencies: Vec<f64>,
}

/// One post-processed point.
#[derive(Debug, Clone)]
pub struct FrcRow {
    /// The excitation frequency Ω (rad/s).
    pub omega: f64,
    /// Regular point, start, end, or a fold (turning point in Ω).
    pub kind: PointKind,
    /// Newton iterations of the corrector at this point.
    pub iterations: usize,
    /// `‖R‖₂` at the point, in the units of the element coordinates.
    pub residual: f64,
    /// One response per output, in the order of the model's outputs.
    pub outputs: Vec<PeriodicResponse>,
    /// The Floquet analysis of the point, when stability was asked for: its multipliers, or
    /// why they could not be computed.
    pub floquet: Option<Stability>,
    /// The H+2 check of the harmonic truncation at the point
    /// ([`crate::harmonic::hb::HbProblem::truncation`]): the share of the element motion the
    /// harmonics H+1, H+2 would carry; `None` when the problem gives no estimate.
    pub truncation: Option<f64>,
}

/// Where a branch was started.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(tag = "start", rename_all = "snake_case")]
pub enum BranchOrigin {
    /// From `omega_start` towards `omega_end`.
    LowEnd {
        /// The start frequency `omega_start` (rad/s).
        omega: f64,
    },
    /// From `omega_end` back towards `omega_start`.
    HighEnd {
        /// The start frequency `omega_end` (rad/s).
        omega: f64,
    },
    /// From the solution at a resonance of the linear structure, traced both ways.
    Resonance {
        /// The linear resonance it started at, Ω = ω_j/k (mode j met by loaded harmonic k; rad/s).
        omega: f64,
    },
    /// Switched onto at a branch point of another branch, along the null vector; `block` names
    /// the symmetry subspace it breaks into, when known.
    BranchPoint {
        /// Ω of the branch point (rad/s).
        omega: f64,
        /// The symmetry block the new branch breaks into, when known.
        block: Option<String>,
        /// Index of the branch it was switched from, among the branches found before.
        parent: usize,
        /// Direction along the null vector: +1 or −1.
        sign: i8,
    },
    /// On a problem without symmetry: started one step off branch `parent` where another
    /// sheet of solutions passes within a step of it (a sign change of the bordered
    /// determinant there, which is no branch point), and traced both ways.
    NearSheet {
        /// Ω of the first point of the new branch (rad/s).
        omega: f64,
        /// Index of the branch it was started beside, among the branches found before.
        parent: usize,
    },
}

impl BranchOrigin {
    /// A sentence saying how the branch was found.
    pub fn describe(&self) -> String {
        match self {
            BranchOrigin::LowEnd { omega } => {
                format!("continued from the low-frequency end, Ω = {omega:.6} rad/s")
            }
            BranchOrigin::HighEnd { omega } => {
                format!("continued back from the high-frequency end, Ω = {omega:.6} rad/s")
            }
            BranchOrigin::Resonance { omega } => {
                format!(
                    "started at the linear resonance Ω = {omega:.6} rad/s and continued both ways"
                )
            }
            BranchOrigin::BranchPoint { omega, block, parent, sign } => format!(
                "switched onto at the branch point Ω = {omega:.6} rad/s of branch {parent}{}, along {} the null vector",
                block.as_ref().map(|b| format!(" (breaking into the {b} subspace)")).unwrap_or_default(),
                if *sign > 0 { "+" } else { "−" }
            ),
            BranchOrigin::NearSheet { omega, parent } => format!(
                "started at Ω = {omega:.6} rad/s beside branch {parent}, where another sheet passes within a step of it (no symmetry: not a branch point), and continued both ways"
            ),
        }
    }
}

/// A bifurcation located between two neighbouring points of a branch.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Bifurcation {
    /// What crossed the unit circle.
    pub kind: BifurcationKind,
    /// A name for it: `fold`, `branch_point`, `period_doubling` or `neimark_sacker`.
    pub label: &'static str,
    /// Multipliers that crossed.
    pub multipliers: usize,
    /// Ω at the crossing, interpolated (rad/s).
    pub omega: f64,
    /// The crossing lies between row `after` of the branch and the next row whose multipliers
    /// were computed (normally `after + 1`).
    pub after: usize,
}

/// A traced branch with its post-processed rows.
#[derive(Debug, Clone)]
pub struct BranchResult {
    /// How the branch was started.
    pub origin: BranchOrigin,
    /// The traced branch: its points in the condensed unknowns, and how it ended.
    pub branch: Branch,
    /// One row per point of `branch`, in order.
    pub rows: Vec<FrcRow>,
    /// Bifurcations found from the multipliers (empty without stability).
    pub bifurcations: Vec<Bifurcation>,
}

/// The result of a frequency-response job.
#[derive(Debug, Clone)]
pub struct FrcResult {
    /// The traced branches, in the order they were found.
    pub branches: Vec<BranchResult>,
    /// Names of the model's outputs, in the order of each row's `outputs`.
    pub output_names: Vec<String>,
    /// Sizes and modal facts of the solved problem.
    pub info: ProblemInfo,
    /// Seconds spent building the problem and tracing, post-processing included.
    pub wall_time: f64,
    /// How the Floquet multipliers were asked for, `None` when stability was skipped.
    pub multipliers: Option<crate::analysis::stability::Multipliers>,
}

impl FrcResult {
    /// Every row of every branch, in order, with its branch index.
    pub fn rows(&self) -> impl Iterator<Item = (usize, &FrcRow)> {
        self.branches
            .iter()
            .enumerate()
            .flat_map(|(b, br)| br.rows.iter().map(move |r| (b, r)))
    }

    /// The first failure among the branches, if any.
    pub fn failure(&self) -> Option<&ContinuationError> {
        self.branches.iter().find_map(|b| match &b.branch.outcome {
            Outcome::Failed(e) => Some(e),
            Outcome::Finished(_) => None,
        })
    }
}

/// How a job is run.
#[derive(Debug, Clone, PartialEq)]
pub struct FrcOptions {
    /// Which branches to trace (default: all).
    pub search: BranchSearch,
    /// Floquet stability of every point, or `None` to skip it.
    pub stability: Option<StabilitySettings>,
}

impl FrcOptions {
    /// The same options with the multipliers computed by `m` (when stability is on).
    pub fn with_multipliers(mut self, m: crate::analysis::stability::Multipliers) -> Self {
        if let Some(s) = self.stability.as_mut() {
            s.multipliers = m;
        }
        self
    }
}

impl Default for FrcOptions {
    fn default() -> Self {
        Self {
            search: BranchSearch::All,
            stability: Some(StabilitySettings::default()),
        }
    }
}

/// Which branches to trace.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BranchSearch {
    /// Only the branch from `omega_start`.
    Single,
    /// Every branch reachable from the ends and from the linear resonances.
    All,
}

/// Why a job produced no branch at all.
#[derive(Debug, Error)]
pub enum FrcError {
    /// Building the condensed harmonic-balance problem failed.
    #[error("cannot set up the problem: {0}")]
    Build(#[from] BuildError),
    /// The continuation failed before it gave a branch (at its first point, or locating branch
    /// points).
    #[error(transparent)]
    Continuation(#[from] ContinuationError),
    /// Computing the outputs at the points failed.
    #[error("post-processing failed: {0}")]
    Post(#[from] HbError),
    /// A set-up error traced to the key of the configuration that causes it.
    #[error(transparent)]
    Setup(crate::config::ConfigError),
    /// The stability was asked for on a flexible track, which the Floquet analysis of the
    /// modal system does not include yet.
    #[error(transparent)]
    FlexibleTrack(#[from] crate::model::track::FlexibleTrackUnsupported),
}

/// Runs the job: builds the condensed problem, traces the branches and evaluates every output
/// at every point.
pub fn run(
    job: &FrcJob,
    options: &FrcOptions,
    observer: &mut dyn ContinuationObserver,
) -> Result<FrcResult, FrcError> {
    let t0 = std::time::Instant::now();
    let (mut problem, modes) =
        build_condensed(&job.model, &job.hb).map_err(|e| FrcError::Setup(job.setup_error(&e)))?;
    run_from(job, &mut problem, &modes, options, observer, t0)
}

/// [`run`] on a condensed problem built already (with [`build_condensed`] from `job`, and
/// `modes` its modal basis), for a caller that goes on using the problem at the traced
/// points (`verify`, shooting). `wall_time` counts from this call.
pub fn run_with(
    job: &FrcJob,
    problem: &mut CondensedHb,
    modes: &ModalBasis,
    options: &FrcOptions,
    observer: &mut dyn ContinuationObserver,
) -> Result<FrcResult, FrcError> {
    run_from(
        job,
        problem,
        modes,
        options,
        observer,
        std::time::Instant::now(),
    )
}

fn run_from(
    job: &FrcJob,
    problem: &mut CondensedHb,
    modes: &ModalBasis,
    options: &FrcOptions,
    observer: &mut dyn ContinuationObserver,
    t0: std::time::Instant,
) -> Result<FrcResult, FrcError> {
    if options.stability.is_some() {
        job.model.refuse_track(STABILITY, NO_STABILITY)?;
    }
    let info = ProblemInfo {
        dofs: job.model.system.dofs(),
        elements: job.model.elements.len(),
        unknowns: problem.unknowns(),
        harmonics: job.hb.harmonics,
        time_samples: problem.samples(),
        modes_retained: modes.retained,
        rigid_body_modes: modes.rigid,
        receptance: if problem.receptance().is_modal() {
            "modal"
        } else {
            "direct"
        },
        residual_correction: job.hb.residual_correction && problem.receptance().is_modal(),
        natural_frequencies: modes.omega[..modes.retained].to_vec(),
    };
    let floquet = options.stability.as_ref().map(|s| {
        let att = job.model.attachments();
        (
            FloquetProblem::for_condensed(
                modes,
                problem.receptance(),
                &att,
                &job.model.elements,
                job.hb.harmonics,
            )
            .with_quasi_static_above(
                job.continuation
                    .omega_start
                    .abs()
                    .max(job.continuation.omega_end.abs()),
                s.cut_tolerance,
            )
            .with_symmetry(&job.symmetry),
            s.clone(),
        )
    });
    // Every branch, then every point's outputs, on this thread.
    let mut curve = |observer: &mut dyn ContinuationObserver| -> Result<_, FrcError> {
        let mut traced = trace_branches(problem, &job.continuation, options.search, observer)?;
        if options.search == BranchSearch::All && !observer.stop_requested() {
            let switched =
                switch_branches(problem, &job.continuation, &traced, &job.symmetry, observer)?;
            traced.extend(switched);
        }
        let rows = traced
            .iter()
            .map(|(_, branch)| post_process(problem, branch))
            .collect::<Result<Vec<_>, _>>()?;
        Ok((traced, rows))
    };
    // With stability, the points are analysed beside the curve as they come.
    let (traced, all_rows, analysed) = match &floquet {
        Some((fp, s)) => {
            let (curve, analysed) =
                stability::trace_beside(fp, s, observer, curve, |out| match out {
                    Ok((traced, _)) => traced.iter().map(|(_, b)| b).collect(),
                    Err(_) => Vec::new(),
                });
            let (traced, rows) = curve?;
            (traced, rows, Some(analysed))
        }
        None => {
            let (traced, rows) = curve(observer)?;
            (traced, rows, None)
        }
    };
    let mut branches = Vec::new();
    for ((origin, branch), mut rows) in traced.into_iter().zip(all_rows) {
        let bifurcations = match (&floquet, &analysed) {
            (Some((fp, s)), Some(analysed)) => {
                let labels = analysed.labels_of(fp, s, &branch);
                for (r, f) in rows.iter_mut().zip(labels) {
                    r.floquet = Some(f);
                }
                bifurcations_of(&rows)
            }
            _ => Vec::new(),
        };
        branches.push(BranchResult {
            origin,
            branch,
            rows,
            bifurcations,
        });
    }
    Ok(FrcResult {
        branches,
        output_names: job.model.outputs.iter().map(|o| o.name.clone()).collect(),
        info,
        wall_time: t0.elapsed().as_secs_f64(),
        multipliers: options.stability.as_ref().map(|s| s.multipliers),
    })
}

/// True when the solution `x` at `omega` lies on `branch` (to 1e-6 of the scale).
/// Distance (in the branch's scaled units) within which a solution counts as lying on a
/// branch: well above the chord error of the polyline (a step of at most 0.02 turning by at
/// most 0.15 rad deviates from the curve by 4e-4), well below the first step (0.01) that a
/// branch switched onto at a branch point takes away from the old branch.
const ON_BRANCH: f64 = 1.5e-3;

/// True when the solution `(x, omega)` lies on the polyline of `branch`.
fn on_branch<P: HbProblem>(_problem: &mut P, branch: &Branch, omega: f64, x: &[f64]) -> bool {
    continuation::distance_to_polyline(branch, x, omega) <= ON_BRANCH
}

/// Traces the branches of a problem over the settings' range (see the module docs).
pub fn trace_branches<P: HbProblem>(
    problem: &mut P,
    settings: &ContinuationSettings,
    search: BranchSearch,
    observer: &mut dyn ContinuationObserver,
) -> Result<Vec<(BranchOrigin, Branch)>, ContinuationError> {
    let first = continuation::trace(problem, settings, observer)?;
    let scaling = first.scaling;
    let mut out = vec![(
        BranchOrigin::LowEnd {
            omega: settings.omega_start,
        },
        first,
    )];
    if search == BranchSearch::Single || observer.stop_requested() {
        return Ok(out);
    }
    // From the high end, unless the solution found there is already on a traced branch.
    let back = reversed(settings);
    let guess = problem.linear_solution(back.omega_start)?;
    if let Ok((x, _)) =
        continuation::solve_at(problem, back.omega_start, &guess, scaling, &settings.newton)
    {
        let known = out
            .iter()
            .any(|(_, br)| on_branch(problem, br, back.omega_start, &x));
        if !known {
            if let Ok(b) = continuation::trace_scaled(problem, &back, &x, scaling, observer) {
                out.push((
                    BranchOrigin::HighEnd {
                        omega: back.omega_start,
                    },
                    b,
                ));
            }
        }
    }
    // From every resonance in the range.
    let (lo, hi) = if settings.omega_start < settings.omega_end {
        (settings.omega_start, settings.omega_end)
    } else {
        (settings.omega_end, settings.omega_start)
    };
    let mut seen: Vec<f64> = Vec::new();
    for r in problem.resonances() {
        if observer.stop_requested() {
            break;
        }
        if r.omega <= lo
            || r.omega >= hi
            || seen.iter().any(|&w| (w - r.omega).abs() <= 1e-9 * r.omega)
        {
            continue;
        }
        seen.push(r.omega);
        let Ok(guess) = problem.linear_solution(r.omega) else {
            continue;
        };
        let Ok((x, _)) =
            continuation::solve_at(problem, r.omega, &guess, scaling, &settings.newton)
        else {
            continue;
        };
        if out
            .iter()
            .any(|(_, br)| on_branch(problem, br, r.omega, &x))
        {
            continue;
        }
        if let Some(b) = both_ways(problem, settings, r.omega, &x, scaling, observer) {
            out.push((BranchOrigin::Resonance { omega: r.omega }, b));
        }
    }
    Ok(out)
}

/// Locates the branch points of every branch in `found` and switches onto the branches that
/// cross there, both ways along the null vector; returns the new branches (those whose first
/// point does not already lie on a known branch: that point is found, and checked, before the
/// branch is traced).
///
/// A branch point is looked for only where it is generic (see [`crate::analysis::branching`]): on a
/// branch of a model with symmetry blocks, and on a branch of any other model that is
/// invariant under a permutation symmetry of its elements. On every other branch, a sign
/// change of the bordered determinant means that another sheet of solutions passes within a
/// step (an imperfect bifurcation): no branch point is reported there, but the point one step
/// off the branch along the null vector is corrected and, unless it lies on a known branch,
/// traced both ways like a resonance start ([`BranchOrigin::NearSheet`]).
pub fn switch_branches<P: HbProblem>(
    problem: &mut P,
    settings: &ContinuationSettings,
    found: &[(BranchOrigin, Branch)],
    blocks: &[crate::model::SymmetryBlock],
    observer: &mut dyn ContinuationObserver,
) -> Result<Vec<(BranchOrigin, Branch)>, ContinuationError> {
    let mut new: Vec<(BranchOrigin, Branch)> = Vec::new();
    let harmonics = problem.harmonics();
    let nc = crate::harmonic::aft::coefficient_count(harmonics);
    for (parent, (_, branch)) in found.iter().enumerate() {
        if observer.stop_requested() {
            break;
        }
        let generic = !blocks.is_empty()
            || crate::analysis::branching::permutation_symmetry(problem, branch, nc).is_some();
        let bps = crate::analysis::branching::branch_points(
            problem,
            branch,
            blocks,
            harmonics,
            &settings.newton,
        )?;
        for bp in bps {
            for sign in [1i8, -1] {
                let d: Vec<f64> = bp.direction.iter().map(|v| v * f64::from(sign)).collect();
                let Ok((x1, omega1)) = continuation::first_along(
                    problem,
                    settings,
                    &bp.point.unknowns,
                    bp.point.omega,
                    &d,
                    branch.scaling,
                ) else {
                    continue;
                };
                let known = found
                    .iter()
                    .chain(new.iter())
                    .any(|(_, br)| on_branch(problem, br, omega1, &x1));
                if known {
                    continue;
                }
                if generic {
                    let Ok(b) = continuation::trace_along(
                        problem,
                        settings,
                        &bp.point.unknowns,
                        bp.point.omega,
                        &d,
                        branch.scaling,
                        observer,
                    ) else {
                        continue;
                    };
                    new.push((
                        BranchOrigin::BranchPoint {
                            omega: bp.point.omega,
                            block: bp.block.clone(),
                            parent,
                            sign,
                        },
                        b,
                    ));
                } else if let Some(b) =
                    both_ways(problem, settings, omega1, &x1, branch.scaling, observer)
                {
                    new.push((
                        BranchOrigin::NearSheet {
                            omega: omega1,
                            parent,
                        },
                        b,
                    ));
                }
            }
        }
    }
    Ok(new)
}

fn reversed(s: &ContinuationSettings) -> ContinuationSettings {
    let mut b = s.clone();
    std::mem::swap(&mut b.omega_start, &mut b.omega_end);
    b
}

/// Traces from `(omega, x)` towards both ends of the range and joins the halves into one
/// branch, ordered from the low-frequency side; a closed loop is traced once.
fn both_ways<P: HbProblem>(
    problem: &mut P,
    settings: &ContinuationSettings,
    omega: f64,
    x: &[f64],
    scaling: Scaling,
    observer: &mut dyn ContinuationObserver,
) -> Option<Branch> {
    let fwd =
        continuation::trace_within(problem, settings, omega, 1.0, x, scaling, observer).ok()?;
    if fwd.outcome == Outcome::Finished(StopReason::ClosedLoop) {
        return Some(fwd);
    }
    let bwd =
        continuation::trace_within(problem, settings, omega, -1.0, x, scaling, observer).ok()?;
    let mut points: Vec<_> = bwd.points.into_iter().rev().collect();
    points.pop(); // the shared start point appears in both halves
    points.extend(fwd.points);
    let mut stats = fwd.stats;
    stats.points = points.len();
    stats.folds = points.iter().filter(|p| p.kind == PointKind::Fold).count();
    stats.newton_iterations += bwd.stats.newton_iterations;
    stats.jacobian_evaluations += bwd.stats.jacobian_evaluations;
    stats.factorizations += bwd.stats.factorizations;
    stats.rejected_steps += bwd.stats.rejected_steps;
    let outcome = match (&bwd.outcome, &fwd.outcome) {
        (Outcome::Failed(e), _) | (_, Outcome::Failed(e)) => Outcome::Failed(e.clone()),
        _ => fwd.outcome.clone(),
    };
    Some(Branch {
        points,
        outcome,
        stats,
        scaling,
    })
}

/// Rows within which a multiplier crossing +1 is attributed to a located fold: the Floquet
/// model's fold differs from the harmonic balance's by the time-discretisation error, a few
/// points at most.
const FOLD_NEIGHBOURHOOD: usize = 4;

/// The bifurcations between neighbouring rows, from the multipliers. At each fold located by
/// the continuation, one real multiplier crossing +1 nearby (within a few rows) is the `fold`;
/// any other multiplier crossing +1 (a symmetric structure's pitchforks beside its folds, or a
/// crossing away from any fold) is a `branch_point`. Rows whose multipliers were not computed
/// are passed over: the crossings are sought between neighbouring computed rows, and one found
/// across such rows is placed after the first of the two.
pub fn bifurcations_of(rows: &[FrcRow]) -> Vec<Bifurcation> {
    let mut crossings: Vec<(usize, BifurcationKind, usize, f64)> = Vec::new();
    let computed: Vec<(usize, &crate::analysis::stability::Floquet)> = rows
        .iter()
        .enumerate()
        .filter_map(|(i, r)| Some((i, r.floquet.as_ref()?.computed()?)))
        .collect();
    for pair in computed.windows(2) {
        let ((i, a), (j, b)) = (pair[0], pair[1]);
        for (kind, count) in bifurcation_between(a, b) {
            let f = crossing_fraction(a, b, kind);
            crossings.push((
                i,
                kind,
                count,
                rows[i].omega + f * (rows[j].omega - rows[i].omega),
            ));
        }
    }
    let folds: Vec<usize> = rows
        .iter()
        .enumerate()
        .filter(|(_, r)| r.kind == PointKind::Fold)
        .map(|(i, _)| i)
        .collect();
    let mut fold_claimed = vec![false; crossings.len()];
    for &f in &folds {
        let nearest = crossings
            .iter()
            .enumerate()
            .filter(|(k, c)| {
                c.1 == BifurcationKind::RealPlusOne
                    && !fold_claimed[*k]
                    && c.0.abs_diff(f) <= FOLD_NEIGHBOURHOOD
            })
            .min_by_key(|(_, c)| c.0.abs_diff(f))
            .map(|(k, _)| k);
        if let Some(k) = nearest {
            fold_claimed[k] = true;
        }
    }
    let mut out = Vec::new();
    for (k, &(after, kind, count, omega)) in crossings.iter().enumerate() {
        let mut push = |label: &'static str, multipliers: usize| {
            out.push(Bifurcation {
                kind,
                label,
                multipliers,
                omega,
                after,
            });
        };
        match kind {
            BifurcationKind::RealPlusOne if fold_claimed[k] => {
                push("fold", 1);
                if count > 1 {
                    push("branch_point", count - 1);
                }
            }
            BifurcationKind::RealPlusOne => push("branch_point", count),
            BifurcationKind::PeriodDoubling => push("period_doubling", count),
            BifurcationKind::NeimarkSacker => push("neimark_sacker", count),
        }
    }
    out
}

/// Evaluates every output at every point of a branch.
pub fn post_process<P: HbProblem>(
    problem: &mut P,
    branch: &Branch,
) -> Result<Vec<FrcRow>, HbError> {
    branch
        .points
        .iter()
        .map(|p| {
            let outs = problem.outputs(&p.unknowns, p.omega)?;
            let truncation = problem.truncation(&p.unknowns, p.omega)?;
            if let Some(o) = outs.iter().position(|c| c.iter().any(|v| !v.is_finite())) {
                return Err(HbError::NonFiniteResponse {
                    omega: p.omega,
                    output: o,
                });
            }
            Ok(FrcRow {
                omega: p.omega,
                kind: p.kind,
                iterations: p.iterations,
                residual: p.residual,
                outputs: outs
                    .into_iter()
                    .map(|c| PeriodicResponse {
                        coefficients: c,
                        omega: p.omega,
                    })
                    .collect(),
                floquet: None,
                truncation,
            })
        })
        .collect()
}
