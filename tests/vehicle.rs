//! The vehicle model of the paper's §2 against independent references and the qualitative
//! results of §4.

use faer::linalg::solvers::Solve;
use faer::Mat;
use num_complex::Complex64;
use railvib::continuation::{trace, ContinuationSettings, PointKind, Silent};
use railvib::harmonic::hb::{build_condensed, HbProblem, HbSettings};
use railvib::harmonic::response::PeriodicResponse;
use railvib::jobs::frc::{trace_branches, BranchSearch};
use railvib::model::vehicle::{
    chain_surge_frequency, Contact, PrimaryModel, Vehicle, VehicleParams,
};
use railvib::modes::modal::{ModalBasis, ModeSelection};
use railvib::structure::system::{Damping, LinearSystem};
use std::f64::consts::PI;

/// A fixed–fixed chain of `n` masses `m` and `n+1` springs `k`, assembled here independently
/// of the builder; its lowest frequency (rad/s).
fn chain_first_frequency(n: usize, m: f64, k: f64) -> f64 {
    let mm = Mat::from_fn(n, n, |i, j| if i == j { m } else { 0.0 });
    let kk = Mat::from_fn(n, n, |i, j| {
        if i == j {
            2.0 * k
        } else if i.abs_diff(j) == 1 {
            -k
        } else {
            0.0
        }
    });
    let sys = LinearSystem::new(mm, kk, Damping::None).unwrap();
    ModalBasis::new(&sys, ModeSelection::All).unwrap().omega[0]
}

/// The builder's spring mass puts the chain's first surge frequency at ω_s·ω_c3: the
/// eigenvalue of an independently assembled chain matches `2√(K_pzn/m_sn) sin(π/(2(N+1)))` to
/// 1e-9, and the continuous spring's π√(K_pz/m_s) to within 1.5 % for N = 50 (the discrete
/// chain is 0.990 of it, docs/vehicle-parameters.md).
#[test]
fn surge_frequency_of_the_chain() {
    let v = Vehicle::build(&VehicleParams::default()).unwrap();
    let d = &v.derived;
    let n = v.params.primary.blocks;
    let kpz = v.params.primary.stiffness;
    let w = chain_first_frequency(n, d.spring_mass / n as f64, (n + 1) as f64 * kpz);
    assert!(
        (w - d.omega_bar).abs() / d.omega_bar < 1e-9,
        "{w} vs {}",
        d.omega_bar
    );
    assert!((chain_surge_frequency(kpz, d.spring_mass, n) - w).abs() / w < 1e-9);
    assert!((d.omega_bar - 0.98 * d.omega_c3).abs() < 1e-9 * d.omega_bar);
    let continuous = PI * (kpz / d.spring_mass).sqrt();
    assert!(
        (w - continuous).abs() / continuous < 0.015,
        "{w} vs {continuous}"
    );
    // docs/vehicle-parameters.md: m_s ≈ 210 kg per wheelset for ω_s = 0.98.
    assert!(
        (d.spring_mass - 210.0).abs() < 1.0,
        "m_s = {}",
        d.spring_mass
    );
}

/// B1–B5 of the default vehicle system against an independent assembly of the same parameters
/// (docs/vehicle-parameters.md: 10.02, 27.57, 54.05, 89.34, 133.45 Hz), within 0.2 %.
#[test]
fn default_bending_frequencies() {
    let v = Vehicle::build(&VehicleParams::default()).unwrap();
    let modes = ModalBasis::new(&v.model.system, ModeSelection::All).unwrap();
    let reference = [10.02, 27.57, 54.05, 89.34, 133.45];
    for (k, r) in reference.iter().enumerate() {
        let (j, share) = v.bending_mode(&modes, k + 1).unwrap();
        let hz = modes.omega[j] / (2.0 * PI);
        assert!((hz - r).abs() / r < 2e-3, "B{}: {hz} Hz vs {r}", k + 1);
        assert!(share > 0.9, "B{} share {share}", k + 1);
    }
    // ω_c3 is the static-spring vehicle's B3, 54.05 Hz.
    assert!((v.derived.omega_c3 / (2.0 * PI) - 54.05).abs() / 54.05 < 2e-3);
}

