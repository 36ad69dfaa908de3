//! The baselines the condensed solver is set against: fixed-frequency solves on a traced
//! branch, Newton on the full-order problem with a sparse LU, and the Rayleigh-damped vehicle
//! that keeps the full-order Jacobian sparse.

use faer::linalg::solvers::Solve;
use faer::Mat;
use railvib::continuation;
use railvib::harmonic::hb::HbProblem;
use railvib::harmonic::newton::NewtonSettings;
use railvib::model::vehicle::Vehicle;
use railvib::model::Model;
use railvib::structure::system::{Damping, LinearSystem};

/// Fixed-Ω solves of the condensed problem at `omegas` from the branch; returns the solutions
/// (unknowns) found, one per frequency (the first on the branch).
pub(crate) fn condensed_solutions(
    prob: &mut railvib::harmonic::hb::CondensedHb,
    branch: &continuation::Branch,
    omegas: &[f64],
) -> Vec<Vec<f64>> {
    let tight = NewtonSettings {
        max_iterations: 20,
        tolerance: 1e-11,
    };
    omegas
        .iter()
        .map(|&w| {
            continuation::solutions_at(prob, branch, w, &tight)
                .into_iter()
                .next()
                .expect("the branch covers every benchmark frequency")
        })
        .collect()
}

/// Newton on the full-order problem with a sparse LU at each step; returns the updates made.
pub(crate) fn sparse_full_order_solve(
    full: &mut railvib::harmonic::hb::FullOrderHb,
    x: &mut [f64],
    omega: f64,
    tol: f64,
) -> usize {
    let n = full.unknowns();
    let mut r = vec![0.0; n];
    for it in 0..10 {
        let trip = full
            .residual_and_sparse_jacobian(x, omega, &mut r)
            .expect("finite residual");
        let rn = r.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        if it > 0 && rn <= tol {
            return it;
        }
        let j = faer::sparse::SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &trip)
            .expect("valid triplets");
        let lu = j.sp_lu().expect("a regular Jacobian");
        let mut rhs = Mat::<f64>::from_fn(n, 1, |i, _| -r[i]);
        lu.solve_in_place(rhs.as_mut());
        for i in 0..n {
            x[i] += rhs[(i, 0)];
        }
    }
    10
}

/// The vehicle with Rayleigh damping `C = aM + bK` giving ξ0 at ω_c3/2 and ω_c3: proportional
/// (so the condensed problem keeps the modal receptance) and sparse (so the full-order
/// Jacobian is sparse).
pub(crate) fn rayleigh_vehicle(v: &Vehicle) -> Model {
    let xi = v.params.damping.xi0;
    let (w1, w2) = (0.5 * v.derived.omega_c3, v.derived.omega_c3);
    let a = 2.0 * xi * w1 * w2 / (w1 + w2);
    let b = 2.0 * xi / (w1 + w2);
    let (m, k) = (
        v.model.system.mass().clone(),
        v.model.system.stiffness().clone(),
    );
    let c = Mat::from_fn(m.nrows(), m.ncols(), |i, j| a * m[(i, j)] + b * k[(i, j)]);
    let mut model = v.model.clone();
    model.system =
        LinearSystem::new(m, k, Damping::Matrix(c)).expect("a valid Rayleigh-damped vehicle");
    model
}
