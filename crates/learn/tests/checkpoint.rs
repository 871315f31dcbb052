//! Save, load, train: bit-identical to training straight through; bad files give clear errors.

use std::path::{Path, PathBuf};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use within_reach_learn::checkpoint::{atomic_write, load_json, save_json};
use within_reach_learn::{DdpgConfig, LearnError, MlpDdpg, NoiseConfig, PaperNoise, ReplayBuffer};

fn small_config() -> DdpgConfig {
    DdpgConfig {
        obs_dim: 5,
        action_dim: 2,
        actor_hidden: vec![16, 8],
        critic_hidden: vec![16, 8],
        batch_size: 8,
        replay_capacity: 50,
        action_bounds: within_reach_learn::ActionBounds::uniform(2, -1.0, 1.0),
        ..DdpgConfig::default()
    }
}

struct Run {
    agent: MlpDdpg,
    replay: ReplayBuffer,
    noise: PaperNoise,
    rng: ChaCha8Rng,
}

impl Run {
    fn new(config: &DdpgConfig) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let agent = MlpDdpg::new(config, &mut rng).unwrap();
        let replay = ReplayBuffer::new(config.replay_capacity, config.obs_dim, config.action_dim).unwrap();
        let noise = PaperNoise::new(NoiseConfig {
            sigma: vec![0.2, 0.2],
            ..NoiseConfig::default()
        });
        Self {
            agent,
            replay,
            noise,
            rng,
        }
    }

    /// A fake environment step and an update, all from the run's own random stream.
    fn steps(&mut self, n: usize) {
        let mut a = [0.0f32; 2];
        for _ in 0..n {
            let i = self.replay.pushed();
            let s: Vec<f32> = (0..5).map(|_| self.rng.random_range(-1.0..1.0)).collect();
            self.agent.act(&s, &mut a).unwrap();
            for (ai, j) in a.iter_mut().zip(self.noise.sample(&mut self.rng)) {
                *ai += j;
            }
            let s2: Vec<f32> = s.iter().map(|x| x * 0.9).collect();
            let r = -s.iter().map(|x| x * x).sum::<f32>();
            self.replay
                .push(&s, &a, r, &s2, i.is_multiple_of(11), i.is_multiple_of(13))
                .unwrap();
            if self.replay.len() >= 8 {
                self.agent.update(&self.replay, &mut self.rng).unwrap();
            }
        }
    }

    fn save(&self, dir: &Path) {
        self.agent.save(&dir.join("agent.safetensors")).unwrap();
        self.replay.save(&dir.join("replay.safetensors")).unwrap();
        save_json(&dir.join("noise.json"), &self.noise).unwrap();
        save_json(&dir.join("rng.json"), &self.rng).unwrap();
    }

    /// 70 steps, saved to `dir` and dropped, loaded back, 50 more: to compare with 120 straight.
    fn saved_loaded_and_continued(config: &DdpgConfig, dir: &Path) -> Self {
        let mut first = Run::new(config);
        first.steps(70);
        first.save(dir);
        drop(first);
        let mut resumed = Run::load(dir, config);
        resumed.steps(50);
        resumed
    }

    fn load(dir: &Path, config: &DdpgConfig) -> Self {
        Self {
            agent: MlpDdpg::load(&dir.join("agent.safetensors"), config).unwrap(),
            replay: ReplayBuffer::load(&dir.join("replay.safetensors")).unwrap(),
            noise: load_json(&dir.join("noise.json")).unwrap(),
            rng: load_json(&dir.join("rng.json")).unwrap(),
        }
    }
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("wr-learn-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn save_load_train_is_bit_identical_to_straight_training() {
    let config = small_config();
    let dir = temp_dir("resume");
    let mut straight = Run::new(&config);
    straight.steps(120);
    {
        let mut again = Run::new(&config);
        again.steps(70);
        again.save(&dir);
        let loaded = Run::load(&dir, &config);
        assert_eq!(again.agent.actor.params, loaded.agent.actor.params, "actor");
        assert_eq!(again.agent.critic_adam.m, loaded.agent.critic_adam.m, "adam m");
        assert_eq!(again.agent.critic_adam.t, loaded.agent.critic_adam.t, "adam t");
        assert_eq!(
            again.agent.actor_target.params, loaded.agent.actor_target.params,
            "target"
        );
        assert_eq!(again.replay, loaded.replay, "replay");
        assert_eq!(again.noise, loaded.noise, "noise");
        assert_eq!(again.rng, loaded.rng, "rng");
        again.steps(50);
        assert_eq!(again.agent.actor.params, straight.agent.actor.params, "determinism");
    }

    let mut resumed = Run::saved_loaded_and_continued(&config, &dir);

    for (a, b) in [
        (&straight.agent.actor.params, &resumed.agent.actor.params),
        (&straight.agent.critic.params, &resumed.agent.critic.params),
        (&straight.agent.actor_target.params, &resumed.agent.actor_target.params),
        (
            &straight.agent.critic_target.params,
            &resumed.agent.critic_target.params,
        ),
        (&straight.agent.actor_adam.v, &resumed.agent.actor_adam.v),
    ] {
        assert!(
            a.iter().zip(b.iter()).all(|(x, y)| x.to_bits() == y.to_bits()),
            "parameters differ after resume"
        );
    }
    assert_eq!(straight.agent.updates(), resumed.agent.updates());
    assert_eq!(straight.replay, resumed.replay);
    assert_eq!(straight.noise, resumed.noise);
    assert_eq!(straight.rng.random::<u64>(), resumed.rng.random::<u64>());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn truncated_checkpoint_is_a_clear_error() {
    let config = small_config();
    let dir = temp_dir("truncated");
    let run = Run::new(&config);
    let path = dir.join("agent.safetensors");
    run.agent.save(&path).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    for cut in [3, 100, bytes.len() - 1] {
        std::fs::write(&path, &bytes[..cut]).unwrap();
        let err = MlpDdpg::load(&path, &config)
            .err()
            .expect("truncated file must not load");
        assert!(matches!(err, LearnError::Safetensors { .. }), "cut {cut}: {err}");
        assert!(err.to_string().contains("agent.safetensors"), "{err}");
    }
    assert!(matches!(
        MlpDdpg::load(&dir.join("missing.safetensors"), &config),
        Err(LearnError::Io { .. })
    ));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn mismatched_checkpoint_names_the_tensor() {
    let config = small_config();
    let dir = temp_dir("mismatch");
    let path = dir.join("agent.safetensors");
    Run::new(&config).agent.save(&path).unwrap();
    let other = DdpgConfig {
        actor_hidden: vec![16, 9],
        ..small_config()
    };
    let err = MlpDdpg::load(&path, &other).err().expect("wrong shapes must not load");
    match &err {
        LearnError::TensorMismatch {
            tensor,
            expected,
            found,
            ..
        } => {
            assert_eq!(tensor, "actor.1.weight");
            assert_eq!((expected.clone(), found.clone()), (vec![16, 9], vec![16, 8]));
        }
        e => panic!("expected TensorMismatch, got {e}"),
    }
    let deeper = DdpgConfig {
        critic_hidden: vec![16, 8, 4],
        ..small_config()
    };
    assert!(MlpDdpg::load(&path, &deeper).is_err());
    let shallower = DdpgConfig {
        critic_hidden: vec![16],
        ..small_config()
    };
    assert!(MlpDdpg::load(&path, &shallower).is_err());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn atomic_write_replaces_and_leaves_no_temp_file() {
    let dir = temp_dir("atomic");
    let path = dir.join("f.bin");
    atomic_write(&path, b"old").unwrap();
    atomic_write(&path, b"new").unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), b"new");
    assert!(!dir.join("f.bin.tmp").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

fn small_conv_config() -> DdpgConfig {
    use within_reach_learn::burn_nets::ConvEncoderConfig;
    DdpgConfig {
        obs_dim: 2 * 12 * 12 + 2,
        action_dim: 2,
        actor_hidden: vec![16],
        critic_hidden: vec![16],
        batch_size: 4,
        replay_capacity: 40,
        action_bounds: within_reach_learn::ActionBounds::uniform(2, -1.0, 1.0),
        encoder: Some(ConvEncoderConfig {
            height: 12,
            width: 12,
            conv_channels: vec![3, 4],
            kernels: vec![3, 3],
            strides: vec![2, 2],
            features: 8,
            ..ConvEncoderConfig::default()
        }),
        ..DdpgConfig::default()
    }
}

#[test]
fn conv_ddpg_save_load_train_is_bit_identical() {
    use within_reach_learn::Ddpg;
    let config = small_conv_config();
    let dir = temp_dir("conv-resume");
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let replay = within_reach_learn::bench::filled_replay(&config, 30, &mut rng).unwrap();
    let mut agent_rng = ChaCha8Rng::seed_from_u64(2);
    let mut straight = Ddpg::new(&config, &mut agent_rng.clone()).unwrap();
    let mut first = Ddpg::new(&config, &mut agent_rng).unwrap();
    assert!(
        matches!(straight, Ddpg::Burn(_)),
        "a symmetric conv config runs on burn"
    );
    let mut rng_a = ChaCha8Rng::seed_from_u64(3);
    let mut rng_b = rng_a.clone();
    for _ in 0..4 {
        straight.update(&replay, &mut rng_a).unwrap();
    }
    for _ in 0..2 {
        first.update(&replay, &mut rng_b).unwrap();
    }
    let path = dir.join("fixation.safetensors");
    first.save(&path).unwrap();
    drop(first);
    let mut resumed = Ddpg::load(&path, &config).unwrap();
    for _ in 0..2 {
        resumed.update(&replay, &mut rng_b).unwrap();
    }
    assert_eq!(resumed.updates(), 4);
    let obs: Vec<f32> = (0..config.obs_dim).map(|i| (i % 7) as f32 / 7.0).collect();
    let (mut a, mut b) = (vec![0.0; 2], vec![0.0; 2]);
    straight.act(&obs, &mut a).unwrap();
    resumed.act(&obs, &mut b).unwrap();
    assert_eq!(
        a.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
        b.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
    );
    // A different encoder does not load.
    let mut other = small_conv_config();
    other.encoder.as_mut().unwrap().features = 9;
    let err = Ddpg::load(&path, &other)
        .err()
        .expect("mismatched encoder must not load");
    assert!(matches!(err, LearnError::TensorMismatch { .. }), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn checkpoint_sets_commit_together() {
    use within_reach_learn::checkpoint::{CheckpointWriter, latest_checkpoint};
    let root = temp_dir("sets");
    assert!(latest_checkpoint(&root).unwrap().is_none());
    let config = small_config();
    let run = Run::new(&config);
    for name in ["ep-000010", "ep-000020"] {
        let w = CheckpointWriter::begin(&root, name).unwrap();
        run.agent.save(&w.path("agent.safetensors")).unwrap();
        save_json(&w.path("rng.json"), &run.rng).unwrap();
        w.commit().unwrap();
    }
    // A set that was never committed (the run was killed while writing it) is not picked.
    let w = CheckpointWriter::begin(&root, "ep-000030").unwrap();
    save_json(&w.path("rng.json"), &run.rng).unwrap();
    drop(w);
    let latest = latest_checkpoint(&root).unwrap().unwrap();
    assert_eq!(latest, root.join("ep-000020"));
    MlpDdpg::load(&latest.join("agent.safetensors"), &config).unwrap();
    let _: ChaCha8Rng = load_json(&latest.join("rng.json")).unwrap();
    std::fs::write(root.join("LATEST"), "nowhere").unwrap();
    assert!(latest_checkpoint(&root).is_err());
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn the_same_tensors_and_metadata_always_give_the_same_bytes() {
    use std::collections::HashMap;
    use within_reach_learn::checkpoint::{SafeFile, TensorOut, save_safetensors};
    let dir = temp_dir("canonical");
    let values: Vec<f32> = (0..12).map(|k| k as f32 * 0.25).collect();
    // each HashMap iterates its keys in its own order: without a canonical header the files
    // differ between saves with high probability (6 keys, 8 saves)
    let meta = || -> HashMap<String, String> { (0..6).map(|k| (format!("key{k}"), format!("value {k}"))).collect() };
    let save = |name: &str| {
        let path = dir.join(name);
        save_safetensors(
            &path,
            vec![
                TensorOut::F32("b".into(), vec![3, 4], &values),
                TensorOut::F32("a".into(), vec![12], &values),
            ],
            meta(),
        )
        .unwrap();
        path
    };
    let first = std::fs::read(save("0.safetensors")).unwrap();
    for k in 1..8 {
        let path = save(&format!("{k}.safetensors"));
        assert_eq!(std::fs::read(&path).unwrap(), first, "save {k} differs from the first");
    }
    // and the file still reads back: tensors and metadata
    let f = SafeFile::open(&dir.join("0.safetensors")).unwrap();
    let mut a = vec![0.0f32; 12];
    f.read_f32_into("a", &[12], &mut a).unwrap();
    assert_eq!(a, values);
    assert_eq!(f.metadata(), meta());
}

#[test]
fn a_flipped_bit_anywhere_in_a_weights_file_is_refused_naming_the_file() {
    use within_reach_learn::checkpoint::SafeFile;
    let dir = temp_dir("flipped");
    let config = small_config();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let agent = MlpDdpg::new(&config, &mut rng).unwrap();
    let path = dir.join("agent.safetensors");
    agent.save(&path).unwrap();
    let good = std::fs::read(&path).unwrap();
    SafeFile::open(&path).unwrap();
    // one bit at a time, at seeded positions over the whole file (header and tensors), and one
    // bit in every 4 KiB at once
    let mut positions: Vec<usize> = (0..64).map(|_| rng.random_range(0..good.len())).collect();
    positions.extend([0, 8, 9, good.len() - 1]);
    for &at in &positions {
        let mut bad = good.clone();
        bad[at] ^= 1 << rng.random_range(0..8);
        std::fs::write(&path, &bad).unwrap();
        let loaded = MlpDdpg::load(&path, &config);
        assert!(loaded.is_err(), "a flip at byte {at} of {} loaded", good.len());
        let msg = loaded.err().unwrap().to_string();
        assert!(msg.contains("agent.safetensors"), "byte {at}: {msg}");
    }
    let mut bad = good.clone();
    for at in (100..bad.len()).step_by(4096) {
        bad[at] ^= 0x10;
    }
    std::fs::write(&path, &bad).unwrap();
    match SafeFile::open(&path) {
        Err(LearnError::Checksum { path: p, .. }) => assert_eq!(p, path),
        other => panic!("expected a checksum error, got {:?}", other.err()),
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_file_written_before_checksums_still_loads() {
    use within_reach_learn::checkpoint::{CHECKSUM_KEY, SafeFile, content_sha256};
    let dir = temp_dir("legacy");
    let config = small_config();
    let agent = MlpDdpg::new(&config, &mut ChaCha8Rng::seed_from_u64(3)).unwrap();
    let path = dir.join("agent.safetensors");
    agent.save(&path).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    // the same file with its checksum entry renamed (same length): an older writer's header
    let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    let header = String::from_utf8(bytes[8..8 + n].to_vec()).unwrap();
    let key = format!("\"{CHECKSUM_KEY}\"");
    assert!(header.contains(&key));
    let legacy_header = header.replace(&key, "\"zz0000\"");
    let mut legacy = bytes[..8].to_vec();
    legacy.extend_from_slice(legacy_header.as_bytes());
    legacy.extend_from_slice(&bytes[8 + n..]);
    std::fs::write(&path, &legacy).unwrap();
    assert!(SafeFile::open(&path).is_ok());
    assert!(content_sha256(&legacy).is_some());
    MlpDdpg::load(&path, &config).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_checkpoint_set_with_a_changed_file_is_refused_naming_it() {
    use within_reach_learn::checkpoint::{CheckpointWriter, latest_checkpoint};
    let root = temp_dir("manifest");
    let ck = CheckpointWriter::begin(&root, "ep-1").unwrap();
    save_json(&ck.path("state.json"), &vec![1u32, 2, 3]).unwrap();
    atomic_write(&ck.path("notes.txt"), b"counters").unwrap();
    let done = ck.commit().unwrap();
    assert_eq!(latest_checkpoint(&root).unwrap(), Some(done.clone()));
    std::fs::write(done.join("state.json"), "[1,2,4]").unwrap();
    let err = latest_checkpoint(&root).unwrap_err();
    assert!(matches!(err, LearnError::Checksum { .. }), "{err}");
    assert!(err.to_string().contains("state.json"), "{err}");
    std::fs::remove_file(done.join("state.json")).unwrap();
    let err = latest_checkpoint(&root).unwrap_err().to_string();
    assert!(err.contains("state.json") && err.contains("missing"), "{err}");
    std::fs::remove_dir_all(&root).unwrap();
}
