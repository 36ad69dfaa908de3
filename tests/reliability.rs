//! Regression tests of railvib's reliability: each test is the minimal reproducer of one
//! failure class of the reliability checks (bad or extreme input ending in a panic, a hang, a NaN or a misleading
//! message), and checks that it now ends in a typed error naming the file and the key, or in a
//! correct, finite result.

use faer::Mat;
use railvib::config::{self, ConfigError, Loaded};
use railvib::jobs::frc::{BranchSearch, FrcOptions};
use railvib::model::vehicle::{Vehicle, VehicleParams};
use railvib::modes::modal::{ModalBasis, ModalError, ModeSelection};
use railvib::output::FileSet;
use railvib::structure::system::{Damping, LinearSystem};
use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_railvib");

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("railvib-rel-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn load(text: &str) -> Result<Loaded, ConfigError> {
    config::load_str(text, "test.toml", Path::new("."))
}

fn load_err(text: &str) -> ConfigError {
    match load(text) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e,
    }
}

fn run(args: &[&str]) -> (i32, String) {
    let out = Command::new(BIN).args(args).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The Duffing oscillator of examples/duffing.toml with `extra` appended and `output` as its
/// `[[output]]` section.
fn duffing(output: &str, extra: &str) -> String {
    format!(
        "[system]\nmass = [[1.0]]\nstiffness = [[1.0]]\ndamping = [[0.05]]\n\
         [[force]]\ndof = 0\namplitude = 0.18\n\
         [[nonlinear]]\nkind = \"cubic\"\ndofs = [0]\ncoefficient = 0.1\n\
         {output}\n{extra}\n\
         [continuation]\nomega_start = 0.5\nomega_end = 1.6\n"
    )
}

const OUTPUT: &str = "[[output]]\nname = \"q\"\ndof = 0\n";

// ---- item 1: a linear structure ----------------------------------------------------------

/// The Duffing structure without its `[[nonlinear]]` element.
fn linear_duffing() -> String {
    duffing(OUTPUT, "").replace(
        "[[nonlinear]]\nkind = \"cubic\"\ndofs = [0]\ncoefficient = 0.1\n",
        "",
    )
}

/// A structure without `[[nonlinear]]` panicked in the stability (`chunk size must be
/// non-zero`) in `frc`, `verify --at` and `sweep`. Each now answers the FRF: at Ω = 1 the
/// closed form |q₁| = P/|κ − Ω² + iζΩ| = 0.18/0.05 = 3.6 (μ = κ = 1, ζ = 0.05, P = 0.18).
#[test]
fn a_linear_structure_runs_through_frc_verify_and_sweep() {
    let text = linear_duffing();
    assert!(!text.contains("nonlinear"), "{text}");
    let dir = tmpdir("linear");
    let cfg = dir.join("lin.toml");
    std::fs::write(&cfg, &text).unwrap();
    let cfg = cfg.to_str().unwrap();
    for (args, file) in [
        (vec!["frc", cfg], "frc.csv"),
        (vec!["verify", cfg, "--at", "1.0"], "verify.csv"),
        (
            vec!["sweep", cfg, "--param", "force.0.amplitude=0.1,0.2"],
            "sweep.csv",
        ),
    ] {
        let out = dir.join(args[0]);
        let mut a = args.clone();
        a.extend(["--out", out.to_str().unwrap(), "--quiet"]);
        let (code, err) = run(&a);
        assert_eq!(code, 0, "{args:?}: {err}");
        assert!(out.join(file).is_file(), "{args:?}: no {file}");
    }
    // verify's HB amplitude of the first harmonic at Ω = 1 is the closed form.
    let csv = std::fs::read_to_string(dir.join("verify/verify.csv")).unwrap();
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| head.iter().position(|h| *h == name).unwrap();
    let (k, hb) = (col("harmonic"), col("hb_amplitude"));
    let row: Vec<&str> = lines
        .map(|l| l.split(',').collect::<Vec<_>>())
        .find(|r| r[k] == "1")
        .unwrap();
    let a1: f64 = row[hb].parse().unwrap();
    assert!((a1 / 3.6 - 1.0).abs() < 1e-12, "|q1| = {a1}");
}

// ---- item 3: derived vehicle quantities -------------------------------------------------

#[test]
fn extreme_vehicle_parameters_are_typed_errors_naming_the_key() {
    type Set = fn(&mut VehicleParams);
    let cases: [(Set, &str); 3] = [
        (|p| p.primary.stiffness = 1e30, "primary.stiffness"),
        (|p| p.primary.omega_s = 1e-300, "primary.omega_s"),
        (|p| p.primary.omega_s = 1e300, "primary.omega_s"),
    ];
    for (set, key) in cases {
        let mut p = VehicleParams::default();
        set(&mut p);
        let e = Vehicle::build(&p).expect_err("an extreme value must be refused");
        assert_eq!(e.key, key, "{e}");
    }
}

// ---- item 4: no outputs ---------------------------------------------------------------------

#[test]
fn a_system_without_output_is_rejected_at_load() {
    let e = load_err(&duffing("", ""));
    assert_eq!(e.key, "output", "{e}");
    assert!(e.message().contains("[[output]]"), "{e}");
}

// ---- item 5: bounded corners ----------------------------------------------------------------

#[test]
fn the_undamped_modal_vehicle_and_huge_chains_are_refused() {
    let mut p = VehicleParams::default();
    p.damping.xi0 = 0.0;
    assert_eq!(Vehicle::build(&p).unwrap_err().key, "damping.xi0");
    let mut p = VehicleParams::default();
    p.primary.blocks = 2000;
    let e = Vehicle::build(&p).unwrap_err();
    assert_eq!(e.key, "primary.blocks");
    assert!(e.problem.to_string().contains("1..=500"), "{e}");
}

#[test]
fn a_matrix_from_a_device_or_a_fifo_is_refused_at_once() {
    let text = duffing(OUTPUT, "").replace("mass = [[1.0]]", "mass = \"/dev/zero\"");
    let e = load_err(&text);
    assert_eq!(e.key, "system.mass");
    assert!(e.message().contains("not a regular file"), "{e}");
    let dir = tmpdir("fifo");
    let fifo = dir.join("m.txt");
    if Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .map(|s| s.success())
        .unwrap_or(false)
    {
        let text = duffing(OUTPUT, "")
            .replace("mass = [[1.0]]", &format!("mass = \"{}\"", fifo.display()));
        let e = load_err(&text);
        assert!(e.message().contains("not a regular file"), "{e}");
    }
}

#[test]
fn oversized_jobs_steps_and_points_exit_1_with_the_bound() {
    let dir = tmpdir("bounds");
    let cfg = dir.join("d.toml");
    std::fs::write(&cfg, duffing(OUTPUT, "")).unwrap();
    let cfg = cfg.to_str().unwrap();
    let out = dir.join("out");
    let out = out.to_str().unwrap();
    for (args, needle) in [
        (
            vec![
                "sweep",
                cfg,
                "--param",
                "force.0.amplitude=0.1",
                "--jobs",
                "100000",
            ],
            "--jobs must lie in",
        ),
        (
            vec!["verify", cfg, "--sweep", "up", "--steps", "100000000"],
            "--steps must lie in",
        ),
        (
            vec!["verify", cfg, "--sweep", "up", "--points", "100000"],
            "--points must lie in",
        ),
    ] {
        let mut a = args.clone();
        a.extend(["--out", out, "--quiet"]);
        let (code, err) = run(&a);
        assert_eq!(code, 1, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!Path::new(out).exists(), "{args:?} wrote files");
    }
}

// ---- item 6: NaN and sentinels ----------------------------------------------------------------

#[test]
fn non_finite_output_weights_are_rejected() {
    for w in ["nan", "inf", "-inf"] {
        let out = format!("[[output]]\nname = \"q\"\ndofs = [0]\nweights = [{w}]\n");
        let e = load_err(&duffing(&out, ""));
        assert_eq!(e.key, "output[0].weights", "{w}: {e}");
    }
}

/// An undamped two-DOF structure whose second mode (3 rad/s) is touched by neither the load nor
/// the element: at Ω = 1.5 its receptance at 2Ω is infinite, yet it contributes exactly nothing,
/// so every harmonic of the output on that DOF is 0 and every value written is finite.
#[expect(
    clippy::float_cmp,
    reason = "the first point is at 2Ω = ω_2 exactly, by construction"
)]
#[test]
fn an_untouched_undamped_mode_at_twice_omega_gives_finite_zero_harmonics() {
    let text = "[system]\nmass = [[1.0, 0.0], [0.0, 1.0]]\nstiffness = [[1.0, 0.0], [0.0, 9.0]]\n\
                [[force]]\ndof = 0\namplitude = 0.05\n\
                [[nonlinear]]\nkind = \"cubic\"\ndofs = [0]\ncoefficient = 0.1\n\
                [[output]]\nname = \"a\"\ndof = 0\n[[output]]\nname = \"b\"\ndof = 1\n\
                [harmonic_balance]\nharmonics = 3\n\
                [continuation]\nomega_start = 1.5\nomega_end = 1.8\n";
    let loaded = load(text).unwrap();
    let opts = FrcOptions {
        search: BranchSearch::Single,
        stability: None,
    };
    let r =
        railvib::jobs::frc::run(loaded.job(), &opts, &mut railvib::continuation::Silent).unwrap();
    let (_, first) = r.rows().next().unwrap();
    assert_eq!(first.omega, 1.5, "the first point is at 2Ω = ω_2 exactly");
    for (_, row) in r.rows() {
        for o in &row.outputs {
            assert!(o.coefficients.iter().all(|c| c.is_finite()), "{row:?}");
            assert!(o.max_abs().is_finite() && o.max_abs() >= 0.0);
        }
        assert!(row.outputs[1].coefficients.iter().all(|&c| c == 0.0));
    }
}

