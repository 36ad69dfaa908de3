//! `railvib`: the command-line interface, a thin layer over the library: it parses the
//! command line into the arguments of [`railvib::commands`], shows their progress, writes the
//! files of their outcome and prints it. The benchmarks ([`bench`]) belong to the binary.
//!
//! Exit codes: 0 success; 1 bad input or an I/O failure (nothing is written); 2 the run
//! started but stopped early (every point computed so far is written, and the reason is
//! printed and stored in the JSON).

mod bench;
mod cli;
mod progress;

use anyhow::{bail, Context, Result};
use clap::Parser;
use cli::{Cli, Command};
use progress::{commit, finish, Progress};
use railvib::commands::{self, Status};
use railvib::output::FileSet;
use std::path::Path;
use std::process::ExitCode;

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
        Some(section @ ("stability" | "speed" | "track" | "hill")) => {
            let md = match section {
                "stability" => bench::stability_sections(quick, &say),
                "speed" => bench::speed_cases(quick),
                "hill" => bench::hill::hill_cases(quick),
                _ => bench::track_cases(quick),
            };
            files.add(format!("performance-{section}.md"), md.into_bytes());
        }
        Some(section) => bail!(
            "--only {section}: unknown section (the sections that run alone are `stability`, \
             `speed`, `track`, `hill` and `fe`)"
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
        | Command::Map { common, .. }
        | Command::Track { common, .. } => common.quiet,
        Command::Paper { quiet, .. } => *quiet,
        Command::Fe { .. } | Command::Merge { .. } | Command::Bench { .. } => true,
    };
    let p = &mut Progress::new(quiet);
    match command {
        Command::Frc {
            common: c,
            single,
            no_stability,
            multipliers,
        } => {
            let args = frc::FrcArgs {
                source: c.source(),
                single: *single,
                stability: !*no_stability,
                multipliers: (*multipliers).into(),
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
            force,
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
                force: *force,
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
            multipliers,
        } => {
            let args = speed::SpeedArgs {
                source: c.source(),
                from: *from,
                to: *to,
                single: *single,
                stability: !*no_stability,
                multipliers: (*multipliers).into(),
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
            label_stride,
        } => {
            let args = map::MapArgs {
                source: c.source(),
                speed: speed.clone(),
                wavelength: wavelength.clone(),
                order: order.clone(),
                output: output.clone(),
                measure: measure.clone(),
                jobs: *jobs,
                label_stride: *label_stride as usize,
            };
            finish(map::run(&args, p)?, &c.out)
        }
        Command::Track {
            common: c,
            from,
            to,
            points,
        } => {
            let args = track::TrackArgs {
                source: c.source(),
                from: *from,
                to: *to,
                points: *points,
            };
            finish(track::run(&args, p)?, &c.out)
        }
        Command::Bench { quick, only, out } => run_bench(*quick, only.as_deref(), out),
        Command::Paper {
            out,
            set,
            quiet: _,
            stability,
            multipliers,
        } => {
            let args = paper::PaperArgs {
                set: set.clone(),
                stability: *stability,
                multipliers: (*multipliers).into(),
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
