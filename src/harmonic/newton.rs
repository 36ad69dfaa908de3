//! A Newton solver for square systems `f(y) = 0`, knowing nothing of harmonic balance or
//! continuation: the continuation's corrector and any implicit time stepper reuse it.

use crate::linalg::{DenseLu, LuError};
use faer::Mat;
use thiserror::Error;

/// A square nonlinear system with an analytic Jacobian.
pub trait NewtonSystem {
    /// Error that an evaluation can raise.
    type Error: std::error::Error + Clone;
    /// Number of unknowns (and of equations).
    fn dimension(&self) -> usize;
    /// Writes `f(y)` and `∂f/∂y` (dense, `dimension × dimension`).
    fn evaluate(
        &mut self,
        y: &[f64],
        f: &mut [f64],
        jacobian: &mut Mat<f64>,
    ) -> Result<(), Self::Error>;
}

/// Settings of the Newton iteration.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NewtonSettings {
    /// Most updates before giving up. Default 12: from a tangent predictor the corrector
    /// needs 2–4; more than a dozen means the step is too long.
    pub max_iterations: usize,
    /// Converged when `‖f‖∞ ≤ tolerance` after at least one update. The continuation divides
    /// each residual `R(x; p)` by its point's own scale `σ = ρ‖x‖∞ + ‖R(0; p)‖∞` (the solution's
    /// term plus the load, in residual units; plus the residual's own rounding), so 1e-10 is
    /// an accuracy relative to the point's own solution and load.
    pub tolerance: f64,
}

impl Default for NewtonSettings {
    fn default() -> Self {
        Self {
            max_iterations: 12,
            tolerance: 1e-10,
        }
    }
}

/// How a Newton solve failed.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum NewtonError<E: std::error::Error> {
    /// `max_iterations` updates did not bring `‖f‖∞` to the tolerance.
    #[error("Newton did not converge in {iterations} iterations (residual {residual})", residual = crate::limits::Sig(*residual))]
    NotConverged {
        /// Updates made (`max_iterations`).
        iterations: usize,
        /// `‖f‖∞` at the last iterate, in the system's units.
        residual: f64,
    },
    /// `‖f‖∞` grew above 1e4 times its first value (or the tolerance) after iteration 2.
    #[error("Newton diverged at iteration {iteration} (residual {residual})", residual = crate::limits::Sig(*residual))]
    Diverged {
        /// The iteration it happened at.
        iteration: usize,
        /// `‖f‖∞` there, in the system's units.
        residual: f64,
    },
    /// The Jacobian's LU factorisation broke down.
    #[error("singular Jacobian at Newton iteration {iteration} ({pivot})")]
    Singular {
        /// The iteration it happened at.
        iteration: usize,
        /// Where the elimination broke down.
        pivot: LuError,
    },
    /// The residual has a NaN or infinite entry.
    #[error("non-finite residual at Newton iteration {iteration}")]
    NonFinite {
        /// The iteration it happened at.
        iteration: usize,
    },
    /// The system's evaluation of `f` or `∂f/∂y` failed.
    #[error(transparent)]
    Evaluation(E),
}

/// What a converged solve reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonReport {
    /// Number of updates (linear solves) performed.
    pub iterations: usize,
    /// `‖f‖∞` at the solution.
    pub residual: f64,
}

/// Buffers of a Newton solve, reused from one solve to the next: a solve of the size the
/// workspace was made for allocates nothing (the LU factors, its permutation and its scratch
/// space live here too). After a successful solve `jacobian` holds `∂f/∂y` at the solution
/// and `residual` holds `f` there.
#[derive(Debug, Clone)]
pub struct NewtonWorkspace {
    /// `f` at the last evaluated iterate (at the solution after a successful solve).
    pub residual: Vec<f64>,
    /// `∂f/∂y` at the last evaluated iterate (at the solution after a successful solve), dense
    /// (`n × n`).
    pub jacobian: Mat<f64>,
    delta: Mat<f64>,
    /// The factorisation of the Jacobian of the last update (at the last iterate but one);
    /// factored (see [`DenseLu::is_factored`]) only when an update was made: close enough to
    /// the solution's Jacobian (they differ by the last, tiny, update) to solve for a tangent
    /// without another factorisation.
    pub last_lu: DenseLu,
}