#[test]
fn max_abs_has_no_sentinel() {
    let r = railvib::harmonic::response::PeriodicResponse {
        coefficients: vec![0.0, f64::NAN, 0.0],
        omega: 1.0,
    };
    assert!(r.max_abs().is_nan(), "got {}", r.max_abs());
}

// ---- item 10: rigid-body classification ------------------------------------------------------

fn system(m: &[f64], k: &[[f64; 2]; 2]) -> LinearSystem {
    LinearSystem::new(
        Mat::from_fn(2, 2, |i, j| if i == j { m[i] } else { 0.0 }),
        Mat::from_fn(2, 2, |i, j| k[i][j]),
        Damping::None,
    )
    .unwrap()
}

#[test]
fn indefinite_stiffness_is_rejected_not_taken_as_rigid() {
    let s = system(&[1.0, 1.0], &[[1e12, 0.0], [0.0, -1.0]]);
    let e = ModalBasis::new(&s, ModeSelection::All).unwrap_err();
    assert!(matches!(e, ModalError::NegativeStiffness { .. }), "{e}");
}

/// `mass = [[1e-300]]` with `stiffness = [[1e300]]` (reliability item 2's reproducer): ω² = 1e600
/// overflows f64, and the infinite ω² passed the rigid test as inf ≤ inf, so the load was
/// refused as "not orthogonal to a rigid-body mode". Now the modal analysis refuses it, and
/// the loader's set-up error names the key.
#[test]
fn an_overflowing_natural_frequency_is_an_error_not_a_rigid_mode() {
    let s = LinearSystem::new(
        Mat::from_fn(1, 1, |_, _| 1e-300),
        Mat::from_fn(1, 1, |_, _| 1e300),
        Damping::None,
    )
    .unwrap();
    let e = ModalBasis::new(&s, ModeSelection::All).unwrap_err();
    assert!(
        matches!(e, ModalError::FrequencyOverflow { mode: 0, .. }),
        "{e}"
    );
    let text = duffing(OUTPUT, "")
        .replace("mass = [[1.0]]", "mass = [[1e-300]]")
        .replace("stiffness = [[1.0]]", "stiffness = [[1e300]]");
    let loaded = load(&text).unwrap();
    let opts = FrcOptions {
        search: BranchSearch::Single,
        stability: None,
    };
    let e = railvib::jobs::frc::run(loaded.job(), &opts, &mut railvib::continuation::Silent)
        .expect_err("refused");
    let railvib::jobs::frc::FrcError::Setup(e) = e else {
        panic!("{e}")
    };
    assert_eq!(e.key, "system.stiffness", "{e}");
    assert!(e.message().contains("beyond the range of f64"), "{e}");
}

