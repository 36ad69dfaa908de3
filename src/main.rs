//! `railvib`: the command-line interface, a thin layer over the library.
//!
//! Exit codes: 0 success; 1 bad input or an I/O failure (nothing is written); 2 the run
//! started but stopped early (every point computed so far is written, and the reason is
//! printed and stored in the JSON).

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use railvib::config::{self, Loaded};
use railvib::continuation::{BranchPoint, ContinuationObserver};
use railvib::frc::BranchSearch;
use railvib::modal::ModalBasis;
use railvib::output::{engineering as eng_out, frc as frc_out, vehicle as veh_out, FileSet};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "railvib",
    version,
    about = "Nonlinear steady-state vibration of railway vehicles by condensed harmonic balance and arc-length continuation",
    after_help = "Without CONFIG, every command uses the embedded CRH3-like default vehicle.\n\
                  Exit codes: 0 success; 1 bad input (a bad command line too) or I/O failure \
                  (nothing written); \
                  2 a continuation stopped early (the points computed so far are written)."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Args, Clone)]
struct Common {
    /// Configuration file (TOML): a general `[system]` or a vehicle; the default vehicle when
    /// omitted.
    config: Option<PathBuf>,
    /// Output directory (created if needed).
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Override a configuration key: --set section.key=value (repeatable); a vehicle key may
    /// omit the leading `vehicle.` (--set primary.beta=7).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Trace the frequency-response curve (every branch) and write frc.csv,
    /// frc_harmonics.csv, frc.json, frc.svg and frc.png.
    Frc {
        #[command(flatten)]
        common: Common,
        /// Trace only the branch that starts at omega_start.
        #[arg(long)]
        single: bool,
        /// Skip the Floquet stability of the points (no `stable` column, no dashed stretches).
        #[arg(long)]
        no_stability: bool,
    },
    /// Print and write the natural frequencies (modes.csv, modes.json); for a vehicle each mode
    /// is labelled by where its kinetic energy sits, B1–B5 are set beside the paper's Table 1, and
    /// the car body's own free–free modes are written as FE modal data (carbody_modes.csv,
    /// carbody_shapes.csv, the layout that [vehicle.body.modal_data] reads).
    Modes {
        #[command(flatten)]
        common: Common,
    },
    /// Write an FE example: a 3-D beam-frame car body at about --dofs DOFs as mass.mtx and
    /// stiffness.mtx (Matrix Market), and fe.toml, a configuration with cubic springs at the
    /// four supports that uses them (docs/fe-scale.md).
    Fe {
        /// Approximate number of DOFs (16 nodes per ring, 6 DOFs per node).
        #[arg(long, default_value_t = 1056)]
        dofs: usize,
        /// Retained modes in fe.toml.
        #[arg(long, default_value_t = 50)]
        modes: usize,
        /// Leave the support springs out of K (a free-free body, six rigid-body modes).
        #[arg(long)]
        free: bool,
        /// Output directory.
        #[arg(long, default_value = "out/fe")]
        out: PathBuf,
    },
    /// Trace one curve per point of a parameter grid, in parallel, and overlay them
    /// (sweep.csv, sweep.json, sweep.svg, sweep.png, manifest.json; one result per point in
    /// points/). With --shard, run one shard only and leave the merge to `railvib merge`.
    Sweep {
        #[command(flatten)]
        common: Common,
        /// KEY=v1,v2,… or KEY=a:b:n (n values from a to b), repeatable; a vehicle key may omit
        /// the leading `vehicle.` (primary.beta=0:12:25).
        #[arg(
            long,
            value_name = "KEY=V1,V2,...|KEY=A:B:N",
            required_unless_present = "points"
        )]
        param: Vec<String>,
        /// Pair the i-th values of every --param instead of taking every combination.
        #[arg(long)]
        zip: bool,
        /// The points from a CSV file: a header of keys, then one point per row.
        #[arg(long, value_name = "FILE.csv", conflicts_with_all = ["param", "zip"])]
        points: Option<PathBuf>,
        /// Run only shard I of N (0 ≤ I < N): the contiguous slice of points ⌊I·P/N⌋..⌊(I+1)·P/N⌋.
        #[arg(long, value_name = "I/N")]
        shard: Option<String>,
        /// Skip the points whose result exists with the same config hash.
        #[arg(long)]
        resume: bool,
        /// Parallel jobs (default: every core).
        #[arg(long)]
        jobs: Option<usize>,
        /// Compute the Floquet stability of every point (dashed unstable stretches).
        #[arg(long)]
        stability: bool,
    },
    /// Check that every point of a sharded sweep is present in DIR... and write the combined
    /// files exactly as an unsharded sweep would.
    Merge {
        /// Output directories of the shards (one shared directory is enough).
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Where the combined files go.
        #[arg(long, default_value = "out")]
        out: PathBuf,
    },
    /// Continue the response at a fixed frequency (--at) in any numeric configuration key
    /// (--param KEY=START:END), through its folds, with stability; write continue.csv,
    /// continue.json, continue.svg and continue.png.
    Continue {
        #[command(flatten)]
        common: Common,
        /// The key and its range, e.g. primary.beta=0:12.
        #[arg(long, value_name = "KEY=START:END")]
        param: railvib::parameter::ParamRange,
        /// Frequency: ω/ω_c3 for a vehicle (rad/s with --rad-s), rad/s otherwise.
        #[arg(long, value_name = "OMEGA")]
        at: f64,
        /// Read --at in rad/s for a vehicle too.
        #[arg(long)]
        rad_s: bool,
        /// Skip the Floquet stability of the points.
        #[arg(long)]
        no_stability: bool,
        /// Rebuild the model at every value (the generic lens) even where an analytic one
        /// applies.
        #[arg(long)]
        rebuild: bool,
    },
    /// Trace the folds of the frequency response over any numeric configuration key
    /// (--param KEY=START:END) in the (key, Ω) plane, with the cusps where a pair of folds is
    /// born; write folds.csv, folds.json, folds.svg and folds.png.
    Folds {
        #[command(flatten)]
        common: Common,
        /// The key and its range, e.g. primary.beta=2:12.
        #[arg(long, value_name = "KEY=START:END")]
        param: railvib::parameter::ParamRange,
        /// Values of the key where the frequency response is searched for folds: the two
        /// ends and evenly spaced values between.
        #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u16).range(2..=64))]
        seeds: u16,
        /// Multiplies the fold curves' continuation steps (0.5 halves them).
        #[arg(long, default_value_t = 1.0)]
        step_factor: f64,
        /// Rebuild the model at every value even where an exact family applies.
        #[arg(long)]
        rebuild: bool,
    },
    /// Check harmonic-balance solutions against direct time integration of the full model:
    /// at one frequency (--at) every solution there, or a stepped-frequency sweep (--sweep).
    Verify {
        #[command(flatten)]
        common: Common,
        /// Frequency to check: ω/ω_c3 for a vehicle (rad/s with --rad-s), rad/s otherwise.
        #[arg(long, value_name = "OMEGA")]
        at: Option<f64>,
        /// Read --at in rad/s for a vehicle too.
        #[arg(long)]
        rad_s: bool,
        /// Start the integration from rest instead of the harmonic-balance orbit.
        #[arg(long)]
        from_rest: bool,
        /// A stepped-frequency time simulation over the configured range, `up` or `down`,
        /// carrying the state from step to step, overlaid on the harmonic-balance curve.
        #[arg(long, value_name = "up|down")]
        sweep: Option<String>,
        /// Frequencies of the sweep.
        #[arg(long, default_value_t = 41)]
        points: usize,
        /// Time steps per period.
        #[arg(long)]
        steps: Option<usize>,
        /// With --at: find the exact periodic orbit of the full model by shooting (Newton on
        /// the period map) from each solution, and compare it with the harmonic balance.
        #[arg(long)]
        shooting: bool,
        /// Most periods per frequency.
        #[arg(long)]
        periods: Option<usize>,
    },
    /// Trace the response over running speed (km/h) with every branch and stability, and mark
    /// where a harmonic of the base frequency meets B1–B5 or a surge mode (speed.csv,
    /// speed_harmonics.csv, speed.json, speed.svg, speed.png); vehicles only.
    Speed {
        #[command(flatten)]
        common: Common,
        /// Lowest speed (km/h).
        #[arg(long, default_value_t = 100.0)]
        from: f64,
        /// Highest speed (km/h).
        #[arg(long, default_value_t = 450.0)]
        to: f64,
        /// Trace only the branch that starts at --from.
        #[arg(long)]
        single: bool,
        /// Skip the Floquet stability of the points.
        #[arg(long)]
        no_stability: bool,
    },
    /// Map an output's amplitude over speed × wavelength (or × wheel order), in parallel, with
    /// the bistable cells marked (map.csv, map.json, map.svg, map.png); vehicles only.
    Map {
        #[command(flatten)]
        common: Common,
        /// Speeds FROM:TO:N (km/h).
        #[arg(long, default_value = "100:450:100")]
        speed: String,
        /// Wavelengths FROM:TO:M (m), for kind = "track" or "force".
        #[arg(long)]
        wavelength: Option<String>,
        /// Wheel orders FROM:TO, for kind = "wheel".
        #[arg(long)]
        order: Option<String>,
        /// The output mapped (default spring1_mid, or spring1 for the static spring), or an
        /// engineering quantity: coil_stress, spring1_force_max, carbody_acc_max, carbody_wz, …
        #[arg(long)]
        output: Option<String>,
        /// `max` (max |x(t)|, default) or `a1` (|first harmonic|).
        #[arg(long, default_value = "max")]
        measure: String,
        /// Parallel jobs (default: every core).
        #[arg(long)]
        jobs: Option<usize>,
    },
    /// Benchmark whole jobs against their alternatives and regenerate docs/performance.md
    /// (and docs/figures/scaling.{svg,png}).
    Bench {
        /// Fewer repetitions, frequencies and model sizes (about a minute).
        #[arg(long)]
        quick: bool,
        /// Run one section only and write it to `<out>/performance-<SECTION>.md` (no figure):
        /// `stability` (the curves without and with stability), `speed` (running speed:
        /// `speed` curves and a `map`) or `fe` (the FE-scale car body at 10³, 10⁴, 10⁵ DOFs,
        /// written to `<out>/fe-bench.md`); performance.md is left alone.
        #[arg(long, value_name = "SECTION")]
        only: Option<String>,
        /// Directory of the report.
        #[arg(long, default_value = "docs")]
        out: PathBuf,
    },
    /// Regenerate the paper's Figs 3–10 on the `paper` preset (figNN.csv, figNN.svg,
    /// figNN.png) and summary.json with the numbers the paper states.
    Paper {
        /// Output directory (created if needed).
        #[arg(long, default_value = "out/paper")]
        out: PathBuf,
        /// Override a key of every curve: --set section.key=value (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
        /// Compute the Floquet stability of every point (dashed unstable stretches).
        #[arg(long)]
        stability: bool,
    },
}

