//! The `anomaly` actor input: stages 1 and 2 train, save and load with the foreground maps as the
//! actor's channels; mismatched or impossible configs are clear errors.
use rand::SeedableRng;
use within_reach_learn::Ddpg;
use within_reach_sim::{GreyImage, SimConfig, World};
use within_reach_stages::fixation::{ActorInput, CRITIC_OBS, FixationConfig, FixationPolicy, observe};
use within_reach_stages::hand_eye::HandEyeConfig;
use within_reach_stages::perception::{BackgroundModel, Foreground};
use within_reach_stages::run_dir::{
    FixationRun, HandEyeRun, load_fixation, load_hand_eye, train_fixation, train_hand_eye,
};

#[test]
fn an_anomaly_actor_trains_loads_and_carries_its_foreground_into_stage_2() {
    let world = World::default_robot(SimConfig::default()).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let mut fixation = FixationConfig::preset(within_reach_stages::config::Preset::Tiny);
    fixation.actor_input = ActorInput::Anomaly;
    let run1 = FixationRun { seed: 1, fixation };
    train_fixation(&tmp.path().join("fixation"), &run1, &world, None, |_| {}).unwrap();
    let mut art = load_fixation(&tmp.path().join("fixation"), &world).unwrap();
    assert!(
        art.policy.foreground.is_some(),
        "the loaded policy sees through the memory"
    );

    // the actor's channels are the foreground maps: in [0, 1], unlike the raw images' layout
    let (mut l, mut r) = (GreyImage::default(), GreyImage::default());
    // the cameras the stage reads (colour ones by default)
    let mut w = art.run.fixation.head_task(&world).world;
    assert!(w.config().colour_cameras);
    w.reset_arm(&w.roles().posture.rest.clone());
    w.place_random_object(
        within_reach_sim::ObjectSet::Seen,
        &mut rand_chacha::ChaCha8Rng::seed_from_u64(3),
    );
    w.render_stereo(&mut l, &mut r);
    let head = w.head_angles();
    let fg = art.policy.foreground.as_ref();
    let observed = |input, fg| {
        let mut out = Vec::new();
        observe(&l, &r, &[None, None], head, 2, false, input, fg, &mut out);
        out
    };
    let (maps, pixels) = (observed(ActorInput::Anomaly, fg), observed(ActorInput::Pixels, None));
    assert_eq!(maps.len(), 2 * 32 * 32 + CRITIC_OBS);
    assert_eq!(maps.len(), pixels.len());
    assert!(maps[..2 * 32 * 32].iter().all(|v| (0.0..=1.0).contains(v)));
    assert_ne!(maps[..2 * 32 * 32], pixels[..2 * 32 * 32]);
    let a = art.policy.act(&l, &r, &[None, None], head);
    assert!(a.iter().all(|v| v.is_finite()));

    // stage 2 from it must read the same input
    let hand_eye = HandEyeConfig::preset(within_reach_stages::config::Preset::Tiny);
    assert_eq!(
        hand_eye.actor_input,
        ActorInput::Anomaly,
        "stage 2 follows stage 1's default"
    );
    let stage2 = |actor_input| HandEyeRun {
        seed: 2,
        from: "fixation".into(),
        hand_eye: HandEyeConfig {
            actor_input,
            ..hand_eye.clone()
        },
    };
    let err = train_hand_eye(
        &tmp.path().join("hand_eye_wrong"),
        &stage2(ActorInput::Pixels),
        &world,
        |_| {},
    )
    .expect_err("a pixel stage 2 from an anomaly stage 1")
    .to_string();
    assert!(err.contains("actor_input"), "{err}");
    assert!(
        !tmp.path().join("hand_eye_wrong").exists(),
        "nothing written on a refused start"
    );
    let run2 = stage2(ActorInput::Anomaly);
    train_hand_eye(&tmp.path().join("hand_eye"), &run2, &world, |_| {}).unwrap();
    let art2 = load_hand_eye(&tmp.path().join("hand_eye"), &world).unwrap();
    assert!(art2.policy.foreground.is_some());
}

#[test]
fn an_anomaly_actor_needs_a_memory_and_a_foreground() {
    let mut cfg = FixationConfig {
        actor_input: ActorInput::Anomaly,
        ..FixationConfig::default()
    };
    cfg.validate().expect("the default memory localiser");
    cfg.anomaly.model = BackgroundModel::Autoencoder;
    cfg.anomaly.colour = false;
    let err = cfg.validate().expect_err("an autoencoder has no memory").to_string();
    assert!(err.contains("actor_input"), "{err}");
    // nor any colour
    cfg.anomaly.colour = true;
    let err = cfg.validate().expect_err("an autoencoder reads grey").to_string();
    assert!(
        err.contains("anomaly.colour") && err.contains("anomaly.colour = false"),
        "{err}"
    );
    // whatever the actor reads
    let err = cfg
        .clone()
        .perceived_actor()
        .validate()
        .expect_err("an autoencoder reads grey");
    assert!(err.to_string().contains("anomaly.colour"), "{err}");
    let tiny = FixationConfig::preset(within_reach_stages::config::Preset::Tiny);
    let agent = Ddpg::new(&tiny.ddpg, &mut rand_chacha::ChaCha8Rng::seed_from_u64(1)).unwrap();
    let err = FixationPolicy::new(agent, 2, ActorInput::Anomaly, None::<Foreground>)
        .err()
        .expect("no foreground")
        .to_string();
    assert!(err.contains("actor_input"), "{err}");
}
