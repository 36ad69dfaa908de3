//! A property-based fuzz of the loader and the library entry points, in process.
//!
//! Each case takes one of the seed configurations (`examples/`, `presets/` and three small
//! systems that exercise every element kind), applies one to four mutations — a number scaled
//! to an extreme, NaN or ±inf, a key deleted, an array entry duplicated, a value of the wrong
//! type, an array emptied, a line of the text duplicated — and runs it through
//! [`railvib::config::load_str`] and [`railvib::jobs::frc::run`]. Every case must end in one of three
//! ways:
//!
//! 1. a typed error (a `ConfigError` from the loader, an `FrcError` from the run);
//! 2. a result whose every number is finite, every point lies in the continuation range, and
//!    every point passes an independent residual check (below);
//! 3. a typed early stop (`Outcome::Failed`) whose points pass the same checks.
//!
//! A panic, a non-finite number, a point outside the range or a point that fails the residual
//! check is a failure; the case prints its seed and the mutated configuration.
//!
//! **Independent residual check.** For a structure of at most [`FULL_CHECK_DOFS`] DOFs whose
//! receptance keeps every mode (or is direct), every point's response of every DOF is rebuilt
//! ([`railvib::harmonic::hb::full_response`]) and put into the full-order harmonic balance
//! (`(K − k²Ω²M + ikΩC) X_k + B F_k − P_k`, NLvib's formulation, from M, C and K directly):
//! its residual must be below [`FULL_RESIDUAL_FACTOR`]·τ of the point's own scale
//! `max_i |K_ii|·‖X‖∞ + ‖P‖∞` (τ the case's Newton tolerance). Otherwise (the truncated
//! vehicle) the condensed residual is re-evaluated on a freshly built problem against
//! [`CONDENSED_RESIDUAL_FACTOR`] times the corrector's own bound
//! `τ(‖x‖∞ + ‖R(0)‖∞) + 64ε(‖J‖∞‖x‖∞ + ‖∂R/∂Ω‖∞Ω)`.
//!
//! **Own bounds.** So that a case cannot run the suite for minutes, the harness caps
//! `continuation.max_points` at [`MAX_POINTS`] (a cap that ends in a typed stop) and only loads
//! (without running) problems of more than [`MAX_UNKNOWNS`] unknowns.
//!
//! The CI subset (`fuzz_ci_subset`, [`CI_CASES`] cases) mutates every key, the Ω range and
//! every continuation setting included (a seed spells each of them out), and runs without
//! stability; the campaign (`cargo test --release -- --ignored fuzz`) also runs the stop seed,
//! computes the stability of a quarter of its cases and runs for `RAILVIB_FUZZ_SECONDS` (600
//! by default).

use proptest::prelude::*;
use proptest::test_runner::{Config as PtConfig, TestCaseError, TestRunner};
use railvib::config;
use railvib::harmonic::hb::{build_condensed, build_full_order, full_response, HbProblem};
use railvib::jobs::frc::{BranchSearch, FrcOptions};
use std::path::Path;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// Cases of the CI subset.
const CI_CASES: u32 = 300;
/// Points per branch the harness allows itself (see the module docs).
const MAX_POINTS: usize = 3000;
/// Unknowns above which a case is only loaded: in the campaign, and in the CI subset, where
/// it keeps the vehicle (88 unknowns, seconds per curve on a loaded machine) to its loader.
const MAX_UNKNOWNS: usize = 160;
const CI_MAX_UNKNOWNS: usize = 60;
/// Largest structure that gets the full-order residual check.
const FULL_CHECK_DOFS: usize = 40;
/// The full-order residual check's tolerance, in units of the corrector's tolerance τ and
/// relative to the point's own scale: the corrector stops at τ of the point's own condensed
/// scale, and the full-order residual is that error times the dynamic stiffness, whose
/// condition grows as 1/(2ξ) near a resonance (up to 1e4 for the seeds' lightest damping
/// ξ = 5e-5 in its scaled form): 1e4·τ (1e-6 at the default τ = 1e-10).
const FULL_RESIDUAL_FACTOR: f64 = 1e4;
/// The condensed residual check's tolerance, in units of τ: the corrector accepts a point when
/// its condensed residual is at most τ·(‖x‖∞ + ‖R(0)‖∞) + 64ε(‖J‖∞‖x‖∞ + ‖∂R/∂Ω‖∞Ω), the check's
/// bound, and the check evaluates the same residual on a freshly built problem; twice that
/// leaves room for nothing else.
const CONDENSED_RESIDUAL_FACTOR: f64 = 2.0;