/// A progress bar on stderr (hidden when stderr is not a terminal or with --quiet).
struct Progress {
    bar: ProgressBar,
    points: usize,
}

impl Progress {
    fn new(quiet: bool) -> Self {
        let bar = if quiet {
            ProgressBar::hidden()
        } else {
            ProgressBar::new(1000)
        };
        bar.set_style(
            ProgressStyle::with_template("{spinner} [{bar:40}] {percent:>3}% {msg} ({elapsed})")
                .expect("a valid template")
                .progress_chars("=> "),
        );
        Self { bar, points: 0 }
    }
}

impl ContinuationObserver for Progress {
    fn point(&mut self, point: &BranchPoint, progress: f64) {
        self.points += 1;
        self.bar.set_position((progress * 1000.0) as u64);
        if self.points % 16 == 0 {
            self.bar.set_message(format!(
                "Ω = {:.6} rad/s, {} points",
                point.omega, self.points
            ));
        }
    }
}

enum Finish {
    Complete,
    Partial,
}

fn title_of(config: &Option<PathBuf>, loaded: &Loaded) -> String {
    match config {
        Some(p) => p
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
        None => match loaded.vehicle() {
            Some(_) => "default vehicle".into(),
            None => String::new(),
        },
    }
}

fn report_vehicle(v: &railvib::model::vehicle::Vehicle) {
    let d = &v.derived;
    eprintln!(
        "vehicle: {} DOFs, ω_c3 = {:.4} Hz, m_s = {:.2} kg, x0 = {:.3} mm, W = {:.1} kN, P = {:.1} N, K_p3 = {:.4e} N/m³",
        v.dofs.total,
        d.omega_c3 / (2.0 * std::f64::consts::PI),
        d.spring_mass,
        d.x0 * 1e3,
        d.axle_load / 1e3,
        d.amplitude,
        d.cubic
    );
}

