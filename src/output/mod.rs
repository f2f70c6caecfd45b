//! Output files: all-or-nothing output directories, directories shared by concurrent
//! jobs ([`shared`]), the Parquet datasets of
//! `urbanscan simulate`, manifests and checksums. Schemas are documented in `docs/outputs.md`.

pub mod interrupt;
pub mod manifest;
pub mod mcap;
pub mod parquet;
pub mod ros2;
pub mod shared;
pub mod staging;

pub use staging::StagingDir;

use std::io::Write as _;
use std::path::Path;

/// Why output could not be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// A file-system operation failed.
    #[error("{path}: {source}")]
    Io {
        /// The path involved.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// Parquet or Arrow refused the data.
    #[error("{path}: {message}")]
    Parquet {
        /// The file being written.
        path: String,
        /// The cause.
        message: String,
    },
    /// The MCAP writer refused the data.
    #[error("{path}: {message}")]
    Mcap {
        /// The file being written.
        path: String,
        /// The cause.
        message: String,
    },
    /// The output directory exists and does not look like one of ours.
    #[error(
        "{path} exists and is not an urbanscan output directory (no manifest.json or report.json); refusing to replace it"
    )]
    NotOurs {
        /// The directory.
        path: String,
    },
    /// An output file or directory could not be created: `path` is the user's, `cause`
    /// says why, in words about the user's directories (never the internal temporary).
    #[error("cannot create {path}: {cause}")]
    Unwritable {
        /// The output the user asked for.
        path: String,
        /// Why it cannot be created.
        cause: String,
    },
    /// JSON serialisation failed.
    #[error("{path}: {source}")]
    Json {
        /// The file being written.
        path: String,
        /// The cause.
        source: serde_json::Error,
    },
}

impl OutputError {
    pub(crate) fn io(path: &std::path::Path, source: std::io::Error) -> Self {
        OutputError::Io {
            path: path.display().to_string(),
            source,
        }
    }

    /// `output` (the user's path) could not be created because creating `failed` (the
    /// output itself, a temporary beside it or a directory above it) failed with `source`.
    pub fn unwritable(output: &Path, failed: &Path, source: &std::io::Error) -> Self {
        OutputError::Unwritable {
            path: output.display().to_string(),
            cause: creation_cause(failed, source),
        }
    }
}

/// Creates `dir` and the directories above it; an error names `dir` and why.
pub fn create_dir_all(dir: &Path) -> Result<(), OutputError> {
    std::fs::create_dir_all(dir).map_err(|e| OutputError::unwritable(dir, dir, &e))
}

/// Why creating `failed` failed, told from the nearest existing path at or above it: the
/// operating system's own words are misleading there (creating a directory under `/proc`
/// answers "No such file or directory"; under a regular file, "File exists").
fn creation_cause(failed: &Path, e: &std::io::Error) -> String {
    use std::io::ErrorKind;
    let existing = failed
        .ancestors()
        .map(|a| match a.as_os_str().is_empty() {
            true => Path::new("."),
            false => a,
        })
        .find(|a| a.exists());
    let Some(at) = existing else {
        return e.to_string();
    };
    let shown = at.display();
    if !at.is_dir() {
        return format!("{shown} is not a directory");
    }
    match e.kind() {
        ErrorKind::PermissionDenied => format!("no permission to create anything in {shown}"),
        ErrorKind::ReadOnlyFilesystem => format!("{shown} is on a read-only file system"),
        ErrorKind::StorageFull => format!("no space left on the device of {shown}"),
        ErrorKind::QuotaExceeded => format!("disk quota exceeded in {shown}"),
        ErrorKind::NotFound => format!(
            "{shown} does not accept new files or directories (its file system refuses them)"
        ),
        _ => format!("cannot create anything in {shown}: {e}"),
    }
}

/// Writes `text` to `path` whole or not at all, and durably: a temporary file beside it
/// (`.NAME.partial`, removed by [`interrupt`] if the process is interrupted), synced, then
/// renamed over `path`, and the directory synced. An error names `path`, never the
/// temporary, and why. The one writer of single files the user names (`generate --out`,
/// `import-osm --out`, `test --junit`); directories of files use [`StagingDir`] and
/// [`shared::SharedDir`], which sync the same way.
///
/// ```
/// let dir = std::env::temp_dir().join(format!("urbanscan-doc-{}", std::process::id()));
/// std::fs::create_dir_all(&dir).unwrap();
/// let path = dir.join("a.txt");
/// urbanscan::output::write_atomically(&path, "whole\n").unwrap();
/// assert_eq!(std::fs::read_to_string(&path).unwrap(), "whole\n");
/// // A missing directory is an error about the user's path.
/// let err = urbanscan::output::write_atomically(&dir.join("no/such.txt"), "x").unwrap_err();
/// assert!(err.to_string().contains("no/such.txt"), "{err}");
/// std::fs::remove_dir_all(&dir).unwrap();
/// ```
pub fn write_atomically(path: &Path, text: &str) -> Result<(), OutputError> {
    let name = path
        .file_name()
        .map_or_else(|| "output".into(), |n| n.to_string_lossy().into_owned());
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if !parent.exists() {
        return Err(OutputError::Unwritable {
            path: path.display().to_string(),
            cause: format!("{} does not exist", parent.display()),
        });
    }
    let temporary = path.with_file_name(format!(".{name}.partial"));
    interrupt::register(&temporary);
    let written = std::fs::File::create(&temporary).and_then(|mut file| {
        file.write_all(text.as_bytes())?;
        file.sync_all()
    });
    if let Err(e) = written {
        let _ = std::fs::remove_file(&temporary);
        interrupt::unregister(&temporary);
        return Err(OutputError::unwritable(path, &temporary, &e));
    }
    interrupt::settle(&temporary, || std::fs::rename(&temporary, path)).map_err(|e| {
        let _ = std::fs::remove_file(&temporary);
        OutputError::Io {
            path: path.display().to_string(),
            source: e,
        }
    })?;
    sync_dir(parent).map_err(|e| OutputError::io(parent, e))
}

/// Makes a rename in `dir` durable (`fsync` of the directory; a no-op where directories
/// cannot be synced).
fn sync_dir(dir: &Path) -> std::io::Result<()> {
    #[cfg(unix)]
    std::fs::File::open(dir)?.sync_all()?;
    #[cfg(not(unix))]
    let _ = dir;
    Ok(())
}
