//! Errors of the report layer.

use std::path::PathBuf;

/// Error while computing metrics or writing report files.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// Reading or writing a file failed.
    #[error("I/O error on {}: {source}", path.display())]
    Io {
        /// The file or directory concerned.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// Serialising JSON failed.
    #[error("JSON error on {}: {source}", path.display())]
    Json {
        /// The file concerned.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: serde_json::Error,
    },
    /// Drawing or encoding a plot failed.
    #[error("plot error on {}: {message}", path.display())]
    Plot {
        /// The image file concerned.
        path: PathBuf,
        /// The plotting backend's message.
        message: String,
    },
    /// The run cannot be judged (inconsistent, or nothing after the settling time).
    #[error(transparent)]
    Metrics(#[from] smcspo_core::metrics::MetricsError),
}

impl ReportError {
    /// Wraps an I/O error with the path it concerns.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }
}