fn commit(files: FileSet, out: &Path) -> Result<()> {
    let written = files
        .commit(out)
        .with_context(|| format!("cannot write the results to {}", out.display()))?;
    for p in &written {
        eprintln!("wrote {}", p.display());
    }
    Ok(())
}

fn options(single: bool, stability: bool) -> railvib::frc::FrcOptions {
    railvib::frc::FrcOptions {
        search: if single {
            BranchSearch::Single
        } else {
            BranchSearch::All
        },
        stability: stability.then(railvib::stability::StabilitySettings::default),
    }
}

fn run_frc(c: &Common, single: bool, stability: bool) -> Result<Finish> {
    let loaded = config::load(c.config.as_deref(), &c.set)?;
    if let Some(v) = loaded.vehicle() {
        report_vehicle(v);
    }
    let mut progress = Progress::new(c.quiet);
    let result = railvib::frc::run(loaded.job(), &options(single, stability), &mut progress)?;
    progress.bar.finish_and_clear();
    let files = railvib::output::frc_job::files(&loaded, &result, &title_of(&c.config, &loaded))?;
    commit(files, &c.out)?;
    let points: usize = result.branches.iter().map(|b| b.rows.len()).sum();
    let folds: usize = result.branches.iter().map(|b| b.branch.stats.folds).sum();
    let newton: usize = result
        .branches
        .iter()
        .map(|b| b.branch.stats.newton_iterations)
        .sum();
    eprintln!(
        "{} branch(es), {points} points, {folds} folds, {newton} Newton iterations in {:.3} s ({} receptance, {} unknowns)",
        result.branches.len(),
        result.wall_time,
        result.info.receptance,
        result.info.unknowns
    );
    for (i, b) in result.branches.iter().enumerate() {
        eprintln!(
            "  branch {i}: {} points, {}",
            b.rows.len(),
            b.origin.describe()
        );
    }
    match result.failure() {
        None if result
            .branches
            .iter()
            .all(|b| b.branch.outcome.is_complete()) =>
        {
            Ok(Finish::Complete)
        }
        None => {
            eprintln!("railvib: a continuation stopped at continuation.max_points");
            eprintln!("railvib: every point computed before is written");
            Ok(Finish::Partial)
        }
        Some(e) => {
            eprintln!("railvib: a continuation stopped early: {e}");
            eprintln!("railvib: every point computed before is written");
            Ok(Finish::Partial)
        }
    }
}

fn run_continue(
    c: &Common,
    param: &railvib::parameter::ParamRange,
    at: f64,
    rad_s: bool,
    stability: bool,
    rebuild: bool,
) -> Result<Finish> {
    let loaded = config::load(c.config.as_deref(), &c.set)?;
    let scale = loaded
        .vehicle()
        .map(|v| v.derived.omega_c3)
        .filter(|_| !rad_s)
        .unwrap_or(1.0);
    let omega = at * scale;
    if !(omega.is_finite() && omega > 0.0) {
        bail!("--at must give a finite frequency > 0, got {at}");
    }
    let build = |p: f64| {
        let mut set = c.set.clone();
        set.push(format!("{}={p:?}", param.key));
        config::load(c.config.as_deref(), &set)
            .map(|l| l.job().clone())
            .map_err(|e| e.to_string())
    };
    let job = railvib::parameter::ContinueJob {
        range: param.clone(),
        omega,
        build: &build,
        force_rebuild: rebuild,
        stability: stability.then(railvib::stability::StabilitySettings::default),
    };
    let mut progress = Progress::new(c.quiet);
    let result = railvib::parameter::run(&job, &mut progress)?;
    progress.bar.finish_and_clear();
    let files = railvib::output::param::continue_files(&result, &title_of(&c.config, &loaded))?;
    commit(files, &c.out)?;
    eprintln!(
        "{} points, {} folds in {:.3} s ({} lens; tracing {:.3} s)",
        result.rows.len(),
        result.branch.stats.folds,
        result.wall_time,
        serde_json::to_value(result.lens)?.as_str().unwrap_or("?"),
        result.trace_time
    );
    match result.failure() {
        None if result.branch.outcome.is_complete() => Ok(Finish::Complete),
        None => {
            eprintln!("railvib: the continuation stopped at continuation.max_points");
            eprintln!("railvib: every point computed before is written");
            Ok(Finish::Partial)
        }
        Some(e) => {
            eprintln!("railvib: the continuation stopped early: {e}");
            eprintln!("railvib: every point computed before is written");
            Ok(Finish::Partial)
        }
    }
}

fn run_folds(
    c: &Common,
    param: &railvib::parameter::ParamRange,
    seeds: usize,
    step_factor: f64,
    rebuild: bool,
) -> Result<Finish> {
    if !(step_factor.is_finite() && step_factor > 0.0 && step_factor <= 1.0) {
        bail!("--step-factor must lie in (0, 1], got {step_factor}");
    }
    let loaded = config::load(c.config.as_deref(), &c.set)?;
    let omega_c3 = loaded.vehicle().map(|v| v.derived.omega_c3);
    let build = |p: f64| {
        let mut set = c.set.clone();
        set.push(format!("{}={p:?}", param.key));
        config::load(c.config.as_deref(), &set)
            .map(|l| l.job().clone())
            .map_err(|e| e.to_string())
    };
    let job = railvib::folds::FoldsJob {
        range: param.clone(),
        build: &build,
        seeds,
        force_rebuild: rebuild,
        step_factor,
    };
    let mut progress = Progress::new(c.quiet);
    let result = railvib::folds::run(&job, &mut progress)?;
    progress.bar.finish_and_clear();
    let title = title_of(&c.config, &loaded);
    let files = railvib::output::folds::folds_files(&result, &title, omega_c3)?;
    commit(files, &c.out)?;
    let points: usize = result.curves.iter().map(|k| k.points.len()).sum();
    let branch_point_curves = result
        .curves
        .iter()
        .filter(|k| k.kind == railvib::folds::CurveKind::BranchPoint)
        .count();
    eprintln!(
        "{} fold curve(s), {branch_point_curves} branch-point curve(s), {points} points, {} cusp(s), {} turning point(s) in {:.3} s ({} family; curves {:.3} s)",
        result.curves.len() - branch_point_curves,
        result.cusps.iter().filter(|k| k.kind == railvib::folds::TurnKind::Cusp).count(),
        result.cusps.iter().filter(|k| k.kind == railvib::folds::TurnKind::Turning).count(),
        result.wall_time,
        serde_json::to_value(result.family)?.as_str().unwrap_or("?"),
        result.trace_time
    );
    for k in &result.cusps {
        let norm = omega_c3
            .map(|s| format!(", ω/ω_c3 = {:.6}", k.omega / s))
            .unwrap_or_default();
        eprintln!(
            "  {:?} at {} = {:.9}, Ω = {:.6} rad/s{norm}",
            k.kind, result.key, k.value, k.omega
        );
    }
    if let Some(m) = result.no_folds() {
        eprintln!("railvib: {m}");
    }
    match result.first_problem() {
        None => Ok(Finish::Complete),
        Some(e) => {
            eprintln!("railvib: the fold continuation stopped early: {e}");
            eprintln!("railvib: every point computed before is written");
            Ok(Finish::Partial)
        }
    }
}

