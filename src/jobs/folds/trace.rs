//! The tracing of one fold curve: a fold located on a seed's frequency response is converged
//! on the extended system at its `p` and continued in `p` (pseudo-arclength, `p` scaled by its
//! span) until it leaves the range of `p` or the frequency band, closes or stops; and the
//! symmetry-breaking branch points that seed the branch-point curves.

use super::extended::{null_vector, FoldSystem};
use super::family::{Family, ScaledFamily};
use super::result::*;
use super::Setup;
use crate::continuation::{
    self, bordered, Branch, BranchPoint, ContinuationError, ContinuationObserver,
    ContinuationSettings, ContinuationStats, Event, Outcome, PointKind, PseudoArclength, Scaling,
};
use crate::harmonic::hb::{CondensedHb, HbError, HbProblem};
use crate::jobs::frc;
use faer::Mat;

/// A traced curve's subspaces and its points `(p, extended state)`.
pub(super) type CurveStates = (Option<Subspaces>, Vec<(f64, Vec<f64>)>);

/// The scaling of the fold continuation: the extended unknowns are scaled already, `p` by its
/// span.
pub(super) fn curve_scaling(setup: &Setup<'_>) -> Scaling {
    Scaling {
        unknowns: 1.0,
        omega: setup.span.abs(),
        residual: 1.0,
    }
}

/// Forwards events to the caller's observer and stops the run when the fold curve leaves the
/// frequency band.
pub(super) struct BandObserver<'o> {
    pub(super) inner: &'o mut dyn ContinuationObserver,
    /// Index of `w = Ω/s_Ω` in the state.
    pub(super) w_index: usize,
    pub(super) sw: f64,
    pub(super) band: (f64, f64),
    pub(super) left: Option<f64>,
}

impl ContinuationObserver for BandObserver<'_> {
    fn event(&mut self, event: &Event<'_>) {
        if let Event::Point { point, .. } = event {
            let omega = point.unknowns[self.w_index] * self.sw;
            if !(self.band.0..=self.band.1).contains(&omega) {
                self.left = Some(omega);
            }
        }
        self.inner.event(event);
    }
    fn stop_requested(&mut self) -> bool {
        self.left.is_some() || self.inner.stop_requested()
    }
}

/// The fold's extended state at `p` from the frequency-response fold `(x, Ω)`: the null vector
/// of the Jacobian there, then Newton on the extended system at fixed `p`.
pub(super) fn converge_seed<F: Family>(
    system: &mut FoldSystem<F>,
    settings: &ContinuationSettings,
    scaling: Scaling,
    p: f64,
    x: &[f64],
    omega: f64,
) -> Result<Vec<f64>, SeedFailure> {
    let n = system.n();
    let mut r = vec![0.0; n];
    let mut jx = Mat::zeros(n, n);
    let mut jw = vec![0.0; n];
    system
        .family
        .evaluate(x, omega, p, &mut r, &mut jx, &mut jw, None)
        .map_err(|source| SeedFailure::Evaluation { omega, source })?;
    // The null vector within P_v: of the block P_vᵀ J P_v (the whole J without restriction).
    // At a branch point the full J has it too, but a nearby fold of the symmetric block
    // would compete for the smallest direction there.
    let pv = system.null_space();
    let block = pv.transpose() * &jx * pv;
    let b = null_vector(&block).ok_or(SeedFailure::NullVector { omega })?;
    let v: Vec<f64> = (0..n)
        .map(|i| (0..b.len()).map(|k| pv[(i, k)] * b[k]).sum())
        .collect();
    let z = system.pack(x, omega, &v);
    let mut m = PseudoArclength::new(&mut *system, settings, scaling);
    m.solve_fixed(&z, p)
        .map(|(z, _)| z)
        .map_err(|source| SeedFailure::NotConverged { omega, source })
}

