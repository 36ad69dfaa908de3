//! The Floquet analyses of a curve's points, and how they run beside the continuation.
//!
//! [`stability_of`] analyses a branch's points in runs of [`STABILITY_RUN`] consecutive
//! points, in parallel over the runs; within a run each point starts from its predecessor's
//! resolution ([`FloquetProblem::floquet_after`]).
//!
//! The continuation is sequential: one thread corrects point after point, and the
//! post-processing follows on the same thread. [`trace_beside`] puts the pool's other threads
//! to work meanwhile. The continuation's observer hands each run of a branch's points on as
//! soon as the run is complete (or its branch ends), and the other threads analyse it while
//! the continuation goes on; the caller's thread joins them once its own work is done.
//!
//! When the branches are final, a run of a final branch takes the labels of a run analysed
//! beside whose points are exactly its own (parameter and unknowns bit for bit, in the same
//! order). At that moment the queue is replaced by the final branches' runs that are neither
//! analysed nor being analysed, so that no thread spends time on a run that no branch kept
//! (a branch traced both ways from a resonance joins its halves with one of them reversed,
//! and its runs do not line up with the reported ones). The labels are therefore those of
//! [`stability_of`] on the final branches, whatever became of the points that the
//! continuation reported, and the same on any number of threads.

use crate::analysis::stability::{
    Floquet, FloquetFailure, FloquetProblem, HillExponents, HillSettings, Multipliers, Stability,
    StabilitySettings,
};
use crate::continuation::{Branch, BranchPoint, ContinuationObserver, Event, PointKind};
use rayon::prelude::*;
use std::collections::{HashMap, VecDeque};
use std::sync::{Condvar, Mutex, PoisonError};

/// Consecutive points of a branch whose Floquet analyses run in sequence, each hinted by its
/// predecessor: long enough that the first, unhinted point of a run is a small share, short
/// enough that two threads share a branch of a few dozen points.
const STABILITY_RUN: usize = 16;

/// The points of a run: [`STABILITY_RUN`] with the exact monodromy, the audit period
/// [`StabilitySettings::audit_every`] with the Hill exponents (a run's first point is audited).
fn run_length(s: &StabilitySettings) -> usize {
    match s.multipliers {
        Multipliers::Exact => STABILITY_RUN,
        Multipliers::Hill => s.audit_every.max(1),
    }
}

/// The Floquet analysis of every point of a branch, in parallel over runs of
/// consecutive points (16, `STABILITY_RUN`, with the exact monodromy; the audit period with
/// the Hill exponents). Within a run each point starts from the one before it
/// ([`FloquetProblem::floquet_after`], [`FloquetProblem::hill`]).
pub fn stability_of(fp: &FloquetProblem, s: &StabilitySettings, branch: &Branch) -> Vec<Stability> {
    branch
        .points
        .par_chunks(run_length(s))
        .flat_map_iter(|run| analyse_run(fp, s, of_branch(run)))
        .collect()
}

/// The points of one run in order, each hinted by the one before it.
fn analyse_run<'p>(
    fp: &FloquetProblem,
    s: &StabilitySettings,
    points: impl IntoIterator<Item = (f64, &'p [f64])>,
) -> Vec<Stability> {
    if s.multipliers == Multipliers::Hill {
        return hill_run(fp, s, points);
    }
    let mut previous = None;
    points
        .into_iter()
        .map(|(omega, unknowns)| {
            let f = fp.floquet_after(unknowns, omega, s, previous);
            previous = f.as_ref().ok().filter(|f| !f.capped).map(|f| f.steps);
            f.into()
        })
        .collect()
}

