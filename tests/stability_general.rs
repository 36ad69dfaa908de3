//! Floquet stability on structures other than the vehicle: non-proportional damping (NLvib's
//! example 02), proportional damping, a model without elements, and the bounds on the steps.
//!
//! The reference multipliers come from an integration that shares nothing with railvib's fast
//! method: the variational equations of the physical model, `M δẍ + C δẋ + (K + Σ_l w_l
//! k_l(t) w_lᵀ) δx = 0` with `k_l = 3γ_l q_l(t)²` evaluated here from the orbit's harmonics,
//! integrated by classical RK4 with a fixed fine step over one period (no modes, no splitting).

use faer::linalg::solvers::DenseSolveCore;
use faer::Mat;
use num_complex::Complex64;
use railvib::analysis::stability::{
    FloquetFailure, FloquetProblem, Integrator, Stability, StabilityLabel, StabilitySettings,
};
use railvib::config::load_system_job;
use railvib::continuation::{PointKind, Silent};
use railvib::jobs::frc::{self, FrcOptions};
use std::f64::consts::PI;
use std::path::Path;

/// The physical monodromy of a model with DOF-space matrices `m`, `c`, `k` and cubic elements
/// `(weights, γ)` whose element coordinates along the orbit have the harmonic coefficients
/// `coeffs[l]` (`[c0, a1, b1, …]`), by RK4 with `steps` steps.
fn rk4_monodromy(
    m: &Mat<f64>,
    c: &Mat<f64>,
    k: &Mat<f64>,
    elements: &[(Vec<f64>, f64)],
    coeffs: &[Vec<f64>],
    omega: f64,
    steps: usize,
) -> Mat<f64> {
    let n = m.nrows();
    let minv = m.partial_piv_lu().inverse();
    let q = |l: usize, t: f64| {
        let cf = &coeffs[l];
        let h = (cf.len() - 1) / 2;
        (1..=h).fold(cf[0], |v, j| {
            let a = j as f64 * omega * t;
            v + cf[2 * j - 1] * a.cos() + cf[2 * j] * a.sin()
        })
    };
    // ẏ = F(t) y with y = (δx, δẋ).
    let f = |t: f64, y: &Mat<f64>| -> Mat<f64> {
        let mut kt = k.clone();
        for (l, (w, g)) in elements.iter().enumerate() {
            let kl = 3.0 * g * q(l, t).powi(2);
            for i in 0..n {
                for j in 0..n {
                    kt[(i, j)] += w[i] * kl * w[j];
                }
            }
        }
        let x = y.subrows(0, n);
        let v = y.subrows(n, n);
        let acc = -(&minv * (&kt * x + c * v));
        Mat::from_fn(2 * n, y.ncols(), |r, col| {
            if r < n {
                v[(r, col)]
            } else {
                acc[(r - n, col)]
            }
        })
    };
    let period = 2.0 * PI / omega;
    let dt = period / steps as f64;
    let mut y = Mat::<f64>::identity(2 * n, 2 * n);
    for s in 0..steps {
        let t = s as f64 * dt;
        let k1 = f(t, &y);
        let k2 = f(t + 0.5 * dt, &(&y + &k1 * (0.5 * dt)));
        let k3 = f(t + 0.5 * dt, &(&y + &k2 * (0.5 * dt)));
        let k4 = f(t + dt, &(&y + &k3 * dt));
        y = &y + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0);
    }
    y
}

fn moduli(mut v: Vec<Complex64>) -> Vec<f64> {
    let mut m: Vec<f64> = v.drain(..).map(|z| z.norm()).collect();
    m.sort_by(f64::total_cmp);
    m
}

fn example(path: &str) -> railvib::config::FrcJob {
    load_system_job(&Path::new(env!("CARGO_MANIFEST_DIR")).join(path), &[])
        .expect("the example loads")
}

