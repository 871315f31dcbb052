//! # within-reach-eval: how well the robot learned, measured with what the learner never sees
//!
//! This crate may use the simulator's geometry ([`within_reach_sim::oracle`], the `oracle`
//! feature): it computes the ground truth the paper estimated by hand (which table positions are
//! within reach), the metrics and figures of the paper's Section III ([`summary`]: Fig. 4, Fig. 5,
//! `summary.json`, `report`), and renders. It reads run directories; it never trains.

pub mod fixation;
pub mod ground_truth;
pub mod hand_eye;
pub mod plot;
pub mod reach;
pub mod render;
pub mod robot_check;
pub mod summary;

pub use ground_truth::{GroundTruth, GroundTruthConfig, ReachabilityGrid};
