//! Loading refuses robots whose numbers cannot be used and roles that do not fit together, with an
//! error naming the file, the item and what a valid value looks like. Every bad case is the shipped
//! robot or roles file with one string replaced.
use within_reach_sim::{Robot, Roles, SimConfig, SimError, World};

const URDF: &str = within_reach_sim::assets::URDF;
const ROLES: &str = within_reach_sim::assets::ROLES;

/// `text` with the first `n` occurrences of `from` replaced, asserting that there were `n`.
fn replaced(text: &str, from: &str, to: &str, n: usize) -> String {
    assert!(
        text.matches(from).count() >= n,
        "`{from}` occurs fewer than {n} times in the shipped file"
    );
    text.replacen(from, to, n)
}

/// The error of a result that must fail (without printing a whole robot when it does not).
fn err<T>(r: Result<T, SimError>) -> SimError {
    match r {
        Ok(_) => panic!("expected an error"),
        Err(e) => e,
    }
}

/// The message of loading a URDF that must be refused, as a `UrdfInvalid` naming `bad.urdf`.
fn urdf_error(text: &str) -> String {
    let e = err(Robot::from_urdf_str(text, "bad.urdf"));
    let msg = e.to_string();
    assert!(matches!(e, SimError::UrdfInvalid { .. }), "{e:?}");
    assert!(msg.starts_with("bad.urdf: "), "{msg}");
    msg
}

/// Asserts that `msg` contains every one of `parts`.
fn says(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "`{p}` missing from: {msg}");
    }
}

fn robot() -> Robot {
    Robot::from_urdf_str(URDF, "robot.urdf").expect("the shipped URDF parses")
}

/// The message of resolving roles that must be refused as a `RolesConflict` naming `roles.toml`.
fn roles_error(text: &str, robot: &Robot) -> String {
    let e = err(Roles::from_toml_str(text, "roles.toml", robot));
    let msg = e.to_string();
    assert!(matches!(e, SimError::RolesConflict { .. }), "{e:?}");
    assert!(msg.starts_with("roles.toml: "), "{msg}");
    msg
}

#[test]
fn the_shipped_robot_and_roles_load() {
    let r = robot();
    let roles = Roles::from_toml_str(ROLES, "roles.toml", &r).expect("the shipped roles resolve");
    assert_eq!(r.dof, 11);
    assert_eq!(r.links.len(), 23);
    let names: Vec<&str> = roles
        .arm_q
        .iter()
        .map(|&q| {
            r.joints
                .iter()
                .find(|j| j.q_index == Some(q))
                .map(|j| j.name.as_str())
                .unwrap_or("?")
        })
        .collect();
    assert_eq!(
        names,
        [
            "shoulder_yaw",
            "shoulder_pitch",
            "upper_arm_roll",
            "elbow",
            "wrist_roll",
            "wrist_pitch",
            "wrist_yaw"
        ]
    );
}

#[test]
fn the_default_world_loads() {
    World::default_robot(SimConfig::default()).expect("the shipped robot and roles load");
}

#[test]
fn a_nan_in_any_number_of_the_urdf_is_refused() {
    // every number of every attribute of the shipped URDF, one at a time, replaced by NaN
    let mut checked = 0;
    // after the XML declaration's version="1.0"
    let mut from = URDF.find("<robot").expect("a robot element");
    while let Some(at) = URDF[from..].find("=\"") {
        let start = from + at + 2;
        let end = start + URDF[start..].find('"').expect("attribute values end");
        let tokens: Vec<&str> = URDF[start..end].split_whitespace().collect();
        if tokens.iter().all(|t| t.parse::<f64>().is_ok()) {
            for k in 0..tokens.len() {
                let bad_tokens: Vec<&str> = tokens
                    .iter()
                    .enumerate()
                    .map(|(i, &t)| if i == k { "NaN" } else { t })
                    .collect();
                let bad = format!("{}{}{}", &URDF[..start], bad_tokens.join(" "), &URDF[end..]);
                let msg = match Robot::from_urdf_str(&bad, "bad.urdf") {
                    Ok(_) => panic!("a NaN in `{}` (number {k}) was accepted", &URDF[from..end]),
                    Err(e) => e.to_string(),
                };
                assert!(msg.starts_with("bad.urdf: "), "{msg}");
                says(&msg, &["is NaN;", "finite"]);
                checked += 1;
            }
        }
        from = end;
    }
    assert!(checked > 500, "only {checked} numbers found");
}

