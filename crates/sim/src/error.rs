//! The simulator's errors: each names the file and the item that was wrong.

use std::path::PathBuf;

/// Everything that can go wrong when building or configuring a world.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A robot folder does not hold what a robot folder holds.
    #[error("robot folder {dir}: {message}")]
    RobotFolder { dir: PathBuf, message: String },
    /// The URDF is not well-formed XML or not a URDF.
    #[error("{file}: malformed URDF: {message}")]
    UrdfParse { file: String, message: String },
    /// The URDF parses but describes something this simulator cannot use.
    #[error("{file}: {item}: {message}")]
    UrdfInvalid {
        file: String,
        item: String,
        message: String,
    },
    /// The roles file is not valid TOML or has unknown or missing keys.
    #[error("{file}: malformed roles file: {message}")]
    RolesParse { file: String, message: String },
    /// The roles file names a joint the URDF does not have (or one of the wrong kind).
    #[error("{file}: {key} names joint `{joint}`, {problem}")]
    RolesJoint {
        file: String,
        key: String,
        joint: String,
        problem: String,
    },
    /// The roles file names a link the URDF does not have.
    #[error("{file}: {key} names link `{link}`, which the URDF does not have")]
    RolesLink { file: String, key: String, link: String },
    /// The roles file's names exist but do not fit together: a joint or link given two roles,
    /// arm joints that are not one chain from the shoulder, cameras sharing a link.
    #[error("{file}: {message}")]
    RolesConflict { file: String, message: String },
    /// A setting is outside its allowed range.
    #[error("{source_name}: setting `{key}` = {value} is out of range: {expected}")]
    OutOfRange {
        source_name: String,
        key: String,
        value: String,
        expected: String,
    },
    /// A settings file is not valid TOML, or has unknown keys or wrong types.
    #[error("{file}: {message}")]
    ConfigParse { file: String, message: String },
    /// A caller passed a vector of the wrong length.
    #[error("{what}: expected {expected} values, got {got}")]
    Dimension {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    /// An image could not be encoded or written.
    #[error("cannot write image {path}: {message}")]
    Image { path: PathBuf, message: String },
}

impl SimError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        SimError::Io {
            path: path.into(),
            source,
        }
    }
}
