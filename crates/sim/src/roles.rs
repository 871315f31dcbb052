//! The roles file: which URDF joints and links are the head's, the arm's, the cameras, the palm
//! and the touch areas, and the postures and ranges a person chooses when setting a robot up (the
//! arm's rest posture, q0, stage 2's arm domain, the head's ranges). With it, another URDF can be
//! dropped in without code changes: nothing body-specific stays in the learning code.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Deserialize;

use crate::error::SimError;
use crate::robot::{JointKind, Robot};

/// The most touch areas a roles file may name ([`crate::Touch`] holds one bit per area).
pub const MAX_TOUCH_AREAS: usize = 64;
/// The most arm joints a roles file may name (a bound on the learner's input, not on the method).
pub const MAX_ARM_JOINTS: usize = 32;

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
    #[serde(default)]
    tilt_range: Option<[f32; 2]>,
    #[serde(default)]
    start_tilt: Option<[f32; 2]>,
    #[serde(default)]
    start_pan: Option<[f32; 2]>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct ArmRoles {
    joints: Vec<String>,
    finger: String,
    rest: Option<Vec<f32>>,
    q0: Option<Vec<f32>>,
    #[serde(default)]
    domain: Option<Vec<[f32; 2]>>,
    #[serde(default)]
    finger_motion: Option<Vec<f32>>,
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
    #[serde(default)]
    decompose: Vec<String>,
}

/// Roles resolved against a robot: indices into its joints, configuration vector and links.
#[derive(Debug, Clone)]
pub struct Roles {
    /// Configuration indices of (tilt, pan_left, pan_right).
    pub head_q: [usize; 3],
    /// Joint index of the tilt joint (its child subtree is the head, hidden from the cameras).
    pub head_tilt_joint: usize,
    /// Configuration indices of the arm joints (`arm.joints`, any count), shoulder to wrist.
    pub arm_q: Vec<usize>,
    /// Joint index of the first arm joint (its child subtree moves with the arm).
    pub arm_first_joint: usize,
    /// Configuration index of the driven finger joint.
    pub finger_q: usize,
    /// Link index of the left and right camera links.
    pub camera_links: [usize; 2],
    /// Links that form the palm (success is one of them touching the object).
    pub palm_links: Vec<usize>,
    /// The touch-area links (`touch.areas`, any count), in state order.
    pub touch_links: Vec<usize>,
    /// Link pairs never checked for collision.
    pub ignore_pairs: Vec<(usize, usize)>,
    /// Links whose collision meshes collide as a convex decomposition rather than one convex
    /// hull (`collision.decompose`): where a hull is too coarse (a gripper's jaws, a hollow).
    pub decompose_links: Vec<usize>,
    /// The postures and ranges a person chose for this body.
    pub posture: Posture,
}

/// The body-specific choices of a roles file: where the arm rests while the head looks at the
/// table, where it starts reaching, where stage 2 moves it, where the head may look. A person
/// decides them when setting a robot up (the paper's q0 is one); `within-reach check` tells
/// whether they do what they are for (it may use geometry: it is the person's tool).
#[derive(Debug, Clone, PartialEq)]
pub struct Posture {
    /// `arm.rest`: the arm's posture while the cameras look for an object (out of their view).
    pub rest: Vec<f32>,
    /// `arm.q0`: where the arm starts every stage-3 episode (the hand in view of both cameras);
    /// the centre of stage 2's arm domain unless `arm.domain` is given.
    pub q0: Vec<f32>,
    /// `arm.domain`: each arm joint's range for stage 2's random poses, or `None` (a half-width
    /// around q0, the stage's `arm_half_width`).
    pub domain: Option<Vec<[f32; 2]>>,
    /// `head.tilt_range`: the range the tilt is kept in during the fixation stages (the table in
    /// view); default: the tilt joint's limits.
    pub tilt_range: [f32; 2],
    /// `head.start_tilt`: the range an episode's random initial tilt is drawn from; default:
    /// `tilt_range`.
    pub start_tilt: [f32; 2],
    /// `head.start_pan`: the range each pan's random initial angle is drawn from; default: the
    /// pan joints' common limits.
    pub start_pan: [f32; 2],
    /// `arm.finger_motion`: the finger positions stage 2's pre-defined motion visits in turn
    /// (radians, or metres for a sliding finger); default: 10% inside its lower limit, 10% inside
    /// its upper limit, and back.
    pub finger_motion: Vec<f32>,
}

