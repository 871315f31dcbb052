//! Bad robots, roles and settings give errors that name the file and the item.
use within_reach_sim::{Robot, Roles, SimConfig, SimError};

const URDF: &str = within_reach_sim::assets::URDF;
const ROLES: &str = within_reach_sim::assets::ROLES;

/// The error of a result that must fail (without printing a whole robot when it does not).
fn err<T>(r: Result<T, SimError>) -> SimError {
    match r {
        Ok(_) => panic!("expected an error"),
        Err(e) => e,
    }
}

fn robot() -> Robot {
    Robot::from_urdf_str(URDF, "robot.urdf").expect("the shipped URDF parses")
}

#[test]
fn the_shipped_robot_and_roles_are_valid() {
    let r = robot();
    let roles = Roles::from_toml_str(ROLES, "roles.toml", &r).expect("the shipped roles resolve");
    assert_eq!(r.dof, 3 + 7 + 1);
    assert_eq!(roles.touch_links.len(), 8);
}

#[test]
fn malformed_urdf_names_the_file() {
    let e = err(Robot::from_urdf_str("<robot name='x'><link name='a'>", "broken.urdf"));
    assert!(matches!(e, SimError::UrdfParse { .. }), "{e:?}");
    assert!(e.to_string().contains("broken.urdf"), "{e}");
    let e = err(Robot::from_urdf_str("not xml at all", "junk.urdf"));
    assert!(e.to_string().contains("junk.urdf"), "{e}");
}

#[test]
fn unsupported_or_inconsistent_urdf_names_the_item() {
    let mesh = URDF.replacen("<sphere radius=\"0.02\"/>", "<mesh filename=\"eye.stl\"/>", 2);
    let e = err(Robot::from_urdf_str(&mesh, "mesh.urdf"));
    let msg = e.to_string();
    assert!(
        msg.contains("mesh.urdf") && msg.contains("eye.stl") && msg.contains("link `eye_left`"),
        "{msg}"
    );

    let dangling = URDF.replacen("<parent link=\"upper_arm\"/>", "<parent link=\"no_such_link\"/>", 1);
    let msg = err(Robot::from_urdf_str(&dangling, "dangling.urdf")).to_string();
    assert!(
        msg.contains("dangling.urdf") && msg.contains("no_such_link") && msg.contains("joint `elbow`"),
        "{msg}"
    );

    let negative = URDF.replacen("<box size=\"0.30 0.20 0.70\"/>", "<box size=\"0.30 -0.20 0.70\"/>", 2);
    let msg = err(Robot::from_urdf_str(&negative, "negative.urdf")).to_string();
    assert!(msg.contains("negative.urdf") && msg.contains("link `torso`"), "{msg}");

    let limits = URDF.replacen("lower=\"-2.2\" upper=\"0.05\"", "lower=\"0.5\" upper=\"-0.5\"", 1);
    assert_ne!(limits, URDF, "the elbow limits were found in the URDF");
    let msg = err(Robot::from_urdf_str(&limits, "limits.urdf")).to_string();
    assert!(msg.contains("limits.urdf") && msg.contains("joint `elbow`"), "{msg}");
}

#[test]
fn roles_naming_a_missing_joint_or_link_name_the_file_and_key() {
    let r = robot();
    let e = err(Roles::from_toml_str(
        &ROLES.replace("\"elbow\"", "\"knee\""),
        "roles.toml",
        &r,
    ));
    let msg = e.to_string();
    assert!(matches!(e, SimError::RolesJoint { .. }), "{e:?}");
    assert!(
        msg.contains("roles.toml") && msg.contains("arm.joints[3]") && msg.contains("knee"),
        "{msg}"
    );

    let e = err(Roles::from_toml_str(
        &ROLES.replace("link = \"eye_right\"", "link = \"eye_middle\""),
        "r.toml",
        &r,
    ));
    let msg = e.to_string();
    assert!(matches!(e, SimError::RolesLink { .. }), "{e:?}");
    assert!(
        msg.contains("r.toml") && msg.contains("cameras.right.link") && msg.contains("eye_middle"),
        "{msg}"
    );

    let e = Roles::from_toml_str(
        &ROLES.replace("\"thumb_distal\"]", "\"thumb_distal\", \"extra\"]"),
        "r.toml",
        &r,
    );
    assert!(e.is_err());

    // a fixed joint cannot be an arm joint
    let e = err(Roles::from_toml_str(
        &ROLES.replace("finger = \"index_proximal_joint\"", "finger = \"palm_fixed\""),
        "r.toml",
        &r,
    ));
    assert!(
        e.to_string().contains("arm.finger") && e.to_string().contains("not a revolute"),
        "{e}"
    );

    // unknown keys are rejected
    let e = err(Roles::from_toml_str(
        &format!("{ROLES}\n[extra]\nfoo = 1\n"),
        "r.toml",
        &r,
    ));
    assert!(
        e.to_string().contains("r.toml") && e.to_string().contains("extra"),
        "{e}"
    );
}

#[test]
fn out_of_range_settings_name_the_key() {
    let e = err(SimConfig::from_toml_str("touch_margin = -1.0", "sim.toml"));
    let msg = e.to_string();
    assert!(
        matches!(e, SimError::OutOfRange { .. }) && msg.contains("sim.toml") && msg.contains("touch_margin"),
        "{msg}"
    );
    let e = err(SimConfig::from_toml_str("image_width = 0", "sim.toml"));
    assert!(e.to_string().contains("image_width"), "{e}");
    let e = err(SimConfig::from_toml_str("fov_degrees = 40", "sim.toml"));
    assert!(e.to_string().contains("fov_degrees"), "{e}");
    let e = err(SimConfig::from_toml_str("fov_deg = \"wide\"", "sim.toml"));
    assert!(e.to_string().contains("fov_deg"), "{e}");
    let ok = SimConfig::from_toml_str("image_width = 32\nimage_height = 48", "sim.toml").expect("valid");
    assert_eq!(
        (ok.image_width, ok.image_height, ok.fov_deg),
        (32, 48, SimConfig::default().fov_deg)
    );
}