/// The solutions of the extended system at `p` along the traced curves (each in its own
/// subspaces): for each pair of neighbouring points that brackets `p`, Newton at fixed `p`
/// from the interpolated state. Returns `(curve, Ω)` of each distinct solution, and the
/// states.
#[expect(
    clippy::float_cmp,
    reason = "guards the division by pb − pa against exactly zero"
)]
pub(super) fn states_at<F: Family>(
    system: &mut FoldSystem<F>,
    settings: &ContinuationSettings,
    scaling: Scaling,
    curves: &[CurveStates],
    p: f64,
) -> Vec<(usize, f64, Vec<f64>)> {
    let mut out: Vec<(usize, f64, Vec<f64>)> = Vec::new();
    for (ci, (sub, pts)) in curves.iter().enumerate() {
        system.restrict(sub.clone());
        let (da, db) = system.dims();
        let sw = system.sw;
        let mut m = PseudoArclength::new(&mut *system, settings, scaling);
        let mut mine: Vec<Vec<f64>> = Vec::new();
        for w in pts.windows(2) {
            let ((pa, za), (pb, zb)) = (&w[0], &w[1]);
            let (lo, hi) = bordered::ordered(*pa, *pb);
            if p < lo || p > hi {
                continue;
            }
            let frac = if pb == pa { 0.0 } else { (p - pa) / (pb - pa) };
            let guess: Vec<f64> = za.iter().zip(zb).map(|(a, b)| a + frac * (b - a)).collect();
            if let Ok((z, _)) = m.solve_fixed(&guess, p) {
                if !mine.iter().any(|y| same_fold(y, &z, da, da + db)) {
                    out.push((ci, z[da + db] * sw, z.clone()));
                    mine.push(z);
                }
            }
        }
    }
    system.restrict(None);
    out
}

/// Two extended states are the same fold when their `(a, Ω/s_Ω)` agree to 1e-7 (the
/// corrector converges to 1e-10; the null vector may differ in sign). `da` is the length of
/// `a`, `w` the index of Ω.
pub(super) fn same_fold(a: &[f64], b: &[f64], da: usize, w: usize) -> bool {
    a.len() == b.len()
        && a[..da]
            .iter()
            .zip(&b[..da])
            .chain([(&a[w], &b[w])])
            .all(|(x, y)| (x - y).abs() <= 1e-7)
}

/// `basis ⊗ I_nc` (element-major unknowns): the subspace of a symmetry block.
pub(super) fn kron(basis: &Mat<f64>, nc: usize) -> Mat<f64> {
    let (ne, d) = (basis.nrows(), basis.ncols());
    Mat::from_fn(ne * nc, d * nc, |i, j| {
        if i % nc == j % nc {
            basis[(i / nc, j / nc)]
        } else {
            0.0
        }
    })
}

/// A traced curve before post-processing: its subspaces and its points, unpacked.
pub(super) struct Traced {
    pub(super) kind: CurveKind,
    pub(super) seed: (f64, f64),
    pub(super) block: Option<String>,
    pub(super) subspaces: Option<(Mat<f64>, Mat<f64>)>,
    pub(super) points: Vec<RawPoint>,
    pub(super) stops: Vec<CurveStop>,
    pub(super) stats: ContinuationStats,
}

pub(super) struct RawPoint {
    pub(super) value: f64,
    pub(super) omega: f64,
    pub(super) x: Vec<f64>,
    pub(super) state: Vec<f64>,
    /// `|t_Ω| / |t_a|`.
    pub(super) rate: f64,
    pub(super) kind: PointKind,
    pub(super) iterations: usize,
    pub(super) residual: f64,
}

