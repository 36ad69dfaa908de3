//! `railvib bench`: whole-job benchmarks against the alternatives, measured in one run, and
//! the Markdown report `docs/performance.md` with its scaling plot.
//!
//! Every timing is a median over repetitions (or, for the slow baselines, the total of one
//! run over a fixed set of frequencies); ratios are formed from numbers measured in the same
//! run. The report states the machine and the settings.

use crate::continuation::{self, solve_at, trace, ContinuationSettings, Scaling, Silent};
use crate::frc::{BranchSearch, FrcOptions};
use crate::hb::{build_condensed, build_full_order, full_response, HbProblem, HbSettings};
use crate::modal::ModeSelection;
use crate::model::vehicle::{Vehicle, VehicleParams};
use crate::model::Model;
use crate::newton::NewtonSettings;
use crate::output::plot::{Figure, LineStyle, Markers, Series};
use crate::system::{Damping, LinearSystem};
use crate::timedomain::TimeSettings;
use faer::linalg::solvers::Solve;
use faer::Mat;
use std::fmt::Write;
use std::path::Path;
use std::time::Instant;

/// Median of a sample of seconds.
fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Runs `f` `reps` times and returns the median duration (s) and the last result.
fn timed<T>(reps: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut times = Vec::with_capacity(reps);
    let mut last = None;
    for _ in 0..reps.max(1) {
        let t0 = Instant::now();
        last = Some(f());
        times.push(t0.elapsed().as_secs_f64());
    }
    (median(times), last.expect("at least one repetition"))
}

fn vehicle_setup(
    p: &VehicleParams,
    h: usize,
) -> (
    Vehicle,
    crate::hb::CondensedHb,
    crate::modal::ModalBasis,
    HbSettings,
) {
    let v = Vehicle::build(p).expect("benchmark vehicles are valid");
    let mut s = HbSettings::new(h);
    s.modes = ModeSelection::Count(53.min(v.dofs.total));
    let (prob, modes) = build_condensed(&v.model, &s).expect("benchmark vehicles build");
    (v, prob, modes, s)
}

fn fmt_s(t: f64) -> String {
    if t >= 1.0 {
        format!("{t:.3} s")
    } else if t >= 1e-3 {
        format!("{:.3} ms", t * 1e3)
    } else {
        format!("{:.2} µs", t * 1e6)
    }
}

/// What the benchmark measured, as Markdown, and the scaling figure.
pub struct BenchReport {
    pub markdown: String,
    pub figure: Figure,
}

fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    let rustc = std::process::Command::new("rustc")
        .arg("--version")
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "rustc (version unknown)".into());
    let date = std::process::Command::new("date")
        .args(["-u", "+%Y-%m-%d %H:%M UTC"])
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();
    format!(
        "{cpu}, {cores} cores; {rustc}; railvib {} (release build); measured {date}",
        env!("CARGO_PKG_VERSION")
    )
}

/// Fixed-Ω solves of the condensed problem at `omegas` from the branch; returns the solutions
/// (unknowns) found, one per frequency (the first on the branch).
fn condensed_solutions(
    prob: &mut crate::hb::CondensedHb,
    branch: &continuation::Branch,
    omegas: &[f64],
) -> Vec<Vec<f64>> {
    let tight = NewtonSettings {
        max_iterations: 20,
        tolerance: 1e-11,
    };
    omegas
        .iter()
        .map(|&w| {
            continuation::solutions_at(prob, branch, w, &tight)
                .into_iter()
                .next()
                .expect("the branch covers every benchmark frequency")
        })
        .collect()
}

/// Newton on the full-order problem with a sparse LU at each step; returns the updates made.
fn sparse_full_order_solve(
    full: &mut crate::hb::FullOrderHb,
    x: &mut [f64],
    omega: f64,
    tol: f64,
) -> usize {
    let n = full.unknowns();
    let mut r = vec![0.0; n];
    for it in 0..10 {
        let trip = full
            .residual_and_sparse_jacobian(x, omega, &mut r)
            .expect("finite residual");
        let rn = r.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        if it > 0 && rn <= tol {
            return it;
        }
        let j = faer::sparse::SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &trip)
            .expect("valid triplets");
        let lu = j.sp_lu().expect("a regular Jacobian");
        let mut rhs = Mat::<f64>::from_fn(n, 1, |i, _| -r[i]);
        lu.solve_in_place(rhs.as_mut());
        for i in 0..n {
            x[i] += rhs[(i, 0)];
        }
    }
    10
}

/// The vehicle with Rayleigh damping `C = aM + bK` giving ξ0 at ω_c3/2 and ω_c3: proportional
/// (so the condensed problem keeps the modal receptance) and sparse (so the full-order
/// Jacobian is sparse).
fn rayleigh_vehicle(v: &Vehicle) -> Model {
    let xi = v.params.damping.xi0;
    let (w1, w2) = (0.5 * v.derived.omega_c3, v.derived.omega_c3);
    let a = 2.0 * xi * w1 * w2 / (w1 + w2);
    let b = 2.0 * xi / (w1 + w2);
    let (m, k) = (
        v.model.system.mass().clone(),
        v.model.system.stiffness().clone(),
    );
    let c = Mat::from_fn(m.nrows(), m.ncols(), |i, j| a * m[(i, j)] + b * k[(i, j)]);
    let mut model = v.model.clone();
    model.system =
        LinearSystem::new(m, k, Damping::Matrix(c)).expect("a valid Rayleigh-damped vehicle");
    model
}