#[test]
fn non_finite_joint_origin_is_refused() {
    // the elbow's origin is the only one with "0 0.32 0"
    let msg = urdf_error(&replaced(
        URDF,
        "<origin xyz=\"0 0.32 0\"",
        "<origin xyz=\"0 NaN 0\"",
        1,
    ));
    assert_eq!(
        msg,
        "bad.urdf: joint `elbow`: origin xyz[1] is NaN; every number must be finite"
    );

    let msg = urdf_error(&replaced(
        URDF,
        "<origin xyz=\"0 0.02 0.56\" rpy=\"0 0 0\"/>",
        "<origin xyz=\"0 0.02 0.56\" rpy=\"0 inf 0\"/>",
        1,
    ));
    says(
        &msg,
        &[
            "joint `head_tilt`",
            "origin rpy[1] is inf",
            "every number must be finite",
        ],
    );

    // finite as f64 but not as the simulator's f32
    let msg = urdf_error(&replaced(
        URDF,
        "<origin xyz=\"0 0.32 0\"",
        "<origin xyz=\"1e39 0.32 0\"",
        1,
    ));
    says(
        &msg,
        &[
            "joint `elbow`",
            "origin xyz[0] is 1000000000000000000000000000000000000000",
        ],
    );
}

#[test]
fn non_finite_or_zero_joint_axis_is_refused() {
    // the first `axis xyz="1 0 0"` is head_tilt's
    let msg = urdf_error(&replaced(URDF, "<axis xyz=\"1 0 0\"/>", "<axis xyz=\"1 NaN 0\"/>", 1));
    assert_eq!(
        msg,
        "bad.urdf: joint `head_tilt`: axis xyz[1] is NaN; every number must be finite"
    );

    let msg = urdf_error(&replaced(URDF, "<axis xyz=\"1 0 0\"/>", "<axis xyz=\"-inf 0 0\"/>", 1));
    says(&msg, &["joint `head_tilt`", "axis xyz[0] is -inf"]);

    let msg = urdf_error(&replaced(URDF, "<axis xyz=\"1 0 0\"/>", "<axis xyz=\"0 0 0\"/>", 1));
    assert_eq!(
        msg,
        "bad.urdf: joint `head_tilt`: axis xyz=\"0 0 0\" has (nearly) zero length; a revolute joint turns \
         about a non-zero axis, e.g. xyz=\"0 0 1\""
    );
}

#[test]
fn non_finite_or_inverted_limits_are_refused() {
    let elbow = "lower=\"-2.2\" upper=\"0.05\"";
    let msg = urdf_error(&replaced(URDF, elbow, "lower=\"NaN\" upper=\"0.05\"", 1));
    says(
        &msg,
        &[
            "joint `elbow`",
            "limit lower is NaN",
            "finite limits in radians",
            "lower=\"-1.57\"",
        ],
    );

    let msg = urdf_error(&replaced(URDF, elbow, "lower=\"-2.2\" upper=\"inf\"", 1));
    assert_eq!(
        msg,
        "bad.urdf: joint `elbow`: limit upper is inf; a revolute joint needs finite limits in radians, e.g. \
         lower=\"-1.57\" upper=\"1.57\""
    );

    let msg = urdf_error(&replaced(URDF, elbow, "lower=\"0.5\" upper=\"-0.5\"", 1));
    assert_eq!(
        msg,
        "bad.urdf: joint `elbow`: limit lower = 0.5 is above upper = -0.5; lower must not exceed upper, \
         e.g. lower=\"-0.5\" upper=\"0.5\""
    );

    let msg = urdf_error(&replaced(URDF, "effort=\"10\"", "effort=\"NaN\"", 1));
    says(&msg, &["joint `head_tilt`", "limit effort is NaN"]);
}

