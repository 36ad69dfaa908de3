//! End-to-end tests of the `railvib` binary: real configurations in, files out, and bad input
//! rejected with an error that names the file and the key, leaving nothing written.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_railvib");
const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("railvib-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(BIN).args(args).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

const DUFFING_BODY: &str = r#"
[[force]]
dof = 0
amplitude = 0.18

[[nonlinear]]
kind = "cubic"
dofs = [0]
coefficient = 0.1

[[output]]
name = "q"
dof = 0

[harmonic_balance]
harmonics = 7

[continuation]
omega_start = 0.5
omega_end = 1.6
"#;

#[expect(clippy::float_cmp, reason = "the fold column is a 0/1 flag")]
#[test]
fn duffing_example_writes_every_file() {
    let dir = tmpdir("duffing");
    let out = dir.join("out");
    let (code, _, err) = run(&[
        "frc",
        &format!("{ROOT}/examples/duffing.toml"),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    for f in [
        "frc.csv",
        "frc_harmonics.csv",
        "frc.json",
        "frc.svg",
        "frc.png",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let (header, rows) = common::read_csv(out.join("frc.csv").to_str().unwrap());
    assert_eq!(
        header,
        [
            "omega",
            "q_a1",
            "q_max",
            "fold",
            "newton_iterations",
            "residual",
            "branch",
            "stable",
            "max_multiplier",
            "multiplier_error",
            "truncation_error",
            "confident"
        ]
    );
    assert!(rows.len() > 50);
    let folds: Vec<f64> = rows.iter().filter(|r| r[3] == 1.0).map(|r| r[0]).collect();
    assert_eq!(folds.len(), 2);
    // NLvib's folds (tests/data/nlvib-duffing/README.md): Ω ≈ 1.2696 and 1.1157.
    assert!(
        (folds[0] - 1.2696).abs() < 1e-4 && (folds[1] - 1.1157).abs() < 1e-4,
        "{folds:?}"
    );
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("frc.json")).unwrap()).unwrap();
    assert_eq!(json["stop"]["status"], "finished");
    assert_eq!(json["stop"]["reason"], "reached_end");
    assert_eq!(json["folds"].as_array().unwrap().len(), 2);
    assert_eq!(json["config"]["harmonic_balance"]["harmonics"], 7);
    assert_eq!(json["problem"]["receptance"], "modal");
    let png = std::fs::read(out.join("frc.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let svg = std::fs::read_to_string(out.join("frc.svg")).unwrap();
    assert!(svg.starts_with("<?xml") && svg.contains("<path d=\"M"));
    assert!(
        !svg.contains("<text"),
        "SVG text must be outlines, needing no font"
    );
    // The fold markers and the axis labels are in the picture.
    assert!(
        svg.contains("<circle") && svg.contains("<title>excitation frequency Ω (rad/s)</title>")
    );
}

#[expect(
    clippy::float_cmp,
    reason = "the last point of a range is its end, written and read back exactly (float_roundtrip)"
)]
#[test]
fn overrides_apply_and_are_echoed() {
    let dir = tmpdir("set");
    let out = dir.join("out");
    let (code, _, err) = run(&[
        "frc",
        &format!("{ROOT}/examples/duffing.toml"),
        "--out",
        out.to_str().unwrap(),
        "--set",
        "continuation.omega_end=1.0",
        "--set",
        "nonlinear.0.coefficient=0.0",
    ]);
    assert_eq!(code, 0, "{err}");
    let (_, rows) = common::read_csv(out.join("frc.csv").to_str().unwrap());
    assert_eq!(rows.last().unwrap()[0], 1.0);
    assert!(
        rows.iter().all(|r| r[3] == 0.0),
        "no fold without the cubic term"
    );
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("frc.json")).unwrap()).unwrap();
    assert_eq!(json["config"]["continuation"]["omega_end"], 1.0);
}

