//! Config resolution: defaults, file, `--set`; every error names the key.
use within_reach_stages::config::{ConfigError, resolve};
use within_reach_stages::fixation::{FixationConfig, RewardSource};

fn set(args: &[&str]) -> Result<FixationConfig, ConfigError> {
    let sets: Vec<String> = args.iter().map(|s| s.to_string()).collect();
    resolve(&FixationConfig::default(), None, &sets)
}

#[test]
fn sets_apply_at_any_depth_and_integers_become_floats() {
    let c = set(&[
        "episodes=7",
        "ddpg.gamma=1",
        "reward=oracle",
        "task.initial_pan=[-0.1, 0.2]",
    ])
    .unwrap();
    assert_eq!(c.episodes, 7);
    assert_eq!(c.ddpg.gamma, 1.0);
    assert_eq!(c.reward, RewardSource::Oracle);
    assert_eq!(c.task.initial_pan, Some([-0.1, 0.2]));
    // the rest is untouched
    let d = FixationConfig::default();
    assert_eq!(c.task.max_steps, d.task.max_steps);
    assert_eq!(c.ddpg.tau, d.ddpg.tau);
}

#[test]
fn unknown_keys_are_named_with_a_suggestion() {
    let e = set(&["episods=3"]).unwrap_err().to_string();
    assert!(e.contains("`episods`") && e.contains("did you mean `episodes`"), "{e}");
    let e = set(&["ddpg.gamm=0.5"]).unwrap_err().to_string();
    assert!(e.contains("`ddpg.gamm`") && e.contains("`ddpg.gamma`"), "{e}");
    let e = set(&["task.nonsense=1"]).unwrap_err().to_string();
    assert!(e.contains("`task.nonsense`"), "{e}");
}

#[test]
fn wrong_types_and_bad_syntax_name_the_key() {
    let e = set(&["episodes=many"]).unwrap_err().to_string();
    assert!(e.contains("`episodes`") && e.contains("integer"), "{e}");
    let e = set(&["ddpg.gamma=true"]).unwrap_err().to_string();
    assert!(e.contains("`ddpg.gamma`"), "{e}");
    let e = set(&["reward=sometimes"]).unwrap_err().to_string();
    assert!(e.contains("sometimes"), "{e}");
    assert!(matches!(set(&["episodes"]), Err(ConfigError::SetSyntax { .. })));
}

#[test]
fn unset_options_can_be_set_and_files_apply_before_sets() {
    let c = set(&["task.tilt_range=[-0.9, -0.3]"]).unwrap();
    assert_eq!(c.task.tilt_range, Some([-0.9, -0.3]));
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("c.toml");
    std::fs::write(&f, "episodes = 11\nsuccess_px = 2.5\n[task]\nmax_steps = 9\n").unwrap();
    let c = resolve(&FixationConfig::default(), Some(&f), &["episodes=12".to_string()]).unwrap();
    assert_eq!((c.episodes, c.success_px, c.task.max_steps), (12, 2.5, 9));
    std::fs::write(&f, "episodes = [\n").unwrap();
    let e = resolve(&FixationConfig::default(), Some(&f), &[])
        .unwrap_err()
        .to_string();
    assert!(e.contains("c.toml"), "{e}");
    std::fs::write(&f, "[task]\nmax_stesp = 3\n").unwrap();
    let e = resolve(&FixationConfig::default(), Some(&f), &[])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("c.toml") && e.contains("`task.max_stesp`") && e.contains("`task.max_steps`"),
        "{e}"
    );
}

#[test]
fn range_checks_name_the_key() {
    for (arg, key) in [
        ("episodes=0", "episodes"),
        ("success_px=-1", "success_px"),
        ("downsample=3", "downsample"),
        ("task.initial_tilt=[0.5, -0.5]", "task.initial_tilt"),
        ("ddpg.gamma=1.5", "ddpg.gamma"),
        ("noise.sigma=[0.1]", "noise.sigma"),
    ] {
        let c = set(&[arg]).unwrap();
        let e = c.validate().unwrap_err().to_string();
        assert!(e.contains(&format!("`{key}`")), "{arg}: {e}");
    }
    for p in within_reach_stages::config::Preset::ALL {
        FixationConfig::preset(p).validate().unwrap();
    }
    FixationConfig::default().perceived_actor().validate().unwrap();
}

