//! Every traced point is accurate relative to its own solution and load (reliability item 9).
//!
//! The corrector stops when `‖R(x; Ω)‖∞ ≤ τ(ρ‖x‖∞ + ‖R(0; Ω)‖∞) + 64ε(‖J‖∞‖x‖∞ + ‖∂R/∂Ω‖∞Ω)`
//! (the point's solution term plus its load, and the residual's rounding; ρ = 1 for the
//! condensed residual, in metres; `J = ∂R/∂x`). Each point of a
//! curve is re-solved here at its own Ω by a fixed-Ω Newton at a tight tolerance τ_t = τ/100,
//! from the point itself, and the two solutions are compared. (τ_t is not taken nearer to ε:
//! where a harmonic kΩ meets the lightly damped mode, the round-off of the element forces in
//! that harmonic, amplified by its receptance 1/(kΩζ), leaves a residual floor of 5e-14·σ.)
//!
//! **The bound asserted.** Near a solution `x*`, `x − x* = J⁻¹R(x) + O(‖x − x*‖²)` with `J` the
//! Jacobian `∂R/∂x`, so a point that met the criterion lies within `‖J⁻¹‖∞·τ·σ` of `x*`, and
//! the tight re-solve within `‖J⁻¹‖∞·τ_t·σ` (each plus its rounding floor). Their difference is therefore at most
//! `‖J⁻¹‖∞·((τ + τ_t)·σ + 2·64ε(‖J‖∞‖x‖∞ + ‖∂R/∂Ω‖∞Ω))`, with σ = ρ‖x‖∞ + ‖R(0)‖∞; the test allows twice that
//! for the second-order term. `‖J⁻¹‖∞` is computed at each point. A point that met only the former criterion
//! (τ times the largest linear response over the range, `s_x`) is off by up to `‖J⁻¹‖∞·τ·s_x`,
//! which for the lightly damped oscillator (`s_x` ≈ 1.8e7 at the resonance, σ ≈ 1 away from
//! it) is seven orders of magnitude above this bound.