#[test]
fn non_finite_link_origins_are_refused() {
    // the torso's first visual and first collision share this origin; the visual comes first
    let origin = "<origin xyz=\"0 0 0.05\" rpy=\"0 0 0\"/>";
    let msg = urdf_error(&replaced(URDF, origin, "<origin xyz=\"0 0 NaN\" rpy=\"0 0 0\"/>", 1));
    assert_eq!(
        msg,
        "bad.urdf: link `torso` visual #0: origin xyz[2] is NaN; every number must be finite"
    );

    // only the collision's
    let collision = format!("<collision>{origin}");
    let msg = urdf_error(&replaced(
        URDF,
        &collision,
        "<collision><origin xyz=\"0 0 0.05\" rpy=\"inf 0 0\"/>",
        1,
    ));
    assert_eq!(
        msg,
        "bad.urdf: link `torso` collision #0: origin rpy[0] is inf; every number must be finite"
    );
}

#[test]
fn non_finite_or_non_positive_shape_sizes_are_refused() {
    let cases: [(&str, &str, &str, &[&str]); 7] = [
        // (from, to, item, parts of the message)
        (
            "<collision><origin xyz=\"0 0 0.05\" rpy=\"0 0 0\"/><geometry><box size=\"0.30 0.20 0.70\"/>",
            "<collision><origin xyz=\"0 0 0.05\" rpy=\"0 0 0\"/><geometry><box size=\"0.30 NaN 0.70\"/>",
            "link `torso` collision #0",
            &["box size y is NaN; every number must be finite"],
        ),
        (
            "<collision><origin xyz=\"0 0 0.05\" rpy=\"0 0 0\"/><geometry><box size=\"0.30 0.20 0.70\"/>",
            "<collision><origin xyz=\"0 0 0.05\" rpy=\"0 0 0\"/><geometry><box size=\"0.30 0.20 0\"/>",
            "link `torso` collision #0",
            &["box size z must be positive, got 0; sizes are lengths in metres, e.g. 0.05"],
        ),
        (
            "<sphere radius=\"0.02\"/>",
            "<sphere radius=\"inf\"/>",
            "link `eye_left` visual #0",
            &["sphere radius is inf"],
        ),
        (
            "<collision><origin xyz=\"0 0 0\" rpy=\"0 0 0\"/><geometry><sphere radius=\"0.02\"/>",
            "<collision><origin xyz=\"0 0 0\" rpy=\"0 0 0\"/><geometry><sphere radius=\"-0.02\"/>",
            "link `eye_left` collision #0",
            &["sphere radius must be positive, got -0.02"],
        ),
        (
            "<collision><origin xyz=\"0 0 0.45\" rpy=\"0 0 0\"/><geometry><cylinder radius=\"0.04\" length=\"0.12\"/>",
            "<collision><origin xyz=\"0 0 0.45\" rpy=\"0 0 0\"/><geometry><cylinder radius=\"0.04\" length=\"NaN\"/>",
            "link `torso` collision #1",
            &["cylinder length is NaN"],
        ),
        (
            "<collision><origin xyz=\"0 0.1600 0\" rpy=\"-1.570796 0 0\"/><geometry><capsule radius=\"0.04\"",
            "<collision><origin xyz=\"0 0.1600 0\" rpy=\"-1.570796 0 0\"/><geometry><capsule radius=\"0\"",
            "link `upper_arm` collision #0",
            &["capsule radius must be positive, got 0"],
        ),
        (
            "<capsule radius=\"0.04\" length=\"0.2400\"/>",
            "<capsule radius=\"0.04\" length=\"-0.2400\"/>",
            "link `upper_arm` visual #0",
            &["capsule length must be positive, got -0.24"],
        ),
    ];
    for (from, to, item, parts) in cases {
        let msg = urdf_error(&replaced(URDF, from, to, 1));
        says(&msg, &[&format!("bad.urdf: {item}: ")]);
        says(&msg, parts);
    }
}

#[test]
fn non_finite_inertial_and_colour_values_are_refused() {
    let inertial = "<link name=\"hand\">\n    <inertial><origin xyz=\"0 0 0\" rpy=\"0 0 0\"/><mass value=\"NaN\"/>\
                    <inertia ixx=\"1\" ixy=\"0\" ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"1\"/></inertial>";
    let msg = urdf_error(&replaced(URDF, "<link name=\"hand\">", inertial, 1));
    assert_eq!(
        msg,
        "bad.urdf: link `hand` inertial: mass value is NaN; every number must be finite"
    );

    let inertia = inertial
        .replace("value=\"NaN\"", "value=\"1\"")
        .replace("iyz=\"0\"", "iyz=\"inf\"");
    let msg = urdf_error(&replaced(URDF, "<link name=\"hand\">", &inertia, 1));
    says(&msg, &["link `hand` inertial", "inertia iyz is inf"]);

    let msg = urdf_error(&replaced(
        URDF,
        "rgba=\"0.20 0.21 0.24 1\"",
        "rgba=\"0.20 NaN 0.24 1\"",
        1,
    ));
    assert_eq!(
        msg,
        "bad.urdf: material `dark`: color rgba[1] is NaN; every number must be finite"
    );
}

