//! The driver: runs the pseudo-arclength method step by step on a resumable [`BranchState`],
//! decides where the branch stops, and tells observers what happened. The library prints
//! nothing; the command line's progress bar is an observer.

use super::branch::{
    Branch, BranchPoint, ContinuationError, CorrectorFailure, Outcome, PointKind, StopReason,
};
use super::method::{dot, next_step, norm2, passes_near, range_of, resonance_cap};
use super::method::{resonances_within, Corrected, PseudoArclength};
use super::problem::ContinuationProblem;
use super::settings::Predictor;
use crate::harmonic::hb::Resonance;

/// What a run reports to its observers, as it happens.
#[derive(Debug, Clone, Copy)]
pub enum Event<'a> {
    /// A point was added to the branch; `progress` ∈ [0, 1] is the share of the range
    /// covered so far.
    Point {
        /// The new point.
        point: &'a BranchPoint,
        /// Share of the range covered so far, in [0, 1].
        progress: f64,
    },
    /// A fold was located (it is also reported as a point).
    Fold(&'a BranchPoint),
    /// A branch point was located on a traced branch (by the branch switching of `frc`).
    Bifurcation(&'a BranchPoint),
    /// The run ended.
    Stop(&'a Outcome),
}

/// Receives the events of a run.
pub trait ContinuationObserver {
    /// Called for each point added to the branch; `progress` ∈ [0, 1] is the share of the
    /// range covered so far.
    fn point(&mut self, _point: &BranchPoint, _progress: f64) {}
    /// Called for every event; by default it passes the points on to [`Self::point`].
    fn event(&mut self, event: &Event<'_>) {
        if let Event::Point { point, progress } = event {
            self.point(point, *progress);
        }
    }
    /// Asked before every step: `true` stops the run with [`ContinuationError::Interrupted`],
    /// keeping the points computed so far (an interrupt from the user, a time budget).
    fn stop_requested(&mut self) -> bool {
        false
    }
}

/// An observer that does nothing.
pub struct Silent;
impl ContinuationObserver for Silent {}

/// Everything a run needs to go on from where it is: the last point with its tangent, the
/// previous point (for the secant), the next step, and the points so far.
#[derive(Debug, Clone)]
pub struct BranchState {
    /// The points so far, in order.
    pub points: Vec<BranchPoint>,
    current: Corrected,
    previous_y: Option<Vec<f64>>,
    first_y: Vec<f64>,
    ds: f64,
    travelled: f64,
    progress: f64,
    /// The initial direction in the parameter (±1), which decides which boundary is the end.
    dir_sign: f64,
    start: f64,
    /// Scaled points kept every [`ANCHOR_SPACING`] of arclength, with their tangent and the
    /// arclength travelled when kept, for [`StopReason::Retraced`].
    anchors: Vec<(Vec<f64>, Vec<f64>, f64)>,
}

/// Arclength (scaled units) between two anchors of [`BranchState`]: five of the default
/// largest steps, so that a revisited stretch meets an anchor every few steps.
const ANCHOR_SPACING: f64 = 0.1;

/// Arclength (scaled units) that must separate an anchor from the current point before a
/// passage near it counts as a revisit: twenty of the default largest steps (0.02), beyond
/// the tip of any fold the step control lets through (a turn of at most 0.15 rad per step
/// bends the curve on a radius of at least step/0.15, so the two sides of a fold are a
/// couple of radii apart in arclength before they come within a quarter step of each other).
const REVISIT_ARCLENGTH: f64 = 0.4;

/// Cosine of the largest angle between the tangent at an anchor and the current chord for a
/// passage near it to count as a revisit (a revisit runs along the same curve, up to the
/// sense; two sheets merely crossing near each other do not): cos 0.3 rad.
const REVISIT_COS: f64 = 0.955;

/// The driver of one run.
pub struct Driver<'s, L> {
    /// The pseudo-arclength method, with its problem, settings and work counters.
    pub method: PseudoArclength<'s, L>,
    resonances: Vec<Resonance>,
}

/// The result of one step.
pub enum Step {
    /// The branch goes on.
    Continue,
    /// The run ended.
    Stop(Outcome),
}

impl<'s, L: ContinuationProblem> Driver<'s, L> {
    /// A driver over the method's settings' range.
    pub fn new(method: PseudoArclength<'s, L>) -> Self {
        let (lo, hi) = range_of(method.settings);
        let resonances = resonances_within(&method.lens, lo, hi);
        Self { method, resonances }
    }

    /// Starts a branch at the corrected point `first` (with its oriented tangent), setting off
    /// towards `dir_sign`·p; reports the first point.
    pub fn begin(
        &mut self,
        first: Corrected,
        dir_sign: f64,
        observer: &mut dyn ContinuationObserver,
    ) -> Result<BranchState, ContinuationError> {
        let m = &mut self.method;
        let n = m.n;
        let start = first.y[n] * m.scaling.omega;
        let p = m.make_point(&first, 0.0, PointKind::Start)?;
        observer.event(&Event::Point {
            point: &p,
            progress: 0.0,
        });
        let ds = resonance_cap(
            m.settings.step,
            &first,
            n,
            &self.resonances,
            m.settings,
            m.scaling,
        )
        .max(m.settings.min_step);
        Ok(BranchState {
            points: vec![p],
            first_y: first.y.clone(),
            current: first,
            previous_y: None,
            ds,
            travelled: 0.0,
            progress: 0.0,
            dir_sign,
            start,
            anchors: Vec::new(),
        })
    }

    fn progress_of(&self, state: &BranchState, p: f64) -> f64 {
        let (lo, hi) = range_of(self.method.settings);
        let ahead = if state.dir_sign > 0.0 { hi } else { lo };
        let span = ahead - state.start;
        if span == 0.0 {
            1.0
        } else {
            ((p - state.start) / span).clamp(0.0, 1.0)
        }
    }

    fn push(
        &mut self,
        state: &mut BranchState,
        c: &Corrected,
        step: f64,
        kind: PointKind,
        progress: f64,
        observer: &mut dyn ContinuationObserver,
    ) -> Result<(), ContinuationError> {
        let p = self.method.make_point(c, step, kind)?;
        observer.event(&Event::Point {
            point: &p,
            progress,
        });
        if kind == PointKind::Fold {
            observer.event(&Event::Fold(&p));
        }
        state.points.push(p);
        Ok(())
    }

    /// One predictor–corrector step from the state's last point: predict, correct (halving
    /// the step on failure or on an excessive turn), locate a fold crossed, finish exactly on
    /// a boundary that the step crosses, detect a closed loop, and choose the next step.
    pub fn step(
        &mut self,
        state: &mut BranchState,
        observer: &mut dyn ContinuationObserver,
    ) -> Step {
        match self.try_step(state, observer) {
            Ok(s) => s,
            Err(e) => Step::Stop(Outcome::Failed(e)),
        }
    }

    #[expect(
        clippy::float_cmp,
        reason = "`boundary` is one of the two range ends, copied: identity, not closeness"
    )]
    fn try_step(
        &mut self,
        state: &mut BranchState,
        observer: &mut dyn ContinuationObserver,
    ) -> Result<Step, ContinuationError> {
        let settings = self.method.settings;
        let scaling = self.method.scaling;
        let n = self.method.n;
        let (lo, hi) = range_of(settings);
        let ahead = if state.dir_sign > 0.0 { hi } else { lo };
        if state.points.len() >= settings.max_points {
            return Ok(Step::Stop(Outcome::Finished(StopReason::MaxPoints)));
        }
        if observer.stop_requested() {
            return Ok(Step::Stop(Outcome::Failed(
                ContinuationError::Interrupted {
                    omega: state.current.y[n] * scaling.omega,
                },
            )));
        }
        let current = &state.current;
        let direction: Vec<f64> = match (settings.predictor, &state.previous_y) {
            (Predictor::Secant, Some(prev)) => {
                let d: Vec<f64> = current.y.iter().zip(prev).map(|(a, b)| a - b).collect();
                let nd = norm2(&d);
                if nd > 0.0 {
                    d.into_iter().map(|v| v / nd).collect()
                } else {
                    current.tangent.clone()
                }
            }
            _ => current.tangent.clone(),
        };
        let cos_max = settings.max_angle.cos();
        // Predict and correct, halving the step on failure or on an excessive turn.
        let (next, used) = loop {
            let ds = state.ds;
            let current = &state.current;
            let guess: Vec<f64> = current
                .y
                .iter()
                .zip(&direction)
                .map(|(y, d)| y + ds * d)
                .collect();
            let origin = current.y.clone();
            let attempt = self.method.correct(&origin, &direction, ds, &guess);
            let failure = match attempt {
                Ok(c) => {
                    let turn = dot(&c.tangent, &state.current.tangent);
                    if turn >= cos_max || ds <= 2.0 * settings.min_step {
                        break (c, ds);
                    }
                    CorrectorFailure::Turned {
                        angle: turn.clamp(-1.0, 1.0).acos(),
                        max_angle: settings.max_angle,
                    }
                }
                Err(e) => CorrectorFailure::Newton(e),
            };
            self.method.stats.rejected_steps += 1;
            state.ds *= 0.5;
            if state.ds < settings.min_step {
                let omega = state.current.y[n] * scaling.omega;
                return Ok(Step::Stop(Outcome::Failed(
                    ContinuationError::StepTooSmall {
                        omega,
                        min_step: settings.min_step,
                        step: ds,
                        last: failure,
                    },
                )));
            }
        };

        // Fold: the parameter part of the tangent changed sign.
        if next.tangent[n] * state.current.tangent[n] < 0.0 {
            let current = state.current.clone();
            if let Some(fold) = self.method.locate_fold(&current, &next, &direction) {
                let progress = state.progress;
                self.push(state, &fold, used, PointKind::Fold, progress, observer)?;
            }
        }

        // Leaving the range: finish exactly on the boundary.
        let omega_next = next.y[n] * scaling.omega;
        let omega_now = state.current.y[n] * scaling.omega;
        let crossing = if omega_next >= hi && omega_now < hi {
            Some(hi)
        } else if omega_next <= lo && omega_now > lo {
            Some(lo)
        } else {
            None
        };
        if crossing.is_none() && !(lo..=hi).contains(&omega_next) {
            // The branch leaves the range from a point on its boundary (a branch switched onto
            // at an end point): it stops there.
            let boundary = if omega_next > hi { hi } else { lo };
            return Ok(Step::Stop(Outcome::Finished(if boundary == ahead {
                StopReason::ReachedEnd
            } else {
                StopReason::LeftRange { omega: boundary }
            })));
        }
        if let Some(boundary) = crossing {
            let frac = (boundary - omega_now) / (omega_next - omega_now);
            let guess: Vec<f64> = state.current.y[..n]
                .iter()
                .zip(&next.y[..n])
                .map(|(a, b)| a + frac * (b - a))
                .collect();
            let (end_y, its) = match self.method.solve_fixed(&guess, boundary) {
                Ok(v) => v,
                Err(failure) => {
                    // Never write the overshooting point as if it were on the boundary.
                    return Ok(Step::Stop(Outcome::Failed(
                        ContinuationError::EndNotConverged {
                            omega: boundary,
                            failure,
                        },
                    )));
                }
            };
            let mut y = end_y;
            y.push(boundary / scaling.omega);
            // The end point's own tangent (the overshooting point's would flip the sign of
            // the bordered determinant there and fake a branch point at the boundary).
            let sign = if next.tangent[n] >= 0.0 { 1.0 } else { -1.0 };
            let tangent = self
                .method
                .tangent_at(&y, sign)
                .unwrap_or_else(|_| next.tangent.clone());
            let end = Corrected {
                y,
                tangent,
                iterations: its,
                residual: None,
            };
            self.push(state, &end, used, PointKind::End, 1.0, observer)?;
            return Ok(Step::Stop(Outcome::Finished(if boundary == ahead {
                StopReason::ReachedEnd
            } else {
                StopReason::LeftRange { omega: boundary }
            })));
        }

        let progress = state.progress.max(self.progress_of(state, omega_next));
        state.progress = progress;
        self.push(state, &next, used, PointKind::Regular, progress, observer)?;
        state.travelled += used;
        if state.travelled > 4.0 * settings.step
            && passes_near(&state.first_y, &state.current.y, &next.y)
        {
            return Ok(Step::Stop(Outcome::Finished(StopReason::ClosedLoop)));
        }
        if revisits(state, &next.y) {
            return Ok(Step::Stop(Outcome::Finished(StopReason::Retraced {
                omega: omega_next,
            })));
        }
        let last_anchor = state.anchors.last().map_or(f64::NEG_INFINITY, |a| a.2);
        if state.travelled - last_anchor >= ANCHOR_SPACING {
            state
                .anchors
                .push((next.y.clone(), next.tangent.clone(), state.travelled));
        }

        // Step control: Newton effort and turning angle.
        let turn = dot(&next.tangent, &state.current.tangent)
            .clamp(-1.0, 1.0)
            .acos();
        state.ds = next_step(
            used,
            next.iterations,
            turn,
            &next,
            n,
            &self.resonances,
            settings,
            scaling,
        );
        state.previous_y = Some(std::mem::replace(&mut state.current, next).y);
        Ok(Step::Continue)
    }

    /// Steps until the run ends, then reports the stop.
    pub fn run(
        &mut self,
        state: &mut BranchState,
        observer: &mut dyn ContinuationObserver,
    ) -> Outcome {
        let outcome = loop {
            if let Step::Stop(o) = self.step(state, observer) {
                break o;
            }
        };
        observer.event(&Event::Stop(&outcome));
        outcome
    }

    /// The branch of a finished run.
    pub fn finish(self, state: BranchState, outcome: Outcome) -> Branch {
        let mut stats = self.method.stats;
        stats.points = state.points.len();
        stats.folds = state
            .points
            .iter()
            .filter(|p| p.kind == PointKind::Fold)
            .count();
        Branch {
            points: state.points,
            outcome,
            stats,
            scaling: self.method.scaling,
        }
    }
}

/// True ([`StopReason::Retraced`]) when the chord from the state's current point to `next` passes
/// near an anchor kept at least [`REVISIT_ARCLENGTH`] earlier, running along the curve there
/// (the anchor's tangent within 0.3 rad of the chord, either sense).
fn revisits(state: &BranchState, next: &[f64]) -> bool {
    let a = &state.current.y;
    let chord: Vec<f64> = next.iter().zip(a).map(|(x, y)| x - y).collect();
    let len = norm2(&chord);
    if len == 0.0 {
        return false;
    }
    state
        .anchors
        .iter()
        .filter(|(_, _, s)| state.travelled - s > REVISIT_ARCLENGTH)
        .any(|(p, t, _)| passes_near(p, a, next) && dot(t, &chord).abs() >= REVISIT_COS * len)
}
