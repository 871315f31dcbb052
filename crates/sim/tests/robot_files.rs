//! A robot is data: the roles file's postures and ranges (each field validated, with a message
//! naming the key and a valid value), robot folders, and the copy a run directory keeps.
use within_reach_sim::body::RobotFiles;
use within_reach_sim::{Robot, Roles, SimConfig, SimError, World};

const URDF: &str = within_reach_sim::assets::URDF;
const ROLES: &str = within_reach_sim::assets::ROLES;

fn robot() -> Robot {
    Robot::from_urdf_str(URDF, "robot.urdf").expect("the shipped URDF parses")
}

/// The message of roles text that must be refused as a `RolesParse` naming `roles.toml` and
/// containing each of `parts`.
fn refused(text: &str, parts: &[&str]) {
    let e = Roles::from_toml_str(text, "roles.toml", &robot()).expect_err("must be refused");
    let msg = e.to_string();
    assert!(matches!(e, SimError::RolesParse { .. }), "{e:?}");
    assert!(msg.starts_with("roles.toml: "), "{msg}");
    for p in parts {
        assert!(msg.contains(p), "`{p}` missing from: {msg}");
    }
}

/// The shipped roles text with the line starting with `key =` replaced by `line` (or removed).
fn with_line(key: &str, line: Option<&str>) -> String {
    let mut found = false;
    let out: Vec<&str> = ROLES
        .lines()
        .filter_map(|l| {
            if l.trim_start().starts_with(&format!("{key} =")) {
                found = true;
                line
            } else {
                Some(l)
            }
        })
        .collect();
    assert!(found, "no `{key} =` line in the shipped roles");
    out.join("\n")
}

#[test]
fn the_built_in_robots_postures_are_the_values_its_runs_were_tuned_with() {
    // The constants the learning code held before they moved to the roles file: the same f32
    // values, so that the default robot's runs give the same numbers.
    let w = World::default_robot(SimConfig::default()).unwrap();
    let p = &w.roles().posture;
    assert_eq!(p.rest, [1.4f32, -0.54, 1.39, -0.61, 0.25, -0.67, 0.26]);
    assert_eq!(p.q0, [-0.2f32, 0.05, -1.15, -0.95, 1.2, 0.2, 0.25]);
    assert_eq!(p.tilt_range, [-1.1f32, -0.2]);
    assert_eq!(p.start_tilt, [-1.05f32, -0.35]);
    assert_eq!(p.start_pan, [-0.6f32, 0.6]);
    assert_eq!(p.domain, None);
    assert_eq!(p.finger_motion, vec![-1.1f32, 0.3, -1.1]);
}

#[test]
fn rest_and_q0_are_required_with_one_angle_per_arm_joint_within_the_limits() {
    refused(
        &with_line("rest", None),
        &["missing `arm.rest`", "one angle (radians) per arm joint", "check"],
    );
    refused(&with_line("q0", None), &["missing `arm.q0`", "in view of both cameras"]);
    refused(
        &with_line("q0", Some("q0 = [0.0, 0.0, 0.0]")),
        &["`arm.q0` has 3 values", "one per arm joint (7"],
    );
    refused(
        &with_line("rest", Some("rest = [9.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]")),
        &["`arm.rest[0]` = 9", "shoulder_yaw", "limits"],
    );
    refused(
        &with_line("rest", Some("rest = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, nan]")),
        &["`arm.rest[6]`", "wrist_yaw"],
    );
}

#[test]
fn head_ranges_are_checked_and_default_to_the_joints_limits() {
    refused(
        &with_line("tilt_range", Some("tilt_range = [-0.2, -1.1]")),
        &["`head.tilt_range` = [-0.2, -1.1]", "low < high"],
    );
    refused(
        &with_line("tilt_range", Some("tilt_range = [-2.0, -0.2]")),
        &["`head.tilt_range`", "head.tilt `head_tilt`'s limits [-1.3, 0.35]"],
    );
    refused(
        &with_line("start_tilt", Some("start_tilt = [-1.2, -0.35]")),
        &["`head.start_tilt`", "not within head.tilt_range [-1.1, -0.2]"],
    );
    refused(
        &with_line("start_pan", Some("start_pan = [-1.5, 0.6]")),
        &["`head.start_pan`", "both pan joints' limits [-1.2, 1.2]"],
    );
    // without the optional ranges: the joints' own limits
    let text = with_line("tilt_range", None);
    let text: String = text
        .lines()
        .filter(|l| !l.starts_with("start_tilt") && !l.starts_with("start_pan"))
        .collect::<Vec<_>>()
        .join("\n");
    let roles = Roles::from_toml_str(&text, "roles.toml", &robot()).expect("optional ranges");
    assert_eq!(roles.posture.tilt_range, [-1.3, 0.35]);
    assert_eq!(roles.posture.start_tilt, [-1.3, 0.35]);
    assert_eq!(roles.posture.start_pan, [-1.2, 1.2]);
}