/// The seed configurations: name, text, and whether the CI subset uses it.
fn seeds() -> Vec<(&'static str, String, bool)> {
    let read = |p: &str| std::fs::read_to_string(Path::new(ROOT).join(p)).unwrap();
    vec![
        ("examples/duffing.toml", read("examples/duffing.toml"), true),
        ("presets/crh3.toml", read("presets/crh3.toml"), true),
        ("presets/paper.toml", read("presets/paper.toml"), true),
        ("chain3.toml", CHAIN3.into(), true),
        ("damped2.toml", DAMPED2.into(), true),
        // Every continuation setting spelt out, so that each is mutated.
        (
            "duffing-settings.toml",
            read("examples/duffing.toml") + SETTINGS,
            true,
        ),
        // The stop element's unmutated run already stops early near the contact: campaign only.
        ("stop2.toml", STOP2.into(), false),
    ]
}

/// Every `[continuation]` setting at its default (appended to the Duffing example, whose last
/// table is `[continuation]`).
const SETTINGS: &str = r#"
step = 0.01
min_step = 1e-7
max_step = 0.02
max_points = 20000
predictor = "tangent"
target_iterations = 4
max_angle = 0.15
resonance_resolution = 0.25
[continuation.newton]
max_iterations = 12
tolerance = 1e-10
"#;

/// Three masses in a chain with a polynomial spring and a cubic damper, modal damping.
const CHAIN3: &str = r#"
[system]
mass = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 2.0]]
stiffness = [[2.0, -1.0, 0.0], [-1.0, 2.0, -1.0], [0.0, -1.0, 1.0]]
modal_damping = [0.02, 0.03, 0.05]
[[force]]
dof = 0
amplitude = 0.05
[[force]]
dof = 2
amplitude = 0.02
harmonic = 2
phase = 0.3
[[nonlinear]]
kind = "polynomial"
dofs = [0, 1]
coefficients = [0.0, 0.1, 0.5]
[[nonlinear]]
kind = "cubic_damper"
dofs = [2]
coefficient = 0.01
[[output]]
name = "x0"
dof = 0
[[output]]
name = "rel"
dofs = [1, 2]
weights = [1.0, -1.0]
[harmonic_balance]
harmonics = 4
[continuation]
omega_start = 0.2
omega_end = 2.2
"#;

/// Two DOFs with a damping matrix (direct receptance) and a viscous element.
const DAMPED2: &str = r#"
[system]
mass = [[1.0, 0.0], [0.0, 0.5]]
stiffness = [[3.0, -1.0], [-1.0, 1.0]]
damping = [[0.05, 0.0], [0.0, 0.02]]
[modal]
receptance = "direct"
[[force]]
dof = 1
amplitude = 0.1
[[nonlinear]]
kind = "cubic"
dofs = [1]
coefficient = 0.5
[[nonlinear]]
kind = "viscous"
dofs = [0, 1]
coefficient = 0.01
[[output]]
name = "x1"
dof = 1
[harmonic_balance]
harmonics = 3
[continuation]
omega_start = 0.3
omega_end = 2.5
"#;

/// A two-DOF structure with a one-sided stop.
const STOP2: &str = r#"
[system]
mass = [[1.0, 0.0], [0.0, 1.0]]
stiffness = [[2.0, -1.0], [-1.0, 1.0]]
modal_damping = 0.02
[[force]]
dof = 1
amplitude = 0.05
[[nonlinear]]
kind = "stop"
dofs = [1]
stiffness = 5.0
gap = 0.1
side = "positive"
[[output]]
name = "x1"
dof = 1
[harmonic_balance]
harmonics = 5
time_samples = 64
[continuation]
omega_start = 0.2
omega_end = 2.0
"#;

/// SplitMix64: the mutations of a case follow from its seed alone.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

#[derive(Debug, Clone)]
enum Seg {
    Key(String),
    Index(usize),
}

/// Every value's path in the table (tables and arrays included).
fn paths(v: &toml::Value, prefix: &mut Vec<Seg>, out: &mut Vec<Vec<Seg>>) {
    match v {
        toml::Value::Table(t) => {
            for (k, x) in t {
                prefix.push(Seg::Key(k.clone()));
                out.push(prefix.clone());
                paths(x, prefix, out);
                prefix.pop();
            }
        }
        toml::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                prefix.push(Seg::Index(i));
                out.push(prefix.clone());
                paths(x, prefix, out);
                prefix.pop();
            }
        }
        _ => {}
    }
}

