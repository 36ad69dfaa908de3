//! The layering of the crate (src/lib.rs, "Data flow"): every top-level module is one stage,
//! and the code of a stage names only the stages above it in [`STAGES`], never a later one.
//!
//! The check reads the source files: a non-comment line of a stage's files that contains
//! `crate::<later stage>` is a violation. Comments and doc comments may name any module.

use std::path::{Path, PathBuf};

/// The stages in dependency order: each may use those before it. `linalg` and `limits` are
/// single files (the dense kernels and the bounds on work, used by every stage), the others
/// folders. `test_models` (models shared by the tests) is no stage and is not listed.
const STAGES: &[&str] = &[
    "limits",
    "linalg",
    "structure",
    "modes",
    "model",
    "condense",
    "harmonic",
    "continuation",
    "analysis",
    "reference",
    "config",
    "jobs",
    "output",
    "commands",
];

/// Top-level modules of src/lib.rs that are not stages.
const NOT_STAGES: &[&str] = &["test_models"];

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

/// Every `.rs` file under `dir`, recursively.
fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let path = entry.expect("a directory entry").path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|x| x == "rs") {
            out.push(path);
        }
    }
}

/// The source files of a stage: `src/<stage>.rs`, or every file under `src/<stage>/`.
fn stage_files(stage: &str) -> Vec<PathBuf> {
    let file = src().join(format!("{stage}.rs"));
    if file.is_file() {
        return vec![file];
    }
    let dir = src().join(stage);
    assert!(
        dir.is_dir(),
        "stage `{stage}`: neither src/{stage}.rs nor src/{stage}/ exists"
    );
    let mut files = Vec::new();
    rust_files(&dir, &mut files);
    files.sort();
    files
}

/// Whether `line` contains the path `crate::<module>` (followed by `::`, `;`, `,`, `}` or
/// any other character that cannot continue an identifier).
fn names_module(line: &str, module: &str) -> bool {
    let needle = format!("crate::{module}");
    line.match_indices(&needle).any(|(i, _)| {
        let before_ok = i == 0 || {
            let c = line[..i].chars().next_back().expect("a character before");
            !(c.is_alphanumeric() || c == '_' || c == '$')
        };
        let after = line[i + needle.len()..].chars().next();
        let after_ok = !after.is_some_and(|c| c.is_alphanumeric() || c == '_');
        before_ok && after_ok
    })
}

/// The violations in the text of one file of stage `index`: `(line number, later stage, line)`.
fn violations(text: &str, index: usize) -> Vec<(usize, &'static str, String)> {
    let mut found = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let code = line.trim_start();
        if code.starts_with("//") {
            continue;
        }
        // A trailing comment is no dependency either.
        let code = code.split(" //").next().unwrap_or("");
        for later in &STAGES[index + 1..] {
            if names_module(code, later) {
                found.push((n + 1, *later, line.trim().to_string()));
            }
        }
    }
    found
}

#[test]
fn every_top_level_module_is_a_stage() {
    let lib = std::fs::read_to_string(src().join("lib.rs")).expect("src/lib.rs");
    let modules: Vec<&str> = lib
        .lines()
        .filter_map(|l| l.trim().strip_prefix("pub mod "))
        .map(|l| l.trim_end_matches(';'))
        .collect();
    assert!(modules.len() >= STAGES.len(), "lib.rs declares {modules:?}");
    for m in &modules {
        assert!(
            STAGES.contains(m) || NOT_STAGES.contains(m),
            "src/lib.rs declares `{m}`, which is in no stage of tests/layering.rs"
        );
    }
    for s in STAGES {
        assert!(
            modules.contains(s),
            "stage `{s}` is not a module of src/lib.rs"
        );
    }
}

#[test]
fn no_stage_uses_a_later_one() {
    let mut report = Vec::new();
    for (index, stage) in STAGES.iter().enumerate() {
        for file in stage_files(stage) {
            let text = std::fs::read_to_string(&file).expect("a source file");
            for (line, later, code) in violations(&text, index) {
                report.push(format!(
                    "{}:{line}: stage `{stage}` uses the later stage `{later}`: {code}",
                    file.strip_prefix(src()).unwrap_or(&file).display()
                ));
            }
        }
    }
    assert!(report.is_empty(), "{}", report.join("\n"));
}

#[test]
fn the_check_finds_a_use_of_a_later_stage() {
    let structure = STAGES.iter().position(|s| *s == "structure").unwrap();
    let text = "//! A doc may name crate::jobs.\n\
                use crate::linalg::lu;\n\
                use crate::jobs::frc::FrcRow;\n\
                let x = crate::output::FileSet::new(); // crate::commands\n\
                use crate::jobsite; // no stage\n";
    let found = violations(text, structure);
    let lines: Vec<(usize, &str)> = found.iter().map(|(n, s, _)| (*n, *s)).collect();
    assert_eq!(lines, [(3, "jobs"), (4, "output")]);
}