/// The points of one run by the Hill exponents, each tracked from the one before it, audited
/// by the exact monodromy at the run's first point and at every event
/// ([`Multipliers::Hill`]): an audited point reports the exact multipliers, with the
/// disagreement of the largest |μ| in [`Floquet::audit`]. Where the Hill roots are not found
/// the point takes the exact monodromy, and the next point is tracked afresh.
fn hill_run<'p>(
    fp: &FloquetProblem,
    s: &StabilitySettings,
    points: impl IntoIterator<Item = (f64, &'p [f64])>,
) -> Vec<Stability> {
    let hs = HillSettings::default();
    let mut previous: Option<HillExponents> = None;
    let mut hint = None;
    let exact = |omega: f64, unknowns: &[f64], hint: &mut Option<usize>| {
        let f = fp.floquet_after(unknowns, omega, s, *hint);
        *hint = f
            .as_ref()
            .ok()
            .filter(|f| !f.capped)
            .map(|f| f.steps)
            .or(*hint);
        f
    };
    points
        .into_iter()
        .enumerate()
        .map(|(i, (omega, unknowns))| {
            let hill = fp.hill(unknowns, omega, s, &hs, previous.as_ref());
            let result: Result<Floquet, FloquetFailure> = match hill {
                Ok(h) => {
                    let f = &h.floquet;
                    let crossing = previous
                        .as_ref()
                        .is_some_and(|p| p.floquet.is_stable() != f.is_stable());
                    let near = (f.max_abs - 1.0).abs() <= s.audit_band || !f.counts_decided;
                    let out = if i == 0 || crossing || near {
                        match exact(omega, unknowns, &mut hint) {
                            Ok(mut e) => {
                                e.audit = Some((f.max_abs - e.max_abs).abs());
                                Ok(e)
                            }
                            // The monodromy's own failure: the Hill result stands.
                            Err(_) => Ok(f.clone()),
                        }
                    } else {
                        Ok(f.clone())
                    };
                    previous = Some(h);
                    out
                }
                Err(_) => {
                    previous = None;
                    exact(omega, unknowns, &mut hint)
                }
            };
            result.into()
        })
        .collect()
}

/// The parameter and unknowns of each point of a run, in order.
type RunPoints = Vec<(f64, Vec<f64>)>;

/// The parameter and unknowns of each of a branch's points.
fn of_branch(run: &[BranchPoint]) -> impl ExactSizeIterator<Item = (f64, &[f64])> {
    run.iter().map(|p| (p.omega, &p.unknowns[..]))
}

/// The parameter and unknowns of each point of a run handed on.
fn of_run(run: &RunPoints) -> impl ExactSizeIterator<Item = (f64, &[f64])> {
    run.iter().map(|(omega, x)| (*omega, &x[..]))
}