/// Ranges around the built-in robot's q0 for its first six arm joints, within their limits.
const AROUND_Q0: &str = "[-0.25, -0.1], [0.0, 0.1], [-1.2, -1.1], [-1.0, -0.9], [1.1, 1.3], [0.1, 0.3]";

#[test]
fn an_arm_domain_needs_a_range_per_joint_within_its_limits() {
    let add = |domain: &str| ROLES.replace("[cameras.left]", &format!("domain = {domain}\n\n[cameras.left]"));
    refused(
        &add("[[0.0, 0.1]]"),
        &["`arm.domain` has 1 ranges", "one [low, high] per arm joint"],
    );
    refused(
        &add(&format!("[{AROUND_Q0}, [0.3, 0.1]]")),
        &["`arm.domain[6]` = [0.3, 0.1]"],
    );
    refused(
        &add(&format!("[{AROUND_Q0}, [0.2, 9.0]]")),
        &["`arm.domain[6]`", "wrist_yaw", "limits"],
    );
    let text = add(&format!("[{AROUND_Q0}, [0.2, 0.3]]"));
    let roles = Roles::from_toml_str(&text, "roles.toml", &robot()).expect("a valid domain");
    let d = roles.posture.domain.expect("the domain given");
    assert_eq!((d[0], d[6]), ([-0.25, -0.1], [0.2, 0.3]));
}

#[test]
fn a_robot_folder_round_trips_and_differences_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let built_in = RobotFiles::builtin();
    built_in.save(dir.path()).unwrap();
    let back = RobotFiles::load(dir.path(), None).unwrap();
    assert_eq!(back.difference(&built_in), None, "same texts, another origin");
    assert_eq!(back.urdf_name, "robot.urdf");
    World::from_robot(back.clone(), SimConfig::default()).expect("the copy builds a world");

    let mut other = back.clone();
    other.roles = other.roles.replace("rest = [1.4,", "rest = [1.3,");
    let d = back.difference(&other).expect("they differ");
    assert!(d.starts_with("roles.toml line "), "{d}");
    assert!(d.contains("`rest = [1.4,") && d.contains("`rest = [1.3,"), "{d}");

    // a folder with no URDF, or two, is a clear error naming the folder
    let empty = tempfile::tempdir().unwrap();
    let e = RobotFiles::load(empty.path(), None).unwrap_err().to_string();
    assert!(
        e.contains(&empty.path().display().to_string()) && e.contains("no .urdf"),
        "{e}"
    );
    std::fs::write(dir.path().join("second.urdf"), URDF).unwrap();
    let e = RobotFiles::load(dir.path(), None).unwrap_err().to_string();
    assert!(
        e.contains("2 .urdf files") && e.contains("robot.urdf, second.urdf"),
        "{e}"
    );
    // a URDF file's roles default to roles.toml beside it
    let f = RobotFiles::load(&dir.path().join("second.urdf"), None).unwrap();
    assert_eq!(f.difference(&built_in), None);
    // a roles error names the file it came from
    std::fs::write(dir.path().join("roles.toml"), with_line("q0", None)).unwrap();
    let f = RobotFiles::load(&dir.path().join("second.urdf"), None).unwrap();
    let e = World::from_robot(f, SimConfig::default()).unwrap_err().to_string();
    assert!(e.contains("roles.toml") && e.contains("missing `arm.q0`"), "{e}");
}

