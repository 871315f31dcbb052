//! The evaluation's hand point is where stage 2's finger-motion localiser sees the hand, on the
//! built-in robot (a finger of several links) and on the Franka Panda (one-link sliding fingers,
//! a mimic): the median distance of the localiser's centroid from the point's projection is
//! under 2 px over random poses with the hand in view.
use rand::{Rng, SeedableRng};
use within_reach_eval::hand_eye::{hand_point, hand_point_links};
use within_reach_sim::oracle::oracle;
use within_reach_sim::{ObjectSet, RobotFiles, Side, SimConfig, World};
use within_reach_stages::perception::{FingerMotionConfig, locate_hand_by_finger_motion};

fn panda() -> World {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/robots/panda");
    World::from_robot(
        RobotFiles::load(&dir, None).expect("the Panda reads"),
        SimConfig::default(),
    )
    .expect("it builds")
}

/// Median pixel distance of the localiser's centroid from the hand point's projection, over
/// `poses` random arm poses with the palm above the table, fixated with some noise.
fn median_px(w: &mut World, poses: usize) -> f32 {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let lim = w.arm_limits();
    let motion = FingerMotionConfig::default();
    let (mut errors, mut n) = (Vec::new(), 0);
    while n < poses {
        w.place_random_object(ObjectSet::Seen, &mut rng);
        let q: Vec<f32> = lim.iter().map(|l| rng.random_range(l[0]..l[1])).collect();
        if w.reset_arm(&q).blocked || oracle(w).palm_centre().z < 0.02 {
            continue;
        }
        let Some(mut head) = oracle(w).fixation_angles(oracle(w).palm_centre()) else {
            continue;
        };
        for h in head.iter_mut() {
            *h += rng.random_range(-0.08..0.08);
        }
        w.set_head(&head);
        n += 1;
        let point = hand_point(w, &motion);
        let found = locate_hand_by_finger_motion(w, &motion);
        for side in Side::BOTH {
            if let (Some(f), Some(p)) = (found[side as usize], oracle(w).project(side, point)) {
                errors.push(((f[0] - p[0]).powi(2) + (f[1] - p[1]).powi(2)).sqrt());
            }
        }
    }
    assert!(
        errors.len() > poses,
        "the finger motion is seen in most views: {}",
        errors.len()
    );
    errors.sort_by(f32::total_cmp);
    errors[errors.len() / 2]
}

#[test]
fn the_hand_point_is_where_the_finger_motion_is_seen() {
    let mut builtin = World::default_robot(SimConfig::default()).unwrap();
    let links = hand_point_links(&builtin);
    let names: Vec<_> = links.iter().map(|l| (l.name.as_str(), l.centre)).collect();
    assert_eq!(names, [("index_medial", false), ("index_distal", false)]);
    let m = median_px(&mut builtin, 40);
    assert!(m < 2.0, "built-in robot: median {m} px");

    let mut panda = panda();
    let links = hand_point_links(&panda);
    let names: Vec<_> = links.iter().map(|l| (l.name.as_str(), l.centre)).collect();
    assert_eq!(names, [("panda_leftfinger", true), ("panda_rightfinger", true)]);
    let m = median_px(&mut panda, 40);
    assert!(m < 2.0, "Panda: median {m} px");
}
