//! Conformance of the three harmonic-balance solvers on each shared reference model
//! (`railvib::test_models`): the condensed problem on the modal receptance (paper Eq. 19, every
//! mode, residual correction on), the condensed problem on the direct receptance (the dynamic
//! stiffness solved at each harmonic) and the full-order problem (every DOF's Fourier
//! coefficients, NLvib's formulation) must give the same periodic response at points along
//! a nonlinear branch, for every output and harmonic.
//!
//! Tolerance. None of the three truncates anything on these models: every mode is retained,
//! so the modal sum equals the direct receptance up to the eigendecomposition's round-off,
//! and the condensation is exact (paper §3). What separates them is the Newton tolerance and
//! round-off: each point is solved to `‖R‖∞ ≤ 1e-13` relative to its own scale, and the
//! fixed-Ω Jacobians along these curves, away from the folds (where no fixed-Ω solve is
//! made), have condition numbers below ~1e4 (tests/newton_accuracy.rs measures them on the
//! same models), so the solutions agree to ~1e-9 of the response amplitude; 1e-8 leaves a
//! decade, and is the tolerance of tests/engine_checks.rs `condensed_agrees_with_full_order`.
//!
//! The modal receptance needs the damping to be diagonal in the modes: on NLvib's example 02,
//! whose damping is not proportional, the modal solver keeps only `diag(ΦᵀCΦ)` and so solves
//! another problem; there the check runs the direct and full-order solvers only, and the modal
//! one on the same model with a proportional damping.
//!
//! The vehicle presets add the truncated basis that the jobs actually use (53 of 250 modes
//! with the static residual flexibility): there the modal solver is checked against direct
//! on 53, 106 and every mode, the error falling as the basis grows and vanishing to round-off
//! on every mode.

use railvib::condense::receptance::ReceptanceMethod;
use railvib::continuation::{
    solve_at, trace, ContinuationSettings, Outcome, PointKind, Scaling, Silent,
};
use railvib::harmonic::hb::{build_condensed, build_full_order, HbProblem, HbSettings};
use railvib::harmonic::newton::NewtonSettings;
use railvib::model::Model;
use railvib::modes::modal::ModeSelection;
use railvib::test_models::{chain_model, duffing, nlvib_ex02, nlvib_ex02_damping, rayleigh};

/// Relative agreement required of the three solvers (module docs).
const TOLERANCE: f64 = 1e-8;

fn tight() -> NewtonSettings {
    NewtonSettings {
        max_iterations: 20,
        tolerance: 1e-13,
    }
}

fn settings(h: usize, samples: Option<usize>, method: ReceptanceMethod) -> HbSettings {
    let mut s = HbSettings::new(h);
    s.samples = samples;
    s.receptance = method;
    s
}

/// Traces `model` over `[lo, hi]` with the direct solver and, at every seventh regular point,
/// solves the modal (when `modal`) and the full-order problems from it; returns the worst
/// difference over every output coefficient, relative to the point's largest coefficient, for
/// (modal − direct, full − direct), and the number of points compared.
///
/// Every output of the models used here is one DOF, in DOF order, so the direct solution's
/// outputs are a full-order guess.
fn compare(
    model: &Model,
    h: usize,
    samples: Option<usize>,
    (lo, hi): (f64, f64),
    modal: bool,
) -> (f64, f64, usize) {
    let n = model.system.dofs();
    assert_eq!(model.outputs.len(), n, "every DOF is an output");
    let nc = 2 * h + 1;
    let (mut direct, _) =
        build_condensed(model, &settings(h, samples, ReceptanceMethod::Direct)).unwrap();
    // The modal receptance refuses a non-proportional damping (ReceptanceError::
    // NonProportionalDamping), so it is built only where it applies.
    let mut modal_p = modal.then(|| {
        build_condensed(model, &settings(h, samples, ReceptanceMethod::Modal))
            .unwrap()
            .0
    });
    let mut full =
        build_full_order(model, &settings(h, samples, ReceptanceMethod::Direct)).unwrap();
    let branch = trace(&mut direct, &ContinuationSettings::new(lo, hi), &mut Silent).unwrap();
    assert!(
        matches!(branch.outcome, Outcome::Finished(_)),
        "{:?}",
        branch.outcome
    );
    let (mut worst_modal, mut worst_full, mut compared) = (0.0f64, 0.0f64, 0);
    for pt in branch
        .points
        .iter()
        .filter(|p| p.kind != PointKind::Fold)
        .step_by(7)
    {
        let w = pt.omega;
        let (xd, _) = solve_at(&mut direct, w, &pt.unknowns, branch.scaling, &tight()).unwrap();
        let od = direct.outputs(&xd, w).unwrap();
        let scale = od.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
        let diff = |o: &[Vec<f64>]| {
            od.iter()
                .flatten()
                .zip(o.iter().flatten())
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs() / scale))
        };
        if let Some(modal_p) = modal_p.as_mut() {
            let (xm, _) = solve_at(modal_p, w, &xd, branch.scaling, &tight()).unwrap();
            worst_modal = worst_modal.max(diff(&modal_p.outputs(&xm, w).unwrap()));
        }
        let guess: Vec<f64> = od.iter().flatten().copied().collect();
        assert_eq!(guess.len(), n * nc);
        let full_scaling = Scaling {
            unknowns: scale,
            omega: 1.0,
            residual: scale * full.residual_scale(),
        };
        let (xf, _) = solve_at(&mut full, w, &guess, full_scaling, &tight()).unwrap();
        worst_full = worst_full.max(diff(&full.outputs(&xf, w).unwrap()));
        compared += 1;
    }
    (worst_modal, worst_full, compared)
}