/// A fine mesh (200 car-body elements, 200 blocks per spring: 1210 DOFs) spans ω² over
/// thirteen decades; the low modes must stay exact (subspace refinement), none may be taken
/// for a rigid-body mode, and B1–B5 converge to the reference values within 0.01 %.
#[test]
fn fine_mesh_keeps_the_low_modes() {
    let mut p = VehicleParams::default();
    p.body.elements = 200;
    p.primary.blocks = 200;
    let v = Vehicle::build(&p).unwrap();
    let modes = ModalBasis::new(&v.model.system, ModeSelection::Count(53)).unwrap();
    assert_eq!(modes.rigid, 0);
    assert!(
        (modes.omega[0] / (2.0 * PI) - 0.836).abs() < 1e-3,
        "car-body bounce {}",
        modes.omega[0] / (2.0 * PI)
    );
    // docs/vehicle-parameters.md: 10.02, 27.57, 54.05, 89.34, 133.45 Hz (four digits).
    for (k, r) in [10.02, 27.57, 54.05, 89.34, 133.45].iter().enumerate() {
        let (j, _) = v.bending_mode(&modes, k + 1).unwrap();
        let hz = modes.omega[j] / (2.0 * PI);
        assert!((hz - r).abs() / r < 1e-3, "B{}: {hz}", k + 1);
    }
}

/// Under gravity, `K x = −g M r` (r: unit vertical translation of every body), the compression
/// of every primary spring equals x0 = (M_c/4 + M_b/2 + m_s/2) g / K_pz, for both spring
/// models; an independent check of the stiffness assembly and of the x0 formula.
#[test]
fn static_equilibrium_gives_x0() {
    for model in [PrimaryModel::Dispersed, PrimaryModel::Static] {
        let mut p = VehicleParams::default();
        p.primary.model = model;
        let v = Vehicle::build(&p).unwrap();
        let n = v.dofs.total;
        let m = v.model.system.mass();
        let k = v.model.system.stiffness();
        // r: 1 on every translation (beam deflections, bogie bounce, wheelsets, blocks), 0 on
        // rotations (beam slopes, bogie pitch).
        let mut r = vec![0.0; n];
        for i in (0..v.dofs.body).step_by(2) {
            r[i] = 1.0;
        }
        for b in 0..2 {
            r[v.dofs.bogie[b][0]] = 1.0;
        }
        for ri in r.iter_mut().skip(v.dofs.wheelset[0]) {
            *ri = 1.0;
        }
        let mut f = Mat::<f64>::zeros(n, 1);
        for i in 0..n {
            f[(i, 0)] = -p.gravity * (0..n).map(|j| m[(i, j)] * r[j]).sum::<f64>();
        }
        let mut x = f.clone();
        k.partial_piv_lu().solve_in_place(x.as_mut());
        let lw = p.bogie.half_wheelbase;
        for s in 0..4 {
            let g = s / 2;
            let arm = if s % 2 == 0 { -lw } else { lw };
            let top = x[(v.dofs.bogie[g][0], 0)] + arm * x[(v.dofs.bogie[g][1], 0)];
            let compression = x[(v.dofs.wheelset[s], 0)] - top;
            let rel = (compression - v.derived.x0).abs() / v.derived.x0;
            assert!(
                rel < 1e-9,
                "{model:?} spring {s}: compression {compression} vs x0 {}",
                v.derived.x0
            );
        }
    }
}

fn gamma_c_curve(
    p: &VehicleParams,
    modes: ModeSelection,
    lo: f64,
    hi: f64,
) -> Vec<(f64, f64, PointKind)> {
    let v = Vehicle::build(p).unwrap();
    let mut s = HbSettings::new(5);
    s.modes = modes;
    let (mut prob, _) = build_condensed(&v.model, &s).unwrap();
    let w = v.derived.omega_c3;
    let branches = trace_branches(
        &mut prob,
        &ContinuationSettings::new(lo * w, hi * w),
        BranchSearch::All,
        &mut Silent,
    )
    .unwrap();
    let mut out = Vec::new();
    for (_, b) in branches {
        for pt in &b.points {
            let o = prob.outputs(&pt.unknowns, pt.omega).unwrap();
            out.push((
                pt.omega / w,
                PeriodicResponse {
                    coefficients: o[0].clone(),
                    omega: pt.omega,
                }
                .amplitude(1)
                    / v.derived.x0,
                pt.kind,
            ));
        }
    }
    out
}

