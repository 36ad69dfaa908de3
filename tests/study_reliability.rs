//! Regression tests of the reliability of long studies and of the edges of the input: each
//! test is the minimal reproducer of one failure (shards of two configurations merged, a
//! resume over another study, unbounded grids and jobs, absurd values accepted, errors that
//! name the wrong key, results that are not finite reported as stable, a track curve that
//! stopped at a low speed), run through the built binary where the failure was the command's.

use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_railvib");
const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("railvib-study-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs railvib; (exit code, stderr).
fn run(args: &[&str]) -> (i32, String) {
    let out = Command::new(BIN).args(args).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn duffing() -> String {
    format!("{ROOT}/examples/duffing.toml")
}

// ---- study identity ---------------------------------------------------------------------------

/// Two shards of one grid, one run with `--set force.0.amplitude=0.2`, merged with exit 0
/// before. The merge now refuses them, naming both study hashes and the differing key.
#[test]
fn merge_refuses_shards_of_two_configurations() {
    let d = tmpdir("merge-cfg");
    let (a, b) = (d.join("a"), d.join("b"));
    let cfg = duffing();
    let grid = ["--param", "nonlinear.0.coefficient=0.05,0.1", "--quiet"];
    let (code, err) = run(&[
        &[
            "sweep",
            &cfg,
            "--shard",
            "0/2",
            "--out",
            a.to_str().unwrap(),
        ][..],
        &grid,
    ]
    .concat());
    assert_eq!(code, 0, "{err}");
    let (code, err) = run(&[
        &[
            "sweep",
            &cfg,
            "--shard",
            "1/2",
            "--set",
            "force.0.amplitude=0.2",
            "--out",
            b.to_str().unwrap(),
        ][..],
        &grid,
    ]
    .concat());
    assert_eq!(code, 0, "{err}");
    let merged = d.join("merged");
    let (code, err) = run(&[
        "merge",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("belongs to the study") && err.contains("force.0.amplitude: 0.18 against 0.2"),
        "{err}"
    );
    assert!(!merged.exists(), "a refused merge writes nothing");
}

/// `sweep --resume` into another study's directory replaced its files with exit 0. It is now
/// an error naming the key, and with `--force` the old study is moved aside, not deleted.
#[test]
fn resume_into_another_study_needs_force_and_keeps_the_old_one() {
    let d = tmpdir("resume-other");
    let out = d.join("out");
    let o = out.to_str().unwrap();
    let cfg = duffing();
    let first = [
        "sweep",
        &cfg,
        "--param",
        "nonlinear.0.coefficient=0.05,0.1",
        "--out",
        o,
        "--quiet",
    ];
    assert_eq!(run(&first).0, 0);
    let grid_before = std::fs::read(out.join("grid.json")).unwrap();
    let other = [
        "sweep",
        &cfg,
        "--param",
        "nonlinear.0.coefficient=0.05,0.1",
        "--set",
        "harmonic_balance.harmonics=5",
        "--resume",
        "--out",
        o,
        "--quiet",
    ];
    let (code, err) = run(&other);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("harmonic_balance.harmonics: 7 against 5") && err.contains("--force"),
        "{err}"
    );
    assert_eq!(
        std::fs::read(out.join("grid.json")).unwrap(),
        grid_before,
        "untouched"
    );
    let (code, err) = run(&[&other[..], &["--force"]].concat());
    assert_eq!(code, 0, "{err}");
    let aside: Vec<PathBuf> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.to_string_lossy().contains("out.superseded-"))
        .collect();
    assert_eq!(aside.len(), 1, "{aside:?}");
    assert_eq!(
        std::fs::read(aside[0].join("grid.json")).unwrap(),
        grid_before
    );
    assert!(aside[0].join("points/point-000001.json").exists());
}

// ---- bounded resources ------------------------------------------------------------------------

/// 10⁷ sweep points took 3 GB and 16 s before the one point of a shard was computed; 10¹⁰ map
/// cells were accepted; `map --jobs 0` and `--jobs 100000` were accepted. Each is now refused
/// at once with the bound, and nothing is written.
#[test]
fn grids_and_jobs_beyond_their_caps_are_refused_at_once() {
    let d = tmpdir("caps");
    let out = d.join("out");
    let o = out.to_str().unwrap();
    let cfg = duffing();
    for (args, needle) in [
        (
            vec![
                "sweep",
                &cfg,
                "--param",
                "force.0.amplitude=0.1:0.2:10000000",
                "--shard",
                "0/10000000",
            ],
            "above the limit of 1000000",
        ),
        (
            vec![
                "sweep",
                &cfg,
                "--param",
                "force.0.amplitude=0.1:0.2:100000",
                "--param",
                "nonlinear.0.coefficient=0.1:0.2:100000",
                "--shard",
                "0/100000",
            ],
            "10000000000 points, above the limit",
        ),
        (
            vec![
                "map",
                "--speed",
                "100:300:100000",
                "--wavelength",
                "2:10:100000",
            ],
            "make 10000000000 cells, above the limit",
        ),
        (
            vec![
                "map",
                "--speed",
                "100:300:3",
                "--wavelength",
                "2:10:2",
                "--jobs",
                "0",
            ],
            "--jobs must lie in",
        ),
        (
            vec![
                "map",
                "--speed",
                "100:300:3",
                "--wavelength",
                "2:10:2",
                "--jobs",
                "100000",
            ],
            "--jobs must lie in",
        ),
    ] {
        let t0 = std::time::Instant::now();
        let (code, err) = run(&[&args[..], &["--out", o, "--quiet"]].concat());
        assert_eq!(code, 1, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!out.exists(), "{args:?} wrote files");
        // Refused before anything is built: well under the time the vehicle takes to load.
        assert!(
            t0.elapsed().as_secs_f64() < 10.0,
            "{args:?} took {:?}",
            t0.elapsed()
        );
    }
}

// ---- plausibility at load time, the key named, numbers in 6 digits -----------------------------

/// Values that passed the range checks but are absurd failed late with a message naming no
/// key, or exited 0, and printed up to 300 digits. Each is now refused at load with the key,
/// the range and the value in at most 6 significant digits.
#[test]
fn absurd_values_are_refused_at_load_naming_the_key() {
    let d = tmpdir("absurd");
    let duf = duffing();
    let o = d.join("out");
    let o = o.to_str().unwrap();
    let coil = [
        "--set",
        "vehicle.primary.coil.wire_diameter=0.04",
        "--set",
        "vehicle.primary.coil.mean_diameter=0.2",
        "--set",
        "vehicle.primary.coil.count=4",
    ];
    for (args, needle) in [
        (
            vec!["modes", "--set", "vehicle.excitation.wheel_radius=1e-300"],
            "key `vehicle.excitation.wheel_radius`: must lie in [0.1, 1] m",
        ),
        (
            vec!["modes", "--set", "vehicle.excitation.wavelength=1e-300"],
            "key `vehicle.excitation.wavelength`: must lie in [0.01, 200] m",
        ),
        (
            [
                &["modes"][..],
                &coil,
                &["--set", "vehicle.primary.coil.active_coils=1e-300"],
            ]
            .concat(),
            "key `vehicle.primary.coil.active_coils`: must lie in [1, 100]",
        ),
        (
            vec!["speed", "--to", "1e300"],
            "--to: must lie in [0.0001, 1000] km/h",
        ),
        (
            vec!["speed", "--from", "1e-300"],
            "--from: must lie in [0.0001, 1000] km/h",
        ),
        (
            vec!["continue", "--param", "primary.beta=0:1", "--at", "1e300"],
            "--at must lie in [1e-6, 1e6]",
        ),
        (
            vec!["frc", &duf, "--set", "continuation.omega_end=1e300"],
            "key `continuation.omega_end`: Ω = 1e300 rad/s must lie in [1e-6, 1e6] rad/s",
        ),
        (
            vec!["frc", "--set", "continuation.omega_norm_start=1e-300"],
            "key `continuation.omega_start`: Ω = 3.3959",
        ),
        (
            vec!["map", "--speed", "1e-300:300:3", "--wavelength", "2:10:2"],
            "--speed: every speed must lie in",
        ),
        (
            vec!["map", "--speed", "100:300:3", "--wavelength", "2:1e300:2"],
            "--wavelength: every wavelength must lie in",
        ),
    ] {
        let (code, err) = run(&[&args[..], &["--out", o, "--quiet"]].concat());
        assert_eq!(code, 1, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(
            !err.contains("primary.beta`"),
            "{args:?} blames another key: {err}"
        );
        let longest = err
            .split(|c: char| !(c.is_ascii_digit() || c == '.'))
            // Significant digits: the leading zeros of 0.000339596 are not.
            .map(|t| {
                t.trim_start_matches(['0', '.'])
                    .chars()
                    .filter(char::is_ascii_digit)
                    .count()
            })
            .max()
            .unwrap_or(0);
        assert!(
            longest <= 6,
            "{args:?}: a number of {longest} digits: {err}"
        );
        assert!(!Path::new(o).exists(), "{args:?} wrote files");
    }
}

/// Numbers in error messages printed every digit of their shortest round trip (`{}`) or 16
/// digits of mantissa (`{:e}`): the LU failure that followed an absurd range read "pivot 5 of the
/// LU factorisation is 9.93217244215106e-1 (largest pivot 1.0289668455404948e0)". Every f64
/// of an error message now goes through `limits::Sig` (6 significant digits); the expected
/// texts are that rule applied by hand.
#[test]
fn numbers_in_error_messages_keep_six_significant_digits() {
    let lu = railvib::linalg::LuError {
        n: 16,
        pivot: 5,
        size: 9.93217244215106e-1,
        largest: 1.0289668455404948,
    };
    assert_eq!(
        lu.to_string(),
        "singular 16×16 matrix: pivot 5 of the LU factorisation is 0.993217 (largest pivot \
         1.02897)"
    );
    let p = railvib::model::vehicle::VehicleProblem::NotInOpen {
        value: 1.0 / 3.0,
        min: 0.0,
        max: 5.235987755982988e21,
    };
    assert_eq!(p.to_string(), "must lie in (0, 5.23599e21), got 0.333333");
    let n: railvib::harmonic::newton::NewtonError<railvib::harmonic::hb::HbError> =
        railvib::harmonic::newton::NewtonError::NotConverged {
            iterations: 30,
            residual: 1.234567891e-7,
        };
    assert_eq!(
        n.to_string(),
        "Newton did not converge in 30 iterations (residual 1.23457e-7)"
    );
}

// ---- errors that name the right file ---------------------------------------------------------

/// A symmetric Matrix Market file with a repeated entry was summed silently and the error that
/// followed blamed `force`; it is now an error naming the file, the entry and both lines.
#[test]
fn a_repeated_entry_of_a_symmetric_mtx_names_the_file() {
    let d = tmpdir("mtx-repeat");
    let head = "%%MatrixMarket matrix coordinate real symmetric\n2 2 4\n";
    std::fs::write(
        d.join("k.mtx"),
        format!("{head}1 1 2\n2 1 -1\n2 2 1\n2 1 -1\n"),
    )
    .unwrap();
    std::fs::write(
        d.join("m.mtx"),
        "%%MatrixMarket matrix coordinate real symmetric\n2 2 2\n1 1 1\n2 2 1\n",
    )
    .unwrap();
    let cfg = d.join("s.toml");
    std::fs::write(
        &cfg,
        "[system]\nmass = \"m.mtx\"\nstiffness = \"k.mtx\"\nmodal_damping = 0.02\n\
         [[force]]\ndof = 0\namplitude = 0.1\n[[nonlinear]]\nkind = \"cubic\"\ndofs = [0]\n\
         coefficient = 0.1\n[[output]]\nname = \"q\"\ndof = 0\n\
         [continuation]\nomega_start = 0.5\nomega_end = 1.6\n",
    )
    .unwrap();
    let o = d.join("out");
    let (code, err) = run(&[
        "frc",
        cfg.to_str().unwrap(),
        "--out",
        o.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("k.mtx") && err.contains("entry (2, 1) is given again (first on line 4)"),
        "{err}"
    );
    assert!(!err.contains("force"), "{err}");
}

/// `fe` I/O errors said "No such file or directory (os error 2)" without the path, and
/// `fe --modes 0` or `--modes 1000000` exited 0 with an `fe.toml` railvib then refused.
#[test]
fn fe_names_its_paths_and_bounds_its_modes() {
    let d = tmpdir("fe");
    let blocked = d.join("file");
    std::fs::write(&blocked, "not a directory").unwrap();
    let inside = blocked.join("out");
    let (code, err) = run(&["fe", "--out", inside.to_str().unwrap()]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains(inside.to_str().unwrap()), "{err}");
    for modes in ["0", "1000000"] {
        let o = d.join(format!("modes-{modes}"));
        let (code, err) = run(&["fe", "--modes", modes, "--out", o.to_str().unwrap()]);
        assert_eq!(code, 1, "{modes}: {err}");
        assert!(
            err.contains("--modes must lie in 1..=852 for the body of 1056 DOFs"),
            "{err}"
        );
        assert!(!o.exists(), "{modes}: wrote files");
    }
    // The largest allowed count is written (its sparse modal solve is not run here: 852 is the
    // largest h whose Lanczos basis h + h/5 + 33 = 1055 stays below the 1056 DOFs).
    let o = d.join("ok");
    let (code, err) = run(&[
        "fe",
        "--modes",
        "852",
        "--dofs",
        "1056",
        "--out",
        o.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(o.join("fe.toml")).unwrap();
    assert!(text.contains("modes = 852"), "{text}");
}

// ---- non-finite results -------------------------------------------------------------------------

/// A Duffing oscillator with a stiffness of 1e100 exited 0 with `multiplier_error = inf` on
/// every row, each marked stable. Such a model is now refused at load: its frequency range
/// lies more than 1e6 below its diagonal frequency √(K/M) = 1e50 rad/s, and the error names
/// `continuation.omega_start`. A stiffness of 1e11 (√(K/M) = 3.2e5 rad/s, the range
/// 0.5–1.6 rad/s inside the allowed factor) still needs more Floquet steps per period than
/// `stability.max_steps`: its harmonic balance is exact (the response P/K), but every row is
/// `not computed`, counted in `frc.json` with the reason, and none is stable.
#[test]
fn infinite_error_estimates_are_not_computed_never_stable() {
    let d = tmpdir("stiff");
    let text = std::fs::read_to_string(duffing()).unwrap();
    let absurd = d.join("absurd.toml");
    std::fs::write(
        &absurd,
        text.replace("stiffness = [[1.0]]", "stiffness = [[1e100]]"),
    )
    .unwrap();
    let (code, err) = run(&[
        "frc",
        absurd.to_str().unwrap(),
        "--out",
        d.join("absurd").to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("continuation.omega_start"), "{err}");
    assert!(!d.join("absurd").exists());
    let cfg = d.join("stiff.toml");
    std::fs::write(
        &cfg,
        text.replace("stiffness = [[1.0]]", "stiffness = [[1e11]]"),
    )
    .unwrap();
    let o = d.join("out");
    let (code, err) = run(&[
        "frc",
        cfg.to_str().unwrap(),
        "--out",
        o.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, 0, "{err}");
    let csv = std::fs::read_to_string(o.join("frc.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (stable, error) = (col("stable"), col("multiplier_error"));
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert!(!rows.is_empty());
    for r in &rows {
        assert_eq!(r[stable], "not computed", "{r:?}");
        assert_ne!(r[error], "inf", "{r:?}");
    }
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(o.join("frc.json")).unwrap()).unwrap();
    let s = &json["stability"];
    assert_eq!(s["not_computed_points"].as_u64(), Some(rows.len() as u64));
    assert_eq!(s["not_computed"][0]["reason"], "non_finite_estimate");
    assert!(
        s["not_computed"][0]["message"]
            .as_str()
            .unwrap()
            .contains("stability.max_steps"),
        "{s}"
    );
}