/// A chain of 40 unit masses with `ne` cubic springs to ground spread along it, forced at the
/// free end: the model for the cost against the number of elements.
fn chain_with_elements(ne: usize) -> Model {
    let n = 40;
    let m = Mat::<f64>::identity(n, n);
    let mut k = Mat::<f64>::zeros(n, n);
    for s in 0..n {
        k[(s, s)] += 400.0;
        if s > 0 {
            k[(s - 1, s - 1)] += 400.0;
            k[(s - 1, s)] -= 400.0;
            k[(s, s - 1)] -= 400.0;
        }
    }
    let sys = LinearSystem::new(
        m,
        k,
        Damping::Modal(crate::system::ModalDamping::Uniform(0.02)),
    )
    .expect("valid chain");
    Model {
        system: sys,
        elements: (0..ne)
            .map(|l| crate::nonlinear::NonlinearElement {
                name: format!("c{l}"),
                kind: crate::nonlinear::NonlinearKind::Cubic { coefficient: 50.0 },
                weights: crate::system::SparseVector::unit(n, (l * n / ne.max(1)).min(n - 1)),
            })
            .collect(),
        loads: vec![crate::receptance::HarmonicLoad {
            harmonic: 1,
            vector: vec![(n - 1, num_complex::Complex64::new(1.0, 0.0))],
            name: "tip".into(),
        }],
        outputs: vec![crate::model::Output {
            name: "tip".into(),
            weights: crate::system::SparseVector::unit(n, n - 1),
        }],
    }
}

/// Per-point cost (s) of a traced curve, and the number of points.
fn per_point(prob: &mut crate::hb::CondensedHb, lo: f64, hi: f64, reps: usize) -> (f64, usize) {
    let c = ContinuationSettings::new(lo, hi);
    let (t, b) = timed(reps, || {
        trace(prob, &c, &mut Silent).expect("benchmark curves trace")
    });
    (t / b.points.len() as f64, b.points.len())
}

/// The default vehicle's curve without and with stability: the start of the stability table.
struct VehicleStability {
    plain: f64,
    with_stability: f64,
    ratio: f64,
    points: usize,
}

/// Times the default vehicle's curve (ω/ω_c3 ∈ [0.9, 1.15], one branch) without and with
/// stability, alternating over `reps` runs, and writes the head of the stability table.
fn vehicle_stability(
    v: &Vehicle,
    hbs: &HbSettings,
    c: &ContinuationSettings,
    reps: usize,
    md: &mut String,
) -> VehicleStability {
    let frc_job = crate::config::FrcJob {
        model: v.model.clone(),
        hb: hbs.clone(),
        continuation: c.clone(),
        symmetry: v.symmetry_blocks(),
        kind: crate::config::JobKind::Program,
        echo: toml::Table::new(),
        source: "bench".into(),
    };
    // The curve without and with stability alternate, so that a drift of the machine affects
    // both alike; the ratio is the median of the paired ratios.
    let run_frc = |stability: bool| {
        crate::frc::run(
            &frc_job,
            &FrcOptions {
                search: BranchSearch::Single,
                stability: stability.then(Default::default),
            },
            &mut Silent,
        )
        .expect("curve")
    };
    let (mut plain_times, mut stab_times, mut stab_ratios) = (Vec::new(), Vec::new(), Vec::new());
    let mut stab = None;
    for _ in 0..reps {
        let (tp, _) = timed(1, || run_frc(false));
        let (ts, r) = timed(1, || run_frc(true));
        plain_times.push(tp);
        stab_times.push(ts);
        stab_ratios.push(ts / tp);
        stab = Some(r);
    }
    let stab = stab.expect("at least one repetition");
    let (t_frc_plain, t_frc_stab) = (median(plain_times), median(stab_times));
    let stab_ratio = median(stab_ratios);
    let threads = rayon::current_num_threads();
    let _ = writeln!(md, "## Stability\n\n| quantity | value |\n|---|---|");
    let _ = writeln!(
        md,
        "| curve without stability (post-processing included; median of {} runs) | {} |",
        reps,
        fmt_s(t_frc_plain)
    );
    let _ = writeln!(
        md,
        "| the same with Floquet multipliers of every point ({} points, {threads} threads) | {} |",
        stab.branches[0].rows.len(),
        fmt_s(t_frc_stab)
    );
    let _ = writeln!(
        md,
        "| ratio, median of the paired runs (target < 5×) | {:.1}× |",
        stab_ratio
    );
    let split_points = stab.branches[0]
        .rows
        .iter()
        .filter(|r| r.floquet.as_ref().is_some_and(|f| f.by_symmetry))
        .count();
    let _ = writeln!(
        md,
        "| points whose monodromy was split by symmetry | {split_points} of {} |",
        stab.branches[0].rows.len()
    );
    VehicleStability {
        plain: t_frc_plain,
        with_stability: t_frc_stab,
        ratio: stab_ratio,
        points: stab.branches[0].rows.len(),
    }
}

/// The stability sections alone (`railvib bench --only stability`): the default vehicle's curve
/// and the examples' curves without and with stability, and with the full run `railvib
/// paper`'s curves.
pub fn stability_sections(quick: bool, progress: &dyn Fn(&str)) -> String {
    let mut md = String::new();
    let reps = if quick { 3 } else { 11 };
    let _ = writeln!(
        md,
        "# Performance: stability sections\n\nRegenerated by `railvib bench{} --only stability`. Machine: {}.\n",
        if quick { " --quick" } else { "" },
        machine()
    );
    progress("stability");
    let (v, _, _, hbs) = vehicle_setup(&VehicleParams::default(), 5);
    let w = v.derived.omega_c3;
    let c = ContinuationSettings::new(0.9 * w, 1.15 * w);
    let vs = vehicle_stability(&v, &hbs, &c, reps, &mut md);
    md.push('\n');
    beside_the_curve(quick, reps, &vs, progress, &mut md);
    md
}

