//! The service's errors: [`StoreError`] when the results folder cannot be read or
//! written, and [`Refusal`] when a request is turned down (its [`ErrorCode`] is the
//! reply's `code`).

use parquet::errors::ParquetError;
use std::path::{Path, PathBuf};
use tactbench_schemas::messages::{ErrorCode, ErrorReply};
use tactbench_tables::layout::FileError;
use tactbench_tables::TableError;

/// The results folder could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// A file or folder operation failed (a full disk, a permission).
    #[error(transparent)]
    File(#[from] FileError),
    /// Parquet could not write or read a file.
    #[error("{}: {source}", path.display())]
    Parquet {
        path: PathBuf,
        #[source]
        source: ParquetError,
    },
    /// A file is there but is not what tactbench wrote (a damaged manifest, a stored
    /// sweep that no longer parses, a results file without its columns).
    #[error("{}: {reason}", path.display())]
    Damaged { path: PathBuf, reason: String },
    /// Record batches that do not fit together (never for data that passed validation).
    #[error(transparent)]
    Table(#[from] TableError),
    /// A writer thread panicked.
    #[error("{0}")]
    Panicked(String),
}

impl StoreError {
    /// Wraps a Parquet error with its file (for `map_err`).
    pub fn parquet(path: &Path) -> impl FnOnce(ParquetError) -> StoreError + '_ {
        move |source| StoreError::Parquet {
            path: path.to_path_buf(),
            source,
        }
    }

    pub fn damaged(path: &Path, reason: impl std::fmt::Display) -> StoreError {
        StoreError::Damaged {
            path: path.to_path_buf(),
            reason: reason.to_string(),
        }
    }
}

impl From<arrow_schema::ArrowError> for StoreError {
    fn from(error: arrow_schema::ArrowError) -> Self {
        StoreError::Table(TableError::Arrow(error))
    }
}

/// Why a request was turned down (nothing of it was kept).
#[derive(Debug, PartialEq, Eq, thiserror::Error)]
pub enum Refusal {
    /// No sweep of that name here.
    #[error("{0}")]
    UnknownSweep(String),
    /// It does not fit its lease, its sweep or the tables; or a sweep that does not
    /// validate, or whose name is taken.
    #[error("{0}")]
    Invalid(String),
    /// The coordinator cannot store results right now (paused, or a write failed): ask
    /// again later.
    #[error("{0}")]
    Unavailable(String),
    /// A hand-in for a sweep that was cancelled: nothing of it is kept, and it does not
    /// count against the worker.
    #[error("{0}")]
    Cancelled(String),
    /// The user may not do this (cancel another client's sweep).
    #[error("{0}")]
    Forbidden(String),
}

impl Refusal {
    /// The error reply code that says what kind of refusal it is.
    pub fn code(&self) -> ErrorCode {
        match self {
            Refusal::UnknownSweep(_) => ErrorCode::UnknownSweep,
            Refusal::Invalid(_) => ErrorCode::Invalid,
            Refusal::Unavailable(_) => ErrorCode::Unavailable,
            Refusal::Cancelled(_) => ErrorCode::Cancelled,
            Refusal::Forbidden(_) => ErrorCode::Forbidden,
        }
    }
}

impl From<Refusal> for ErrorReply {
    fn from(refusal: Refusal) -> Self {
        ErrorReply::new(refusal.code(), refusal.to_string())
    }
}
