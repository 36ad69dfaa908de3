//! The FE-scale benchmark (`railvib bench --only fe`, and a section of the full bench): the
//! beam-frame car body of [`railvib::structure::fe`] at 10³, 10⁴ and 10⁵ DOFs, from its Matrix Market files
//! to a traced curve. For each size: the set-up (reading the `.mtx` files, the sparse
//! eigensolve of 50 modes, the residual flexibility), its peak memory, and the cost per
//! continuation point; the dense path beside it where it fits.

use railvib::continuation::{trace, ContinuationSettings, Silent};
use railvib::harmonic::hb::{build_condensed, HbProblem};
use std::fmt::Write;
use std::time::Instant;

/// Peak resident memory of this process since the last [`reset_peak`] (bytes): `VmHWM` of
/// `/proc/self/status`; `None` where that cannot be read.
pub(crate) fn peak_memory() -> Option<u64> {
    let t = std::fs::read_to_string("/proc/self/status").ok()?;
    let kb: u64 = t
        .lines()
        .find(|l| l.starts_with("VmHWM:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()?;
    Some(kb * 1024)
}

/// Resets the peak resident memory to the current one (`5` into `/proc/self/clear_refs`,
/// Linux ≥ 4.0). Returns false where that is not possible, and the peaks are then cumulative.
pub(crate) fn reset_peak() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

/// One measured size.
#[derive(Debug, Clone)]
pub(crate) struct FeBenchRow {
    pub dofs: usize,
    pub solver: &'static str,
    /// Reading the configuration and its `.mtx` files (s).
    pub read: f64,
    /// Modal analysis and condensed receptance (s).
    pub condense: f64,
    /// Peak resident memory of the set-up (bytes), if measured.
    pub peak: Option<u64>,
    /// Median cost per continuation point (s) and the points of the curve.
    pub per_point: f64,
    pub points: usize,
    /// The same curve time per Newton iteration (s), and the iterations of the curve: the
    /// like-for-like cost, independent of how many points and corrector steps the curve of
    /// each body needs.
    pub per_iteration: f64,
    pub iterations: usize,
    /// Median time of one condensed residual-and-Jacobian evaluation (receptance blocks, AFT,
    /// assembly) at a point of the curve, with Ω alternating so that no cached block is
    /// reused (s).
    pub evaluation: f64,
    /// Stored entries of the matrices (K).
    pub nnz: usize,
    /// Median time of one evaluation of the condensed blocks `BᵀH(kΩ)B`, `BᵀH(kΩ)P` for
    /// k = 0..H (s): the modal sum, and the direct sparse LU per harmonic
    /// ([`super::direct`]) where measured (up to [`DIRECT_BENCH_DOFS`]).
    pub modal_eval: Option<f64>,
    pub direct_eval: Option<f64>,
}

/// Largest body whose direct (sparse LU) evaluation the bench times.
pub const DIRECT_BENCH_DOFS: usize = 20_000;

/// Median times of one condensed evaluation, modal and direct (see [`FeBenchRow`]), at Ω in
/// the middle of the curve's range. The direct receptance is timed with `C = 10⁻³·M + 10⁻⁴·K`
/// (the factorisation's cost depends on the pattern of K ∪ M ∪ C, not on the values).
fn eval_costs(
    job: &railvib::config::FrcJob,
    modes: &railvib::modes::modal::ModalBasis,
) -> (f64, f64) {
    use railvib::condense::receptance::{CondensedBlocks, Receptance, ReceptanceMethod};
    let sys = &job.model.system;
    let att = job.model.attachments();
    let h = job.hb.harmonics;
    let ne = att.elements.len();
    let omega = 0.5 * (job.continuation.omega_start + job.continuation.omega_end);
    let rec = Receptance::new(sys, modes, &att, h, ReceptanceMethod::Modal, true)
        .expect("the modal receptance of the generated model");
    let mut out = CondensedBlocks::new(h, ne);
    let modal = median(
        (0..201)
            .map(|_| {
                let t = Instant::now();
                rec.condensed(omega, &mut out).expect("finite");
                t.elapsed().as_secs_f64()
            })
            .collect(),
    );
    let (m, k, _) = sys.to_sparse_matrices();
    let c = railvib::modes::lanczos::add_scaled(
        &railvib::modes::lanczos::add_scaled(&m, &m, -1.0 + 1e-3),
        &k,
        1e-4,
    );
    let n = sys.dofs();
    let loads = faer::Mat::<num_complex::Complex64>::from_fn(n, 1, |i, _| {
        num_complex::Complex64::new(if i == 0 { 1.0 } else { 0.0 }, 0.0)
    });
    let zeros = |len: usize| vec![0.0; len];
    let d = railvib::condense::sparse_direct::SparseDirect::new(
        &k,
        &m,
        Some(&c),
        att.elements.clone(),
        att.outputs.clone(),
        loads,
        [
            zeros(ne * ne),
            zeros(ne),
            zeros(att.outputs.len() * ne),
            zeros(att.outputs.len()),
        ],
    )
    .expect("the symbolic LU");
    let mut load_index = vec![None; h + 1];
    load_index[1] = Some(0);
    let direct = median(
        (0..3)
            .map(|_| {
                let t = Instant::now();
                d.blocks(omega, &load_index, Some(&mut out), None)
                    .expect("regular");
                t.elapsed().as_secs_f64()
            })
            .collect(),
    );
    (modal, direct)
}

/// Median time of one residual-and-Jacobian evaluation of `prob` at `(x, omega)`, Ω
/// alternating by 1e-9 relative so that the receptance blocks are evaluated every time.
fn evaluation_cost(prob: &mut impl HbProblem, x: &[f64], omega: f64) -> f64 {
    let n = prob.unknowns();
    let (mut r, mut jw) = (vec![0.0; n], vec![0.0; n]);
    let mut jx = faer::Mat::<f64>::zeros(n, n);
    let mut flip = false;
    median(
        (0..201)
            .map(|_| {
                flip = !flip;
                let w = if flip { omega } else { omega * (1.0 + 1e-9) };
                let t = Instant::now();
                prob.residual_and_jacobian(x, w, &mut r, &mut jx, &mut jw)
                    .expect("an evaluation on the curve");
                t.elapsed().as_secs_f64()
            })
            .collect(),
    )
}

pub(crate) fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Measures the body at each size of `sizes` (ascending); the dense path too where
/// `dense_max ≥ n`. `reps` curve repetitions for the per-point median.
pub(crate) fn measure(
    sizes: &[usize],
    dense_max: usize,
    reps: usize,
    progress: &dyn Fn(&str),
) -> Vec<FeBenchRow> {
    let mut rows = Vec::new();
    for &n in sizes {
        let body = railvib::structure::fe::FrameBody::with_dofs(n);
        let dir = std::env::temp_dir().join(format!("railvib-fe-bench-{}-{n}", std::process::id()));
        railvib::structure::fe::write_example(&dir, &body, 50, 0.02, 1e4).expect("temporary files");
        let mut solvers = vec![("sparse", "\"sparse\"")];
        if body.dofs() <= dense_max {
            solvers.push(("dense", "\"dense\""));
        }
        for (name, value) in solvers {
            progress(&format!("fe {} DOFs, {name}", body.dofs()));
            reset_peak();
            let t0 = Instant::now();
            let job = railvib::config::load_system_job(
                &dir.join("fe.toml"),
                &[format!("modal.eigensolver={value}")],
            )
            .expect("the generated configuration loads");
            let read = t0.elapsed().as_secs_f64();
            let nnz = job
                .model
                .system
                .sparse()
                .map(|p| p.stiffness.compute_nnz())
                .unwrap_or(0);
            let t1 = Instant::now();
            let (mut prob, _modes) =
                build_condensed(&job.model, &job.hb).expect("the generated model condenses");
            let condense = t1.elapsed().as_secs_f64();
            let peak = peak_memory();
            let c =
                ContinuationSettings::new(job.continuation.omega_start, job.continuation.omega_end);
            let mut per = Vec::new();
            let mut per_it = Vec::new();
            let (mut points, mut iterations) = (0, 0);
            let mut branch = None;
            for _ in 0..reps.max(1) {
                let t = Instant::now();
                let b = trace(&mut prob, &c, &mut Silent).expect("the curve traces");
                let elapsed = t.elapsed().as_secs_f64();
                points = b.points.len();
                iterations = b.stats.newton_iterations;
                per.push(elapsed / points as f64);
                per_it.push(elapsed / iterations.max(1) as f64);
                branch = Some(b);
            }
            let branch = branch.expect("at least one curve");
            let middle = &branch.points[branch.points.len() / 2];
            let evaluation = evaluation_cost(&mut prob, &middle.unknowns, middle.omega);
            let (modal_eval, direct_eval) = if name == "sparse" && body.dofs() <= DIRECT_BENCH_DOFS
            {
                progress(&format!("fe {} DOFs, receptance evaluations", body.dofs()));
                let (a, b) = eval_costs(&job, &_modes);
                (Some(a), Some(b))
            } else {
                (None, None)
            };
            rows.push(FeBenchRow {
                dofs: body.dofs(),
                solver: name,
                read,
                condense,
                peak,
                per_point: median(per),
                points,
                per_iteration: median(per_it),
                iterations,
                evaluation,
                nnz,
                modal_eval,
                direct_eval,
            });
            drop(job);
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
    rows
}

/// The rows as a Markdown section.
pub(crate) fn markdown(rows: &[FeBenchRow], reps: usize) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "## FE scale: the beam-frame car body from Matrix Market files\n\n`railvib fe` body \
         (16 nodes per ring, 6 DOFs per node), 50 modes with residual correction, 4 cubic \
         supports, H = 3, one thread. Set-up = reading the `.mtx` files + modal analysis + \
         condensed receptance; peak = VmHWM of the set-up; per point = median over {reps} \
         curves of the curve time over its points; per Newton iteration = the same over the \
         curve's Newton iterations (each body's frequency range holds its own resonances, so \
         the curves differ in points and in corrector steps: this column and the next are the \
         like-for-like costs); residual + Jacobian = median of one condensed evaluation at \
         the middle point of the curve.\n"
    );
    let _ = writeln!(
        md,
        "| DOFs | nnz(K) | eigensolver | read | modes + receptance | set-up | peak memory | per point | points | per Newton iteration | iterations | residual + Jacobian |\n|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for r in rows {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.3} s | {:.3} s | {:.3} s | {} | {:.1} µs | {} | {:.1} µs | {} | {:.2} µs |",
            r.dofs,
            r.nnz,
            r.solver,
            r.read,
            r.condense,
            r.read + r.condense,
            r.peak
                .map(|b| format!("{:.0} MiB", b as f64 / (1u64 << 20) as f64))
                .unwrap_or_else(|| "n/a".into()),
            r.per_point * 1e6,
            r.points,
            r.per_iteration * 1e6,
            r.iterations,
            r.evaluation * 1e6
        );
    }
    let _ = writeln!(
        md,
        "\nOne evaluation of the condensed blocks (k = 0..H), median: the modal sum against the \
         direct receptance (one sparse complex LU of K − (kΩ)²M + ikΩC per harmonic, \
         symbolic factorisation shared, C = 1e-3 M + 1e-4 K):\n\n| DOFs | modal | direct | \
         ratio |\n|---|---|---|---|"
    );
    for r in rows {
        if let (Some(a), Some(b)) = (r.modal_eval, r.direct_eval) {
            let _ = writeln!(
                md,
                "| {} | {:.2} µs | {:.1} ms | {:.0} |",
                r.dofs,
                a * 1e6,
                b * 1e3,
                b / a
            );
        }
    }
    md
}
