//! `folds`: the fold curves against the folds `frc` locates, the extended Jacobian against
//! finite differences, the cusp against the closed form of the single-harmonic Duffing
//! oscillator, and the cusp under step refinement.

use railvib::config::{load_system_job, FrcJob};
use railvib::continuation::{ContinuationProblem, PointKind, Silent};
use railvib::folds::extended::{null_vector, FoldSystem};
use railvib::folds::family::{Family, ScaledFamily};
use railvib::folds::{self, FoldsJob, FoldsResult, TurnKind};
use railvib::frc::{self, BranchSearch, FrcOptions};
use railvib::hb::{build_condensed, HbProblem};
use railvib::parameter::ParamRange;
use std::path::{Path, PathBuf};
use std::process::Command;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");
const BIN: &str = env!("CARGO_BIN_EXE_railvib");

fn duffing_path() -> PathBuf {
    Path::new(ROOT).join("examples/duffing.toml")
}

/// The job of `path` with `base` overrides and `key = p`.
fn builder(
    path: PathBuf,
    key: &'static str,
    base: Vec<String>,
) -> impl Fn(f64) -> Result<FrcJob, String> + Sync {
    move |p: f64| {
        let mut set = base.clone();
        set.push(format!("{key}={p:?}"));
        load_system_job(&path, &set).map_err(|e| e.to_string())
    }
}

fn run_folds(
    path: PathBuf,
    key: &'static str,
    base: Vec<String>,
    (start, end): (f64, f64),
    step_factor: f64,
) -> FoldsResult {
    let build = builder(path, key, base);
    let job = FoldsJob {
        range: ParamRange {
            key: key.into(),
            start,
            end,
        },
        build: &build,
        seeds: 3,
        force_rebuild: false,
        step_factor,
    };
    let r = folds::run(&job, &mut Silent).unwrap();
    assert!(r.is_complete(), "{:?}", r.first_problem());
    r
}

fn h1() -> Vec<String> {
    vec![
        "harmonic_balance.harmonics=1".into(),
        "harmonic_balance.time_samples=5".into(),
    ]
}

/// The cusp of the single-harmonic Duffing oscillator `m x'' + c x' + k x + γ x³ = P cos Ωt`.
/// With `x = a cos(Ωt − φ)`, `A = a²`, `u = k − mΩ²` the amplitude equation is
/// `F(A) = (9γ²/16) A³ + (3γu/2) A² + (u² + c²Ω²) A − P² = 0`. Folds: `F = F_A = 0`; the cusp
/// also has `F_AA = 0`, so `A = −8u/(9γ)`, and then `F_A = 0` gives `u² = 3c²Ω²`, i.e.
/// `mΩ² − √3 cΩ − k = 0` (hardening, `u < 0`), independent of γ and P, and `F = 0` gives
/// `P² = (32√3/27) c³Ω³/γ`.
fn closed_form_cusp(m: f64, c: f64, k: f64) -> (f64, f64) {
    let s3 = 3f64.sqrt();
    let omega = (s3 * c + (3.0 * c * c + 4.0 * m * k).sqrt()) / (2.0 * m);
    (omega, 32.0 * s3 / 27.0 * c.powi(3) * omega.powi(3))
}

/// The only cusp of a result.
fn the_cusp(r: &FoldsResult) -> (f64, f64) {
    let cusps: Vec<_> = r
        .cusps
        .iter()
        .filter(|k| k.kind == TurnKind::Cusp)
        .collect();
    assert_eq!(cusps.len(), 1, "{:?}", r.cusps);
    (cusps[0].value, cusps[0].omega)
}

