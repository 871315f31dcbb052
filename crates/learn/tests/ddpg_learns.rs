//! DDPG (fast path) learns a small bounded continuous task: a point mass in the plane that must
//! reach a goal with a bounded velocity action.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use within_reach_learn::{ActionBounds, AdamConfig, DdpgConfig, MlpDdpg, NoiseConfig, PaperNoise, ReplayBuffer};

const N_MAX: usize = 40;
const SPEED: f32 = 0.1;
const GOAL_RADIUS: f32 = 0.1;

/// Observation: position and goal, both in [-1, 1]^2.
struct PointMass {
    p: [f32; 2],
    g: [f32; 2],
}

impl PointMass {
    fn reset(rng: &mut impl Rng) -> Self {
        let mut r = || rng.random_range(-0.8f32..0.8);
        Self {
            p: [r(), r()],
            g: [r(), r()],
        }
    }
    fn obs(&self) -> [f32; 4] {
        [self.p[0], self.p[1], self.g[0], self.g[1]]
    }
    fn dist(&self) -> f32 {
        ((self.p[0] - self.g[0]).powi(2) + (self.p[1] - self.g[1]).powi(2)).sqrt()
    }
    /// Action components in [-1, 1] (clamped), times SPEED; returns (reward, success).
    fn step(&mut self, a: &[f32]) -> (f32, bool) {
        for (p, a) in self.p.iter_mut().zip(a) {
            *p = (*p + SPEED * a.clamp(-1.0, 1.0)).clamp(-1.0, 1.0);
        }
        let d = self.dist();
        if d < GOAL_RADIUS {
            (1.0, true)
        } else {
            (-0.1 * d, false)
        }
    }
}

fn config() -> DdpgConfig {
    DdpgConfig {
        obs_dim: 4,
        action_dim: 2,
        actor_hidden: vec![64, 64],
        critic_hidden: vec![64, 64],
        gamma: 0.95,
        tau: 0.01,
        batch_size: 64,
        replay_capacity: 20_000,
        actor_adam: AdamConfig::with_lr(1e-3),
        critic_adam: AdamConfig::with_lr(1e-3),
        action_bounds: ActionBounds::uniform(2, -1.0, 1.0),
        ..DdpgConfig::default()
    }
}

fn success_rate(agent: &mut MlpDdpg, episodes: usize, rng: &mut impl Rng) -> f32 {
    let mut a = [0.0f32; 2];
    let mut wins = 0;
    for _ in 0..episodes {
        let mut env = PointMass::reset(rng);
        for _ in 0..N_MAX {
            agent.act(&env.obs(), &mut a).unwrap();
            if env.step(&a).1 {
                wins += 1;
                break;
            }
        }
    }
    wins as f32 / episodes as f32
}

#[test]
fn learns_to_reach_a_goal_within_the_budget() {
    learns_with(config());
}

fn learns_with(config: DdpgConfig) {
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let mut eval_rng = ChaCha8Rng::seed_from_u64(1000);
    let mut agent = MlpDdpg::new(&config, &mut rng).unwrap();
    let before = success_rate(&mut agent, 100, &mut eval_rng.clone());
    let mut replay = ReplayBuffer::new(config.replay_capacity, 4, 2).unwrap();
    let mut noise = PaperNoise::new(NoiseConfig {
        theta: 0.8,
        mu: 0.0,
        sigma: vec![0.3, 0.3],
    });
    let budget = 8_000; // environment steps, one update per step once the buffer holds a batch
    let (mut steps, mut a) = (0, [0.0f32; 2]);
    while steps < budget {
        let mut env = PointMass::reset(&mut rng);
        noise.reset();
        for t in 0..N_MAX {
            let s = env.obs();
            agent.act(&s, &mut a).unwrap();
            for (ai, j) in a.iter_mut().zip(noise.sample(&mut rng)) {
                *ai = (*ai + j).clamp(-1.0, 1.0);
            }
            let (r, success) = env.step(&a);
            let timeout = !success && t == N_MAX - 1;
            replay.push(&s, &a, r, &env.obs(), success, timeout).unwrap();
            steps += 1;
            if replay.len() >= 1_000 {
                agent.update(&replay, &mut rng).unwrap();
            }
            if success {
                break;
            }
        }
    }
    let after = success_rate(&mut agent, 100, &mut eval_rng);
    eprintln!("success before {before}, after {after}");
    assert!(
        after >= 0.8,
        "success rate {after} below 0.8 after {budget} steps (before: {before})"
    );
}
