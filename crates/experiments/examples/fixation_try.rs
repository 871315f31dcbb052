//! A quick stage-1 experiment in one process: the localiser (a memory of 2000 views), the
//! fixation DDPG of the quick preset trained for EPISODES, then an oracle evaluation on 100
//! placements per object set (seed 1000). Backs EXPERIMENTS.md, "Stage 1: DDPG settings, threads
//! and the seed-to-seed spread" (gamma and the success reward, on the perceived-vector actor) and
//! "Stage 1: the actor's input (raw pixels, foreground maps, the perceived vector)" (the
//! perceived-vector ablation, `-- 1500 --perceived`):
//!
//! `cargo run --release -p within-reach-experiments --example fixation_try -- [EPISODES] [OPTIONS]`
//!
//! - `EPISODES` (default 600): training episodes.
//! - `--success-px PX`, `--success-r R`, `--max-steps N`: the task's `success_px`,
//!   `success_reward` and `task.max_steps`.
//! - `--sigma S`: the exploration noise's sigma on each head joint.
//! - `--gamma G`, `--batch N`, `--actor-lr LR`, `--aux W`: DDPG's `gamma`, `batch_size`,
//!   `actor_adam.lr` and `actor_aux_weight`; `--bottleneck`: `actor_aux_bottleneck`.
//! - `--perceived`: the actor on the perceived vector (offsets and head angles) instead of pixels.
//! - `--oracle`: the reward from the oracle's noiseless projection instead of the localiser.
//! - `--debug`: replays up to five failed evaluation episodes step by step.
//!
//! The environment variables of earlier commands (`SUCCESS_PX=1.0`, `PERCEIVED=1`, ...) are
//! these options (`--success-px 1.0`, `--perceived`, ...).
//! Run time on 2 cores (estimate): about 30 s for `-- 1500 --perceived` (EXPERIMENTS.md), several
//! minutes for 600 episodes on pixels.
use rand::SeedableRng;
use std::time::Instant;
use within_reach_experiments::Args;
use within_reach_sim::oracle::oracle;
use within_reach_sim::{ObjectSet, Side, SimConfig, World};
use within_reach_stages::config::Preset;
use within_reach_stages::fixation::{FixationConfig, run_policy_episode, train};
use within_reach_stages::perception::{AnomalyConfig, AnomalyLocaliser};

/// Worse eye's distance of the object's visible-pixel centroid from the image centre.
fn mask_error(w: &World) -> f32 {
    within_reach_eval::fixation::fixation_error(w).1
}