use faer::Mat;
use railvib::config::{load_str, load_system_job, FrcJob};
use railvib::continuation::{solve_at, trace, Silent};
use railvib::harmonic::hb::{build_condensed, HbProblem};
use railvib::harmonic::newton::NewtonSettings;
use std::path::Path;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// `‖A⁻¹‖∞` (largest row sum of the inverse), or infinity for a singular `A`.
fn inverse_norm(a: &Mat<f64>) -> f64 {
    let n = a.nrows();
    let mut inv = Mat::<f64>::identity(n, n);
    if railvib::linalg::lu_solve_in_place(a, &mut inv).is_err() {
        return f64::INFINITY;
    }
    (0..n)
        .map(|i| (0..n).map(|j| inv[(i, j)].abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// Worst figures of one curve's re-solve.
#[derive(Debug)]
struct Figures {
    points: usize,
    /// Points skipped because the fixed-Ω Jacobian is numerically singular (at folds).
    singular: usize,
    /// Largest `|a₁ − a₁*| / a₁*` over the curve (first-harmonic amplitude of element 0).
    worst_first_harmonic: f64,
    /// Largest `‖x − x*‖∞ / bound`.
    worst_ratio: f64,
}

/// The Duffing example with `overrides`.
fn duffing(overrides: &[&str]) -> FrcJob {
    let set: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    load_system_job(&Path::new(ROOT).join("examples/duffing.toml"), &set).unwrap()
}

/// Traces `job` and re-solves every point (module docs).
fn resolve_every_point(job: FrcJob, label: &str) -> Figures {
    let (mut problem, _) = build_condensed(&job.model, &job.hb).unwrap();
    let branch = trace(&mut problem, &job.continuation, &mut Silent).unwrap();
    assert!(branch.outcome.is_complete(), "{:?}", branch.outcome);
    let tau = job.continuation.newton.tolerance;
    let tight = NewtonSettings {
        max_iterations: 30,
        tolerance: 1e-12,
    };
    let n = problem.unknowns();
    let (mut r, mut r0) = (vec![0.0; n], vec![0.0; n]);
    let mut jx = Mat::<f64>::zeros(n, n);
    let mut jw = vec![0.0; n];
    let mut f = Figures {
        points: branch.points.len(),
        singular: 0,
        worst_first_harmonic: 0.0,
        worst_ratio: 0.0,
    };
    for p in &branch.points {
        problem.residual(&vec![0.0; n], p.omega, &mut r0).unwrap();
        problem
            .residual_and_jacobian(&p.unknowns, p.omega, &mut r, &mut jx, &mut jw)
            .unwrap();
        let jnorm = (0..n)
            .map(|i| (0..n).map(|j| jx[(i, j)].abs()).sum::<f64>())
            .fold(0.0, f64::max);
        let sigma = problem.residual_scale() * inf_norm(&p.unknowns) + inf_norm(&r0);
        // Rounding floor of each solve's criterion (`continuation::method::ROUNDING_TERMS`).
        let rounding =
            64.0 * f64::EPSILON * (jnorm * inf_norm(&p.unknowns) + inf_norm(&jw) * p.omega);
        let kappa = inverse_norm(&jx);
        // At a fold J is singular and the bound is void: a fixed-Ω solve is not defined there.
        // (`kappa` may be infinite or NaN for an exactly singular Jacobian.)
        if kappa.is_nan() || kappa * tau >= 1e-4 {
            f.singular += 1;
            continue;
        }
        let (exact, _) = solve_at(&mut problem, p.omega, &p.unknowns, branch.scaling, &tight)
            .unwrap_or_else(|e| panic!("tight re-solve at Ω = {}: {e}", p.omega));
        let diff = p
            .unknowns
            .iter()
            .zip(&exact)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        let bound = 2.0 * kappa * ((tau + tight.tolerance) * sigma + 2.0 * rounding);
        assert!(
            diff <= bound,
            "Ω = {}: ‖x − x*‖∞ = {diff:e} above the bound {bound:e} (‖J⁻¹‖∞ = {kappa:e}, σ = \
             {sigma:e}, residual {:e})",
            p.omega,
            inf_norm(&r)
        );
        f.worst_ratio = f.worst_ratio.max(diff / bound);
        let a1 = |x: &[f64]| x[1].hypot(x[2]);
        let rel = (a1(&p.unknowns) - a1(&exact)).abs() / a1(&exact);
        f.worst_first_harmonic = f.worst_first_harmonic.max(rel);
    }
    eprintln!("{label}: {f:?}");
    f
}

/// The lightly damped oscillator of the reproducer (ζ = 1e-8: the linear peak is
/// 1.8e7 at Ω = 1, the traced curve is of order one): every point within its own bound.
#[test]
fn every_point_of_a_lightly_damped_curve_is_accurate_to_its_own_scale() {
    let f = resolve_every_point(duffing(&["system.damping=[[1e-8]]"]), "ζ = 1e-8");
    // Lightly damped: no fold in the range, so every point is re-solved.
    assert_eq!(f.singular, 0, "{f:?}");
    assert!(f.points > 100, "{f:?}");
}

/// The example itself (two folds): the same bound at every regular point.
#[test]
fn every_regular_point_of_the_duffing_example_is_accurate_to_its_own_scale() {
    let f = resolve_every_point(duffing(&[]), "Duffing example");
    // Only the points next to the two folds have a numerically singular fixed-Ω Jacobian.
    assert!(f.singular <= 6, "{f:?}");
}

/// The default vehicle (88 unknowns, 53 modes, ξ0 = 1e-3): the same bound at every point.
#[test]
fn every_point_of_the_default_vehicle_is_accurate_to_its_own_scale() {
    let loaded = load_str("[vehicle]\n", "vehicle.toml", Path::new(ROOT)).unwrap();
    let f = resolve_every_point(loaded.job().clone(), "default vehicle");
    assert!(f.points > 100, "{f:?}");
}