fn run_fe(dofs: usize, modes: usize, free: bool, out: &Path) -> Result<Finish> {
    use railvib::sparse::fe::{write_example, FrameBody};
    if !(96..=railvib::sparse::mtx::MAX_MTX_DIM).contains(&dofs) {
        anyhow::bail!(
            "--dofs {dofs} is out of range 96..={}",
            railvib::sparse::mtx::MAX_MTX_DIM
        );
    }
    let body = FrameBody {
        free,
        ..FrameBody::with_dofs(dofs)
    };
    write_example(out, &body, modes, 0.02, 1.0e4)?;
    println!(
        "wrote {}/mass.mtx, stiffness.mtx and fe.toml ({} DOFs)",
        out.display(),
        body.dofs()
    );
    Ok(Finish::Complete)
}

fn run_modes(c: &Common) -> Result<Finish> {
    let loaded = config::load(c.config.as_deref(), &c.set)?;
    let job = loaded.job();
    let modes =
        ModalBasis::new(&job.model.system, job.hb.modes).map_err(|e| job.setup_error(&e.into()))?;
    let mut files = FileSet::new();
    match loaded.vehicle() {
        Some(v) => {
            report_vehicle(v);
            for line in eng_out::coil_lines(v) {
                println!("{line}");
            }
            let rows = veh_out::mode_rows(v, &modes);
            println!(
                "{:>5} {:>12} {:>10}  {:<18} {:>7}",
                "mode", "f (Hz)", "ω/ω_c3", "label", "share"
            );
            for r in &rows {
                let mark = if r.index <= modes.retained {
                    ""
                } else {
                    "  (truncated)"
                };
                println!(
                    "{:>5} {:>12.4} {:>10.5}  {:<18} {:>7.3}{mark}",
                    r.index, r.hz, r.ratio, r.label, r.share
                );
            }
            let t1 = veh_out::table1(v, &modes);
            println!("\nbending modes of the vehicle system against the paper's Table 1:");
            println!(
                "{:>4} {:>12} {:>10} {:>10}",
                "", "f (Hz)", "ω/ω_c3", "Table 1"
            );
            for (k, hz, ratio, paper) in &t1 {
                println!(
                    "{:>4} {hz:>12.4} {ratio:>10.4} {paper:>10.2}",
                    format!("B{k}")
                );
            }
            files.add("modes.csv", veh_out::modes_csv(&rows, modes.retained));
            let json = serde_json::json!({
                "config": job.echo,
                "vehicle": veh_out::json(v),
                "retained": modes.retained,
                "rigid_body_modes": modes.rigid,
                "modes": rows.iter().map(|r| serde_json::json!({"mode": r.index, "frequency_hz": r.hz, "omega_norm": r.ratio, "label": r.label, "energy_share": r.share})).collect::<Vec<_>>(),
                "table1": t1.iter().map(|(k, hz, ratio, paper)| serde_json::json!({"mode": format!("B{k}"), "frequency_hz": hz, "omega_norm": ratio, "paper": paper})).collect::<Vec<_>>(),
            });
            files.add("modes.json", serde_json::to_vec_pretty(&json)?);
            if let railvib::model::vehicle::BodyModel::Fe(fe) = &v.body {
                println!(
                    "\ncar body from FE modal data: {} modes kept (mass {:.6e} kg from the \
                     bounce mode){}",
                    fe.modes(),
                    fe.mass,
                    if fe.dropped.is_empty() {
                        String::new()
                    } else {
                        format!(
                            "; left out, as they do not move the pivots or the centre: {}",
                            fe.dropped.join(", ")
                        )
                    }
                );
            }
            let (body_modes, body_shapes) = v.body_modal_data();
            files.add("carbody_modes.csv", body_modes);
            files.add("carbody_shapes.csv", body_shapes);
        }
        None => {
            println!(
                "eigensolver: {} ({} DOFs, {} modes computed, {} rigid); max |ΦᵀMΦ − I| = {:.2e} \
                 over the retained modes",
                match modes.solver {
                    railvib::modal::EigenSolver::Sparse => "sparse shift-invert Lanczos",
                    _ => "dense",
                },
                job.model.system.dofs(),
                modes.dofs(),
                modes.rigid,
                modes.orthonormality
            );
            println!(
                "{:>5} {:>14} {:>14} {:>8} {:>10}",
                "mode", "ω (rad/s)", "f (Hz)", "ξ", "residual"
            );
            let mut w = csv::Writer::from_writer(Vec::new());
            w.write_record([
                "mode",
                "omega_rad_s",
                "frequency_hz",
                "damping_ratio",
                "retained",
                "residual",
            ])?;
            for j in 0..modes.dofs() {
                let hz = modes.omega[j] / (2.0 * std::f64::consts::PI);
                let res = modes.residuals.get(j);
                println!(
                    "{:>5} {:>14.6} {:>14.6} {:>8.5} {:>10}",
                    j + 1,
                    modes.omega[j],
                    hz,
                    modes.damping_ratio(j),
                    res.map(|r| format!("{r:.2e}")).unwrap_or_default()
                );
                w.write_record([
                    (j + 1).to_string(),
                    frc_out::num(modes.omega[j]),
                    frc_out::num(hz),
                    frc_out::num(modes.damping_ratio(j)),
                    u8::from(j < modes.retained).to_string(),
                    res.map(|&r| frc_out::num(r)).unwrap_or_default(),
                ])?;
            }
            files.add("modes.csv", w.into_inner()?);
            let json = serde_json::json!({
                "config": job.echo,
                "retained": modes.retained,
                "rigid_body_modes": modes.rigid,
                "omega_rad_s": modes.omega,
                "eigensolver": modes.solver,
                "residuals": modes.residuals,
                "mass_orthonormality": modes.orthonormality,
            });
            files.add("modes.json", serde_json::to_vec_pretty(&json)?);
        }
    }
    commit(files, &c.out)?;
    Ok(Finish::Complete)
}

