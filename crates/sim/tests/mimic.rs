//! URDF `<mimic>` joints: a joint that follows another moves with it (the Panda's second finger
//! follows the first), a mimic that follows nothing, a fixed joint or another mimic is refused,
//! and the roles file cannot give a following joint a role of its own.
use std::path::Path;

use within_reach_sim::body::RobotFiles;
use within_reach_sim::oracle::oracle;
use within_reach_sim::{Robot, Roles, SimConfig, World};

fn panda() -> RobotFiles {
    RobotFiles::load(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/robots/panda"),
        None,
    )
    .expect("the Panda folder reads")
}

#[test]
fn the_pandas_second_finger_follows_the_first() {
    let mut w = World::from_robot(panda(), SimConfig::default()).unwrap();
    let hand = |w: &World, link: &str| {
        let o = oracle(w);
        let h = o.link_pose("panda_hand").unwrap();
        h.inverse() * o.link_pose(link).unwrap()
    };
    let (l0, r0) = (hand(&w, "panda_leftfinger"), hand(&w, "panda_rightfinger"));
    let out = w.set_finger(0.03);
    assert!(!out.blocked, "the fingers open freely");
    let (l1, r1) = (hand(&w, "panda_leftfinger"), hand(&w, "panda_rightfinger"));
    // in the hand's frame the left finger slides along +y, the right one (mimic, axis -y) along -y
    let (dl, dr) = (l1.translation - l0.translation, r1.translation - r0.translation);
    assert!(
        (dl.y - 0.03).abs() < 1e-5 && dl.x.abs() < 1e-5 && dl.z.abs() < 1e-5,
        "left {dl}"
    );
    assert!(
        (dr.y + 0.03).abs() < 1e-5 && dr.x.abs() < 1e-5 && dr.z.abs() < 1e-5,
        "right {dr}"
    );
}

const TWO_FINGERS: &str = r#"<robot name="r">
  <link name="base"/><link name="a"/><link name="b"/><link name="c"/>
  <joint name="ja" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="jb" type="revolute"><parent link="base"/><child link="b"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>MIMIC_B</joint>
  <joint name="jc" type="fixed"><parent link="base"/><child link="c"/>MIMIC_C</joint>
</robot>"#;

fn parse(mimic_b: &str, mimic_c: &str) -> Result<Robot, String> {
    let text = TWO_FINGERS.replace("MIMIC_B", mimic_b).replace("MIMIC_C", mimic_c);
    Robot::from_urdf_str(&text, "r.urdf").map_err(|e| e.to_string())
}

#[test]
fn a_mimic_follows_its_joint_with_multiplier_and_offset_and_a_bad_one_is_refused() {
    let r = parse(r#"<mimic joint="ja" multiplier="-2" offset="0.1"/>"#, "").unwrap();
    let mut poses = vec![within_reach_sim::math::Pose::IDENTITY; r.links.len()];
    let mut q = vec![0.0; r.dof];
    let ja = r.joints.iter().find(|j| j.name == "ja").unwrap().q_index.unwrap();
    q[ja] = 0.3;
    r.forward_kinematics(&q, &mut poses);
    let b = r.link("b").unwrap();
    let (axis, angle) = poses[b].rotation.to_axis_angle();
    assert!((angle * axis.z - (-2.0 * 0.3 + 0.1)).abs() < 1e-5, "{axis} {angle}");
    for (b, c, needle) in [
        (r#"<mimic joint="nowhere"/>"#, "", "nowhere"),
        (r#"<mimic joint="jc"/>"#, "", "does not move"),
        ("", r#"<mimic joint="ja"/>"#, "revolute or prismatic"),
        (r#"<mimic joint="jb"/>"#, "", "follows another"),
    ] {
        let e = parse(b, c).expect_err(needle);
        assert!(e.contains(needle) && e.contains("r.urdf"), "{needle}: {e}");
    }
}

#[test]
fn a_following_joint_cannot_have_a_role() {
    let files = panda();
    let roles = files
        .roles
        .replace(r#"finger = "panda_finger_joint1""#, r#"finger = "panda_finger_joint2""#);
    assert_ne!(roles, files.roles);
    let (robot, _) = files.parse().unwrap();
    let e = Roles::from_toml_str(&roles, "roles.toml", &robot)
        .unwrap_err()
        .to_string();
    assert!(e.contains("panda_finger_joint2") && e.contains("mimic"), "{e}");
}