/// Issue 13's check: the closed-form single-harmonic cusp met at H = 1 to 1e-6, with the
/// force amplitude (loads family) and γ (elements family) as the parameter, on
/// examples/duffing.toml (m = 1, c = 0.05, k = 1, γ = 0.1, P = 0.18).
#[test]
fn duffing_cusp_meets_the_closed_form_at_h1() {
    let (omega_c, p2g) = closed_form_cusp(1.0, 0.05, 1.0);
    // P_c = sqrt(p2g/γ) at γ = 0.1; γ_c = p2g/P² at P = 0.18.
    let cases = [
        ("force.0.amplitude", (0.02, 0.18), (p2g / 0.1).sqrt()),
        ("nonlinear.0.coefficient", (0.001, 0.1), p2g / (0.18 * 0.18)),
    ];
    for (key, range, value_c) in cases {
        let r = run_folds(duffing_path(), key, h1(), range, 1.0);
        let (v, w) = the_cusp(&r);
        let (ev, ew) = ((v - value_c) / value_c, (w - omega_c) / omega_c);
        eprintln!(
            "{key}: cusp at {v} (closed form {value_c}, {ev:e}), Ω = {w} ({omega_c}, {ew:e})"
        );
        assert!(ev.abs() <= 1e-6 && ew.abs() <= 1e-6, "{key}: {ev:e} {ew:e}");
    }
}

