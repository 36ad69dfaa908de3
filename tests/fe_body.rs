//! A car body from FE modal data (`[vehicle.body.modal_data]`, docs/fe-modal-body.md).
//!
//! The reference is the default vehicle with its beam car body. Its free–free modes, written by
//! `Vehicle::body_modal_data` and read back, are an exact change of the body's coordinates (all
//! 2(N+1) beam modes are kept), so the curve must come back to rounding: the issue asks 1e-10.
//! A second file pair is written here by hand the way a 3-D FE tool exports a body: FE mode
//! numbers, modal masses instead of mass-normalised shapes, a rigid pair mixed by a rotation,
//! round-off rigid frequencies, lateral and torsion modes that do not move the vertical
//! centreline, shuffled rows, integer node numbers. The reader must undo all of that.

use railvib::config::{self, ConfigError, Loaded};
use railvib::continuation::Silent;
use railvib::jobs::frc::{run, BranchSearch, FrcOptions, FrcResult};
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("railvib-fe-body-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn curve(loaded: &Loaded, stability: bool) -> FrcResult {
    let options = FrcOptions {
        search: BranchSearch::Single,
        stability: if stability {
            Some(Default::default())
        } else {
            None
        },
    };
    run(loaded.job(), &options, &mut Silent).unwrap()
}

