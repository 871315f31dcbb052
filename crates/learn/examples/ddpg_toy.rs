//! DDPG on a toy task, end to end with this crate alone: a point on a line must reach a goal with
//! a bounded velocity action. It shows the pieces a training loop needs: a [`DdpgConfig`] for
//! the task's sizes, a [`Ddpg`] agent, a [`ReplayBuffer`] built for the config, the paper's
//! exploration noise ([`PaperNoise`], eq. (11)) added to `act`'s deterministic action, and one
//! update per environment step once the buffer holds enough rows. It prints the greedy policy's
//! mean return before and after training and checks that training got it past a threshold.
//!
//! `cargo run --release -p within-reach-learn --example ddpg_toy -- [--steps N] [--seed S] [--eval N] [--threshold R]`
//!
//! - `--steps N` (default 6000): environment steps of training.
//! - `--seed S` (default 1): the seed of the agent, the noise and the training episodes (the
//!   evaluation always uses the same 200 episodes of seed 1000). The run is deterministic: the
//!   same arguments print the same figures.
//! - `--eval N` (default 200): evaluation episodes.
//! - `--threshold R` (default -3.0): the mean return the trained policy must reach. A policy that
//!   heads straight for the goal gets about -0.9 (less by aiming at the goal region's edge); one
//!   that stands still about -16.
//!
//! The task: position `x` and goal `g` in [-0.8, 0.8], observation `[x, g]`, action `a` in [-1, 1]
//! moving `x` by `0.1 a`; the reward is `-|x - g|` per step, or +1 and the episode's end when
//! `|x - g| < 0.05`; at most 30 steps. Training takes about a second in release.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use within_reach_learn::{ActionBounds, AdamConfig, Ddpg, DdpgConfig, NoiseConfig, PaperNoise, ReplayBuffer};

const MAX_STEPS: usize = 30;
const SPEED: f32 = 0.1;
const GOAL_RADIUS: f32 = 0.05;
/// Rows in the replay buffer before the first update.
const WARM_UP: usize = 500;

/// The toy task's state.
struct PointOnALine {
    x: f32,
    goal: f32,
}

impl PointOnALine {
    fn reset(rng: &mut impl Rng) -> Self {
        Self {
            x: rng.random_range(-0.8..0.8),
            goal: rng.random_range(-0.8..0.8),
        }
    }

    fn obs(&self) -> [f32; 2] {
        [self.x, self.goal]
    }

    /// Applies action `a` (clamped to [-1, 1]); returns (reward, reached).
    fn step(&mut self, a: f32) -> (f32, bool) {
        self.x = (self.x + SPEED * a.clamp(-1.0, 1.0)).clamp(-1.0, 1.0);
        let d = (self.x - self.goal).abs();
        if d < GOAL_RADIUS { (1.0, true) } else { (-d, false) }
    }
}

/// Mean undiscounted return of the greedy policy over `episodes` episodes drawn from `rng`.
fn mean_return(agent: &mut Ddpg, episodes: usize, mut rng: ChaCha8Rng) -> f32 {
    let mut total = 0.0;
    let mut a = [0.0f32];
    for _ in 0..episodes {
        let mut env = PointOnALine::reset(&mut rng);
        for _ in 0..MAX_STEPS {
            agent.act(&env.obs(), &mut a).expect("act on a 2-value observation");
            let (r, done) = env.step(a[0]);
            total += r;
            if done {
                break;
            }
        }
    }
    total / episodes as f32
}

/// `--key value` options, parsed by hand.
struct Options {
    steps: usize,
    seed: u64,
    eval: usize,
    threshold: f32,
}

