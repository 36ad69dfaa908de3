//! Branch points on a traced branch, and switching onto the branches that cross there.
//!
//! On a branch of symmetric solutions of a symmetric model, the condensed Jacobian `∂R/∂Q`
//! maps each invariant subspace of the element coordinates (a [`SymmetryBlock`], taken for
//! every Fourier coefficient) to itself. A pitchfork that breaks the symmetry is then a zero
//! eigenvalue of one non-symmetric block, and the determinant of that block changes sign across
//! it — even where the full determinant does not, as when two conjugate blocks cross together.
//! Without known symmetry, a simple branch point is a sign change of the determinant of the
//! bordered Jacobian `[∂R/∂y; tᵀ]`, which keeps its sign at folds.
//!
//! A branch point is generic in a one-parameter problem only where the branch lies in the
//! fixed space of a symmetry of the problem: the crossing branch then breaks that symmetry.
//! Without symmetry, two solution sheets do not cross: they pass near each other (an
//! imperfect bifurcation, as where the axle delays break the vehicle's fore–aft symmetry),
//! and a sign change of the bordered determinant there only means that a step went from one
//! sheet to the other. So the bordered test is applied only to a branch that is invariant
//! under a permutation of identical elements which the residual respects
//! ([`permutation_symmetry`]); `crate::jobs::frc` treats the sign changes on any other branch as
//! places where another sheet passes within a step, not as branch points.
//!
//! A sign change between two neighbouring points is located by regula falsi (Illinois) on the
//! chord between them, each trial point corrected onto the branch; the null vector there gives
//! the direction in which the crossing branch leaves.

use crate::continuation::roots::{illinois, Bracketed};
use crate::continuation::{bordered_jacobian, point_between, Branch, BranchPoint};
use crate::harmonic::hb::{HbError, HbProblem};
use crate::harmonic::newton::NewtonSettings;
use crate::linalg::{determinant, null_vector};
use crate::model::SymmetryBlock;
use faer::Mat;

/// A located branch point.
#[derive(Debug, Clone)]
pub struct LocatedBranchPoint {
    /// The point on the branch.
    pub point: BranchPoint,
    /// Index of the branch point's left neighbour on the branch.
    pub after: usize,
    /// The symmetry block whose determinant vanishes, if the test was by symmetry.
    pub block: Option<String>,
    /// The direction (scaled unknowns and Ω, unit length) in which the other branch leaves.
    pub direction: Vec<f64>,
}

/// `Pᵀ J P` with `P = basis ⊗ I_nc` (element-major unknowns).
pub fn block_of(jx: &Mat<f64>, basis: &Mat<f64>, nc: usize) -> Mat<f64> {
    let (ne, d) = (basis.nrows(), basis.ncols());
    // JP: (ne·nc) × (d·nc)
    let mut jp = Mat::<f64>::zeros(ne * nc, d * nc);
    for k in 0..d {
        for l in 0..ne {
            let w = basis[(l, k)];
            if w == 0.0 {
                continue;
            }
            for b in 0..nc {
                for row in 0..ne * nc {
                    jp[(row, k * nc + b)] += jx[(row, l * nc + b)] * w;
                }
            }
        }
    }
    let mut out = Mat::<f64>::zeros(d * nc, d * nc);
    for k in 0..d {
        for l in 0..ne {
            let w = basis[(l, k)];
            if w == 0.0 {
                continue;
            }
            for a in 0..nc {
                for col in 0..d * nc {
                    out[(k * nc + a, col)] += w * jp[(l * nc + a, col)];
                }
            }
        }
    }
    out
}

/// `P v` for a block vector `v` (length d·nc): the element-coordinate vector it stands for.
fn expand(basis: &Mat<f64>, v: &[f64], nc: usize) -> Vec<f64> {
    let (ne, d) = (basis.nrows(), basis.ncols());
    let mut u = vec![0.0; ne * nc];
    for k in 0..d {
        for l in 0..ne {
            for a in 0..nc {
                u[l * nc + a] += basis[(l, k)] * v[k * nc + a];
            }
        }
    }
    u
}

/// The largest distance of a branch point from the span of `basis ⊗ I_nc`, relative to the
/// branch's scale `s_x`.
pub fn distance_from_block(branch: &Branch, basis: &Mat<f64>, nc: usize) -> f64 {
    let (ne, d) = (basis.nrows(), basis.ncols());
    let mut worst: f64 = 0.0;
    for p in &branch.points {
        let x = &p.unknowns;
        let mut proj = vec![0.0; d * nc];
        for k in 0..d {
            for l in 0..ne {
                for a in 0..nc {
                    proj[k * nc + a] += basis[(l, k)] * x[l * nc + a];
                }
            }
        }
        let back = expand(basis, &proj, nc);
        for (b, v) in back.iter().zip(x) {
            worst = worst.max((b - v).abs() / branch.scaling.unknowns);
        }
    }
    worst
}