/// Worst difference of every output coefficient, relative to the largest coefficient of that
/// output over the curve, and of the largest Floquet multiplier modulus; the curves must have
/// the same points.
fn worst_difference(a: &FrcResult, b: &FrcResult) -> (f64, f64) {
    let ra: Vec<_> = a.rows().collect();
    let rb: Vec<_> = b.rows().collect();
    assert_eq!(ra.len(), rb.len(), "the curves have different point counts");
    let outputs = ra[0].1.outputs.len();
    let mut worst = 0.0f64;
    for o in 0..outputs {
        let scale = ra
            .iter()
            .flat_map(|(_, r)| r.outputs[o].coefficients.iter())
            .fold(0.0f64, |m, c| m.max(c.abs()));
        for ((_, x), (_, y)) in ra.iter().zip(&rb) {
            assert!((x.omega - y.omega).abs() <= 1e-10 * x.omega);
            for (p, q) in x.outputs[o]
                .coefficients
                .iter()
                .zip(&y.outputs[o].coefficients)
            {
                if (p - q).abs() / scale > worst {
                    worst = (p - q).abs() / scale;
                    if std::env::var("FE_DEBUG").is_ok() {
                        eprintln!("output {o} Ω {} {p:e} {q:e} scale {scale:e}", x.omega);
                    }
                }
            }
        }
    }
    let mut worst_mu = 0.0f64;
    for ((_, x), (_, y)) in ra.iter().zip(&rb) {
        if let (Some(fx), Some(fy)) = (
            x.floquet.as_ref().and_then(|s| s.computed()),
            y.floquet.as_ref().and_then(|s| s.computed()),
        ) {
            worst_mu = worst_mu.max((fx.max_abs - fy.max_abs).abs());
        }
    }
    (worst, worst_mu)
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn load(path: &Path) -> Result<Loaded, ConfigError> {
    config::load(Some(path), &[])
}

const CONFIG: &str =
    "[vehicle.body.modal_data]\nmodes = \"carbody_modes.csv\"\nshapes = \"carbody_shapes.csv\"\n";

/// The exported files of the default body.
fn exported(dir: &Path) -> PathBuf {
    let reference = config::load(None, &[]).unwrap();
    let (modes, shapes) = reference.vehicle().unwrap().body_modal_data();
    std::fs::write(dir.join("carbody_modes.csv"), modes).unwrap();
    std::fs::write(dir.join("carbody_shapes.csv"), shapes).unwrap();
    write(dir, "vehicle.toml", CONFIG)
}

#[test]
fn exported_body_modes_give_the_same_curve() {
    let dir = scratch("roundtrip");
    let cfg = exported(&dir);
    let reference = config::load(None, &[]).unwrap();
    let fe = load(&cfg).unwrap();
    let (v0, v1) = (reference.vehicle().unwrap(), fe.vehicle().unwrap());
    assert_eq!(v1.dofs.body, v0.dofs.body, "every beam mode is kept");
    assert!((v1.derived.omega_c3 / v0.derived.omega_c3 - 1.0).abs() < 1e-12);
    let (a, b) = (curve(&reference, true), curve(&fe, true));
    let (worst, worst_mu) = worst_difference(&a, &b);
    eprintln!("round trip: outputs {worst:e} of their scale, max |μ| {worst_mu:e}");
    assert!(
        worst < 1e-10,
        "curves differ by {worst:e} of each output's scale"
    );
    assert!(worst_mu < 1e-9, "max |μ| differs by {worst_mu:e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Parses the exported CSV into (header, rows).
fn table(text: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let mut lines = text.lines();
    let head = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    (
        head,
        lines
            .map(|l| l.split(',').map(str::to_string).collect())
            .collect(),
    )
}

#[expect(
    clippy::float_cmp,
    reason = "the reader computes ω = 2πf by this same expression"
)]
#[test]
fn an_fe_style_export_is_read_back_to_the_same_body() {
    let dir = scratch("fe-style");
    let reference = config::load(None, &[]).unwrap();
    let (modes, shapes) = reference.vehicle().unwrap().body_modal_data();
    let (_, mrows) = table(std::str::from_utf8(&modes).unwrap());
    let (_, srows) = table(std::str::from_utf8(&shapes).unwrap());
    let n = mrows.len();
    let hz: Vec<f64> = mrows.iter().map(|r| r[1].parse().unwrap()).collect();
    // Per point: x and the mass-normalised shape values of every mode.
    let points: Vec<(String, f64, Vec<f64>)> = srows
        .iter()
        .map(|r| {
            (
                r[0].clone(),
                r[1].parse().unwrap(),
                r[2..].iter().map(|v| v.parse().unwrap()).collect(),
            )
        })
        .collect();
    // FE modes: 4 extra rigid (lateral, longitudinal, roll, yaw) and 1 torsion at 15.3 Hz, all
    // with no vertical motion on the centreline; the vertical rigid pair mixed by 30°;
    // rigid frequencies at round-off; modal masses m_j (shapes scaled by √m_j); elastic modes
    // listed in a shuffled order.
    let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
    struct FeMode {
        label: String,
        hz: f64,
        mass: f64,
        values: Vec<f64>,
    }
    let mut fe = Vec::new();
    let zero = vec![0.0; points.len()];
    for (k, f) in [(1, 1e-4), (2, -2e-4), (4, 3e-5), (5, 0.0)] {
        fe.push(FeMode {
            label: format!("{k}"),
            hz: f,
            mass: 1.0,
            values: zero.clone(),
        });
    }
    let mix = |a: f64, b: f64, p: usize| a * points[p].2[0] + b * points[p].2[1];
    for (k, (a, b), f) in [(3, (c, s), 2e-4), (6, (-s, c), -1e-4)] {
        fe.push(FeMode {
            label: format!("{k}"),
            hz: f,
            mass: 1.0,
            values: (0..points.len()).map(|p| mix(a, b, p)).collect(),
        });
    }
    fe.push(FeMode {
        label: "7".into(),
        hz: 15.3,
        mass: 5000.0,
        values: zero.clone(),
    });
    let mut order: Vec<usize> = (2..n).collect();
    order.reverse();
    order.swap(0, 5);
    for (i, &j) in order.iter().enumerate() {
        let mass = 1000.0 * (1.0 + i as f64 * 0.37);
        fe.push(FeMode {
            label: format!("{}", 100 + j),
            hz: hz[j],
            mass,
            values: (0..points.len())
                .map(|p| points[p].2[j] * mass.sqrt())
                .collect(),
        });
    }
    for m in &mut fe[4..6] {
        m.mass = 40_000.0;
        for v in &mut m.values {
            *v *= 40_000f64.sqrt();
        }
    }
    let mut mt = String::from("mode,frequency_hz,modal_mass_kg\n");
    for m in &fe {
        mt.push_str(&format!("{},{:e},{:e}\n", m.label, m.hz, m.mass));
    }
    let mut st = String::from("# exported by an FE tool\nnode,x_m");
    for m in &fe {
        st.push_str(&format!(",mode_{}", m.label));
    }
    st.push('\n');
    let node = |p: usize| match points[p].0.as_str() {
        "front_pivot" => "1201".to_string(),
        "rear_pivot" => "1207".to_string(),
        "centre" => "1204".to_string(),
        other => other.to_string(),
    };
    for p in (0..points.len()).rev() {
        st.push_str(&format!("{},{}", node(p), points[p].1));
        for m in &fe {
            st.push_str(&format!(",{:e}", m.values[p]));
        }
        st.push('\n');
    }
    write(&dir, "modes.csv", &mt);
    write(&dir, "shapes.csv", &st);
    let cfg = write(
        &dir,
        "vehicle.toml",
        "[vehicle.body.modal_data]\nmodes = \"modes.csv\"\nshapes = \"shapes.csv\"\n\
         front_pivot = 1201\nrear_pivot = 1207\ncentre = 1204\n",
    );
    let loaded = load(&cfg).unwrap();
    let v = loaded.vehicle().unwrap();
    let railvib::model::vehicle::BodyModel::Fe(body) = &v.body else {
        panic!("the body is not the FE modal data");
    };
    assert_eq!(body.dropped, ["1", "2", "4", "5", "7"]);
    assert_eq!(body.modes(), n);
    assert!((body.mass / 44_000.0 - 1.0).abs() < 1e-12, "{}", body.mass);
    // The reader undid the rotation, the modal masses and the order: the kept shapes are the
    // exported mass-normalised ones (the first three rows of the export are the three points),
    // to a few rounding errors of the scaling and the rotation.
    let scale = (0..3)
        .flat_map(|p| points[p].2.iter())
        .fold(0.0f64, |m, v| m.max(v.abs()));
    for (p, point) in points.iter().take(3).enumerate() {
        for (j, want) in point.2.iter().enumerate() {
            let d = (body.shapes[(p, j)] - want).abs();
            assert!(d <= 1e-14 * scale, "point {p} mode {j}: {d:e}");
        }
    }
    for (got, f) in body.omega.iter().zip(&hz).skip(2) {
        assert_eq!(*got, 2.0 * std::f64::consts::PI * f);
    }
    // So the vehicle is the same: its natural frequencies agree to rounding. The dense
    // eigensolver's error in ω² is of order ε·ω²_max (ω_max ≈ 6.8e4 rad/s, the spring blocks),
    // up to 2e-8 of the lowest elastic ω² (27.6 rad²/s²); 1e-9 in ω leaves room for that and
    // still catches a wrong mass or stiffness. (The curve itself is compared in
    // `exported_body_modes_give_the_same_curve`.)
    let modes = |l: &Loaded| {
        let j = l.job();
        railvib::modes::modal::ModalBasis::new(&j.model.system, j.hb.modes).unwrap()
    };
    let (m0, m1) = (modes(&reference), modes(&loaded));
    for (a, b) in m0.omega.iter().zip(&m1.omega).skip(m0.rigid) {
        assert!((a / b - 1.0).abs() < 1e-9, "{a} against {b}");
    }
    let c3 = reference.vehicle().unwrap().derived.omega_c3;
    assert!((v.derived.omega_c3 / c3 - 1.0).abs() < 1e-9);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Each bad input names the file and the key; nothing is built.
#[test]
fn bad_modal_data_names_the_file_and_the_key() {
    let dir = scratch("bad");
    let cfg = exported(&dir);
    let modes = std::fs::read_to_string(dir.join("carbody_modes.csv")).unwrap();
    let shapes = std::fs::read_to_string(dir.join("carbody_shapes.csv")).unwrap();
    let fail = |modes_text: &str, shapes_text: &str, extra: &str, key: &str, words: &[&str]| {
        write(&dir, "carbody_modes.csv", modes_text);
        write(&dir, "carbody_shapes.csv", shapes_text);
        write(&dir, "vehicle.toml", &format!("{CONFIG}{extra}"));
        let e = load(&cfg)
            .err()
            .unwrap_or_else(|| panic!("accepted: {words:?}"));
        let text = e.to_string();
        assert_eq!(e.key, key, "{text}");
        assert!(text.contains("vehicle.toml"), "{text}");
        for w in words {
            assert!(text.contains(w), "{text} lacks {w:?}");
        }
    };
    // A shapes file whose mode columns disagree with the modes file.
    let mut cols = shapes.clone();
    cols = cols.replacen(",mode_3,", ",mode_33,", 1);
    fail(
        &modes,
        &cols,
        "",
        "vehicle.body.modal_data.shapes",
        &["carbody_shapes.csv", "mode_3"],
    );
    let dropped_col: String = shapes
        .lines()
        .map(|l| {
            let mut f: Vec<&str> = l.split(',').collect();
            f.pop();
            f.join(",") + "\n"
        })
        .collect();
    fail(
        &modes,
        &dropped_col,
        "",
        "vehicle.body.modal_data.shapes",
        &["do not match"],
    );
    // A node that is not there; a pivot whose station is off.
    fail(
        &modes,
        &shapes,
        "front_pivot = \"P1\"\n",
        "vehicle.body.modal_data.front_pivot",
        &["\"P1\""],
    );
    let moved = shapes.replacen("front_pivot,3.6999999999999993", "front_pivot,4.2", 1);
    assert_ne!(moved, shapes);
    fail(
        &modes,
        &moved,
        "",
        "vehicle.body.modal_data.front_pivot",
        &["x_m = 4.2", "3.7 m"],
    );
    // Not a number; a negative elastic frequency; a repeated mode; a non-positive modal mass.
    let line3 = modes.lines().nth(3).unwrap().to_string();
    let nan = modes.replacen(&line3, "3,ten,1", 1);
    assert_ne!(nan, modes);
    fail(
        &nan,
        &shapes,
        "",
        "vehicle.body.modal_data.modes",
        &["line 4", "frequency_hz", "\"ten\""],
    );
    fail(
        &modes.replacen(&line3, "3,-10.0,1", 1),
        &shapes,
        "",
        "vehicle.body.modal_data.modes",
        &["negative"],
    );
    fail(
        &modes.replacen("\n3,", "\n2,", 1),
        &shapes,
        "",
        "vehicle.body.modal_data.modes",
        &["listed twice"],
    );
    fail(
        &modes.replacen(&line3, "3,10.0,0", 1),
        &shapes,
        "",
        "vehicle.body.modal_data.modes",
        &["modal_mass_kg", "> 0"],
    );
    // A third rigid mode that moves the pivots.
    fail(
        &modes.replacen(&line3, "3,0.0,1", 1),
        &shapes,
        "",
        "vehicle.body.modal_data.modes",
        &["3 rigid mode(s)", "exactly two"],
    );
    // The bounce mode's mass against body.mass.
    let body = |keys: &str| format!("[vehicle.body]\n{keys}\n{CONFIG}");
    write(&dir, "carbody_modes.csv", &modes);
    write(&dir, "carbody_shapes.csv", &shapes);
    write(&dir, "vehicle.toml", &body("mass = 40000.0"));
    let e = load(&cfg).expect_err("a mass mismatch is refused");
    assert_eq!(e.key, "vehicle.body.mass", "{e}");
    assert!(e.to_string().contains("set body.mass = 44000"), "{e}");
    // Both ways of giving the body's modes.
    write(
        &dir,
        "vehicle.toml",
        &body("bending_frequencies = [10.0, 27.6, 54.0]"),
    );
    let e = load(&cfg).expect_err("two descriptions of the body are refused");
    assert_eq!(e.key, "vehicle.body.modal_data", "{e}");
    assert!(e.to_string().contains("bending_frequencies"), "{e}");
    // A missing file.
    write(
        &dir,
        "vehicle.toml",
        &CONFIG.replace("carbody_modes.csv", "absent.csv"),
    );
    let e = load(&cfg).expect_err("a missing file is refused");
    assert_eq!(e.key, "vehicle.body.modal_data.modes", "{e}");
    assert!(e.to_string().contains("absent.csv"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}
