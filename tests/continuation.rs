//! The continuation driver and `continue`: folds against `frc`, the analytic lenses against an
//! independent residual of the model rebuilt at each value, and one regression test per fixed
//! reliability item (items 7, 8, 12 and 14).

use railvib::config::{load_system_job, FrcJob};
use railvib::continuation::{trace, ContinuationSettings, Outcome, PointKind, Silent, StopReason};
use railvib::harmonic::hb::{build_condensed, HbProblem};
use railvib::jobs::frc::{self, BranchSearch, FrcOptions};
use railvib::jobs::parameter::{self, ContinueJob, LensKind, ParamRange};
use std::path::Path;
use std::process::Command;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");
const BIN: &str = env!("CARGO_BIN_EXE_railvib");

fn duffing_path() -> std::path::PathBuf {
    Path::new(ROOT).join("examples/duffing.toml")
}

fn duffing_job(overrides: &[String]) -> FrcJob {
    load_system_job(&duffing_path(), overrides).unwrap()
}

/// The job with `key = p` on top of `base` overrides.
fn builder(
    key: &'static str,
    base: Vec<String>,
) -> impl Fn(f64) -> Result<FrcJob, railvib::config::ConfigError> + Sync {
    move |p: f64| {
        let mut set = base.clone();
        set.push(format!("{key}={p:?}"));
        load_system_job(&duffing_path(), &set)
    }
}

fn run_continue(
    key: &'static str,
    start: f64,
    end: f64,
    omega: f64,
    force_rebuild: bool,
) -> parameter::ContinueResult {
    let build = builder(key, Vec::new());
    let job = ContinueJob {
        range: ParamRange {
            key: key.into(),
            start,
            end,
        },
        omega,
        build: &build,
        force_rebuild,
        stability: None,
    };
    parameter::run(&job, &mut Silent).unwrap()
}

/// Every point of a `continue` branch, re-evaluated on the model rebuilt from the file at that
/// value (no lens algebra involved): the residual is at the corrector's tolerance. The
/// corrector converges to ‖R‖∞ ≤ 1e-10 of the scale `s_x` (the largest linear response over
/// the range, which for these lenses is the linear response itself) and the fold points a
/// little looser, so 1e-8·s_x bounds every point.
fn assert_points_solve_rebuilt_model(key: &'static str, r: &parameter::ContinueResult) {
    let build = builder(key, Vec::new());
    let sx = r.branch.scaling.unknowns;
    for pt in &r.branch.points {
        let job = build(pt.omega).unwrap();
        let (mut p, _) = build_condensed(&job.model, &job.hb).unwrap();
        let mut res = vec![0.0; p.unknowns()];
        p.residual(&pt.unknowns, r.omega, &mut res).unwrap();
        let worst = res.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(
            worst <= 1e-8 * sx,
            "{key} = {}: residual {worst:e} of scale {sx:e}",
            pt.omega
        );
    }
}

/// Continuing the Duffing oscillator (examples/duffing.toml) in γ at Ω = 1.2 meets two folds
/// (where the jump-up and jump-down frequencies of the frequency response pass 1.2). At each
/// fold's γ, `frc` must have a fold at Ω = 1.2: the two continuations share the residual but
/// neither the parameter nor the fold locator's arclength. The fold-curve check: 1e-6 relative.
#[test]
fn folds_in_gamma_lie_on_folds_of_frc() {
    let r = run_continue("nonlinear.0.coefficient", 0.01, 5.0, 1.2, false);
    assert_eq!(r.lens, LensKind::Elements);
    let folds: Vec<f64> = r
        .branch
        .points
        .iter()
        .filter(|p| p.kind == PointKind::Fold)
        .map(|p| p.omega)
        .collect();
    assert_eq!(folds.len(), 2, "{folds:?}");
    for g in folds {
        let job = duffing_job(&[
            format!("nonlinear.0.coefficient={g:?}"),
            "continuation.omega_end=2.5".into(),
        ]);
        let (mut p, _) = build_condensed(&job.model, &job.hb).unwrap();
        let b = trace(&mut p, &job.continuation, &mut Silent).unwrap();
        let nearest = b
            .points
            .iter()
            .filter(|q| q.kind == PointKind::Fold)
            .map(|q| (q.omega - 1.2).abs() / 1.2)
            .fold(f64::INFINITY, f64::min);
        assert!(
            nearest < 1e-6,
            "γ = {g}: nearest frc fold off by {nearest:e}"
        );
    }
    assert_points_solve_rebuilt_model("nonlinear.0.coefficient", &r);
}

/// The load lens (the force amplitude P scales the only load) against the rebuilt model.
#[test]
fn load_lens_points_solve_the_rebuilt_model() {
    let r = run_continue("force.0.amplitude", 0.02, 0.5, 1.3, false);
    assert_eq!(r.lens, LensKind::Loads);
    assert_eq!(r.branch.outcome, Outcome::Finished(StopReason::ReachedEnd));
    assert_points_solve_rebuilt_model("force.0.amplitude", &r);
}