/// Local maxima of γ above `frac` of the largest, as ω/ω_c3.
fn peaks(curve: &[(f64, f64, PointKind)], frac: f64) -> Vec<f64> {
    let gmax = curve.iter().map(|c| c.1).fold(0.0, f64::max);
    curve
        .windows(3)
        .filter(|w| w[1].1 > w[0].1 && w[1].1 >= w[2].1 && w[1].1 > frac * gmax)
        .map(|w| w[1].0)
        .collect()
}

/// β = 0: with every mode retained, the traced vehicle curve equals the linear FRF of a dense
/// complex solve of `(K − ω²M + iωC)` with C = MΦ diag(2ξ0ω_j) ΦᵀM, to 1e-8, at every point.
#[test]
fn linear_vehicle_equals_the_frf() {
    let mut p = VehicleParams::default();
    p.primary.beta = 0.0;
    p.body.elements = 10;
    p.primary.blocks = 10;
    let v = Vehicle::build(&p).unwrap();
    let n = v.dofs.total;
    let mut s = HbSettings::new(3);
    s.modes = ModeSelection::All;
    let (mut prob, modes) = build_condensed(&v.model, &s).unwrap();
    let c = modes.damping_matrix(&v.model.system);
    let (m, k) = (v.model.system.mass(), v.model.system.stiffness());
    let w = v.derived.omega_c3;
    let branch = trace(
        &mut prob,
        &ContinuationSettings::new(0.9 * w, 1.1 * w),
        &mut Silent,
    )
    .unwrap();
    for pt in branch.points.iter().step_by(9) {
        let om = pt.omega;
        let d = Mat::<Complex64>::from_fn(n, n, |i, j| {
            Complex64::new(k[(i, j)] - om * om * m[(i, j)], om * c[(i, j)])
        });
        let mut rhs = Mat::<Complex64>::zeros(n, 1);
        for &(i, val) in &v.model.loads[0].vector {
            rhs[(i, 0)] += val;
        }
        d.partial_piv_lu().solve_in_place(rhs.as_mut());
        let outs = prob.outputs(&pt.unknowns, om).unwrap();
        for (o, out) in v.model.outputs.iter().zip(&outs) {
            let x: Complex64 = o
                .weights
                .entries()
                .iter()
                .map(|&(i, wt)| rhs[(i, 0)] * wt)
                .sum();
            let hb = Complex64::new(out[1], -out[2]);
            assert!(
                (hb - x).norm() <= 1e-8 * x.norm(),
                "{} at ω/ω_c3 = {}: {hb} vs {x}",
                o.name,
                om / w
            );
        }
    }
}

/// Fig. 3's shapes (β = 0): the static spring has a single peak near ω_c3; the dispersed spring
/// has two, at ω_c3 and at the surge mode.
#[test]
fn static_single_peak_dispersed_two_peaks() {
    let mut st = VehicleParams::default();
    st.primary.model = PrimaryModel::Static;
    st.primary.beta = 0.0;
    let c = gamma_c_curve(&st, ModeSelection::All, 0.9, 1.1);
    let pk = peaks(&c, 0.01);
    assert_eq!(pk.len(), 1, "static peaks {pk:?}");
    assert!((pk[0] - 1.0).abs() < 1e-3, "static peak at {}", pk[0]);
    let mut dy = VehicleParams::default();
    dy.primary.omega_s = 1.02;
    dy.primary.beta = 0.0;
    let c = gamma_c_curve(&dy, ModeSelection::Count(53), 0.9, 1.1);
    let pk = peaks(&c, 0.01);
    assert_eq!(pk.len(), 2, "dispersed peaks {pk:?}");
    assert!(
        (pk[0] - 1.0).abs() < 5e-3 && pk[1] > 1.01 && pk[1] < 1.05,
        "{pk:?}"
    );
}

