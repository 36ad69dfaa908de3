//! `railvib`: the command-line interface, a thin layer over the library.
//!
//! Exit codes: 0 success; 1 bad input or an I/O failure (nothing is written); 2 the run
//! started but stopped early (every point computed so far is written, and the reason is
//! printed and stored in the JSON).

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use railvib::continuation::{BranchPoint, ContinuationObserver, Outcome};
use railvib::output::{frc as frc_out, FileSet};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "railvib",
    version,
    about = "Nonlinear steady-state vibration by condensed harmonic balance and arc-length continuation"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Trace one frequency-response curve and write frc.csv, frc_harmonics.csv, frc.json,
    /// frc.svg and frc.png.
    Frc {
        /// Configuration file (TOML).
        config: PathBuf,
        /// Output directory (created if needed).
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Override a configuration key: --set section.key=value (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
}

/// A progress bar over the Ω range, on stderr (hidden when stderr is not a terminal).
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

fn run_frc(config: &Path, out: &Path, set: &[String], quiet: bool) -> Result<Finish> {
    let job = railvib::config::load_system_job(config, set)?;
    let mut progress = Progress::new(quiet);
    let result = railvib::frc::run(&job, &mut progress)?;
    progress.bar.finish_and_clear();

    let mut files = FileSet::new();
    files.add("frc.csv", frc_out::frc_csv(&result, &[]));
    files.add("frc_harmonics.csv", frc_out::harmonics_csv(&result));
    files.add(
        "frc.json",
        frc_out::frc_json(&result, &job.echo, &job.source, serde_json::Value::Null),
    );
    let title = format!(
        "{} — H = {}",
        config
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
        result.info.harmonics
    );
    frc_out::add_plots(&mut files, "frc", &frc_out::frc_figure(&result, &title))?;
    let written = files
        .commit(out)
        .with_context(|| format!("cannot write the results to {}", out.display()))?;

    let stats = &result.branch.stats;
    eprintln!(
        "{} points, {} folds, {} Newton iterations in {:.3} s ({} receptance, {} unknowns)",
        stats.points,
        stats.folds,
        stats.newton_iterations,
        result.wall_time,
        result.info.receptance,
        result.info.unknowns
    );
    for p in &written {
        eprintln!("wrote {}", p.display());
    }
    match &result.branch.outcome {
        Outcome::Finished(_) => Ok(Finish::Complete),
        Outcome::Failed(e) => {
            eprintln!("railvib: the continuation stopped early: {e}");
            eprintln!(
                "railvib: the {} points computed before are written",
                stats.points
            );
            Ok(Finish::Partial)
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let res = match cli.command {
        Command::Frc {
            config,
            out,
            set,
            quiet,
        } => run_frc(&config, &out, &set, quiet),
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
