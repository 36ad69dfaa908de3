//! `folds`: the fold curves against the folds `frc` locates, the extended Jacobian against
//! finite differences, the cusp against the closed form of the single-harmonic Duffing
//! oscillator, and the cusp under step refinement.

use railvib::config::{load_system_job, FrcJob};
use railvib::continuation::{ContinuationProblem, PointKind, Silent};
use railvib::harmonic::hb::{build_condensed, HbProblem};
use railvib::jobs::folds::extended::{null_vector, FoldSystem};
use railvib::jobs::folds::family::{Family, ScaledFamily};
use railvib::jobs::folds::{self, FoldsJob, FoldsResult, TurnKind};
use railvib::jobs::frc::{self, BranchSearch, FrcOptions};
use railvib::jobs::parameter::ParamRange;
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
) -> impl Fn(f64) -> Result<FrcJob, railvib::config::ConfigError> + Sync {
    move |p: f64| {
        let mut set = base.clone();
        set.push(format!("{key}={p:?}"));
        load_system_job(&path, &set)
    }
}

/// The default vehicle's job with `key = p`.
fn vehicle_builder(
    key: &'static str,
) -> impl Fn(f64) -> Result<FrcJob, railvib::config::ConfigError> + Sync {
    move |p: f64| railvib::config::load(None, &[format!("{key}={p:?}")]).map(|l| l.job().clone())
}

fn run_folds(
    path: PathBuf,
    key: &'static str,
    base: Vec<String>,
    range: (f64, f64),
    step_factor: f64,
) -> FoldsResult {
    run_folds_with(path, key, base, range, step_factor, false)
}