struct SweepArgs<'a> {
    params: &'a [String],
    zip: bool,
    points: Option<&'a Path>,
    shard: Option<&'a str>,
    resume: bool,
    jobs: Option<usize>,
    stability: bool,
}

fn run_sweep(c: &Common, a: &SweepArgs) -> Result<Finish> {
    use railvib::sweep::{self, Combine, Grid, Shard};
    let base = config::load(c.config.as_deref(), &c.set)?;
    let vehicle = base.vehicle().is_some();
    let resolve = |k: &str| {
        if vehicle {
            config::vehicle_key(k)
        } else {
            k.trim().to_string()
        }
    };
    let grid = match a.points {
        Some(f) => Grid::from_csv(f, resolve)?,
        None => {
            let axes = a
                .params
                .iter()
                .map(|p| sweep::parse_axis(p, resolve))
                .collect::<Result<Vec<_>, _>>()?;
            Grid::from_axes(
                &axes,
                if a.zip {
                    Combine::Zip
                } else {
                    Combine::Cartesian
                },
            )?
        }
    };
    if let Some(j) = a.jobs {
        railvib::limits::check_jobs(j).map_err(anyhow::Error::msg)?;
    }
    let shard = a.shard.map(Shard::parse).transpose()?;
    let study = sweep::Study {
        config: c.config.clone(),
        sets: c.set.clone(),
        grid,
        stability: a.stability,
        title: title_of(&c.config, &base),
    };
    let range = shard.unwrap_or(Shard::ALL).range(study.grid.len());
    let bar = if c.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(range.len() as u64)
    };
    bar.set_style(
        ProgressStyle::with_template("{spinner} [{bar:40}] {pos}/{len} points ({elapsed})")
            .expect("a valid template"),
    );
    let report = sweep::run_shard(
        &study,
        &c.out,
        shard.unwrap_or(Shard::ALL),
        a.resume,
        a.jobs,
        &|n| bar.set_position(n as u64),
    )?;
    bar.finish_and_clear();
    eprintln!(
        "points {}..{} of {}: {} computed, {} skipped (already done), {} stopped early, {} failed, in {:.3} s",
        report.range.start,
        report.range.end,
        study.grid.len(),
        report.computed.len(),
        report.skipped.len(),
        report.stopped.len(),
        report.failed.len(),
        report.wall_time_s
    );
    for (k, why) in &report.failed {
        eprintln!("  point {k} ({}): {why}", study.grid.label(*k));
    }
    if shard.is_some() {
        if !report.failed.is_empty() {
            bail!("{} point(s) of the shard failed", report.failed.len());
        }
        return Ok(Finish::Complete);
    }
    merge_into(std::slice::from_ref(&c.out), &c.out)
}

/// Collects the points of `dirs`, writes the combined files into `out`, and says how it went.
fn merge_into(dirs: &[PathBuf], out: &Path) -> Result<Finish> {
    let merged = railvib::sweep::collect(dirs)?;
    commit(railvib::sweep::merged_files(&merged)?, out)?;
    let stopped = merged.stopped();
    eprintln!(
        "{} curves over {}",
        merged.records.len(),
        merged.grid.keys.join(", ")
    );
    for r in &stopped {
        eprintln!(
            "railvib: point {} ({}): {}",
            r.index,
            merged.grid.label(r.index),
            r.stop_reason
        );
    }
    Ok(if stopped.is_empty() {
        Finish::Complete
    } else {
        Finish::Partial
    })
}

fn run_paper(out: &Path, set: &[String], quiet: bool, stability: bool) -> Result<Finish> {
    let t0 = std::time::Instant::now();
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(1)
    };
    bar.set_style(
        ProgressStyle::with_template("{spinner} [{bar:40}] {pos}/{len} curves ({elapsed})")
            .expect("a valid template"),
    );
    let figs = railvib::paper::regenerate(
        set,
        stability.then(railvib::stability::StabilitySettings::default),
        &|done, total| {
            bar.set_length(total as u64);
            bar.set_position(done as u64);
        },
    )?;
    bar.finish_and_clear();
    let wall = t0.elapsed().as_secs_f64();
    let files = railvib::output::paper::files(&figs, wall)?;
    commit(files, out)?;
    let s = railvib::paper::summary(&figs);
    eprintln!(
        "Fig. 3 peak ratio at ω_s = 1.004: {:.1} (paper: about 15); Fig. 5 at β = 5: {} connected branch(es), {} folds; {:.1} s",
        s.fig3_peak_ratio.value,
        s.fig5_branches.connected_branches,
        s.fig5_branches.folds,
        wall
    );
    let failed = figs
        .iter()
        .flat_map(|f| &f.curves)
        .any(|c| c.result.failure().is_some());
    Ok(if failed {
        Finish::Partial
    } else {
        Finish::Complete
    })
}

struct VerifyArgs {
    at: Option<f64>,
    rad_s: bool,
    from_rest: bool,
    sweep: Option<String>,
    points: usize,
    steps: Option<usize>,
    periods: Option<usize>,
    shooting: bool,
}