/// True when two sequences of points are the same, parameter and unknowns bit for bit, in the
/// same order.
fn same_points<'a, 'b>(
    a: impl ExactSizeIterator<Item = (f64, &'a [f64])>,
    b: impl ExactSizeIterator<Item = (f64, &'b [f64])>,
) -> bool {
    a.len() == b.len()
        && a.zip(b).all(|((oa, xa), (ob, xb))| {
            oa.to_bits() == ob.to_bits()
                && xa.len() == xb.len()
                && xa.iter().zip(xb).all(|(u, v)| u.to_bits() == v.to_bits())
        })
}

/// Runs `body` (the continuation, with the post-processing) on the caller's thread, feeding the
/// points that it reports to `observer` to the Floquet analyses on the pool's other threads,
/// and returns what `body` returns with the analyses done, for [`Analysed::labels_of`].
/// `finals` gives the final branches of what `body` returned: once `body` is done, the queue
/// holds the runs of those branches that are not analysed yet, and nothing else.
///
/// On a pool of one thread, or from within one of the pool's threads (curves traced in
/// parallel keep every thread busy already), `body` runs alone and every point is analysed
/// afterwards.
pub(super) fn trace_beside<R>(
    fp: &FloquetProblem,
    s: &StabilitySettings,
    observer: &mut dyn ContinuationObserver,
    body: impl FnOnce(&mut dyn ContinuationObserver) -> R,
    finals: impl FnOnce(&R) -> Vec<&Branch>,
) -> (R, Analysed) {
    let helpers = if rayon::current_thread_index().is_some() {
        0
    } else {
        rayon::current_num_threads().saturating_sub(1)
    };
    trace_with_helpers(helpers, fp, s, observer, body, finals)
}

/// [`trace_beside`] with `helpers` threads beside the caller's.
fn trace_with_helpers<R>(
    helpers: usize,
    fp: &FloquetProblem,
    s: &StabilitySettings,
    observer: &mut dyn ContinuationObserver,
    body: impl FnOnce(&mut dyn ContinuationObserver) -> R,
    finals: impl FnOnce(&R) -> Vec<&Branch>,
) -> (R, Analysed) {
    if helpers == 0 {
        return (body(observer), Analysed::default());
    }
    let beside = Beside {
        fp,
        s,
        queue: Mutex::new(Queue::default()),
        arrived: Condvar::new(),
        done: Mutex::new(Analysed::default()),
    };
    let out = std::thread::scope(|scope| {
        for _ in 0..helpers {
            scope.spawn(|| beside.work());
        }
        // Closed however `body` ends, so that no helper waits for ever.
        let _closing = CloseOnDrop(&beside);
        let mut feeding = Feeding {
            inner: observer,
            beside: &beside,
            run: Vec::new(),
        };
        let out = body(&mut feeding);
        feeding.hand_on();
        beside.keep_only(&finals(&out));
        beside.close();
        beside.work();
        out
    });
    let analysed = beside
        .done
        .into_inner()
        .unwrap_or_else(PoisonError::into_inner);
    (out, analysed)
}

/// The runs analysed beside the continuation, by the bits of their first point's parameter.
#[derive(Default)]
pub(super) struct Analysed {
    runs: HashMap<u64, Vec<(RunPoints, Vec<Stability>)>>,
}

impl Analysed {
    /// The labels of every point of `branch`, as [`stability_of`] gives them: each run's from
    /// the run analysed beside with exactly its points, the others analysed now, in parallel.
    pub(super) fn labels_of(
        &self,
        fp: &FloquetProblem,
        s: &StabilitySettings,
        branch: &Branch,
    ) -> Vec<Stability> {
        branch
            .points
            .par_chunks(run_length(s))
            .flat_map_iter(|run| match self.analysed_run(run) {
                Some(labels) => labels.to_vec(),
                None => analyse_run(fp, s, of_branch(run)),
            })
            .collect()
    }

    /// The labels of the run analysed beside whose points are exactly `run`'s, if any.
    fn analysed_run(&self, run: &[BranchPoint]) -> Option<&[Stability]> {
        self.runs
            .get(&run.first()?.omega.to_bits())?
            .iter()
            .find(|(points, _)| same_points(of_run(points), of_branch(run)))
            .map(|(_, labels)| &labels[..])
    }
}

/// The queue of runs handed on and the runs analysed, shared by the continuation's thread and
/// the helpers.
struct Beside<'a> {
    fp: &'a FloquetProblem,
    s: &'a StabilitySettings,
    queue: Mutex<Queue>,
    arrived: Condvar,
    done: Mutex<Analysed>,
}

#[derive(Default)]
struct Queue {
    runs: VecDeque<RunPoints>,
    /// The runs being analysed.
    busy: Vec<RunPoints>,
    /// No run will be handed on any more.
    closed: bool,
}

impl Beside<'_> {
    fn hand_on(&self, run: RunPoints) {
        let mut q = self.queue.lock().unwrap_or_else(PoisonError::into_inner);
        q.runs.push_back(run);
        drop(q);
        self.arrived.notify_one();
    }

    fn close(&self) {
        let mut q = self.queue.lock().unwrap_or_else(PoisonError::into_inner);
        q.closed = true;
        drop(q);
        self.arrived.notify_all();
    }

    /// Replaces the runs still queued by the runs of the final `branches` that are neither
    /// analysed nor being analysed. A queued run that no final branch holds would be analysed
    /// for nothing: a branch that was dropped, or a half of one traced both ways from a
    /// resonance, whose halves are joined with one of them reversed.
    fn keep_only(&self, branches: &[&Branch]) {
        let mut q = self.queue.lock().unwrap_or_else(PoisonError::into_inner);
        let done = self.done.lock().unwrap_or_else(PoisonError::into_inner);
        let needed: VecDeque<RunPoints> = branches
            .iter()
            .flat_map(|b| b.points.chunks(run_length(self.s)))
            .filter(|run| {
                done.analysed_run(run).is_none()
                    && !q
                        .busy
                        .iter()
                        .any(|r| same_points(of_run(r), of_branch(run)))
            })
            .map(|run| {
                of_branch(run)
                    .map(|(omega, x)| (omega, x.to_vec()))
                    .collect()
            })
            .collect();
        drop(done);
        q.runs = needed;
        drop(q);
        self.arrived.notify_all();
    }

    /// Analyses runs as they arrive, until the queue is closed and empty.
    fn work(&self) {
        loop {
            let run = {
                let mut q = self.queue.lock().unwrap_or_else(PoisonError::into_inner);
                loop {
                    if let Some(r) = q.runs.pop_front() {
                        q.busy.push(r.clone());
                        break Some(r);
                    }
                    if q.closed {
                        break None;
                    }
                    q = self.arrived.wait(q).unwrap_or_else(PoisonError::into_inner);
                }
            };
            let Some(run) = run else { return };
            let labels = analyse_run(self.fp, self.s, of_run(&run));
            let key = run[0].0.to_bits();
            // Into the analysed runs before out of the busy ones, so that `keep_only` always
            // sees the run in one of them.
            let mut done = self.done.lock().unwrap_or_else(PoisonError::into_inner);
            done.runs
                .entry(key)
                .or_default()
                .push((run.clone(), labels));
            drop(done);
            let mut q = self.queue.lock().unwrap_or_else(PoisonError::into_inner);
            if let Some(i) = q
                .busy
                .iter()
                .position(|r| same_points(of_run(r), of_run(&run)))
            {
                q.busy.swap_remove(i);
            }
        }
    }
}