#[test]
fn a_bad_enum_value_names_its_key() {
    let e = set(&["reward=sometimes"]).unwrap_err().to_string();
    assert!(e.contains("reward") && e.contains("oracle"), "{e}");
}

#[test]
fn a_run_directorys_config_file_is_accepted_as_a_config() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("config.toml");
    let run = within_reach_stages::run_dir::FixationRun {
        seed: 9,
        fixation: FixationConfig {
            episodes: 123,
            ..Default::default()
        },
    };
    std::fs::write(&f, within_reach_stages::config::to_toml(&run).unwrap()).unwrap();
    let c = resolve(&FixationConfig::default(), Some(&f), &[]).unwrap();
    assert_eq!(c, run.fixation);
    // anything else beside the stage table is still an unknown key
    std::fs::write(&f, "seed = 1\nextra = 2\n[fixation]\nepisodes = 5\n").unwrap();
    let e = resolve(&FixationConfig::default(), Some(&f), &[])
        .unwrap_err()
        .to_string();
    assert!(e.contains("`seed`") || e.contains("`extra`"), "{e}");
}

/// `within-reach bench learn` times the fixation update at a restatement of stage 1's network
/// (the learning crate knows nothing of the stages): it must stay the stage's default (the
/// benchmark times 1 and 2 threads itself).
#[test]
fn the_learning_benchmark_times_stage_1s_network() {
    use within_reach_learn::ConvBackend;
    use within_reach_learn::bench::fixation_ddpg_config;
    let stage = within_reach_stages::fixation::FixationConfig::default().ddpg;
    let bench = within_reach_learn::DdpgConfig {
        replay_capacity: stage.replay_capacity,
        threads: stage.threads,
        ..fixation_ddpg_config(ConvBackend::Fast)
    };
    assert_eq!(bench, stage);
}

/// A stage directory of the wrong stage, or a whole run's directory, is named as such when a
/// stage loads it, instead of failing as a config with unknown fields.
#[test]
fn a_directory_of_another_stage_is_named_as_such() {
    use within_reach_sim::{SimConfig, World};
    use within_reach_stages::run_dir::{
        FixationRun, PipelineConfig, PipelineRun, load_fixation, load_hand_eye, load_reach,
    };
    let world = World::default_robot(SimConfig::default()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("config.toml");
    let stage1 = FixationRun {
        seed: 1,
        fixation: FixationConfig::default(),
    };
    std::fs::write(&f, within_reach_stages::config::to_toml(&stage1).unwrap()).unwrap();
    let e = load_hand_eye(dir.path(), &world).err().unwrap().to_string();
    assert!(
        e.contains("holds a stage-1 (fixation) run, not a stage-2 (hand-eye) directory"),
        "{e}"
    );
    let e = load_reach(dir.path(), &world).err().unwrap().to_string();
    assert!(
        e.contains("holds a stage-1 (fixation) run, not a stage-3 (reach) directory"),
        "{e}"
    );
    let whole = PipelineRun {
        seed: 1,
        pipeline: PipelineConfig::default(),
    };
    std::fs::write(&f, within_reach_stages::config::to_toml(&whole).unwrap()).unwrap();
    let e = load_fixation(dir.path(), &world).err().unwrap().to_string();
    assert!(
        e.contains("holds a whole run of `within-reach run`") && e.contains("fixation"),
        "{e}"
    );
    let e = within_reach_stages::run_dir::stage_config::<PipelineRun>(dir.path(), "whole-run", "pipeline").unwrap();
    assert_eq!(e, whole, "a whole run's directory read as one");
    // a stage's directory where a whole run is wanted (`run --resume`, `eval DIR`)
    std::fs::write(&f, "seed = 1\nfrom = \"x\"\n[hand_eye]\n").unwrap();
    let e = within_reach_stages::run_dir::stage_config::<PipelineRun>(dir.path(), "whole-run", "pipeline")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("holds a stage-2 (hand-eye) run, not a whole-run directory"),
        "{e}"
    );
    std::fs::write(&f, "seed = 1\nfrom = \"x\"\n[reach]\n").unwrap();
    let e = load_fixation(dir.path(), &world).err().unwrap().to_string();
    assert!(e.contains("holds a stage-3 (reach) run"), "{e}");
    // the right stage still goes on to its own checks (here: the missing localiser)
    std::fs::write(&f, within_reach_stages::config::to_toml(&stage1).unwrap()).unwrap();
    let e = load_fixation(dir.path(), &world).err().unwrap().to_string();
    assert!(e.contains("is not a finished stage-1 (fixation) directory"), "{e}");
}