/// `verify --at Ω --shooting`: the exact orbit from every solution at Ω.
fn run_shooting(
    c: &Common,
    job: &railvib::config::FrcJob,
    problem: &mut railvib::hb::CondensedHb,
    modes: &railvib::modal::ModalBasis,
    branches: &[railvib::continuation::Branch],
    omega: f64,
) -> Result<Finish> {
    use railvib::output::shooting as sh_out;
    let settings = railvib::shooting::ShootingSettings::default();
    let quiet = c.quiet;
    let checks = railvib::shooting::shoot_at(
        &job.model,
        &job.hb,
        problem,
        modes,
        branches,
        omega,
        &settings,
        &mut |k| {
            if !quiet {
                eprintln!("shooting: solution {k} done");
            }
        },
    )?;
    if checks.is_empty() {
        bail!("no harmonic-balance solution found at Ω = {omega} rad/s");
    }
    print!("{}", sh_out::summary(&checks));
    let mut files = FileSet::new();
    sh_out::add_files(&mut files, &checks, &settings, &job.echo)
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    commit(files, &c.out)?;
    Ok(if checks.iter().all(|x| x.orbit.converged) {
        Finish::Complete
    } else {
        Finish::Partial
    })
}

fn run_verify(c: &Common, a: &VerifyArgs) -> Result<Finish> {
    use railvib::timedomain::TimeSettings;
    let loaded = config::load(c.config.as_deref(), &c.set)?;
    let job = loaded.job();
    let mut ts = TimeSettings::default();
    ts.steps_per_period = a.steps.unwrap_or(ts.steps_per_period);
    ts.max_periods = a.periods.unwrap_or(ts.max_periods);
    railvib::limits::check_verify(ts.steps_per_period, ts.max_periods, a.points)
        .map_err(anyhow::Error::msg)?;
    let scale = loaded
        .vehicle()
        .map(|v| v.derived.omega_c3)
        .filter(|_| !a.rad_s)
        .unwrap_or(1.0);
    let (mut problem, modes) =
        railvib::hb::build_condensed(&job.model, &job.hb).map_err(|e| job.setup_error(&e))?;
    if !modes.complete {
        bail!(
            "{}: verify rebuilds every DOF's response and integrates the full model in time, \
             which needs every mode of the structure, but the sparse eigensolver computed only \
             the lowest {} of its {} DOFs; set [modal] eigensolver = \"dense\" (up to {} DOFs \
             on this machine) to verify it",
            job.source,
            modes.omega.len(),
            job.model.system.dofs(),
            railvib::limits::max_dense_dofs()
        );
    }
    let mut progress = Progress::new(c.quiet);
    let mut traced = railvib::frc::trace_branches(
        &mut problem,
        &job.continuation,
        BranchSearch::All,
        &mut progress,
    )?;
    let switched = railvib::frc::switch_branches(
        &mut problem,
        &job.continuation,
        &traced,
        &job.symmetry,
        &mut progress,
    )?;
    traced.extend(switched);
    progress.bar.finish_and_clear();
    let branches: Vec<railvib::continuation::Branch> = traced.into_iter().map(|(_, b)| b).collect();
    let names: Vec<String> = job.model.outputs.iter().map(|o| o.name.clone()).collect();
    let mut files = FileSet::new();
    match (&a.at, &a.sweep) {
        (Some(at), None) => {
            let omega = at * scale;
            let (lo, hi) = (
                job.continuation.omega_start.min(job.continuation.omega_end),
                job.continuation.omega_start.max(job.continuation.omega_end),
            );
            if !(omega >= lo && omega <= hi) {
                bail!("--at {at} (Ω = {omega} rad/s) lies outside the continuation range [{lo}, {hi}] rad/s");
            }
            if a.shooting {
                return run_shooting(c, job, &mut problem, &modes, &branches, omega);
            }
            let res = railvib::verify::verify_at(
                &job.model,
                &job.hb,
                &mut problem,
                &modes,
                &branches,
                omega,
                &ts,
                a.from_rest,
                false,
            )?;
            if res.is_empty() {
                bail!("no harmonic-balance solution found at Ω = {omega} rad/s");
            }
            let mut w = csv::Writer::from_writer(Vec::new());
            w.write_record([
                "omega",
                "solution",
                "branch",
                "stable",
                "output",
                "harmonic",
                "hb_amplitude",
                "td_amplitude",
                "hb_phase",
                "td_phase",
                "difference",
            ])?;
            for (si, v) in res.iter().enumerate() {
                println!(
                    "solution {si} (branch {}, {}): {} periods, change per period {:.1e}{}, {:.2} s",
                    v.branch,
                    match v.stable { Some(true) => "stable", Some(false) => "unstable", None => "stability unknown" },
                    v.periods,
                    v.change,
                    if v.converged { "" } else { " (not converged)" },
                    v.time_s
                );
                println!("  start: {}", v.start);
                if !v.step_newton.all_converged() {
                    println!("  warning: {}", v.step_newton);
                }
                println!(
                    "  {:<12} {:>3} {:>14} {:>14} {:>9} {:>9} {:>10}",
                    "output",
                    "k",
                    "HB amplitude",
                    "TD amplitude",
                    "HB phase",
                    "TD phase",
                    "difference"
                );
                for h in &v.comparisons {
                    if h.harmonic > 0
                        && h.hb_amplitude
                            < 1e-6
                                * v.comparisons
                                    .iter()
                                    .filter(|x| x.output == h.output)
                                    .map(|x| x.hb_amplitude)
                                    .fold(0.0, f64::max)
                    {
                        continue;
                    }
                    println!(
                        "  {:<12} {:>3} {:>14.6e} {:>14.6e} {:>9.4} {:>9.4} {:>10.2e}",
                        h.output,
                        h.harmonic,
                        h.hb_amplitude,
                        h.td_amplitude,
                        h.hb_phase,
                        h.td_phase,
                        h.difference
                    );
                    w.write_record([
                        frc_out::num(v.omega),
                        si.to_string(),
                        v.branch.to_string(),
                        v.stable
                            .map(|s| u8::from(s).to_string())
                            .unwrap_or_default(),
                        h.output.clone(),
                        h.harmonic.to_string(),
                        frc_out::num(h.hb_amplitude),
                        frc_out::num(h.td_amplitude),
                        frc_out::num(h.hb_phase),
                        frc_out::num(h.td_phase),
                        frc_out::num(h.difference),
                    ])?;
                }
                println!(
                    "  first-harmonic amplitude: worst relative difference {:.3e}",
                    v.first_harmonic_error
                );
            }
            files.add("verify.csv", w.into_inner()?);
            let json = serde_json::json!({"config": job.echo, "omega": omega, "time_settings": ts, "from_rest": a.from_rest, "solutions": res});
            files.add("verify.json", serde_json::to_vec_pretty(&json)?);
        }
        (None, Some(dir)) => {
            let up = match dir.as_str() {
                "up" => true,
                "down" => false,
                other => bail!("--sweep must be `up` or `down`, got `{other}`"),
            };
            let (lo, hi) = (
                job.continuation.omega_start.min(job.continuation.omega_end),
                job.continuation.omega_start.max(job.continuation.omega_end),
            );
            let mut omegas: Vec<f64> = (0..a.points)
                .map(|i| lo + (hi - lo) * i as f64 / (a.points - 1) as f64)
                .collect();
            if !up {
                omegas.reverse();
            }
            let bar = if c.quiet {
                ProgressBar::hidden()
            } else {
                ProgressBar::new(a.points as u64)
            };
            bar.set_style(
                ProgressStyle::with_template(
                    "{spinner} [{bar:40}] {pos}/{len} frequencies ({elapsed})",
                )
                .expect("a valid template"),
            );
            let t0 = std::time::Instant::now();
            let steps = railvib::verify::stepped_sweep(
                &job.model,
                &modes,
                &omegas,
                job.hb.harmonics,
                &ts,
                &mut |d, _| bar.set_position(d as u64),
            );
            bar.finish_and_clear();
            let wall = t0.elapsed().as_secs_f64();
            let hb = railvib::frc::run(
                job,
                &options(false, true),
                &mut railvib::continuation::Silent,
            )?;
            let mut w = csv::Writer::from_writer(Vec::new());
            let mut header = vec!["omega".to_string(), "periods".into(), "converged".into()];
            header.extend(names.iter().map(|n| format!("{n}_a1")));
            w.write_record(&header)?;
            for s in &steps {
                let mut rec = vec![
                    frc_out::num(s.omega),
                    s.periods.to_string(),
                    u8::from(s.converged).to_string(),
                ];
                rec.extend(s.amplitudes.iter().map(|&x| frc_out::num(x)));
                w.write_record(&rec)?;
            }
            files.add("verify_sweep.csv", w.into_inner()?);
            let json = serde_json::json!({"config": job.echo, "direction": dir, "time_settings": ts, "wall_time_s": wall, "steps": steps});
            files.add("verify_sweep.json", serde_json::to_vec_pretty(&json)?);
            let (xs, ys, title) = match loaded.vehicle() {
                Some(v) => (v.derived.omega_c3, v.derived.x0, "γ_c"),
                None => (1.0, 1.0, names[0].as_str()),
            };
            let mut fig = match loaded.vehicle() {
                Some(v) => veh_out::figures(&hb, v, &title_of(&c.config, &loaded)).remove(0),
                None => frc_out::frc_figure(&hb, &title_of(&c.config, &loaded)),
            };
            if loaded.vehicle().is_none() {
                fig.series.retain(|s| s.label.starts_with(&names[0]));
            }
            fig.markers.push(railvib::output::plot::Markers {
                label: format!("time integration, sweep {dir} ({title})"),
                points: steps
                    .iter()
                    .map(|s| (s.omega / xs, s.amplitudes[0] / ys))
                    .collect(),
                shape: railvib::output::plot::MarkerShape::Cross,
            });
            frc_out::add_plots(&mut files, "verify_sweep", &[fig])?;
            eprintln!(
                "{} frequencies in {wall:.2} s of time integration",
                steps.len()
            );
        }
        _ => bail!("give exactly one of --at OMEGA or --sweep up|down"),
    }
    commit(files, &c.out)?;
    Ok(Finish::Complete)
}

