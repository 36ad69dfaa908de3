//! The Duffing oscillator against NLvib (tests/data/nlvib-duffing: NLvib 1.3, commit 69598c5,
//! example 01_Duffing under GNU Octave 7.3, every point re-solved to a residual below 1e-12).
//! Our points are converged to round-off (fixed-Ω Newton), so the differences measure the two
//! implementations, not solver tolerances.

mod common;

use common::{duffing, read_csv, rel};
use railvib::continuation::{solutions_at, trace, ContinuationSettings, PointKind, Silent};
use railvib::harmonic::hb::{build_condensed, HbProblem, HbSettings};
use railvib::harmonic::newton::NewtonSettings;
use railvib::harmonic::response::PeriodicResponse;

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/nlvib-duffing");

fn tight() -> NewtonSettings {
    NewtonSettings {
        max_iterations: 20,
        tolerance: 1e-13,
    }
}

fn nlvib_settings() -> HbSettings {
    let mut s = HbSettings::new(7);
    s.samples = Some(29);
    s
}

/// For each reference Ω, every solution on our branch at that Ω; the one whose first-harmonic
/// amplitude is closest to the reference must agree to 1e-6 relative, and its full set of
/// Fourier coefficients must agree to 1e-6 of that amplitude.
#[expect(
    clippy::float_cmp,
    reason = "the Ω grid is read from NLvib's file and used as is"
)]
#[test]
fn first_harmonic_and_all_coefficients_match_nlvib() {
    let (mut p, _) = build_condensed(&duffing(0.1), &nlvib_settings()).unwrap();
    let branch = trace(&mut p, &ContinuationSettings::new(0.5, 1.65), &mut Silent).unwrap();
    let (_, frc) = read_csv(&format!("{DATA}/frc.csv"));
    let (_, harm) = read_csv(&format!("{DATA}/harmonics.csv"));
    assert_eq!(frc.len(), 192);
    let mut worst_a1: f64 = 0.0;
    let mut worst_coef: f64 = 0.0;
    for (row, hrow) in frc.iter().zip(&harm) {
        let (omega, a1_ref) = (row[1], row[2]);
        assert_eq!(omega, hrow[1]);
        let sols = solutions_at(&mut p, &branch, omega, &tight());
        assert!(!sols.is_empty(), "no solution found at Ω = {omega}");
        let best = sols
            .iter()
            .map(|x| {
                let c = p.outputs(x, omega).unwrap().remove(0);
                let a1 = PeriodicResponse {
                    coefficients: c.clone(),
                    omega,
                }
                .amplitude(1);
                (a1, c)
            })
            .min_by(|a, b| (a.0 - a1_ref).abs().total_cmp(&(b.0 - a1_ref).abs()))
            .unwrap();
        let e = rel(best.0, a1_ref, 1e-300);
        worst_a1 = worst_a1.max(e);
        assert!(
            e < 1e-6,
            "Ω = {omega}: a1 = {} against NLvib {a1_ref} (rel {e:e})",
            best.0
        );
        for (j, &cref) in hrow[2..].iter().enumerate() {
            let d = (best.1[j] - cref).abs() / a1_ref;
            worst_coef = worst_coef.max(d);
            assert!(
                d < 1e-6,
                "Ω = {omega}: coefficient {j} = {} against {cref}",
                best.1[j]
            );
        }
    }
    eprintln!("worst relative a1 error {worst_a1:e}, worst coefficient error / a1 {worst_coef:e}");
}

