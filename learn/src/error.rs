//! The one error type of kestrel-learn.

use std::path::PathBuf;

/// What can go wrong while training, checkpointing or executing a learned policy.
#[derive(Debug, thiserror::Error)]
pub enum LearnError {
    /// A tensor operation failed (shape mismatch, allocation): a bug or a corrupt checkpoint.
    #[error("tensor operation failed: {0}")]
    Tensor(#[from] candle_core::Error),
    /// A checkpoint or policy file could not be read, written or understood.
    #[error("checkpoint {path}: {reason}")]
    Checkpoint {
        /// The file.
        path: PathBuf,
        /// Why it failed.
        reason: String,
    },
    /// A run's settings that cannot train together (core's check, naming the field).
    #[error(transparent)]
    Settings(#[from] kestrel_core::validation::SpecError),
    /// A checkpoint or policy does not fit the environment it is used with.
    #[error("{field}: {reason}")]
    Mismatch {
        /// What disagrees (e.g. `obs_dim`).
        field: &'static str,
        /// How.
        reason: String,
    },
}

/// Result with [`LearnError`].
pub type Result<T> = std::result::Result<T, LearnError>;
