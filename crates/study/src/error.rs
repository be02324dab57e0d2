//! The study's errors: invalid input (exit status 2, nothing written) or anything else.

/// Why a study could not be read, expanded, run or written.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// The study is invalid; `path` names the field (`random.parameters.bit.friction.std`).
    #[error("{}{message}", if path.is_empty() { String::new() } else { format!("{path}: ") })]
    Invalid {
        /// Dotted path of the offending field (empty for the file as a whole).
        path: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file or directory.
        path: String,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// polars could not build or write a table.
    #[error("writing {path}: {source}")]
    Table {
        /// The table's file.
        path: String,
        /// polars' reason.
        source: polars::error::PolarsError,
    },
    /// `--fail-fast` stopped the run at a failed sample.
    #[error(
        "sample {sample} failed: {reason} (stopped by --fail-fast; the journal keeps what ran, --resume continues)"
    )]
    FailFast {
        /// The failed sample.
        sample: u64,
        /// Its reason.
        reason: String,
    },
    /// The run ended with samples missing from the journal.
    #[error("only {done} of {total} samples are in the journal; run again with --resume")]
    Incomplete {
        /// Samples journaled.
        done: u64,
        /// Samples of the run.
        total: u64,
    },
    /// Every sample of the study failed.
    #[error("all {count} samples failed; the first (sample {sample}): {reason}")]
    AllFailed {
        /// Number of samples.
        count: u64,
        /// Index of the first failed sample.
        sample: u64,
        /// Its reason.
        reason: String,
    },
}

impl StudyError {
    /// An invalid-input error at `path`.
    pub fn invalid(path: impl Into<String>, message: impl Into<String>) -> StudyError {
        StudyError::Invalid { path: path.into(), message: message.into() }
    }

    /// Maps an I/O error on `path` (`.map_err(StudyError::io(&path))`).
    pub fn io(path: &std::path::Path) -> impl Fn(std::io::Error) -> StudyError + '_ {
        move |source| StudyError::Io { path: path.display().to_string(), source }
    }

    /// Maps a polars error on the table at `path`.
    pub fn table(path: &std::path::Path) -> impl Fn(polars::error::PolarsError) -> StudyError + '_ {
        move |source| StudyError::Table { path: path.display().to_string(), source }
    }

    /// Whether this is invalid input (exit status 2) rather than a failure to run (1).
    pub fn is_invalid(&self) -> bool {
        matches!(self, StudyError::Invalid { .. })
    }
}
