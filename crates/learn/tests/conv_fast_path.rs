//! The fast conv DDPG (hand-written passes) against burn's autodiff: same seed, same weights,
//! same actions, and the same parameters after several updates, for the fixation stages'
//! network (soft-argmax, auxiliary head) and its variants (flattened conv output, bottleneck).
//! Also: checkpoints round-trip exactly, and `Ddpg::load` reads files of either path.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use within_reach_learn::bench::filled_replay;
use within_reach_learn::burn_nets::{BurnActor, BurnDdpg, ConvEncoderConfig, DeviceKind, values};
use within_reach_learn::{ActionBounds, AdamConfig, Batch, ConvBackend, ConvDdpg, Ddpg, DdpgConfig, ReplayBuffer};

/// Stage 1's network at a smaller image (the real one: 2x32x32, convs 17/32/32, 5/3/3, 2/1/1).
fn stage1_like(spatial_softmax: bool, bottleneck: bool) -> DdpgConfig {
    let side = 20;
    DdpgConfig {
        obs_dim: 2 * side * side + 9,
        action_dim: 3,
        actor_hidden: vec![32],
        critic_hidden: vec![32, 32],
        gamma: 0.5,
        tau: 0.05,
        batch_size: 8,
        replay_capacity: 1000,
        actor_adam: AdamConfig::with_lr(1e-3),
        critic_adam: AdamConfig::with_lr(1e-3),
        action_bounds: ActionBounds::uniform(3, -0.05, 0.05),
        encoder: Some(ConvEncoderConfig {
            channels: 2,
            height: side,
            width: side,
            conv_channels: vec![5, 6, 6],
            kernels: vec![5, 3, 3],
            strides: vec![2, 1, 1],
            features: 16,
            spatial_softmax,
        }),
        asymmetric: true,
        actor_aux_targets: 6,
        actor_aux_weight: 10.0,
        actor_aux_bottleneck: bottleneck,
        ..DdpgConfig::default()
    }
}

/// The burn actor's parameters in the fast path's flat layout (conv layers, fc, head, aux).
fn burn_actor_flat(a: &BurnActor, config: &DdpgConfig) -> Vec<f32> {
    let enc = a.encoder.as_ref().expect("an encoder");
    let mut out = Vec::new();
    for c in &enc.convs {
        out.extend(values(&c.weight.val()));
        out.extend(values(&c.bias.as_ref().expect("bias").val()));
    }
    out.extend(values(&enc.fc.weight.val()));
    out.extend(values(&enc.fc.bias.as_ref().expect("bias").val()));
    out.extend(a.head.to_fast(&config.actor_mlp()).unwrap().params);
    if let Some(aux) = &a.aux {
        out.extend(values(&aux.weight.val()));
        out.extend(values(&aux.bias.as_ref().expect("bias").val()));
    }
    out
}

fn max_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max)
}

fn replay(config: &DdpgConfig, seed: u64) -> ReplayBuffer {
    filled_replay(config, 300, &mut ChaCha8Rng::seed_from_u64(seed)).unwrap()
}

fn batch(config: &DdpgConfig, replay: &ReplayBuffer, seed: u64) -> Batch {
    let mut b = Batch::new(config.batch_size, config.obs_dim, config.action_dim);
    replay
        .sample_into(&mut ChaCha8Rng::seed_from_u64(seed), &mut b)
        .unwrap();
    b
}

#[test]
fn same_seed_same_weights_and_actions() {
    for (soft, bottleneck) in [(true, false), (false, false), (true, true)] {
        let config = stage1_like(soft, bottleneck);
        let mut fast = ConvDdpg::new(&config, &mut ChaCha8Rng::seed_from_u64(4)).unwrap();
        let burn = BurnDdpg::new(&config, DeviceKind::Flex, &mut ChaCha8Rng::seed_from_u64(4)).unwrap();
        assert_eq!(fast.actor.flat_params(), burn_actor_flat(&burn.actor, &config));
        assert_eq!(
            fast.critic.params,
            burn.critic.head.to_fast(&config.critic_mlp()).unwrap().params
        );
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        for _ in 0..5 {
            let obs: Vec<f32> = (0..config.obs_dim).map(|_| rng.random_range(0.0..1.0)).collect();
            let (mut a, mut b) = ([0.0f32; 3], [0.0f32; 3]);
            fast.act(&obs, &mut a).unwrap();
            burn.act(&obs, &mut b).unwrap();
            let d = max_diff(&a, &b);
            assert!(d < 1e-6, "soft {soft} bottleneck {bottleneck}: actions {a:?} vs {b:?}");
        }
    }
}