/// A very stiff bump stop (10⁹ times the spring) defeats the corrector: the run stops, exits
/// with code 2, and still writes every point it computed, with the reason in the JSON.
#[test]
fn a_failed_continuation_writes_its_points() {
    let dir = tmpdir("partial");
    let cfg = dir.join("stiff.toml");
    std::fs::write(
        &cfg,
        "[system]\nmass = [[1.0]]\nstiffness = [[1.0]]\ndamping = [[0.05]]\n[[force]]\ndof = 0\namplitude = 0.18\n\
         [[nonlinear]]\nkind = \"stop\"\ndofs = [0]\nstiffness = 1e9\ngap = 1.0\n[[output]]\nname = \"q\"\ndof = 0\n\
         [continuation]\nomega_start = 0.5\nomega_end = 1.6\n",
    )
    .unwrap();
    let out = dir.join("out");
    let (code, _, err) = run(&["frc", cfg.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("stopped early"), "{err}");
    let (_, rows) = common::read_csv(out.join("frc.csv").to_str().unwrap());
    assert!(rows.len() > 5);
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("frc.json")).unwrap()).unwrap();
    assert_eq!(json["stop"]["status"], "failed");
    assert!(json["stop"]["message"]
        .as_str()
        .unwrap()
        .contains("min_step"));
}