/// Modes at 1 and 1e6 rad/s: both elastic (ω² = 1 and 1e12 exactly, a diagonal model).
#[test]
fn widely_spaced_elastic_modes_are_not_rigid() {
    let s = system(&[1.0, 1.0], &[[1.0, 0.0], [0.0, 1e12]]);
    let m = ModalBasis::new(&s, ModeSelection::All).unwrap();
    assert_eq!(m.rigid, 0);
    assert!((m.omega[0] - 1.0).abs() < 1e-12 && (m.omega[1] / 1e6 - 1.0).abs() < 1e-12);
    // The same in other units (a mass scale of 1e-8 and a stiffness scale of 1e4).
    let s = system(&[1e-8, 1e-8], &[[1e-4, 0.0], [0.0, 1e8]]);
    assert_eq!(ModalBasis::new(&s, ModeSelection::All).unwrap().rigid, 0);
}

/// A free–free pair of masses on one spring has exactly one rigid mode, at any scale.
#[test]
fn a_free_pair_has_one_rigid_mode_at_any_scale() {
    for (ms, ks) in [(1.0, 1.0), (1e-9, 1e12), (1e6, 1e-6)] {
        let s = system(&[ms, 3.0 * ms], &[[ks, -ks], [-ks, ks]]);
        let m = ModalBasis::new(&s, ModeSelection::All).unwrap();
        assert_eq!(m.rigid, 1, "m = {ms}, k = {ks}");
        // ω² = k (1/m1 + 1/m2) of the elastic mode.
        let w2 = ks * (1.0 / ms + 1.0 / (3.0 * ms));
        assert!((m.omega[1].powi(2) / w2 - 1.0).abs() < 1e-10);
    }
}