fn path_text(p: &[Seg]) -> String {
    p.iter()
        .map(|s| match s {
            Seg::Key(k) => k.clone(),
            Seg::Index(i) => i.to_string(),
        })
        .collect::<Vec<_>>()
        .join(".")
}

/// The parent container of `p` and the last segment.
fn slot<'a>(root: &'a mut toml::Value, p: &[Seg]) -> Option<&'a mut toml::Value> {
    let mut cur = root;
    for s in p {
        cur = match (s, cur) {
            (Seg::Key(k), toml::Value::Table(t)) => t.get_mut(k)?,
            (Seg::Index(i), toml::Value::Array(a)) => a.get_mut(*i)?,
            _ => return None,
        };
    }
    Some(cur)
}

/// Applies `count` mutations to the seed text; returns the mutated text and what was done.
fn mutate(text: &str, rng: &mut Rng, count: usize) -> (String, Vec<String>) {
    let mut root = toml::Value::Table(toml::from_str(text).expect("seeds parse"));
    let mut done = Vec::new();
    let mut dup_line = false;
    for _ in 0..count {
        let mut all = Vec::new();
        paths(&root, &mut Vec::new(), &mut all);
        if all.is_empty() {
            break;
        }
        let p = all[rng.below(all.len())].clone();
        let name = path_text(&p);
        let op = rng.below(10);
        if op == 9 {
            dup_line = true;
            done.push("duplicate a line".to_string());
            continue;
        }
        let (parent, last) = p.split_at(p.len() - 1);
        let Some(parent) = slot(&mut root, parent) else {
            continue;
        };
        let get = |parent: &mut toml::Value| -> Option<toml::Value> {
            match (&last[0], parent) {
                (Seg::Key(k), toml::Value::Table(t)) => t.get(k).cloned(),
                (Seg::Index(i), toml::Value::Array(a)) => a.get(*i).cloned(),
                _ => None,
            }
        };
        let Some(old) = get(parent) else { continue };
        let new: Option<toml::Value> = match op {
            0 | 1 => {
                // A number scaled to an extreme.
                let e = [-300, -30, -8, -2, 2, 8, 30, 300][rng.below(8)];
                match old {
                    toml::Value::Float(x) => Some(toml::Value::Float(x * 10f64.powi(e))),
                    toml::Value::Integer(k) => Some(if e > 0 && e < 10 {
                        toml::Value::Integer(k.saturating_mul(10i64.pow(e as u32)))
                    } else {
                        toml::Value::Float(k as f64 * 10f64.powi(e))
                    }),
                    _ => None,
                }
            }
            2 => {
                let v = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 0.0, -1.0][rng.below(5)];
                Some(toml::Value::Float(v))
            }
            3 => Some(match old {
                toml::Value::Integer(k) => {
                    toml::Value::Integer([0, -1, -k, i64::MAX][rng.below(4)])
                }
                toml::Value::Float(x) => toml::Value::Float(-x),
                other => other,
            }),
            4 => {
                // Delete the key or the entry.
                match (&last[0], &mut *parent) {
                    (Seg::Key(k), toml::Value::Table(t)) => {
                        t.remove(k);
                    }
                    (Seg::Index(i), toml::Value::Array(a)) => {
                        a.remove(*i);
                    }
                    _ => {}
                }
                done.push(format!("delete {name}"));
                continue;
            }
            5 => {
                // Duplicate an array entry.
                if let (Seg::Index(i), toml::Value::Array(a)) = (&last[0], &mut *parent) {
                    let x = a[*i].clone();
                    a.insert(*i, x);
                    done.push(format!("duplicate {name}"));
                }
                continue;
            }
            6 | 7 => Some(
                [
                    toml::Value::String("x".into()),
                    toml::Value::Boolean(true),
                    toml::Value::Array(vec![]),
                    toml::Value::Table(toml::Table::new()),
                    toml::Value::Integer(3),
                    toml::Value::Float(0.5),
                ][rng.below(6)]
                .clone(),
            ),
            _ => match old {
                toml::Value::Array(_) => Some(toml::Value::Array(vec![])),
                _ => None,
            },
        };
        let Some(new) = new else { continue };
        done.push(format!("{name} = {new}"));
        match (&last[0], parent) {
            (Seg::Key(k), toml::Value::Table(t)) => {
                t.insert(k.clone(), new);
            }
            (Seg::Index(i), toml::Value::Array(a)) => a[*i] = new,
            _ => {}
        }
    }
    let mut out = toml::to_string(root.as_table().expect("a table")).unwrap_or_default();
    if dup_line {
        let lines: Vec<&str> = out.lines().collect();
        if !lines.is_empty() {
            let i = rng.below(lines.len());
            let mut l = lines.clone();
            l.insert(i, lines[i]);
            out = l.join("\n");
        }
    }
    (out, done)
}

