//! `check`'s q0 against the objects stage 3 places: the built-in robot's q0 holds the hand above
//! every training object; a Panda q0 that holds its hand 14 cm over the table penetrates some of
//! them, and the check warns, naming the share; `--suggest` offers a q0 that clears them.
use within_reach_eval::robot_check::{Verdict, penetrated_placements, q0_objects, suggest_postures};
use within_reach_sim::{RobotFiles, SimConfig, World};

/// The Panda of `assets/robots/panda` with its `arm.q0` line replaced by `q0`.
fn panda_with_q0(q0: &str) -> World {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/robots/panda");
    let mut files = RobotFiles::load(&dir, None).unwrap();
    let line = files
        .roles
        .lines()
        .find(|l| l.starts_with("q0 = "))
        .expect("the roles file sets q0")
        .to_string();
    files.roles = files.roles.replace(&line, q0);
    World::from_robot(files, SimConfig::default()).unwrap()
}

#[test]
fn q0_meets_no_object_on_the_built_in_robot_and_some_on_a_low_panda_q0() {
    let f = q0_objects(&World::default_robot(SimConfig::default()).unwrap());
    assert_eq!(f.verdict, Verdict::Ok, "{}", f.message);
    assert!(f.message.contains("penetrates none"), "{}", f.message);

    // the q0 `check --suggest` gave before it asked for clearance: the palm at z 0.14 m
    let panda = panda_with_q0("q0 = [1.075, 1.740, -1.340, -0.272, -1.105, 2.456, -2.476]");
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

    // the suggestion clears the objects (other placements than the ones it was chosen on)
    let (q0, palm) = suggest_postures(&panda, 20_000, 5).q0.expect("a q0 among 20 000 poses");
    assert!(
        penetrated_placements(&panda, &q0, 5_000, 13).is_empty(),
        "{q0:?}, palm at {palm:?}"
    );
}