/// `ddpg.obs_dim` and `ddpg.action_dim` are derived from the stage: not written, filled in when
/// read (the same config comes back), refused when set to another value, and accepted with the
/// derived value (config files written before they were derived).
#[test]
fn the_ddpg_widths_are_derived_not_keys() {
    use within_reach_stages::config::{Preset, from_toml_file, to_toml};
    use within_reach_stages::hand_eye::HandEyeConfig;
    use within_reach_stages::reach::{PAPER_ARM_JOINTS, PAPER_TOUCH_AREAS, ReachConfig, state_dim};
    let dir = tempfile::tempdir().unwrap();
    for p in Preset::ALL {
        let reach = ReachConfig::preset(p);
        let text = to_toml(&reach).unwrap();
        assert!(!text.contains("obs_dim") && !text.contains("action_dim"), "{p}");
        let f = dir.path().join(format!("reach-{p}.toml"));
        std::fs::write(&f, &text).unwrap();
        assert_eq!(
            from_toml_file::<ReachConfig>(&f).unwrap(),
            reach,
            "{p}: the same config back"
        );
        let fixation = FixationConfig::preset(p);
        let f = dir.path().join(format!("fixation-{p}.toml"));
        std::fs::write(&f, to_toml(&fixation).unwrap()).unwrap();
        assert_eq!(from_toml_file::<FixationConfig>(&f).unwrap(), fixation, "{p}");
        let hand_eye = HandEyeConfig::preset(p);
        let f = dir.path().join(format!("hand_eye-{p}.toml"));
        std::fs::write(&f, to_toml(&hand_eye).unwrap()).unwrap();
        assert_eq!(from_toml_file::<HandEyeConfig>(&f).unwrap(), hand_eye, "{p}");
    }
    let base = ReachConfig::preset(Preset::Quick);
    let e = resolve(&base, None, &["ddpg.obs_dim=19".to_string()])
        .unwrap_err()
        .to_string();
    assert!(e.contains("ddpg.obs_dim") && e.contains("derived"), "{e}");
    let same = resolve(
        &base,
        None,
        &[format!(
            "ddpg.obs_dim={}",
            state_dim(PAPER_ARM_JOINTS, PAPER_TOUCH_AREAS)
        )],
    )
    .unwrap();
    assert_eq!(same, base);
    // stage 1's width follows its encoder: the pixels, then the 9-value perceived state
    let fovea = resolve(
        &FixationConfig::preset(Preset::Quick),
        None,
        &["ddpg.encoder.channels=4".to_string()],
    )
    .unwrap();
    assert_eq!(fovea.ddpg.obs_dim, 4 * 32 * 32 + 9);
    fovea.validate().unwrap();
}