/// How a case ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
enum End {
    Rejected,
    LoadedOnly,
    RunError,
    Finished,
    StoppedEarly,
}

fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// Runs one case; `Err` describes a violated property.
fn run_case(text: &str, file: &str, stability: bool, max_unknowns: usize) -> Result<End, String> {
    let loaded = match config::load_str(text, file, Path::new(ROOT)) {
        Err(e) => {
            if e.file != file || e.message().is_empty() {
                return Err(format!("a loader error without file or message: {e:?}"));
            }
            return Ok(End::Rejected);
        }
        Ok(l) => l,
    };
    let mut job = loaded.job().clone();
    let ne = job.model.elements.len();
    if ne * (2 * job.hb.harmonics + 1) > max_unknowns || job.model.system.dofs() > 400 {
        return Ok(End::LoadedOnly);
    }
    job.continuation.max_points = job.continuation.max_points.min(MAX_POINTS);
    let options = FrcOptions {
        search: BranchSearch::All,
        stability: stability.then(railvib::analysis::stability::StabilitySettings::default),
    };
    let result = match railvib::jobs::frc::run(&job, &options, &mut railvib::continuation::Silent) {
        Err(e) => {
            if e.to_string().is_empty() {
                return Err("an empty run error".into());
            }
            return Ok(End::RunError);
        }
        Ok(r) => r,
    };
    let c = &job.continuation;
    let (lo, hi) = (
        c.omega_start.min(c.omega_end),
        c.omega_start.max(c.omega_end),
    );
    let slack = 1e-9 * (hi - lo).abs().max(hi.abs());
    for (b, row) in result.rows() {
        if row.omega.is_nan() || row.omega < lo - slack || row.omega > hi + slack {
            return Err(format!(
                "branch {b}: Ω = {} outside [{lo}, {hi}]",
                row.omega
            ));
        }
        if !row.residual.is_finite() {
            return Err(format!(
                "branch {b}: residual {} at Ω = {}",
                row.residual, row.omega
            ));
        }
        for (o, r) in row.outputs.iter().enumerate() {
            if r.coefficients.iter().any(|x| !x.is_finite()) || !r.max_abs().is_finite() {
                return Err(format!(
                    "branch {b}: output {o} not finite at Ω = {}",
                    row.omega
                ));
            }
        }
        if let Some(f) = row.floquet.as_ref().and_then(|s| s.computed()) {
            if !f.max_abs.is_finite() {
                return Err(format!(
                    "branch {b}: multiplier not finite at Ω = {}",
                    row.omega
                ));
            }
        }
    }
    residual_check(&job, &result)?;
    Ok(if result.failure().is_some() {
        End::StoppedEarly
    } else {
        End::Finished
    })
}