impl Roles {
    /// The number of arm joints (`arm.joints`): q_robot's width and stage 3's action's.
    pub fn arm_dof(&self) -> usize {
        self.arm_q.len()
    }

    /// The number of touch areas (`touch.areas`): the touch bits of stage 3's state.
    pub fn touch_areas(&self) -> usize {
        self.touch_links.len()
    }

    /// Reads a roles file and resolves it against `robot`.
    pub fn from_file(path: &Path, robot: &Robot) -> Result<Self, SimError> {
        let text = std::fs::read_to_string(path).map_err(|e| SimError::io(path, e))?;
        Self::from_toml_str(&text, &path.display().to_string(), robot)
    }

    /// Parses roles TOML; `file` names it in errors. Refuses names the URDF does not have and
    /// roles that do not fit together (a joint or link with two roles, arm joints that are not one
    /// chain from the shoulder, cameras sharing a link or a place).
    pub fn from_toml_str(text: &str, file: &str, robot: &Robot) -> Result<Self, SimError> {
        let raw: RolesFile = toml::from_str(text).map_err(|e| SimError::RolesParse {
            file: file.to_string(),
            message: e.to_string(),
        })?;
        // a moving joint's indices; `sliding_ok`: a prismatic joint will do too (the finger)
        let moving = |key: &str, name: &str, sliding_ok: bool| -> Result<(usize, usize), SimError> {
            let err = |problem: &str| SimError::RolesJoint {
                file: file.to_string(),
                key: key.to_string(),
                joint: name.to_string(),
                problem: problem.to_string(),
            };
            let ji = robot.joint(name).ok_or_else(|| err("which the URDF does not have"))?;
            let j = &robot.joints[ji];
            if j.mimic.is_some() {
                return Err(err(
                    "which follows another joint (a URDF mimic): name the joint it follows",
                ));
            }
            match j.kind {
                JointKind::Revolute => {}
                JointKind::Prismatic if sliding_ok => {}
                JointKind::Prismatic => return Err(err("which is a prismatic joint; this role needs a revolute one")),
                JointKind::Fixed if sliding_ok => return Err(err("which is not a revolute or prismatic joint")),
                JointKind::Fixed => return Err(err("which is not a revolute joint")),
            }
            Ok((ji, j.q_index.expect("moving joints have a configuration index")))
        };
        let revolute = |key: &str, name: &str| moving(key, name, false);
        let link = |key: &str, name: &str| -> Result<usize, SimError> {
            robot.link(name).ok_or_else(|| SimError::RolesLink {
                file: file.to_string(),
                key: key.to_string(),
                link: name.to_string(),
            })
        };
        let (head_tilt_joint, tilt) = revolute("head.tilt", &raw.head.tilt)?;
        let (pan_left_joint, pan_left) = revolute("head.pan_left", &raw.head.pan_left)?;
        let (pan_right_joint, pan_right) = revolute("head.pan_right", &raw.head.pan_right)?;
        let n_arm = raw.arm.joints.len();
        if !(1..=MAX_ARM_JOINTS).contains(&n_arm) {
            return Err(SimError::RolesParse {
                file: file.to_string(),
                message: format!(
                    "arm.joints must name between 1 and {MAX_ARM_JOINTS} joints, shoulder to wrist; it names {n_arm}"
                ),
            });
        }
        let mut arm_q = Vec::with_capacity(n_arm);
        let mut arm_joints = Vec::with_capacity(n_arm);
        for (i, name) in raw.arm.joints.iter().enumerate() {
            let (ji, qi) = revolute(&format!("arm.joints[{i}]"), name)?;
            arm_joints.push(ji);
            arm_q.push(qi);
        }
        let arm_first_joint = arm_joints[0];
        let (finger_joint, finger_q) = moving("arm.finger", &raw.arm.finger, true)?;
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
        if raw.touch.areas.len() > MAX_TOUCH_AREAS {
            return Err(SimError::RolesParse {
                file: file.to_string(),
                message: format!(
                    "touch.areas names {} links; at most {MAX_TOUCH_AREAS} touch areas are supported",
                    raw.touch.areas.len()
                ),
            });
        }
        let mut touch_links = Vec::with_capacity(raw.touch.areas.len());
        for (i, name) in raw.touch.areas.iter().enumerate() {
            touch_links.push(link(&format!("touch.areas[{i}]"), name)?);
        }
        let mut ignore_pairs = Vec::new();
        for (i, [a, b]) in raw.collision.ignore.iter().enumerate() {
            ignore_pairs.push((
                link(&format!("collision.ignore[{i}][0]"), a)?,
                link(&format!("collision.ignore[{i}][1]"), b)?,
            ));
        }
        let mut decompose_links = Vec::new();
        for (i, name) in raw.collision.decompose.iter().enumerate() {
            let key = format!("collision.decompose[{i}]");
            let l = link(&key, name)?;
            if !robot.links[l]
                .shapes
                .iter()
                .any(|s| matches!(s.primitive, crate::shape::Primitive::Mesh(_)))
            {
                return Err(SimError::RolesParse {
                    file: file.to_string(),
                    message: format!(
                        "{key}: link `{name}` has no collision mesh to decompose (only meshes are decomposed)"
                    ),
                });
            }
            // VHACD fills the inside of a closed surface: an open one gives parts that are not
            // the link's volume
            for s in &robot.links[l].shapes {
                if let crate::shape::Primitive::Mesh(m) = &s.primitive
                    && !m.defects.closed()
                {
                    return Err(SimError::RolesParse {
                        file: file.to_string(),
                        message: format!(
                            "{key}: link `{name}`'s collision mesh {} is not a closed surface ({} edges of an odd \
                             number of triangles, the rims of holes or fins; {} of more than two): a convex decomposition fills the inside of a \
                             closed surface; without `decompose` the link collides on the mesh's convex hull, \
                             which needs none",
                            m.file.display(),
                            m.defects.open,
                            m.defects.shared
                        ),
                    });
                }
            }
            if decompose_links.contains(&l) {
                return Err(SimError::RolesParse {
                    file: file.to_string(),
                    message: format!("{key}: link `{name}` is named twice"),
                });
            }
            decompose_links.push(l);
        }
        let resolved = Resolved {
            head_joints: [head_tilt_joint, pan_left_joint, pan_right_joint],
            arm_joints: &arm_joints,
            finger_joint,
            camera_links,
            palm_links: &palm_links,
            touch_links: &touch_links,
        };
        check_consistency(&raw, &resolved, robot).map_err(|message| SimError::RolesConflict {
            file: file.to_string(),
            message,
        })?;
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
        let posture = resolve_posture(
            &raw,
            file,
            robot,
            &arm_joints,
            [head_tilt_joint, pan_left_joint, pan_right_joint],
            finger_joint,
        )?;
        Ok(Roles {
            posture,
            head_q: [tilt, pan_left, pan_right],
            head_tilt_joint,
            arm_q,
            arm_first_joint,
            finger_q,
            camera_links,
            palm_links,
            touch_links,
            ignore_pairs,
            decompose_links,
        })
    }
}