fn check(name: &str, r: (f64, f64, usize), modal: bool) {
    let (m, f, k) = r;
    eprintln!("{name}: {k} points, modal − direct {m:.2e}, full-order − direct {f:.2e}");
    assert!(k >= 5, "{name}: only {k} points compared");
    if modal {
        assert!(m < TOLERANCE, "{name}: modal against direct {m:e}");
    }
    assert!(f < TOLERANCE, "{name}: full order against direct {f:e}");
}

/// NLvib's Duffing oscillator with NLvib's settings (H = 7, 29 samples;
/// tests/data/nlvib-duffing/README.md), over NLvib's range Ω = 0.5–1.65: two folds.
#[test]
fn duffing_three_solvers_agree() {
    let r = compare(&duffing(0.1), 7, Some(29), (0.5, 1.65), true);
    check("Duffing", r, true);
}

/// The five-mass chain (three element kinds, a harmonic-2 load), H = 5, over Ω = 2–20 rad/s
/// (its first two resonances).
#[test]
fn chain_three_solvers_agree() {
    let r = compare(&chain_model(5), 5, None, (2.0, 20.0), true);
    check("chain of 5", r, true);
}

/// NLvib's example 02 with its non-proportional damping (direct and full order), and with a
/// proportional damping `C = 0.01 M + 0.01 K` (all three), H = 7, over Ω = 0.8–1.4
/// (examples/nlvib-02.toml).
#[test]
fn nlvib_ex02_solvers_agree() {
    let r = compare(
        &nlvib_ex02(nlvib_ex02_damping()),
        7,
        None,
        (0.8, 1.4),
        false,
    );
    check("NLvib ex02", r, false);
    let base = nlvib_ex02(nlvib_ex02_damping());
    let c = rayleigh(base.system.mass(), base.system.stiffness(), 0.01, 0.01);
    let r = compare(&nlvib_ex02(c), 7, None, (0.8, 1.4), true);
    check("NLvib ex02, proportional damping", r, true);
}

/// Largest difference of the outputs `a` against `b`, relative to `b`'s largest coefficient.
fn worst_relative(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    let scale = b.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    a.iter()
        .flatten()
        .zip(b.iter().flatten())
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs() / scale))
}

