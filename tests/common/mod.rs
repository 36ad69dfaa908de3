//! Small reference models shared by the integration tests.
#![allow(dead_code)]

use faer::Mat;
use num_complex::Complex64;
use railvib::load::HarmonicLoad;
use railvib::model::{Model, Output};
use railvib::nonlinear::{NonlinearElement, NonlinearKind};
use railvib::system::{Damping, LinearSystem, SparseVector};

/// The Duffing oscillator of NLvib's example 01_Duffing (tests/data/nlvib-duffing/README.md):
/// q'' + 0.05 q' + q + 0.1 q³ = 0.18 cos Ωt.
pub fn duffing(gamma: f64) -> Model {
    let sys = LinearSystem::new(
        Mat::from_fn(1, 1, |_, _| 1.0),
        Mat::from_fn(1, 1, |_, _| 1.0),
        Damping::Matrix(Mat::from_fn(1, 1, |_, _| 0.05)),
    )
    .unwrap();
    Model {
        system: sys,
        elements: vec![NonlinearElement {
            name: "cubic".into(),
            kind: NonlinearKind::Cubic { coefficient: gamma },
            weights: SparseVector::unit(1, 0),
        }],
        loads: vec![force(1, 0, 0.18, 1)],
        outputs: vec![Output {
            name: "q".into(),
            weights: SparseVector::unit(1, 0),
        }],
    }
}

/// A load `amplitude·cos(kΩt)` on `dof` of an `n`-DOF structure.
pub fn force(n: usize, dof: usize, amplitude: f64, harmonic: usize) -> HarmonicLoad {
    assert!(dof < n);
    HarmonicLoad {
        harmonic,
        vector: vec![(dof, Complex64::new(amplitude, 0.0))],
        name: format!("force on {dof}"),
    }
}

/// A chain of `n` masses `m_i = 1 + 0.3 i` (kg) joined by springs `k_i = 100 + 20 i` (N/m),
/// the first one to ground, the last one free.
pub fn chain_matrices(n: usize) -> (Mat<f64>, Mat<f64>) {
    let m = Mat::from_fn(n, n, |i, j| if i == j { 1.0 + 0.3 * i as f64 } else { 0.0 });
    let mut k = Mat::<f64>::zeros(n, n);
    for s in 0..n {
        let ks = 100.0 + 20.0 * s as f64;
        // spring s joins mass s−1 (or ground) and mass s
        k[(s, s)] += ks;
        if s > 0 {
            k[(s - 1, s - 1)] += ks;
            k[(s - 1, s)] -= ks;
            k[(s, s - 1)] -= ks;
        }
    }
    (m, k)
}

/// Rayleigh damping `C = a M + b K`, proportional by construction.
pub fn rayleigh(m: &Mat<f64>, k: &Mat<f64>, a: f64, b: f64) -> Mat<f64> {
    Mat::from_fn(m.nrows(), m.ncols(), |i, j| a * m[(i, j)] + b * k[(i, j)])
}

/// Element between DOFs `i` and `j` (or to ground when `j` is `None`).
pub fn element(
    n: usize,
    i: usize,
    j: Option<usize>,
    kind: NonlinearKind,
    name: &str,
) -> NonlinearElement {
    let weights = match j {
        Some(j) => SparseVector::new(n, [(i, 1.0), (j, -1.0)]),
        None => SparseVector::unit(n, i),
    };
    NonlinearElement {
        name: name.into(),
        kind,
        weights,
    }
}

/// Every DOF as an output named `x<i>`.
pub fn all_outputs(n: usize) -> Vec<Output> {
    (0..n)
        .map(|i| Output {
            name: format!("x{i}"),
            weights: SparseVector::unit(n, i),
        })
        .collect()
}

/// A five-mass chain with Rayleigh damping, a cubic spring and a cubic damper between masses,
/// a cubic spring to ground, and a harmonic-1 force (plus a small harmonic-2 force, so that
/// even harmonics and harmonic loads above 1 are exercised).
pub fn chain_model(n: usize) -> Model {
    let (m, k) = chain_matrices(n);
    let c = rayleigh(&m, &k, 0.2, 1e-4);
    let sys = LinearSystem::new(m, k, Damping::Matrix(c)).unwrap();
    Model {
        system: sys,
        elements: vec![
            element(
                n,
                n - 1,
                Some(n - 2),
                NonlinearKind::Cubic { coefficient: 4e3 },
                "spring",
            ),
            element(
                n,
                1,
                Some(0),
                NonlinearKind::CubicDamper { coefficient: 2.0 },
                "damper",
            ),
            element(
                n,
                0,
                None,
                NonlinearKind::Polynomial {
                    coefficients: vec![0.0, 30.0, 500.0],
                },
                "ground",
            ),
        ],
        loads: vec![force(n, n - 1, 2.0, 1), force(n, 1, 0.5, 2)],
        outputs: all_outputs(n),
    }
}

/// Relative difference `|a − b| / max(|b|, floor)`.
pub fn rel(a: f64, b: f64, floor: f64) -> f64 {
    (a - b).abs() / b.abs().max(floor)
}

/// Reads a CSV with a header into (header, rows of numbers).
pub fn read_csv(path: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut r = csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let header = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r
        .records()
        .map(|rec| {
            rec.unwrap()
                .iter()
                .map(|s| s.trim().parse::<f64>().unwrap())
                .collect()
        })
        .collect();
    (header, rows)
}