fn vehicle_of(c: &Common) -> Result<config::vehicle::VehicleJob> {
    match config::load(c.config.as_deref(), &c.set)? {
        Loaded::Vehicle(v) => {
            report_vehicle(&v.vehicle);
            for w in &v.warnings {
                eprintln!("railvib: warning: {w}");
            }
            Ok(*v)
        }
        Loaded::System(_) => bail!("this command needs a vehicle configuration"),
    }
}

fn run_speed(c: &Common, from: f64, to: f64, single: bool, stability: bool) -> Result<Finish> {
    let v = vehicle_of(c)?;
    let mut progress = Progress::new(c.quiet);
    let r = railvib::speed::run(&v, from, to, &options(single, stability), &mut progress)?;
    progress.bar.finish_and_clear();
    let title = match &c.config {
        Some(_) => title_of(&c.config, &Loaded::Vehicle(Box::new(v.clone()))),
        None => "default vehicle".into(),
    };
    commit(railvib::output::speed::files(&v, &r, &title)?, &c.out)?;
    for x in &r.crossings {
        eprintln!(
            "  {:7.1} km/h: harmonic {} meets {} ({:.2} Hz){}",
            x.speed_kmh,
            x.harmonic,
            x.mode,
            x.frequency_hz,
            if x.excited { "" } else { " (not excited)" }
        );
    }
    let points: usize = r.frc.branches.iter().map(|b| b.rows.len()).sum();
    eprintln!(
        "{} branch(es), {points} points in {:.3} s; symmetry split {}",
        r.frc.branches.len(),
        r.frc.wall_time,
        if v.job.symmetry.is_empty() {
            "off"
        } else {
            "on"
        }
    );
    Ok(match r.frc.failure() {
        None => Finish::Complete,
        Some(e) => {
            eprintln!("railvib: a continuation stopped early: {e}");
            Finish::Partial
        }
    })
}