/// The vehicle presets (presets/*.toml, 250 DOFs, β = 5, H = 5), on the job's own truncated
/// basis and on larger ones, against the direct receptance and the full-order problem on every
/// DOF (250 DOFs × 11 coefficients, the modal damping as the dense `C = MΦ diag(2ξω) ΦᵀM`).
///
/// Along the preset's own curve (ω/ω_c3 0.9–1.15, traced on its 53 retained modes with the
/// truncated modes' static residual flexibility), at four regular points spread over the
/// branch, the direct condensed solution is solved from the traced one; the full-order one from
/// every DOF's response to it (`hb::full_response`); and the modal problem on 53, 106 and every
/// mode from the traced one.
/// - Full order and every-mode modal against direct: nothing is truncated, to [`TOLERANCE`]
///   (module docs).
/// - The truncated bases: the error of the modal sum is the dynamic part of the dropped
///   modes' response that the static correction leaves, `Σ_{j>h} φ_jφ_jᵀ (kΩ)²/(ω_j²(ω_j² −
///   (kΩ)²))`, which falls as the cut-off `ω_h` rises: the error on 106 modes must be below
///   the error on 53, and the error on 53 below 1e-3, the size of the effect of the static
///   correction itself on the paper's upper fold (1.0856 against 1.0872 without it,
///   docs/paper-reproduction.md), which the truncation must not rival.
#[test]
fn vehicle_presets_truncated_basis_direct_and_full_order_agree() {
    const TRUNCATION_53: f64 = 1e-3;
    for name in railvib::test_models::preset_names() {
        let vj = railvib::test_models::preset(name, &[]).unwrap();
        let job = &vj.job;
        let (mut traced, basis) = build_condensed(&job.model, &job.hb).unwrap();
        assert_eq!(basis.retained, 53, "{name}: the preset's basis");
        let with_modes = |modes: ModeSelection, receptance: ReceptanceMethod| {
            let mut s = job.hb.clone();
            s.modes = modes;
            s.receptance = receptance;
            s
        };
        let (mut direct, all_modes) = build_condensed(
            &job.model,
            &with_modes(ModeSelection::All, ReceptanceMethod::Direct),
        )
        .unwrap();
        let mut modal: Vec<_> = [ModeSelection::Count(106), ModeSelection::All]
            .into_iter()
            .map(|m| {
                build_condensed(&job.model, &with_modes(m, ReceptanceMethod::Modal))
                    .unwrap()
                    .0
            })
            .collect();
        let mut full = build_full_order(
            &job.model,
            &with_modes(ModeSelection::All, ReceptanceMethod::Direct),
        )
        .unwrap();
        let branch = trace(&mut traced, &job.continuation, &mut Silent).unwrap();
        assert!(
            matches!(branch.outcome, Outcome::Finished(_)),
            "{name}: {:?}",
            branch.outcome
        );
        let regular: Vec<_> = branch
            .points
            .iter()
            .filter(|p| p.kind != PointKind::Fold)
            .collect();
        // [53 modes, 106 modes, every mode, full order], each against direct.
        let mut worst = [0.0f64; 4];
        for i in 1..=4 {
            let pt = regular[i * (regular.len() - 1) / 5];
            let w = pt.omega;
            let (xd, _) = solve_at(&mut direct, w, &pt.unknowns, branch.scaling, &tight()).unwrap();
            let od = direct.outputs(&xd, w).unwrap();
            let mut errors = [0.0f64; 4];
            errors[0] = worst_relative(&traced.outputs(&pt.unknowns, w).unwrap(), &od);
            for (e, p) in errors[1..3].iter_mut().zip(modal.iter_mut()) {
                let (xm, _) = solve_at(p, w, &pt.unknowns, branch.scaling, &tight()).unwrap();
                *e = worst_relative(&p.outputs(&xm, w).unwrap(), &od);
            }
            let guess: Vec<f64> = railvib::harmonic::hb::full_response(
                &mut direct,
                &job.model,
                &all_modes,
                false,
                &xd,
                w,
            )
            .unwrap()
            .into_iter()
            .flatten()
            .collect();
            assert_eq!(guess.len(), full.unknowns());
            let scale = guess.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let full_scaling = Scaling {
                unknowns: scale,
                omega: w,
                residual: scale * full.residual_scale(),
            };
            let (xf, _) = solve_at(&mut full, w, &guess, full_scaling, &tight()).unwrap();
            errors[3] = worst_relative(&full.outputs(&xf, w).unwrap(), &od);
            eprintln!(
                "{name} at Ω = {w:.4} rad/s, against direct: 53 modes {:.2e}, 106 modes {:.2e}, \
                 every mode {:.2e}, full order {:.2e}",
                errors[0], errors[1], errors[2], errors[3]
            );
            for (w, e) in worst.iter_mut().zip(errors) {
                *w = w.max(e);
            }
        }
        let [m53, m106, every, full_order] = worst;
        assert!(full_order < TOLERANCE, "{name}: full order {full_order:e}");
        assert!(every < TOLERANCE, "{name}: every mode {every:e}");
        assert!(m53 < TRUNCATION_53, "{name}: 53 modes {m53:e}");
        assert!(
            m106 < m53,
            "{name}: 106 modes {m106:e} not closer than 53 modes {m53:e}"
        );
    }
}