/// Traces one fold curve from the converged seed state `z` at `p` (in the system's current
/// subspaces), both ways from an interior seed; returns its points unpacked.
#[expect(
    clippy::float_cmp,
    reason = "the seed sits on a range end when it is that number, copied"
)]
pub(super) fn trace_curve<F: Family>(
    system: &mut FoldSystem<F>,
    setup: &Setup<'_>,
    p: f64,
    z: &[f64],
    observer: &mut dyn ContinuationObserver,
) -> Result<(Vec<RawPoint>, Vec<CurveStop>, ContinuationStats), ContinuationError> {
    let s = &setup.settings;
    let ahead = if s.omega_end > s.omega_start {
        1.0
    } else {
        -1.0
    };
    let dirs: Vec<f64> = if p == s.omega_start {
        vec![ahead]
    } else if p == s.omega_end {
        vec![-ahead]
    } else {
        vec![-ahead, ahead]
    };
    let scaling = curve_scaling(setup);
    let (da, db) = system.dims();
    let sw = system.sw;
    let mut halves: Vec<(Branch, CurveStop)> = Vec::new();
    for d in dirs {
        let mut band = BandObserver {
            inner: &mut *observer,
            w_index: da + db,
            sw,
            band: setup.band(),
            left: None,
        };
        let branch = continuation::within(&mut *system, s, p, d, z, scaling, &mut band)?;
        let stop = match (&branch.outcome, band.left) {
            (Outcome::Failed(ContinuationError::Interrupted { .. }), Some(omega)) => {
                CurveStop::LeftBand { omega }
            }
            (Outcome::Failed(e), _) => CurveStop::Failed(e.clone()),
            (Outcome::Finished(r), _) => CurveStop::Finished(*r),
        };
        halves.push((branch, stop));
        if observer.stop_requested() {
            break;
        }
    }
    let mut stats = ContinuationStats::default();
    let mut points: Vec<BranchPoint> = Vec::new();
    let mut stops = Vec::new();
    let two = halves.len() == 2;
    for (i, (b, stop)) in halves.into_iter().enumerate() {
        let st = b.stats;
        stats.points += st.points;
        stats.folds += st.folds;
        stats.newton_iterations += st.newton_iterations;
        stats.jacobian_evaluations += st.jacobian_evaluations;
        stats.factorizations += st.factorizations;
        stats.rejected_steps += st.rejected_steps;
        if two && i == 0 {
            // The backward half, reversed (its start is the forward half's start).
            points = b.points.into_iter().rev().collect();
            points.pop();
        } else {
            points.extend(b.points);
        }
        stops.push(stop);
    }
    let raw = points
        .into_iter()
        .map(|q| {
            let (x, omega) = system.unpack(&q.unknowns);
            let ta = q.tangent[..da].iter().map(|t| t * t).sum::<f64>().sqrt();
            RawPoint {
                value: q.omega,
                omega,
                x,
                rate: q.tangent[da + db].abs() / ta.max(f64::MIN_POSITIVE),
                state: q.unknowns,
                kind: q.kind,
                iterations: q.iterations,
                residual: q.residual,
            }
        })
        .collect();
    Ok((raw, stops, stats))
}

/// The subspaces of a fold at `x`: the symmetric block for both the solution and the null
/// vector when the model has a symmetry and `x` is symmetric (to 1e-6), none otherwise.
pub(super) fn subspaces_for(setup: &Setup<'_>, x: &[f64]) -> (Option<String>, Option<Subspaces>) {
    let Some(sym) = setup.reference.symmetry.first() else {
        return (None, None);
    };
    let nc = 2 * setup.problem.harmonics() + 1;
    let p = kron(&sym.basis, nc);
    if FoldSystem::<ScaledFamily>::off_subspace(&p, x) <= 1e-6 {
        (Some(sym.name.clone()), Some((p.clone(), p)))
    } else {
        (None, None)
    }
}

/// Where a curve of the (p, Ω) plane starts at one seed value: a fold or a branch point of the
/// frequency response, `(x, Ω)`, with the block of its null vector and its subspaces.
pub(super) struct CurveSeed {
    pub(super) kind: CurveKind,
    pub(super) x: Vec<f64>,
    pub(super) omega: f64,
    pub(super) block: Option<String>,
    pub(super) sub: Option<Subspaces>,
}

/// The symmetry-breaking branch points of the symmetric branches traced at one seed, as
/// seeds of branch-point curves, with `P_x` the symmetric block and `P_v` the antisymmetric
/// block whose determinant changes sign there (located by [`crate::analysis::branching::branch_points`],
/// as `frc` locates them before switching). Empty without symmetry.
pub(super) fn symmetry_breaking_points(
    setup: &Setup<'_>,
    problem: &mut CondensedHb,
    branches: &[(frc::BranchOrigin, Branch)],
) -> Result<Vec<CurveSeed>, HbError> {
    let blocks = &setup.reference.symmetry;
    let Some(sym) = blocks.first() else {
        return Ok(Vec::new());
    };
    let nc = 2 * problem.harmonics() + 1;
    let px = kron(&sym.basis, nc);
    let mut out = Vec::new();
    for (_, b) in branches {
        let located = crate::analysis::branching::branch_points(
            problem,
            b,
            blocks,
            problem.harmonics(),
            &setup.reference.continuation.newton,
        )?;
        for bp in located {
            let Some(name) = bp.block else { continue };
            let Some(block) = blocks.iter().find(|k| k.name == name) else {
                continue;
            };
            let pv = kron(&block.basis, nc);
            out.push(CurveSeed {
                kind: CurveKind::BranchPoint,
                x: bp.point.unknowns.clone(),
                omega: bp.point.omega,
                block: Some(name),
                sub: Some((px.clone(), pv)),
            });
        }
    }
    Ok(out)
}