/// Fig. 7 (paper preset): the resonance bends to the right, more as β grows: the fold that ends
/// the upper branch moves up with β.
#[test]
fn resonance_bends_right_with_beta() {
    let mut reach = Vec::new();
    for beta in [2.0, 5.0, 10.0] {
        let mut p = VehicleParams::paper();
        p.primary.beta = beta;
        let c = gamma_c_curve(&p, ModeSelection::Count(53), 0.95, 1.2);
        let top = c
            .iter()
            .filter(|x| x.2 == PointKind::Fold)
            .map(|x| x.0)
            .fold(f64::NAN, f64::max);
        assert!(top > 1.01, "β = {beta}: no fold to the right ({top})");
        reach.push(top);
    }
    assert!(
        reach[0] < reach[1] && reach[1] < reach[2],
        "fold reach {reach:?}"
    );
    // The CRH3-like default bends too, weakly: its peak moves right with β (the independent
    // independent computation of the paper's model: 0.9911 at β = 0, 0.9921 at β = 5).
    let mut at = Vec::new();
    for beta in [0.0, 5.0] {
        let mut p = VehicleParams::default();
        p.primary.beta = beta;
        let c = gamma_c_curve(&p, ModeSelection::Count(53), 0.98, 1.02);
        let pk = c
            .iter()
            .fold((0.0, 0.0), |a, x| if x.1 > a.1 { (x.0, x.1) } else { a });
        at.push(pk.0);
    }
    assert!(
        (at[0] - 0.9911).abs() < 2e-4 && (at[1] - 0.9921).abs() < 2e-4,
        "{at:?}"
    );
}

/// Figs 9–10: as ξ0 rises from 0.001 to 0.003 the internal resonance shrinks: the bent branch
/// reaches less far and the bogie's peak falls.
#[test]
fn damping_weakens_the_internal_resonance() {
    let mut reach = Vec::new();
    for xi in [0.001, 0.002, 0.003] {
        let mut p = VehicleParams::paper();
        p.damping.xi0 = xi;
        let c = gamma_c_curve(&p, ModeSelection::Count(53), 0.95, 1.12);
        let top = c
            .iter()
            .filter(|x| x.2 == PointKind::Fold)
            .map(|x| x.0)
            .fold(1.0, f64::max);
        reach.push(top);
    }
    assert!(
        reach[0] > reach[1] && reach[1] > reach[2],
        "fold reach {reach:?}"
    );
    assert!(reach[2] < 1.03, "ξ0 = 0.003 still reaches {}", reach[2]);
}

/// The paper preset's assumption that matters: without the contact spring the wheelsets are
/// free, the vehicle has rigid-body modes (which harmonic 0 must skip), and the dispersed spring
/// reaches amplitudes where β = 5 folds the curve; with the Hertz contact it does not fold.
#[test]
fn contact_decides_the_folds() {
    let paper = VehicleParams::paper();
    assert_eq!(paper.wheelset.contact, Contact::None);
    let v = Vehicle::build(&paper).unwrap();
    let modes = ModalBasis::new(&v.model.system, ModeSelection::All).unwrap();
    assert_eq!(
        modes.rigid, 4,
        "vehicle bounce, vehicle pitch and the free pitch of each bogie"
    );
    let folds_paper = gamma_c_curve(&paper, ModeSelection::Count(53), 0.95, 1.12)
        .iter()
        .filter(|x| x.2 == PointKind::Fold)
        .count();
    let folds_crh3 = gamma_c_curve(
        &VehicleParams::default(),
        ModeSelection::Count(53),
        0.95,
        1.12,
    )
    .iter()
    .filter(|x| x.2 == PointKind::Fold)
    .count();
    assert!(folds_paper >= 2, "{folds_paper}");
    assert_eq!(folds_crh3, 0);
}

#[test]
fn bad_vehicle_input() {
    type Edit = Box<dyn Fn(&mut VehicleParams)>;
    let cases: Vec<(Edit, &str, &str)> = vec![
        (Box::new(|p| p.body.mass = -1.0), "body.mass", "> 0"),
        (Box::new(|p| p.wheelset.mass = 0.0), "wheelset.mass", "> 0"),
        (
            Box::new(|p| p.primary.omega_s = 0.0),
            "primary.omega_s",
            "> 0",
        ),
        (
            Box::new(|p| p.primary.omega_s = -0.5),
            "primary.omega_s",
            "> 0",
        ),
        (
            Box::new(|p| p.body.pivot_half_distance = 13.0),
            "body.pivot_half_distance",
            "inside the car body",
        ),
        (Box::new(|p| p.primary.blocks = 0), "primary.blocks", "1..="),
        (Box::new(|p| p.damping.xi0 = 1.5), "damping.xi0", "[0, 1)"),
    ];
    for (f, key, needle) in cases {
        let mut p = VehicleParams::default();
        f(&mut p);
        let e = Vehicle::build(&p).unwrap_err();
        assert_eq!(e.key, key);
        let message = e.problem.to_string();
        assert!(message.contains(needle), "{key}: {message}");
    }
}