/// A config file written before switches were removed (a run directory's `config.toml` of
/// commit 6e61a7d) is read as it is when they hold the value that is now the only behaviour, and
/// refused, naming the key and the commit, when they do not.
#[test]
fn retired_keys_are_read_at_their_only_value_and_refused_otherwise() {
    use within_reach_stages::config::{Preset, from_toml_file, to_toml};
    use within_reach_stages::reach::ReachConfig;
    let dir = tempfile::tempdir().unwrap();
    let quick = ReachConfig::preset(Preset::Quick);
    let text = to_toml(&quick).unwrap();
    let old = format!(
        "shaping_unit = \"radians\"\nblocked_next = \"blocked\"\nrefused_bit = false\nn_step = 1\n{}",
        text.replace("[ddpg]\n", "[ddpg]\ntwin_critics = false\n")
    );
    let f = dir.path().join("old.toml");
    std::fs::write(&f, &old).unwrap();
    assert_eq!(from_toml_file::<ReachConfig>(&f).unwrap(), quick);
    assert_eq!(resolve(&quick, Some(&f), &[]).unwrap(), quick, "as --config too");
    for (bad, key) in [
        (format!("n_step = 3\n{text}"), "n_step"),
        (format!("refused_bit = true\n{text}"), "refused_bit"),
        (
            text.replace("[ddpg]\n", "[ddpg]\ntarget_clip = [-1.0, 1.0]\n"),
            "ddpg.target_clip",
        ),
    ] {
        let f = dir.path().join("bad.toml");
        std::fs::write(&f, &bad).unwrap();
        let e = from_toml_file::<ReachConfig>(&f).unwrap_err().to_string();
        assert!(e.contains(key) && e.contains("6e61a7d"), "{key}: {e}");
    }
}

/// Stage 2's success gate, removed after commit 48f557f: a run directory's `config.toml` of that
/// commit (pairs from the first episode, 0.0) and a `--set` at 0 are read as before; any other
/// value is refused, naming the key and the commit.
#[test]
fn the_retired_pair_gate_is_read_at_zero_and_refused_otherwise() {
    use within_reach_stages::config::{Preset, from_toml_file, to_toml};
    use within_reach_stages::run_dir::PipelineConfig;
    let dir = tempfile::tempdir().unwrap();
    let tiny = PipelineConfig::preset(Preset::Tiny);
    let text = to_toml(&tiny).unwrap();
    assert!(text.contains("[hand_eye]\n"), "{text}");
    let with = |v: &str| text.replace("[hand_eye]\n", &format!("[hand_eye]\ncollect_from_success = {v}\n"));
    let f = dir.path().join("old.toml");
    for v in ["0.0", "0"] {
        std::fs::write(&f, with(v)).unwrap();
        assert_eq!(from_toml_file::<PipelineConfig>(&f).unwrap(), tiny, "{v}");
        assert_eq!(resolve(&tiny, Some(&f), &[]).unwrap(), tiny, "{v} as --config");
    }
    let set = |v: &str| resolve(&tiny, None, &[format!("hand_eye.collect_from_success={v}")]);
    assert_eq!(set("0").unwrap(), tiny);
    std::fs::write(&f, with("0.5")).unwrap();
    for e in [
        from_toml_file::<PipelineConfig>(&f).unwrap_err().to_string(),
        resolve(&tiny, Some(&f), &[]).unwrap_err().to_string(),
        set("0.5").unwrap_err().to_string(),
    ] {
        assert!(
            e.contains("hand_eye.collect_from_success") && e.contains("48f557f"),
            "{e}"
        );
    }
}

