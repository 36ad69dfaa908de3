//! `folds`: two-parameter continuation of the folds of the frequency response in (p, Ω), for
//! any numeric configuration key `p`, and the cusps where a pair of folds is born.
//!
//! 1. The condensed problem is seen as a family `R(x; Ω, p)` over the frequency and the key
//!    ([`family`]: exact for element coefficients, loads and modal damping ∝ `p`, rebuilt
//!    otherwise).
//! 2. At `seeds` values of `p` (the two ends of the range and evenly spaced values between),
//!    `frc`'s branch search ([`crate::jobs::frc::trace_branches`], and on a symmetric structure
//!    [`crate::jobs::frc::switch_branches`] for the branches that break the symmetry) traces the
//!    frequency response and locates its folds.
//! 3. Each fold that does not already lie on a traced fold curve is converged on the standard
//!    extended system ([`extended`]: `R = 0`, `∂R/∂x·v = 0`, `|v| = 1`) at its `p` from the
//!    null vector of the Jacobian, and continued by the pseudo-arclength driver of
//!    [`crate::continuation`] with `p` as the parameter, both ways from an interior seed, until
//!    it leaves the range of `p`, leaves the frequency band of the configuration
//!    (`continuation.omega_start…omega_end`), closes, or stops.
//! 4. The driver's turning points in `p` are the turning points of the fold curve; where the
//!    tangent's Ω part vanishes with its `p` part the curve has a cusp in the (p, Ω) plane:
//!    two folds meet and disappear there, and the bistable band (between the two folds at each
//!    `p`) closes.
//! 5. On a symmetric structure the symmetry-breaking branch points of the symmetric branches
//!    (located as `frc` locates them) are traced the same way, as [`CurveKind::BranchPoint`]
//!    curves: the solution restricted to the symmetric block and the null vector to the
//!    antisymmetric block whose determinant vanishes.
//!
//! Units: `p` in its own units, Ω in rad/s, the unknowns in metres (element coordinates).
//!
//! Besides [`family`] and [`extended`], the typed result and its errors (`result`), the tracing
//! of one curve (`trace`) and the classification of its turning points (`cusps`) are private
//! submodules; the job itself ([`run`], [`folds_at`]) is here.

pub mod extended;
pub mod family;

mod cusps;
mod result;
mod trace;

pub use result::{
    curve_failure, CurveKind, CurveStop, Cusp, FoldCurve, FoldPoint, FoldsError, FoldsJob,
    FoldsResult, SeedFailure, SeedReport, Subspaces, TurnKind,
};

use cusps::turning_points;
use trace::*;

use crate::config::{ConfigError, FrcJob};
use crate::continuation::{
    bordered, ContinuationError, ContinuationObserver, ContinuationSettings, FrequencyLens,
    PointKind, Scaling,
};
use crate::harmonic::hb::{
    condensed_from_modes, BuildError, CondensedHb, HbError, HbProblem, RebuildCause,
};
use crate::harmonic::response::PeriodicResponse;
use crate::jobs::frc::{self, BranchSearch};
use crate::jobs::parameter::{RebuildError, Rebuilder};
use crate::modes::modal::ModalBasis;
use extended::FoldSystem;
use faer::Mat;
use family::{Family, FamilyKind, RebuildFamily, ScaledFamily};
use rayon::prelude::*;

/// The reference model, its modes and the family that sees the key.
pub(super) struct Setup<'a> {
    pub(super) key: String,
    pub(super) kind: FamilyKind,
    pub(super) reference: FrcJob,
    pub(super) modes: ModalBasis,
    pub(super) p_ref: f64,
    pub(super) problem: CondensedHb,
    pub(super) build: &'a Rebuilder<'a>,
    pub(super) span: f64,
    pub(super) scaling: Scaling,
    pub(super) settings: ContinuationSettings,
}