/// NLvib's example 02 (M = diag(1, 0.05), non-proportional C, cubic springs 1.0 on x1 and
/// 0.0042 on x1 − x2, 0.11 cos Ωt on x1, H = 7): the branch between the two folds of the
/// S-curve near Ω ≈ 1.206–1.215 is a saddle (one real multiplier above +1); at each fold a
/// real multiplier crosses +1 within 1e-4 of the fold's Ω; the count of multipliers outside the
/// unit circle changes by one at a fold and by two at a Neimark–Sacker point.
#[test]
fn nlvib_example_02_middle_branch_is_a_saddle() {
    let job = example("examples/nlvib-02.toml");
    let r = frc::run(&job, &FrcOptions::default(), &mut Silent).unwrap();
    assert_eq!(r.branches.len(), 1);
    let b = &r.branches[0];
    let folds: Vec<usize> = (0..b.rows.len())
        .filter(|&i| b.rows[i].kind == PointKind::Fold)
        .collect();
    assert_eq!(folds.len(), 2, "two folds expected");
    for i in folds[0] + 1..folds[1] {
        let f = b.rows[i]
            .floquet
            .as_ref()
            .and_then(|s| s.computed())
            .unwrap();
        assert!(
            f.real_above_one == 1 && f.is_confident(),
            "Ω = {}: the middle branch must be a saddle, got {f:?}",
            b.rows[i].omega
        );
    }
    crossings_are_consistent(b, &folds);
    let ns: Vec<_> = b
        .bifurcations
        .iter()
        .filter(|x| x.label == "neimark_sacker")
        .collect();
    assert_eq!(ns.len(), 2, "{:?}", b.bifurcations);
}

/// At each fold of the branch (rows `folds`) a real multiplier crosses +1 within 1e-4 relative
/// of the fold's Ω (the bound), and at every bifurcation the count of multipliers
/// outside the unit circle changes by one (two at a Neimark–Sacker point).
fn crossings_are_consistent(b: &railvib::jobs::frc::BranchResult, folds: &[usize]) {
    let outside = |f: &railvib::analysis::stability::Floquet| {
        f.real_above_one + f.real_below_minus_one + f.complex_outside
    };
    let fold_labels: Vec<_> = b
        .bifurcations
        .iter()
        .filter(|x| x.label == "fold")
        .collect();
    assert_eq!(fold_labels.len(), folds.len(), "{:?}", b.bifurcations);
    for (x, &i) in fold_labels.iter().zip(folds) {
        let w = b.rows[i].omega;
        assert!(
            (x.omega - w).abs() <= 1e-4 * w,
            "fold at {w}, +1 at {}",
            x.omega
        );
    }
    for x in &b.bifurcations {
        let (a, c) = (
            b.rows[x.after]
                .floquet
                .as_ref()
                .and_then(|s| s.computed())
                .unwrap(),
            b.rows[x.after + 1]
                .floquet
                .as_ref()
                .and_then(|s| s.computed())
                .unwrap(),
        );
        let change = outside(a).abs_diff(outside(c));
        let expect = if x.label == "neimark_sacker" { 2 } else { 1 };
        assert_eq!(change, expect, "{x:?}");
    }
}

/// The Duffing example (NLvib 01, H = 7): its S-curve's two folds each carry a real multiplier
/// through +1 within 1e-4 of the fold's Ω, the branch between them is a saddle, and the count
/// outside the unit circle changes by one at each crossing.
#[test]
fn duffing_crossings_are_consistent() {
    let job = example("examples/duffing.toml");
    let r = frc::run(&job, &FrcOptions::default(), &mut Silent).unwrap();
    assert_eq!(r.branches.len(), 1);
    let b = &r.branches[0];
    let folds: Vec<usize> = (0..b.rows.len())
        .filter(|&i| b.rows[i].kind == PointKind::Fold)
        .collect();
    assert_eq!(folds.len(), 2, "two folds expected");
    for i in folds[0] + 1..folds[1] {
        let f = b.rows[i]
            .floquet
            .as_ref()
            .and_then(|s| s.computed())
            .unwrap();
        assert!(
            f.real_above_one == 1,
            "Ω = {}: between the folds one real multiplier lies above +1, got {f:?}",
            b.rows[i].omega
        );
    }
    crossings_are_consistent(b, &folds);
}

