//! The fast path's gradients against finite differences and against burn's autodiff: same
//! weights, same batch, same gradients.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use within_reach_learn::bench::filled_replay;
use within_reach_learn::burn_nets::{BurnDdpg, ConvEncoderConfig, DeviceKind};
use within_reach_learn::{Activation, Batch, DdpgConfig, FastMlp, MlpConfig, MlpDdpg};

fn rel_err(a: &[f32], b: &[f32]) -> f64 {
    assert_eq!(a.len(), b.len());
    let num: f64 = a.iter().zip(b).map(|(x, y)| ((x - y) as f64).powi(2)).sum();
    let den: f64 = b.iter().map(|y| (*y as f64).powi(2)).sum();
    (num / den.max(1e-30)).sqrt()
}

#[test]
fn mlp_backward_matches_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let config = MlpConfig::new(vec![4, 6, 5, 3], Activation::Tanh, Activation::Sigmoid);
    let mut net = FastMlp::new(&config, &mut rng).unwrap();
    let batch = 5;
    let x: Vec<f32> = (0..batch * 4).map(|_| rng.random_range(-1.0..1.0)).collect();
    let w: Vec<f32> = (0..batch * 3).map(|_| rng.random_range(-1.0..1.0)).collect();
    let mut ws = net.workspace(batch);
    // L = sum(w * f(x)); dL/d(out) = w.
    let loss = |net: &FastMlp, ws: &mut _| -> f64 {
        net.forward(&x, batch, ws)
            .iter()
            .zip(&w)
            .map(|(o, w)| (o * w) as f64)
            .sum()
    };
    loss(&net, &mut ws);
    let mut grads = vec![0.0; net.params.len()];
    let mut dx = vec![0.0; batch * 4];
    net.backward(&x, batch, &mut ws, &w, Some(&mut grads), Some(&mut dx));
    let h = 1e-2f32;
    for (i, &g) in grads.iter().enumerate() {
        let p = net.params[i];
        net.params[i] = p + h;
        let up = loss(&net, &mut ws);
        net.params[i] = p - h;
        let down = loss(&net, &mut ws);
        net.params[i] = p;
        let fd = (up - down) / (2.0 * h as f64);
        assert!(
            (fd - g as f64).abs() < 2e-3 * (1.0 + fd.abs()),
            "param {i}: fd {fd} vs {g}"
        );
    }
    assert!(dx.iter().any(|&g| g != 0.0));
}

fn paper_config() -> DdpgConfig {
    DdpgConfig::default()
}

fn sample_batch(config: &DdpgConfig, seed: u64) -> Batch {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let replay = filled_replay(config, 2_000, &mut rng).unwrap();
    let mut batch = Batch::new(config.batch_size, config.obs_dim, config.action_dim);
    replay.sample_into(&mut rng, &mut batch).unwrap();
    batch
}

#[test]
fn fast_path_gradients_match_burn_autodiff_at_the_paper_sizes() {
    let config = paper_config();
    let mut fast = MlpDdpg::new(&config, &mut ChaCha8Rng::seed_from_u64(9)).unwrap();
    let burn = BurnDdpg::new(&config, DeviceKind::Flex, &mut ChaCha8Rng::seed_from_u64(9)).unwrap();
    // Same seed, same draws: identical weights.
    assert_eq!(
        burn.actor.head.to_fast(&config.actor_mlp()).unwrap().params,
        fast.actor.params
    );
    assert_eq!(
        burn.critic.head.to_fast(&config.critic_mlp()).unwrap().params,
        fast.critic.params
    );
    // Push actions near and beyond the bounds so that inverting gradients matter.
    let mut batch = sample_batch(&config, 1);
    batch
        .a
        .iter_mut()
        .enumerate()
        .for_each(|(i, a)| *a *= 1.0 + (i % 3) as f32 * 0.4);
    let g_fast = fast.gradients(&batch).unwrap();
    let g_burn = burn.head_gradients(&batch);
    assert!((g_fast.critic_loss - g_burn.critic_loss).abs() <= 1e-5 * g_burn.critic_loss.abs().max(1.0));
    let (ec, ea) = (
        rel_err(&g_fast.critic, &g_burn.critic),
        rel_err(&g_fast.actor, &g_burn.actor),
    );
    eprintln!("relative gradient error: critic {ec:e}, actor {ea:e}");
    assert!(ec < 1e-4, "critic gradients differ: relative error {ec}");
    assert!(ea < 1e-4, "actor gradients differ: relative error {ea}");
    assert!(g_fast.actor.iter().any(|&g| g != 0.0) && g_fast.critic.iter().any(|&g| g != 0.0));
}