// ---- item 11: all-or-nothing output ------------------------------------------------------------

fn entries(d: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn a_blocked_file_leaves_the_old_set_and_no_temporaries() {
    let root = tmpdir("commit");
    let out = root.join("out");
    std::fs::create_dir_all(out.join("frc.json")).unwrap();
    std::fs::write(out.join("frc.csv"), "old").unwrap();
    let mut set = FileSet::new();
    set.add("frc.csv", "new");
    set.add("frc.json", "{}");
    let e = set.commit(&out).unwrap_err().to_string();
    assert!(e.contains("frc.json"), "the failing file is named: {e}");
    assert_eq!(std::fs::read_to_string(out.join("frc.csv")).unwrap(), "old");
    assert_eq!(entries(&out), ["frc.csv", "frc.json"]);
    assert_eq!(entries(&root), ["out"], "no staging directory is left");
}

#[test]
fn a_set_replaces_old_files_and_keeps_others() {
    let root = tmpdir("commit2");
    let out = root.join("out");
    let mut set = FileSet::new();
    set.add("a.csv", "1");
    set.add("sub/b.csv", "2");
    set.commit(&out).unwrap();
    std::fs::write(out.join("keep.txt"), "k").unwrap();
    let mut set = FileSet::new();
    set.add("a.csv", "3");
    set.add("sub/b.csv", "4");
    let written = set.commit(&out).unwrap();
    assert_eq!(written, [out.join("a.csv"), out.join("sub/b.csv")]);
    assert_eq!(std::fs::read_to_string(out.join("a.csv")).unwrap(), "3");
    assert_eq!(std::fs::read_to_string(out.join("sub/b.csv")).unwrap(), "4");
    assert_eq!(entries(&out), ["a.csv", "keep.txt", "sub"]);
    assert_eq!(entries(&root), ["out"]);
}

// ---- item 12: exit codes ---------------------------------------------------------------------

#[test]
fn exit_codes_mean_one_thing_each() {
    // A bad command line is bad input: 1, never 2 (kept for "stopped early").
    assert_eq!(run(&["frc", "--no-such-flag"]).0, 1);
    assert_eq!(run(&["no-such-command"]).0, 1);
    assert_eq!(run(&["verify", "--points", "many"]).0, 1);
    // Help and version are successes.
    assert_eq!(run(&["--help"]).0, 0);
    assert_eq!(run(&["--version"]).0, 0);
    // Bad configuration input: 1.
    let dir = tmpdir("codes");
    let cfg = dir.join("bad.toml");
    std::fs::write(&cfg, duffing("", "")).unwrap();
    let out = dir.join("out");
    let (code, err) = run(&[
        "frc",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, 1, "{err}");
    // Success: 0.
    std::fs::write(&cfg, duffing(OUTPUT, "")).unwrap();
    let (code, err) = run(&[
        "frc",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--single",
        "--no-stability",
    ]);
    assert_eq!(code, 0, "{err}");
}

// ---- item 13: error messages -------------------------------------------------------------------

fn setup_error(text: &str) -> String {
    let loaded = load(text).unwrap();
    let opts = FrcOptions {
        search: BranchSearch::Single,
        stability: None,
    };
    match railvib::jobs::frc::run(loaded.job(), &opts, &mut railvib::continuation::Silent) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => {
            // What the CLI prints: the error and its chain of sources.
            let mut s = e.to_string();
            let mut src = std::error::Error::source(&e);
            while let Some(x) = src {
                s.push_str(&format!(": {x}"));
                src = x.source();
            }
            s
        }
    }
}

#[test]
fn set_up_errors_name_the_file_and_the_key_once() {
    let two = |modal: &str| {
        format!(
            "[system]\nmass = [[1.0, 0.0], [0.0, 1.0]]\nstiffness = [[2.0, -1.0], [-1.0, 2.0]]\n\
             damping = [[0.1, 0.0], [0.0, 0.0]]\n{modal}\n\
             [[force]]\ndof = 0\namplitude = 0.1\n{OUTPUT}\n\
             [continuation]\nomega_start = 0.5\nomega_end = 2.0\n"
        )
    };
    for (modal, key, text) in [
        ("[modal]\nmodes = 3", "modal.modes", "3 modes requested"),
        (
            "[modal]\ncutoff = 0.1",
            "modal.cutoff",
            "no mode lies below",
        ),
        (
            "[modal]\nreceptance = \"modal\"",
            "modal.receptance",
            "not proportional",
        ),
    ] {
        let s = setup_error(&two(modal));
        assert!(s.starts_with("test.toml: key `"), "{s}");
        assert!(s.contains(&format!("`{key}`")), "{s}");
        assert_eq!(s.matches(text).count(), 1, "printed once: {s}");
    }
}

#[expect(
    clippy::float_cmp,
    reason = "a value set from the command line, parsed from the same text"
)]
#[test]
fn paper_accepts_the_short_vehicle_keys_as_frc_does() {
    let figs = railvib::jobs::paper::figure_specs();
    let f = &figs[0];
    let job = railvib::jobs::paper::curve_job(f, &f.curves[0], &["primary.beta=7".into()]).unwrap();
    assert_eq!(job.vehicle.params.primary.beta, 7.0);
}

