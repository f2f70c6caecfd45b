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

/// `text` (an error message) with every staging directory of this process
/// (`DIR/.NAME.partial-PID`) written as the destination it stands for (`DIR/NAME`), so
/// that a message about a file being written names the user's path, never the temporary.
pub fn user_paths(text: &str) -> String {
    let suffix = format!(".partial-{}", std::process::id());
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(at) = rest.find(&suffix) {
        let end = at + suffix.len();
        // The temporary ends there only if no digit follows (PID 12 is not PID 123).
        let whole = !rest[end..].starts_with(|c: char| c.is_ascii_digit());
        let start = rest[..at].rfind(['/', ' ', '\'']).map_or(0, |i| i + 1);
        match rest.get(start..at) {
            Some(component) if whole && component.len() > 1 && component.starts_with('.') => {
                out.push_str(&rest[..start]);
                out.push_str(&component[1..]);
            }
            _ => out.push_str(&rest[..end]),
        }
        rest = &rest[end..];
    }
    out.push_str(rest);
    out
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_the_destination_not_the_staging_directory() {
        let pid = std::process::id();
        let text = format!(
            "/data/.out.partial-{pid}/scans.parquet: No space left on device (os error 28); .run-x.partial-{pid}/report.json"
        );
        assert_eq!(
            user_paths(&text),
            "/data/out/scans.parquet: No space left on device (os error 28); run-x/report.json"
        );
        // Other processes' temporaries, other PIDs and other names stay as they are.
        for other in [
            format!("/d/.out.partial-{pid}7/x"),
            format!("/d/out.partial-{pid}/x"),
            "/d/.out.partial-1/x".to_string(),
            "results.csv.partial".to_string(),
        ] {
            assert_eq!(user_paths(&other), other);
        }
        let staging =
            StagingDir::new(&std::env::temp_dir().join(format!("urbanscan-user-paths-{pid}")))
                .unwrap();
        let inside = staging.path("manifest.json").display().to_string();
        assert_eq!(
            user_paths(&inside),
            staging
                .destination()
                .join("manifest.json")
                .display()
                .to_string()
        );
    }
}
