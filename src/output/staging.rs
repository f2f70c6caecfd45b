//! All-or-nothing output directories: files are written into a hidden staging directory
//! beside the destination, which replaces the destination only when everything is written.
//! An error (or a panic, or a kill before the rename) leaves the destination as it was;
//! SIGINT and SIGTERM also remove the staging directory ([`super::interrupt`]).

use std::path::{Path, PathBuf};

use super::OutputError;

/// A directory being written; [`StagingDir::commit`] makes it the destination.
#[derive(Debug)]
pub struct StagingDir {
    staging: PathBuf,
    destination: PathBuf,
    committed: bool,
}

/// Files whose presence marks a directory as an urbanscan output, safe to replace.
const MARKERS: [&str; 2] = ["manifest.json", "report.json"];

impl StagingDir {
    /// Starts writing `destination`. Fails early when the destination exists and is not a
    /// previous urbanscan output (so nothing of the user's is ever replaced).
    pub fn new(destination: &Path) -> Result<StagingDir, OutputError> {
        if destination.exists() && !is_ours(destination) {
            return Err(OutputError::NotOurs {
                path: destination.display().to_string(),
            });
        }
        let parent = match destination.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&parent)
            .map_err(|e| OutputError::unwritable(destination, &parent, &e))?;
        let name = destination
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "out".to_string());
        let staging = parent.join(format!(".{name}.partial-{}", std::process::id()));
        if staging.exists() {
            std::fs::remove_dir_all(&staging).map_err(|e| OutputError::io(&staging, e))?;
        }
        super::interrupt::register(&staging);
        std::fs::create_dir(&staging)
            .map_err(|e| OutputError::unwritable(destination, &staging, &e))?;
        Ok(StagingDir {
            staging,
            destination: destination.to_path_buf(),
            committed: false,
        })
    }

    /// Path of a file inside the staging directory.
    pub fn path(&self, file: &str) -> PathBuf {
        self.staging.join(file)
    }

    /// The final destination.
    pub fn destination(&self) -> &Path {
        &self.destination
    }

    /// Replaces the destination with the staged directory.
    /// An interruption (SIGINT, SIGTERM) waits until it is done.
    pub fn commit(mut self) -> Result<PathBuf, OutputError> {
        let destination = self.destination.clone();
        super::interrupt::settle(&self.staging.clone(), || {
            if destination.exists() {
                if !is_ours(&destination) {
                    return Err(OutputError::NotOurs {
                        path: destination.display().to_string(),
                    });
                }
                std::fs::remove_dir_all(&destination)
                    .map_err(|e| OutputError::io(&destination, e))?;
            }
            std::fs::rename(&self.staging, &destination)
                .map_err(|e| OutputError::io(&destination, e))?;
            self.committed = true;
            Ok(())
        })?;
        Ok(destination)
    }
}

fn is_ours(dir: &Path) -> bool {
    dir.is_dir() && MARKERS.iter().any(|m| dir.join(m).is_file())
}

impl Drop for StagingDir {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.staging);
            super::interrupt::unregister(&self.staging);
        }
    }
}