impl<'a> Setup<'a> {
    #[expect(
        clippy::float_cmp,
        reason = "an empty range is one whose two ends are the same number; `p_ref` is one of p0, p1, copied: identity, not closeness"
    )]
    fn new(job: &FoldsJob<'a>) -> Result<Self, FoldsError> {
        let key = job.range.key.clone();
        let (p0, p1) = (job.range.start, job.range.end);
        if !(p0.is_finite() && p1.is_finite() && p0 != p1) {
            return Err(FoldsError::Range {
                key,
                start: p0,
                end: p1,
            });
        }
        let setup = |value: f64| {
            let key = key.clone();
            move |cause: ConfigError| FoldsError::Setup {
                key,
                start: p0,
                end: p1,
                value,
                cause: Box::new(cause),
            }
        };
        let p_ref = if p1.abs() >= p0.abs() { p1 } else { p0 };
        let p_other = if p_ref == p1 { p0 } else { p1 };
        let reference = (job.build)(p_ref).map_err(setup(p_ref))?;
        let other = (job.build)(p_other).map_err(setup(p_other))?;
        let modes = ModalBasis::new(&reference.model.system, reference.hb.modes)
            .map_err(BuildError::from)?;
        let kind = if job.force_rebuild {
            FamilyKind::Rebuild
        } else {
            family::detect(&reference, &other, &modes, p_ref, p_other)
        };
        let problem = condensed_from_modes(&reference.model, &modes, &reference.hb)?;
        // The unknowns' scale from the larger linear response of the two ends (the response
        // grows as the damping falls, so for a damping key the small end sets it; for the
        // element coefficients both ends share one linear response).
        let mut scaling = bordered::scaling_for(
            &mut FrequencyLens(&mut problem.clone()),
            &reference.continuation,
        )?;
        let mut at_other = match family::scaled_problem(
            &key,
            kind,
            &reference.model,
            &modes,
            &reference.hb,
            p_ref,
            p_other,
        ) {
            Some(c) => c?,
            None => crate::harmonic::hb::build_condensed(&other.model, &other.hb)?.0,
        };
        let s_other =
            bordered::scaling_for(&mut FrequencyLens(&mut at_other), &reference.continuation)?;
        if s_other.unknowns > scaling.unknowns {
            scaling = s_other;
        }
        let mut settings = reference.continuation.clone();
        settings.omega_start = p0;
        settings.omega_end = p1;
        let f = job.step_factor;
        settings.step *= f;
        settings.max_step *= f;
        settings.min_step *= f;
        Ok(Self {
            key,
            kind,
            reference,
            modes,
            p_ref,
            problem,
            build: job.build,
            span: p1 - p0,
            scaling,
            settings,
        })
    }

    /// The condensed problem at `p`.
    #[expect(
        clippy::float_cmp,
        reason = "the reference problem is kept for the exact value it was built at"
    )]
    fn problem_at(&self, p: f64) -> Result<CondensedHb, HbError> {
        if p == self.p_ref {
            return Ok(self.problem.clone());
        }
        let r = &self.reference;
        if let Some(c) = family::scaled_problem(
            &self.key,
            self.kind,
            &r.model,
            &self.modes,
            &r.hb,
            self.p_ref,
            p,
        ) {
            return c;
        }
        let err = |e: RebuildError| HbError::Rebuild {
            key: self.key.clone(),
            value: p,
            cause: RebuildCause::new(e),
        };
        let job = (self.build)(p).map_err(|e| err(e.into()))?;
        crate::harmonic::hb::build_condensed(&job.model, &job.hb)
            .map(|(c, _)| c)
            .map_err(|e| err(e.into()))
    }

    /// The outputs' Fourier coefficients at the fold `(x, Ω)` at `p`. With the elements ∝ `p`
    /// the outputs are `L − sN(x)` (`L` the linear response, `N` the elements' part at `p_r`),
    /// so `(1 − s) L + s y_r(x)` from the reference problem; with the loads ∝ `p`,
    /// `y_r(x) + (s − 1) L`; otherwise from the problem at `p`.
    fn outputs_at(&self, p: f64, x: &[f64], omega: f64) -> Result<Vec<Vec<f64>>, HbError> {
        let s = p / self.p_ref;
        let elements = match self.kind {
            FamilyKind::Elements => true,
            FamilyKind::Loads => false,
            _ => return self.problem_at(p)?.outputs(x, omega),
        };
        let mut c = self.problem.clone();
        let lin = c.outputs(&vec![0.0; x.len()], omega)?;
        let at = c.outputs(x, omega)?;
        Ok(lin
            .iter()
            .zip(&at)
            .map(|(l, y)| {
                l.iter()
                    .zip(y)
                    .map(|(l, y)| {
                        if elements {
                            (1.0 - s) * l + s * y
                        } else {
                            y + (s - 1.0) * l
                        }
                    })
                    .collect()
            })
            .collect())
    }

    fn band(&self) -> (f64, f64) {
        let c = &self.reference.continuation;
        bordered::ordered(c.omega_start, c.omega_end)
    }
}