/// [`run_folds`], with `force_rebuild` (the model rebuilt at every value, `∂R/∂p` by central
/// differences) when asked.
fn run_folds_with(
    path: PathBuf,
    key: &'static str,
    base: Vec<String>,
    (start, end): (f64, f64),
    step_factor: f64,
    force_rebuild: bool,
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
        force_rebuild,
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

/// The cusp of the single-harmonic Duffing oscillator `m x'' + c x' + k x + γ x³ = P cos Ωt`,
/// returned as `(Ω_c, P_c² γ)`.
///
/// Source: the single-term harmonic balance of the Duffing oscillator (M. Krack, J. Gross,
/// *Harmonic Balance for Nonlinear Vibration Problems*, Springer 2019, ch. 2; the same
/// frequency-response equation as A. H. Nayfeh, D. T. Mook, *Nonlinear Oscillations*, Wiley
/// 1979, §4.1, without the small-detuning approximation); the cusp conditions are derived here.
///
/// With `x = a cos(Ωt − φ)`, the first harmonic of `x³` is `(3/4) a³ cos(Ωt − φ)`, so the
/// balance of `cos` and `sin` gives `[(u + (3/4)γa²) a]² + (cΩa)² = P²` with `u = k − mΩ²`.
/// In `A = a²` this is the amplitude equation, a cubic:
///
/// ```text
///   F(A) = (9γ²/16) A³ + (3γu/2) A² + (u² + c²Ω²) A − P² = 0.
/// ```
///
/// Where its discriminant is positive, `F` has three positive roots (three responses: the
/// bistable band); the discriminant vanishes where two roots merge, `F = F_A = 0`: the folds
/// of the frequency response (the map from `(a cos φ, a sin φ)` to `A` is regular for
/// `a > 0`, so a double root of `F` is a singular harmonic-balance Jacobian). The two fold
/// branches of the discriminant's zero set meet at the cusp, where the root is triple:
/// `F = F_A = F_AA = 0`.
/// - `F_AA = (27γ²/8) A + 3γu = 0` gives `A = −8u/(9γ)` (so `u < 0` for hardening γ > 0).
/// - Then `F_A = (27γ²/16) A² + 3γu A + u² + c²Ω² = (4/3)u² − (8/3)u² + u² + c²Ω²
///   = c²Ω² − u²/3 = 0`, so `u = −√3 cΩ`: `mΩ² − √3 cΩ − k = 0`,
///   `Ω_c = [√3 c + √(3c² + 4mk)] / (2m)`, independent of γ and P.
/// - Then `F = 0`: `P² = A [(9γ²/16)A² + (3γu/2)A + (4/3)u²] = A (4/9) u² = −(32/81) u³/γ`,
///   i.e. `P_c² γ = (32√3/27) c³ Ω_c³`.
///
/// For any one parameter `p` of (P, γ, c) the fold curve in the (p, Ω) plane turns back
/// there, so the cusp of `railvib folds` in P, in γ and in c is the same point.
fn closed_form_cusp(m: f64, c: f64, k: f64) -> (f64, f64) {
    let s3 = 3f64.sqrt();
    let omega = (s3 * c + (3.0 * c * c + 4.0 * m * k).sqrt()) / (2.0 * m);
    (omega, 32.0 * s3 / 27.0 * c.powi(3) * omega.powi(3))
}

/// The only cusp of a result's symmetric response: on a symmetric structure the cusp of the
/// fold curve of the symmetric branch (the branches that break the symmetry have their own
/// fold curves and cusps), otherwise the only one.
fn the_cusp(r: &FoldsResult) -> (f64, f64) {
    let symmetric = r
        .curves
        .iter()
        .any(|c| c.block.as_deref() == Some("symmetric"));
    let cusps: Vec<_> = r
        .cusps
        .iter()
        .filter(|k| k.kind == TurnKind::Cusp)
        .filter(|k| !symmetric || r.curves[k.curve].block.as_deref() == Some("symmetric"))
        .collect();
    assert_eq!(cusps.len(), 1, "{:?}", r.cusps);
    (cusps[0].value, cusps[0].omega)
}

/// The fold-curve check: the closed-form single-harmonic cusp met at H = 1 to 1e-6, with the
/// force amplitude (loads family), γ (elements family) and the force amplitude again with the
/// model rebuilt at every value (the generic path of any numeric key) as the parameter, on
/// examples/duffing.toml (m = 1, c = 0.05, k = 1, γ = 0.1, P = 0.18).
#[test]
fn duffing_cusp_meets_the_closed_form_at_h1() {
    let (omega_c, p2g) = closed_form_cusp(1.0, 0.05, 1.0);
    // P_c = sqrt(p2g/γ) at γ = 0.1; γ_c = p2g/P² at P = 0.18.
    let cases = [
        ("force.0.amplitude", (0.02, 0.18), (p2g / 0.1).sqrt(), false),
        (
            "nonlinear.0.coefficient",
            (0.001, 0.1),
            p2g / (0.18 * 0.18),
            false,
        ),
        // The generic path: the model rebuilt at every value.
        ("force.0.amplitude", (0.02, 0.18), (p2g / 0.1).sqrt(), true),
    ];
    for (key, range, value_c, rebuild) in cases {
        let r = run_folds_with(duffing_path(), key, h1(), range, 1.0, rebuild);
        let want = if rebuild { "rebuild" } else { "exact" };
        let got = serde_json::to_value(r.family).unwrap();
        assert_eq!(
            got == serde_json::json!("rebuild"),
            rebuild,
            "{key}: {got} ({want})"
        );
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

/// `frc`'s whole search (every branch, no stability) at `p`, with its job.
fn frc_at(
    build: &dyn Fn(f64) -> Result<FrcJob, railvib::config::ConfigError>,
    p: f64,
) -> (FrcJob, frc::FrcResult) {
    let job = build(p).unwrap();
    let opts = FrcOptions {
        search: BranchSearch::All,
        stability: None,
    };
    let r = frc::run(&job, &opts, &mut Silent).unwrap();
    (job, r)
}

/// The folds `frc` locates at `p` (by the sign change of the tangent's Ω part along the
/// frequency response) on the branches it switched onto at branch points (`switched`), or on
/// those from the ends and the resonances.
fn frc_folds_on(
    build: &dyn Fn(f64) -> Result<FrcJob, railvib::config::ConfigError>,
    p: f64,
    switched: bool,
) -> Vec<f64> {
    let (_, r) = frc_at(build, p);
    r.branches
        .iter()
        .filter(|b| {
            if switched {
                matches!(b.origin, frc::BranchOrigin::BranchPoint { .. })
            } else {
                matches!(
                    b.origin,
                    frc::BranchOrigin::LowEnd { .. }
                        | frc::BranchOrigin::HighEnd { .. }
                        | frc::BranchOrigin::Resonance { .. }
                )
            }
        })
        .flat_map(|b| b.branch.points.iter())
        .filter(|q| q.kind == PointKind::Fold)
        .map(|q| q.omega)
        .collect()
}

/// The folds `frc` locates at `p` on the branches from the ends and the resonances.
fn frc_folds(
    build: &dyn Fn(f64) -> Result<FrcJob, railvib::config::ConfigError>,
    p: f64,
) -> Vec<f64> {
    frc_folds_on(build, p, false)
}

/// The fold-curve check: every fold of `frc` at a few parameter values lies on a fold curve, to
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

/// The default vehicle in `key` over `range`: the folds of `frc` at `values` lie on the fold
/// curve to 1e-6 relative in Ω, and the cusp agrees with `frc`: 5% to the folded side of it
/// (`folded_above`: above it in `key`) `frc` finds folds, 5% to the other side it finds none.
fn assert_vehicle(key: &'static str, range: (f64, f64), values: &[f64], folded_above: bool) {
    let build = vehicle_builder(key);
    let job = FoldsJob {
        range: ParamRange {
            key: key.into(),
            start: range.0,
            end: range.1,
        },
        build: &build,
        seeds: 2,
        force_rebuild: false,
        step_factor: 1.0,
    };
    let r = folds::run(&job, &mut Silent).unwrap();
    assert!(r.is_complete(), "{:?}", r.first_problem());
    let (v, w) = the_cusp(&r);
    let (folded, plain) = if folded_above {
        (1.05 * v, 0.95 * v)
    } else {
        (0.95 * v, 1.05 * v)
    };
    let (nf, np) = (
        frc_folds(&build, folded).len(),
        frc_folds(&build, plain).len(),
    );
    eprintln!("{key}: cusp at {v}, Ω = {w} rad/s; frc folds at {folded}: {nf}, at {plain}: {np}");
    assert!(
        nf >= 2 && np == 0,
        "{key}: {nf} folds at {folded}, {np} at {plain}"
    );
    for &p in values {
        let on_curves = folds::folds_at(&job, &r, p).unwrap();
        let located = frc_folds(&build, p);
        assert!(!located.is_empty(), "{key} = {p}: frc finds no fold");
        for w in &located {
            let best = on_curves
                .iter()
                .map(|(_, o)| ((o - w) / w).abs())
                .fold(f64::INFINITY, f64::min);
            eprintln!("{key} = {p}: frc fold Ω = {w}, nearest on the fold curve {best:e} relative");
            assert!(
                best <= 1e-6,
                "{key} = {p}: fold at {w} is {best:e} off the curve"
            );
        }
    }
}

/// The default vehicle in β (the exact elements family): 2 to 12, the range of the speed target.
#[test]
fn frc_folds_lie_on_the_vehicle_fold_curve_in_beta() {
    assert_vehicle("primary.beta", (2.0, 12.0), &[9.0, 11.0], true);
}

/// The default vehicle in ξ0 (the damping family: the modes kept, the modal damping scaled),
/// 0.0005 to 0.003 (the paper's range, §4.2): the folds fade as the damping rises.
#[test]
fn frc_folds_lie_on_the_vehicle_fold_curve_in_xi0() {
    assert_vehicle("damping.xi0", (0.0005, 0.003), &[0.0006, 0.0008], false);
}

/// The cusps of runs with the fold curves' steps multiplied by 1, 1/2 and 1/4, printed with
/// their changes; returns the largest relative change of the value and of Ω between two
/// successive refinements.
fn refinement(label: &str, run: impl Fn(f64) -> FoldsResult) -> (f64, f64) {
    let mut last: Option<(f64, f64)> = None;
    let (mut dv, mut dw) = (0.0f64, 0.0f64);
    for f in [1.0, 0.5, 0.25] {
        let r = run(f);
        let (v, w) = the_cusp(&r);
        let points: usize = r.curves.iter().map(|c| c.points.len()).sum();
        match last {
            Some((v0, w0)) => {
                let (a, b) = (((v - v0) / v).abs(), ((w - w0) / w).abs());
                eprintln!(
                    "{label}: step × {f}: {points} points, cusp at {v:.12}, Ω = {w:.12} (change {a:.1e}, {b:.1e})"
                );
                dv = dv.max(a);
                dw = dw.max(b);
            }
            None => eprintln!("{label}: step × {f}: {points} points, cusp at {v:.12}, Ω = {w:.12}"),
        }
        last = Some((v, w));
    }
    (dv, dw)
}

/// The fold-curve check: the cusp's parameter value and frequency converge as the steps are
/// halved, on the Duffing oscillator at H = 7 in the force amplitude (no closed form there)
/// and on the default vehicle in β. The cusp is not a polyline vertex: it is the root of the
/// tangent's `p` part located by the driver on the curve itself (the corrector converges to
/// 1e-10 in the scaled unknowns), so the step changes it only through that root's tolerance:
/// 1e-8 relative bounds the change, far below the steps (1e-2 of the span).
#[test]
fn cusp_converges_under_step_refinement() {
    let key = "force.0.amplitude";
    let (dv, dw) = refinement("Duffing H = 7, force.0.amplitude", |f| {
        run_folds(duffing_path(), key, Vec::new(), (0.02, 0.18), f)
    });
    assert!(dv <= 1e-8 && dw <= 1e-8, "Duffing: {dv:e} {dw:e}");
    let build = vehicle_builder("primary.beta");
    let (dv, dw) = refinement("vehicle, primary.beta", |f| {
        let job = FoldsJob {
            range: ParamRange {
                key: "primary.beta".into(),
                start: 2.0,
                end: 12.0,
            },
            build: &build,
            seeds: 2,
            force_rebuild: false,
            step_factor: f,
        };
        let r = folds::run(&job, &mut Silent).unwrap();
        assert!(r.is_complete(), "{:?}", r.first_problem());
        r
    });
    assert!(dv <= 1e-8 && dw <= 1e-8, "vehicle: {dv:e} {dw:e}");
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
    // The extended system has no linear response: a fold curve starts from a located fold.
    assert_eq!(
        lens.linear_solution(p),
        Err(railvib::harmonic::hb::HbError::NoLinearResponse {
            problem: "fold system",
            value: p
        })
    );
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

/// Runs the binary on the Duffing oscillator with `args` after `folds CONFIG --quiet`, into a
/// fresh directory; returns the exit code, stderr and the directory.
fn cli(tag: &str, args: &[&str]) -> (Option<i32>, String, PathBuf) {
    let out = std::env::temp_dir().join(format!("railvib-folds-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let st = Command::new(BIN)
        .args([
            "folds",
            duffing_path().to_str().unwrap(),
            "--quiet",
            "--out",
        ])
        .arg(&out)
        .args(args)
        .output()
        .unwrap();
    (
        st.status.code(),
        String::from_utf8_lossy(&st.stderr).into_owned(),
        out,
    )
}

/// Bad ranges are refused with exit 1, a message that names the key and the range, and no
/// file written: not a number, an empty range, an empty key, a value the key does not admit
/// (a negative β on the default vehicle).
#[test]
fn cli_refuses_bad_ranges_naming_the_key_and_range() {
    let cases: [(&str, &[&str]); 4] = [
        ("force.0.amplitude=0.02:x", &["`x` is not a finite number"]),
        ("force.0.amplitude=0.1:0.1", &["START and END must differ"]),
        ("=0.02:0.18", &["the key before `=` is empty"]),
        ("force.0.amplitude=0.02:", &["`` is not a finite number"]),
    ];
    for (i, (param, expect)) in cases.iter().enumerate() {
        let (code, msg, out) = cli(&format!("bad{i}"), &["--param", param]);
        assert_eq!(code, Some(1), "{param}: {msg}");
        assert!(msg.contains(param), "{param}: {msg}");
        for e in *expect {
            assert!(msg.contains(e), "{param}: {msg}");
        }
        assert!(!msg.contains("panicked"), "{msg}");
        assert!(!out.exists(), "{param}: files written");
    }
    let out = std::env::temp_dir().join(format!("railvib-folds-neg-{}", std::process::id()));
    let st = Command::new(BIN)
        .args(["folds", "--quiet", "--param", "primary.beta=-5:12", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let msg = String::from_utf8_lossy(&st.stderr);
    assert_eq!(st.status.code(), Some(1), "{msg}");
    assert!(msg.contains("--param primary.beta=-5:12"), "{msg}");
    assert!(msg.contains("primary.beta = -5"), "{msg}");
    assert!(!out.exists());
}

/// A range without folds (the Duffing cusp is at P = 0.0541, from the closed form above at
/// H = 1; H = 7 moves it by far less than the gap) is an answer, not a failure: exit 0, the
/// files written with no curve, and a message naming the key, the range and the seeds.
#[test]
fn cli_reports_a_range_without_folds() {
    let (code, msg, out) = cli("none", &["--param", "force.0.amplitude=0.01:0.04"]);
    assert_eq!(code, Some(0), "{msg}");
    assert!(
        msg.contains("no fold of the frequency response for force.0.amplitude in 0.01:0.04"),
        "{msg}"
    );
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("folds.json")).unwrap()).unwrap();
    assert_eq!(json["curves"].as_array().unwrap().len(), 0);
    assert!(json["no_folds"].as_str().unwrap().contains("0.01:0.04"));
    assert!(out.join("folds.png").is_file());
}

/// A continuation that fails keeps its points and says why: the model cannot be built for
/// 0.14 < P < 0.15 (a builder that refuses those values, on the generic rebuild path), so the
/// fold curves traced from the seeds at P = 0.10 and 0.18 stop at that gap; the points on
/// both sides are kept and the run reports the failure with the value that failed.
#[test]
fn failing_fold_curve_keeps_its_points_and_says_why() {
    let path = duffing_path();
    let build = move |p: f64| {
        if p > 0.14 && p < 0.15 {
            // A configuration that cannot be read: the model cannot be built in the gap.
            return load_system_job(Path::new("no-model-in-the-test-gap.toml"), &[]);
        }
        load_system_job(&path, &[format!("force.0.amplitude={p:?}")])
    };
    let job = FoldsJob {
        range: ParamRange {
            key: "force.0.amplitude".into(),
            start: 0.02,
            end: 0.18,
        },
        build: &build,
        seeds: 3,
        force_rebuild: true,
        step_factor: 1.0,
    };
    let r = folds::run(&job, &mut Silent).unwrap();
    assert!(!r.is_complete());
    let why = r.first_problem().expect("the run is incomplete");
    eprintln!("{why}");
    assert!(why.contains("no-model-in-the-test-gap.toml"), "{why}");
    // The value where it stopped, named by the key (the gap's edge, 0.14, up to min_step).
    let at: f64 = why
        .split("min_step = 1e-7 at force.0.amplitude = ")
        .nth(1)
        .and_then(|t| t.split(' ').next())
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("{why}"));
    assert!((0.139..=0.14).contains(&at), "{why}");
    assert!(why.contains("are kept"), "{why}");
    let failed: Vec<_> = r
        .curves
        .iter()
        .filter(|c| {
            c.stops
                .iter()
                .any(|s| matches!(s, folds::CurveStop::Failed(_)))
        })
        .collect();
    assert!(
        !failed.is_empty(),
        "no curve failed: {:?}",
        r.curves.iter().map(|c| &c.stops).collect::<Vec<_>>()
    );
    for c in &failed {
        assert!(c.points.len() > 2, "the points before the failure are kept");
        assert!(c.points.iter().all(|q| !(q.value > 0.14 && q.value < 0.15)));
    }
    // Both sides of the gap are traced.
    let values = r
        .curves
        .iter()
        .flat_map(|c| c.points.iter().map(|q| q.value));
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    assert!(lo < 0.14 && hi > 0.15, "{lo} {hi}");
}

/// The command line when a continuation stops early (continuation.max_points = 40 stops the
/// first branch of the frequency response at a seed): exit 2, every file written, the reason
/// printed and stored in folds.json.
#[test]
fn cli_stopped_early_writes_its_points_and_the_reason() {
    let (code, msg, out) = cli(
        "partial",
        &[
            "--param",
            "force.0.amplitude=0.02:0.18",
            "--set",
            "continuation.max_points=40",
        ],
    );
    assert_eq!(code, Some(2), "{msg}");
    assert!(msg.contains("stopped early"), "{msg}");
    assert!(msg.contains("max_points"), "{msg}");
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("folds.json")).unwrap()).unwrap();
    assert_eq!(json["complete"], serde_json::json!(false));
    assert!(json["stop"].as_str().unwrap().contains("max_points"));
    for f in ["folds.csv", "folds.svg", "folds.png"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
}

/// The symmetry-breaking branch points that `frc` locates at `p` on the branches it traces
/// from the ends and the resonances (before switching onto the new branches): the sign change
/// of an antisymmetric block's determinant along a symmetric branch, then regula falsi.
fn frc_branch_points(
    build: &dyn Fn(f64) -> Result<FrcJob, railvib::config::ConfigError>,
    p: f64,
) -> Vec<f64> {
    let (job, r) = frc_at(build, p);
    let (mut problem, _) = build_condensed(&job.model, &job.hb).unwrap();
    let mut w = Vec::new();
    for b in r
        .branches
        .iter()
        .filter(|b| !matches!(b.origin, frc::BranchOrigin::BranchPoint { .. }))
    {
        let located = railvib::analysis::branching::branch_points(
            &mut problem,
            &b.branch,
            &job.symmetry,
            job.hb.harmonics,
            &job.continuation.newton,
        )
        .unwrap();
        w.extend(located.iter().map(|q| q.point.omega));
    }
    w.sort_by(f64::total_cmp);
    w
}

/// The symmetric vehicle's branch points traced over β, and the folds of its symmetry-breaking
/// branches: every branch point `frc` locates at a few β (the sign change of the antisymmetric block's determinant along the symmetric branch,
/// then regula falsi) lies on a branch-point curve (the extended system restricted to the
/// symmetric solution and the antisymmetric null vector, solved at that β) to 1e-6 in Ω, and
/// every branch-point curve there is such a located point; every fold `frc` locates on the
/// branches it switched onto lies on a fold curve to 1e-6.
#[test]
fn frc_branch_points_lie_on_the_vehicle_branch_point_curve_in_beta() {
    let key = "primary.beta";
    let build = vehicle_builder(key);
    let job = FoldsJob {
        range: ParamRange {
            key: key.into(),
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
    let bp_curves: Vec<usize> = (0..r.curves.len())
        .filter(|&c| r.curves[c].kind == folds::CurveKind::BranchPoint)
        .collect();
    assert!(!bp_curves.is_empty(), "no branch-point curve");
    for c in &bp_curves {
        assert_eq!(r.curves[*c].block.as_deref(), Some("bogie_antisymmetric"));
    }
    for p in [9.0, 11.0] {
        let all = folds::folds_at(&job, &r, p).unwrap();
        let on_curves: Vec<f64> = all
            .iter()
            .filter(|(c, _)| bp_curves.contains(c))
            .map(|(_, w)| *w)
            .collect();
        let folds_there: Vec<f64> = all
            .iter()
            .filter(|(c, _)| !bp_curves.contains(c))
            .map(|(_, w)| *w)
            .collect();
        let located = frc_branch_points(&build, p);
        assert!(!located.is_empty(), "β = {p}: frc finds no branch point");
        assert_eq!(
            located.len(),
            on_curves.len(),
            "β = {p}: frc {located:?}, curves {on_curves:?}"
        );
        for w in &located {
            let best = on_curves
                .iter()
                .map(|o| ((o - w) / w).abs())
                .fold(f64::INFINITY, f64::min);
            let fold = folds_there
                .iter()
                .map(|o| ((o - w) / w).abs())
                .fold(f64::INFINITY, f64::min);
            eprintln!(
                "β = {p}: frc branch point Ω = {w}, on the branch-point curve to {best:e}, \
                 nearest fold {fold:e} relative"
            );
            assert!(
                best <= 1e-6,
                "β = {p}: branch point at {w} is {best:e} off the curve"
            );
        }
        // The folds of the branches that break the symmetry (one bogie's springs on the upper
        // response, the other's on the lower) lie on fold curves too.
        let switched = frc_switched_folds(&build, p);
        assert!(
            !switched.is_empty(),
            "β = {p}: no fold on the switched branches"
        );
        for w in &switched {
            let best = folds_there
                .iter()
                .map(|o| ((o - w) / w).abs())
                .fold(f64::INFINITY, f64::min);
            eprintln!("β = {p}: fold of a switched branch Ω = {w}, on a fold curve to {best:e}");
            assert!(
                best <= 1e-6,
                "β = {p}: fold at {w} is {best:e} off the curves"
            );
        }
    }
}

/// The folds `frc` locates at `p` on the branches it switched onto at branch points.
fn frc_switched_folds(
    build: &dyn Fn(f64) -> Result<FrcJob, railvib::config::ConfigError>,
    p: f64,
) -> Vec<f64> {
    frc_folds_on(build, p, true)
}