/// The folds, located by the sign change of the tangent's Ω part, against NLvib's
/// README values Ω ≈ 1.2696 and 1.1157 (given to four decimals, hence the tolerance 1e-4).
#[test]
fn folds_match_nlvib() {
    let (mut p, _) = build_condensed(&duffing(0.1), &nlvib_settings()).unwrap();
    let branch = trace(&mut p, &ContinuationSettings::new(0.5, 1.65), &mut Silent).unwrap();
    let folds: Vec<f64> = branch
        .points
        .iter()
        .filter(|q| q.kind == PointKind::Fold)
        .map(|q| q.omega)
        .collect();
    assert_eq!(folds.len(), 2, "folds: {folds:?}");
    assert!(
        (folds[0] - 1.2696).abs() < 1e-4,
        "upper fold at {}",
        folds[0]
    );
    assert!(
        (folds[1] - 1.1157).abs() < 1e-4,
        "lower fold at {}",
        folds[1]
    );
    // The upper fold is the largest Ω of the branch up to the lower fold, and the lower fold
    // the smallest Ω after the upper one, until the branch passes it again.
    let idx = branch.fold_indices();
    let max_regular = branch.points[..idx[1]]
        .iter()
        .filter(|q| q.kind != PointKind::Fold)
        .map(|q| q.omega)
        .fold(0.0, f64::max);
    let min_after = branch.points[idx[0] + 1..]
        .iter()
        .filter(|q| q.kind != PointKind::Fold && q.omega < 1.2)
        .map(|q| q.omega)
        .fold(f64::INFINITY, f64::min);
    assert!(
        min_after >= folds[1] - 1e-12,
        "regular point at {min_after} below the fold at {}",
        folds[1]
    );
    assert!(
        max_regular <= folds[0] + 1e-12,
        "regular point at {max_regular} beyond the fold at {}",
        folds[0]
    );
}

/// The peak of the reference curve: a1 = 2.830198 at Ω = 1.268701 (README). Our branch,
/// refined at that Ω, reproduces it to the six digits given.
#[test]
fn peak_matches_nlvib() {
    let (mut p, _) = build_condensed(&duffing(0.1), &nlvib_settings()).unwrap();
    let branch = trace(&mut p, &ContinuationSettings::new(0.5, 1.65), &mut Silent).unwrap();
    let sols = solutions_at(&mut p, &branch, 1.268701, &tight());
    let a1max = sols
        .iter()
        .map(|x| {
            PeriodicResponse {
                coefficients: p.outputs(x, 1.268701).unwrap().remove(0),
                omega: 1.268701,
            }
            .amplitude(1)
        })
        .fold(0.0, f64::max);
    assert!((a1max - 2.830198).abs() < 1e-6, "peak a1 {a1max}");
}

/// With one harmonic, the balance is the classical closed form
/// `[(κ − Ω² + ¾γa²)² + (ζΩ)²] a² = P²` (tests/data/nlvib-duffing/analytic_h1.csv gives, for
/// each amplitude a, the two frequencies where it occurs). Solving at those frequencies from
/// the closed-form amplitude must return it to round-off.
#[test]
fn single_harmonic_matches_closed_form() {
    let mut s = HbSettings::new(1);
    s.samples = Some(5); // 4H + 1: exact for the cubic law
    let (mut p, _) = build_condensed(&duffing(0.1), &s).unwrap();
    let (_, rows) = read_csv(&format!("{DATA}/analytic_h1.csv"));
    let scaling = railvib::continuation::Scaling {
        unknowns: 1.0,
        omega: 1.0,
        residual: 1.0,
    };
    let mut checked = 0;
    for row in rows {
        let a = row[0];
        for &omega in &row[1..] {
            if !omega.is_finite() {
                continue;
            }
            // Closed-form phase: a cos(Ωt − θ) with tan θ = ζΩ / (κ − Ω² + ¾γa²).
            let theta = (0.05 * omega).atan2(1.0 - omega * omega + 0.75 * 0.1 * a * a);
            let guess = vec![0.0, a * theta.cos(), a * theta.sin()];
            let (x, _) =
                railvib::continuation::solve_at(&mut p, omega, &guess, scaling, &tight()).unwrap();
            let amp = x[1].hypot(x[2]);
            assert!(
                rel(amp, a, 1e-300) < 1e-9,
                "a = {a}, Ω = {omega}: HB gives {amp}"
            );
            checked += 1;
        }
    }
    assert!(checked >= 80, "only {checked} points checked");
}