/// Runs `f` on the fold system of the setup's family.
pub(super) fn with_system<R>(
    setup: &Setup<'_>,
    f: impl for<'b> FnOnce(&mut FoldSystem<Box<dyn Family + 'b>>) -> R,
) -> R {
    let problem_at = |p: f64| setup.problem_at(p);
    let family: Box<dyn Family + '_> = match setup.kind {
        FamilyKind::Elements | FamilyKind::Loads => Box::new(ScaledFamily::new(
            setup.problem.clone(),
            setup.p_ref,
            setup.kind == FamilyKind::Elements,
            setup.span,
        )),
        FamilyKind::Damping | FamilyKind::Rebuild => Box::new(RebuildFamily::new(
            &problem_at,
            setup.span,
            (setup.p_ref, setup.problem.clone()),
        )),
    };
    let mut system = FoldSystem::new(family, setup.scaling.unknowns, setup.scaling.omega);
    f(&mut system)
}

impl<F: Family + ?Sized> Family for Box<F> {
    fn unknowns(&self) -> usize {
        (**self).unknowns()
    }
    fn evaluate(
        &mut self,
        x: &[f64],
        omega: f64,
        p: f64,
        r: &mut [f64],
        jx: &mut Mat<f64>,
        jw: &mut [f64],
        jp: Option<&mut [f64]>,
    ) -> Result<(), HbError> {
        (**self).evaluate(x, omega, p, r, jx, jw, jp)
    }
    fn jacobian_p_times(
        &mut self,
        x: &[f64],
        omega: f64,
        p: f64,
        v: &[f64],
        out: &mut [f64],
    ) -> Result<bool, HbError> {
        (**self).jacobian_p_times(x, omega, p, v, out)
    }
    fn p_step(&self) -> f64 {
        (**self).p_step()
    }
}

