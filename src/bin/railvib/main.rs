//! `railvib`: the command-line interface, a thin layer over the library: it parses the
//! command line into the arguments of [`railvib::commands`], shows their progress, writes the
//! files of their outcome and prints it. The benchmarks ([`bench`]) belong to the binary.
//!
//! Exit codes: 0 success; 1 bad input or an I/O failure (nothing is written); 2 the run
//! started but stopped early (every point computed so far is written, and the reason is
//! printed and stored in the JSON).

mod bench;

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use railvib::commands::{self, Monitor, Outcome, Source, Status};
use railvib::continuation::{BranchPoint, ContinuationObserver};
use railvib::output::FileSet;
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

/// A progress bar on stderr (hidden when stderr is not a terminal or with --quiet), fed by a
/// command's [`Monitor`] calls; notes go to stderr above it.
struct Progress {
    bar: ProgressBar,
    points: usize,
    quiet: bool,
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
        Self {
            bar,
            points: 0,
            quiet,
        }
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

impl Monitor for Progress {
    fn note(&self, line: &str) {
        self.bar.suspend(|| eprintln!("{line}"));
    }
    fn detail(&self, line: &str) {
        if !self.quiet {
            self.note(line);
        }
    }
    fn stage(&self, total: usize, unit: &str) {
        if self.bar.length() != Some(total as u64) {
            self.bar.reset();
            self.bar.set_length(total as u64);
            self.bar.set_message(String::new());
            self.bar.set_style(
                ProgressStyle::with_template(&format!(
                    "{{spinner}} [{{bar:40}}] {{pos}}/{{len}} {unit} ({{elapsed}})"
                ))
                .expect("a valid template"),
            );
        }
    }
    fn done(&self, done: usize) {
        self.bar.set_position(done as u64);
    }
    fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// Writes `files` into `out` (all or nothing) and names each file written.
fn commit(files: FileSet, out: &Path) -> Result<()> {
    let written = files
        .commit(out)
        .with_context(|| format!("cannot write the results to {}", out.display()))?;
    for p in &written {
        eprintln!("wrote {}", p.display());
    }
    Ok(())
}

/// Prints an outcome's table, writes its files into `out`, prints its summary and returns
/// its status.
fn finish<R>(o: Outcome<R>, out: &Path) -> Result<Status> {
    print!("{}", o.stdout);
    if o.files.paths().next().is_some() {
        commit(o.files, out)?;
    }
    for line in &o.summary {
        eprintln!("{line}");
    }
    Ok(o.status)
}

impl Common {
    fn source(&self) -> Source {
        Source {
            config: self.config.clone(),
            set: self.set.clone(),
        }
    }
}

/// `railvib bench`: the whole report, or one section of it.
fn run_bench(quick: bool, only: Option<&str>, out: &Path) -> Result<Status> {
    let say = |stage: &str| eprintln!("bench: {stage}…");
    let mut files = FileSet::new();
    match only {
        Some("fe") => {
            let sizes: &[usize] = if quick {
                &[1_000, 10_000]
            } else {
                &[1_000, 10_000, 100_000]
            };
            let reps = if quick { 3 } else { 5 };
            let rows = bench::fe::measure(sizes, 2_000, reps, &|s| eprintln!("bench: {s}…"));
            let md = bench::fe::markdown(&rows, reps);
            print!("{md}");
            files.add("fe-bench.md", md.into_bytes());
        }
        Some(section @ ("stability" | "speed")) => {
            let md = if section == "stability" {
                bench::stability_sections(quick, &say)
            } else {
                bench::speed_cases(quick)
            };
            files.add(format!("performance-{section}.md"), md.into_bytes());
        }
        Some(section) => bail!(
            "--only {section}: unknown section (the sections that run alone are `stability`, \
             `speed` and `fe`)"
        ),
        None => {
            let report = bench::run(quick, &say);
            files.add("performance.md", report.markdown.into_bytes());
            let plot = railvib::output::plot::svg(&report.figure)?;
            files.add("figures/scaling.svg", plot);
            let plot = railvib::output::plot::png(&report.figure)?;
            files.add("figures/scaling.png", plot);
            std::fs::create_dir_all(out.join("figures"))
                .with_context(|| format!("cannot create {}", out.display()))?;
        }
    }
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    commit(files, out)?;
    Ok(Status::Complete)
}

/// Runs the command: its arguments from the command line, its outcome to the terminal and
/// the output directory.
fn run(command: &Command) -> Result<Status> {
    use commands::*;
    let quiet = match command {
        Command::Frc { common, .. }
        | Command::Modes { common }
        | Command::Sweep { common, .. }
        | Command::Continue { common, .. }
        | Command::Folds { common, .. }
        | Command::Verify { common, .. }
        | Command::Speed { common, .. }
        | Command::Map { common, .. } => common.quiet,
        Command::Paper { quiet, .. } => *quiet,
        Command::Fe { .. } | Command::Merge { .. } | Command::Bench { .. } => true,
    };
    let p = &mut Progress::new(quiet);
    match command {
        Command::Frc {
            common: c,
            single,
            no_stability,
        } => {
            let args = frc::FrcArgs {
                source: c.source(),
                single: *single,
                stability: !*no_stability,
            };
            finish(frc::run(&args, p)?, &c.out)
        }
        Command::Modes { common: c } => finish(modes::run(&c.source(), p)?, &c.out),
        Command::Fe {
            dofs,
            modes,
            free,
            out,
        } => {
            let args = fe::FeArgs {
                dofs: *dofs,
                modes: *modes,
                free: *free,
                out: out.clone(),
            };
            finish(fe::run(&args)?, out)
        }
        Command::Sweep {
            common: c,
            param,
            zip,
            points,
            shard,
            resume,
            jobs,
            stability,
        } => {
            let args = sweep::SweepArgs {
                source: c.source(),
                params: param.clone(),
                zip: *zip,
                points: points.clone(),
                shard: shard.clone(),
                resume: *resume,
                jobs: *jobs,
                stability: *stability,
                out: c.out.clone(),
            };
            finish(sweep::run(&args, p)?, &c.out)
        }
        Command::Merge { dirs, out } => finish(sweep::merge(dirs)?, out),
        Command::Verify {
            common: c,
            at,
            rad_s,
            from_rest,
            sweep,
            points,
            steps,
            periods,
            shooting,
        } => {
            let args = verify::VerifyArgs {
                source: c.source(),
                at: *at,
                rad_s: *rad_s,
                from_rest: *from_rest,
                sweep: sweep.clone(),
                points: *points,
                steps: *steps,
                periods: *periods,
                shooting: *shooting,
            };
            finish(verify::run(&args, p)?, &c.out)
        }
        Command::Continue {
            common: c,
            param,
            at,
            rad_s,
            no_stability,
            rebuild,
        } => {
            let args = continue_at::ContinueArgs {
                source: c.source(),
                param: param.clone(),
                at: *at,
                rad_s: *rad_s,
                stability: !*no_stability,
                rebuild: *rebuild,
            };
            finish(continue_at::run(&args, p)?, &c.out)
        }
        Command::Folds {
            common: c,
            param,
            seeds,
            step_factor,
            rebuild,
        } => {
            let args = folds::FoldsArgs {
                source: c.source(),
                param: param.clone(),
                seeds: *seeds as usize,
                step_factor: *step_factor,
                rebuild: *rebuild,
            };
            finish(folds::run(&args, p)?, &c.out)
        }
        Command::Speed {
            common: c,
            from,
            to,
            single,
            no_stability,
        } => {
            let args = speed::SpeedArgs {
                source: c.source(),
                from: *from,
                to: *to,
                single: *single,
                stability: !*no_stability,
            };
            finish(speed::run(&args, p)?, &c.out)
        }
        Command::Map {
            common: c,
            speed,
            wavelength,
            order,
            output,
            measure,
            jobs,
        } => {
            let args = map::MapArgs {
                source: c.source(),
                speed: speed.clone(),
                wavelength: wavelength.clone(),
                order: order.clone(),
                output: output.clone(),
                measure: measure.clone(),
                jobs: *jobs,
            };
            finish(map::run(&args, p)?, &c.out)
        }
        Command::Bench { quick, only, out } => run_bench(*quick, only.as_deref(), out),
        Command::Paper {
            out,
            set,
            quiet: _,
            stability,
        } => {
            let args = paper::PaperArgs {
                set: set.clone(),
                stability: *stability,
            };
            finish(paper::run(&args, p)?, out)
        }
    }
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
    match run(&cli.command) {
        Ok(Status::Complete) => ExitCode::SUCCESS,
        Ok(Status::Partial) => ExitCode::from(2),
        Err(e) => {
            eprintln!("railvib: error: {e:#}");
            ExitCode::from(1)
        }
    }
}
