//! The crate's one error type: every variant names what was wrong and where.

use std::path::PathBuf;

/// Errors of the learning crate. Checkpoint variants name the file and, where it applies, the
/// tensor, so that a truncated or mismatched checkpoint says what to look at.
#[derive(Debug, thiserror::Error)]
pub enum LearnError {
    /// A config field is out of range; `field` is its dotted path (e.g. `ddpg.tau`).
    #[error("invalid config field `{field}`: {reason}")]
    InvalidConfig {
        /// Dotted path of the field.
        field: String,
        /// What is wrong with its value.
        reason: String,
    },
    /// A slice handed in has the wrong length.
    #[error("shape mismatch in {what}: expected {expected} values, got {got}")]
    Shape {
        /// Which argument.
        what: String,
        /// Expected number of values.
        expected: usize,
        /// Received number of values.
        got: usize,
    },
    /// Reading, writing, syncing or renaming a file failed.
    #[error("i/o error on {path}: {source}")]
    Io {
        /// The file concerned.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A safetensors file could not be parsed (truncated, corrupt header, ...).
    #[error("cannot parse safetensors file {path} (corrupt, cut, or not a safetensors file): {reason}")]
    Safetensors {
        /// The file concerned.
        path: PathBuf,
        /// Parser message.
        reason: String,
    },
    /// A tensor is missing from a checkpoint file.
    #[error("checkpoint {path} has no tensor `{tensor}`")]
    MissingTensor {
        /// The file concerned.
        path: PathBuf,
        /// The tensor name.
        tensor: String,
    },
    /// A tensor in a checkpoint has the wrong shape or dtype.
    #[error("checkpoint {path}: tensor `{tensor}` has shape {found:?} ({dtype}), expected {expected:?} (F32)")]
    TensorMismatch {
        /// The file concerned.
        path: PathBuf,
        /// The tensor name.
        tensor: String,
        /// Shape expected by the network being loaded.
        expected: Vec<usize>,
        /// Shape found in the file.
        found: Vec<usize>,
        /// Dtype found in the file.
        dtype: String,
    },
    /// A JSON side file could not be parsed or written.
    #[error("json error in {path}: {source}")]
    Json {
        /// The file concerned.
        path: PathBuf,
        /// The underlying error.
        source: serde_json::Error,
    },
    /// A checkpoint was written for a different configuration than the one loading it.
    #[error("checkpoint {path} does not match the configuration: {reason}")]
    ConfigMismatch {
        /// The file concerned.
        path: PathBuf,
        /// What differs.
        reason: String,
    },
    /// A file's content does not match the checksum written with it (flipped bits, a partial
    /// copy, an edit): it is refused rather than used.
    #[error("{path} is corrupt: {reason}; restore it from a copy or train it again")]
    Checksum {
        /// The file concerned.
        path: PathBuf,
        /// What was found.
        reason: String,
    },
    /// A training loop stopped at an episode boundary because a stop was requested
    /// ([`crate::stop`]: SIGINT or SIGTERM in the command line); its checkpoint was written.
    #[error("stopped by {signal} with {episodes_done} episodes done; the checkpoint is written")]
    Stopped {
        /// The signal's name (`SIGINT`, `SIGTERM`) or what asked.
        signal: String,
        /// Episodes of the stage done (the checkpoint's).
        episodes_done: usize,
    },
    /// Not enough transitions in the replay buffer for one batch.
    #[error("replay buffer holds {len} transitions, fewer than the batch size {batch}")]
    NotEnoughTransitions {
        /// Transitions stored.
        len: usize,
        /// Batch size asked for.
        batch: usize,
    },
}

/// Shorthand for results of this crate.
pub type Result<T, E = LearnError> = std::result::Result<T, E>;

pub(crate) fn invalid(field: &str, reason: impl Into<String>) -> LearnError {
    LearnError::InvalidConfig {
        field: field.to_string(),
        reason: reason.into(),
    }
}

pub(crate) fn check_len(what: &str, expected: usize, got: usize) -> Result<()> {
    if expected == got {
        Ok(())
    } else {
        Err(LearnError::Shape {
            what: what.to_string(),
            expected,
            got,
        })
    }
}
