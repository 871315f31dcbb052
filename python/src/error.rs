//! `within_reach.Error`: what the library refuses (a robot file, a run directory, a setting),
//! with the library's own message, which names the file or the key. A subclass of ValueError.

use pyo3::prelude::*;

pyo3::create_exception!(
    within_reach,
    Error,
    pyo3::exceptions::PyValueError,
    "A robot, a run directory or a setting that within-reach refuses; the message says what and where."
);

/// The simulator's refusal (a URDF, a roles file, the simulator's settings).
pub fn sim_error(e: within_reach_sim::SimError) -> PyErr {
    Error::new_err(e.to_string())
}

/// A run directory's or a stage's refusal, with the directory.
pub fn run_dir_error(dir: &std::path::Path, e: impl std::fmt::Display) -> PyErr {
    Error::new_err(format!("{}: {e}", dir.display()))
}

/// A learning-core refusal (a config, a checkpoint).
pub fn learn_error(e: within_reach_learn::LearnError) -> PyErr {
    Error::new_err(e.to_string())
}
