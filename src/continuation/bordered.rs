//! The scaled and bordered Jacobian, built in one place, and the tangent it gives.
//!
//! In scaled unknowns `y = (x/s_x, p/s_p)` and the residual divided by `s_R`, the Jacobian is
//! `[∂R/∂x · s_x/s_R, ∂R/∂p · s_p/s_R]`; bordered by a row `dᵀ` it is the matrix of the
//! arclength corrector, of the tangent `[∂R/∂y; dᵀ] t = e_{n+1}` and of the branch-point test.

use super::branch::Scaling;
use super::problem::ContinuationProblem;
use super::settings::ContinuationSettings;
use crate::harmonic::hb::HbError;
use crate::linalg::{DenseLu, LuError};
use faer::Mat;

/// Writes the scaled Jacobian into `jac`: the `n × n` block `∂R/∂x · s_x/s_R` always; the
/// column `∂R/∂p · s_p/s_R` when `jp` is given (then `jac` has `n + 1` columns); the border
/// row when `border` (length `n + 1`) is given.
pub fn fill(
    jac: &mut Mat<f64>,
    jx: &Mat<f64>,
    jp: Option<&[f64]>,
    border: Option<&[f64]>,
    scaling: &Scaling,
) {
    let n = jx.nrows();
    let rs = 1.0 / scaling.residual;
    let js = scaling.unknowns * rs;
    for j in 0..n {
        for i in 0..n {
            jac[(i, j)] = jx[(i, j)] * js;
        }
    }
    if let Some(jp) = jp {
        let jps = scaling.omega * rs;
        for i in 0..n {
            jac[(i, n)] = jp[i] * jps;
        }
    }
    if let Some(d) = border {
        for (j, &v) in d.iter().enumerate() {
            jac[(n, j)] = v;
        }
    }
}

fn normalised(rhs: &Mat<f64>) -> Option<Vec<f64>> {
    let m = rhs.nrows();
    let nz = (0..m)
        .map(|i| rhs[(i, 0)] * rhs[(i, 0)])
        .sum::<f64>()
        .sqrt();
    if !(nz.is_finite() && nz > 0.0) {
        return None;
    }
    Some((0..m).map(|i| rhs[(i, 0)] / nz).collect())
}

/// Solves the bordered system `jac · t = e_{n+1}` (`rhs` is an `(n+1) × 1` buffer; `lu` the
/// factorisation's reusable storage) and normalises: the unit tangent, oriented so that its dot product with the border is positive.
///
/// # Errors
/// [`LuError`] when the bordered matrix is singular (the solve, or its norm, is not finite).
pub fn tangent(jac: &Mat<f64>, rhs: &mut Mat<f64>, lu: &mut DenseLu) -> Result<Vec<f64>, LuError> {
    lu.factor(jac);
    tangent_lu(lu, rhs)
}

/// As [`tangent`], from a factorisation of the bordered matrix.
///
/// # Errors
/// [`LuError`] when the factorisation is singular.
pub fn tangent_lu(lu: &mut DenseLu, rhs: &mut Mat<f64>) -> Result<Vec<f64>, LuError> {
    let m = rhs.nrows();
    rhs.fill(0.0);
    rhs[(m - 1, 0)] = 1.0;
    lu.solve_in_place(rhs)?;
    normalised(rhs).ok_or_else(|| lu.smallest_pivot())
}

/// The scaling from the linear response over the range: `s_x` the largest coefficient of the
/// linear response on a 41-point grid and at every resonance inside the range, `s_p` the
/// range's span, `s_R = s_x` times the problem's residual scale.
pub fn scaling_for<L: ContinuationProblem>(
    problem: &mut L,
    settings: &ContinuationSettings,
) -> Result<Scaling, HbError> {
    let (lo, hi) = ordered(settings.omega_start, settings.omega_end);
    let grid = 40;
    let mut freqs: Vec<f64> = (0..=grid)
        .map(|i| lo + (hi - lo) * i as f64 / grid as f64)
        .collect();
    freqs.extend(
        problem
            .resonances()
            .into_iter()
            .map(|r| r.omega)
            .filter(|&w| w > lo && w < hi),
    );
    let mut max_abs: f64 = 0.0;
    for w in freqs {
        let x = problem.linear_solution(w)?;
        max_abs = x.iter().fold(
            max_abs,
            |m, v| if v.is_finite() { m.max(v.abs()) } else { m },
        );
    }
    let unknowns = if max_abs > 0.0 { max_abs } else { 1.0 };
    Ok(Scaling {
        unknowns,
        omega: (hi - lo),
        residual: unknowns * problem.residual_scale(),
    })
}

/// `(min, max)` of two numbers.
pub fn ordered(a: f64, b: f64) -> (f64, f64) {
    if a <= b {
        (a, b)
    } else {
        (b, a)
    }
}