/// The independent residual check of every point (see the module docs).
fn residual_check(
    job: &config::FrcJob,
    result: &railvib::jobs::frc::FrcResult,
) -> Result<(), String> {
    let model = &job.model;
    let tau = job.continuation.newton.tolerance;
    let n = model.system.dofs();
    let (mut cond, modes) =
        build_condensed(model, &job.hb).map_err(|e| format!("rebuild failed: {e}"))?;
    let every_mode = modes.retained == n || !cond.receptance().is_modal();
    if every_mode && n <= FULL_CHECK_DOFS {
        let mut full = build_full_order(model, &job.hb).map_err(|e| format!("full: {e}"))?;
        let nf = full.unknowns();
        let mut r0 = vec![0.0; nf];
        let mut r = vec![0.0; nf];
        for b in &result.branches {
            for p in &b.branch.points {
                let x = full_response(
                    &mut cond,
                    model,
                    &modes,
                    job.hb.residual_correction,
                    &p.unknowns,
                    p.omega,
                )
                .map_err(|e| format!("full response at Ω = {}: {e}", p.omega))?;
                let xf: Vec<f64> = x.concat();
                full.residual(&vec![0.0; nf], p.omega, &mut r0)
                    .map_err(|e| e.to_string())?;
                full.residual(&xf, p.omega, &mut r)
                    .map_err(|e| format!("full residual at Ω = {}: {e}", p.omega))?;
                let scale = full.residual_scale() * inf_norm(&xf) + inf_norm(&r0);
                let res = inf_norm(&r);
                if res.is_nan() || res > FULL_RESIDUAL_FACTOR * tau * scale {
                    return Err(format!(
                        "point at Ω = {} fails the full-order residual check: {res:e} against a \
                         scale of {scale:e}",
                        p.omega
                    ));
                }
            }
        }
    } else {
        let nu = cond.unknowns();
        let mut r0 = vec![0.0; nu];
        let mut r = vec![0.0; nu];
        let mut jx = faer::Mat::<f64>::zeros(nu, nu);
        let mut jw = vec![0.0; nu];
        for b in &result.branches {
            for p in &b.branch.points {
                cond.residual(&vec![0.0; nu], p.omega, &mut r0)
                    .map_err(|e| e.to_string())?;
                cond.residual_and_jacobian(&p.unknowns, p.omega, &mut r, &mut jx, &mut jw)
                    .map_err(|e| format!("residual at Ω = {}: {e}", p.omega))?;
                let jnorm = (0..nu)
                    .map(|i| (0..nu).map(|j| jx[(i, j)].abs()).sum::<f64>())
                    .fold(0.0, f64::max);
                let xn = inf_norm(&p.unknowns);
                let scale = xn + inf_norm(&r0);
                let res = inf_norm(&r);
                let bound = CONDENSED_RESIDUAL_FACTOR
                    * (tau * scale + 64.0 * f64::EPSILON * (jnorm * xn + inf_norm(&jw) * p.omega));
                if res.is_nan() || res > bound {
                    return Err(format!(
                        "point at Ω = {} fails the condensed residual check: {res:e} against a \
                         bound of {bound:e} (scale {scale:e})",
                        p.omega
                    ));
                }
            }
        }
    }
    Ok(())
}

/// The configuration of a case: the seed file's name, the mutated text, the mutations.
fn build_case(seed: u64, ci: bool) -> (&'static str, String, Vec<String>) {
    let seeds: Vec<_> = seeds().into_iter().filter(|s| !ci || s.2).collect();
    let mut rng = Rng(seed);
    let (file, text, _) = &seeds[rng.below(seeds.len())];
    let count = 1 + rng.below(4);
    let (mutated, done) = mutate(text, &mut rng, count);
    (file, mutated, done)
}

/// One case from its seed: which configuration, how many mutations, and the mutations.
fn case(seed: u64, ci: bool, stability: bool) -> Result<End, String> {
    let (file, mutated, done) = build_case(seed, ci);
    let file = &file;
    let max_unknowns = if ci { CI_MAX_UNKNOWNS } else { MAX_UNKNOWNS };
    let outcome = std::panic::catch_unwind(|| run_case(&mutated, file, stability, max_unknowns));
    let fail = |why: String| {
        Err(format!(
            "fuzz case seed {seed:#018x} (ci = {ci}, stability = {stability}) on {file}: {why}\n\
             mutations: {done:?}\n--- configuration ---\n{mutated}"
        ))
    };
    match outcome {
        Ok(Ok(end)) => Ok(end),
        Ok(Err(why)) => fail(why),
        Err(p) => {
            let msg = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            fail(format!("panic: {msg}"))
        }
    }
}

/// Every seed configuration is valid input: the CI seeds load (and, below the CI size, run to
/// the end) unmutated; the campaign-only stop seed ends in a typed early stop, in reliability
/// item 8's territory (a corrector that fails near the stop's contact).
#[test]
fn fuzz_seeds_are_valid() {
    for (file, text, ci) in seeds() {
        let end =
            run_case(&text, file, false, CI_MAX_UNKNOWNS).unwrap_or_else(|e| panic!("{file}: {e}"));
        let expected = if file.starts_with("presets/") {
            End::LoadedOnly
        } else if ci {
            End::Finished
        } else {
            End::StoppedEarly
        };
        assert_eq!(end, expected, "{file}");
    }
}