/// True when the branch lies in the span of `basis ⊗ I_nc` to 1e-3 of its scale. A
/// symmetric branch departs from it only by round-off amplified near its own branch points,
/// where the antisymmetric block is nearly singular (1e-5 of the scale on the paper preset's
/// β = 5 curve); a symmetry-breaking branch departs by a sizeable fraction of its amplitude.
pub fn is_in_block(branch: &Branch, basis: &Mat<f64>, nc: usize) -> bool {
    distance_from_block(branch, basis, nc) <= 1e-3
}

/// Relative size below which two elements' Fourier coefficients count as equal along a branch
/// (of the branch's scale `s_x`): the round-off that Newton leaves in a symmetric solution,
/// 1e-12 or so, far below; a symmetry-breaking difference is a sizeable fraction of `s_x`.
const SAME_ELEMENT: f64 = 1e-6;

/// Relative mismatch below which the residual counts as equivariant,
/// `‖R(σQ) − σR(Q)‖∞ ≤ 1e-8 (‖R(Q)‖∞ + ‖Q‖∞)`: the round-off of the condensed receptance's
/// modal sums for elements that are images of each other (near-degenerate modes), far above
/// it; a load or a receptance that differs between the elements gives an O(1) mismatch.
const EQUIVARIANT: f64 = 1e-8;

/// A non-trivial permutation `σ` of the elements (`σ[l]` = the element that l is exchanged
/// with) such that every point of `branch` is fixed by it (σQ = Q) and the residual is
/// equivariant, `R(σQ; Ω) = σR(Q; Ω)` (checked at a point Q with no symmetry). Elements equal
/// along the whole branch are grouped into classes, in element order; the candidates exchange
/// the r-th and s-th members of every class that has both (for a vehicle: the two springs of a
/// bogie, each with its two elements). `None` when the branch breaks every such exchange, as a
/// vehicle's branches do under axle delays.
pub fn permutation_symmetry<P: HbProblem>(
    problem: &mut P,
    branch: &Branch,
    nc: usize,
) -> Option<Vec<usize>> {
    let n = problem.unknowns();
    let ne = n / nc;
    let tol = SAME_ELEMENT * branch.scaling.unknowns;
    let same = |l: usize, m: usize| {
        branch.points.iter().all(|p| {
            (0..nc).all(|a| (p.unknowns[l * nc + a] - p.unknowns[m * nc + a]).abs() <= tol)
        })
    };
    let mut classes: Vec<Vec<usize>> = Vec::new();
    for l in 0..ne {
        match classes.iter_mut().find(|c| same(c[0], l)) {
            Some(c) => c.push(l),
            None => classes.push(vec![l]),
        }
    }
    let widest = classes.iter().map(Vec::len).max().unwrap_or(0);
    let omega = branch.points.first()?.omega;
    let q: Vec<f64> = (0..n)
        .map(|i| branch.scaling.unknowns * (1.7 * i as f64 + 0.3).sin())
        .collect();
    let mut rq = vec![0.0; n];
    problem.residual(&q, omega, &mut rq).ok()?;
    let scale = rq.iter().chain(&q).fold(0.0f64, |m, v| m.max(v.abs()));
    for r in 0..widest {
        for t in r + 1..widest {
            let mut sigma: Vec<usize> = (0..ne).collect();
            for c in classes.iter().filter(|c| c.len() > t) {
                sigma[c[r]] = c[t];
                sigma[c[t]] = c[r];
            }
            let permute = |v: &[f64]| -> Vec<f64> {
                (0..n).map(|i| v[sigma[i / nc] * nc + i % nc]).collect()
            };
            let mut rs = vec![0.0; n];
            if problem.residual(&permute(&q), omega, &mut rs).is_err() {
                continue;
            }
            let srq = permute(&rq);
            let mismatch = rs
                .iter()
                .zip(&srq)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            if mismatch <= EQUIVARIANT * scale {
                return Some(sigma);
            }
        }
    }
    None
}

fn jacobian<P: HbProblem>(problem: &mut P, p: &BranchPoint) -> Result<Mat<f64>, HbError> {
    let n = problem.unknowns();
    let mut r = vec![0.0; n];
    let mut jx = Mat::zeros(n, n);
    let mut jw = vec![0.0; n];
    problem.residual_and_jacobian(&p.unknowns, p.omega, &mut r, &mut jx, &mut jw)?;
    Ok(jx)
}

