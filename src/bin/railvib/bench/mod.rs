//! `railvib bench`: whole-job benchmarks against the alternatives, measured in one run, and
//! the Markdown report `docs/performance.md` with its scaling plot.
//!
//! Every timing is a median over repetitions (or, for the slow baselines, the total of one
//! run over a fixed set of frequencies); ratios are formed from numbers measured in the same
//! run. The report states the machine and the settings.
//!
//! The benchmarks belong to the binary, not to the library: they use the library only
//! through its public interface. One file per section of the report:
//! - this file: the shared helpers and [`run`], the whole report in order (kernels, the
//!   default vehicle's curve and continuation in β, the limit, condensed against full order,
//!   against time integration, stability and `verify`);
//! - [`baselines`]: the full-order and fixed-frequency baselines the condensed solver is set
//!   against;
//! - [`stability`]: the curves without and with stability (`--only stability`);
//! - [`scaling`]: the cost against the model's size, the parallel sweep and the figure;
//! - [`speed`]: running speed, `speed` curves and a `map` (`--only speed`);
//! - [`hill`]: the Hill exponents against the exact monodromy on curves (`--only hill`);
//! - [`fe`]: the FE-scale car body from Matrix Market files (`--only fe`);
//! - [`track`]: the same `speed` curve on the rigid rail and on the flexible track
//!   (`--only track`).

pub(crate) mod baselines;
pub(crate) mod fe;
pub(crate) mod hill;
pub(crate) mod scaling;
pub(crate) mod speed;
pub(crate) mod stability;
pub(crate) mod track;

use baselines::{condensed_solutions, rayleigh_vehicle, sparse_full_order_solve};
use faer::Mat;
use railvib::continuation::{solve_at, trace, ContinuationSettings, Scaling, Silent};
use railvib::harmonic::hb::{
    build_condensed, build_full_order, full_response, HbProblem, HbSettings,
};
use railvib::harmonic::newton::NewtonSettings;
use railvib::model::vehicle::{Vehicle, VehicleParams};
use railvib::modes::modal::ModeSelection;
use railvib::output::plot::Figure;
use railvib::reference::timedomain::TimeSettings;
use std::fmt::Write;
use std::time::Instant;

pub(crate) use speed::speed_cases;
pub(crate) use stability::stability_sections;
use stability::{beside_the_curve, vehicle_stability};
pub(crate) use track::track_cases;

