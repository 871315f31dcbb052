//! Where a stage-1 training step's time goes: render, localise, observe, act, update (medians of
//! 200 timed repetitions, 100 for the update, at the quick preset's config), with grey and with
//! colour cameras measured in one run. Backs BENCHMARKS.md's stage-1 step figures ("stage 1
//! step, colour cameras": about 12 ms, 0.23 ms of it for colour) and EXPERIMENTS.md, "Stage 1:
//! colour or grey cameras" (colour costs 2% of a step):
//!
//! `cargo run --release -p within-reach-experiments --example fixation_step_cost`
//!
//! No arguments. Run time on 2 cores: about 8 s (measured; two memories recorded).
use std::time::Instant;

use rand::SeedableRng;
use within_reach_experiments::Args;
use within_reach_learn::{Ddpg, ReplayBuffer};
use within_reach_sim::{GreyImage, ObjectSet, SimConfig, World};
use within_reach_stages::config::Preset;
use within_reach_stages::fixation::{FixationConfig, observe};
use within_reach_stages::perception::{AnomalyLocaliser, ObjectLocaliser};

fn median_ms(mut f: impl FnMut(), n: usize) -> f64 {
    let mut t: Vec<f64> = (0..n)
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64() * 1000.0
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[n / 2]
}

fn main() {
    Args::parse("usage: fixation_step_cost", &[]).finish();
    let mut cfg = FixationConfig::preset(Preset::Quick);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mut obs = Vec::new();
    let mut perception = 0.0;
    // the grey cameras and the colour ones (`anomaly.colour`), measured in one run
    for colour in [false, true] {
        cfg.anomaly.colour = colour;
        let mut world = World::default_robot(SimConfig::default()).expect("robot");
        world.reset_arm(&world.roles().posture.rest.clone());
        world.set_colour_cameras(colour);
        let t = Instant::now();
        let (mut loc, _) = AnomalyLocaliser::train(&world, &cfg.anomaly, &mut rng).expect("memory");
        let record = t.elapsed().as_secs_f64();
        world.place_random_object(ObjectSet::Seen, &mut rng);
        world.set_head(&[-0.6, 0.0, 0.0]);
        let (mut l, mut r) = (GreyImage::default(), GreyImage::default());
        let render = median_ms(|| world.render_stereo(&mut l, &mut r), 200);
        let mut p = [None, None];
        let locate = median_ms(|| p = loc.locate(&world, &l, &r), 200);
        let fg = within_reach_stages::perception::Foreground::of(&loc);
        let observe_ms = median_ms(
            || {
                observe(
                    &l,
                    &r,
                    &p,
                    world.head_angles(),
                    cfg.downsample,
                    within_reach_stages::fixation::uses_fovea(&cfg.ddpg),
                    cfg.actor_input,
                    fg.as_ref(),
                    &mut obs,
                )
            },
            200,
        );
        let cameras = if colour { "colour" } else { "grey" };
        println!(
            "{cameras} cameras: record the memory {record:.2} s; per step (median ms): render {render:.2}, localise {locate:.2}, observe {observe_ms:.2}"
        );
        perception = render + locate + observe_ms;
    }
    let mut agent = Ddpg::new(&cfg.ddpg, &mut rng).expect("agent");
    let mut a = [0.0f32; 3];
    let act = median_ms(|| agent.act(&obs, &mut a).expect("act"), 200);
    let mut replay = ReplayBuffer::for_config(&cfg.ddpg).expect("replay");
    for _ in 0..500 {
        replay.push(&obs, &a, -0.1, &obs, false, false).expect("push");
    }
    let update = median_ms(
        || {
            agent.update(&replay, &mut rng).expect("update");
        },
        100,
    );
    let total = perception + act + update;
    println!(
        "per step (median ms): act {act:.2}, update {update:.2}; sum with the colour cameras' perception {total:.1}"
    );
}
