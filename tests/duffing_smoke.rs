use faer::Mat;
use num_complex::Complex64;
use railvib::continuation::{trace, ContinuationSettings, Silent};
use railvib::hb::{build_condensed, HbProblem, HbSettings};
use railvib::model::{Model, Output};
use railvib::nonlinear::{NonlinearElement, NonlinearKind};
use railvib::receptance::HarmonicLoad;
use railvib::response::PeriodicResponse;
use railvib::system::{Damping, LinearSystem, SparseVector};

#[test]
fn smoke() {
    let sys = LinearSystem::new(
        Mat::from_fn(1, 1, |_, _| 1.0),
        Mat::from_fn(1, 1, |_, _| 1.0),
        Damping::Matrix(Mat::from_fn(1, 1, |_, _| 0.05)),
    )
    .unwrap();
    let model = Model {
        system: sys,
        elements: vec![NonlinearElement {
            name: "c".into(),
            kind: NonlinearKind::Cubic { coefficient: 0.1 },
            weights: SparseVector::unit(1, 0),
        }],
        loads: vec![HarmonicLoad {
            harmonic: 1,
            vector: vec![(0, Complex64::new(0.18, 0.0))],
            name: "p".into(),
        }],
        outputs: vec![Output {
            name: "q".into(),
            weights: SparseVector::unit(1, 0),
        }],
    };
    let mut s = HbSettings::new(7);
    s.samples = Some(29);
    let (mut p, _) = build_condensed(&model, &s).unwrap();
    let t0 = std::time::Instant::now();
    let b = trace(&mut p, &ContinuationSettings::new(0.5, 1.6), &mut Silent).unwrap();
    println!("{:?} {:?} {:?}", t0.elapsed(), b.outcome, b.stats);
    for pt in &b.points {
        let o = p.outputs(&pt.unknowns, pt.omega).unwrap();
        let r = PeriodicResponse { coefficients: o[0].clone(), omega: pt.omega };
        println!("{:?} {:.6} {:.6} {:.3e} {}", pt.kind, pt.omega, r.amplitude(1), pt.residual, pt.iterations);
    }
}