/// The fast multipliers of NLvib's example 02 (non-proportional damping) and of a 2-DOF system
/// with proportional damping agree with the RK4 integration of the physical variational
/// equations to 1e-6 in |μ|, on every point of the curve sampled. RK4's error at 4000 steps
/// per period is below 1e-9 here (halving the step changes |μ| by less than that).
#[test]
fn two_dof_multipliers_agree_with_the_physical_variational_equations() {
    let ex02 = example("examples/nlvib-02.toml");
    let proportional = {
        let mut j = example("examples/nlvib-02.toml");
        let m = Mat::from_fn(2, 2, |i, k| if i == k { [1.0, 0.5][i] } else { 0.0 });
        let kk = Mat::from_fn(2, 2, |i, k| [[1.5, -0.5], [-0.5, 0.5]][i][k]);
        let c = Mat::from_fn(2, 2, |i, k| 0.01 * m[(i, k)] + 0.02 * kk[(i, k)]);
        j.model.system = railvib::structure::system::LinearSystem::new(
            m,
            kk,
            railvib::structure::system::Damping::Matrix(c),
        )
        .unwrap();
        j
    };
    for job in [ex02, proportional] {
        let sys = &job.model.system;
        let c = match sys.damping() {
            railvib::structure::system::Damping::Matrix(c) => c.clone(),
            _ => unreachable!(),
        };
        let weights = [vec![1.0, 0.0], vec![1.0, -1.0]];
        let gammas = [1.0, 0.0042];
        let elements: Vec<(Vec<f64>, f64)> = weights.iter().cloned().zip(gammas).collect();
        let r = frc::run(&job, &FrcOptions::default(), &mut Silent).unwrap();
        let b = &r.branches[0];
        let nc = 2 * job.hb.harmonics + 1;
        let mut worst: f64 = 0.0;
        for i in (0..b.rows.len()).step_by(b.rows.len() / 12) {
            let p = &b.branch.points[i];
            let coeffs: Vec<Vec<f64>> = (0..2)
                .map(|l| p.unknowns[l * nc..(l + 1) * nc].to_vec())
                .collect();
            let z = rk4_monodromy(
                sys.mass(),
                &c,
                sys.stiffness(),
                &elements,
                &coeffs,
                p.omega,
                4000,
            );
            let reference = moduli(railvib::linalg::eigenvalues(&z).unwrap());
            let fast = moduli(
                b.rows[i]
                    .floquet
                    .as_ref()
                    .and_then(|s| s.computed())
                    .unwrap()
                    .multipliers
                    .clone(),
            );
            for (a, e) in fast.iter().zip(&reference) {
                worst = worst.max((a - e).abs());
            }
        }
        eprintln!("largest |μ| difference against RK4: {worst:e}");
        assert!(worst < 1e-6, "largest |μ| difference {worst:e}");
    }
}

/// A model without nonlinear elements is a valid linear structure: `frc` answers its FRF
/// with stability, and the multipliers are the closed-form exp(λ_j T) (reliability item 1).
#[test]
fn a_model_without_elements_gets_its_linear_multipliers() {
    let mut job = example("examples/nlvib-02.toml");
    job.model.elements.clear();
    let r = frc::run(&job, &FrcOptions::default(), &mut Silent).unwrap();
    let b = &r.branches[0];
    assert!(!b.rows.is_empty());
    for row in &b.rows {
        let f = row.floquet.as_ref().and_then(|s| s.computed()).unwrap();
        assert!(f.is_stable() && f.is_confident() && f.multipliers.len() == 4);
        assert!(f.max_abs < 1.0);
    }
}

/// Steps per period are bounded (reliability item 2): a vanishing Ω on the Duffing oscillator and
/// a stiffness of 1e100 give, with the splitting integrator, a capped point labelled not
/// confident, quickly, never a panic. The exponential integrator resolves only the modes that
/// last over the period, so at Ω = 1e-6 (a period of 6.3e6 s, over which the damped mode decays
/// to e^{−ξωT} = 0 in double precision) it needs no more than the harmonics' steps and returns
/// the exact multipliers of the linear orbit, 0; at Ω = 1e-300 and 0 it stays within the cap
/// and its multipliers are finite at Ω = 1e-300; at Ω = 0, where the period is infinite, both
/// integrators report the point as not computed (the stability checks), never as stable.
#[test]
fn steps_per_period_are_capped_and_labelled() {
    let job = example("examples/duffing.toml");
    let modes = railvib::modes::modal::ModalBasis::new(&job.model.system, job.hb.modes).unwrap();
    let fp = FloquetProblem::new(
        &modes,
        &job.model.attachments(),
        &job.model.elements,
        7,
        true,
    );
    let s = StabilitySettings {
        max_steps: 4096,
        ..StabilitySettings::default()
    };
    let x = vec![0.0; 15];
    let split = fp.clone().with_integrator(Integrator::Splitting);
    for omega in [1e-6, 1e-300] {
        let f = split.floquet(&x, omega, &s).expect("multipliers");
        assert!(
            f.capped && !f.is_confident() && f.steps <= 4096,
            "Ω = {omega}: {f:?}"
        );
    }
    // At Ω = 0 the period is infinite and the monodromy is not a number: not computed, never
    // stable.
    let f = split.floquet(&x, 0.0, &s);
    assert!(
        matches!(f, Err(FloquetFailure::NonFinite { omega }) if omega == 0.0),
        "{f:?}"
    );
    assert_eq!(Stability::from(f).label(), StabilityLabel::NotComputed);
    let exponential = fp.clone().with_integrator(Integrator::Exponential);
    let f = exponential.floquet(&x, 1e-6, &s).expect("multipliers");
    assert!(
        !f.capped && f.steps <= 4096 && f.max_abs == 0.0 && f.is_stable() && f.is_confident(),
        "{f:?}"
    );
    let f = exponential.floquet(&x, 1e-300, &s).expect("multipliers");
    assert!(
        f.steps <= 4096
            && f.multipliers
                .iter()
                .all(|m| m.re.is_finite() && m.im.is_finite()),
        "{f:?}"
    );
    let f = Stability::from(exponential.floquet(&x, 0.0, &s));
    assert!(
        f.label() == StabilityLabel::NotComputed && !f.is_confident(),
        "{f:?}"
    );
    let stiff = railvib::structure::system::LinearSystem::new(
        Mat::from_fn(1, 1, |_, _| 1.0),
        Mat::from_fn(1, 1, |_, _| 1e100),
        railvib::structure::system::Damping::None,
    )
    .unwrap();
    let modes =
        railvib::modes::modal::ModalBasis::new(&stiff, railvib::modes::modal::ModeSelection::All)
            .unwrap();
    let fp = FloquetProblem::new(
        &modes,
        &job.model.attachments(),
        &job.model.elements,
        7,
        true,
    );
    let f = fp
        .with_integrator(Integrator::Splitting)
        .floquet(&x, 1.0, &s)
        .expect("multipliers");
    assert!(f.capped && !f.is_confident(), "{f:?}");
}