/// Regula falsi (the continuation's Illinois root finder) on the chord between points `i` and
/// `i+1` for the zero of `g`, whose values at the two points are `g0`, `g1` (of opposite sign);
/// the abscissa is the fraction of the chord. Returns the point found.
fn locate<P: HbProblem>(
    problem: &mut P,
    branch: &Branch,
    i: usize,
    (g0, g1): (f64, f64),
    newton: &NewtonSettings,
    g: &mut dyn FnMut(&mut P, &BranchPoint) -> Option<f64>,
) -> Option<BranchPoint> {
    let end = |s: f64, g: f64| Bracketed {
        s,
        g,
        state: branch.points[i].clone(),
    };
    illinois(
        end(0.0, g0),
        end(1.0, g1),
        40,
        |f, _, _| {
            let p = point_between(problem, branch, i, f, newton)?;
            let gv = g(problem, &p)?;
            Some((gv, p))
        },
        |gv, lo, hi| gv == 0.0 || (hi.s - lo.s).abs() < 1e-10,
    )
}

/// Every branch point of a branch: by the symmetry blocks when the branch is symmetric (the
/// first block holds the symmetric solutions), otherwise by the bordered determinant.
pub fn branch_points<P: HbProblem>(
    problem: &mut P,
    branch: &Branch,
    blocks: &[SymmetryBlock],
    harmonics: usize,
    newton: &NewtonSettings,
) -> Result<Vec<LocatedBranchPoint>, HbError> {
    let nc = crate::harmonic::aft::coefficient_count(harmonics);
    let n = problem.unknowns();
    // Newton converges only linearly at a branch point (the bordered matrix is singular there),
    // so the points that locate it are corrected to a looser tolerance with more iterations;
    // 1e-7 of the scale fixes the location far better than the points around it.
    let loose = NewtonSettings {
        max_iterations: newton.max_iterations.max(40),
        tolerance: newton.tolerance.max(1e-7),
    };
    let mut out = Vec::new();
    let symmetric = !blocks.is_empty() && is_in_block(branch, &blocks[0].basis, nc);
    if symmetric {
        for block in &blocks[1..] {
            let mut dets = Vec::with_capacity(branch.points.len());
            for p in &branch.points {
                dets.push(determinant(&block_of(
                    &jacobian(problem, p)?,
                    &block.basis,
                    nc,
                )));
            }
            for i in 0..dets.len().saturating_sub(1) {
                if dets[i] * dets[i + 1] >= 0.0 || dets[i].is_nan() || dets[i + 1].is_nan() {
                    continue;
                }
                let mut g = |pr: &mut P, p: &BranchPoint| {
                    jacobian(pr, p)
                        .ok()
                        .map(|j| determinant(&block_of(&j, &block.basis, nc)))
                };
                let Some(bp) = locate(problem, branch, i, (dets[i], dets[i + 1]), &loose, &mut g)
                else {
                    continue;
                };
                let jb = block_of(&jacobian(problem, &bp)?, &block.basis, nc);
                let v = null_vector(&jb);
                let u = expand(&block.basis, &v, nc);
                let mut direction: Vec<f64> = u.into_iter().chain([0.0]).collect();
                let nd = direction.iter().map(|x| x * x).sum::<f64>().sqrt();
                direction.iter_mut().for_each(|x| *x /= nd);
                out.push(LocatedBranchPoint {
                    point: bp,
                    after: i,
                    block: Some(block.name.clone()),
                    direction,
                });
            }
        }
    } else {
        let scaling = branch.scaling;
        let mut dets = Vec::with_capacity(branch.points.len());
        for p in &branch.points {
            dets.push(determinant(&bordered_jacobian(problem, p, scaling)?));
        }
        for i in 0..dets.len().saturating_sub(1) {
            if dets[i] * dets[i + 1] >= 0.0 || dets[i].is_nan() || dets[i + 1].is_nan() {
                continue;
            }
            let mut g = |pr: &mut P, p: &BranchPoint| {
                bordered_jacobian(pr, p, scaling)
                    .ok()
                    .map(|m| determinant(&m))
            };
            let Some(bp) = locate(problem, branch, i, (dets[i], dets[i + 1]), &loose, &mut g)
            else {
                continue;
            };
            // At the branch point the null space of ∂R/∂y has two dimensions: the old branch's
            // tangent and the new branch's direction. The tangent computed there is
            // unreliable, so border with the mean of the neighbours' tangents; the null vector
            // is then the direction orthogonal to the old branch.
            let mut bordered = bp.clone();
            let (ta, tb) = (&branch.points[i].tangent, &branch.points[i + 1].tangent);
            let mean: Vec<f64> = ta.iter().zip(tb).map(|(a, b)| 0.5 * (a + b)).collect();
            let nm = mean.iter().map(|v| v * v).sum::<f64>().sqrt();
            bordered.tangent = mean.into_iter().map(|v| v / nm).collect();
            let m = bordered_jacobian(problem, &bordered, scaling)?;
            let direction = null_vector(&m);
            debug_assert_eq!(direction.len(), n + 1);
            out.push(LocatedBranchPoint {
                point: bp,
                after: i,
                block: None,
                direction,
            });
        }
    }
    Ok(out)
}