/// The same with the modal damping ratio ξ as the parameter (the damping family: the modes
/// kept, every modal damping coefficient scaled), on the Duffing oscillator written with
/// `modal_damping = ξ` (c = 2ξ√(km)). The closed form gives Ω and P² γ/c³ as functions of c,
/// so the cusp's ξ solves `P²γ = (32√3/27) c³ Ω(c)³` (bisection: the right side increases with
/// c).
#[test]
fn duffing_cusp_in_the_damping_ratio_meets_the_closed_form() {
    let dir = std::env::temp_dir().join(format!("railvib-folds-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("duffing_modal.toml");
    let text = std::fs::read_to_string(duffing_path())
        .unwrap()
        .replace("damping = [[0.05]]", "modal_damping = 0.025");
    std::fs::write(&path, text).unwrap();
    let target = 0.18f64.powi(2) * 0.1;
    let (mut lo, mut hi) = (1e-4, 0.2);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if closed_form_cusp(1.0, mid, 1.0).1 > target {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let c = 0.5 * (lo + hi);
    let (omega_c, _) = closed_form_cusp(1.0, c, 1.0);
    let xi_c = c / 2.0;
    let r = run_folds(path, "system.modal_damping", h1(), (0.005, 0.08), 1.0);
    assert_eq!(
        serde_json::to_value(r.family).unwrap(),
        serde_json::json!("damping")
    );
    let (v, w) = the_cusp(&r);
    let (ev, ew) = ((v - xi_c) / xi_c, (w - omega_c) / omega_c);
    eprintln!("ξ: cusp at {v} (closed form {xi_c}, {ev:e}), Ω = {w} ({omega_c}, {ew:e})");
    assert!(ev.abs() <= 1e-6 && ew.abs() <= 1e-6, "{ev:e} {ew:e}");
}

/// The folds `frc` locates at `p` (by the sign change of the tangent's Ω part along the
/// frequency response).
fn frc_folds(build: &dyn Fn(f64) -> Result<FrcJob, String>, p: f64) -> Vec<f64> {
    let job = build(p).unwrap();
    let opts = FrcOptions {
        search: BranchSearch::All,
        stability: None,
    };
    let r = frc::run(&job, &opts, &mut Silent).unwrap();
    r.branches
        .iter()
        .filter(|b| {
            matches!(
                b.origin,
                frc::BranchOrigin::LowEnd { .. }
                    | frc::BranchOrigin::HighEnd { .. }
                    | frc::BranchOrigin::Resonance { .. }
            )
        })
        .flat_map(|b| b.branch.points.iter())
        .filter(|q| q.kind == PointKind::Fold)
        .map(|q| q.omega)
        .collect()
}

/// Issue 13's check: every fold of `frc` at a few parameter values lies on a fold curve, to
/// 1e-6 relative in Ω. The fold curve's point at `p` is the extended system solved at fixed
/// `p`; `frc`'s fold is located independently, along the frequency response.
fn assert_frc_folds_on_curves(
    path: PathBuf,
    key: &'static str,
    base: Vec<String>,
    range: (f64, f64),
    values: &[f64],
) {
    let build = builder(path.clone(), key, base.clone());
    let job = FoldsJob {
        range: ParamRange {
            key: key.into(),
            start: range.0,
            end: range.1,
        },
        build: &build,
        seeds: 3,
        force_rebuild: false,
        step_factor: 1.0,
    };
    let r = folds::run(&job, &mut Silent).unwrap();
    assert!(r.is_complete(), "{:?}", r.first_problem());
    for &p in values {
        let on_curves = folds::folds_at(&job, &r, p).unwrap();
        let located = frc_folds(&build, p);
        assert!(!located.is_empty(), "{key} = {p}: frc finds no fold");
        for w in &located {
            let best = on_curves
                .iter()
                .map(|(_, o)| ((o - w) / w).abs())
                .fold(f64::INFINITY, f64::min);
            eprintln!("{key} = {p}: frc fold Ω = {w}, nearest on a fold curve {best:e} relative");
            assert!(
                best <= 1e-6,
                "{key} = {p}: fold at {w} is {best:e} off the curves"
            );
        }
    }
}

#[test]
fn frc_folds_lie_on_the_duffing_fold_curves() {
    assert_frc_folds_on_curves(
        duffing_path(),
        "force.0.amplitude",
        Vec::new(),
        (0.02, 0.18),
        &[0.08, 0.13, 0.17],
    );
}

/// The default vehicle in β: folds appear near β = 7.5 (Ω ≈ 0.9927 ω_c3); the folds of `frc`
/// on the symmetric branch at β = 9 and 11 lie on the fold curve.
#[test]
fn frc_folds_lie_on_the_vehicle_fold_curve_in_beta() {
    let build = |p: f64| {
        railvib::config::load(None, &[format!("primary.beta={p:?}")])
            .map(|l| l.job().clone())
            .map_err(|e| e.to_string())
    };
    let job = FoldsJob {
        range: ParamRange {
            key: "primary.beta".into(),
            start: 2.0,
            end: 12.0,
        },
        build: &build,
        seeds: 2,
        force_rebuild: false,
        step_factor: 1.0,
    };
    let r = folds::run(&job, &mut Silent).unwrap();
    assert!(r.is_complete(), "{:?}", r.first_problem());
    let (v, _) = the_cusp(&r);
    assert!((7.0..7.5).contains(&v), "cusp at β = {v}");
    for p in [9.0, 11.0] {
        let on_curves = folds::folds_at(&job, &r, p).unwrap();
        let located = frc_folds(&build, p);
        assert!(!located.is_empty(), "β = {p}: frc finds no fold");
        for w in &located {
            let best = on_curves
                .iter()
                .map(|(_, o)| ((o - w) / w).abs())
                .fold(f64::INFINITY, f64::min);
            eprintln!("β = {p}: frc fold Ω = {w}, nearest on the fold curve {best:e} relative");
            assert!(
                best <= 1e-6,
                "β = {p}: fold at {w} is {best:e} off the curve"
            );
        }
    }
}

/// Issue 13's check: the cusp's parameter value and frequency converge as the steps are
/// halved (H = 7, where no closed form exists). The cusp is a root of the tangent's `p` part,
/// located to 1e-13 whatever the step, so the two runs must agree far inside 1e-8.
#[test]
fn cusp_converges_under_step_refinement() {
    let key = "force.0.amplitude";
    let a = the_cusp(&run_folds(
        duffing_path(),
        key,
        Vec::new(),
        (0.02, 0.18),
        1.0,
    ));
    let b = the_cusp(&run_folds(
        duffing_path(),
        key,
        Vec::new(),
        (0.02, 0.18),
        0.5,
    ));
    let dv = ((a.0 - b.0) / b.0).abs();
    let dw = ((a.1 - b.1) / b.1).abs();
    eprintln!(
        "cusp: step 1: ({}, {}); step 1/2: ({}, {}); {dv:e}, {dw:e}",
        a.0, a.1, b.0, b.1
    );
    assert!(dv <= 1e-8 && dw <= 1e-8, "{dv:e} {dw:e}");
}

/// The extended Jacobian (analytic blocks and directional differences of the analytic
/// `∂R/∂x`) against central differences of the extended residual, at a point near a fold of
/// the Duffing oscillator (H = 3), for the elements family (γ). The differences use
/// `h = 1e-6` on unknowns of order one: truncation `O(h²)` and round-off `ε/h ≈ 2e-10`, so
/// 1e-7 of the largest entry bounds the disagreement.
#[test]
fn extended_jacobian_matches_finite_differences() {
    let job = load_system_job(
        &duffing_path(),
        &["harmonic_balance.harmonics=3".to_string()],
    )
    .unwrap();
    let (mut problem, _) = build_condensed(&job.model, &job.hb).unwrap();
    let opts = FrcOptions {
        search: BranchSearch::Single,
        stability: None,
    };
    let r = frc::run(&job, &opts, &mut Silent).unwrap();
    let fold = r.branches[0]
        .branch
        .points
        .iter()
        .find(|q| q.kind == PointKind::Fold)
        .expect("the Duffing curve has a fold")
        .clone();
    let n = problem.unknowns();
    let mut rr = vec![0.0; n];
    let mut jx = faer::Mat::zeros(n, n);
    let mut jw = vec![0.0; n];
    problem
        .residual_and_jacobian(&fold.unknowns, fold.omega, &mut rr, &mut jx, &mut jw)
        .unwrap();
    let v = null_vector(&jx).unwrap();
    let p = 0.1;
    let family = ScaledFamily::new(problem, p, true, 0.1);
    assert_eq!(family.unknowns(), n);
    let mut sys = FoldSystem::new(family, 1.0, 1.0);
    let mut z = sys.pack(&fold.unknowns, fold.omega, &v);
    // Off the solution, so that no block vanishes by accident.
    for (i, zi) in z.iter_mut().enumerate() {
        *zi += 1e-3 * ((i % 5) as f64 - 2.0);
    }
    let m = z.len();
    let mut lens = &mut sys;
    let mut f = vec![0.0; m];
    let mut jz = faer::Mat::zeros(m, m);
    let mut jp = vec![0.0; m];
    lens.residual_and_jacobian(&z, p, &mut f, &mut jz, &mut jp)
        .unwrap();
    let h = 1e-6;
    let mut worst: f64 = 0.0;
    let mut largest: f64 = 0.0;
    let (mut fp, mut fm) = (vec![0.0; m], vec![0.0; m]);
    for j in 0..=m {
        let (mut zp, mut zm) = (z.clone(), z.clone());
        let (pp, pm) = if j < m {
            zp[j] += h;
            zm[j] -= h;
            (p, p)
        } else {
            (p + h, p - h)
        };
        lens.residual(&zp, pp, &mut fp).unwrap();
        lens.residual(&zm, pm, &mut fm).unwrap();
        for i in 0..m {
            let fd = (fp[i] - fm[i]) / (2.0 * h);
            let an = if j < m { jz[(i, j)] } else { jp[i] };
            worst = worst.max((fd - an).abs());
            largest = largest.max(an.abs());
        }
    }
    eprintln!("extended Jacobian: worst difference {worst:e}, largest entry {largest:e}");
    assert!(worst <= 1e-7 * largest, "{worst:e} of {largest:e}");
}

/// The command line: the files on success (exit 0), and a bad key refused with exit 1 naming
/// it, before anything is written.
#[test]
fn cli_writes_files_and_refuses_a_bad_key() {
    let out = std::env::temp_dir().join(format!("railvib-folds-cli-{}", std::process::id()));
    let st = Command::new(BIN)
        .args(["folds", duffing_path().to_str().unwrap(), "--quiet"])
        .args(["--param", "force.0.amplitude=0.02:0.18", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(
        st.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    for f in ["folds.csv", "folds.json", "folds.svg", "folds.png"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let bad = out.join("bad");
    let st = Command::new(BIN)
        .args(["folds", duffing_path().to_str().unwrap(), "--quiet"])
        .args(["--param", "force.0.amplitud=0.02:0.18", "--out"])
        .arg(&bad)
        .output()
        .unwrap();
    let msg = String::from_utf8_lossy(&st.stderr);
    assert_eq!(st.status.code(), Some(1), "{msg}");
    assert!(msg.contains("amplitud"), "{msg}");
    assert!(!bad.exists());
}