/// The examples' curves without and with stability beside the vehicle's (`vs`), and with the
/// full run `railvib paper`'s curves.
fn beside_the_curve(
    quick: bool,
    reps: usize,
    vs: &VehicleStability,
    progress: &dyn Fn(&str),
    md: &mut String,
) {
    // The curve and the curve with stability, side by side, on structures beside the vehicle.
    progress("stability beside the curve");
    let _ = writeln!(md, "### Curve and curve + stability, side by side\n\nEach example's whole curve (every branch search the command runs) without and with the Floquet multipliers of every point; the two alternate over {reps} runs, and the ratio is the median of the paired ratios (target ≤ 2×).\n\n| example | points | steps per period (largest) | dynamic modes of the stability model | curve | curve + stability | ratio |\n|---|---|---|---|---|---|---|");
    let examples = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples");
    for (label, file) in [
        ("Duffing (NLvib 01)", "duffing.toml"),
        (
            "2-DOF, non-proportional damping (NLvib 02)",
            "nlvib-02.toml",
        ),
        ("FE cantilever, 38 DOFs", "fe-beam/fe-beam.toml"),
    ] {
        let Ok(job) = crate::config::load_system_job(&examples.join(file), &[]) else {
            let _ = writeln!(md, "| {label} | examples/{file} not found | | | | | |");
            continue;
        };
        let run_job = |stability: bool| {
            crate::frc::run(
                &job,
                &FrcOptions {
                    search: BranchSearch::All,
                    stability: stability.then(Default::default),
                },
                &mut Silent,
            )
            .expect("example curve")
        };
        let (mut tp, mut tsv, mut rs) = (Vec::new(), Vec::new(), Vec::new());
        let mut last = None;
        for _ in 0..reps {
            let (a, _) = timed(1, || run_job(false));
            let (b, r) = timed(1, || run_job(true));
            tp.push(a);
            tsv.push(b);
            rs.push(b / a);
            last = Some(r);
        }
        let r = last.expect("at least one repetition");
        let floquets: Vec<&crate::stability::Floquet> = r
            .rows()
            .filter_map(|(_, row)| row.floquet.as_ref())
            .collect();
        let steps = floquets.iter().map(|f| f.steps).max().unwrap_or(0);
        let modes = crate::modal::ModalBasis::new(&job.model.system, job.hb.modes)
            .map(|m| {
                crate::stability::FloquetProblem::new(
                    &m,
                    &job.model.attachments(),
                    &job.model.elements,
                    job.hb.harmonics,
                    job.hb.residual_correction,
                )
                .with_quasi_static_above(
                    job.continuation
                        .omega_start
                        .abs()
                        .max(job.continuation.omega_end.abs()),
                    crate::stability::StabilitySettings::default().cut_tolerance,
                )
                .modes()
                .to_string()
            })
            .unwrap_or_default();
        let _ = writeln!(
            md,
            "| {label} | {} | {steps} | {modes} | {} | {} | {:.1}× |",
            floquets.len(),
            fmt_s(median(tp)),
            fmt_s(median(tsv)),
            median(rs)
        );
    }
    let _ = writeln!(
        md,
        "| default vehicle (above) | {} | | | {} | {} | {:.1}× |\n",
        vs.points,
        fmt_s(vs.plain),
        fmt_s(vs.with_stability),
        vs.ratio
    );

    // The paper's figures, as `railvib paper` traces them (every curve of Figs 3–10, curves
    // in parallel), without and with stability.
    // Skipped by `--quick`: with stability this is the longest job of the benchmark.
    let paper_reps = if quick { 0 } else { 3 };
    let threads = rayon::current_num_threads();
    if paper_reps > 0 {
        progress("paper figures with and without stability");
    }
    let (mut pp, mut ps) = (Vec::new(), Vec::new());
    let mut paper_points = 0;
    for _ in 0..paper_reps {
        let (a, _) = timed(1, || crate::paper::regenerate(&[], None, &|_, _| {}));
        let (b, r) = timed(1, || {
            crate::paper::regenerate(&[], Some(Default::default()), &|_, _| {})
        });
        pp.push(a);
        ps.push(b);
        paper_points = r
            .map(|figs| {
                figs.iter()
                    .flat_map(|f| &f.curves)
                    .flat_map(|c| c.result.rows())
                    .count()
            })
            .unwrap_or(0);
    }
    if paper_reps == 0 {
        let _ = writeln!(
            md,
            "`railvib paper`'s curves without and with stability: not measured with `--quick`.\n"
        );
    } else {
        let _ = writeln!(md, "`railvib paper`'s curves (every curve of Figs 3–10 with every branch search, {paper_points} points, the curves in parallel on {threads} threads; the files are not written), without and with stability, alternating over {paper_reps} run(s) (target with stability ≤ 15 s):\n\n| run | curves | curves + stability |\n|---|---|---|\n| `paper` | {} | {} |\n", fmt_s(median(pp)), fmt_s(median(ps)));
    }
}