fn run_map(
    c: &Common,
    speed: &str,
    wavelength: Option<&str>,
    order: Option<&str>,
    output: Option<&str>,
    measure: &str,
    jobs: Option<usize>,
) -> Result<Finish> {
    use railvib::map::{parse_orders, parse_range, MapRows, MapSpec};
    let v = vehicle_of(c)?;
    let rows = match (wavelength, order) {
        (Some(w), None) => MapRows::Wavelength(parse_range(w, "--wavelength")?),
        (None, Some(o)) => MapRows::Order(parse_orders(o)?),
        _ => bail!("give exactly one of --wavelength FROM:TO:M or --order FROM:TO"),
    };
    let quantity = railvib::map::quantity(&v, output, measure, "--output", "--measure")?;
    let spec = MapSpec {
        speeds_kmh: parse_range(speed, "--speed")?,
        rows,
        quantity,
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.unwrap_or(0))
        .build()
        .context("cannot start the thread pool")?;
    let bar = if c.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(spec.rows.len() as u64)
    };
    bar.set_style(
        ProgressStyle::with_template("{spinner} [{bar:40}] {pos}/{len} rows ({elapsed})")
            .expect("a valid template"),
    );
    let r = pool.install(|| railvib::map::run(&v, &spec, &|d| bar.set_position(d as u64)))?;
    bar.finish_and_clear();
    let title = if c.config.is_some() {
        title_of(&c.config, &Loaded::Vehicle(Box::new(v.clone())))
    } else {
        "default vehicle".into()
    };
    commit(
        railvib::output::map::files(&r, &v.job.echo, &v.job.source, &title)?,
        &c.out,
    )?;
    let bistable: usize = r
        .rows
        .iter()
        .map(|x| x.cells.iter().filter(|c| c.bistable).count())
        .sum();
    eprintln!(
        "{} × {} cells in {:.2} s, {bistable} bistable",
        r.rows.len(),
        r.speeds_kmh.len(),
        r.wall_time
    );
    Ok(match r.rows.iter().find_map(|x| x.failure.as_ref()) {
        None => Finish::Complete,
        Some(e) => {
            eprintln!("railvib: a row's continuation stopped early: {e}");
            Finish::Partial
        }
    })
}

fn run_bench_fe(quick: bool, out: &Path) -> Result<Finish> {
    use railvib::sparse::bench;
    let sizes: &[usize] = if quick {
        &[1_000, 10_000]
    } else {
        &[1_000, 10_000, 100_000]
    };
    let reps = if quick { 3 } else { 5 };
    let rows = bench::measure(sizes, 2_000, reps, &|s| eprintln!("bench: {s}…"));
    let md = bench::markdown(&rows, reps);
    print!("{md}");
    let mut files = FileSet::new();
    files.add("fe-bench.md", md.into_bytes());
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    commit(files, out)?;
    Ok(Finish::Complete)
}

fn run_bench(quick: bool, only: Option<&str>, out: &Path) -> Result<Finish> {
    if let Some(section) = only {
        let md = match section {
            "stability" => {
                railvib::bench::stability_sections(quick, &|stage| eprintln!("bench: {stage}…"))
            }
            "speed" => railvib::bench::speed_cases(quick),
            "fe" => return run_bench_fe(quick, out),
            _ => bail!(
                "--only {section}: unknown section (the sections that run alone are `stability`, \
                 `speed` and `fe`)"
            ),
        };
        let mut files = FileSet::new();
        files.add(format!("performance-{section}.md"), md.into_bytes());
        std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
        commit(files, out)?;
        return Ok(Finish::Complete);
    }
    let report = railvib::bench::run(quick, &|stage| eprintln!("bench: {stage}…"));
    let mut files = FileSet::new();
    files.add("performance.md", report.markdown.into_bytes());
    files.add(
        "figures/scaling.svg",
        railvib::output::plot::svg(&report.figure)?,
    );
    files.add(
        "figures/scaling.png",
        railvib::output::plot::png(&report.figure)?,
    );
    std::fs::create_dir_all(out.join("figures"))
        .with_context(|| format!("cannot create {}", out.display()))?;
    commit(files, out)?;
    Ok(Finish::Complete)
}

fn main() -> ExitCode {
    // Rust ignores SIGPIPE, so a print to a closed pipe (`railvib modes | head`) would panic.
    // With the default action the process ends quietly instead, as Unix tools do; output files
    // are committed all or nothing (FileSet), so none is left half-written.
    #[cfg(unix)]
    // SAFETY: called first in main, before any thread exists; SIG_DFL is a valid action.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    // A bad command line is bad input (exit 1); exit 2 stays "stopped early".
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() {
                ExitCode::from(1)
            } else {
                ExitCode::SUCCESS
            };
        }
    };
    let res = match &cli.command {
        Command::Frc {
            common,
            single,
            no_stability,
        } => run_frc(common, *single, !*no_stability),
        Command::Modes { common } => run_modes(common),
        Command::Fe {
            dofs,
            modes,
            free,
            out,
        } => run_fe(*dofs, *modes, *free, out),
        Command::Sweep {
            common,
            param,
            zip,
            points,
            shard,
            resume,
            jobs,
            stability,
        } => run_sweep(
            common,
            &SweepArgs {
                params: param,
                zip: *zip,
                points: points.as_deref(),
                shard: shard.as_deref(),
                resume: *resume,
                jobs: *jobs,
                stability: *stability,
            },
        ),
        Command::Merge { dirs, out } => merge_into(dirs, out),
        Command::Verify {
            common,
            at,
            rad_s,
            from_rest,
            sweep,
            points,
            steps,
            periods,
            shooting,
        } => run_verify(
            common,
            &VerifyArgs {
                at: *at,
                rad_s: *rad_s,
                from_rest: *from_rest,
                sweep: sweep.clone(),
                points: *points,
                steps: *steps,
                periods: *periods,
                shooting: *shooting,
            },
        ),
        Command::Continue {
            common,
            param,
            at,
            rad_s,
            no_stability,
            rebuild,
        } => run_continue(common, param, *at, *rad_s, !*no_stability, *rebuild),
        Command::Folds {
            common,
            param,
            seeds,
            step_factor,
            rebuild,
        } => run_folds(common, param, *seeds as usize, *step_factor, *rebuild),
        Command::Speed {
            common,
            from,
            to,
            single,
            no_stability,
        } => run_speed(common, *from, *to, *single, !*no_stability),
        Command::Map {
            common,
            speed,
            wavelength,
            order,
            output,
            measure,
            jobs,
        } => run_map(
            common,
            speed,
            wavelength.as_deref(),
            order.as_deref(),
            output.as_deref(),
            measure,
            *jobs,
        ),
        Command::Bench { quick, only, out } => run_bench(*quick, only.as_deref(), out),
        Command::Paper {
            out,
            set,
            quiet,
            stability,
        } => run_paper(out, set, *quiet, *stability),
    };
    match res {
        Ok(Finish::Complete) => ExitCode::SUCCESS,
        Ok(Finish::Partial) => ExitCode::from(2),
        Err(e) => {
            eprintln!("railvib: error: {e:#}");
            ExitCode::from(1)
        }
    }
}