/// The postures and ranges of `raw`, checked against the joints' limits: present where required,
/// one value per arm joint, finite, within the limits, each range non-empty.
fn resolve_posture(
    raw: &RolesFile,
    file: &str,
    robot: &Robot,
    arm_joints: &[usize],
    head_joints: [usize; 3],
    finger_joint: usize,
) -> Result<Posture, SimError> {
    let bad = |message: String| SimError::RolesParse {
        file: file.to_string(),
        message,
    };
    let limits = |j: usize| [robot.joints[j].lower, robot.joints[j].upper];
    let arm_limits: Vec<[f32; 2]> = arm_joints.iter().map(|&j| limits(j)).collect();
    let n_arm = arm_joints.len();
    let pose = |key: &str, what: &str, v: &Option<Vec<f32>>| -> Result<Vec<f32>, SimError> {
        let v = v.as_ref().ok_or_else(|| {
            bad(format!(
                "missing `{key}`: {what}, one angle (radians) per arm joint, shoulder to wrist; \
                 `within-reach check` tells whether a posture does what it is for"
            ))
        })?;
        if v.len() != n_arm {
            return Err(bad(format!(
                "`{key}` has {} values; it needs one per arm joint ({n_arm}, as in arm.joints)",
                v.len()
            )));
        }
        let mut out = vec![0.0f32; n_arm];
        for (i, (&a, &[lo, hi])) in v.iter().zip(&arm_limits).enumerate() {
            if !a.is_finite() || a < lo - LIMIT_SLACK || a > hi + LIMIT_SLACK {
                return Err(bad(format!(
                    "`{key}[{i}]` = {a} is outside arm joint `{}`'s limits [{lo}, {hi}]",
                    robot.joints[arm_joints[i]].name
                )));
            }
            out[i] = a.clamp(lo, hi);
        }
        Ok(out)
    };
    let rest = pose(
        "arm.rest",
        "the arm's rest posture while the cameras look for an object, out of their view",
        &raw.arm.rest,
    )?;
    let q0 = pose(
        "arm.q0",
        "where the arm starts every reaching episode, the hand in view of both cameras",
        &raw.arm.q0,
    )?;
    let range = |key: &str, r: [f32; 2], within: [f32; 2], of: &str| -> Result<[f32; 2], SimError> {
        let [lo, hi] = r;
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(bad(format!(
                "`{key}` = [{lo}, {hi}] must be two finite angles, low < high"
            )));
        }
        if lo < within[0] - LIMIT_SLACK || hi > within[1] + LIMIT_SLACK {
            return Err(bad(format!(
                "`{key}` = [{lo}, {hi}] is not within {of} [{}, {}]",
                within[0], within[1]
            )));
        }
        Ok([lo.max(within[0]), hi.min(within[1])])
    };
    let domain = match &raw.arm.domain {
        None => None,
        Some(d) => {
            if d.len() != n_arm {
                return Err(bad(format!(
                    "`arm.domain` has {} ranges; it needs one [low, high] per arm joint ({n_arm}, as in arm.joints)",
                    d.len()
                )));
            }
            let mut out = vec![[0.0f32; 2]; n_arm];
            for i in 0..n_arm {
                let of = format!("arm joint `{}`'s limits", robot.joints[arm_joints[i]].name);
                out[i] = range(&format!("arm.domain[{i}]"), d[i], arm_limits[i], &of)?;
            }
            Some(out)
        }
    };
    let tilt_name = &robot.joints[head_joints[0]].name;
    let tilt_limits = limits(head_joints[0]);
    let tilt_range = match raw.head.tilt_range {
        Some(r) => range(
            "head.tilt_range",
            r,
            tilt_limits,
            &format!("head.tilt `{tilt_name}`'s limits"),
        )?,
        None => tilt_limits,
    };
    let start_tilt = match raw.head.start_tilt {
        Some(r) => range("head.start_tilt", r, tilt_range, "head.tilt_range")?,
        None => tilt_range,
    };
    let [l, r] = [limits(head_joints[1]), limits(head_joints[2])];
    let pan_limits = [l[0].max(r[0]), l[1].min(r[1])];
    let start_pan = match raw.head.start_pan {
        Some(p) => range("head.start_pan", p, pan_limits, "both pan joints' limits")?,
        None => pan_limits,
    };
    let finger = &robot.joints[finger_joint];
    let (flo, fhi) = (finger.lower, finger.upper);
    let finger_motion = match &raw.arm.finger_motion {
        None => {
            let m = 0.1 * (fhi - flo);
            vec![flo + m, fhi - m, flo + m]
        }
        Some(v) => {
            if v.len() < 2 {
                return Err(bad(format!(
                    "`arm.finger_motion` has {} positions; the motion visits at least 2 (e.g. [{flo}, {fhi}, {flo}])",
                    v.len()
                )));
            }
            if let Some((i, a)) = v
                .iter()
                .enumerate()
                .find(|(_, a)| !a.is_finite() || **a < flo - LIMIT_SLACK || **a > fhi + LIMIT_SLACK)
            {
                return Err(bad(format!(
                    "`arm.finger_motion[{i}]` = {a} is outside arm.finger `{}`'s limits [{flo}, {fhi}]",
                    finger.name
                )));
            }
            v.clone()
        }
    };
    Ok(Posture {
        finger_motion,
        rest,
        q0,
        domain,
        tilt_range,
        start_tilt,
        start_pan,
    })
}