#[test]
fn an_invalid_toml_value_for_a_matrix_is_reported_not_read_as_a_path() {
    let mut t = toml::Table::new();
    let e = config::apply_overrides(&mut t, &["system.mass=[[1, 2]".into()], "f.toml").unwrap_err();
    assert_eq!(e.key, "system.mass");
    assert!(e.message().contains("not valid TOML"), "{e}");
    // A bare word stays a string (a file name, a kind).
    config::apply_overrides(&mut t, &["system.mass=m.txt".into()], "f.toml").unwrap();
    assert_eq!(t["system"]["mass"].as_str(), Some("m.txt"));
}

// ---- item 14: strongly nonlinear first points ---------------------------------------------

/// ‖R(x; Ω)‖∞ of a traced point against the corrector's own bound at τ:
/// `τ(‖x‖∞ + ‖R(0; Ω)‖∞) + 64ε(‖∂R/∂x‖∞‖x‖∞ + ‖∂R/∂Ω‖∞Ω)` (condensed residual, ρ = 1).
fn residual_within_own_bound(
    p: &mut railvib::harmonic::hb::CondensedHb,
    x: &[f64],
    omega: f64,
    tau: f64,
) -> (f64, f64) {
    use railvib::harmonic::hb::HbProblem;
    let n = p.unknowns();
    let inf = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let (mut r0, mut r, mut jw) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut jx = Mat::<f64>::zeros(n, n);
    p.residual(&vec![0.0; n], omega, &mut r0).unwrap();
    p.residual_and_jacobian(x, omega, &mut r, &mut jx, &mut jw)
        .unwrap();
    let jnorm = (0..n)
        .map(|i| (0..n).map(|j| jx[(i, j)].abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let bound =
        tau * (inf(x) + inf(&r0)) + 64.0 * f64::EPSILON * (jnorm * inf(x) + inf(&jw) * omega.abs());
    (inf(&r), bound)
}

/// The softening Duffing oscillator (γ = −1 on examples/duffing.toml), one of the three
/// first points that failed as bad input: it starts, and its first point meets the corrector's
/// own bound (tests/continuation.rs covers the other two, γ = 1e6 and P = 1e3).
#[expect(
    clippy::float_cmp,
    reason = "the first point is the range start, copied"
)]
#[test]
fn a_softening_first_point_starts() {
    let text = duffing(OUTPUT, "").replace("coefficient = 0.1", "coefficient = -1.0");
    let loaded = load(&text).unwrap();
    let job = loaded.job();
    let (mut p, _) = railvib::harmonic::hb::build_condensed(&job.model, &job.hb).unwrap();
    let settings = railvib::continuation::ContinuationSettings {
        max_points: 5,
        ..job.continuation.clone()
    };
    let b = railvib::continuation::trace(&mut p, &settings, &mut railvib::continuation::Silent)
        .unwrap();
    let first = &b.points[0];
    assert_eq!(first.omega, 0.5);
    let (res, bound) = residual_within_own_bound(
        &mut p,
        &first.unknowns,
        first.omega,
        job.continuation.newton.tolerance,
    );
    assert!(res <= bound, "‖R‖∞ = {res:e} above {bound:e}");
}

