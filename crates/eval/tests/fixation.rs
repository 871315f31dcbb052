//! Stage 1 learns: the fixation DDPG (on the perceived-vector ablation, the fast path) with the
//! oracle's noiseless reward goes from no fixations to most within a few hundred episodes, and
//! the evaluation measures it with the simulator's geometry.
use rand::SeedableRng;
use within_reach_eval::fixation::{OracleLocaliser, evaluate_set, fixation_error};
use within_reach_sim::{ObjectSet, SimConfig, World};
use within_reach_stages::fixation::{FixationConfig, RewardSource, train};
use within_reach_stages::perception::AnomalyLocaliser;
use within_reach_stages::run_dir::{FixationArtifacts, FixationRun};

#[test]
fn fixation_ddpg_learns_to_fixate_with_the_oracle_reward() {
    let world = World::default_robot(SimConfig::default()).expect("robot");
    let mut cfg = FixationConfig {
        episodes: 500,
        reward: RewardSource::Oracle,
        ..Default::default()
    }
    .perceived_actor();
    cfg.anomaly.memory_step = 0.04;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let (localiser, _) = AnomalyLocaliser::train(&world, &cfg.anomaly, &mut rng).expect("memory");
    let untrained = within_reach_learn::Ddpg::new(&cfg.ddpg, &mut rng).expect("agent");
    let mut art = FixationArtifacts {
        run: FixationRun {
            seed: 0,
            fixation: cfg.clone(),
        },
        localiser,
        policy: within_reach_stages::fixation::FixationPolicy::new(untrained, cfg.downsample, cfg.actor_input, None)
            .unwrap(),
    };
    let before = evaluate_set(&world, &mut art, ObjectSet::Unseen, 40, 77);
    let mut oracle = OracleLocaliser;
    let mut successes = Vec::new();
    art.policy = train(&world, &cfg, &mut oracle, None, &mut rng, None, None, |m| {
        successes.push(m.perceived_success)
    })
    .expect("trains");
    assert_eq!(successes.len(), 500);
    let after = evaluate_set(&world, &mut art, ObjectSet::Unseen, 40, 77);
    eprintln!("untrained {before:?}\ntrained {after:?}");
    assert!(before.success <= 0.1, "untrained: {before:?}");
    assert!(after.success >= 0.4, "trained: {after:?}");
    assert!(after.median_px < before.median_px, "{before:?} -> {after:?}");
}

#[test]
fn fixation_error_is_zero_at_the_oracles_fixation_angles() {
    use within_reach_sim::oracle::oracle;
    let mut world = World::default_robot(SimConfig::default()).expect("robot");
    world.reset_arm(&world.roles().posture.rest.clone());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
    let mut checked = 0;
    for _ in 0..20 {
        world.place_random_object(ObjectSet::Seen, &mut rng);
        let c = oracle(&world).object_centre().unwrap();
        let Some(angles) = oracle(&world).fixation_angles(c) else {
            continue;
        };
        world.set_head(&angles);
        let (proj, centroid) = fixation_error(&world);
        assert!(proj < 0.05, "projection error {proj} px at the fixation angles");
        assert!(centroid < 3.0, "visible centroid {centroid} px from the centre");
        // looking away: the error grows
        world.set_head(&[angles[0], angles[1] + 0.2, angles[2]]);
        assert!(fixation_error(&world).0 > 10.0);
        checked += 1;
    }
    assert!(checked >= 15);
}