/// Median of a sample of seconds.
pub(crate) fn median(mut v: Vec<f64>) -> f64 {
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
pub(crate) fn timed<T>(reps: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut times = Vec::with_capacity(reps);
    let mut last = None;
    for _ in 0..reps.max(1) {
        let t0 = Instant::now();
        last = Some(f());
        times.push(t0.elapsed().as_secs_f64());
    }
    (median(times), last.expect("at least one repetition"))
}

/// The vehicle of `p` with `h` harmonics and 53 modes (or every DOF, if fewer), condensed: the
/// vehicle, the condensed problem, its modes and the settings.
pub(crate) fn vehicle_setup(
    p: &VehicleParams,
    h: usize,
) -> (
    Vehicle,
    railvib::harmonic::hb::CondensedHb,
    railvib::modes::modal::ModalBasis,
    HbSettings,
) {
    let v = Vehicle::build(p).expect("benchmark vehicles are valid");
    let mut s = HbSettings::new(h);
    s.modes = ModeSelection::Count(53.min(v.dofs.total));
    let (prob, modes) = build_condensed(&v.model, &s).expect("benchmark vehicles build");
    (v, prob, modes, s)
}

/// A time `t` (s) in s, ms or µs, three significant decimals.
pub(crate) fn fmt_s(t: f64) -> String {
    if t >= 1.0 {
        format!("{t:.3} s")
    } else if t >= 1e-3 {
        format!("{:.3} ms", t * 1e3)
    } else {
        format!("{:.2} µs", t * 1e6)
    }
}

/// What the benchmark measured, as Markdown, and the scaling figure.
pub(crate) struct BenchReport {
    /// The report, `docs/performance.md`.
    pub markdown: String,
    /// Time per continuation point against the model's size (`docs/figures/scaling.*`).
    pub figure: Figure,
}

/// The machine, compiler and date the report was measured on.
pub(crate) fn machine() -> String {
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

/// Runs every benchmark; `quick` uses fewer repetitions, frequencies and model sizes.
pub(crate) fn run(quick: bool, progress: &dyn Fn(&str)) -> BenchReport {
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
    let rec = railvib::condense::receptance::Receptance::new(
        &v.model.system,
        &modes,
        &att,
        5,
        railvib::condense::receptance::ReceptanceMethod::Modal,
        true,
    )
    .expect("receptance");
    let mut blocks = railvib::condense::receptance::CondensedBlocks::new(5, 8);
    let (t_rec, _) = timed(500, || rec.condensed(w, &mut blocks).expect("receptance"));
    let mut r = vec![0.0; n];
    let mut jx = Mat::<f64>::zeros(n, n);
    let mut jw = vec![0.0; n];
    let mut aft = railvib::harmonic::aft::AftPlan::new(5, 21).expect("plan");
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
        railvib::linalg::lu_solve_in_place(&bordered, &mut y).is_ok()
    });
    let fp =
        railvib::analysis::stability::FloquetProblem::new(&modes, &att, &v.model.elements, 5, true);
    let (t_floq, _) = timed(if quick { 3 } else { 9 }, || {
        fp.floquet(
            &x_lin,
            w,
            &railvib::analysis::stability::StabilitySettings::default(),
        )
        .expect("multipliers of the linear orbit")
        .max_abs
    });
    let fp_split = fp.clone().with_symmetry(&v.symmetry_blocks());
    let (t_floq_split, split_check) = timed(if quick { 3 } else { 9 }, || {
        fp_split
            .floquet(
                &x_lin,
                w,
                &railvib::analysis::stability::StabilitySettings::default(),
            )
            .expect("multipliers of the linear orbit")
    });
    let whole_check = fp
        .floquet(
            &x_lin,
            w,
            &railvib::analysis::stability::StabilitySettings::default(),
        )
        .expect("multipliers of the linear orbit");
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
        let lens = railvib::jobs::parameter::ScaledLens::new(
            prob.clone(),
            w,
            beta_ref,
            railvib::jobs::parameter::LensKind::Elements,
        )
        .expect("the benchmark lens builds");
        railvib::continuation::trace_problem(lens, &cb, &mut Silent).expect("the β curve traces")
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
    let steps =
        railvib::jobs::verify::stepped_sweep(&v.model, &modes, &omegas, 5, &ts, &mut |_, _| {});
    let t_ti = t0.elapsed().as_secs_f64();
    let periods: usize = steps.iter().map(|s| s.periods).sum();
    let agree = steps
        .iter()
        .zip(&sols)
        .zip(&omegas)
        .map(|((s, x), &om)| {
            let hb = prob.outputs(x, om).expect("outputs");
            let a = railvib::harmonic::response::PeriodicResponse {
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
        let res = railvib::jobs::verify::verify_at(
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
    let _ = writeln!(md, "Each point costs one monodromy integration over the period at N/2 and at N steps and the eigenvalues of both; points run in parallel. A lightly damped structure has all its multipliers close to the unit circle, so no partial method (power or Arnoldi iterations) separates them, and every multiplier is computed. What brings the cost near the curve's is the vehicle's symmetry: on a symmetric orbit the monodromy is block-diagonal over the invariant subsystems ({split_sizes} states instead of {}), which divides the integration by about 4 and the eigenvalue solves by about 20 (see the kernel rows). A symmetry-breaking branch keeps part of the symmetry (the paper preset's leave the fore–aft mirror and keep each bogie's flip), and its monodromy is split over the subsystems it still keeps apart; an orbit that keeps none gets the whole monodromy.\n", 2 * hm);

    beside_the_curve(quick, reps, &vs, progress, &mut md);

    let series = scaling::scaling(quick, reps, progress, &mut md);
    scaling::parallel_sweep(reps, progress, &mut md);

    progress("running speed");
    md.push_str(&speed_cases(quick));

    progress("flexible track");
    md.push_str(&track_cases(quick));

    BenchReport {
        markdown: md,
        figure: scaling::figure(&series),
    }
}