/// When even the robust start fails (a load of 1e20 on the Duffing example, from 1e16 up: the
/// linear response is ten orders of magnitude from the cubic one) the error is the start's,
/// not bad input, and it says what to try.
#[test]
fn a_first_point_that_cannot_start_says_what_to_try() {
    let text = duffing(OUTPUT, "").replace("amplitude = 0.18", "amplitude = 1e20");
    let loaded = load(&text).unwrap();
    let opts = FrcOptions {
        search: BranchSearch::All,
        stability: None,
    };
    let e = railvib::jobs::frc::run(loaded.job(), &opts, &mut railvib::continuation::Silent)
        .expect_err("no branch starts");
    assert!(
        matches!(
            e,
            railvib::jobs::frc::FrcError::Continuation(
                railvib::continuation::ContinuationError::StartNotConverged { .. }
            )
        ),
        "{e}"
    );
    let msg = e.to_string();
    assert!(
        msg.contains("try a start where the response is closer"),
        "{msg}"
    );
}

// ---- item 15: elements that do nothing -------------------------------------------------------

#[test]
fn elements_that_do_nothing_are_rejected() {
    let two = |nl: &str, extra: &str| {
        format!(
            "[system]\nmass = [[1.0, 0.0], [0.0, 1.0]]\nstiffness = [[2.0, -1.0], [-1.0, 2.0]]\n\
             {extra}\n[[force]]\ndof = 0\namplitude = 0.1\n{nl}\n{OUTPUT}\n\
             [continuation]\nomega_start = 0.5\nomega_end = 2.0\n"
        )
    };
    let e = load_err(&two(
        "[[nonlinear]]\nkind = \"cubic\"\ndofs = [0, 0]\nweights = [1.0, -1.0]\ncoefficient = 1.0",
        "modal_damping = 0.01",
    ));
    assert_eq!(e.key, "nonlinear[0].dofs", "{e}");
    let e = load_err(&two(
        "[[nonlinear]]\nkind = \"cubic\"\ndofs = [1]\nweights = [0.0]\ncoefficient = 1.0",
        "modal_damping = 0.01",
    ));
    assert_eq!(e.key, "nonlinear[0].dofs", "{e}");
    assert!(e.message().contains("does nothing"), "{e}");
    let e = load_err(&two("", "modal_damping = [0.01, 0.02, 0.03]"));
    assert_eq!(e.key, "system.modal_damping", "{e}");
    assert!(load(&two("", "modal_damping = [0.01, 0.02]")).is_ok());
}

// ---- found by the fuzz: a complex reciprocal that overflowed --------------------------------

