//! A quick stage-1 experiment: localiser, fixation DDPG, oracle evaluation.
//! `cargo run --release -p within-reach-stages --example fixation_try -- [episodes]`
use rand::SeedableRng;
use std::time::Instant;
use within_reach_sim::oracle::{Label, oracle};
use within_reach_sim::{ObjectSet, Side, SimConfig, World};
use within_reach_stages::fixation::{FixationConfig, run_policy_episode, train};
use within_reach_stages::perception::{AnomalyConfig, AnomalyLocaliser};
use within_reach_stages::tasks::HeadTask;

fn mask_error(w: &World) -> f32 {
    let mut worst: f32 = 0.0;
    for side in Side::BOTH {
        let labels = oracle(w).labels(side);
        let (mut k, mut su, mut sv) = (0.0f32, 0.0f32, 0.0f32);
        for (idx, l) in labels.iter().enumerate() {
            if *l == Label::Object {
                k += 1.0;
                su += (idx % 64) as f32 + 0.5;
                sv += (idx / 64) as f32 + 0.5;
            }
        }
        let e = if k < 1.0 {
            99.0
        } else {
            ((su / k - 32.0).powi(2) + (sv / k - 32.0).powi(2)).sqrt()
        };
        worst = worst.max(e);
    }
    worst
}

fn main() {
    let episodes = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(600);
    let world = World::default_robot(SimConfig::default()).expect("robot");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mut cfg = FixationConfig {
        episodes,
        ..Default::default()
    };
    cfg.anomaly = AnomalyConfig {
        background_views: 2000,
        epochs: 6,
        ..Default::default()
    };
    // quick experiments: SUCCESS_PX, SIGMA (noise per head joint), ACTOR_LR
    let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<f32>().ok());
    if let Some(v) = env("SUCCESS_PX") {
        cfg.success_px = v;
    }
    if let Some(v) = env("SIGMA") {
        cfg.noise.sigma = vec![v; 3];
    }
    if let Some(v) = env("ACTOR_LR") {
        cfg.ddpg.actor_adam.lr = v;
    }
    println!(
        "success_px {} sigma {:?} actor lr {}",
        cfg.success_px, cfg.noise.sigma, cfg.ddpg.actor_adam.lr
    );
    let t = Instant::now();
    let (mut loc, mse) = AnomalyLocaliser::train(&world, &cfg.anomaly, &mut rng).expect("localiser");
    println!("localiser: mse {mse:.5} in {:.1} s", t.elapsed().as_secs_f64());
    let (mut succ, mut steps) = (0usize, 0usize);
    let mut policy = train(&world, &cfg, &mut loc, &mut rng, |m| {
        succ += m.perceived_success as usize;
        steps += m.steps;
        if (m.episode + 1) % 50 == 0 {
            println!(
                "ep {:5} perceived success {:.2} mean steps {:.1} q {:.3} loss {:.4} t {:.0} s",
                m.episode + 1,
                succ as f32 / 50.0,
                steps as f32 / 50.0,
                m.mean_q,
                m.critic_loss,
                m.wall_s
            );
            succ = 0;
            steps = 0;
        }
    })
    .expect("trains");
    for set in [ObjectSet::Seen, ObjectSet::Unseen] {
        let mut task = HeadTask::new(world.clone(), cfg.task.clone());
        task.config.object_set = set;
        task.world.reset_arm(&within_reach_stages::perception::REST_ARM);
        let mut errs = Vec::new();
        let mut erng = rand_chacha::ChaCha8Rng::seed_from_u64(1000);
        for _ in 0..100 {
            run_policy_episode(&cfg, &mut task, &mut policy, &mut loc, &mut erng);
            errs.push(mask_error(&task.world));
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
        let ok = errs.iter().filter(|&&e| e <= 2.0).count();
        println!(
            "{set:?}: success {ok}/100, median {:.2} px, p90 {:.2} px",
            errs[50], errs[90]
        );
    }
}
