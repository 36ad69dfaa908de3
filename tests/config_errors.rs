//! Every kind of configuration error carries its values (the value given, the range or the set
//! allowed, the counts), and its text names the file, the key and what is allowed.

use railvib::config::{load, load_str, ConfigError, ConfigProblem, MatrixFileError, OverrideError};
use railvib::continuation::SettingsProblem;
use railvib::limits::ReadError;
use railvib::structure::mtx::{MtxError, MtxProblem};
use std::path::{Path, PathBuf};

/// The one-DOF Duffing structure of `examples/duffing.toml`, with `section` text in place of
/// its `[[output]]` and `extra` appended before `[continuation]`.
fn duffing_with(output: &str, extra: &str, continuation: &str) -> String {
    format!(
        "[system]\nmass = [[1.0]]\nstiffness = [[1.0]]\ndamping = [[0.05]]\n\
         [[force]]\ndof = 0\namplitude = 0.18\n\
         [[nonlinear]]\nkind = \"cubic\"\ndofs = [0]\ncoefficient = 0.1\n\
         {output}\n{extra}\n\
         [continuation]\nomega_start = 0.5\nomega_end = 1.6\n{continuation}"
    )
}

const OUTPUT: &str = "[[output]]\nname = \"q\"\ndof = 0\n";

fn duffing(extra: &str) -> String {
    duffing_with(OUTPUT, extra, "")
}

fn err_in(text: &str, base: &Path) -> ConfigError {
    match load_str(text, "test.toml", base) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e,
    }
}

fn err(text: &str) -> ConfigError {
    err_in(text, Path::new(""))
}

/// The error's text starts with the file and the key.
fn names(e: &ConfigError, key: &str) {
    assert_eq!(e.key, key, "{e}");
    assert!(
        e.to_string()
            .starts_with(&format!("test.toml: key `{key}`: ")),
        "{e}"
    );
}

