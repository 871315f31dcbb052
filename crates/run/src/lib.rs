//! # within-reach-run: runs, stage after stage
//!
//! Orchestration above the stages and the evaluation: one stage into its directory
//! ([`stage`], `within-reach train`), the whole pipeline with its evaluation at the end
//! ([`pipeline`], `within-reach run`), resume of either, and the speed of stage 3's loop
//! ([`bench`](mod@bench)). The rules about what may be trained, resumed or evaluated live here, so that the
//! command line only parses and prints.
//!
//! It wires the evaluation's ground truth into stage 3's metrics (written beside the robot's own
//! figures, never read by the learner) and, when a fixation config asks for `reward = oracle`
//! (the comparison of ref. \[11\]), the oracle's localiser into stage 1's reward.

pub mod bench;
mod error;
pub mod lock;
pub mod pipeline;
pub mod stage;
pub mod sweep;

pub use error::RunError;

/// What a run reports as it goes: a stage starts, an episode ends (`done` episodes, a short
/// text of the stage's running figures), the evaluation starts, or a warning.
pub enum Progress<'a> {
    Stage {
        name: &'a str,
        episodes: usize,
    },
    Episode {
        done: usize,
        message: String,
    },
    Evaluating,
    /// Something the researcher should know before the next stage starts (e.g. few stage-2
    /// pairs for f_eta).
    Warning(String),
}
