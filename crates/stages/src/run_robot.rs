//! The robot a run trained on. A run directory (or a stage directory trained on its own) keeps a
//! copy of its robot in `robot/` (the URDF and the roles file); every later command on it
//! (`--resume`, `eval`, `report`, `render --episode`, a stage trained `--from` it) uses that copy,
//! and one asked for another robot is refused, naming the first difference. A directory written
//! before runs kept their robot was trained on the built-in one.

use std::path::{Path, PathBuf};

use crate::run_dir::{RunDirError, files};
use within_reach_sim::{RobotFiles, SimConfig, World};

/// Name of the folder a run directory keeps its robot in.
pub const ROBOT_DIR: &str = "robot";

/// The folder holding the robot of the run or stage directory `dir`: `dir/robot`, or, for a stage
/// inside a run directory, the run's.
pub fn robot_dir(dir: &Path) -> Option<PathBuf> {
    // `--from .` has no parent until it is made absolute
    let dir = &std::path::absolute(dir).unwrap_or_else(|_| dir.to_path_buf());
    let own = dir.join(ROBOT_DIR);
    if own.is_dir() {
        return Some(own);
    }
    let parent = dir.parent()?.join(ROBOT_DIR);
    (parent.is_dir() && dir.parent()?.join(files::CONFIG).exists()).then_some(parent)
}

/// The robot `dir` was trained on: its saved copy, or the built-in robot for a directory that
/// has none (written before runs kept their robot).
pub fn trained_robot(dir: &Path) -> Result<RobotFiles, RunDirError> {
    match robot_dir(dir) {
        Some(d) => Ok(RobotFiles::load(&d, None)?),
        None => Ok(RobotFiles::builtin()),
    }
}

/// The world to continue or evaluate `dir` in: its robot, with the default simulator settings.
/// With `asked` (a `--robot`), refused unless it is the same robot (same URDF and roles texts).
pub fn world_of(dir: &Path, asked: Option<&RobotFiles>) -> Result<World, RunDirError> {
    let trained = trained_robot(dir)?;
    if let Some(asked) = asked {
        refuse_other(dir, &trained, asked)?;
    }
    Ok(World::from_robot(trained, SimConfig::default())?)
}

/// Refused unless `asked` is the robot `dir` trained on.
pub fn refuse_other(dir: &Path, trained: &RobotFiles, asked: &RobotFiles) -> Result<(), RunDirError> {
    match trained.difference(asked) {
        None => Ok(()),
        Some(difference) => Err(RunDirError::OtherRobot(format!(
            "--robot {}: {} was trained on another robot ({}): {difference}",
            asked.origin,
            dir.display(),
            trained.origin
        ))),
    }
}

/// Saves `world`'s robot into `dir/robot` unless `dir` (or the run holding it) already keeps one,
/// which must then be `world`'s (refused otherwise: a run continues on the body it started on).
/// A directory written before runs kept their robot continues only on the built-in robot.
pub fn keep_robot(dir: &Path, world: &World) -> Result<(), RunDirError> {
    let own = world.robot_files();
    if own.urdf.is_empty() {
        // a world built in memory from parsed parts (tests): nothing to copy or compare
        return Ok(());
    }
    if robot_dir(dir).is_some() || dir.join(files::CONFIG).exists() {
        return refuse_other(dir, &trained_robot(dir)?, own);
    }
    Ok(own.save(&dir.join(ROBOT_DIR))?)
}
