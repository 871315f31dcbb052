//! The roles file: which URDF joints and links are the head's, the arm's, the cameras, the palm
//! and the touch areas. With it, another URDF can be dropped in without code changes.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Deserialize;

use crate::error::SimError;
use crate::robot::{JointKind, Robot};

/// Number of arm joints the paper's method drives (q_robot is 7-dimensional).
pub const ARM_DOF: usize = 7;
/// Number of touch areas in the paper's state (3 fingers x 3 areas, less one proximal area).
pub const TOUCH_AREAS: usize = 8;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct RolesFile {
    head: HeadRoles,
    arm: ArmRoles,
    cameras: BTreeMap<String, CameraRole>,
    touch: TouchRoles,
    #[serde(default)]
    collision: CollisionRoles,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct HeadRoles {
    tilt: String,
    pan_left: String,
    pan_right: String,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct ArmRoles {
    joints: Vec<String>,
    finger: String,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraRole {
    link: String,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct TouchRoles {
    palm: Vec<String>,
    areas: Vec<String>,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct CollisionRoles {
    #[serde(default)]
    ignore: Vec<[String; 2]>,
}

/// Roles resolved against a robot: indices into its joints, configuration vector and links.
#[derive(Debug, Clone)]
pub struct Roles {
    /// Configuration indices of (tilt, pan_left, pan_right).
    pub head_q: [usize; 3],
    /// Joint index of the tilt joint (its child subtree is the head, hidden from the cameras).
    pub head_tilt_joint: usize,
    /// Configuration indices of the 7 arm joints, shoulder to wrist.
    pub arm_q: [usize; ARM_DOF],
    /// Joint index of the first arm joint (its child subtree moves with the arm).
    pub arm_first_joint: usize,
    /// Configuration index of the driven finger joint.
    pub finger_q: usize,
    /// Link index of the left and right camera links.
    pub camera_links: [usize; 2],
    /// Links that form the palm (success is one of them touching the object).
    pub palm_links: Vec<usize>,
    /// The 8 touch-area links, in state order.
    pub touch_links: [usize; TOUCH_AREAS],
    /// Link pairs never checked for collision.
    pub ignore_pairs: Vec<(usize, usize)>,
}

impl Roles {
    /// Reads a roles file and resolves it against `robot`.
    pub fn from_file(path: &Path, robot: &Robot) -> Result<Self, SimError> {
        let text = std::fs::read_to_string(path).map_err(|e| SimError::io(path, e))?;
        Self::from_toml_str(&text, &path.display().to_string(), robot)
    }

    /// Parses roles TOML; `file` names it in errors.
    pub fn from_toml_str(text: &str, file: &str, robot: &Robot) -> Result<Self, SimError> {
        let raw: RolesFile = toml::from_str(text).map_err(|e| SimError::RolesParse {
            file: file.to_string(),
            message: e.to_string(),
        })?;
        let revolute = |key: &str, name: &str| -> Result<(usize, usize), SimError> {
            let err = |problem: &str| SimError::RolesJoint {
                file: file.to_string(),
                key: key.to_string(),
                joint: name.to_string(),
                problem: problem.to_string(),
            };
            let ji = robot.joint(name).ok_or_else(|| err("which the URDF does not have"))?;
            let j = &robot.joints[ji];
            if j.kind != JointKind::Revolute {
                return Err(err("which is not a revolute joint"));
            }
            Ok((ji, j.q_index.expect("revolute joints have a configuration index")))
        };
        let link = |key: &str, name: &str| -> Result<usize, SimError> {
            robot.link(name).ok_or_else(|| SimError::RolesLink {
                file: file.to_string(),
                key: key.to_string(),
                link: name.to_string(),
            })
        };
        let (head_tilt_joint, tilt) = revolute("head.tilt", &raw.head.tilt)?;
        let (_, pan_left) = revolute("head.pan_left", &raw.head.pan_left)?;
        let (_, pan_right) = revolute("head.pan_right", &raw.head.pan_right)?;
        if raw.arm.joints.len() != ARM_DOF {
            return Err(SimError::RolesParse {
                file: file.to_string(),
                message: format!(
                    "arm.joints must name {ARM_DOF} joints, it names {}",
                    raw.arm.joints.len()
                ),
            });
        }
        let mut arm_q = [0usize; ARM_DOF];
        let mut arm_first_joint = 0;
        for (i, name) in raw.arm.joints.iter().enumerate() {
            let (ji, qi) = revolute(&format!("arm.joints[{i}]"), name)?;
            if i == 0 {
                arm_first_joint = ji;
            }
            arm_q[i] = qi;
        }
        let (_, finger_q) = revolute("arm.finger", &raw.arm.finger)?;
        let mut camera_links = [0usize; 2];
        for (i, side) in ["left", "right"].iter().enumerate() {
            let cam = raw.cameras.get(*side).ok_or_else(|| SimError::RolesParse {
                file: file.to_string(),
                message: format!("missing [cameras.{side}]"),
            })?;
            camera_links[i] = link(&format!("cameras.{side}.link"), &cam.link)?;
        }
        if let Some(extra) = raw.cameras.keys().find(|k| *k != "left" && *k != "right") {
            return Err(SimError::RolesParse {
                file: file.to_string(),
                message: format!("unknown camera `cameras.{extra}` (only left and right)"),
            });
        }
        let mut palm_links = Vec::new();
        for (i, name) in raw.touch.palm.iter().enumerate() {
            palm_links.push(link(&format!("touch.palm[{i}]"), name)?);
        }
        if palm_links.is_empty() {
            return Err(SimError::RolesParse {
                file: file.to_string(),
                message: "touch.palm must name at least one link".into(),
            });
        }
        if raw.touch.areas.len() != TOUCH_AREAS {
            return Err(SimError::RolesParse {
                file: file.to_string(),
                message: format!(
                    "touch.areas must name {TOUCH_AREAS} links, it names {}",
                    raw.touch.areas.len()
                ),
            });
        }
        let mut touch_links = [0usize; TOUCH_AREAS];
        for (i, name) in raw.touch.areas.iter().enumerate() {
            touch_links[i] = link(&format!("touch.areas[{i}]"), name)?;
        }
        let mut ignore_pairs = Vec::new();
        for (i, [a, b]) in raw.collision.ignore.iter().enumerate() {
            ignore_pairs.push((
                link(&format!("collision.ignore[{i}][0]"), a)?,
                link(&format!("collision.ignore[{i}][1]"), b)?,
            ));
        }
        let arm_links = robot.subtree(robot.joints[arm_first_joint].child);
        for (key, l) in palm_links
            .iter()
            .map(|&l| ("touch.palm", l))
            .chain(touch_links.iter().map(|&l| ("touch.areas", l)))
        {
            if !arm_links.contains(&l) {
                return Err(SimError::RolesParse {
                    file: file.to_string(),
                    message: format!("{key}: link `{}` is not carried by the arm", robot.links[l].name),
                });
            }
        }
        Ok(Roles {
            head_q: [tilt, pan_left, pan_right],
            head_tilt_joint,
            arm_q,
            arm_first_joint,
            finger_q,
            camera_links,
            palm_links,
            touch_links,
            ignore_pairs,
        })
    }
}
