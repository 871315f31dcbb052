//! The critic's TD(0) targets, eq. (2)-(3): from the target nets, bootstrapping on time-outs and
//! not at terminal states; determinism of the whole update; the one interface.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use within_reach_learn::bench::filled_replay;
use within_reach_learn::{ActionBounds, Batch, Ddpg, DdpgConfig, FastMlp, MlpDdpg, ReplayBuffer};

fn config() -> DdpgConfig {
    DdpgConfig {
        obs_dim: 3,
        action_dim: 2,
        actor_hidden: vec![4],
        critic_hidden: vec![4],
        batch_size: 3,
        replay_capacity: 10,
        gamma: 0.9,
        action_bounds: ActionBounds::uniform(2, -1.0, 1.0),
        ..DdpgConfig::default()
    }
}

/// A network whose weights are all zero and whose output bias is `c`: it outputs `c` everywhere.
fn constant(net: &FastMlp, c: f32) -> FastMlp {
    let mut params = vec![0.0; net.params.len()];
    let last = *net.layers().last().unwrap();
    params[last.b_off..].iter_mut().for_each(|b| *b = c);
    FastMlp::from_params(net.config(), params).unwrap()
}

/// The critic's loss is mean (q - y)^2 over the rows' targets `y`, the critic outputting `q`.
fn assert_critic_loss(loss: f32, q: f32, y: &[f32]) {
    let expected = y.iter().map(|y| (q - y).powi(2)).sum::<f32>() / y.len() as f32;
    assert!((loss - expected).abs() < 1e-6, "loss {loss} vs {expected}");
}

#[test]
fn td_targets_come_from_the_target_nets_and_only_success_stops_bootstrapping() {
    let config = config();
    let mut agent = MlpDdpg::new(&config, &mut ChaCha8Rng::seed_from_u64(0)).unwrap();
    let (q_online, q_target) = (0.5f32, 2.0f32);
    agent.critic = constant(&agent.critic, q_online);
    agent.critic_target = constant(&agent.critic_target, q_target);
    // Rows: an ordinary step, a time-out (bootstraps), a success (terminal).
    let mut replay = ReplayBuffer::new(3, 3, 2).unwrap();
    let s = [0.1, 0.2, 0.3];
    replay.push(&s, &[0.0, 0.0], -1.0, &s, false, false).unwrap();
    replay.push(&s, &[0.0, 0.0], -2.0, &s, false, true).unwrap();
    replay.push(&s, &[0.0, 0.0], 1.0, &s, true, false).unwrap();
    let mut batch = Batch::new(3, 3, 2);
    for i in 0..3 {
        let (s, a, r, s2, terminal, _) = replay.get(i);
        batch.s[i * 3..i * 3 + 3].copy_from_slice(&s);
        batch.a[i * 2..i * 2 + 2].copy_from_slice(a);
        batch.r[i] = r;
        batch.s2[i * 3..i * 3 + 3].copy_from_slice(&s2);
        batch.bootstrap[i] = if terminal { 0.0 } else { 1.0 };
    }
    let y = [-1.0 + 0.9 * q_target, -2.0 + 0.9 * q_target, 1.0];
    let g = agent.gradients(&batch).unwrap();
    assert_critic_loss(g.critic_loss, q_online, &y);
    // The critic's output-bias gradient is d/dc mean (c - y)^2 = 2 mean (c - y).
    let db = g.critic.last().unwrap();
    let expected_db = 2.0 * y.iter().map(|y| q_online - y).sum::<f32>() / 3.0;
    assert!((db - expected_db).abs() < 1e-6, "bias gradient {db} vs {expected_db}");
}

/// An n-step row's discount (`gamma^(m-1)`, in the batch's `bootstrap`) multiplies gamma Q'.
#[test]
fn td_targets_bootstrap_with_gamma_times_the_rows_discount() {
    let mut agent = MlpDdpg::new(&config(), &mut ChaCha8Rng::seed_from_u64(0)).unwrap();
    let (q_online, q_target) = (0.5f32, 2.0f32);
    agent.critic = constant(&agent.critic, q_online);
    agent.critic_target = constant(&agent.critic_target, q_target);
    let mut batch = Batch::new(3, 3, 2);
    batch.r.copy_from_slice(&[-1.0, 0.5, 1.0]);
    // a 3-step row of gamma 0.9 (discount 0.81), a one-step row, a terminal one
    batch.bootstrap.copy_from_slice(&[0.81, 1.0, 0.0]);
    let y = [-1.0 + 0.9 * 0.81 * q_target, 0.5 + 0.9 * q_target, 1.0];
    assert_critic_loss(agent.gradients(&batch).unwrap().critic_loss, q_online, &y);
}

#[test]
fn same_seed_same_numbers_bit_for_bit() {
    let config = DdpgConfig::default();
    let run = || {
        let mut rng = ChaCha8Rng::seed_from_u64(77);
        let replay = filled_replay(&config, 1_000, &mut rng).unwrap();
        let mut agent = Ddpg::new(&config, &mut rng).unwrap();
        let stats: Vec<_> = (0..5).map(|_| agent.update(&replay, &mut rng).unwrap()).collect();
        let mut a = vec![0.0; 7];
        agent.act(&[0.3; 18], &mut a).unwrap();
        (stats, a)
    };
    let (s1, a1) = run();
    let (s2, a2) = run();
    assert_eq!(s1, s2);
    assert_eq!(
        a1.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
        a2.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
    );
}

#[test]
fn the_config_chooses_the_path() {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    assert!(matches!(
        Ddpg::new(&DdpgConfig::default(), &mut rng).unwrap(),
        Ddpg::Mlp(_)
    ));
    let conv = DdpgConfig {
        obs_dim: 2 * 64 * 64,
        encoder: Some(Default::default()),
        batch_size: 4,
        replay_capacity: 10,
        ..DdpgConfig::default()
    };
    let mut agent = Ddpg::new(&conv, &mut rng).unwrap();
    assert!(matches!(agent, Ddpg::Burn(_)), "a symmetric conv config runs on burn");
    // asymmetric: the fast conv path, unless burn is asked for
    let asym = DdpgConfig {
        obs_dim: 2 * 64 * 64 + 3,
        asymmetric: true,
        ..conv.clone()
    };
    assert!(matches!(Ddpg::new(&asym, &mut rng).unwrap(), Ddpg::Conv(_)));
    let burn = DdpgConfig {
        conv_backend: within_reach_learn::ConvBackend::Burn,
        ..asym.clone()
    };
    assert!(matches!(Ddpg::new(&burn, &mut rng).unwrap(), Ddpg::Burn(_)));
    let mut a = vec![0.0; 7];
    agent.act(&vec![0.5; 2 * 64 * 64], &mut a).unwrap();
    assert!(a.iter().all(|x| x.is_finite() && x.abs() < 1.0));
    assert!(agent.act(&[0.0; 3], &mut a).is_err());
}