#[test]
fn fast_and_burn_updates_stay_together() {
    let config = DdpgConfig {
        tau: 0.05,
        ..paper_config()
    };
    let mut fast = MlpDdpg::new(&config, &mut ChaCha8Rng::seed_from_u64(2)).unwrap();
    let mut burn = BurnDdpg::new(&config, DeviceKind::Flex, &mut ChaCha8Rng::seed_from_u64(2)).unwrap();
    let before = fast.actor.params.clone();
    for k in 0..3 {
        let batch = sample_batch(&config, 10 + k);
        fast.update_with_batch(&batch).unwrap();
        burn.update_with_batch(&batch);
    }
    for (name, f, b, init) in [
        (
            "actor",
            &fast.actor.params,
            burn.actor.head.to_fast(&config.actor_mlp()).unwrap().params,
            &before,
        ),
        (
            "critic",
            &fast.critic.params,
            burn.critic.head.to_fast(&config.critic_mlp()).unwrap().params,
            &before,
        ),
        (
            "actor_target",
            &fast.actor_target.params,
            burn.actor_target.head.to_fast(&config.actor_mlp()).unwrap().params,
            &before,
        ),
    ] {
        let max_diff = f.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(0.0f32, f32::max);
        eprintln!("{name}: max |fast - burn| = {max_diff:e}");
        // Three Adam steps move a weight by up to ~3 lr; the two paths must agree far closer.
        assert!(max_diff < 1e-5, "{name} parameters diverge: {max_diff}");
        let _ = init;
    }
    assert_ne!(fast.actor.params, before);
}

#[test]
fn conv_ddpg_updates_and_acts() {
    let encoder = ConvEncoderConfig {
        height: 16,
        width: 16,
        conv_channels: vec![4, 8],
        kernels: vec![3, 3],
        strides: vec![2, 2],
        features: 16,
        ..ConvEncoderConfig::default()
    };
    let config = DdpgConfig {
        obs_dim: 2 * 16 * 16 + 3, // both images and a small vector
        action_dim: 3,
        actor_hidden: vec![32],
        critic_hidden: vec![32],
        batch_size: 8,
        replay_capacity: 100,
        action_bounds: within_reach_learn::ActionBounds::uniform(3, -1.0, 1.0),
        encoder: Some(encoder),
        ..DdpgConfig::default()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut agent = BurnDdpg::new(&config, DeviceKind::Flex, &mut rng).unwrap();
    let replay = filled_replay(&config, 50, &mut rng).unwrap();
    let mut a = vec![0.0; 3];
    let obs = vec![0.5; config.obs_dim];
    agent.act(&obs, &mut a).unwrap();
    let target_before = agent.actor_target.head.to_fast(&config.actor_mlp()).unwrap().params;
    let mut losses = Vec::new();
    for _ in 0..5 {
        losses.push(agent.update(&replay, &mut rng).unwrap().critic_loss);
    }
    assert!(losses.iter().all(|l| l.is_finite()), "{losses:?}");
    let mut a2 = vec![0.0; 3];
    agent.act(&obs, &mut a2).unwrap();
    assert_ne!(a, a2, "the actor did not change");
    assert_ne!(
        agent.actor_target.head.to_fast(&config.actor_mlp()).unwrap().params,
        target_before
    );
    assert_eq!(agent.updates(), 5);
}

#[test]
fn two_threads_match_one_thread_and_are_deterministic() {
    let one = paper_config();
    let two = DdpgConfig {
        threads: 2,
        ..paper_config()
    };
    let batch = sample_batch(&one, 4);
    let mut a = MlpDdpg::new(&one, &mut ChaCha8Rng::seed_from_u64(6)).unwrap();
    let mut b = MlpDdpg::new(&two, &mut ChaCha8Rng::seed_from_u64(6)).unwrap();
    let (ga, gb) = (a.gradients(&batch).unwrap(), b.gradients(&batch).unwrap());
    assert!(rel_err(&gb.critic, &ga.critic) < 1e-5 && rel_err(&gb.actor, &ga.actor) < 1e-5);
    let mut c = MlpDdpg::new(&two, &mut ChaCha8Rng::seed_from_u64(6)).unwrap();
    for k in 0..3 {
        let batch = sample_batch(&one, 20 + k);
        b.update_with_batch(&batch).unwrap();
        c.update_with_batch(&batch).unwrap();
    }
    assert_eq!(b.actor.params, c.actor.params, "2-thread updates are not deterministic");
    assert_eq!(b.critic_target.params, c.critic_target.params);
}