#[test]
fn a_sliding_finger_is_a_prismatic_joint_that_moves_its_link_along_the_axis() {
    use within_reach_sim::oracle::oracle;
    let urdf = URDF.replace(
        r#"<axis xyz="1 0 0"/>
    <limit lower="-1.2" upper="0.4" effort="10" velocity="2"/>"#,
        r#"<axis xyz="0 1 0"/>
    <limit lower="0" upper="0.02" effort="10" velocity="2"/>"#,
    );
    assert_ne!(urdf, URDF, "the index joint's axis and limits are in the shipped URDF");
    let urdf = urdf.replacen(
        r#"<joint name="index_proximal_joint" type="revolute">"#,
        r#"<joint name="index_proximal_joint" type="prismatic">"#,
        1,
    );
    let roles = with_line("finger_motion", None);
    let robot = Robot::from_urdf_str(&urdf, "robot.urdf").expect("a prismatic joint loads");
    let roles = Roles::from_toml_str(&roles, "roles.toml", &robot).expect("a sliding finger");
    let motion = roles.posture.finger_motion.clone();
    assert_eq!(motion.len(), 3);
    assert!(
        (motion[0] - 0.002).abs() < 1e-6 && (motion[1] - 0.018).abs() < 1e-6,
        "{motion:?}"
    );
    let mut w = World::new(robot, roles, SimConfig::default()).unwrap();
    w.set_finger(0.0);
    let a = oracle(&w).link_pose("index_proximal").unwrap();
    w.set_finger(0.015);
    assert!((w.finger_angle() - 0.015).abs() < 1e-6);
    let b = oracle(&w).link_pose("index_proximal").unwrap();
    let moved = b.translation - a.translation;
    // the axis is in the joint's frame, which is the link's at the joint's zero
    let along = a.rotation * within_reach_sim::math::Vec3::new(0.0, 1.0, 0.0);
    assert!((moved - along * 0.015).length() < 1e-5, "moved {moved:?}");
    assert!(
        b.rotation.abs_diff_eq(a.rotation, 1e-6),
        "a slide does not turn the link"
    );

    // a head or arm role on a prismatic joint is refused, naming it
    let text = ROLES.replace(r#"tilt = "head_tilt""#, r#"tilt = "index_proximal_joint""#);
    let robot = Robot::from_urdf_str(&urdf, "robot.urdf").unwrap();
    let e = Roles::from_toml_str(&text, "roles.toml", &robot)
        .unwrap_err()
        .to_string();
    assert!(e.contains("head.tilt") && e.contains("prismatic"), "{e}");
}

#[test]
fn an_arm_of_any_joint_count_and_a_hand_of_any_touch_areas_load_and_move() {
    use rand::{Rng, SeedableRng};
    // 6 joints (the wrist yaw fixed) and 6 touch areas
    let (urdf, roles) = within_reach_sim::assets::six_joint_variant();
    let robot = Robot::from_urdf_str(&urdf, "robot.urdf").unwrap();
    let r = Roles::from_toml_str(&roles, "roles.toml", &robot).expect("a 6-joint arm");
    assert_eq!((r.arm_dof(), r.touch_areas()), (6, 6));
    let mut w = World::new(robot, r, SimConfig::default()).unwrap();
    assert_eq!((w.arm_dof(), w.touch_areas()), (6, 6));
    assert_eq!((w.arm_angles().len(), w.arm_limits().len()), (6, 6));
    // random steps: the report always has 6 areas, an accepted step moves by the clamped delta
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
    w.reset_arm(&w.roles().posture.q0.clone());
    for _ in 0..300 {
        let before = w.arm_angles();
        let d: Vec<f32> = (0..6).map(|_| rng.random_range(-0.1..0.1)).collect();
        let out = w.step_arm(&d);
        assert_eq!(out.touch.len(), 6);
        let after = w.arm_angles();
        if out.blocked {
            assert_eq!(after, before);
        } else {
            let lim = w.arm_limits();
            let m = w.config().max_arm_delta;
            for i in 0..6 {
                let want = (before[i] + d[i].clamp(-m, m)).clamp(lim[i][0], lim[i][1]);
                assert!((after[i] - want).abs() < 1e-6);
            }
        }
    }
    // a hand with no touch areas but its palm, and an arm of one joint, are bodies too
    let one = ROLES
        .replace(
            r#"joints = ["shoulder_yaw", "shoulder_pitch", "upper_arm_roll", "elbow", "wrist_roll", "wrist_pitch", "wrist_yaw"]"#,
            r#"joints = ["shoulder_yaw"]"#,
        )
        .replace("rest = [1.4, -0.54, 1.39, -0.61, 0.25, -0.67, 0.26]", "rest = [1.4]")
        .replace("q0 = [-0.2, 0.05, -1.15, -0.95, 1.2, 0.2, 0.25]", "q0 = [-0.2]");
    let one = without_touch_areas(&one);
    let r = Roles::from_toml_str(&one, "roles.toml", &robot_of(URDF)).expect("one joint, no touch areas");
    assert_eq!((r.arm_dof(), r.touch_areas()), (1, 0));
    let w = World::new(robot_of(URDF), r, SimConfig::default()).unwrap();
    assert!(w.touch().touch.is_empty());
    // no arm joint at all is refused
    let none = ROLES.replace(
        r#"joints = ["shoulder_yaw", "shoulder_pitch", "upper_arm_roll", "elbow", "wrist_roll", "wrist_pitch", "wrist_yaw"]"#,
        "joints = []",
    );
    refused(&none, &["arm.joints must name between 1 and", "it names 0"]);
}

fn robot_of(urdf: &str) -> Robot {
    Robot::from_urdf_str(urdf, "robot.urdf").unwrap()
}

/// `text` with its `areas = [...]` list (over several lines) emptied.
fn without_touch_areas(text: &str) -> String {
    let start = text.find("areas = [").expect("a touch.areas list");
    let end = start + text[start..].find(']').unwrap();
    format!("{}areas = []{}", &text[..start], &text[end + 1..])
}