struct CloseOnDrop<'b, 'a>(&'b Beside<'a>);

impl Drop for CloseOnDrop<'_, '_> {
    fn drop(&mut self) {
        self.0.close();
    }
}

/// The observer of the continuation: passes every event on to the caller's observer and the
/// points, run by run, to [`Beside`]. A run ends after [`STABILITY_RUN`] points, at the start
/// of the next branch, and when a run of the continuation stops.
struct Feeding<'b, 'a> {
    inner: &'b mut dyn ContinuationObserver,
    beside: &'b Beside<'a>,
    run: RunPoints,
}

impl Feeding<'_, '_> {
    fn hand_on(&mut self) {
        if !self.run.is_empty() {
            self.beside.hand_on(std::mem::take(&mut self.run));
        }
    }
}

impl ContinuationObserver for Feeding<'_, '_> {
    fn event(&mut self, event: &Event<'_>) {
        self.inner.event(event);
        match event {
            Event::Point { point, .. } => {
                if point.kind == PointKind::Start {
                    self.hand_on();
                }
                self.run.push((point.omega, point.unknowns.clone()));
                if self.run.len() == run_length(self.beside.s) {
                    self.hand_on();
                }
            }
            Event::Stop(_) => self.hand_on(),
            Event::Fold(_) | Event::Bifurcation(_) => {}
        }
    }

