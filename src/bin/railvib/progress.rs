//! What the user sees while a command runs and after: the progress bar fed by a command's
//! [`Monitor`] calls, the files written, the tables and the summary.

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use railvib::commands::{Monitor, Outcome, Status};
use railvib::continuation::{BranchPoint, ContinuationObserver};
use railvib::output::FileSet;
use std::path::Path;

/// A progress bar on stderr (hidden when stderr is not a terminal or with --quiet), fed by a
/// command's [`Monitor`] calls; notes go to stderr above it.
pub(crate) struct Progress {
    bar: ProgressBar,
    points: usize,
    quiet: bool,
}

impl Progress {
    /// A bar on stderr, hidden with `quiet`.
    pub(crate) fn new(quiet: bool) -> Self {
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
        if self.bar.is_finished() || self.bar.length() != Some(total as u64) {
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
pub(crate) fn commit(files: FileSet, out: &Path) -> Result<()> {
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
pub(crate) fn finish<R>(o: Outcome<R>, out: &Path) -> Result<Status> {
    print!("{}", o.stdout);
    if o.files.paths().next().is_some() {
        commit(o.files, out)?;
    }
    for line in &o.summary {
        eprintln!("{line}");
    }
    Ok(o.status)
}