/// Writes `system + body` as a config, runs it, and checks: exit code 1, the message names the
/// file and every `needle`, and the output directory was not created.
fn rejects(name: &str, system: &str, body: &str, needles: &[&str]) {
    let dir = tmpdir(name);
    let cfg = dir.join(format!("{name}.toml"));
    std::fs::write(&cfg, format!("{system}\n{body}")).unwrap();
    let out = dir.join("out");
    let (code, _, err) = run(&["frc", cfg.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code, 1, "{name}: exit code {code}: {err}");
    assert!(
        err.contains(&format!("{name}.toml")),
        "{name}: the file is not named: {err}"
    );
    for n in needles {
        assert!(err.contains(n), "{name}: `{n}` missing from: {err}");
    }
    assert!(!err.contains("panicked"), "{name}: {err}");
    assert!(
        !Path::new(&out).exists(),
        "{name}: output written despite the error"
    );
}

const GOOD_SYSTEM: &str = "[system]\nmass = [[1.0]]\nstiffness = [[1.0]]\ndamping = [[0.05]]\n";

#[test]
fn bad_input_is_rejected_with_file_and_key() {
    rejects(
        "nonsymmetric",
        "[system]\nmass = [[1.0, 0.1], [0.2, 1.0]]\nstiffness = [[2.0, -1.0], [-1.0, 2.0]]\n",
        DUFFING_BODY,
        &["system.mass", "not symmetric"],
    );
    rejects(
        "notpd",
        "[system]\nmass = [[1.0, 2.0], [2.0, 1.0]]\nstiffness = [[2.0, -1.0], [-1.0, 2.0]]\n",
        DUFFING_BODY,
        &["system.mass", "positive definite"],
    );
    rejects(
        "unknownkey",
        GOOD_SYSTEM,
        &format!("{DUFFING_BODY}\nomega_stat = 3.0\n"),
        &["omega_stat"],
    );
    rejects(
        "size",
        "[system]\nmass = [[1.0]]\nstiffness = [[2.0, -1.0], [-1.0, 2.0]]\n",
        DUFFING_BODY,
        &["system.stiffness", "2×2", "1×1"],
    );
    rejects(
        "ragged",
        "[system]\nmass = [[1.0, 0.0], [0.0]]\nstiffness = [[1.0]]\n",
        DUFFING_BODY,
        &["system.mass", "square"],
    );
    rejects(
        "missingfile",
        "[system]\nmass = \"no-such-file.txt\"\nstiffness = [[1.0]]\n",
        DUFFING_BODY,
        &["system.mass", "no-such-file.txt"],
    );
    rejects(
        "negharmonics",
        GOOD_SYSTEM,
        &DUFFING_BODY.replace("harmonics = 7", "harmonics = -2"),
        &["harmonic_balance.harmonics", "-2"],
    );
    rejects(
        "negforceharmonic",
        GOOD_SYSTEM,
        &DUFFING_BODY.replace("amplitude = 0.18", "amplitude = 0.18\nharmonic = -1"),
        &["force[0].harmonic"],
    );
    rejects(
        "sameomega",
        GOOD_SYSTEM,
        &DUFFING_BODY.replace("omega_end = 1.6", "omega_end = 0.5"),
        &["continuation.omega_end", "differ"],
    );
    rejects(
        "naninline",
        "[system]\nmass = [[nan]]\nstiffness = [[1.0]]\n",
        DUFFING_BODY,
        &["system.mass", "non-finite"],
    );
    rejects(
        "baddof",
        GOOD_SYSTEM,
        &DUFFING_BODY.replace("dofs = [0]", "dofs = [3]"),
        &["nonlinear[0].dofs", "out of range"],
    );
    rejects(
        "badkind",
        GOOD_SYSTEM,
        &DUFFING_BODY.replace("\"cubic\"", "\"quartic\""),
        &["nonlinear[0].kind", "quartic", "allowed"],
    );
    rejects(
        "missingcoef",
        GOOD_SYSTEM,
        &DUFFING_BODY.replace("coefficient = 0.1", ""),
        &["nonlinear[0].coefficient", "required"],
    );
    rejects(
        "fewsamples",
        GOOD_SYSTEM,
        &DUFFING_BODY.replace("harmonics = 7", "harmonics = 7\ntime_samples = 10"),
        &["harmonic_balance.time_samples", "15"],
    );
    rejects(
        "negomega",
        GOOD_SYSTEM,
        &DUFFING_BODY.replace("omega_start = 0.5", "omega_start = -1.0"),
        &["continuation.omega_start", "> 0"],
    );
}

#[test]
fn nan_in_a_matrix_file_is_rejected() {
    let dir = tmpdir("nanfile");
    std::fs::write(dir.join("m.txt"), "1.0 0.0\n0.0 NaN\n").unwrap();
    std::fs::write(dir.join("k.txt"), "2.0 -1.0\n-1.0 2.0\n").unwrap();
    let cfg = dir.join("nanfile.toml");
    std::fs::write(
        &cfg,
        format!("[system]\nmass = \"m.txt\"\nstiffness = \"k.txt\"\n{DUFFING_BODY}"),
    )
    .unwrap();
    let out = dir.join("out");
    let (code, _, err) = run(&["frc", cfg.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("nanfile.toml") && err.contains("system.mass") && err.contains("non-finite"),
        "{err}"
    );
    assert!(!out.exists());
}

/// Matrices from text files (Octave `save -ascii` layout), resolved relative to the config,
/// give the same curve as the inline ones.
#[test]
fn matrices_from_files() {
    let dir = tmpdir("files");
    std::fs::write(dir.join("m.txt"), "   1.00000000e+00\n").unwrap();
    std::fs::write(dir.join("k.txt"), "   1.00000000e+00\n").unwrap();
    std::fs::write(dir.join("c.txt"), "   5.00000000e-02\n").unwrap();
    let cfg = dir.join("files.toml");
    std::fs::write(&cfg, format!("[system]\nmass = \"m.txt\"\nstiffness = \"k.txt\"\ndamping = \"c.txt\"\n{DUFFING_BODY}")).unwrap();
    let out = dir.join("out");
    let (code, _, err) = run(&[
        "frc",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, 0, "{err}");
    let (_, a) = common::read_csv(out.join("frc.csv").to_str().unwrap());
    let out2 = dir.join("out2");
    let (code, _, err) = run(&[
        "frc",
        &format!("{ROOT}/examples/duffing.toml"),
        "--out",
        out2.to_str().unwrap(),
        "--set",
        "harmonic_balance.time_samples=29",
    ]);
    assert_eq!(code, 0, "{err}");
    let (_, b) = common::read_csv(out2.join("frc.csv").to_str().unwrap());
    assert_eq!(a.len(), b.len());
    for (ra, rb) in a.iter().zip(&b) {
        assert!((ra[1] - rb[1]).abs() < 1e-12 * rb[1].abs().max(1.0));
    }
}

#[test]
fn missing_config_is_an_error() {
    let (code, _, err) = run(&["frc", "/no/such/config.toml"]);
    assert_eq!(code, 1);
    assert!(
        err.contains("/no/such/config.toml") && err.contains("cannot read"),
        "{err}"
    );
}

/// `railvib frc` with no configuration runs the embedded default vehicle and adds the paper's
/// dimensionless columns.
#[test]
fn default_vehicle_frc() {
    let dir = tmpdir("vehicle");
    let out = dir.join("out");
    let (code, _, err) = run(&["frc", "--out", out.to_str().unwrap(), "--quiet"]);
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains("ω_c3 = 54.04") && err.contains("m_s = 209.6"),
        "{err}"
    );
    let (header, rows) = common::read_csv(out.join("frc.csv").to_str().unwrap());
    assert_eq!(&header[..4], ["omega", "omega_norm", "gamma_c", "gamma_b"]);
    let first = &rows[0];
    assert!((first[1] - 0.9).abs() < 1e-12 && (rows.last().unwrap()[1] - 1.15).abs() < 1e-12);
    // γ_c = |carbody_a1| / x0 with x0 = 52.544 mm (docs/vehicle-parameters.md: about 52.5 mm).
    let ic = header.iter().position(|h| h == "carbody_a1").unwrap();
    for r in &rows {
        assert!((r[2] * 0.052544 - r[ic]).abs() <= 1e-4 * r[ic]);
    }
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("frc.json")).unwrap()).unwrap();
    assert_eq!(json["extra"]["vehicle"]["dofs"], 250);
    assert_eq!(json["problem"]["modes_retained"], 53);
    assert!(
        (json["extra"]["vehicle"]["derived"]["axle_load_n"]
            .as_f64()
            .unwrap()
            - 144.8e3)
            .abs()
            < 100.0
    );
}