impl NewtonWorkspace {
    /// Buffers for `n` unknowns.
    pub fn new(n: usize) -> Self {
        Self {
            residual: vec![0.0; n],
            jacobian: Mat::zeros(n, n),
            delta: Mat::zeros(n, 1),
            last_lu: DenseLu::new(n),
        }
    }

    fn ensure(&mut self, n: usize) {
        if self.residual.len() != n {
            *self = Self::new(n);
        }
    }
}

fn norm_inf(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// Runs Newton from `y` (updated in place). At least one update is made unless `f(y)` is
/// already below a thousandth of the tolerance, so that a predictor that happens to satisfy the
/// tolerance is still corrected to full accuracy.
pub fn solve<S: NewtonSystem>(
    system: &mut S,
    y: &mut [f64],
    settings: &NewtonSettings,
    ws: &mut NewtonWorkspace,
) -> Result<NewtonReport, NewtonError<S::Error>> {
    let n = system.dimension();
    assert_eq!(y.len(), n, "Newton: unknown vector has the wrong length");
    ws.ensure(n);
    ws.last_lu.clear();
    let mut first_norm = None;
    for iteration in 0..=settings.max_iterations {
        system
            .evaluate(y, &mut ws.residual, &mut ws.jacobian)
            .map_err(NewtonError::Evaluation)?;
        let r = norm_inf(&ws.residual);
        if !r.is_finite() {
            return Err(NewtonError::NonFinite { iteration });
        }
        // Converged: after at least one update, or at once when the start is already a
        // thousand times inside the tolerance (an update there could only add round-off, and
        // at a singular point such as a fold it would throw the solution away).
        if (iteration > 0 && r <= settings.tolerance) || r <= 1e-3 * settings.tolerance {
            return Ok(NewtonReport {
                iterations: iteration,
                residual: r,
            });
        }
        let r0 = *first_norm.get_or_insert(r);
        if iteration > 2 && r > 1e4 * r0.max(settings.tolerance) {
            return Err(NewtonError::Diverged {
                iteration,
                residual: r,
            });
        }
        if iteration == settings.max_iterations {
            return Err(NewtonError::NotConverged {
                iterations: iteration,
                residual: r,
            });
        }
        for i in 0..n {
            ws.delta[(i, 0)] = -ws.residual[i];
        }
        ws.last_lu
            .factor_solve(&ws.jacobian, &mut ws.delta)
            .map_err(|pivot| NewtonError::Singular { iteration, pivot })?;
        for i in 0..n {
            y[i] += ws.delta[(i, 0)];
        }
    }
    unreachable!("the loop returns at max_iterations")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Clone, thiserror::Error)]
    #[error("never")]
    struct Never;

    /// x² − 2 = 0, y³ − x = 0.
    struct Toy;
    impl NewtonSystem for Toy {
        type Error = Never;
        fn dimension(&self) -> usize {
            2
        }
        fn evaluate(&mut self, y: &[f64], f: &mut [f64], j: &mut Mat<f64>) -> Result<(), Never> {
            f[0] = y[0] * y[0] - 2.0;
            f[1] = y[1] * y[1] * y[1] - y[0];
            j[(0, 0)] = 2.0 * y[0];
            j[(0, 1)] = 0.0;
            j[(1, 0)] = -1.0;
            j[(1, 1)] = 3.0 * y[1] * y[1];
            Ok(())
        }
    }

    #[test]
    fn converges_quadratically_to_the_root() {
        let mut y = [1.0, 1.0];
        let mut ws = NewtonWorkspace::new(2);
        let s = NewtonSettings {
            max_iterations: 12,
            tolerance: 1e-14,
        };
        let rep = solve(&mut Toy, &mut y, &s, &mut ws).unwrap();
        // |f| ≤ 1e-14 bounds the error by 1e-14 / |∂f/∂y| ≈ 4e-15.
        assert!((y[0] - 2f64.sqrt()).abs() < 1e-14);
        assert!((y[1] - 2f64.sqrt().cbrt()).abs() < 1e-14);
        // Quadratic convergence from (1, 1): six updates reach round-off.
        assert!(rep.iterations <= 7, "{rep:?}");
    }

    #[test]
    fn reports_non_convergence() {
        let mut y = [1.0, 1.0];
        let mut ws = NewtonWorkspace::new(2);
        let s = NewtonSettings {
            max_iterations: 1,
            tolerance: 1e-14,
        };
        assert!(matches!(
            solve(&mut Toy, &mut y, &s, &mut ws),
            Err(NewtonError::NotConverged { iterations: 1, .. })
        ));
    }
}