/// Runs the job (see the module docs).
pub fn run(
    job: &FoldsJob<'_>,
    observer: &mut dyn ContinuationObserver,
) -> Result<FoldsResult, FoldsError> {
    let t0 = std::time::Instant::now();
    if job.seeds < 2 {
        return Err(FoldsError::Seeds {
            key: job.range.key.clone(),
            seeds: job.seeds,
        });
    }
    let setup = Setup::new(job)?;
    let (p0, p1) = (job.range.start, job.range.end);
    let values: Vec<f64> = (0..job.seeds)
        .map(|i| {
            if i + 1 == job.seeds {
                p1
            } else {
                p0 + (p1 - p0) * i as f64 / (job.seeds - 1) as f64
            }
        })
        .collect();
    let scaling = curve_scaling(&setup);
    let mut trace_time = 0.0;
    let mut seeds = Vec::new();
    let mut raw: Vec<Traced> = Vec::new();
    let mut interrupted = false;
    with_system(&setup, |system| {
        for &p in &values {
            if observer.stop_requested() {
                interrupted = true;
                break;
            }
            let mut report = SeedReport {
                value: p,
                folds: 0,
                branch_points: 0,
                started: 0,
                covered: 0,
                failed: Vec::new(),
                error: None,
                early_stops: Vec::new(),
            };
            let mut problem = match setup.problem_at(p) {
                Ok(c) => c,
                Err(e) => {
                    report.error = Some(ContinuationError::Evaluation(e));
                    seeds.push(report);
                    continue;
                }
            };
            let branches = match frc::trace_branches(
                &mut problem,
                &setup.reference.continuation,
                BranchSearch::All,
                &mut *observer,
            ) {
                Ok(b) => b,
                Err(e) => {
                    report.error = Some(e);
                    seeds.push(report);
                    continue;
                }
            };
            // The branches that break the symmetry, switched onto at its branch points, as
            // `frc` traces them: their folds are folds of the asymmetric responses.
            let switched = if setup.reference.symmetry.is_empty() || observer.stop_requested() {
                Vec::new()
            } else {
                match frc::switch_branches(
                    &mut problem,
                    &setup.reference.continuation,
                    &branches,
                    &setup.reference.symmetry,
                    &mut *observer,
                ) {
                    Ok(b) => b,
                    Err(e) => {
                        report.error = Some(e);
                        seeds.push(report);
                        continue;
                    }
                }
            };
            report.early_stops = branches
                .iter()
                .chain(&switched)
                .filter(|(_, b)| !b.outcome.is_complete())
                .map(|(_, b)| b.outcome.clone())
                .collect();
            let mut starts: Vec<CurveSeed> = Vec::new();
            for q in branches
                .iter()
                .chain(&switched)
                .flat_map(|(_, b)| b.points.iter())
            {
                if q.kind == PointKind::Fold {
                    let (block, sub) = subspaces_for(&setup, &q.unknowns);
                    starts.push(CurveSeed {
                        kind: CurveKind::Fold,
                        x: q.unknowns.clone(),
                        omega: q.omega,
                        block,
                        sub,
                    });
                }
            }
            report.folds = starts.len();
            match symmetry_breaking_points(&setup, &mut problem, &branches) {
                Ok(bps) => {
                    report.branch_points = bps.len();
                    starts.extend(bps);
                }
                Err(e) => report.failed.push(SeedFailure::BranchPoints(e)),
            }
            for CurveSeed {
                kind,
                x,
                omega,
                block,
                sub,
            } in starts
            {
                if observer.stop_requested() {
                    interrupted = true;
                    break;
                }
                // Only curves of the same kind can already hold this seed (a branch point can
                // lie within rounding of a fold: with weakly coupled bogies each fold of the
                // symmetric branch is one).
                let traced: Vec<_> = raw
                    .iter()
                    .filter(|c| c.kind == kind)
                    .map(|c| {
                        (
                            c.subspaces.clone(),
                            c.points
                                .iter()
                                .map(|q| (q.value, q.state.clone()))
                                .collect(),
                        )
                    })
                    .collect();
                let known = states_at(system, &setup.settings, scaling, &traced, p);
                if known
                    .iter()
                    .any(|(_, w, _)| (w - omega).abs() <= 1e-7 * omega.abs())
                {
                    report.covered += 1;
                    continue;
                }
                system.restrict(sub.clone());
                let z = match converge_seed(system, &setup.settings, scaling, p, &x, omega) {
                    Ok(z) => z,
                    Err(f) => {
                        report.failed.push(f);
                        continue;
                    }
                };
                let t = std::time::Instant::now();
                match trace_curve(system, &setup, p, &z, &mut *observer) {
                    Ok((points, stops, stats)) => {
                        report.started += 1;
                        raw.push(Traced {
                            kind,
                            seed: (p, omega),
                            block,
                            subspaces: sub,
                            points,
                            stops,
                            stats,
                        });
                    }
                    Err(source) => report.failed.push(SeedFailure::Trace { omega, source }),
                }
                system.restrict(None);
                trace_time += t.elapsed().as_secs_f64();
            }
            seeds.push(report);
        }
    });
    // Post-processing: the outputs at every fold point, with the problem at its `p`.
    let mut curves = Vec::new();
    for t in raw {
        let rows: Vec<Result<FoldPoint, HbError>> = t
            .points
            .par_iter()
            .map(|q| {
                let outputs = setup
                    .outputs_at(q.value, &q.x, q.omega)?
                    .into_iter()
                    .map(|coefficients| PeriodicResponse {
                        coefficients,
                        omega: q.omega,
                    })
                    .collect();
                Ok(FoldPoint {
                    value: q.value,
                    omega: q.omega,
                    unknowns: q.x.clone(),
                    state: q.state.clone(),
                    omega_rate: q.rate,
                    kind: q.kind,
                    iterations: q.iterations,
                    residual: q.residual,
                    outputs,
                })
            })
            .collect();
        curves.push(FoldCurve {
            kind: t.kind,
            seed: t.seed,
            block: t.block,
            subspaces: t.subspaces,
            points: rows.into_iter().collect::<Result<Vec<_>, _>>()?,
            stops: t.stops,
            stats: t.stats,
        });
    }
    let cusps = turning_points(&curves);
    Ok(FoldsResult {
        key: setup.key.clone(),
        range: (p0, p1),
        family: setup.kind,
        band: setup.band(),
        seeds,
        curves,
        cusps,
        output_names: setup
            .reference
            .model
            .outputs
            .iter()
            .map(|o| o.name.clone())
            .collect(),
        interrupted,
        trace_time,
        wall_time: t0.elapsed().as_secs_f64(),
    })
}

/// Every fold frequency (rad/s) of the traced curves at `p`, with the curve it lies on: the
/// extended system solved at fixed `p` from the curves' points around it (a check of the
/// curves against independently located folds).
pub fn folds_at(
    job: &FoldsJob<'_>,
    result: &FoldsResult,
    p: f64,
) -> Result<Vec<(usize, f64)>, FoldsError> {
    let setup = Setup::new(job)?;
    let scaling = curve_scaling(&setup);
    let curves: Vec<_> = result
        .curves
        .iter()
        .map(|c| {
            (
                c.subspaces.clone(),
                c.points
                    .iter()
                    .map(|q| (q.value, q.state.clone()))
                    .collect(),
            )
        })
        .collect();
    Ok(with_system(&setup, |system| {
        states_at(system, &setup.settings, scaling, &curves, p)
            .into_iter()
            .map(|(c, w, _)| (c, w))
            .collect()
    }))
}