#[test]
fn an_arm_joint_listed_twice_is_refused() {
    let r = robot();
    let msg = roles_error(&replaced(ROLES, "\"wrist_roll\"", "\"elbow\"", 1), &r);
    assert_eq!(
        msg,
        "roles.toml: arm joint `elbow` is listed twice (arm.joints[3] and arm.joints[4] in arm.joints = \
         [\"shoulder_yaw\", \"shoulder_pitch\", \"upper_arm_roll\", \"elbow\", \"elbow\", \"wrist_pitch\", \
         \"wrist_yaw\"]); each arm joint has one place in the chain"
    );
}

#[test]
fn a_joint_with_two_roles_is_refused() {
    let r = robot();
    // a head joint as an arm joint
    let msg = roles_error(&replaced(ROLES, "\"shoulder_yaw\"", "\"head_tilt\"", 1), &r);
    assert_eq!(
        msg,
        "roles.toml: joint `head_tilt` is both head.tilt and arm.joints[0]; a joint plays one role: head.tilt, \
         head.pan_left, head.pan_right, each of arm.joints and arm.finger must name different joints"
    );
    let msg = roles_error(&replaced(ROLES, "\"upper_arm_roll\"", "\"eye_pan_right\"", 1), &r);
    says(&msg, &["joint `eye_pan_right`", "head.pan_right and arm.joints[2]"]);
    // the finger as an arm joint
    let msg = roles_error(
        &replaced(ROLES, "finger = \"index_proximal_joint\"", "finger = \"wrist_yaw\"", 1),
        &r,
    );
    says(
        &msg,
        &[
            "joint `wrist_yaw` is both arm.joints[6] and arm.finger",
            "a joint plays one role",
        ],
    );
    // one joint for two head roles
    let msg = roles_error(
        &replaced(
            ROLES,
            "pan_right = \"eye_pan_right\"",
            "pan_right = \"eye_pan_left\"",
            1,
        ),
        &r,
    );
    says(&msg, &["joint `eye_pan_left` is both head.pan_left and head.pan_right"]);
    let msg = roles_error(
        &replaced(ROLES, "pan_left = \"eye_pan_left\"", "pan_left = \"head_tilt\"", 1),
        &r,
    );
    says(&msg, &["joint `head_tilt` is both head.tilt and head.pan_left"]);
}

