//! The burn path with a conv encoder learns a pixel "fixation" toy: the observation is a stereo
//! pair of small images of a blob at the goal's position relative to the camera, the action a
//! bounded velocity of the camera; success is centring the blob.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use within_reach_learn::burn_nets::ConvEncoderConfig;
use within_reach_learn::{ActionBounds, AdamConfig, Ddpg, DdpgConfig, NoiseConfig, PaperNoise, ReplayBuffer};

const SIZE: usize = 12;
const N_MAX: usize = 30;
const SPEED: f32 = 0.15;
const RADIUS: f32 = 0.15;

struct Blob {
    /// Goal position relative to the camera, in [-1, 1]^2.
    d: [f32; 2],
}

impl Blob {
    fn reset(rng: &mut impl Rng) -> Self {
        Self {
            d: [rng.random_range(-0.8..0.8), rng.random_range(-0.8..0.8)],
        }
    }
    /// Two channels (left and right camera, here the same view shifted by one pixel).
    fn obs(&self) -> Vec<f32> {
        let mut img = vec![0.0; 2 * SIZE * SIZE];
        for (c, shift) in [(0, -0.08f32), (1, 0.08)] {
            let (cx, cy) = (self.d[0] + shift, self.d[1]);
            for y in 0..SIZE {
                for x in 0..SIZE {
                    let (px, py) = (
                        -1.0 + 2.0 * (x as f32 + 0.5) / SIZE as f32,
                        -1.0 + 2.0 * (y as f32 + 0.5) / SIZE as f32,
                    );
                    let r2 = (px - cx).powi(2) + (py - cy).powi(2);
                    img[c * SIZE * SIZE + y * SIZE + x] = (-r2 / 0.08).exp();
                }
            }
        }
        img
    }
    fn dist(&self) -> f32 {
        (self.d[0].powi(2) + self.d[1].powi(2)).sqrt()
    }
    fn step(&mut self, a: &[f32]) -> (f32, bool) {
        for (d, a) in self.d.iter_mut().zip(a) {
            *d = (*d - SPEED * a.clamp(-1.0, 1.0)).clamp(-1.0, 1.0);
        }
        let d = self.dist();
        if d < RADIUS { (1.0, true) } else { (-0.1 * d, false) }
    }
}

/// The observation: the images, then (asymmetric mode) the blob's offset for the critic. The
/// actor of an asymmetric agent must not see it: it gets NaN-free zeros at evaluation.
fn observe(env: &Blob, asymmetric: bool, hide_vector: bool) -> Vec<f32> {
    let mut o = env.obs();
    if asymmetric {
        o.extend(if hide_vector { [0.0, 0.0] } else { env.d });
    }
    o
}

fn success_rate(agent: &mut Ddpg, asymmetric: bool, episodes: usize, rng: &mut impl Rng) -> f32 {
    let mut a = [0.0f32; 2];
    let mut wins = 0;
    for _ in 0..episodes {
        let mut env = Blob::reset(rng);
        for _ in 0..N_MAX {
            // the vector is hidden at evaluation: an asymmetric actor acts from pixels alone
            agent.act(&observe(&env, asymmetric, true), &mut a).unwrap();
            if env.step(&a).1 {
                wins += 1;
                break;
            }
        }
    }
    wins as f32 / episodes as f32
}

#[test]
fn conv_ddpg_learns_to_centre_a_blob() {
    learns(false);
}

#[test]
fn asymmetric_conv_ddpg_learns_from_pixels_with_a_vector_critic() {
    learns(true);
}

fn learns(asymmetric: bool) {
    let config = DdpgConfig {
        obs_dim: 2 * SIZE * SIZE + if asymmetric { 2 } else { 0 },
        asymmetric,
        action_dim: 2,
        actor_hidden: vec![64],
        critic_hidden: vec![64],
        gamma: 0.9,
        tau: 0.01,
        batch_size: 32,
        replay_capacity: 10_000,
        actor_adam: AdamConfig::with_lr(1e-3),
        critic_adam: AdamConfig::with_lr(1e-3),
        action_bounds: ActionBounds::uniform(2, -1.0, 1.0),
        encoder: Some(ConvEncoderConfig {
            height: SIZE,
            width: SIZE,
            conv_channels: vec![8, 8],
            kernels: vec![3, 3],
            strides: vec![2, 2],
            features: 32,
            ..ConvEncoderConfig::default()
        }),
        ..DdpgConfig::default()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut eval_rng = ChaCha8Rng::seed_from_u64(99);
    let mut agent = Ddpg::new(&config, &mut rng).unwrap();
    assert!(matches!(agent, Ddpg::Conv(_) | Ddpg::Burn(_)));
    let before = success_rate(&mut agent, asymmetric, 50, &mut eval_rng.clone());
    let mut replay = ReplayBuffer::for_config(&config).unwrap();
    let mut noise = PaperNoise::new(NoiseConfig {
        theta: 0.8,
        mu: 0.0,
        sigma: vec![0.3, 0.3],
    });
    let budget = 2_500;
    let (mut steps, mut a) = (0, [0.0f32; 2]);
    while steps < budget {
        let mut env = Blob::reset(&mut rng);
        noise.reset();
        for t in 0..N_MAX {
            let s = observe(&env, asymmetric, false);
            agent.act(&s, &mut a).unwrap();
            for (ai, j) in a.iter_mut().zip(noise.sample(&mut rng)) {
                *ai = (*ai + j).clamp(-1.0, 1.0);
            }
            let (r, success) = env.step(&a);
            replay
                .push(
                    &s,
                    &a,
                    r,
                    &observe(&env, asymmetric, false),
                    success,
                    !success && t == N_MAX - 1,
                )
                .unwrap();
            steps += 1;
            if replay.len() >= 300 {
                agent.update(&replay, &mut rng).unwrap();
            }
            if success {
                break;
            }
        }
    }
    let after = success_rate(&mut agent, asymmetric, 50, &mut eval_rng);
    eprintln!("conv (asymmetric {asymmetric}) success before {before}, after {after}");
    assert!(
        after >= 0.8,
        "success rate {after} below 0.8 after {budget} steps (before {before})"
    );
}