/// A fresh directory for the files of one test.
fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "railvib-config-errors-{name}-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A file that is not there, a directory and a file that is not UTF-8 are read errors of
/// their kinds, naming the file.
#[test]
fn read_errors_name_the_file_and_the_cause() {
    let d = dir("read");
    let missing = d.join("missing.toml");
    let e = load(Some(&missing), &[]).unwrap_err();
    assert!(
        matches!(
            &*e.problem,
            ConfigProblem::Read {
                source: ReadError::Io {
                    kind: std::io::ErrorKind::NotFound,
                    ..
                }
            }
        ),
        "{e:?}"
    );
    assert!(
        e.to_string()
            .starts_with(&format!("{}: cannot read the file: ", missing.display())),
        "{e}"
    );
    let e = load(Some(&d), &[]).unwrap_err();
    assert_eq!(
        *e.problem,
        ConfigProblem::Read {
            source: ReadError::Directory
        }
    );
    assert!(
        e.to_string()
            .ends_with("cannot read the file: it is a directory, not a file"),
        "{e}"
    );
    let latin1 = d.join("latin1.toml");
    std::fs::write(&latin1, b"# caf\xe9\n").unwrap();
    let e = load(Some(&latin1), &[]).unwrap_err();
    assert_eq!(
        *e.problem,
        ConfigProblem::Read {
            source: ReadError::NotUtf8 { valid_up_to: 5 }
        }
    );
    assert!(
        e.to_string()
            .contains("not UTF-8 text: the byte at offset 5"),
        "{e}"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

/// TOML syntax errors keep the parser's error (line and column); layout errors keep the
/// deserialiser's, which names the unknown key.
#[test]
fn parse_and_layout_errors_keep_the_toml_error() {
    let e = err("[system\nmass = 1");
    assert!(matches!(&*e.problem, ConfigProblem::Parse { .. }), "{e:?}");
    assert!(
        e.to_string().starts_with("test.toml: invalid TOML: "),
        "{e}"
    );
    assert!(e.to_string().contains("line 1"), "{e}");
    let e = err(&duffing("[modal]\nmodez = 3\n"));
    assert!(matches!(&*e.problem, ConfigProblem::Layout { .. }), "{e:?}");
    assert!(e.to_string().contains("unknown field `modez`"), "{e}");
    // A vehicle's `[continuation]` is read from a table: the key is `continuation`.
    let e = err("preset = \"paper\"\n[continuation]\nomega_norm_start = 0.9\nomega_norm_end = 1.1\nstpe = 0.1\n");
    assert!(matches!(&*e.problem, ConfigProblem::Layout { .. }), "{e:?}");
    names(&e, "continuation");
    assert!(e.to_string().contains("stpe"), "{e}");
}

/// Each malformed override says what is wrong with its path or value.
#[test]
fn override_errors_say_what_the_path_or_value_lacks() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/duffing.toml");
    let file = path.display().to_string();
    let over = |o: &str| {
        let e = load(Some(&path), &[o.to_string()]).unwrap_err();
        assert_eq!(e.file, file);
        match &*e.problem {
            ConfigProblem::Override(o) => (e.key.clone(), o.clone(), e.to_string()),
            p => panic!("not an override error: {p:?}"),
        }
    };
    let (_, o, _) = over("harmonic_balance.harmonics");
    assert_eq!(o, OverrideError::NoEquals);
    let (key, o, text) = over("system.mass=[[1.0, 2.0]");
    assert_eq!(key, "system.mass");
    assert!(
        matches!(&o, OverrideError::InvalidValue { value, .. } if value == "[[1.0, 2.0]"),
        "{o:?}"
    );
    assert!(
        text.contains("the value `[[1.0, 2.0]` is not valid TOML: "),
        "{text}"
    );
    let (_, o, _) = over("continuation..step=0.1");
    assert_eq!(o, OverrideError::EmptySegment);
    let (key, o, text) = over("force.first.amplitude=1");
    assert_eq!(key, "force.first.amplitude");
    assert_eq!(
        o,
        OverrideError::NotAnIndex {
            segment: "first".into(),
            parent: "force".into()
        }
    );
    assert!(
        text.ends_with("`first` must be an index into the array `force`"),
        "{text}"
    );
    let (_, o, text) = over("force.3.amplitude=1");
    assert_eq!(
        o,
        OverrideError::IndexOutOfRange {
            index: 3,
            parent: "force".into(),
            len: 1
        }
    );
    assert!(
        text.ends_with("index 3 is out of range: `force` has 1 entries"),
        "{text}"
    );
    let (_, o, text) = over("continuation.omega_start.size=1");
    assert_eq!(
        o,
        OverrideError::NotATable {
            parent: "omega_start".into()
        }
    );
    assert!(
        text.ends_with("`omega_start` is a value, not a table"),
        "{text}"
    );
}

/// The numeric checks of the loads, the elements and `[modal]` carry the value and the
/// bound.
#[test]
fn numeric_checks_carry_the_value_and_the_bound() {
    let e = err(&duffing("").replace("amplitude = 0.18\n", "amplitude = 0.18\nharmonic = -1\n"));
    names(&e, "force[0].harmonic");
    assert_eq!(
        *e.problem,
        ConfigProblem::TooSmall {
            value: -1,
            min: 0,
            why: "0 is a constant force"
        }
    );
    assert!(
        e.to_string()
            .ends_with("must be at least 0 (0 is a constant force), got -1"),
        "{e}"
    );
    let e = err(&duffing("[modal]\nmodes = 0\n"));
    names(&e, "modal.modes");
    assert_eq!(
        *e.problem,
        ConfigProblem::TooSmall {
            value: 0,
            min: 1,
            why: ""
        }
    );
    assert!(e.to_string().ends_with("must be at least 1, got 0"), "{e}");
    let e = err(&duffing("[modal]\ncutoff = -2.0\n"));
    names(&e, "modal.cutoff");
    assert_eq!(
        *e.problem,
        ConfigProblem::NotPositive {
            value: -2.0,
            quantity: "frequency",
            unit: "rad/s"
        }
    );
    assert!(
        e.to_string()
            .ends_with("must be a finite frequency > 0 rad/s, got -2"),
        "{e}"
    );
    let stop = |extra: &str| {
        duffing("").replace(
            "kind = \"cubic\"\ndofs = [0]\ncoefficient = 0.1\n",
            &format!("kind = \"stop\"\ndofs = [0]\nstiffness = 10.0\n{extra}"),
        )
    };
    let e = err(&stop("gap = -0.5\n"));
    names(&e, "nonlinear[0].gap");
    assert_eq!(
        *e.problem,
        ConfigProblem::Negative {
            value: -0.5,
            unit: "m"
        }
    );
    assert!(e.to_string().ends_with("must be ≥ 0 m, got -0.5"), "{e}");
    let e = err(&stop(""));
    names(&e, "nonlinear[0].gap");
    assert_eq!(
        *e.problem,
        ConfigProblem::MissingForKind {
            kind: "stop".into(),
            hint: ""
        }
    );
    assert!(
        e.to_string().ends_with("is required for kind = \"stop\""),
        "{e}"
    );
    let e = err(&stop("gap = 0.1\ncoefficient = 1.0\n"));
    names(&e, "nonlinear[0].coefficient");
    assert_eq!(
        *e.problem,
        ConfigProblem::UnusedForKind {
            kind: "stop".into()
        }
    );
    let poly = |c: &str| {
        duffing("").replace(
            "kind = \"cubic\"\ndofs = [0]\ncoefficient = 0.1\n",
            &format!("kind = \"polynomial\"\ndofs = [0]\n{c}"),
        )
    };
    let e = err(&poly(""));
    names(&e, "nonlinear[0].coefficients");
    assert!(
        e.to_string()
            .ends_with("is required for kind = \"polynomial\" (f = Σ c_p q^p, p = 1, 2, …)"),
        "{e}"
    );
    let e = err(&poly(&format!(
        "coefficients = [{}]\n",
        ["0.1"; 13].join(", ")
    )));
    names(&e, "nonlinear[0].coefficients");
    assert_eq!(
        *e.problem,
        ConfigProblem::EntryCount {
            got: 13,
            min: 1,
            max: 12
        }
    );
    assert!(
        e.to_string().ends_with("must have 1 to 12 entries, got 13"),
        "{e}"
    );
}

/// Names outside their set list the set.
#[test]
fn unknown_names_list_what_is_allowed() {
    let e = err(&duffing("").replace("kind = \"cubic\"", "kind = \"cubik\""));
    names(&e, "nonlinear[0].kind");
    assert_eq!(
        *e.problem,
        ConfigProblem::UnknownName {
            what: "kind",
            given: "cubik".into(),
            allowed: [
                "cubic",
                "polynomial",
                "viscous",
                "cubic_damper",
                "stop",
                "tanh_dry_friction",
                "unilateral_spring",
                "hydraulic_damper",
                "elastic_dry_friction"
            ]
            .map(String::from)
            .to_vec()
        }
    );
    assert!(
        e.to_string().ends_with(
            "unknown kind `cubik`; allowed: cubic, polynomial, viscous, cubic_damper, stop, \
             tanh_dry_friction, unilateral_spring, hydraulic_damper, elastic_dry_friction"
        ),
        "{e}"
    );
    let e = err("preset = \"crh9\"\n");
    names(&e, "preset");
    assert!(
        matches!(&*e.problem, ConfigProblem::UnknownName { what: "preset", given, allowed }
            if given == "crh9" && allowed.iter().any(|a| a == "crh3") && allowed.iter().any(|a| a == "paper")),
        "{e:?}"
    );
    assert!(
        e.to_string()
            .ends_with("unknown preset `crh9`; allowed: crh3, paper"),
        "{e}"
    );
    let e = err("preset = 3\n");
    names(&e, "preset");
    assert_eq!(
        *e.problem,
        ConfigProblem::WrongType {
            expected: "a string such as \"paper\"",
            got: "3".into()
        }
    );
    let e = err(
        "preset = \"paper\"\n[continuation]\nomega_norm_start = \"low\"\nomega_norm_end = 1.1\n",
    );
    names(&e, "continuation.omega_norm_start");
    assert!(
        matches!(&*e.problem, ConfigProblem::WrongType { expected: "a number (ω/ω_c3)", got } if got == "\"low\""),
        "{e:?}"
    );
}

/// Keys that exclude each other, and pairs of which one is required.
#[test]
fn exclusive_and_missing_keys_name_both() {
    let e = err(&duffing("").replace(
        "damping = [[0.05]]",
        "damping = [[0.05]]\nmodal_damping = 0.02",
    ));
    names(&e, "system.modal_damping");
    assert_eq!(
        *e.problem,
        ConfigProblem::Exclusive {
            one: "damping (a matrix)",
            other: "modal_damping (ratios)"
        }
    );
    assert!(
        e.to_string()
            .ends_with("give either damping (a matrix) or modal_damping (ratios), not both"),
        "{e}"
    );
    let e = err(&duffing("[modal]\nmodes = 1\ncutoff = 3.0\n"));
    names(&e, "modal.cutoff");
    assert_eq!(
        *e.problem,
        ConfigProblem::Exclusive {
            one: "modes",
            other: "cutoff"
        }
    );
    let e = err(&duffing_with(
        "[[output]]\nname = \"q\"\ndof = 0\ndofs = [0]\n",
        "",
        "",
    ));
    names(&e, "output[0].dof");
    assert!(
        matches!(*e.problem, ConfigProblem::Exclusive { .. }),
        "{e:?}"
    );
    let e = err(&duffing_with("[[output]]\nname = \"q\"\n", "", ""));
    names(&e, "output[0].dof");
    assert_eq!(
        *e.problem,
        ConfigProblem::NeitherGiven {
            one: "dof = i",
            other: "dofs = [i, …]"
        }
    );
    assert!(
        e.to_string()
            .ends_with("give exactly one of dof = i or dofs = [i, …]; neither is given"),
        "{e}"
    );
    let e = err("preset = \"paper\"\n[continuation]\nomega_norm_start = 0.9\nomega_start = 50.0\nomega_norm_end = 1.1\n");
    names(&e, "continuation.omega_norm_start");
    assert_eq!(
        *e.problem,
        ConfigProblem::Exclusive {
            one: "omega_norm_start (ω/ω_c3)",
            other: "omega_start (rad/s)"
        }
    );
}

/// The weighted sums of elements and outputs: counts, repeated DOFs, zero weights.
#[test]
fn weighted_sums_carry_their_counts() {
    let two_dof = |nonlinear: &str, output: &str| {
        format!(
            "[system]\nmass = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]\n\
             stiffness = [[2.0, -1.0, 0.0], [-1.0, 2.0, -1.0], [0.0, -1.0, 2.0]]\n\
             modal_damping = 0.02\n\
             [[force]]\ndof = 0\namplitude = 0.1\n\
             [[nonlinear]]\nkind = \"cubic\"\ncoefficient = 0.1\n{nonlinear}\n{output}\n\
             [continuation]\nomega_start = 0.5\nomega_end = 1.6\n"
        )
    };
    let e = err(&two_dof("dofs = []\n", OUTPUT));
    names(&e, "nonlinear[0].dofs");
    assert_eq!(*e.problem, ConfigProblem::NoDofs);
    let e = err(&two_dof("dofs = [0, 1]\nweights = [1.0]\n", OUTPUT));
    names(&e, "nonlinear[0].weights");
    assert_eq!(
        *e.problem,
        ConfigProblem::LengthMismatch {
            expected: 2,
            got: 1
        }
    );
    assert!(
        e.to_string().ends_with("has 1 entries but dofs has 2"),
        "{e}"
    );
    let e = err(&two_dof("dofs = [0, 1, 2]\n", OUTPUT));
    names(&e, "nonlinear[0].weights");
    assert_eq!(*e.problem, ConfigProblem::WeightsRequired { dofs: 3 });
    let e = err(&two_dof("dofs = [1, 1]\n", OUTPUT));
    names(&e, "nonlinear[0].dofs");
    assert_eq!(*e.problem, ConfigProblem::DuplicateDof { dof: 1 });
    let e = err(&two_dof("dofs = [0, 1]\nweights = [0.0, 0.0]\n", OUTPUT));
    names(&e, "nonlinear[0].dofs");
    assert_eq!(*e.problem, ConfigProblem::ZeroWeights { what: "element" });
    assert!(e.to_string().contains("the element acts on q = 0"), "{e}");
    let e = err(&two_dof(
        "dofs = [0]\n",
        "[[output]]\nname = \"q\"\ndof = 0\nweights = [2.0]\n",
    ));
    names(&e, "output[0].weights");
    assert_eq!(*e.problem, ConfigProblem::WeightsWithSingleDof);
    let e = err(&two_dof(
        "dofs = [0]\n",
        "[[output]]\nname = \"q\"\ndofs = []\n",
    ));
    names(&e, "output[0].dofs");
    assert_eq!(*e.problem, ConfigProblem::NoDofs);
    let e = err(&two_dof(
        "dofs = [0]\n",
        "[[output]]\nname = \"q\"\ndofs = [0, 2]\nweights = [1.0, 2.0, 3.0]\n",
    ));
    names(&e, "output[0].weights");
    assert_eq!(
        *e.problem,
        ConfigProblem::LengthMismatch {
            expected: 2,
            got: 3
        }
    );
}

/// Outputs: at least one, valid and distinct names.
#[test]
fn outputs_need_valid_distinct_names() {
    let e = err(&duffing_with("", "", ""));
    names(&e, "output");
    assert_eq!(*e.problem, ConfigProblem::NoOutputs);
    assert!(
        e.to_string()
            .contains("at least one [[output]] is required"),
        "{e}"
    );
    let e = err(&duffing_with(
        "[[output]]\nname = \"q 1\"\ndof = 0\n",
        "",
        "",
    ));
    names(&e, "output[0].name");
    assert_eq!(
        *e.problem,
        ConfigProblem::InvalidName { name: "q 1".into() }
    );
    let e = err(&duffing_with(&format!("{OUTPUT}{OUTPUT}"), "", ""));
    names(&e, "output[1].name");
    assert_eq!(
        *e.problem,
        ConfigProblem::DuplicateName { name: "q".into() }
    );
    assert!(e.to_string().ends_with("`q` is used by two outputs"), "{e}");
}

/// Counts against the structure and the balance: per-mode ratios, the harmonics a load
/// needs, the harmonics a vehicle's excitation needs.
#[test]
fn counts_against_the_structure_and_the_balance() {
    let e = err(&duffing("").replace("damping = [[0.05]]", "modal_damping = [0.02, 0.03]"));
    names(&e, "system.modal_damping");
    assert_eq!(*e.problem, ConfigProblem::RatioCount { given: 2, modes: 1 });
    assert!(
        e.to_string()
            .contains("lists 2 ratios but the system has 1 modes"),
        "{e}"
    );
    let e = err(&duffing("[harmonic_balance]\nharmonics = 2\n")
        .replace("amplitude = 0.18\n", "amplitude = 0.18\nharmonic = 3\n"));
    names(&e, "harmonic_balance.harmonics");
    assert_eq!(
        *e.problem,
        ConfigProblem::HarmonicsBelowLoad {
            harmonics: 2,
            load: "force[0]".into(),
            harmonic: 3
        }
    );
    assert!(
        e.to_string().ends_with(
            "is 2, but load 'force[0]' acts at harmonic 3; raise harmonics to at least 3"
        ),
        "{e}"
    );
    let e = err(
        "preset = \"crh3\"\n[harmonic_balance]\nharmonics = 5\n[vehicle.excitation]\nkind = \"track\"\n\
         harmonics = [{order = 1, amplitude = 1.0}, {order = 7, amplitude = 0.1}]\n",
    );
    names(&e, "harmonic_balance.harmonics");
    assert!(
        matches!(&*e.problem, ConfigProblem::HarmonicsBelowExcitation { harmonics: 5, highest: 7, source_key } if source_key.contains("harmonics[1].order")),
        "{e:?}"
    );
    assert!(
        e.to_string()
            .contains("allowed: harmonics ≥ 7 (≥ 9 leaves room above it)"),
        "{e}"
    );
}

/// Matrix files: unreadable, a token that is not a number, empty, ragged, too large for a
/// dense solve.
#[test]
fn matrix_file_errors_name_the_file_and_the_line() {
    let d = dir("matrix");
    let with = |mass: &str| duffing("").replace("mass = [[1.0]]", &format!("mass = \"{mass}\""));
    let e = err_in(&with("none.txt"), &d);
    names(&e, "system.mass");
    assert!(
        matches!(&*e.problem, ConfigProblem::MatrixFile(MatrixFileError::Read { path, source: ReadError::Io { .. } }) if path.ends_with("none.txt")),
        "{e:?}"
    );
    std::fs::write(d.join("bad.txt"), "1.0\n# comment\n2.0 x\n").unwrap();
    let e = err_in(&with("bad.txt"), &d);
    names(&e, "system.mass");
    assert!(
        matches!(&*e.problem, ConfigProblem::MatrixFile(MatrixFileError::NotANumber { line: 3, token, .. }) if token == "x"),
        "{e:?}"
    );
    assert!(
        e.to_string()
            .ends_with("bad.txt: line 3: `x` is not a number"),
        "{e}"
    );
    std::fs::write(d.join("empty.txt"), "# nothing\n").unwrap();
    let e = err_in(&with("empty.txt"), &d);
    assert_eq!(*e.problem, ConfigProblem::EmptyMatrix);
    let e = err(&duffing("").replace("mass = [[1.0]]", "mass = [[1.0, 0.0], [0.0]]"));
    names(&e, "system.mass");
    assert_eq!(
        *e.problem,
        ConfigProblem::RaggedMatrix {
            rows: 2,
            row: 1,
            entries: 1
        }
    );
    assert!(
        e.to_string()
            .ends_with("the matrix must be square: it has 2 rows but row 1 has 1 entries"),
        "{e}"
    );
    // One more row than the dense bound: refused before the rows are checked.
    let n = railvib::limits::max_dense_dofs() + 1;
    std::fs::write(d.join("big.txt"), "1\n".repeat(n)).unwrap();
    let e = err_in(&with("big.txt"), &d);
    names(&e, "system.mass");
    assert!(
        matches!(&*e.problem, ConfigProblem::TooLarge(railvib::limits::LimitError::DenseDofs { dofs, max, .. }) if *dofs == n && *max == n - 1),
        "{e:?}"
    );
    assert!(
        e.to_string().contains(&format!(
            "the matrix has {n} DOFs, but the dense modal solve of more than {} DOFs",
            n - 1
        )),
        "{e}"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

const MTX_HEADER: &str = "%%MatrixMarket matrix coordinate real general\n";

/// Matrix Market structures: unreadable or malformed files, sizes that differ, and a structural error found in a file's matrix, which names that file.
#[test]
fn matrix_market_errors_name_the_file() {
    let d = dir("mtx");
    let sparse = |k: &str, m: &str| {
        format!(
            "[system]\nmass = \"{m}\"\nstiffness = \"{k}\"\nmodal_damping = 0.02\n\
             [[force]]\ndof = 0\namplitude = 0.1\n{OUTPUT}\n\
             [continuation]\nomega_start = 0.5\nomega_end = 1.6\n"
        )
    };
    std::fs::write(
        d.join("m2.mtx"),
        format!("{MTX_HEADER}2 2 2\n1 1 1.0\n2 2 1.0\n"),
    )
    .unwrap();
    let e = err_in(&sparse("none.mtx", "m2.mtx"), &d);
    names(&e, "system.stiffness");
    assert!(
        matches!(&*e.problem, ConfigProblem::Mtx(MtxError::Read { path, .. }) if path.ends_with("none.mtx")),
        "{e:?}"
    );
    assert!(
        e.to_string().contains("cannot read Matrix Market file"),
        "{e}"
    );
    std::fs::write(
        d.join("bad.mtx"),
        "%%MatrixMarket matrix array real general\n2 2\n",
    )
    .unwrap();
    let e = err_in(&sparse("bad.mtx", "m2.mtx"), &d);
    assert!(
        matches!(
            &*e.problem,
            ConfigProblem::Mtx(MtxError::Format {
                path,
                problem: MtxProblem::Unsupported { part: "format", given, .. },
            }) if path.ends_with("bad.mtx") && given == "array"
        ),
        "{e:?}"
    );
    std::fs::write(
        d.join("k3.mtx"),
        format!("{MTX_HEADER}3 3 3\n1 1 2.0\n2 2 2.0\n3 3 2.0\n"),
    )
    .unwrap();
    let e = err_in(&sparse("k3.mtx", "m2.mtx"), &d);
    names(&e, "system.mass");
    assert!(
        matches!(
            &*e.problem,
            ConfigProblem::SizeMismatch {
                matrix: "mass",
                rows: 2,
                cols: 2,
                dofs: 3,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(e.to_string().contains("the mass matrix ("), "{e}");
    assert!(
        e.to_string()
            .contains("k3.mtx) is 3×3: the matrices must all have the same size"),
        "{e}"
    );
    // A general (not symmetric) stiffness: the structure's check, prefixed by the file.
    std::fs::write(
        d.join("kn.mtx"),
        format!("{MTX_HEADER}2 2 3\n1 1 2.0\n1 2 -1.0\n2 2 2.0\n"),
    )
    .unwrap();
    let e = err_in(&sparse("kn.mtx", "m2.mtx"), &d);
    names(&e, "system.stiffness");
    assert!(
        matches!(&*e.problem, ConfigProblem::SystemInFile { matrix_file, source: railvib::structure::system::SystemError::NotSymmetric { .. } } if matrix_file.ends_with("kn.mtx")),
        "{e:?}"
    );
    assert!(
        e.to_string()
            .contains("kn.mtx: stiffness matrix is not symmetric"),
        "{e}"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

/// Each `[continuation]` check carries its value and its bound, under its key.
#[test]
fn continuation_settings_carry_the_value_and_the_bound() {
    let check = |extra: &str, key: &str, want: SettingsProblem, text: &str| {
        // A range replaces the file's; any other key is added to it.
        let e = err(&if extra.starts_with("omega") {
            duffing_with(OUTPUT, "", "").replace("omega_start = 0.5\nomega_end = 1.6\n", extra)
        } else {
            duffing_with(OUTPUT, "", extra)
        });
        names(&e, key);
        assert_eq!(*e.problem, ConfigProblem::Continuation(want), "{e}");
        assert!(e.to_string().ends_with(text), "{e}");
    };
    check(
        "omega_start = -1.0\nomega_end = 1.6\n",
        "continuation.omega_start",
        SettingsProblem::FrequencyNotPositive { value: -1.0 },
        "must be a finite frequency > 0 rad/s, got -1",
    );
    check(
        "omega_start = 1.5\nomega_end = 1.5\n",
        "continuation.omega_end",
        SettingsProblem::EmptyRange { value: 1.5 },
        "must differ from omega_start (both are 1.5)",
    );
    check(
        "max_step = 0.0\n",
        "continuation.max_step",
        SettingsProblem::NotPositive { value: 0.0 },
        "must be > 0, got 0",
    );
    check(
        "step = 0.05\n",
        "continuation.step",
        SettingsProblem::AboveBound {
            value: 0.05,
            bound_key: "max_step",
            bound: 0.02,
        },
        "must be ≤ max_step = 0.02, got 0.05",
    );
    check(
        "max_points = 1\n",
        "continuation.max_points",
        SettingsProblem::TooFew { value: 1, min: 2 },
        "must be at least 2, got 1",
    );
    check(
        "target_iterations = 0\n",
        "continuation.target_iterations",
        SettingsProblem::TooFew { value: 0, min: 1 },
        "must be at least 1, got 0",
    );
    check(
        "max_angle = 2.0\n",
        "continuation.max_angle",
        SettingsProblem::MaxAngle { value: 2.0 },
        "must lie in (0, π/2) rad, got 2",
    );
    check(
        "resonance_resolution = 1.5\n",
        "continuation.resonance_resolution",
        SettingsProblem::ResonanceResolution { value: 1.5 },
        "must lie in (0, 1], got 1.5",
    );
    check(
        "[continuation.newton]\nmax_iterations = 500\n",
        "continuation.newton.max_iterations",
        SettingsProblem::NewtonIterations {
            value: 500,
            max: 100,
        },
        "so more only repeat a stalled iteration",
    );
    check(
        "[continuation.newton]\ntolerance = 0.5\n",
        "continuation.newton.tolerance",
        SettingsProblem::NewtonTolerance {
            value: 0.5,
            min: 1e-15,
            max: 1e-2,
        },
        "is about 1e-15 of that",
    );
}

/// A vehicle parameter error keeps the vehicle's typed error under the dotted key.
#[test]
fn vehicle_errors_name_the_vehicle_key() {
    let e = err("preset = \"crh3\"\n[vehicle.body]\nmass = -1.0\n");
    names(&e, "vehicle.body.mass");
    assert!(
        matches!(&*e.problem, ConfigProblem::Vehicle(v) if v.key == "body.mass"),
        "{e:?}"
    );
    assert!(
        e.to_string()
            .ends_with("must be a finite value > 0 kg, got -1"),
        "{e}"
    );
}

/// A model that loads but cannot be turned into a harmonic-balance problem: the set-up error
/// names the key to change and keeps the build error.
#[test]
fn setup_errors_keep_the_build_error() {
    let loaded = load_str(&duffing("[modal]\nmodes = 4\n"), "test.toml", Path::new("")).unwrap();
    let job = loaded.job();
    let e = railvib::harmonic::hb::build_condensed(&job.model, &job.hb).unwrap_err();
    let ce = job.setup_error(&e);
    names(&ce, "modal.modes");
    assert_eq!(
        *ce.problem,
        ConfigProblem::Setup(railvib::harmonic::hb::BuildError::Modal(
            railvib::modes::modal::ModalError::TooManyModes {
                requested: 4,
                available: 1
            }
        ))
    );
    assert!(
        ce.to_string()
            .ends_with("4 modes requested, but the system has only 1 DOFs"),
        "{ce}"
    );
}
