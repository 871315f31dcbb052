//! Speed of stage 3's whole loop (`within-reach bench reach`): Algorithm 1 at a preset's sizes,
//! and its parts timed alone. No ground truth: the robot's own loop only.

use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use within_reach_sim::World;

use within_reach_stages::config::Preset;

use crate::RunError;

/// Speed of stage 3's loop (`within-reach bench reach`): the whole of Algorithm 1 at a preset's
/// sizes, and its parts timed alone.
#[derive(Debug, Clone, Serialize)]
pub struct ReachBench {
    pub preset: Preset,
    /// Threads of the DDPG update (`ddpg.threads`).
    pub threads: usize,
    pub episodes: usize,
    pub steps: usize,
    pub wall_s: f64,
    pub steps_per_s: f64,
    pub episodes_per_s: f64,
    /// Share of the steps that were backward actions (Algorithm 1's "if blocked" branch: no
    /// transition, no update), and DDPG updates per second of the loop.
    pub backward_share: f64,
    pub updates_per_s: f64,
    /// One DDPG update at the preset's batch, alone, milliseconds (median).
    pub update_ms: f64,
    /// One arm step with its contact queries, alone, microseconds (median of batches).
    pub arm_step_us: f64,
    /// One fixation with pi_fix (place, saccade until seen, policy steps), milliseconds (mean).
    pub fixation_ms: f64,
    /// f_eta forward (the shaping's q_cam_virt), microseconds.
    pub f_eta_us: f64,
}

/// Runs `episodes` episodes of Algorithm 1 with `preset`'s networks and batch (the arm's
/// learning is real; pi_fix and f_eta are untrained stand-ins of the right shapes, which costs
/// the same), then times the parts alone.
pub fn bench_reach(
    world: &World,
    preset: Preset,
    episodes: usize,
    threads: Option<usize>,
    seed: u64,
) -> Result<ReachBench, RunError> {
    use rand::Rng;
    use within_reach_learn::{Ddpg, Regressor, ReplayBuffer};
    use within_reach_stages::fixation::{FixationConfig, FixationPolicy};
    use within_reach_stages::hand_eye::{HandEyeConfig, predict};
    use within_reach_stages::perception::{AnomalyConfig, AnomalyLocaliser};
    use within_reach_stages::reach::{Fixator, ReachConfig, train};
    let err = |e: within_reach_learn::LearnError| RunError::from(e);
    let mut cfg = ReachConfig::preset(preset);
    cfg.episodes = episodes;
    if let Some(t) = threads {
        cfg.ddpg.threads = t;
    }
    // the widths of `world`'s arm and hand
    let cfg = cfg.for_body(world).map_err(err)?;
    let (obs, act) = (cfg.ddpg.obs_dim, cfg.ddpg.action_dim);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // pi_fix as the pixel actor of stage 1 (the cost of its forward passes is what matters)
    let fcfg = FixationConfig {
        anomaly: AnomalyConfig {
            memory_step: 0.05,
            ..AnomalyConfig::default()
        },
        ..FixationConfig::default()
    };
    let (mut localiser, _) = AnomalyLocaliser::train(world, &fcfg.anomaly, &mut rng).map_err(err)?;
    let mut policy = FixationPolicy::new(
        Ddpg::new(&fcfg.ddpg, &mut rng).map_err(err)?,
        fcfg.downsample,
        fcfg.actor_input,
        within_reach_stages::perception::Foreground::of(&localiser),
    )
    .map_err(err)?;
    let mut f_eta = Regressor::new(&HandEyeConfig::default().f_eta_for(act), &mut rng).map_err(err)?;
    let mut fixator = Fixator {
        config: &fcfg,
        policy: &mut policy,
        localiser: &mut localiser,
    };
    let start = Instant::now();
    let (mut steps, mut backward) = (0usize, 0usize);
    train(
        world,
        &cfg,
        &mut fixator,
        &mut f_eta,
        &mut rng,
        seed,
        None,
        None,
        None,
        |m| {
            steps += m.steps;
            backward += m.backward;
        },
    )
    .map_err(err)?;
    let wall_s = start.elapsed().as_secs_f64();
    // the parts alone
    let mut agent = Ddpg::new(&cfg.ddpg, &mut rng).map_err(err)?;
    let mut replay = ReplayBuffer::for_config(&cfg.ddpg).map_err(err)?;
    for _ in 0..cfg.ddpg.batch_size.max(1000) {
        let s: Vec<f32> = (0..obs).map(|_| rng.random_range(-1.0..1.0)).collect();
        let s2: Vec<f32> = (0..obs).map(|_| rng.random_range(-1.0..1.0)).collect();
        let a: Vec<f32> = (0..act).map(|_| rng.random_range(-0.05..0.05)).collect();
        let r = rng.random_range(-0.3..0.0);
        replay.push(&s, &a, r, &s2, false, false).map_err(err)?;
    }
    let mut times = Vec::new();
    for i in 0..220 {
        let t = Instant::now();
        agent.update(&replay, &mut rng).map_err(err)?;
        if i >= 20 {
            times.push(t.elapsed().as_secs_f64() * 1e3);
        }
    }
    times.sort_by(f64::total_cmp);
    let update_ms = times[times.len() / 2];
    let mut w = world.clone();
    let q0 = cfg.q0(world);
    w.reset_arm(&q0);
    let mut arm = Vec::new();
    for _ in 0..20 {
        let t = Instant::now();
        for _ in 0..200 {
            let d: Vec<f32> = (0..act).map(|_| rng.random_range(-0.05..0.05)).collect();
            if w.step_arm(&d).blocked {
                w.reset_arm(&q0);
            }
        }
        arm.push(t.elapsed().as_secs_f64() * 1e6 / 200.0);
    }
    arm.sort_by(f64::total_cmp);
    let mut task = fcfg.head_task(world);
    let t = Instant::now();
    let n_fix = 50;
    for _ in 0..n_fix {
        fixator.place_and_fixate(&mut task, within_reach_sim::ObjectSet::Seen, &mut rng);
    }
    let fixation_ms = t.elapsed().as_secs_f64() * 1e3 / n_fix as f64;
    let q = q0;
    let t = Instant::now();
    for _ in 0..2000 {
        std::hint::black_box(predict(&mut f_eta, &q));
    }
    let f_eta_us = t.elapsed().as_secs_f64() * 1e6 / 2000.0;
    Ok(ReachBench {
        preset,
        threads: cfg.ddpg.threads,
        episodes,
        steps,
        wall_s,
        steps_per_s: steps as f64 / wall_s,
        episodes_per_s: episodes as f64 / wall_s,
        backward_share: backward as f64 / steps.max(1) as f64,
        updates_per_s: steps.saturating_sub(backward + cfg.warmup_transitions.max(cfg.ddpg.batch_size)) as f64 / wall_s,
        update_ms,
        arm_step_us: arm[arm.len() / 2],
        fixation_ms,
        f_eta_us,
    })
}
