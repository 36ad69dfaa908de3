//! Output: CSV tables, JSON summaries and plots, written atomically.

pub mod engineering;
pub mod folds;
pub mod frc;
pub mod frc_job;
pub mod heatmap;
pub mod map;
pub mod paper;
pub mod param;
pub mod plot;
pub mod shooting;
pub mod speed;
pub mod svg;
pub mod sweep;
pub mod vehicle;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// A suffix for temporary names that no other writer uses at the same time: the process id, a
/// counter within the process (threads of one process write side by side) and the clock's
/// nanoseconds (processes of one id on different hosts sharing a file system).
fn unique_suffix() -> String {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    format!(
        "{}-{}-{nanos}",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    )
}

/// A set of files written all-or-nothing.
///
/// [`FileSet::commit`] first writes every file into a staging directory beside the target
/// directory (so on the same file system). When the target does not exist yet, the staging
/// directory is renamed into place: one step. Otherwise every target is checked first (none may
/// be a directory), then each old file is moved aside and the new one moved in; if any move
/// fails, every new file is taken out again and every old one put back. Either way a failure
/// names the file, and neither a staging file nor a mixture of old and new files is left.
#[derive(Debug, Default)]
pub struct FileSet {
    files: Vec<(PathBuf, Vec<u8>)>,
}

fn named(path: &Path, e: std::io::Error) -> std::io::Error {
    std::io::Error::new(e.kind(), format!("{}: {e}", path.display()))
}

impl FileSet {
    /// An empty set.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a file with its full contents.
    pub fn add(&mut self, path: impl Into<PathBuf>, contents: impl Into<Vec<u8>>) {
        self.files.push((path.into(), contents.into()));
    }

    /// The paths in the set.
    pub fn paths(&self) -> impl Iterator<Item = &Path> {
        self.files.iter().map(|(p, _)| p.as_path())
    }

    /// Writes every file into `dir` (created if needed), all or nothing; returns the paths
    /// written.
    pub fn commit(self, dir: &Path) -> std::io::Result<Vec<PathBuf>> {
        let parent = match dir.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&parent).map_err(|e| named(&parent, e))?;
        let base = dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "out".into());
        let suffix = unique_suffix();
        let stage = parent.join(format!(".{base}.tmp-{suffix}"));
        let aside = parent.join(format!(".{base}.old-{suffix}"));
        let _ = std::fs::remove_dir_all(&stage);
        let _ = std::fs::remove_dir_all(&aside);
        let finals: Vec<PathBuf> = self.files.iter().map(|(p, _)| dir.join(p)).collect();
        let staged = (|| {
            std::fs::create_dir(&stage).map_err(|e| named(&stage, e))?;
            for ((path, data), fin) in self.files.iter().zip(&finals) {
                let t = stage.join(path);
                if let Some(pp) = t.parent() {
                    std::fs::create_dir_all(pp).map_err(|e| named(fin, e))?;
                }
                std::fs::write(&t, data).map_err(|e| named(fin, e))?;
            }
            Ok::<(), std::io::Error>(())
        })();
        let cleanup = || {
            let _ = std::fs::remove_dir_all(&stage);
            let _ = std::fs::remove_dir_all(&aside);
        };
        if let Err(e) = staged {
            cleanup();
            return Err(e);
        }
        match std::fs::symlink_metadata(dir) {
            Err(_) => {
                // A new directory: one rename puts the whole set in place.
                let r = std::fs::rename(&stage, dir).map_err(|e| named(dir, e));
                cleanup();
                return r.map(|_| finals);
            }
            Ok(m) if !m.is_dir() => {
                cleanup();
                return Err(named(
                    dir,
                    std::io::Error::new(std::io::ErrorKind::NotADirectory, "not a directory"),
                ));
            }
            Ok(_) => {}
        }
        for fin in &finals {
            if std::fs::symlink_metadata(fin)
                .map(|m| m.is_dir())
                .unwrap_or(false)
            {
                cleanup();
                return Err(named(
                    fin,
                    std::io::Error::new(
                        std::io::ErrorKind::IsADirectory,
                        "a directory is in the way of this file",
                    ),
                ));
            }
        }
        let mut moved: Vec<(PathBuf, Option<PathBuf>)> = Vec::new();
        let result = (|| {
            for ((path, _), fin) in self.files.iter().zip(&finals) {
                if let Some(pp) = fin.parent() {
                    std::fs::create_dir_all(pp).map_err(|e| named(fin, e))?;
                }
                let backup = if std::fs::symlink_metadata(fin).is_ok() {
                    let b = aside.join(path);
                    if let Some(bp) = b.parent() {
                        std::fs::create_dir_all(bp).map_err(|e| named(fin, e))?;
                    }
                    std::fs::rename(fin, &b).map_err(|e| named(fin, e))?;
                    Some(b)
                } else {
                    None
                };
                moved.push((fin.clone(), backup));
                std::fs::rename(stage.join(path), fin).map_err(|e| named(fin, e))?;
            }
            Ok::<(), std::io::Error>(())
        })();
        if let Err(e) = result {
            for (fin, backup) in moved.iter().rev() {
                if let Some(b) = backup {
                    let _ = std::fs::rename(b, fin);
                } else {
                    let _ = std::fs::remove_file(fin);
                }
            }
            cleanup();
            return Err(e);
        }
        cleanup();
        Ok(finals)
    }
}