#[test]
fn modes_table_with_labels_and_table1() {
    let dir = tmpdir("modes");
    let out = dir.join("out");
    let (code, stdout, err) = run(&["modes", "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    for label in [
        "car-body bounce",
        "car-body pitch",
        "bogie bounce",
        "bogie pitch",
        "B1",
        "B3",
        "surge",
        "wheelset",
        "Table 1",
    ] {
        assert!(stdout.contains(label), "`{label}` missing from:\n{stdout}");
    }
    let text = std::fs::read_to_string(out.join("modes.csv")).unwrap();
    assert!(text.starts_with("mode,frequency_hz,omega_norm,label,energy_share,retained"));
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("modes.json")).unwrap()).unwrap();
    let t1 = json["table1"].as_array().unwrap();
    assert_eq!(t1.len(), 5);
    // ω_c3 is the static-spring vehicle's B3; the spring mass moves B3 of this dispersed
    // vehicle by less than 0.1 %.
    assert!((t1[2]["omega_norm"].as_f64().unwrap() - 1.0).abs() < 1e-3);
    // `--set primary.omega_s=…` is `--set vehicle.primary.omega_s=…`: the spring mass, and so
    // the surge modes, change alike.
    let table = |set: &str| {
        let o = dir.join(set.replace(['.', '='], "_"));
        let (code, _, err) = run(&["modes", "--out", o.to_str().unwrap(), "--set", set]);
        assert_eq!(code, 0, "{err}");
        std::fs::read_to_string(o.join("modes.csv")).unwrap()
    };
    let short = table("primary.omega_s=1.2");
    assert_eq!(short, table("vehicle.primary.omega_s=1.2"));
    assert_ne!(short, text);
}

#[test]
fn paper_preset_modes_reproduce_table1() {
    let dir = tmpdir("modes-paper");
    let cfg = dir.join("p.toml");
    std::fs::write(&cfg, "preset = \"paper\"\n").unwrap();
    let out = dir.join("out");
    let (code, _, err) = run(&[
        "modes",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("modes.json")).unwrap()).unwrap();
    // The paper's Table 1: 0.33, 0.66, 1, 1.41, 1.98.
    for row in json["table1"].as_array().unwrap() {
        let (ours, paper) = (
            row["omega_norm"].as_f64().unwrap(),
            row["paper"].as_f64().unwrap(),
        );
        assert!((ours - paper).abs() < 0.005, "{row}");
    }
}