/// How far outside a joint's limits (radians) a posture may be written and still be read as at the
/// limit: the rounding of a value copied from a URDF's decimals.
const LIMIT_SLACK: f32 = 1e-4;

/// The indices the names of a roles file resolved to, for [`check_consistency`].
struct Resolved<'a> {
    /// Joint indices of (tilt, pan_left, pan_right).
    head_joints: [usize; 3],
    arm_joints: &'a [usize],
    finger_joint: usize,
    camera_links: [usize; 2],
    palm_links: &'a [usize],
    touch_links: &'a [usize],
}

/// The roles' names exist; checks that they fit together, or says why not:
/// - a joint plays one role (head tilt, a pan, an arm joint or the finger), once;
/// - the head (the tilt's subtree, which carries the cameras and is hidden from them) and the arm
///   (the first arm joint's subtree, which moves and collides) are separate branches;
/// - the arm joints, in order, are one chain from the shoulder outwards: each is carried by the
///   previous one's child link;
/// - the finger joint is carried by the arm; the pans are carried by the tilt, and each camera
///   by its own side's pan;
/// - the two cameras are two links at two places (a stereo pair needs a baseline);
/// - a link is named once among the palm links and the touch areas (a palm link's contacts count
///   as the palm's, so a palm link cannot also be a touch area).
fn check_consistency(raw: &RolesFile, r: &Resolved, robot: &Robot) -> Result<(), String> {
    let joint_name = |j: usize| robot.joints[j].name.as_str();
    let link_name = |l: usize| robot.links[l].name.as_str();

    // every joint plays one role
    let mut joint_roles: Vec<(String, usize)> = vec![
        ("head.tilt".into(), r.head_joints[0]),
        ("head.pan_left".into(), r.head_joints[1]),
        ("head.pan_right".into(), r.head_joints[2]),
    ];
    joint_roles.extend(
        r.arm_joints
            .iter()
            .enumerate()
            .map(|(i, &j)| (format!("arm.joints[{i}]"), j)),
    );
    joint_roles.push(("arm.finger".into(), r.finger_joint));
    for (b, (key_b, jb)) in joint_roles.iter().enumerate() {
        if let Some((key_a, _)) = joint_roles[..b].iter().find(|(_, ja)| ja == jb) {
            let name = joint_name(*jb);
            let both_arm = key_a.starts_with("arm.joints") && key_b.starts_with("arm.joints");
            return Err(if both_arm {
                format!(
                    "arm joint `{name}` is listed twice ({key_a} and {key_b} in arm.joints = {:?}); each arm joint \
                     has one place in the chain",
                    raw.arm.joints
                )
            } else {
                format!(
                    "joint `{name}` is both {key_a} and {key_b}; a joint plays one role: head.tilt, head.pan_left, \
                     head.pan_right, each of arm.joints and arm.finger must name different joints"
                )
            });
        }
    }

    // the head and the arm are separate branches
    let tilt = &robot.joints[r.head_joints[0]];
    let first = &robot.joints[r.arm_joints[0]];
    let overlap = if robot.carries(tilt.child, first.child) {
        Some(first.child)
    } else if robot.carries(first.child, tilt.child) {
        Some(tilt.child)
    } else {
        None
    };
    if let Some(l) = overlap {
        return Err(format!(
            "the head and the arm overlap: link `{}` is carried both by head.tilt `{}` and by arm.joints[0] `{}`; \
             the head (which carries the cameras and is hidden from them) and the arm must be separate branches \
             of the URDF tree",
            link_name(l),
            tilt.name,
            first.name
        ));
    }

    // the arm joints form one chain from the shoulder outwards
    for k in 0..r.arm_joints.len() - 1 {
        let (outer, inner) = (&robot.joints[r.arm_joints[k]], &robot.joints[r.arm_joints[k + 1]]);
        if !robot.carries(outer.child, inner.parent) {
            let mut sorted = r.arm_joints.to_vec();
            sorted.sort_by_key(|&j| robot.depth(robot.joints[j].child));
            let is_chain = sorted
                .windows(2)
                .all(|w| robot.carries(robot.joints[w[0]].child, robot.joints[w[1]].parent));
            let hint = if is_chain {
                let names: Vec<&str> = sorted.iter().map(|&j| joint_name(j)).collect();
                format!("list them from the base outwards, e.g. arm.joints = {names:?}")
            } else {
                "list them from the base outwards along one branch of the URDF tree (these joints are not all on \
                 one branch)"
                    .to_string()
            };
            return Err(format!(
                "arm joints are not a chain from the shoulder: arm.joints[{}] `{}` is not below arm.joints[{k}] \
                 `{}`'s child link `{}`; {hint}",
                k + 1,
                inner.name,
                outer.name,
                link_name(outer.child)
            ));
        }
    }

    // the finger moves with the arm
    let finger = &robot.joints[r.finger_joint];
    if !robot.carries(first.child, finger.parent) {
        return Err(format!(
            "arm.finger `{}` is not carried by the arm (it is not below arm.joints[0] `{}`'s child link `{}`); \
             the finger joint is one of the hand's",
            finger.name,
            first.name,
            link_name(first.child)
        ));
    }

    // the tilt carries both pans
    for (i, key) in [(1, "head.pan_left"), (2, "head.pan_right")] {
        let pan = &robot.joints[r.head_joints[i]];
        if !robot.carries(tilt.child, pan.parent) {
            return Err(format!(
                "{key} `{}` is not below head.tilt `{}`'s child link `{}`; the tilt is the common joint of both \
                 cameras and carries both pans",
                pan.name,
                tilt.name,
                link_name(tilt.child)
            ));
        }
    }

    // two cameras, on two links, at two places, each on its own pan
    let [left, right] = r.camera_links;
    if left == right {
        return Err(format!(
            "cameras.left.link and cameras.right.link both name link `{}`; each camera needs a link of its own, \
             carried by its side's pan joint (e.g. left = \"eye_left\", right = \"eye_right\")",
            link_name(left)
        ));
    }
    let mut poses = vec![crate::math::Pose::IDENTITY; robot.links.len()];
    robot.forward_kinematics(&robot.zero_configuration(), &mut poses);
    let baseline = (poses[left].translation - poses[right].translation).length();
    if baseline.is_nan() || baseline < MIN_BASELINE {
        return Err(format!(
            "cameras.left.link `{}` and cameras.right.link `{}` are the same camera frame ({baseline} m apart at \
             the zero configuration); a stereo pair needs two cameras at least {MIN_BASELINE} m apart",
            link_name(left),
            link_name(right)
        ));
    }
    for (side, cam, pan_key, pan) in [
        ("left", left, "head.pan_left", r.head_joints[1]),
        ("right", right, "head.pan_right", r.head_joints[2]),
    ] {
        let pan = &robot.joints[pan];
        if !robot.carries(pan.child, cam) {
            return Err(format!(
                "cameras.{side}.link `{}` is not carried by {pan_key} `{}` (it is not below its child link `{}`); \
                 each camera sits on its own side's pan joint",
                link_name(cam),
                pan.name,
                link_name(pan.child)
            ));
        }
    }

    // a link is named once among the palm and the touch areas
    for (b, &lb) in r.palm_links.iter().enumerate() {
        if let Some(a) = r.palm_links[..b].iter().position(|&la| la == lb) {
            return Err(format!(
                "palm link `{}` is listed twice (touch.palm[{a}] and touch.palm[{b}]); name each palm link once",
                link_name(lb)
            ));
        }
    }
    for (b, &lb) in r.touch_links.iter().enumerate() {
        if let Some(a) = r.touch_links[..b].iter().position(|&la| la == lb) {
            return Err(format!(
                "touch area `{}` is listed twice (touch.areas[{a}] and touch.areas[{b}]); each touch area is a \
                 link of its own",
                link_name(lb)
            ));
        }
    }
    for (a, &la) in r.palm_links.iter().enumerate() {
        if let Some(b) = r.touch_links.iter().position(|&lb| lb == la) {
            return Err(format!(
                "link `{}` is both touch.palm[{a}] and touch.areas[{b}]; a palm link's contacts count as the palm's, \
                 so it cannot also be a touch area: name it in one of the two lists",
                link_name(la)
            ));
        }
    }
    Ok(())
}

/// The smallest distance between the two cameras, in metres: below it they are one viewpoint.
const MIN_BASELINE: f32 = 1e-3;