/// The generic lens (the model rebuilt at each value, ∂R/∂p by differences) finds the same
/// folds as the analytic one: a fold is where ∂R/∂x is singular on R = 0, which does not
/// involve ∂R/∂p, so the difference error moves the path's points but not the folds. The folds
/// agree to the fold locator's accuracy (its tangent test 1e-13 and the corrector's 1e-10,
/// amplified by the fold's curvature), bounded here by 1e-7 relative.
#[test]
fn rebuild_lens_finds_the_same_folds() {
    let a = run_continue("nonlinear.0.coefficient", 0.01, 5.0, 1.2, false);
    let b = run_continue("nonlinear.0.coefficient", 0.01, 5.0, 1.2, true);
    assert_eq!(b.lens, LensKind::Rebuild);
    let folds = |r: &parameter::ContinueResult| -> Vec<f64> {
        r.branch
            .points
            .iter()
            .filter(|p| p.kind == PointKind::Fold)
            .map(|p| p.omega)
            .collect()
    };
    let (fa, fb) = (folds(&a), folds(&b));
    assert_eq!(fa.len(), fb.len(), "{fa:?} vs {fb:?}");
    for (x, y) in fa.iter().zip(&fb) {
        assert!((x - y).abs() <= 1e-7 * x.abs(), "{x} vs {y}");
    }
}

/// Reliability item 7: the Duffing example traced from 10000 down to 1.6 rad/s. Every branch stays
/// inside the range, none runs to `max_points`, and no branch point is reported at the range's
/// end (there, the end point used to carry the tangent of the overshooting point beyond it).
#[test]
fn branches_stay_inside_the_range() {
    let job = duffing_job(&[
        "continuation.omega_start=10000.0".into(),
        "continuation.omega_end=1.6".into(),
    ]);
    let opts = FrcOptions {
        search: BranchSearch::All,
        stability: None,
    };
    let r = frc::run(&job, &opts, &mut Silent).unwrap();
    for b in &r.branches {
        assert!(b.branch.outcome.is_complete(), "{:?}", b.branch.outcome);
        for p in &b.branch.points {
            assert!(
                (1.6..=10000.0).contains(&p.omega),
                "a point at Ω = {} (origin {:?})",
                p.omega,
                b.origin
            );
        }
    }
    assert_eq!(r.branches.len(), 1, "only the one branch exists");
}

/// Reliability item 8: every end point is a converged solution at the boundary: its residual is
/// at the corrector's tolerance (1e-10 of the scale, 1e-8 allowing for the end solve's own
/// scaling), never the overshooting point's residual at the boundary.
#[expect(
    clippy::float_cmp,
    reason = "the last point of a range is its end, copied"
)]
#[test]
fn end_points_are_converged() {
    for (start, end) in [(0.5, 1.6), (1.6, 0.5)] {
        let job = duffing_job(&[
            format!("continuation.omega_start={start:?}"),
            format!("continuation.omega_end={end:?}"),
        ]);
        let (mut p, _) = build_condensed(&job.model, &job.hb).unwrap();
        let b = trace(&mut p, &job.continuation, &mut Silent).unwrap();
        let last = b.points.last().unwrap();
        assert_eq!(last.kind, PointKind::End);
        assert_eq!(last.omega, end);
        let mut r = vec![0.0; p.unknowns()];
        p.residual(&last.unknowns, last.omega, &mut r).unwrap();
        let worst = r.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(worst <= 1e-8 * b.scaling.unknowns, "{worst:e}");
    }
}

/// Reliability item 8, its reproducer: a stop element (k = 100, gap 0.1 on the Duffing
/// structure) traced from 5e5 down to 1.6 rad/s, where the last step overshoots the whole
/// resonance region and the exact solve at 1.6 fails. The overshooting point's unknowns used
/// to be written at Ω = 1.6 with a residual of 0.115 (the response's own size); now the run
/// stops as failed, and every point it keeps is converged (1e-8 of the scale, as above).
#[test]
fn an_unconverged_end_point_is_never_written() {
    let job = duffing_job(&[
        "nonlinear.0={kind=\"stop\",dofs=[0],stiffness=100.0,gap=0.1}".into(),
        "continuation.omega_start=5e5".into(),
        "continuation.omega_end=1.6".into(),
        "harmonic_balance.time_samples=64".into(),
    ]);
    let (mut p, _) = build_condensed(&job.model, &job.hb).unwrap();
    let b = trace(&mut p, &job.continuation, &mut Silent).unwrap();
    let mut r = vec![0.0; p.unknowns()];
    for pt in &b.points {
        p.residual(&pt.unknowns, pt.omega, &mut r).unwrap();
        let worst = r.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(
            worst <= 1e-8 * b.scaling.unknowns,
            "Ω = {} ({:?}): residual {worst:e}",
            pt.omega,
            pt.kind
        );
    }
    assert!(
        matches!(
            b.outcome,
            Outcome::Failed(railvib::continuation::ContinuationError::EndNotConverged { .. })
        ) || b.points.last().unwrap().kind == PointKind::End,
        "{:?}",
        b.outcome
    );
}

