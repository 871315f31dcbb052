//! Bodies put together: the built-in robot split into a body (torso, head, cameras) and an arm
//! file mounted on it with `<mount>` is the built-in robot (same contacts, palm, images); its
//! copy reads back the same; a wrong mount is an error naming the file and what is wrong.
mod common;

use within_reach_sim::body::RobotFiles;
use within_reach_sim::oracle::oracle;
use within_reach_sim::{GreyImage, SimConfig, World};

const URDF: &str = within_reach_sim::assets::URDF;
const ROLES: &str = within_reach_sim::assets::ROLES;
/// Where the arm starts in the built-in URDF.
const ARM_START: &str = r#"  <link name="shoulder_yaw_link"/>"#;

/// The built-in URDF's body (with `mount` where its arm was) and its arm as a URDF of its own
/// whose root link `arm_base` stands for the body's `arm_mount`.
fn split(mount: &str) -> (String, String) {
    let at = URDF.find(ARM_START).expect("the arm's first link");
    let end = URDF.rfind("</robot>").unwrap();
    let materials: String = URDF
        .lines()
        .filter(|l| l.contains("<material name=") && l.contains("<color"))
        .map(|l| format!("{l}\n"))
        .collect();
    let body = format!("{}{mount}\n</robot>\n", &URDF[..at]);
    let arm_part = URDF[at..end].replacen(r#"<parent link="arm_mount"/>"#, r#"<parent link="arm_base"/>"#, 1);
    let arm = format!(
        "<?xml version=\"1.0\"?>\n<robot name=\"arm\">\n{materials}  <link name=\"arm_base\"/>\n{arm_part}</robot>\n"
    );
    (body, arm)
}

/// A robot folder: `body.urdf` mounting `parts/arm/arm.urdf`, and the built-in roles file.
fn mounted(dir: &std::path::Path, mount: &str) -> std::path::PathBuf {
    let (body, arm) = split(mount);
    std::fs::create_dir_all(dir.join("parts/arm")).unwrap();
    std::fs::write(dir.join("body.urdf"), body).unwrap();
    std::fs::write(dir.join("parts/arm/arm.urdf"), arm).unwrap();
    std::fs::write(dir.join("roles.toml"), ROLES).unwrap();
    dir.to_path_buf()
}

const MOUNT: &str =
    r#"  <mount urdf="parts/arm/arm.urdf" parent="arm_mount"><origin xyz="0 0 0" rpy="0 0 0"/></mount>"#;

fn images(w: &mut World) -> (GreyImage, GreyImage) {
    let (mut l, mut r) = (GreyImage::default(), GreyImage::default());
    w.render_stereo(&mut l, &mut r);
    (l, r)
}

#[test]
fn an_arm_mounted_on_a_body_is_the_robot_it_was_cut_from() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = mounted(&tmp.path().join("body"), MOUNT);
    let files = RobotFiles::load(&dir, None).expect("the mounted body reads");
    assert!(
        !files.urdf.contains("<mount"),
        "the mount is resolved in the robot's text"
    );
    let mut w = World::from_robot(files.clone(), SimConfig::default()).expect("it builds");
    let mut reference = World::default_robot(SimConfig::default()).unwrap();
    assert_eq!(w.arm_dof(), 7);
    assert_eq!(
        oracle(&w).robot().links.len(),
        oracle(&reference).robot().links.len() + 1,
        "one more link: arm_base"
    );
    common::assert_same_contacts(&mut reference, &mut w, 200, 11, |reference, w, k, q| {
        let (pa, pb) = (oracle(reference).palm_centre(), oracle(w).palm_centre());
        assert!(pa.distance(pb) < 1e-6, "palm {pa} against {pb}");
        if k % 50 == 0 {
            let head = [-0.6, 0.1 * k as f32 / 50.0, -0.1];
            reference.set_head(&head);
            w.set_head(&head);
            assert_eq!(images(reference), images(w), "the same images at {q:?}");
        }
    });
    // a run directory's copy is one plain URDF that reads back as the same robot
    let copy = tmp.path().join("copy");
    files.save(&copy).unwrap();
    let back = RobotFiles::load(&copy, None).unwrap();
    assert_eq!(back.difference(&files), None);
    World::from_robot(back, SimConfig::default()).expect("the copy builds");
    // the mount's origin moves the arm: the palm by the same offset
    let moved = mounted(
        &tmp.path().join("moved"),
        &MOUNT.replace(r#"xyz="0 0 0""#, r#"xyz="0.05 0 0.02""#),
    );
    let mut m = World::from_robot(RobotFiles::load(&moved, None).unwrap(), SimConfig::default()).unwrap();
    let q0 = reference.roles().posture.q0.clone();
    reference.reset_arm(&q0);
    m.reset_arm(&q0);
    let d = oracle(&m).palm_centre() - oracle(&reference).palm_centre();
    assert!(
        (d.x - 0.05).abs() < 1e-5 && d.y.abs() < 1e-5 && (d.z - 0.02).abs() < 1e-5,
        "{d}"
    );
}

#[test]
fn a_wrong_mount_is_an_error_naming_the_file_and_the_problem() {
    let tmp = tempfile::tempdir().unwrap();
    let cases = [
        ("no parent", MOUNT.replace(r#" parent="arm_mount""#, ""), "`parent`"),
        (
            "unknown parent",
            MOUNT.replace("\"arm_mount\"", "\"nowhere\""),
            "nowhere",
        ),
        (
            "missing file",
            MOUNT.replace("parts/arm/arm.urdf", "parts/arm/none.urdf"),
            "none.urdf",
        ),
        ("bad origin", MOUNT.replace(r#"xyz="0 0 0""#, r#"xyz="0 0""#), "xyz"),
        (
            "taken joint name",
            MOUNT.replace("<mount ", r#"<mount name="head_tilt" "#),
            "head_tilt",
        ),
    ];
    for (name, mount, needle) in cases {
        let dir = mounted(&tmp.path().join(name.replace(' ', "_")), &mount);
        let e = match RobotFiles::load(&dir, None).and_then(|f| World::from_robot(f, SimConfig::default())) {
            Ok(_) => panic!("{name}: must be refused"),
            Err(e) => e.to_string(),
        };
        assert!(e.contains("body.urdf") && e.contains(needle), "{name}: {e}");
    }
    // the arm mounted twice: its links clash with the body's
    let twice = format!("{MOUNT}\n{}", MOUNT.replace("<mount ", r#"<mount name="second" "#));
    let dir = mounted(&tmp.path().join("twice"), &twice);
    let e = RobotFiles::load(&dir, None)
        .and_then(|f| World::from_robot(f, SimConfig::default()))
        .expect_err("twice is refused")
        .to_string();
    assert!(
        e.contains("twice") || e.contains("defined twice") || e.contains("names must differ"),
        "{e}"
    );
    // from text alone a mount cannot be resolved
    let (body, _) = split(MOUNT);
    let e = within_reach_sim::Robot::from_urdf_str(&body, "body.urdf")
        .unwrap_err()
        .to_string();
    assert!(e.contains("<mount>") && e.contains("--robot FOLDER"), "{e}");
}