fn options() -> Options {
    const USAGE: &str = "usage: ddpg_toy [--steps N] [--seed S] [--eval N] [--threshold R]";
    let mut o = Options {
        steps: 6000,
        seed: 1,
        eval: 200,
        threshold: -3.0,
    };
    let mut args = std::env::args().skip(1);
    while let Some(key) = args.next() {
        if key == "--help" || key == "-h" {
            println!("{USAGE}");
            std::process::exit(0);
        }
        let Some(value) = args.next() else {
            eprintln!("{key}: expected a value\n{USAGE}");
            std::process::exit(2);
        };
        let bad = |e: &dyn std::fmt::Display| -> ! {
            eprintln!("{key} {value}: {e}\n{USAGE}");
            std::process::exit(2)
        };
        match key.as_str() {
            "--steps" => o.steps = value.parse().unwrap_or_else(|e| bad(&e)),
            "--seed" => o.seed = value.parse().unwrap_or_else(|e| bad(&e)),
            "--eval" => o.eval = value.parse().unwrap_or_else(|e| bad(&e)),
            "--threshold" => o.threshold = value.parse().unwrap_or_else(|e| bad(&e)),
            _ => bad(&"no such option"),
        }
    }
    if o.eval == 0 {
        eprintln!("--eval 0: expected at least one episode\n{USAGE}");
        std::process::exit(2);
    }
    o
}

fn main() {
    let opts = options();
    // the task's sizes and small networks; everything else as the crate's defaults
    let config = DdpgConfig {
        obs_dim: 2,
        action_dim: 1,
        actor_hidden: vec![32, 32],
        critic_hidden: vec![64, 64],
        gamma: 0.9,
        tau: 0.01,
        batch_size: 64,
        replay_capacity: 20_000,
        actor_adam: AdamConfig::with_lr(1e-3),
        critic_adam: AdamConfig::with_lr(1e-3),
        action_bounds: ActionBounds::uniform(1, -1.0, 1.0),
        ..DdpgConfig::default()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let eval_rng = ChaCha8Rng::seed_from_u64(1000);
    let mut agent = Ddpg::new(&config, &mut rng).expect("a valid config");
    let mut replay = ReplayBuffer::for_config(&config).expect("a valid config");
    let mut noise = PaperNoise::new(NoiseConfig {
        theta: 0.8,
        mu: 0.0,
        sigma: vec![0.3],
    });

    let before = mean_return(&mut agent, opts.eval, eval_rng.clone());
    println!(
        "mean return of the untrained policy over {} episodes: {before:.3}",
        opts.eval
    );

    let t = std::time::Instant::now();
    let (mut steps, mut episodes, mut a) = (0, 0, [0.0f32]);
    while steps < opts.steps {
        let mut env = PointOnALine::reset(&mut rng);
        noise.reset();
        episodes += 1;
        for k in 0..MAX_STEPS {
            let s = env.obs();
            agent.act(&s, &mut a).expect("act");
            // the caller adds the noise and applies the bounds
            a[0] = (a[0] + noise.sample(&mut rng)[0]).clamp(-1.0, 1.0);
            let (r, reached) = env.step(a[0]);
            // reaching the goal ends the episode (terminal: no bootstrap); the step limit is a
            // time-out (bootstrapped)
            let timeout = !reached && k == MAX_STEPS - 1;
            replay.push(&s, &a, r, &env.obs(), reached, timeout).expect("push");
            steps += 1;
            if replay.len() >= WARM_UP {
                agent.update(&replay, &mut rng).expect("update");
            }
            if reached || steps == opts.steps {
                break;
            }
        }
    }
    let after = mean_return(&mut agent, opts.eval, eval_rng);
    println!(
        "mean return after {steps} steps ({episodes} episodes, {} updates, {:.1} s): {after:.3}",
        agent.updates(),
        t.elapsed().as_secs_f64()
    );
    assert!(
        after >= opts.threshold && after > before,
        "the trained policy's mean return {after:.3} is below the threshold {} (untrained: {before:.3})",
        opts.threshold
    );
    println!(
        "ok: the return rose from {before:.3} to {after:.3} (threshold {})",
        opts.threshold
    );
}