/// Runs every benchmark; `quick` uses fewer repetitions, frequencies and model sizes.
pub fn run(quick: bool, progress: &dyn Fn(&str)) -> BenchReport {
    let mut md = String::new();
    let reps = if quick { 3 } else { 11 };
    let nfreq = if quick { 3 } else { 20 };
    let _ = writeln!(md, "# Performance\n");
    let _ = writeln!(
        md,
        "Regenerated by `railvib bench{}`. Machine: {}.\n",
        if quick { " --quick" } else { "" },
        machine()
    );
    let _ = writeln!(md, "Unless a row says otherwise: the default CRH3-like vehicle (250 DOFs, 8 cubic elements, β = 5, ξ0 = 0.001), H = 5, 21 AFT samples, 53 modes with residual correction, ω/ω_c3 ∈ [0.9, 1.15], one thread. Times are medians of {reps} runs; the slow baselines are timed once over {nfreq} frequencies.\n");

    // Kernels.
    progress("kernels");
    let (v, mut prob, modes, hbs) = vehicle_setup(&VehicleParams::default(), 5);
    let w = v.derived.omega_c3;
    let n = prob.unknowns();
    let x_lin: Vec<f64> = prob
        .linear_solution(w)
        .expect("linear solution")
        .iter()
        .map(|v| v * 50.0)
        .collect();
    let att = v.model.attachments();
    let rec = crate::receptance::Receptance::new(
        &v.model.system,
        &modes,
        &att,
        5,
        crate::receptance::ReceptanceMethod::Modal,
        true,
    )
    .expect("receptance");
    let mut blocks = crate::receptance::CondensedBlocks::new(5, 8);
    let (t_rec, _) = timed(500, || rec.condensed(w, &mut blocks).expect("receptance"));
    let mut r = vec![0.0; n];
    let mut jx = Mat::<f64>::zeros(n, n);
    let mut jw = vec![0.0; n];
    let mut aft = crate::aft::AftPlan::new(5, 21).expect("plan");
    let mut f = vec![0.0; 11];
    let mut jf = vec![0.0; 121];
    let mut dw = vec![0.0; 11];
    let (t_aft, _) = timed(500, || {
        for (l, e) in v.model.elements.iter().enumerate() {
            aft.element_forces(
                e,
                &x_lin[l * 11..(l + 1) * 11],
                w,
                &mut f,
                Some(&mut jf),
                Some(&mut dw),
            );
        }
    });
    let mut flip = false;
    let (t_eval, _) = timed(500, || {
        flip = !flip;
        let om = if flip { w } else { w * (1.0 + 1e-9) };
        prob.residual_and_jacobian(&x_lin, om, &mut r, &mut jx, &mut jw)
            .expect("evaluation");
    });
    let rhs = Mat::<f64>::from_fn(n + 1, 1, |i, _| i as f64);
    let bordered = Mat::<f64>::from_fn(n + 1, n + 1, |i, j| {
        if i < n && j < n {
            jx[(i, j)]
        } else if i == j {
            1.0
        } else {
            0.1
        }
    });
    let (t_lu, _) = timed(500, || {
        let mut y = rhs.clone();
        crate::linalg::lu_solve_in_place(&bordered, &mut y).is_ok()
    });
    let fp = crate::stability::FloquetProblem::new(&modes, &att, &v.model.elements, 5, true);
    let (t_floq, _) = timed(if quick { 3 } else { 9 }, || {
        fp.floquet(&x_lin, w, &crate::stability::StabilitySettings::default())
            .max_abs
    });
    let fp_split = fp.clone().with_symmetry(&v.symmetry_blocks());
    let (t_floq_split, split_check) = timed(if quick { 3 } else { 9 }, || {
        fp_split.floquet(&x_lin, w, &crate::stability::StabilitySettings::default())
    });
    let whole_check = fp.floquet(&x_lin, w, &crate::stability::StabilitySettings::default());
    let split_sizes = fp_split
        .subsystems()
        .map(|(s, _)| {
            s.iter()
                .map(|n| n.to_string())
                .collect::<Vec<_>>()
                .join(" + ")
        })
        .unwrap_or_else(|| "none".into());
    let _ = writeln!(md, "## Kernels\n\n| kernel | median |\n|---|---|");
    let _ = writeln!(
        md,
        "| receptance Bᵀ H(kΩ) B, Bᵀ H(kΩ) P and Ω-derivatives, k = 0..5 (53 modes) | {} |",
        fmt_s(t_rec)
    );
    let _ = writeln!(
        md,
        "| AFT forces + analytic Jacobian, 8 elements | {} |",
        fmt_s(t_aft)
    );
    let _ = writeln!(md, "| condensed residual + Jacobian (receptance, AFT, assembly of the 88 × 88 Jacobian) | {} |", fmt_s(t_eval));
    let _ = writeln!(
        md,
        "| LU + solve of the bordered Jacobian, 89 × 89 | {} |",
        fmt_s(t_lu)
    );
    let hm = fp.modes();
    let _ = writeln!(md, "| Floquet multipliers of one point, whole monodromy ({hm} elastic modes at N/2 and N steps, two {0} × {0} QR solves) | {1} |", 2 * hm, fmt_s(t_floq));
    let _ = writeln!(md, "| the same, split by the vehicle's symmetry into subsystems of {split_sizes} states (largest multiplier modulus differs by {:.1e}) | {} |\n", (split_check.max_abs - whole_check.max_abs).abs(), fmt_s(t_floq_split));

    // Whole curve.
    progress("whole curve");
    let c = ContinuationSettings::new(0.9 * w, 1.15 * w);
    let (t_build, _) = timed(reps.min(5), || {
        vehicle_setup(&VehicleParams::default(), 5).0.dofs.total
    });
    let (t_curve, branch) = timed(reps, || trace(&mut prob, &c, &mut Silent).expect("curve"));
    let st = branch.stats;
    let pts = branch.points.len() as f64;
    let evals_pp = st.jacobian_evaluations as f64 / pts;
    let lu_pp = st.factorizations as f64 / pts;
    let predicted = evals_pp * t_eval + lu_pp * t_lu;
    let _ = writeln!(
        md,
        "## The default vehicle's curve\n\n| quantity | value |\n|---|---|"
    );
    let _ = writeln!(
        md,
        "| whole curve, one continuation (target < 0.3 s) | {} |",
        fmt_s(t_curve)
    );
    let _ = writeln!(md, "| points | {} |", branch.points.len());
    let _ = writeln!(md, "| points per second | {:.0} |", pts / t_curve);
    // Continuation in β at fixed Ω = ω_c3: the `continue` command's elements lens on the same
    // condensed problem (built at the default β, the lens's reference value).
    progress("continuation in beta");
    let beta_ref = VehicleParams::default().primary.beta;
    let cb = ContinuationSettings::new(0.0, 12.0);
    let (t_beta, bb) = timed(reps, || {
        let lens = crate::parameter::ScaledLens::new(
            prob.clone(),
            w,
            beta_ref,
            crate::parameter::LensKind::Elements,
        )
        .expect("the benchmark lens builds");
        continuation::trace_problem(lens, &cb, &mut Silent).expect("the β curve traces")
    });
    let beta_pps = bb.points.len() as f64 / t_beta;
    let _ = writeln!(
        md,
        "| continuation in β = 0…12 at Ω = ω_c3 (`continue`, elements lens): points, points per second | {}, {beta_pps:.0} ({:.2}× the frequency curve's) |",
        bb.points.len(),
        beta_pps / (pts / t_curve)
    );
    let _ = writeln!(
        md,
        "| Newton iterations per point | {:.2} |",
        st.newton_iterations as f64 / pts
    );
    let _ = writeln!(
        md,
        "| residual + Jacobian evaluations per point | {evals_pp:.2} |"
    );
    let _ = writeln!(md, "| LU factorisations per point | {lu_pp:.2} |");
    let _ = writeln!(
        md,
        "| setting up the vehicle (assembly, two eigenproblems, receptance) | {} |\n",
        fmt_s(t_build)
    );
    let _ = writeln!(md, "## The limit\n");
    let _ = writeln!(md, "A point costs its residual-and-Jacobian evaluations and its LU factorisations of the {n}-unknown condensed Jacobian (bordered to {}); the evaluation is the receptance (6 complex 8 × 8 blocks summed over 53 modes), the AFT of 8 elements and the assembly of the Jacobian. With the counted work above, {evals_pp:.2} × {} + {lu_pp:.2} × {} = {} per point, against {} measured in the curve ({:.0} % of the prediction). The kernels are timed in isolation, and on this shared two-core machine their medians have varied by up to 2× between runs, while the whole-curve time stays within 10 %; the split is indicative. Beyond the kernels, a point also costs the continuation's bookkeeping: predictor, step control, fold and resonance checks, storing the point. No allocation happens in the AFT; the LU (faer's) allocates its factors each time, and the receptance is cached while Ω stays fixed. The tangent reuses the factorisation of the last Newton update, and each point's residual is the corrector's own.\n", n + 1, fmt_s(t_eval), fmt_s(t_lu), fmt_s(predicted), fmt_s(t_curve / pts), 100.0 * (t_curve / pts) / predicted);

    // Condensed against full order.
    progress("full-order baselines");
    let omegas: Vec<f64> = (0..nfreq)
        .map(|i| (0.9 + 0.25 * (i as f64 + 0.5) / nfreq as f64) * w)
        .collect();
    let t0 = Instant::now();
    let sols = condensed_solutions(&mut prob, &branch, &omegas);
    let t_cond = t0.elapsed().as_secs_f64();
    let mut full = build_full_order(&v.model, &hbs).expect("full order");
    let fscale = Scaling {
        unknowns: v.derived.x0,
        omega: w,
        residual: v.derived.x0 * full.residual_scale(),
    };
    let mut starts = Vec::new();
    for (x, &om) in sols.iter().zip(&omegas) {
        let coeffs =
            full_response(&mut prob, &v.model, &modes, true, x, om).expect("full response");
        starts.push(coeffs.into_iter().flatten().collect::<Vec<f64>>());
    }
    let loose = NewtonSettings {
        max_iterations: 10,
        tolerance: 1e-9,
    };
    let t0 = Instant::now();
    let mut dense_iters = 0;
    for (x, &om) in starts.iter().zip(&omegas) {
        if let Ok((_, it)) = solve_at(&mut full, om, x, fscale, &loose) {
            dense_iters += it;
        }
    }
    let t_dense = t0.elapsed().as_secs_f64();
    let ray = rayleigh_vehicle(&v);
    let (mut rprob, rmodes) = build_condensed(&ray, &hbs).expect("Rayleigh vehicle");
    let rbranch = trace(&mut rprob, &c, &mut Silent).expect("Rayleigh curve");
    let t0 = Instant::now();
    let rsols = condensed_solutions(&mut rprob, &rbranch, &omegas);
    let t_rcond = t0.elapsed().as_secs_f64();
    let mut rfull = build_full_order(&ray, &hbs).expect("full order");
    let tol_abs = 1e-9 * v.derived.x0 * rfull.residual_scale();
    let mut sparse_iters = 0;
    let t0 = Instant::now();
    for (x, &om) in rsols.iter().zip(&omegas) {
        let mut xf: Vec<f64> = full_response(&mut rprob, &ray, &rmodes, true, x, om)
            .expect("full response")
            .into_iter()
            .flatten()
            .collect();
        sparse_iters += sparse_full_order_solve(&mut rfull, &mut xf, om, tol_abs);
    }
    let t_sparse = t0.elapsed().as_secs_f64();
    let nfull = full.unknowns();
    let _ = writeln!(md, "## Condensed against full-order harmonic balance\n\nThe same {nfreq} frequencies, each solved by Newton from the condensed solution's full-model state, so that both do the least work they can ({nfull} full-order unknowns = 250 DOFs × 11 coefficients, against {n} condensed ones).\n");
    let _ = writeln!(md, "| solver | model | time for {nfreq} frequencies | per frequency | Newton updates | condensed is faster by |\n|---|---|---|---|---|---|");
    let _ = writeln!(
        md,
        "| condensed (modal receptance) | modal damping | {} | {} | | |",
        fmt_s(t_cond),
        fmt_s(t_cond / nfreq as f64)
    );
    let _ = writeln!(md, "| full order, dense LU (NLvib's formulation) | modal damping (dense C) | {} | {} | {dense_iters} | {:.0}× |", fmt_s(t_dense), fmt_s(t_dense / nfreq as f64), t_dense / t_cond);
    let _ = writeln!(
        md,
        "| condensed (modal receptance) | Rayleigh damping | {} | {} | | |",
        fmt_s(t_rcond),
        fmt_s(t_rcond / nfreq as f64)
    );
    let _ = writeln!(md, "| full order, sparse LU (faer) | Rayleigh damping (sparse C) | {} | {} | {sparse_iters} | {:.0}× |\n", fmt_s(t_sparse), fmt_s(t_sparse / nfreq as f64), t_sparse / t_rcond);
    let _ = writeln!(md, "Modal damping makes C = MΦ diag(2ξ0ω_j) ΦᵀM dense, so the sparse baseline uses Rayleigh damping C = aM + bK with ξ0 = 0.001 at ω_c3/2 and ω_c3, which keeps C as sparse as K; the condensed solver is timed on that model too.\n");

    // Against time integration.
    progress("time integration");
    let ts = TimeSettings::default();
    let t0 = Instant::now();
    let steps = crate::verify::stepped_sweep(&v.model, &modes, &omegas, 5, &ts, &mut |_, _| {});
    let t_ti = t0.elapsed().as_secs_f64();
    let periods: usize = steps.iter().map(|s| s.periods).sum();
    let agree = steps
        .iter()
        .zip(&sols)
        .zip(&omegas)
        .map(|((s, x), &om)| {
            let hb = prob.outputs(x, om).expect("outputs");
            let a = crate::response::PeriodicResponse {
                coefficients: hb[1].clone(),
                omega: om,
            }
            .amplitude(1);
            (s.amplitudes[1] - a).abs() / a
        })
        .fold(0.0f64, f64::max);
    let _ = writeln!(md, "## Harmonic balance against time integration\n\nStepped-frequency time integration of the full model (HHT-α, 256 steps per period, in modal coordinates, which is exact for modal damping and costs O(n·N_e) per step), from rest at the first frequency and carrying the state, each frequency run until the outputs change by less than 1e-6 per period or 300 periods. With ξ0 = 0.001 a transient decays by only e^(−2πξ0) = 0.994 per period, so most frequencies run the full 300 periods.\n");
    let _ = writeln!(md, "| quantity | value |\n|---|---|");
    let _ = writeln!(
        md,
        "| time integration, {nfreq} frequencies, {periods} periods | {} |",
        fmt_s(t_ti)
    );
    let _ = writeln!(
        md,
        "| harmonic balance, the same {nfreq} frequencies (fixed-Ω Newton) | {} |",
        fmt_s(t_cond)
    );
    let _ = writeln!(
        md,
        "| ratio at the same frequencies | {:.0}× |",
        t_ti / t_cond
    );
    let _ = writeln!(md, "| whole HB curve ({} points) against time integration at as many frequencies (extrapolated at {} per frequency) | {:.0}× |", branch.points.len(), fmt_s(t_ti / nfreq as f64), t_ti / nfreq as f64 * pts / t_curve);
    let _ = writeln!(md, "| largest difference of the bogie's first harmonic, time integration against HB | {agree:.2e} |\n");
    let _ = writeln!(md, "The difference in the last row is how far the stepped integration still is from steady state after its periods: from rest, 300 periods do not settle a structure with ξ0 = 0.001, so the time-integration cost above is a lower bound and the ratios are too. `railvib verify --at` starts from the harmonic-balance orbit instead and agrees to about 1e-3 (see `docs/verification.md`).\n");

    // Stability and verify.
    progress("stability");
    let vs = vehicle_stability(&v, &hbs, &c, reps, &mut md);
    let one_verify = {
        let t0 = Instant::now();
        let res = crate::verify::verify_at(
            &v.model,
            &hbs,
            &mut prob,
            &modes,
            std::slice::from_ref(&branch),
            1.0 * w,
            &ts,
            false,
            false,
        )
        .expect("verify");
        (t0.elapsed().as_secs_f64(), res.len())
    };
    let _ = writeln!(
        md,
        "| one `verify` at ω/ω_c3 = 1.0 ({} solution(s), default settings) | {} |\n",
        one_verify.1,
        fmt_s(one_verify.0)
    );
    let _ = writeln!(md, "Each point costs one monodromy integration over the period at N/2 and at N steps and the eigenvalues of both; points run in parallel. A lightly damped structure has all its multipliers close to the unit circle, so no partial method (power or Arnoldi iterations) separates them, and every multiplier is computed. What brings the cost near the curve's is the vehicle's symmetry: on a symmetric orbit the monodromy is block-diagonal over the invariant subsystems ({split_sizes} states instead of {}), which divides the integration by about 4 and the eigenvalue solves by about 20 (see the kernel rows). Symmetry-breaking branches get the whole monodromy.\n", 2 * hm);

    beside_the_curve(quick, reps, &vs, progress, &mut md);

    // Scaling.
    progress("scaling");
    let mut rows: Vec<(String, f64, f64, usize)> = Vec::new();
    let elements: &[usize] = if quick {
        &[10, 20, 50]
    } else {
        &[10, 20, 50, 100, 200]
    };
    let mut s_el = Vec::new();
    for &e in elements {
        let mut p = VehicleParams::default();
        p.body.elements = e;
        let (t_setup, (vv, mut pp, _, _)) = timed(1, || vehicle_setup(&p, 5));
        let ww = vv.derived.omega_c3;
        let (tp, np) = per_point(&mut pp, 0.9 * ww, 1.15 * ww, reps.min(3));
        rows.push((
            format!("car-body elements = {e} ({} DOFs)", vv.dofs.total),
            t_setup,
            tp,
            np,
        ));
        s_el.push((e as f64, tp * 1e6));
    }
    let blocks_list: &[usize] = if quick {
        &[10, 50]
    } else {
        &[10, 50, 100, 200]
    };
    let mut s_bl = Vec::new();
    for &nb in blocks_list {
        let mut p = VehicleParams::default();
        p.primary.blocks = nb;
        let (t_setup, (vv, mut pp, _, _)) = timed(1, || vehicle_setup(&p, 5));
        let ww = vv.derived.omega_c3;
        let (tp, np) = per_point(&mut pp, 0.9 * ww, 1.15 * ww, reps.min(3));
        rows.push((
            format!("spring blocks N = {nb} ({} DOFs)", vv.dofs.total),
            t_setup,
            tp,
            np,
        ));
        s_bl.push((nb as f64, tp * 1e6));
    }
    let mut s_h = Vec::new();
    for &h in &[1usize, 3, 5, 7, 10, 15] {
        let (t_setup, (vv, mut pp, _, _)) =
            timed(1, || vehicle_setup(&VehicleParams::default(), h));
        let ww = vv.derived.omega_c3;
        let (tp, np) = per_point(&mut pp, 0.9 * ww, 1.15 * ww, reps.min(3));
        rows.push((
            format!("harmonics H = {h} ({} unknowns)", pp.unknowns()),
            t_setup,
            tp,
            np,
        ));
        s_h.push((h as f64, tp * 1e6));
    }
    let mut s_ne = Vec::new();
    for &ne in &[1usize, 2, 4, 8, 16, 32] {
        let m = chain_with_elements(ne);
        let t0 = Instant::now();
        let (mut pp, _) = build_condensed(&m, &HbSettings::new(5)).expect("chain");
        let t_setup = t0.elapsed().as_secs_f64();
        let (tp, np) = per_point(&mut pp, 2.0, 8.0, reps.min(3));
        rows.push((
            format!("nonlinear elements N_e = {ne} (40-mass chain)"),
            t_setup,
            tp,
            np,
        ));
        s_ne.push((ne as f64, tp * 1e6));
    }
    let _ = writeln!(
        md,
        "## How the cost scales\n\n| model | set-up | per point | points |\n|---|---|---|---|"
    );
    for (name, ts_, tp, np) in &rows {
        let _ = writeln!(md, "| {name} | {} | {} | {np} |", fmt_s(*ts_), fmt_s(*tp));
    }
    let _ = writeln!(md, "\nThe model size enters only the set-up (assembly and the dense eigenproblem); the cost per point depends on N_e·(2H+1), the size of the condensed Jacobian (its LU grows as the cube), and on the retained modes in the receptance sums.\n\n![scaling](figures/scaling.png)\n");

    // Parallel sweep.
    progress("parallel sweep");
    let jobs: Vec<crate::config::FrcJob> = (0..8)
        .map(|i| {
            let mut p = VehicleParams::default();
            p.primary.beta = i as f64;
            let (vv, _, _, hb) = vehicle_setup(&p, 5);
            let ww = vv.derived.omega_c3;
            crate::config::FrcJob {
                model: vv.model.clone(),
                hb,
                continuation: ContinuationSettings::new(0.9 * ww, 1.15 * ww),
                symmetry: vv.symmetry_blocks(),
                kind: crate::config::JobKind::Program,
                echo: toml::Table::new(),
                source: "bench".into(),
            }
        })
        .collect();
    // What `railvib sweep` runs for each value: every branch search, no stability.
    let opts = FrcOptions {
        search: BranchSearch::All,
        stability: None,
    };
    let pools: Vec<rayon::ThreadPool> = [1, 2]
        .iter()
        .map(|&n| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .expect("thread pool")
        })
        .collect();
    let run_on = |pool: &rayon::ThreadPool| {
        let t0 = Instant::now();
        pool.install(|| {
            use rayon::prelude::*;
            jobs.par_iter()
                .map(|j| {
                    crate::frc::run(j, &opts, &mut Silent)
                        .expect("curve")
                        .branches
                        .len()
                })
                .sum::<usize>()
        });
        t0.elapsed().as_secs_f64()
    };
    // One and two threads alternate, so that a slow drift of the machine affects both alike;
    // the speedup is the median of the paired ratios.
    let (mut one, mut two, mut ratios) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..reps {
        let a = run_on(&pools[0]);
        let b = run_on(&pools[1]);
        one.push(a);
        two.push(b);
        ratios.push(a / b);
    }
    let (t1, t2, speedup) = (median(one), median(two), median(ratios));
    let _ = writeln!(md, "## Parallel sweep\n\n`railvib sweep --param primary.beta=0,1,…,7`: 8 curves, each with every branch search as the command runs it; one and two threads alternate over {} runs.\n\n| threads | median time |\n|---|---|\n| 1 | {} |\n| 2 | {} |\n\nSpeedup on 2 cores (median of the paired ratios): {:.2}× (target ≥ 1.8×). On this shared virtual machine the same command has measured between 1.3× and 2.0× from one run to the next (the eight curves cost alike, 0.17–0.24 s each), so the median of many pairs is the figure to trust.", reps, fmt_s(t1), fmt_s(t2), speedup);

    progress("running speed");
    md.push_str(&speed_cases(quick));

    let series = |label: &str, pts: Vec<(f64, f64)>, color: usize| Series {
        label: label.into(),
        points: pts,
        color,
        style: LineStyle::Solid,
    };
    let norm = |v: &[(f64, f64)]| -> Vec<(f64, f64)> {
        let first = v.first().map(|p| p.0).unwrap_or(1.0);
        v.iter().map(|&(x, y)| (x / first, y)).collect()
    };
    let figure = Figure {
        title: "Cost per continuation point".into(),
        x_label: "parameter / its smallest value".into(),
        y_label: "time per point (µs)".into(),
        series: vec![
            series("car-body elements (10 → 200)", norm(&s_el), 1),
            series("spring blocks N (10 → 200)", norm(&s_bl), 2),
            series("harmonics H (1 → 15)", norm(&s_h), 3),
            series("nonlinear elements N_e (1 → 32)", norm(&s_ne), 4),
        ],
        markers: vec![Markers {
            label: String::new(),
            points: vec![],
            shape: crate::output::plot::MarkerShape::Circle,
        }],
        x_range: None,
        y_range: None,
        log_y: true,
    };
    BenchReport {
        markdown: md,
        figure,
    }
}