#[test]
fn arm_joints_out_of_chain_order_are_refused() {
    let r = robot();
    // two neighbours swapped: the order is wrong, the joints are a chain; the hint gives the order
    let swapped = replaced(
        ROLES,
        "\"shoulder_yaw\", \"shoulder_pitch\"",
        "\"shoulder_pitch\", \"shoulder_yaw\"",
        1,
    );
    let msg = roles_error(&swapped, &r);
    assert_eq!(
        msg,
        "roles.toml: arm joints are not a chain from the shoulder: arm.joints[1] `shoulder_yaw` is not below \
         arm.joints[0] `shoulder_pitch`'s child link `shoulder_pitch_link`; list them from the base outwards, e.g. \
         arm.joints = [\"shoulder_yaw\", \"shoulder_pitch\", \"upper_arm_roll\", \"elbow\", \"wrist_roll\", \
         \"wrist_pitch\", \"wrist_yaw\"]"
    );

    // the whole list reversed
    let reversed = replaced(
        ROLES,
        "[\"shoulder_yaw\", \"shoulder_pitch\", \"upper_arm_roll\", \"elbow\", \"wrist_roll\", \"wrist_pitch\", \
         \"wrist_yaw\"]",
        "[\"wrist_yaw\", \"wrist_pitch\", \"wrist_roll\", \"elbow\", \"upper_arm_roll\", \"shoulder_pitch\", \
         \"shoulder_yaw\"]",
        1,
    );
    let msg = roles_error(&reversed, &r);
    says(
        &msg,
        &[
            "arm joints are not a chain from the shoulder",
            "arm.joints[1] `wrist_pitch` is not below arm.joints[0] `wrist_yaw`'s child link `hand`",
            "list them from the base outwards",
        ],
    );

    // a joint of another branch: the middle finger's joint (made revolute) after the index finger's
    let urdf = replaced(
        URDF,
        "<joint name=\"middle_proximal_joint\" type=\"fixed\">\n    <parent link=\"hand\"/><child link=\"middle_proximal\"/>\n    \
         <origin xyz=\"0.022 0.105 -0.006\" rpy=\"-0.2 0 0\"/>",
        "<joint name=\"middle_proximal_joint\" type=\"revolute\">\n    <parent link=\"hand\"/><child link=\"middle_proximal\"/>\n    \
         <origin xyz=\"0.022 0.105 -0.006\" rpy=\"-0.2 0 0\"/><axis xyz=\"1 0 0\"/><limit lower=\"-1\" upper=\"1\" \
         effort=\"1\" velocity=\"1\"/>",
        1,
    );
    let branched = Robot::from_urdf_str(&urdf, "robot.urdf").expect("a valid tree");
    let side = replaced(
        ROLES,
        "\"wrist_roll\", \"wrist_pitch\", \"wrist_yaw\"]",
        "\"wrist_roll\", \"index_proximal_joint\", \"middle_proximal_joint\"]",
        1,
    );
    let side = replaced(&side, "finger = \"index_proximal_joint\"", "finger = \"wrist_yaw\"", 1);
    let msg = roles_error(&side, &branched);
    assert_eq!(
        msg,
        "roles.toml: arm joints are not a chain from the shoulder: arm.joints[6] `middle_proximal_joint` is not \
         below arm.joints[5] `index_proximal_joint`'s child link `index_proximal`; list them from the base outwards \
         along one branch of the URDF tree (these joints are not all on one branch)"
    );
}

#[test]
fn the_head_and_the_arm_must_be_separate_branches() {
    // the head mounted on the hand: the arm would carry the cameras
    let urdf = replaced(
        URDF,
        "<parent link=\"torso\"/><child link=\"head\"/>",
        "<parent link=\"hand\"/><child link=\"head\"/>",
        1,
    );
    let r = Robot::from_urdf_str(&urdf, "robot.urdf").expect("a valid tree");
    let msg = roles_error(ROLES, &r);
    assert_eq!(
        msg,
        "roles.toml: the head and the arm overlap: link `head` is carried both by head.tilt `head_tilt` and by \
         arm.joints[0] `shoulder_yaw`; the head (which carries the cameras and is hidden from them) and the arm \
         must be separate branches of the URDF tree"
    );
}

#[test]
fn the_finger_must_move_with_the_arm() {
    // a revolute joint that is on neither the head nor the arm: make the arm mount revolute
    let urdf = replaced(
        URDF,
        "<joint name=\"arm_mount_fixed\" type=\"fixed\">\n    <parent link=\"torso\"/><child link=\"arm_mount\"/>\n    \
         <origin xyz=\"0 0 0\" rpy=\"0 0 0\"/>",
        "<joint name=\"arm_mount_fixed\" type=\"revolute\">\n    <parent link=\"torso\"/><child link=\"arm_mount\"/>\n    \
         <origin xyz=\"0 0 0\" rpy=\"0 0 0\"/><axis xyz=\"0 0 1\"/><limit lower=\"-1\" upper=\"1\" effort=\"1\" \
         velocity=\"1\"/>",
        1,
    );
    let r = Robot::from_urdf_str(&urdf, "robot.urdf").expect("a valid tree");
    let msg = roles_error(
        &replaced(
            ROLES,
            "finger = \"index_proximal_joint\"",
            "finger = \"arm_mount_fixed\"",
            1,
        ),
        &r,
    );
    assert_eq!(
        msg,
        "roles.toml: arm.finger `arm_mount_fixed` is not carried by the arm (it is not below arm.joints[0] \
         `shoulder_yaw`'s child link `shoulder_yaw_link`); the finger joint is one of the hand's"
    );
}