    fn stop_requested(&mut self) -> bool {
        self.inner.stop_requested()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::continuation::{Outcome, Silent, StopReason};
    use crate::harmonic::hb::build_condensed;
    use crate::jobs::frc::{trace_branches, BranchSearch};
    use std::path::Path;

    /// NLvib's example 02 (non-proportional damping, two folds): its branch from the low end
    /// and its Floquet problem as `frc` builds it.
    fn example() -> (Branch, FloquetProblem) {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/nlvib-02.toml");
        let job = crate::config::load_system_job(&path, &[]).expect("example");
        let (mut problem, modes) = build_condensed(&job.model, &job.hb).expect("problem");
        let mut traced = trace_branches(
            &mut problem,
            &job.continuation,
            BranchSearch::Single,
            &mut Silent,
        )
        .expect("branch");
        let fp = FloquetProblem::for_condensed(
            &modes,
            problem.receptance(),
            &job.model.attachments(),
            &job.model.elements,
            job.hb.harmonics,
        );
        (traced.remove(0).1, fp)
    }

    /// Reports `points` as one run of the continuation: a start, the others, a stop.
    fn replay(observer: &mut dyn ContinuationObserver, points: &[BranchPoint]) {
        for (i, p) in points.iter().enumerate() {
            let mut p = p.clone();
            if i == 0 {
                p.kind = PointKind::Start;
            }
            observer.event(&Event::Point {
                point: &p,
                progress: 0.0,
            });
        }
        observer.event(&Event::Stop(&Outcome::Finished(StopReason::ReachedEnd)));
    }

    /// The labels analysed beside a continuation are those of `stability_of` on the final
    /// branch, on any number of helpers, and with helpers every run of the final branch is
    /// analysed beside: taken as reported when the continuation reported the branch's points
    /// as they are, and queued once the curve is done when the reported runs do not line up
    /// (a branch whose first reported point was dropped; a branch traced both ways from a
    /// point, whose halves are joined with one of them reversed).
    #[test]
    fn labels_analysed_beside_are_those_of_the_final_branch() {
        let (branch, fp) = example();
        let s = StabilitySettings::default();
        let runs = |b: &Branch| b.points.len().div_ceil(STABILITY_RUN);
        assert!(runs(&branch) >= 8, "{} points", branch.points.len());
        let matched = |a: &Analysed, b: &Branch| {
            b.points
                .chunks(STABILITY_RUN)
                .filter(|r| a.analysed_run(r).is_some())
                .count()
        };
        let mut shorter = branch.clone();
        shorter.points.remove(0);
        // Traced both ways from the 40th point: the halves as reported, the branch joined.
        let split = 40;
        let backward: Vec<BranchPoint> = branch.points[..=split].iter().rev().cloned().collect();
        let forward = &branch.points[split..];
        // (what the continuation reports, the final branch)
        let cases: [(Vec<&[BranchPoint]>, &Branch); 3] = [
            (vec![&branch.points], &branch),
            // One point more reported at the start than the branch keeps.
            (vec![&branch.points], &shorter),
            (vec![forward, &backward], &branch),
        ];
        // The continuation's result carries its final branches, as `frc`'s does.
        fn finals(b: &Branch) -> Vec<&Branch> {
            vec![b]
        }
        for helpers in [0, 1, 2] {
            for (k, (reported, last)) in cases.iter().enumerate() {
                let body = |o: &mut dyn ContinuationObserver| {
                    for r in reported {
                        replay(o, r);
                    }
                    (*last).clone()
                };
                let (_, analysed) = trace_with_helpers(helpers, &fp, &s, &mut Silent, body, finals);
                assert_eq!(
                    analysed.labels_of(&fp, &s, last),
                    stability_of(&fp, &s, last),
                    "{helpers} helpers, case {k}"
                );
                let all = if helpers == 0 { 0 } else { runs(last) };
                assert_eq!(matched(&analysed, last), all, "{helpers} helpers, case {k}");
            }
        }
    }
    /// The Hill policy on NLvib's example 02 (non-proportional damping, two folds) against the
    /// exact monodromy at every point ([`stability_of`] with [`Multipliers::Exact`], an
    /// independent time integration): the same label at every point (the Hill module's tests
    /// measured the largest |μ| to 1e-7 along this branch, far inside the audit band, so no
    /// point is marginal here), the largest |μ| within 1e-6, the exact monodromy at the first
    /// point of every run and at each of the label changes (an audit, or the fall-back where a
    /// run's first Hill roots are not found), the disagreement of every audit within 1e-6, and
    /// fewer than a quarter of the points integrated.
    #[test]
    fn hill_labels_are_the_exact_labels() {
        let (branch, fp) = example();
        let exact = stability_of(&fp, &StabilitySettings::default(), &branch);
        let s = StabilitySettings {
            multipliers: Multipliers::Hill,
            ..StabilitySettings::default()
        };
        let hill = stability_of(&fp, &s, &branch);
        assert_eq!(hill.len(), exact.len());
        let (mut audits, mut changes, mut integrated) = (0, 0, 0);
        for (i, (h, e)) in hill.iter().zip(&exact).enumerate() {
            let (h, e) = (h.computed().expect("hill"), e.computed().expect("exact"));
            assert_eq!(h.is_stable(), e.is_stable(), "point {i}");
            assert!(
                (h.max_abs - e.max_abs).abs() < 1e-6,
                "point {i}: {} against {}",
                h.max_abs,
                e.max_abs
            );
            if let Some(d) = h.audit {
                audits += 1;
                assert!(d < 1e-6, "point {i}: audit {d:e}");
            }
            // The exact monodromy (an audit, or the fall-back where the Hill roots are not
            // found) at the first point of every run and at every label change.
            if i % s.audit_every == 0 {
                assert!(h.steps > 0, "point {i}: no exact monodromy");
            }
            if i > 0 && exact[i - 1].computed().expect("exact").is_stable() != e.is_stable() {
                changes += 1;
                assert!(
                    h.steps > 0,
                    "label change at point {i} without the monodromy"
                );
            }
            integrated += usize::from(h.steps > 0);
        }
        assert!(changes >= 2, "{changes} label changes");
        assert!(audits >= 1, "{audits} audits");
        // Most points are the Hill exponents alone.
        assert!(
            integrated * 4 < branch.points.len(),
            "{integrated} points integrated of {}",
            branch.points.len()
        );
    }
}