#[test]
fn updates_match_burn_autodiff() {
    for (soft, bottleneck) in [(true, false), (false, false), (true, true)] {
        let config = stage1_like(soft, bottleneck);
        let replay = replay(&config, 1);
        let mut fast = ConvDdpg::new(&config, &mut ChaCha8Rng::seed_from_u64(2)).unwrap();
        let mut burn = BurnDdpg::new(&config, DeviceKind::Flex, &mut ChaCha8Rng::seed_from_u64(2)).unwrap();
        let before = fast.actor.flat_params();
        for k in 0..4 {
            let b = batch(&config, &replay, 10 + k);
            let sf = fast.update_with_batch(&b).unwrap();
            let sb = burn.update_with_batch(&b);
            assert!(
                (sf.critic_loss - sb.critic_loss).abs() <= 1e-4 * sb.critic_loss.abs().max(1.0),
                "critic loss {} vs {}",
                sf.critic_loss,
                sb.critic_loss
            );
            assert!(
                (sf.mean_q - sb.mean_q).abs() <= 1e-5,
                "mean Q {} vs {}",
                sf.mean_q,
                sb.mean_q
            );
        }
        let label = format!("soft-argmax {soft}, bottleneck {bottleneck}");
        let fa = fast.actor.flat_params();
        // Four Adam steps move a weight by up to ~4 lr = 4e-3; the two paths agree far closer.
        let mut ba = burn_actor_flat(&burn.actor, &config);
        let mut fa = fa;
        let mut fta = fast.actor_target.flat_params();
        let mut bta = burn_actor_flat(&burn.actor_target, &config);
        if soft {
            // The last conv layer's biases shift a channel's logits uniformly: the soft-argmax
            // is invariant to them, their gradient is zero but for rounding, and Adam turns
            // that rounding into lr-sized steps that differ between the paths. They change
            // nothing downstream; leave them out of the comparison.
            let last = *fast.actor.convs.layers().last().unwrap();
            for v in [&mut fa, &mut ba, &mut fta, &mut bta] {
                v[last.b_off..last.b_off + last.c_out].fill(0.0);
            }
        }
        let d = max_diff(&fa, &ba);
        assert!(d < 5e-5, "{label}: actor parameters diverge by {d}");
        assert!(max_diff(&fa, &before) > 1e-3, "{label}: the actor did not learn");
        let d = max_diff(&fta, &bta);
        assert!(d < 5e-5, "{label}: target actors diverge by {d}");
        let d = max_diff(
            &fast.critic.params,
            &burn.critic.head.to_fast(&config.critic_mlp()).unwrap().params,
        );
        assert!(d < 5e-5, "{label}: critics diverge by {d}");
        // the conv layers themselves moved (their gradient flowed)
        let n_conv = fast.actor.convs.params.len();
        assert!(
            max_diff(&fa[..n_conv], &before[..n_conv]) > 1e-3,
            "{label}: the conv layers did not learn"
        );
    }
}

#[test]
fn checkpoint_round_trip_is_exact_and_load_reads_either_path() {
    let config = stage1_like(true, false);
    let replay = replay(&config, 3);
    let dir = std::env::temp_dir().join(format!("wr-learn-conv-fast-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut agent = Ddpg::new(&config, &mut rng).unwrap();
    assert!(
        matches!(agent, Ddpg::Conv(_)),
        "asymmetric conv configs run on the fast path"
    );
    for _ in 0..3 {
        agent.update(&replay, &mut rng).unwrap();
    }
    let path = dir.join("agent.safetensors");
    agent.save(&path).unwrap();
    let mut loaded = Ddpg::load(&path, &config).unwrap();
    assert_eq!(loaded.updates(), 3);
    // the same future, bit for bit
    let (mut r1, mut r2) = (rng.clone(), rng.clone());
    for _ in 0..3 {
        let a = agent.update(&replay, &mut r1).unwrap();
        let b = loaded.update(&replay, &mut r2).unwrap();
        assert_eq!(a.critic_loss.to_bits(), b.critic_loss.to_bits());
    }
    let obs = vec![0.3; config.obs_dim];
    let (mut a, mut b) = ([0.0f32; 3], [0.0f32; 3]);
    agent.act(&obs, &mut a).unwrap();
    loaded.act(&obs, &mut b).unwrap();
    assert_eq!(a, b);
    // a wrong shape is an error naming the file, not a panic
    let mut other = config.clone();
    other.actor_hidden = vec![31];
    let err = Ddpg::load(&path, &other).err().expect("wrong shapes must not load");
    assert!(err.to_string().contains("agent.safetensors"), "{err}");
    // a file of the burn path loads on the burn path, whatever the backend setting
    let burn_cfg = DdpgConfig {
        conv_backend: ConvBackend::Burn,
        ..config.clone()
    };
    let burn = Ddpg::new(&burn_cfg, &mut ChaCha8Rng::seed_from_u64(5)).unwrap();
    assert!(matches!(burn, Ddpg::Burn(_)));
    let bpath = dir.join("burn.safetensors");
    burn.save(&bpath).unwrap();
    assert!(matches!(Ddpg::load(&bpath, &config).unwrap(), Ddpg::Burn(_)));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn two_threads_match_one_and_are_deterministic() {
    let one = stage1_like(true, false);
    let two = DdpgConfig {
        threads: 2,
        ..one.clone()
    };
    let replay = replay(&one, 6);
    let b = batch(&one, &replay, 7);
    let mut a = ConvDdpg::new(&one, &mut ChaCha8Rng::seed_from_u64(1)).unwrap();
    let mut c = ConvDdpg::new(&two, &mut ChaCha8Rng::seed_from_u64(1)).unwrap();
    let (ga, gc) = (a.gradients(&b).unwrap(), c.gradients(&b).unwrap());
    let rel = |x: &[f32], y: &[f32]| {
        let num: f64 = x.iter().zip(y).map(|(p, q)| ((p - q) as f64).powi(2)).sum();
        let den: f64 = y.iter().map(|q| (*q as f64).powi(2)).sum();
        (num / den.max(1e-30)).sqrt()
    };
    assert!(
        rel(&gc.actor, &ga.actor) < 1e-5,
        "actor gradients: {}",
        rel(&gc.actor, &ga.actor)
    );
    assert_eq!(gc.critic, ga.critic, "the critic's pass is not sharded");
    // the same thread count gives the same bits
    let mut d = ConvDdpg::new(&two, &mut ChaCha8Rng::seed_from_u64(1)).unwrap();
    for k in 0..3 {
        let b = batch(&one, &replay, 20 + k);
        let x = c.update_with_batch(&b).unwrap();
        let y = d.update_with_batch(&b).unwrap();
        assert_eq!(x.critic_loss.to_bits(), y.critic_loss.to_bits());
    }
    assert_eq!(c.actor.flat_params(), d.actor.flat_params());
}
