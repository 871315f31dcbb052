//! Stage 1's observation and reward.
use within_reach_sim::GreyImage;
use within_reach_stages::fixation::{ActorInput, CRITIC_OBS, FixationConfig, observe, reward};

#[test]
fn observation_is_downsampled_pixels_then_the_perceived_state() {
    let mut left = GreyImage::new(64, 64);
    let right = GreyImage::new(64, 64);
    left.pixels[0] = 255;
    left.pixels[1] = 255;
    left.pixels[64] = 255;
    left.pixels[65] = 255;
    let mut out = Vec::new();
    observe(
        &left,
        &right,
        &[Some([40.0, 32.0]), None],
        [0.1, 0.2, 0.3],
        2,
        false,
        ActorInput::Pixels,
        None,
        &mut out,
    );
    assert_eq!(out.len(), 2 * 32 * 32 + CRITIC_OBS);
    assert_eq!(out[0], 1.0, "a 2x2 white block averages to 1");
    assert_eq!(out[1], 0.0);
    let v = &out[2 * 32 * 32..];
    assert_eq!(v, &[0.25, 0.0, 1.0, 0.0, 0.0, 0.0, 0.1, 0.2, 0.3]);
    let cfg = FixationConfig::default();
    assert_eq!(cfg.ddpg.obs_dim, out.len());
}

#[test]
fn the_foveae_are_the_image_centres_at_full_resolution() {
    let mut left = GreyImage::new(64, 64);
    let mut right = GreyImage::new(64, 64);
    // one bright pixel at the centre's top-left corner of the left fovea (x 16, y 16), one at
    // its bottom-right in the right image (x 47, y 47); and one outside the foveae
    left.pixels[16 * 64 + 16] = 255;
    right.pixels[47 * 64 + 47] = 102;
    left.pixels[3 * 64 + 5] = 255;
    let mut out = Vec::new();
    observe(
        &left,
        &right,
        &[None, None],
        [0.0; 3],
        2,
        true,
        ActorInput::Pixels,
        None,
        &mut out,
    );
    let plane = 32 * 32;
    assert_eq!(out.len(), 4 * plane + CRITIC_OBS);
    // the coarse channels are as without foveae
    let mut coarse = Vec::new();
    observe(
        &left,
        &right,
        &[None, None],
        [0.0; 3],
        2,
        false,
        ActorInput::Pixels,
        None,
        &mut coarse,
    );
    assert_eq!(&out[..2 * plane], &coarse[..2 * plane]);
    let (fl, fr) = (&out[2 * plane..3 * plane], &out[3 * plane..4 * plane]);
    assert_eq!(fl[0], 1.0);
    assert!((fr[plane - 1] - 0.4).abs() < 1e-6);
    assert_eq!(
        fl.iter().filter(|&&v| v > 0.0).count(),
        1,
        "the pixel outside stays out"
    );
    assert_eq!(fr.iter().filter(|&&v| v > 0.0).count(), 1);
}

#[test]
fn reward_falls_with_the_perceived_distance_and_success_is_terminal() {
    let cfg = FixationConfig::default();
    let (r, done) = reward(&cfg, &[Some([32.5, 31.8]), Some([31.2, 32.0])], 64, 64);
    assert!(done && r == 0.0);
    let (r_near, done) = reward(&cfg, &[Some([36.0, 32.0]), Some([32.0, 32.0])], 64, 64);
    assert!(!done && (r_near + 4.0 / 64.0).abs() < 1e-6);
    let (r_far, _) = reward(&cfg, &[Some([50.0, 32.0]), Some([32.0, 32.0])], 64, 64);
    assert!(r_far < r_near);
    // an eye that does not see the object costs the most
    let (r_miss, done) = reward(&cfg, &[None, Some([32.0, 32.0])], 64, 64);
    assert!(!done && (r_miss + cfg.miss_px / 64.0).abs() < 1e-6 && r_miss < r_far);
}

#[test]
fn the_head_task_keeps_the_tilt_in_its_range_and_bounds_actions() {
    use rand::SeedableRng;
    use within_reach_sim::{SimConfig, World};
    use within_reach_stages::tasks::{FixationTaskConfig, HeadTask};
    let world = World::default_robot(SimConfig::default()).expect("robot");
    let cfg = FixationTaskConfig::default();
    let mut task = HeadTask::new(world, cfg.clone());
    let [lo, hi] = task.tilt_range();
    assert_eq!(
        [lo, hi],
        task.world.roles().posture.tilt_range,
        "the robot's range by default"
    );
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
    task.reset_object(&mut rng);
    let mut done = false;
    let mut steps = 0;
    while !done {
        let before = task.world.head_angles();
        done = task.step(&[-5.0, 5.0, f32::NAN]);
        let after = task.world.head_angles();
        assert!(after[0] >= lo - 1e-6 && after[0] <= hi + 1e-6);
        assert!((after[1] - before[1]).abs() <= cfg.action_bound + 1e-6);
        assert_eq!(after[2], before[2], "a NaN action component is no move");
        steps += 1;
    }
    assert_eq!(steps, cfg.max_steps);
    assert_eq!(task.world.head_angles()[0], lo);
}

#[test]
fn the_start_search_finds_objects_in_the_corner_near_the_body_with_both_eyes() {
    // The table's corner nearest the arm (x -0.78 to -0.68 m, y 0.43 to 0.68 m) is seen only by
    // pans near the start range's edge: drawing the whole head until both eyes see the object
    // at once left one eye blind on many of these starts (EXPERIMENTS.md, "Stage 1: the start
    // search, one eye at a time"); searching one eye at a time finds them.
    use rand::{Rng, SeedableRng};
    use within_reach_sim::scene::Object;
    use within_reach_sim::{ObjectSet, SimConfig, World};
    use within_reach_stages::fixation::saccade_until_seen;
    use within_reach_stages::perception::{AnomalyConfig, AnomalyLocaliser};
    use within_reach_stages::tasks::{FixationTaskConfig, HeadTask};
    let mut world = World::default_robot(SimConfig::default()).expect("robot");
    world.reset_arm(&world.roles().posture.rest.clone());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let cfg = AnomalyConfig {
        memory_step: 0.03,
        tilt: Some([-1.1, -0.3]),
        pan: Some([-0.8, 0.8]),
        ..Default::default()
    };
    let (mut localiser, _) = AnomalyLocaliser::train(&world, &cfg, &mut rng).expect("records");
    let mut task = HeadTask::new(world, FixationTaskConfig::default());
    let (mut both, n) = (0, 40);
    for _ in 0..n {
        let mut object = Object::random(ObjectSet::Seen, &mut rng);
        object.position[0] = rng.random_range(-0.78..-0.68);
        object.position[1] = rng.random_range(0.43..0.68);
        task.world.place_object(Some(object));
        let head = task.random_head(&mut rng);
        task.world.set_head(&head);
        task.render();
        let before = task.world.head_angles();
        let seen = saccade_until_seen(&mut task, &mut localiser, &mut rng);
        let after = task.world.head_angles();
        if seen.iter().all(Option::is_some) {
            both += 1;
        }
        for (i, (a, b)) in after.iter().zip(before).enumerate() {
            let range = if i == 0 {
                task.world.roles().posture.start_tilt
            } else {
                task.world.roles().posture.start_pan
            };
            assert!(
                *a == b || (range[0]..=range[1]).contains(a),
                "angle {i} drawn out of its range: {a}"
            );
        }
    }
    assert!(
        both >= n * 9 / 10,
        "both eyes see the object after {both} of {n} searches"
    );
}
