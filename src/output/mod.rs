//! Output files: all-or-nothing output directories, directories shared by concurrent
//! jobs ([`shared`]), the Parquet datasets of
//! `urbanscan simulate`, manifests and checksums. Schemas are documented in `docs/outputs.md`.

pub mod manifest;
pub mod mcap;
pub mod parquet;
pub mod ros2;
pub mod shared;
pub mod staging;

pub use staging::StagingDir;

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
}