#[test]
fn a_config_file_is_read_by_its_shape() {
    use within_reach_stages::config::{Preset, to_toml};
    use within_reach_stages::run_dir::{PipelineConfig, PipelineRun};
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("c.toml");
    let run = |text: &str| {
        std::fs::write(&f, text).unwrap();
        resolve(&PipelineConfig::preset(Preset::Tiny), Some(&f), &[])
    };
    let train = |text: &str| {
        std::fs::write(&f, text).unwrap();
        resolve(&FixationConfig::preset(Preset::Tiny), Some(&f), &[])
    };
    // `run`: one stage table alone is that stage's keys
    let p = run("[reach]\nepisodes = 7\n").unwrap();
    assert_eq!(p.reach.episodes, 7);
    assert_eq!(p.fixation, FixationConfig::preset(Preset::Tiny));
    let e = run("[reach]\nepisodse = 7\n").unwrap_err().to_string();
    assert!(e.contains("`reach.episodse`") && e.contains("`reach.episodes`"), "{e}");
    let p = run("[fixation]\nepisodes = 5\n[reach]\nepisodes = 6\n").unwrap();
    assert_eq!((p.fixation.episodes, p.reach.episodes), (5, 6));
    // `run`: a whole run directory's config.toml, whose seed is not the run's
    let mut whole = PipelineConfig::preset(Preset::Tiny);
    whole.hand_eye.episodes = 9;
    let text = to_toml(&PipelineRun {
        seed: 4,
        pipeline: whole.clone(),
    })
    .unwrap();
    assert_eq!(run(&text).unwrap(), whole);
    // `train fixation`: its keys at the top level, in a [fixation] table, or a whole run's
    assert_eq!(train("episodes = 8\n").unwrap().episodes, 8);
    assert_eq!(train("seed = 3\n[fixation]\nepisodes = 8\n").unwrap().episodes, 8);
    assert_eq!(
        train("[fixation]\nepisodes = 8\n[reach]\nepisodes = 2\n")
            .unwrap()
            .episodes,
        8
    );
    assert_eq!(train(&text).unwrap(), whole.fixation);
    // another stage's table alone is refused, naming it, not applied to this stage
    let e = train("[reach]\nepisodes = 2\n").unwrap_err().to_string();
    assert!(
        e.contains("c.toml") && e.contains("[reach]") && e.contains("[fixation]"),
        "{e}"
    );
    let e = train("seed = 1\nfrom = \"x\"\n[hand_eye]\nepisodes = 2\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("[hand_eye]"), "{e}");
}

#[test]
fn sizes_beyond_memory_rates_out_of_range_and_batches_beyond_the_replay_are_refused() {
    use within_reach_stages::config::Preset;
    use within_reach_stages::hand_eye::HandEyeConfig;
    use within_reach_stages::reach::ReachConfig;
    let fixation = |f: &dyn Fn(&mut FixationConfig)| {
        let mut c = FixationConfig::preset(Preset::Tiny);
        f(&mut c);
        c.validate().map(|_| ()).map_err(|e| e.to_string())
    };
    assert!(fixation(&|_| {}).is_ok());
    for (sigma, i) in [(f32::NAN, 0), (-0.1, 1), (f32::INFINITY, 2)] {
        let e = fixation(&|c| c.noise.sigma[i] = sigma).unwrap_err();
        assert!(e.contains(&format!("noise.sigma[{i}]")), "{e}");
    }
    let e = fixation(&|c| c.noise.theta = f32::NAN).unwrap_err();
    assert!(e.contains("noise.theta"), "{e}");
    let e = fixation(&|c| c.ddpg.replay_capacity = 1 << 45).unwrap_err();
    assert!(e.contains("ddpg.replay_capacity") && e.contains("memory"), "{e}");
    let e = fixation(&|c| c.ddpg.batch_size = c.ddpg.replay_capacity + 1).unwrap_err();
    assert!(
        e.contains("ddpg.batch_size") && e.contains("larger than the replay"),
        "{e}"
    );
    let e = fixation(&|c| c.anomaly.background_views = 1 << 40).unwrap_err();
    assert!(e.contains("anomaly.background_views"), "{e}");
    // stage 2 checks its noise with stage 1's rules
    let mut h = HandEyeConfig::preset(Preset::Tiny);
    h.noise.sigma[0] = f32::NAN;
    let e = h.validate().unwrap_err().to_string();
    assert!(e.contains("noise.sigma[0]"), "{e}");
    let mut r = ReachConfig::preset(Preset::Tiny);
    r.n_d = 1 << 50;
    r.n_upd = 1;
    let e = r.validate().unwrap_err().to_string();
    assert!(e.contains("n_d") && e.contains("memory"), "{e}");
    // every preset passes
    for p in Preset::ALL {
        FixationConfig::preset(p).validate().unwrap();
        HandEyeConfig::preset(p).validate().unwrap();
        ReachConfig::preset(p).validate().unwrap();
    }
}
