//! Perception without an oracle, checked against the oracle.
use rand::{Rng, SeedableRng};
use within_reach_sim::oracle::oracle;
use within_reach_sim::{ObjectSet, Side, SimConfig, World};
use within_reach_stages::perception::{FingerMotionConfig, largest_blob, locate_hand_by_finger_motion};

#[test]
fn largest_blob_picks_the_heaviest_component_and_its_weighted_centroid() {
    let (w, h) = (10, 8);
    let mut map = vec![0.0f32; w * h];
    // a light 3-pixel blob and a heavy 2-pixel one
    for i in 0..3 {
        map[w + i] = 1.0;
    }
    map[5 * w + 7] = 3.0;
    map[5 * w + 8] = 1.0;
    let b = largest_blob(&map, w, h, 0.5).expect("two blobs");
    assert_eq!(b.pixels, 2);
    assert!((b.mass - 4.0).abs() < 1e-6);
    // weighted: (3 * 7.5 + 1 * 8.5) / 4 = 7.75, row 5.5
    assert!((b.centroid[0] - 7.75).abs() < 1e-6 && (b.centroid[1] - 5.5).abs() < 1e-6);
    assert!(largest_blob(&map, w, h, 5.0).is_none());
    // diagonal neighbours are not connected (4-connectivity)
    let mut diag = vec![0.0f32; w * h];
    diag[0] = 1.0;
    diag[w + 1] = 2.0;
    assert_eq!(largest_blob(&diag, w, h, 0.5).expect("blobs").pixels, 1);
}

#[test]
fn finger_motion_finds_the_hand_near_the_oracles_projection_of_the_finger() {
    let mut w = World::default_robot(SimConfig::default()).expect("robot");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let lim = w.arm_limits();
    let (mut errors, mut views) = (Vec::new(), 0);
    while views < 40 {
        w.place_random_object(ObjectSet::Seen, &mut rng);
        let q: [f32; 7] = std::array::from_fn(|i| rng.random_range(lim[i][0]..lim[i][1]));
        if w.reset_arm(&q).blocked || oracle(&w).palm_centre().z < 0.02 {
            continue;
        }
        let palm = oracle(&w).palm_centre();
        let Some(head) = oracle(&w).fixation_angles(palm) else {
            continue;
        };
        w.set_head(&head);
        views += 1;
        let before = w.state();
        let found = locate_hand_by_finger_motion(&mut w, &FingerMotionConfig::default());
        // the motion leaves the world as it was
        assert_eq!(w.state(), before);
        let finger = oracle(&w).link_pose("index_medial").expect("index finger").translation;
        for side in Side::BOTH {
            if let (Some(f), Some(p)) = (found[side as usize], oracle(&w).project(side, finger)) {
                errors.push(((f[0] - p[0]).powi(2) + (f[1] - p[1]).powi(2)).sqrt());
            }
        }
    }
    assert!(
        errors.len() >= 40,
        "the finger was seen in only {} of 80 views",
        errors.len()
    );
    errors.sort_by(f32::total_cmp);
    let median = errors[errors.len() / 2];
    assert!(median < 3.0, "median error {median} px");
}