/// A point whose multipliers cannot be computed is written as `not computed`, never as stable
/// (the stability checks): on the Duffing example's curve, the orbit of one point is replaced by one with a
/// NaN coefficient. Its `frc.csv` row says `not computed` and
/// is not confident, `frc.json` counts it with its reason, and the bifurcations are still
/// found between the computed rows on either side.
#[test]
fn a_point_whose_multipliers_fail_is_labelled_not_computed() {
    let job = example("examples/duffing.toml");
    let mut r = frc::run(&job, &FrcOptions::default(), &mut Silent).unwrap();
    let before = r.branches[0].bifurcations.clone();
    let modes = railvib::modes::modal::ModalBasis::new(&job.model.system, job.hb.modes).unwrap();
    let fp = FloquetProblem::new(
        &modes,
        &job.model.attachments(),
        &job.model.elements,
        job.hb.harmonics,
        job.hb.residual_correction,
    );
    let b = &mut r.branches[0];
    // A point away from the folds and the bifurcations, so that the crossings stay put.
    let i = (0..b.rows.len())
        .find(|&i| {
            i > 2
                && b.rows[i].kind != PointKind::Fold
                && before.iter().all(|x| x.after.abs_diff(i) > 2)
        })
        .expect("a point away from the bifurcations");
    let stable_before = b.rows[i].floquet.as_ref().unwrap().stable();
    assert!(stable_before.is_some());
    let mut x = b.branch.points[i].unknowns.clone();
    x[1] = f64::NAN;
    let f = fp.floquet(&x, b.rows[i].omega, &StabilitySettings::default());
    assert!(
        matches!(f, Err(FloquetFailure::NonFiniteOrbit { .. })),
        "{f:?}"
    );
    b.rows[i].floquet = Some(f.into());
    b.bifurcations = frc::bifurcations_of(&b.rows);
    assert_eq!(
        b.bifurcations.iter().map(|x| x.label).collect::<Vec<_>>(),
        before.iter().map(|x| x.label).collect::<Vec<_>>()
    );
    let csv = String::from_utf8(railvib::output::frc::frc_csv(&r, &[])).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows[i][col("stable")], "not computed");
    assert_eq!(rows[i][col("max_multiplier")], "");
    assert_eq!(rows[i][col("confident")], "0");
    let labelled = rows.iter().filter(|r| r[col("stable")] == "not computed");
    assert_eq!(labelled.count(), 1);
    let json: serde_json::Value = serde_json::from_slice(&railvib::output::frc::frc_json(
        &r,
        &toml::Table::new(),
        "test",
        serde_json::Value::Null,
    ))
    .unwrap();
    let st = &json["stability"];
    assert_eq!(st["not_computed_points"], 1);
    assert_eq!(st["not_computed"][0]["label"], "not computed");
    assert_eq!(st["not_computed"][0]["reason"], "non_finite_orbit");
}