proptest! {
    #![proptest_config(PtConfig {
        cases: CI_CASES,
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(16),
        ..PtConfig::default()
    })]
    /// The CI subset: every seed but the stop element, every key mutated, no stability.
    #[test]
    fn fuzz_ci_subset(seed in any::<u64>()) {
        case(seed, true, false).map_err(TestCaseError::fail)?;
    }
}

/// The long campaign: every mutation, stability on a quarter of the cases, for
/// `RAILVIB_FUZZ_SECONDS` seconds (600 by default); prints its figures and, on failure, the
/// seed of the failing case, which it also appends to [`FAILURES`] (`RAILVIB_FUZZ_SEED`
/// restarts from a given base seed; `fuzz_replay` replays one case).
#[test]
#[ignore]
fn fuzz_campaign() {
    let seconds: u64 = std::env::var("RAILVIB_FUZZ_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(600);
    let base: u64 = std::env::var("RAILVIB_FUZZ_SEED")
        .ok()
        .and_then(|s| u64::from_str_radix(s.trim_start_matches("0x"), 16).ok())
        .unwrap_or_else(|| {
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_nanos() as u64)
                .unwrap_or(1)
        });
    eprintln!("fuzz campaign: base seed {base:#018x}, {seconds} s");
    let t0 = std::time::Instant::now();
    let mut ends = std::collections::BTreeMap::new();
    let mut failures = Vec::new();
    let mut i = 0u64;
    let mut slowest = (0.0f64, 0u64);
    while t0.elapsed().as_secs() < seconds {
        let seed = base.wrapping_add(i.wrapping_mul(0x9E37_79B9_7F4A_7C15));
        i += 1;
        let tc = std::time::Instant::now();
        let end = case(seed, false, i % 4 == 0);
        let dt = tc.elapsed().as_secs_f64();
        if dt > slowest.0 {
            slowest = (dt, seed);
        }
        if dt > 30.0 {
            eprintln!("fuzz campaign: slow case seed {seed:#018x}: {dt:.0} s");
        }
        match end {
            Ok(e) => *ends.entry(format!("{e:?}")).or_insert(0usize) += 1,
            Err(msg) => {
                eprintln!("{msg}\n");
                leave_seed(&msg);
                failures.push(seed);
            }
        }
    }
    eprintln!(
        "fuzz campaign: {i} cases in {:.0} s, outcomes {ends:?}, {} failures {:x?}, slowest \
         case {:#018x} in {:.1} s",
        t0.elapsed().as_secs_f64(),
        failures.len(),
        failures,
        slowest.1,
        slowest.0
    );
    assert!(failures.is_empty(), "failing seeds: {failures:x?}");
}

/// Appends a failing case (its seed, mutations and configuration) to [`FAILURES`], so that a
/// campaign's failures outlive its terminal.
fn leave_seed(msg: &str) {
    use std::io::Write;
    let path = Path::new(FAILURES);
    if let Ok(mut f) = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
    {
        let _ = writeln!(f, "{msg}\n");
        eprintln!("fuzz campaign: failing case appended to {}", path.display());
    }
}

/// Where the campaign leaves its failing cases (in Cargo's scratch directory for tests).
const FAILURES: &str = concat!(env!("CARGO_TARGET_TMPDIR"), "/fuzz-failures.txt");

/// Runs a given list of cases through proptest's runner (the runner the CI subset uses), for
/// replaying a failing seed: `RAILVIB_FUZZ_REPLAY=0x… cargo test --release --test fuzz -- --ignored replay`.
#[test]
#[ignore]
fn fuzz_replay() {
    let Ok(s) = std::env::var("RAILVIB_FUZZ_REPLAY") else {
        return;
    };
    let seed = u64::from_str_radix(s.trim_start_matches("0x"), 16).expect("a hex seed");
    let ci = std::env::var("RAILVIB_FUZZ_CI").is_ok();
    let (file, mutated, done) = build_case(seed, ci);
    eprintln!("case {seed:#018x} on {file}: {done:?}\n{mutated}");
    let mut runner = TestRunner::new(PtConfig {
        cases: 1,
        failure_persistence: None,
        ..PtConfig::default()
    });
    runner
        .run(&Just(seed), |s| {
            case(s, ci, false).map_err(TestCaseError::fail)?;
            Ok(())
        })
        .unwrap();
}