/// Reliability item 12: reaching `max_points` is its own stop reason and exits with 2.
#[test]
fn max_points_exits_with_2() {
    let out = std::env::temp_dir().join(format!("railvib-maxpoints-{}", std::process::id()));
    let o = Command::new(BIN)
        .args([
            "frc",
            duffing_path().to_str().unwrap(),
            "--quiet",
            "--single",
        ])
        .args([
            "--no-stability",
            "--set",
            "continuation.max_points=10",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("max_points"), "{stderr}");
    assert!(out.join("frc.csv").exists());
    let _ = std::fs::remove_dir_all(&out);
}

/// Reliability item 14: strongly nonlinear first points that the corrector's 12 iterations do
/// not reach from the linear response (γ = 1e6; P = 1e3, both on examples/duffing.toml, where
/// Newton stopped at residuals 6e-7 and 2e-4) start, and converge.
#[test]
fn strongly_nonlinear_first_points_start() {
    for set in [
        vec!["nonlinear.0.coefficient=1e6"],
        vec!["force.0.amplitude=1e3"],
    ] {
        let set: Vec<String> = set.into_iter().map(String::from).collect();
        let job = duffing_job(&set);
        let (mut p, _) = build_condensed(&job.model, &job.hb).unwrap();
        let settings = ContinuationSettings {
            max_points: 5,
            ..job.continuation.clone()
        };
        let b = trace(&mut p, &settings, &mut Silent).unwrap_or_else(|e| panic!("{set:?}: {e}"));
        let first = &b.points[0];
        let mut r = vec![0.0; p.unknowns()];
        p.residual(&first.unknowns, first.omega, &mut r).unwrap();
        let worst = r.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(worst <= 1e-8 * b.scaling.unknowns, "{set:?}: {worst:e}");
    }
}

/// A parameter's range may hold zero and negative values: it is not a frequency range,
/// although the continuation carries it in `omega_start`/`omega_end`. The cubic coefficient
/// from −0.02 (softening) through 0 to 0.1 at Ω = 0.5 rad/s, on the elements lens and on the
/// rebuild lens, is traced from its start to its end, and every point solves the model
/// rebuilt at its value.
#[test]
fn a_parameter_range_through_zero_is_traced() {
    let key = "nonlinear.0.coefficient";
    for rebuild in [false, true] {
        let r = run_continue(key, -0.02, 0.1, 0.5, rebuild);
        assert!(r.branch.outcome.is_complete(), "{:?}", r.branch.outcome);
        let first = r.branch.points.first().unwrap().omega;
        let last = r.branch.points.last().unwrap().omega;
        assert!(
            (first + 0.02).abs() <= 1e-12 && (last - 0.1).abs() <= 1e-12,
            "{first} {last}"
        );
        assert!(r.branch.points.iter().any(|p| p.omega < 0.0));
        assert!(r.branch.points.iter().any(|p| p.omega > 0.0));
        assert_points_solve_rebuilt_model(key, &r);
    }
}

/// A start that fails says which step failed, at which value: without damping, Ω = 1 rad/s is
/// the undamped resonance of the Duffing structure (κ = μ = 1), where the linear response,
/// and so the forces of the first Newton iterate, are not finite: the first point at γ = 0.1
/// does not converge.
#[test]
fn a_failed_start_names_its_step_and_value() {
    let key = "nonlinear.0.coefficient";
    let build = builder(key, vec!["system.damping=[[0.0]]".into()]);
    let job = ContinueJob {
        range: ParamRange {
            key: key.into(),
            start: 0.1,
            end: 0.2,
        },
        omega: 1.0,
        build: &build,
        force_rebuild: false,
        stability: None,
    };
    let e = parameter::run(&job, &mut Silent).unwrap_err();
    assert!(
        matches!(
            &e,
            parameter::ContinueError::Start {
                step: parameter::StartStep::FirstPoint,
                value,
                cause,
                ..
            } if value.to_bits() == 0.1_f64.to_bits()
                && matches!(
                    **cause,
                    railvib::continuation::ContinuationError::StartNotConverged { .. }
                )
        ),
        "{e:?}"
    );
    let text = e.to_string();
    assert!(
        text.starts_with(
            "the continuation in nonlinear.0.coefficient could not start: Newton at \
             nonlinear.0.coefficient = 0.1 from the linear response: the first point at 0.1 \
             did not converge"
        ),
        "{text}"
    );
    assert!(
        text.contains("\nhint: the first point is solved at"),
        "{text}"
    );
}