#[test]
fn both_cameras_on_one_link_or_frame_are_refused() {
    let r = robot();
    let msg = roles_error(&replaced(ROLES, "link = \"eye_right\"", "link = \"eye_left\"", 1), &r);
    assert_eq!(
        msg,
        "roles.toml: cameras.left.link and cameras.right.link both name link `eye_left`; each camera needs a link \
         of its own, carried by its side's pan joint (e.g. left = \"eye_left\", right = \"eye_right\")"
    );

    // two links, one place: the right eye moved onto the left one
    let urdf = replaced(
        URDF,
        "<origin xyz=\"0.05 0 0\" rpy=\"0 0 0\"/>",
        "<origin xyz=\"-0.05 0 0\" rpy=\"0 0 0\"/>",
        1,
    );
    let same_place = Robot::from_urdf_str(&urdf, "robot.urdf").expect("a valid tree");
    let msg = roles_error(ROLES, &same_place);
    says(
        &msg,
        &[
            "cameras.left.link `eye_left` and cameras.right.link `eye_right` are the same camera frame (0 m apart",
            "at least 0.001 m apart",
        ],
    );

    // a camera table given twice is refused by the TOML parser, naming the file
    let twice = replaced(
        ROLES,
        "[cameras.right]\nlink = \"eye_right\"",
        "[cameras.left]\nlink = \"eye_right\"",
        1,
    );
    let e = err(Roles::from_toml_str(&twice, "roles.toml", &r));
    assert!(matches!(e, SimError::RolesParse { .. }), "{e:?}");
    says(&e.to_string(), &["roles.toml", "cameras"]);

    // each camera on its own side's pan
    let crossed = replaced(ROLES, "link = \"eye_left\"", "link = \"eye_right_tmp\"", 1);
    let crossed = replaced(&crossed, "link = \"eye_right\"", "link = \"eye_left\"", 1);
    let crossed = replaced(&crossed, "eye_right_tmp", "eye_right", 1);
    let msg = roles_error(&crossed, &r);
    assert_eq!(
        msg,
        "roles.toml: cameras.left.link `eye_right` is not carried by head.pan_left `eye_pan_left` (it is not below \
         its child link `eye_left`); each camera sits on its own side's pan joint"
    );

    // a camera off the head
    let msg = roles_error(&replaced(ROLES, "link = \"eye_right\"", "link = \"torso\"", 1), &r);
    says(
        &msg,
        &["cameras.right.link `torso` is not carried by head.pan_right `eye_pan_right`"],
    );
}

#[test]
fn pans_must_be_carried_by_the_tilt() {
    let r = robot();
    // the tilt role given to the left pan, and the pan role to the (unrelated) real tilt
    let roles = replaced(ROLES, "tilt = \"head_tilt\"", "tilt = \"eye_pan_left_tmp\"", 1);
    let roles = replaced(&roles, "pan_left = \"eye_pan_left\"", "pan_left = \"head_tilt\"", 1);
    let roles = replaced(&roles, "eye_pan_left_tmp", "eye_pan_left", 1);
    let msg = roles_error(&roles, &r);
    assert_eq!(
        msg,
        "roles.toml: head.pan_left `head_tilt` is not below head.tilt `eye_pan_left`'s child link `eye_left`; the \
         tilt is the common joint of both cameras and carries both pans"
    );
}

#[test]
fn palm_and_touch_links_named_twice_are_refused() {
    let r = robot();
    let msg = roles_error(&replaced(ROLES, "\"index_medial\"", "\"index_proximal\"", 1), &r);
    assert_eq!(
        msg,
        "roles.toml: touch area `index_proximal` is listed twice (touch.areas[0] and touch.areas[1]); each touch area \
         is a link of its own"
    );

    let msg = roles_error(
        &replaced(
            ROLES,
            "palm = [\"palm\", \"thumb_proximal\"]",
            "palm = [\"palm\", \"palm\"]",
            1,
        ),
        &r,
    );
    assert_eq!(
        msg,
        "roles.toml: palm link `palm` is listed twice (touch.palm[0] and touch.palm[1]); name each palm link once"
    );

    let msg = roles_error(
        &replaced(
            ROLES,
            "palm = [\"palm\", \"thumb_proximal\"]",
            "palm = [\"palm\", \"thumb_medial\"]",
            1,
        ),
        &r,
    );
    assert_eq!(
        msg,
        "roles.toml: link `thumb_medial` is both touch.palm[1] and touch.areas[6]; a palm link's contacts count as \
         the palm's, so it cannot also be a touch area: name it in one of the two lists"
    );
}