/// Duffing with K = 1e300 (fuzz seed 0xf0497901d8bdce14 of the CI subset): the response is
/// P/(K − Ω²) ≈ 1.8e-301, the cubic term (1e-904) vanishes. The naive reciprocal z̄/|z|² of the
/// receptance overflowed |z|² to inf and wrote a response of exactly 0.
#[test]
fn a_very_stiff_oscillator_keeps_its_tiny_response() {
    let text = duffing(OUTPUT, "").replace("stiffness = [[1.0]]", "stiffness = [[1e300]]");
    let loaded = load(&text).unwrap();
    let opts = FrcOptions {
        search: BranchSearch::Single,
        stability: None,
    };
    let r =
        railvib::jobs::frc::run(loaded.job(), &opts, &mut railvib::continuation::Silent).unwrap();
    for (_, row) in r.rows() {
        let exact = 0.18 / (1e300 - row.omega * row.omega);
        let a1 = row.outputs[0].amplitude(1);
        assert!(
            (a1 / exact - 1.0).abs() < 1e-12,
            "Ω = {}: {a1:e}",
            row.omega
        );
    }
}

// ---- item 5: continuation settings that could only loop ---------------------------------

/// A billion Newton updates with a tolerance that round-off cannot meet was a loop without
/// end on every step; both are refused at load with the key and the reason.
#[test]
fn newton_settings_beyond_what_round_off_allows_are_refused() {
    let with = |newton: &str| format!("{}[continuation.newton]\n{newton}\n", duffing(OUTPUT, ""));
    let e = load_err(&with("max_iterations = 1000000000"));
    assert_eq!(e.key, "continuation.newton.max_iterations", "{e}");
    assert!(e.message().contains("1..=100"), "{e}");
    let e = load_err(&with("tolerance = 1e-300"));
    assert_eq!(e.key, "continuation.newton.tolerance", "{e}");
    assert!(e.message().contains("round-off"), "{e}");
    assert!(
        e.message().contains("got 1e-300"),
        "the value as written: {e}"
    );
    // The bounds themselves are accepted.
    assert!(load(&with("max_iterations = 100\ntolerance = 1e-15")).is_ok());
}

// ---- a closed stdout ---------------------------------------------------------------------

/// `railvib modes | head -2`: once the reader has gone, the next print must end the process
/// quietly (SIGPIPE, as Unix tools do), not panic with a backtrace.
#[cfg(unix)]
#[test]
fn a_closed_pipe_ends_the_run_quietly() {
    use std::os::unix::process::ExitStatusExt;
    let out = std::env::temp_dir().join(format!("railvib-pipe-{}", std::process::id()));
    let mut child = std::process::Command::new(BIN)
        .args(["modes", "--out"])
        .arg(&out)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // The reader goes before the first line is printed (the vehicle is built first).
    drop(child.stdout.take());
    let result = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(
        result.status.signal(),
        Some(libc_sigpipe()),
        "{:?}",
        result.status
    );
    let _ = std::fs::remove_dir_all(&out);
}

/// SIGPIPE's number on Linux and the BSDs.
#[cfg(unix)]
fn libc_sigpipe() -> i32 {
    13
}

// ---- typed configuration errors ------------------------------------------------------------

/// A range check carries its numbers, and its text still names the file, the key and the
/// range: `harmonics = 0` against `1..=200`, `time_samples = 5` against `2H + 1 = 7..=65536`,
/// and a DOF beyond the structure's one DOF.
#[test]
fn range_errors_carry_their_numbers() {
    use railvib::config::ConfigProblem;
    let e = load_err(&duffing(OUTPUT, "[harmonic_balance]\nharmonics = 0\n"));
    assert_eq!(e.key, "harmonic_balance.harmonics");
    assert!(
        matches!(
            *e.problem,
            ConfigProblem::OutOfRange {
                value: 0,
                min: 1,
                max: 200,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(
        e.to_string()
            .contains("test.toml: key `harmonic_balance.harmonics`: must lie in 1..=200, got 0"),
        "{e}"
    );
    let e = load_err(&duffing(
        OUTPUT,
        "[harmonic_balance]\nharmonics = 3\ntime_samples = 5\n",
    ));
    assert!(
        matches!(
            *e.problem,
            ConfigProblem::OutOfRange {
                value: 5,
                min: 7,
                max: 65536,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(e.message().contains("7..=65536"), "{e}");
    let e = load_err(&duffing("[[output]]\nname = \"q\"\ndof = 3\n", ""));
    assert!(
        matches!(*e.problem, ConfigProblem::DofOutOfRange { dof: 3, dofs: 1 }),
        "{e:?}"
    );
    assert!(e.message().contains("from 0 to 0"), "{e}");
}
