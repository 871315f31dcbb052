//! # within-reach-stages: the paper, readable top to bottom
//!
//! - [`perception`]: where is the object, where is the hand, from pixels alone.
//!
//! Stage code talks to the simulator through [`within_reach_sim::World`]'s senses and actions
//! only (joint angles, pixels, touch). It never imports `within_reach_sim::oracle`: only tests and
//! the evaluation crate may.

pub mod config;
pub mod fixation;
pub mod hand_eye;
pub mod perception;
pub mod reach;
pub mod run_dir;
pub mod run_robot;
pub mod tasks;
