//! Kernel and whole-curve benchmarks (`cargo bench`). Medians are what divan reports.

use faer::Mat;
use num_complex::Complex64;
use railvib::continuation::{trace, ContinuationSettings, Silent};
use railvib::hb::{build_condensed, HbProblem, HbSettings};
use railvib::model::{Model, Output};
use railvib::nonlinear::{NonlinearElement, NonlinearKind};
use railvib::receptance::HarmonicLoad;
use railvib::system::{Damping, LinearSystem, SparseVector};

fn main() {
    divan::main();
}

/// The Duffing oscillator of NLvib's example 01_Duffing (H = 7, N = 29).
fn duffing() -> Model {
    Model {
        system: LinearSystem::new(
            Mat::from_fn(1, 1, |_, _| 1.0),
            Mat::from_fn(1, 1, |_, _| 1.0),
            Damping::Matrix(Mat::from_fn(1, 1, |_, _| 0.05)),
        )
        .unwrap(),
        elements: vec![NonlinearElement {
            name: "cubic".into(),
            kind: NonlinearKind::Cubic { coefficient: 0.1 },
            weights: SparseVector::unit(1, 0),
        }],
        loads: vec![HarmonicLoad {
            harmonic: 1,
            vector: vec![(0, Complex64::new(0.18, 0.0))],
            name: "P".into(),
        }],
        outputs: vec![Output {
            name: "q".into(),
            weights: SparseVector::unit(1, 0),
        }],
    }
}

fn duffing_settings() -> HbSettings {
    let mut s = HbSettings::new(7);
    s.samples = Some(29);
    s
}

/// The whole Duffing curve Ω = 0.5 → 1.6 with the default step control (111 points).
#[divan::bench]
fn duffing_curve_default_steps(b: divan::Bencher) {
    let model = duffing();
    b.bench_local(|| {
        let (mut p, _) = build_condensed(&model, &duffing_settings()).unwrap();
        let branch = trace(&mut p, &ContinuationSettings::new(0.5, 1.6), &mut Silent).unwrap();
        divan::black_box(branch.points.len())
    });
}

/// The whole Duffing curve with max_step = 0.0115, which gives 190 points like NLvib's
/// reference curve.
#[divan::bench]
fn duffing_curve_190_points(b: divan::Bencher) {
    let model = duffing();
    let mut c = ContinuationSettings::new(0.5, 1.6);
    c.max_step = 0.0115;
    c.step = 0.0115;
    b.bench_local(|| {
        let (mut p, _) = build_condensed(&model, &duffing_settings()).unwrap();
        let branch = trace(&mut p, &c, &mut Silent).unwrap();
        divan::black_box(branch.points.len())
    });
}

/// One condensed residual + analytic Jacobian evaluation of the Duffing problem.
#[divan::bench]
fn duffing_residual_and_jacobian(b: divan::Bencher) {
    let (mut p, _) = build_condensed(&duffing(), &duffing_settings()).unwrap();
    let n = p.unknowns();
    let x = p.linear_solution(1.2).unwrap();
    let mut r = vec![0.0; n];
    let mut jx = Mat::<f64>::zeros(n, n);
    let mut jw = vec![0.0; n];
    b.bench_local(|| {
        p.residual_and_jacobian(divan::black_box(&x), 1.2, &mut r, &mut jx, &mut jw)
            .unwrap();
    });
}

/// The default vehicle's condensed problem (β = 5, H = 5, 53 modes) and its ω_c3.
fn vehicle_problem() -> (railvib::hb::CondensedHb, f64) {
    let v =
        railvib::model::vehicle::Vehicle::build(&railvib::model::vehicle::VehicleParams::default())
            .unwrap();
    let mut s = HbSettings::new(5);
    s.modes = railvib::modal::ModeSelection::Count(53);
    let (p, _) = build_condensed(&v.model, &s).unwrap();
    (p, v.derived.omega_c3)
}

/// Building the default vehicle: assembly, the static-spring eigenproblem for ω_c3, the
/// 250-DOF eigenproblem and the condensed receptance.
#[divan::bench]
fn vehicle_build(b: divan::Bencher) {
    b.bench_local(|| divan::black_box(vehicle_problem().1));
}

/// The default vehicle's whole curve, ω/ω_c3 = 0.9 → 1.15, one continuation (problem built).
#[divan::bench]
fn vehicle_curve(b: divan::Bencher) {
    let (mut p, w) = vehicle_problem();
    let c = ContinuationSettings::new(0.9 * w, 1.15 * w);
    b.bench_local(|| {
        let branch = trace(&mut p, &c, &mut Silent).unwrap();
        divan::black_box(branch.points.len())
    });
}
