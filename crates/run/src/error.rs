//! What can go wrong running a stage or a whole run.

use std::path::PathBuf;

use within_reach_eval::fixation::EvalError;
use within_reach_learn::LearnError;
use within_reach_sim::SimError;
use within_reach_stages::config::ConfigError;
use within_reach_stages::run_dir::RunDirError;

/// An error of a run, naming what and where; the errors of the layers below keep their source.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    RunDir(#[from] RunDirError),
    #[error(transparent)]
    Eval(#[from] EvalError),
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Learn(#[from] LearnError),
    /// The simulator's error (boxed: the error stays small).
    #[error(transparent)]
    Sim(Box<SimError>),
    /// A request refused before any work, nothing changed: `what` names the argument and the
    /// path (`--from DIR`), `reason` says why and what to do.
    #[error("{what}: {reason}")]
    Refused { what: String, reason: String },
    /// Another process works in the run directory (or in the run holding it).
    #[error("{}: {reason}", dir.display())]
    Locked { dir: PathBuf, reason: String },
    #[error("{}: {context}", path.display())]
    Io {
        path: PathBuf,
        context: String,
        #[source]
        source: std::io::Error,
    },
}

impl From<SimError> for RunError {
    fn from(e: SimError) -> Self {
        RunError::Sim(Box::new(e))
    }
}

impl RunError {
    /// True when a training loop stopped on request ([`within_reach_learn::stop`]: SIGINT or
    /// SIGTERM) after writing its checkpoint: the run resumes exactly.
    pub fn is_stop(&self) -> bool {
        matches!(
            self,
            RunError::Learn(LearnError::Stopped { .. })
                | RunError::RunDir(RunDirError::Learn(LearnError::Stopped { .. }))
        )
    }

    pub(crate) fn refused(what: impl Into<String>, reason: impl Into<String>) -> Self {
        RunError::Refused {
            what: what.into(),
            reason: reason.into(),
        }
    }
}