#[expect(
    clippy::float_cmp,
    reason = "grid values written and read back exactly (float_roundtrip)"
)]
#[test]
fn sweep_overlays_curves() {
    let dir = tmpdir("sweep");
    let out = dir.join("out");
    let (code, _, err) = run(&[
        "sweep",
        "--param",
        "primary.beta=0,5",
        "--out",
        out.to_str().unwrap(),
        "--set",
        "continuation.omega_norm_start=0.97",
        "--set",
        "continuation.omega_norm_end=1.02",
        "--quiet",
    ]);
    assert_eq!(code, 0, "{err}");
    for f in ["sweep.csv", "sweep.json", "sweep.svg", "sweep.png"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let (header, rows) = common::read_csv(out.join("sweep.csv").to_str().unwrap());
    assert_eq!(header[0], "vehicle.primary.beta");
    assert!(rows.iter().any(|r| r[0] == 0.0) && rows.iter().any(|r| r[0] == 5.0));
}

/// Reads a CSV as text cells: (header, rows).
fn csv_text(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let header = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r
        .records()
        .map(|x| x.unwrap().iter().map(String::from).collect())
        .collect();
    (header, rows)
}

/// `sweep.csv` carries a vehicle's engineering columns, each point's cells those of its own
/// `frc.csv`, character for character. Points at H = 3 and H = 5 differ in columns (the
/// accelerations of harmonics 4 and 5 exist only at H = 5): the H = 3 point leaves those
/// cells empty.
#[test]
fn sweep_carries_each_points_engineering_columns() {
    let dir = tmpdir("sweep-engineering");
    let range = [
        "--set",
        "continuation.omega_norm_start=0.97",
        "--set",
        "continuation.omega_norm_end=1.02",
        "--quiet",
    ];
    let out = dir.join("sweep");
    let mut a = vec![
        "sweep",
        "--param",
        "harmonic_balance.harmonics=3,5",
        "--out",
        out.to_str().unwrap(),
    ];
    a.extend(range);
    let (code, _, err) = run(&a);
    assert_eq!(code, 0, "{err}");
    let (sh, srows) = csv_text(&out.join("sweep.csv"));
    let col = |h: &str| {
        sh.iter()
            .position(|x| x == h)
            .unwrap_or_else(|| panic!("{h}"))
    };
    for h in [
        "spring1_force_max",
        "carbody_acc_a5",
        "carbody_wz",
        "carbody_awb_rms",
    ] {
        col(h);
    }
    for harmonics in ["3", "5"] {
        let one = dir.join(format!("frc{harmonics}"));
        let set = format!("harmonic_balance.harmonics={harmonics}");
        let mut a = vec!["frc", "--out", one.to_str().unwrap(), "--set", &set];
        a.extend(range);
        let (code, _, err) = run(&a);
        assert_eq!(code, 0, "{err}");
        let (fh, frows) = csv_text(&one.join("frc.csv"));
        let mine: Vec<&Vec<String>> = srows.iter().filter(|r| r[0] == harmonics).collect();
        assert_eq!(mine.len(), frows.len(), "H = {harmonics}");
        let engineering: Vec<&String> = fh
            .iter()
            .filter(|h| h.contains("_force_") || h.contains("_acc_") || h.ends_with("_wz"))
            .collect();
        assert!(engineering.len() > 10);
        for h in engineering {
            let (i, j) = (fh.iter().position(|x| x == h).unwrap(), col(h));
            for (f, s) in frows.iter().zip(&mine) {
                assert_eq!(f[i], s[j], "H = {harmonics}, {h}");
            }
        }
        if harmonics == "3" {
            assert!(mine.iter().all(|r| r[col("carbody_acc_a5")].is_empty()));
        }
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("sweep.json")).unwrap()).unwrap();
    assert!(json["curves"][1]["engineering"]["peaks"].is_object());
}