fn main() {
    let args = Args::parse(
        "usage: fixation_try [EPISODES] [--success-px PX] [--success-r R] [--max-steps N] [--sigma S] [--gamma G] \
[--batch N] [--actor-lr LR] [--aux W] [--bottleneck] [--perceived] [--oracle] [--debug]",
        &["bottleneck", "perceived", "oracle", "debug"],
    );
    let episodes = args.positional_or(0, "EPISODES", 600);
    let success_px: Option<f32> = args.option("success-px");
    let sigma: Option<f32> = args.option("sigma");
    let aux: Option<f32> = args.option("aux");
    let success_reward: Option<f32> = args.option("success-r");
    let gamma: Option<f32> = args.option("gamma");
    let batch: Option<usize> = args.option("batch");
    let max_steps: Option<usize> = args.option("max-steps");
    let actor_lr: Option<f32> = args.option("actor-lr");
    let bottleneck = args.switch("bottleneck");
    let perceived = args.switch("perceived");
    let oracle_reward = args.switch("oracle");
    let debug = args.switch("debug");
    args.finish();
    let world = World::default_robot(SimConfig::default()).expect("robot");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mut cfg = FixationConfig {
        episodes,
        ..FixationConfig::preset(Preset::Quick)
    };
    cfg.anomaly = AnomalyConfig {
        background_views: 2000,
        epochs: 6,
        ..Default::default()
    };
    if let Some(v) = success_px {
        cfg.success_px = v;
    }
    if let Some(v) = sigma {
        cfg.noise.sigma = vec![v; 3];
    }
    if let Some(v) = aux {
        cfg.ddpg.actor_aux_weight = v;
    }
    if let Some(v) = success_reward {
        cfg.success_reward = v;
    }
    if let Some(v) = gamma {
        cfg.ddpg.gamma = v;
    }
    if let Some(v) = batch {
        cfg.ddpg.batch_size = v;
    }
    if let Some(v) = max_steps {
        cfg.task.max_steps = v;
    }
    if let Some(v) = actor_lr {
        cfg.ddpg.actor_adam.lr = v;
    }
    if bottleneck {
        cfg.ddpg.actor_aux_bottleneck = true;
    }
    if perceived {
        cfg = cfg.perceived_actor();
    }
    println!(
        "success_px {} sigma {:?} actor lr {}",
        cfg.success_px, cfg.noise.sigma, cfg.ddpg.actor_adam.lr
    );
    let t = Instant::now();
    let (mut loc, mse) = AnomalyLocaliser::train(&world, &cfg.anomaly, &mut rng).expect("localiser");
    println!("localiser: mse {mse:.5} in {:.1} s", t.elapsed().as_secs_f64());
    let (mut succ, mut steps, mut err) = (0usize, 0usize, 0.0f32);
    let mut oracle_loc = within_reach_eval::fixation::OracleLocaliser;
    let fg = within_reach_stages::perception::Foreground::of(&loc);
    let reward_loc: &mut dyn within_reach_stages::perception::ObjectLocaliser =
        if oracle_reward { &mut oracle_loc } else { &mut loc };
    let mut policy = train(&world, &cfg, reward_loc, fg, &mut rng, None, None, |m| {
        succ += m.perceived_success as usize;
        err += m.perceived_error_px;
        steps += m.steps;
        if (m.episode + 1) % 50 == 0 {
            println!(
                "ep {:5} perceived success {:.2} err {:.1} px mean steps {:.1} q {:.3} loss {:.4} t {:.0} s",
                m.episode + 1,
                succ as f32 / 50.0,
                err / 50.0,
                steps as f32 / 50.0,
                m.mean_q,
                m.critic_loss,
                m.wall_s
            );
            succ = 0;
            steps = 0;
            err = 0.0;
        }
    })
    .expect("trains");
    if debug {
        use within_reach_stages::perception::ObjectLocaliser;
        let mut task = cfg.head_task(&world);
        task.world.reset_arm(&world.roles().posture.rest.clone());
        let mut erng = rand_chacha::ChaCha8Rng::seed_from_u64(1000);
        let mut shown = 0;
        for ep in 0..60 {
            let saved = (task.world.state(), erng.clone());
            let steps =
                within_reach_stages::fixation::run_policy_episode(&cfg, &mut task, &mut policy, &mut loc, &mut erng);
            let (proj, _) = within_reach_eval::fixation::fixation_error(&task.world);
            if proj <= 2.0 || shown >= 5 {
                continue;
            }
            shown += 1;
            println!("failed episode {ep}: {steps} steps, final projection error {proj:.1}");
            // replay it step by step
            task.world.restore(&saved.0).unwrap();
            erng = saved.1;
            let mut p = within_reach_stages::fixation::start_episode(&mut task, &mut loc, &mut erng);
            for t in 0..cfg.task.max_steps {
                let o = oracle(&task.world);
                let c = o.object_centre().unwrap();
                println!(
                    "ep {ep} t {t} head {:?} perceived {:?} oracle {:?} {:?} mask {:.1}",
                    task.world.head_angles(),
                    p,
                    o.project(Side::Left, c),
                    o.project(Side::Right, c),
                    mask_error(&task.world)
                );
                let a = policy.act(&task.left, &task.right, &p, task.world.head_angles());
                task.step(&a);
                p = loc.locate(&task.world, &task.left, &task.right);
            }
        }
    }
    for set in [ObjectSet::Seen, ObjectSet::Unseen] {
        let mut task = cfg.head_task(&world);
        task.config.object_set = set;
        task.world.reset_arm(&world.roles().posture.rest.clone());
        let mut errs = Vec::new();
        let mut erng = rand_chacha::ChaCha8Rng::seed_from_u64(1000);
        let (mut proj, mut perc) = (Vec::new(), Vec::new());
        for _ in 0..100 {
            run_policy_episode(&cfg, &mut task, &mut policy, &mut loc, &mut erng);
            errs.push(mask_error(&task.world));
            proj.push(within_reach_eval::fixation::fixation_error(&task.world).0);
            use within_reach_stages::perception::ObjectLocaliser;
            let p = loc.locate(&task.world, &task.left, &task.right);
            let e = within_reach_stages::fixation::perceived_errors(&p, 64, 64, 99.0);
            perc.push(e[0].max(e[1]));
            if errs.len() <= 5 {
                // where the head ended, against the angles that fixate the object
                let c = oracle(&task.world).object_centre().expect("placed");
                println!(
                    "  head at the end {:?}, fixation angles {:?}",
                    task.world.head_angles(),
                    oracle(&task.world).fixation_angles(c)
                );
            }
        }
        errs.sort_by(f32::total_cmp);
        proj.sort_by(f32::total_cmp);
        perc.sort_by(f32::total_cmp);
        println!(
            "{set:?}: projection success {}/100 median {:.2} p90 {:.2}; perceived (worse eye) <= 1.5 px {}/100, median {:.2} p90 {:.2}",
            proj.iter().filter(|&&e| e <= 2.0).count(),
            proj[50],
            proj[90],
            perc.iter().filter(|&&e| e <= 1.5).count(),
            perc[50],
            perc[90]
        );
        let ok = errs.iter().filter(|&&e| e <= 2.0).count();
        println!(
            "{set:?}: success {ok}/100, median {:.2} px, p90 {:.2} px",
            errs[50], errs[90]
        );
    }
}
