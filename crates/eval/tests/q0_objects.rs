//! `check`'s q0 against the objects stage 3 places: the built-in robot's q0 holds the hand above
//! every training object; the Panda's q0 holds its hand low enough to penetrate some of them, and
//! the check warns, naming the share.
use within_reach_eval::robot_check::{Verdict, q0_objects};
use within_reach_sim::{RobotFiles, SimConfig, World};

#[test]
fn q0_meets_no_object_on_the_built_in_robot_and_some_on_the_panda() {
    let f = q0_objects(&World::default_robot(SimConfig::default()).unwrap());
    assert_eq!(f.verdict, Verdict::Ok, "{}", f.message);
    assert!(f.message.contains("penetrates none"), "{}", f.message);

    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/robots/panda");
    let panda = World::from_robot(RobotFiles::load(&dir, None).unwrap(), SimConfig::default()).unwrap();
    let f = q0_objects(&panda);
    assert_eq!(f.verdict, Verdict::Warning, "{}", f.message);
    let share: f64 = f
        .message
        .split("penetrates ")
        .nth(1)
        .and_then(|m| m.split('%').next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("a share in {}", f.message));
    assert!((1.0..20.0).contains(&share), "{}", f.message);
}