/// A two-key grid: Cartesian, sharded and merged to the bytes of one process; zipped axes and a
/// CSV point file give the same points; an incomplete merge lists what is missing.
#[test]
fn sharded_sweep_merges_to_the_unsharded_files() {
    let dir = tmpdir("shards");
    let duffing = format!("{ROOT}/examples/duffing.toml");
    let grid = [
        "--param",
        "nonlinear.0.coefficient=0.05:0.15:3",
        "--param",
        "force.0.amplitude=0.1,0.18",
        "--quiet",
    ];
    let sweep = |out: &Path, extra: &[&str]| {
        let mut a = vec!["sweep", duffing.as_str(), "--out", out.to_str().unwrap()];
        a.extend(grid);
        a.extend(extra);
        run(&a)
    };
    let one = dir.join("one");
    let (code, _, err) = sweep(&one, &[]);
    assert_eq!(code, 0, "{err}");
    let (header, rows) = common::read_csv(one.join("sweep.csv").to_str().unwrap());
    assert_eq!(
        header[..3],
        ["nonlinear.0.coefficient", "force.0.amplitude", "branch"]
    );
    // 3 × 2 points, the first axis slowest.
    let mut pts: Vec<(f64, f64)> = rows.iter().map(|r| (r[0], r[1])).collect();
    pts.dedup();
    assert_eq!(
        pts,
        [
            (0.05, 0.1),
            (0.05, 0.18),
            (0.1, 0.1),
            (0.1, 0.18),
            (0.15, 0.1),
            (0.15, 0.18)
        ]
    );
    let sharded = dir.join("sharded");
    for i in 0..3 {
        let (code, _, err) = sweep(&sharded, &["--shard", &format!("{i}/3"), "--jobs", "1"]);
        assert_eq!(code, 0, "{err}");
        assert!(
            err.contains(&format!("points {}..{} of 6: 2 computed", 2 * i, 2 * i + 2)),
            "{err}"
        );
        assert!(
            !sharded.join("sweep.csv").exists(),
            "a shard writes no combined file"
        );
    }
    let merged = dir.join("merged");
    let (code, _, err) = run(&[
        "merge",
        sharded.to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    for f in ["sweep.csv", "sweep.json", "sweep.svg", "sweep.png"] {
        assert!(
            std::fs::read(one.join(f)).unwrap() == std::fs::read(merged.join(f)).unwrap(),
            "{f} differs"
        );
    }
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(merged.join("manifest.json")).unwrap()).unwrap();
    let e = &manifest["entries"][3];
    assert_eq!(e["values"]["force.0.amplitude"], "0.18");
    assert_eq!(e["status"], "complete");
    assert_eq!(e["config_hash"].as_str().unwrap().len(), 16);
    // Resume after losing one point computes that point only.
    std::fs::remove_file(sharded.join("points/point-000003.json")).unwrap();
    let (code, _, err) = run(&[
        "merge",
        sharded.to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert_eq!(code, 1);
    assert!(
        err.contains("1 of 6 points are missing")
            && err.contains("point 3: nonlinear.0.coefficient = 0.1, force.0.amplitude = 0.18"),
        "{err}"
    );
    let (code, _, err) = sweep(&sharded, &["--shard", "1/3", "--resume"]);
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains("points 2..4 of 6: 1 computed, 1 skipped"),
        "{err}"
    );

    // Zipped axes and a CSV file of the same three points.
    let zipped = dir.join("zip");
    let (code, _, err) = run(&[
        "sweep",
        &duffing,
        "--out",
        zipped.to_str().unwrap(),
        "--quiet",
        "--zip",
        "--param",
        "nonlinear.0.coefficient=0.05,0.1,0.15",
        "--param",
        "force.0.amplitude=0.1:0.18:3",
    ]);
    assert_eq!(code, 0, "{err}");
    let csv = dir.join("points.csv");
    std::fs::write(
        &csv,
        "nonlinear.0.coefficient,force.0.amplitude\n0.05,0.1\n0.1,0.14\n0.15,0.18\n",
    )
    .unwrap();
    let listed = dir.join("listed");
    let (code, _, err) = run(&[
        "sweep",
        &duffing,
        "--out",
        listed.to_str().unwrap(),
        "--quiet",
        "--points",
        csv.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let (_, z) = common::read_csv(zipped.join("sweep.csv").to_str().unwrap());
    let (_, l) = common::read_csv(listed.join("sweep.csv").to_str().unwrap());
    assert_eq!(z, l);
    let mut zp: Vec<(f64, f64)> = z.iter().map(|r| (r[0], r[1])).collect();
    zp.dedup();
    assert_eq!(zp, [(0.05, 0.1), (0.1, 0.14), (0.15, 0.18)]);

    // Bad definitions: nothing written.
    for (args, needle) in [
        (
            vec!["--param", "force.0.amplitude=1:2:0"],
            "integer ≥ 1, got `0`",
        ),
        (
            vec!["--param", "a=1,2", "--param", "b=1", "--zip"],
            "--zip needs axes of one length",
        ),
        (
            vec!["--param", "force.0.amplitude=1", "--shard", "3/3"],
            "0 ≤ i < n (got `3/3`)",
        ),
        (
            vec!["--points", "/nonexistent.csv"],
            "/nonexistent.csv: cannot read the file",
        ),
    ] {
        let out = dir.join("bad");
        let mut a = vec!["sweep", duffing.as_str(), "--out", out.to_str().unwrap()];
        a.extend(args.iter());
        let (code, _, err) = run(&a);
        assert_eq!(code, 1, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!out.exists(), "{args:?}");
    }
}

#[test]
fn bad_vehicle_config() {
    let check = |sets: &[&str], needles: &[&str]| {
        let dir = tmpdir("badveh");
        let out = dir.join("out");
        let mut args = vec!["frc", "--out", out.to_str().unwrap()];
        for s in sets {
            args.push("--set");
            args.push(s);
        }
        let (code, _, err) = run(&args);
        assert_eq!(code, 1, "{sets:?}: {err}");
        for n in needles {
            assert!(err.contains(n), "{sets:?}: `{n}` missing from {err}");
        }
        assert!(!out.exists());
    };
    check(
        &["vehicle.primary.omega_s=0"],
        &["vehicle.primary.omega_s", "> 0"],
    );
    check(&["vehicle.bogie.mass=-3"], &["vehicle.bogie.mass", "> 0"]);
    check(&["modal.modes=400"], &["modal.modes", "1..=250"]);
    check(
        &["vehicle.body.pivot_half_distance=20"],
        &["vehicle.body.pivot_half_distance", "inside the car body"],
    );
    check(&["vehicle.primary.blocks=0"], &["vehicle.primary.blocks"]);
    check(&["preset=\"nope\""], &["preset", "nope", "crh3, paper"]);
    check(&["vehicle.primary.stifness=1"], &["stifness"]);
    // The shorthand without `vehicle.` names the full key.
    check(
        &["primary.beta=-1"],
        &["vehicle.primary.beta", "≥ 0, got -1"],
    );
}

/// `railvib paper` regenerates Figs 3–10 and the summary.
#[test]
fn paper_regenerates_every_figure() {
    let dir = tmpdir("paper");
    let out = dir.join("out");
    let (code, _, err) = run(&["paper", "--out", out.to_str().unwrap(), "--quiet"]);
    assert_eq!(code, 0, "{err}");
    for n in 3..=10 {
        for ext in ["csv", "svg", "png"] {
            assert!(
                out.join(format!("fig{n:02}.{ext}")).is_file(),
                "fig{n:02}.{ext}"
            );
        }
    }
    let s: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let ratio = s["fig3_peak_ratio"]["value"].as_f64().unwrap();
    assert!(ratio > 10.0, "dispersed/static peak ratio {ratio}");
    assert!(s["fig5_folds"].as_array().unwrap().len() >= 2);
    assert_eq!(s["fig7_peak_omega_by_beta"].as_array().unwrap().len(), 4);
    assert_eq!(s["fig9_peak_gamma_by_xi"].as_array().unwrap().len(), 3);
    assert!(s["fig5_branches"]["branches"][0]["found_by"]
        .as_str()
        .unwrap()
        .contains("low-frequency end"));
}

/// `railvib verify --at`: every solution at Ω = 1.2 of the Duffing oscillator against time
/// integration; the stable ones agree to 0.5 %, the unstable one is left.
#[test]
fn verify_at_a_frequency() {
    let dir = tmpdir("verify");
    let out = dir.join("out");
    let (code, stdout, err) = run(&[
        "verify",
        &format!("{ROOT}/examples/duffing.toml"),
        "--at",
        "1.2",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(stdout.matches("solution ").count(), 3, "{stdout}");
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("verify.json")).unwrap()).unwrap();
    for s in json["solutions"].as_array().unwrap() {
        let e = s["first_harmonic_error"].as_f64().unwrap();
        if s["stable"] == true {
            assert!(e < 5e-3, "{e}");
        } else {
            assert!(e > 0.1, "{e}");
        }
    }
    assert!(out.join("verify.csv").is_file());
}

#[test]
fn verify_sweep_and_bad_arguments() {
    let dir = tmpdir("vsweep");
    let out = dir.join("out");
    let (code, _, err) = run(&[
        "verify",
        &format!("{ROOT}/examples/duffing.toml"),
        "--sweep",
        "up",
        "--points",
        "12",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, 0, "{err}");
    for f in [
        "verify_sweep.csv",
        "verify_sweep.json",
        "verify_sweep.svg",
        "verify_sweep.png",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let (_, rows) = common::read_csv(out.join("verify_sweep.csv").to_str().unwrap());
    assert_eq!(rows.len(), 12);
    assert!(
        rows.windows(2).all(|w| w[1][0] > w[0][0]),
        "sweep up goes up in Ω"
    );
    for args in [
        vec!["--at", "9.0"],
        vec!["--sweep", "sideways"],
        vec![],
        vec!["--at", "1.0", "--sweep", "up"],
    ] {
        let bad = dir.join("bad");
        let mut a = vec!["verify", &format!("{ROOT}/examples/duffing.toml")[..]]
            .into_iter()
            .map(String::from)
            .collect::<Vec<_>>();
        a.extend(args.iter().map(|s| s.to_string()));
        a.extend([
            "--out".to_string(),
            bad.to_str().unwrap().to_string(),
            "--quiet".into(),
        ]);
        let refs: Vec<&str> = a.iter().map(|s| s.as_str()).collect();
        let (code, _, err) = run(&refs);
        assert_eq!(code, 1, "{args:?}: {err}");
        assert!(err.contains("railvib: error"), "{err}");
        assert!(!bad.exists());
    }
}

/// `railvib frc examples/nlvib-07.toml` starts and traces the curve from the command line:
/// the start of a model with Jenkins elements is the response with every slider stuck
/// (`CondensedHb::linear_solution`), from which Newton reaches the stuck orbit. Its first
/// point (Ω = 0.5) is NLvib's (tests/data/nlvib-07/frc.csv, row 1: NLvib under GNU Octave, the
/// recipe in tests/data/nlvib-recipe) to 1e-6 relative, as in tests/nlvib_friction.rs.
#[test]
fn nlvib_07_example_runs_from_the_command_line() {
    let dir = tmpdir("nlvib07");
    let example = format!("{ROOT}/examples/nlvib-07.toml");
    let (code, _, err) = run(&[
        "frc",
        &example,
        "--out",
        dir.to_str().unwrap(),
        "--set",
        "continuation.omega_end=0.6",
    ]);
    assert_eq!(code, 0, "{err}");
    let ours = std::fs::read_to_string(dir.join("frc.csv")).unwrap();
    let reference = std::fs::read_to_string(format!("{ROOT}/tests/data/nlvib-07/frc.csv")).unwrap();
    let columns = |text: &str| -> Vec<(String, f64)> {
        let mut lines = text.lines();
        let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
        let row: Vec<&str> = lines.next().unwrap().split(',').collect();
        header
            .into_iter()
            .zip(row)
            .filter_map(|(h, v)| v.parse::<f64>().ok().map(|v| (h, v)))
            .collect()
    };
    let (ours, reference) = (columns(&ours), columns(&reference));
    let value = |cols: &[(String, f64)], name: &str| {
        cols.iter()
            .find(|(h, _)| h == name)
            .unwrap_or_else(|| panic!("no column {name}"))
            .1
    };
    assert!((value(&ours, "omega") - value(&reference, "Om")).abs() < 1e-12);
    for dof in 1..=3 {
        for what in ["a1", "max"] {
            let name = format!("dof{dof}_{what}");
            let (a, b) = (value(&ours, &name), value(&reference, &name));
            assert!((a - b).abs() <= 1e-6 * b.abs(), "{name}: {a} vs NLvib {b}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--multipliers hill` says in the JSON what was asked and how it went, also when the Hill
/// search found no root at any point (the default vehicle: every point then falls back to the
/// exact monodromy, and the note says so), and not only when some point got Hill roots
/// (NLvib example 02, whose Hill exponents agree with the monodromy to 1e-7: see
/// src/analysis/stability/hill/tests.rs).
#[test]
fn hill_multipliers_report_what_was_asked() {
    let read = |dir: &Path, file: &str| -> serde_json::Value {
        serde_json::from_slice(&std::fs::read(dir.join(file)).unwrap()).unwrap()
    };
    let vehicle = tmpdir("hill-vehicle");
    let (code, _, err) = run(&[
        "speed",
        "--single",
        "--multipliers",
        "hill",
        "--from",
        "300",
        "--to",
        "310",
        "--quiet",
        "--out",
        vehicle.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let m = &read(&vehicle, "speed.json")["stability"]["multipliers"];
    assert_eq!(m["asked"], "hill", "{m}");
    if m["hill_points"] == 0 {
        assert!(m["note"].as_str().unwrap().contains("no point"), "{m}");
        assert!(
            m["monodromy_points_without_hill"].as_u64().unwrap() > 0,
            "{m}"
        );
    } else {
        assert_eq!(m["note"], "", "{m}");
    }
    let nlvib = tmpdir("hill-nlvib02");
    let example = format!("{ROOT}/examples/nlvib-02.toml");
    let (code, _, err) = run(&[
        "frc",
        &example,
        "--multipliers",
        "hill",
        "--quiet",
        "--out",
        nlvib.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let m = &read(&nlvib, "frc.json")["stability"]["multipliers"];
    assert_eq!(m["asked"], "hill", "{m}");
    assert!(m["hill_points"].as_u64().unwrap() > 0, "{m}");
    assert_eq!(m["note"], "", "{m}");
    let _ = std::fs::remove_dir_all(&vehicle);
    let _ = std::fs::remove_dir_all(&nlvib);
}