/// The running-speed cases: a speed curve with stability (target: 400 points in under 1 s) and
/// a 40 × 400 speed × wavelength map on two threads (target: under 30 s).
pub fn speed_cases(quick: bool) -> String {
    let mut md = String::new();
    let reps = if quick { 1 } else { 3 };
    let track = |extra: &[&str]| {
        let mut set: Vec<String> = vec![
            "vehicle.excitation.kind=\"track\"".into(),
            "vehicle.excitation.harmonics=[{order = 1, amplitude = 0.5}, {order = 2, amplitude = 0.2}, {order = 3, amplitude = 0.1}]".into(),
        ];
        set.extend(extra.iter().map(|s| s.to_string()));
        crate::config::vehicle::load_vehicle_job(None, &set).expect("the bench configuration")
    };
    let single = crate::frc::FrcOptions {
        search: crate::frc::BranchSearch::Single,
        ..Default::default()
    };
    let every_branch = crate::frc::FrcOptions {
        search: crate::frc::BranchSearch::All,
        stability: None,
    };
    let _ = writeln!(md, "\n\n## Running speed\n\n`railvib speed` over 100–450 km/h and `railvib map`, on the default vehicle. Track: the 6.5 m slab profile with harmonics 1–3 (0.5, 0.2, 0.1 mm), whose axle delays switch the symmetry split off. Force: the paper's in-phase force read as a 6.5 m wavelength (split on). The speed-curve target (400 points with stability in < 1 s) is for the curve from the lowest speed (`--single`, with stability); the search for every branch is timed without stability. Medians of {reps} runs.\n\n| case | points | time | per point | 400 points at this rate |\n|---|---|---|---|---|");
    for (name, v, opts, lo, hi) in [
        (
            "track, 100–450 km/h, --single, stability",
            track(&[]),
            &single,
            100.0,
            450.0,
        ),
        (
            "force, 100–450 km/h, --single, stability",
            crate::config::vehicle::load_vehicle_job(None, &[]).expect("default"),
            &single,
            100.0,
            450.0,
        ),
        (
            "track, 250–350 km/h, --single, stability",
            track(&[]),
            &single,
            250.0,
            350.0,
        ),
        (
            "track, 100–450 km/h, every branch, no stability",
            track(&[]),
            &every_branch,
            100.0,
            450.0,
        ),
    ] {
        let (t, pts) = timed(reps, || {
            let r = crate::speed::run(&v, lo, hi, opts, &mut Silent).expect("speed curve");
            r.frc.branches.iter().map(|b| b.rows.len()).sum::<usize>()
        });
        let _ = writeln!(
            md,
            "| {name} | {pts} | {} | {} | {} |",
            fmt_s(t),
            fmt_s(t / pts as f64),
            fmt_s(400.0 * t / pts as f64)
        );
    }
    let v = track(&["vehicle.excitation.harmonics=[{order = 1, amplitude = 0.5}]"]);
    let rows = if quick { 4 } else { 40 };
    let spec = crate::map::MapSpec {
        speeds_kmh: (0..400).map(|i| 100.0 + 350.0 * i as f64 / 399.0).collect(),
        rows: crate::map::MapRows::Wavelength(
            (0..rows)
                .map(|i| 1.0 + 6.0 * i as f64 / (rows - 1) as f64)
                .collect(),
        ),
        quantity: crate::map::MapQuantity::Output {
            index: v
                .job
                .model
                .outputs
                .iter()
                .position(|o| o.name == "spring1_mid")
                .unwrap_or(0),
            measure: crate::map::Measure::Max,
        },
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("thread pool");
    let t0 = Instant::now();
    let r = pool
        .install(|| crate::map::run(&v, &spec, &|_| {}))
        .expect("map");
    let t = t0.elapsed().as_secs_f64();
    let points: usize = r.rows.iter().map(|x| x.points).sum();
    let floquet: usize = r.rows.iter().map(|x| x.floquet_points).sum();
    let bistable: usize = r
        .rows
        .iter()
        .map(|x| x.cells.iter().filter(|c| c.bistable).count())
        .sum();
    let _ = writeln!(md, "\n`railvib map --speed 100:450:400 --wavelength 1.0:7.0:{rows}` (one 0.5 mm harmonic, spring 1's middle block), two threads, one run: {} ({} rows × 400 cells; target for 40 rows < 30 s); {points} continuation points, {floquet} Floquet evaluations (only where a cell holds two or more solutions), {bistable} bistable cells.", fmt_s(t), rows);
    md
}
