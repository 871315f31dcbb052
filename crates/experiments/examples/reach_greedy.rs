//! Design-time look at a trained stage 3 without exploration noise or learning: runs `N` greedy
//! episodes of the policy of a stage-3 directory (placement and fixation as in training, seen
//! objects), labels each with the ground truth, and prints the greedy reaching performance and
//! what the misses look like (object position and kind, steps, steps where the arm did not move,
//! steps where a finger touched the object, the palm's final distance to the object's centre, the
//! robot's own final gaze error, pi_fix's fixation error: the object centre's distance from the
//! image centre in the worse eye, in pixels, 40 outside an image). The run's own robot (its `robot/` copy) is used. Backs
//! EXPERIMENTS.md, "Stage 3: the policy without noise" and the greedy column of "Stage 3: guarded
//! steps" (`guarded_halvings = 2`):
//!
//! `cargo run --release -p within-reach-experiments --example reach_greedy -- STAGE3_DIR [N] [SEED] [--guard K] [--slide MODE] [--target-actor]`
//!
//! - `STAGE3_DIR`: a stage-3 directory (`RUN/reach`).
//! - `N` (default 300): episodes.
//! - `SEED` (default 77): the placements' seed.
//! - `--guard K`: `guarded_halvings = K` at evaluation instead of the run's own.
//! - `--slide MODE`: `slide = MODE` (`off`, `then_backward`, `stay`) at evaluation instead of the
//!   run's own (EXPERIMENTS.md, "Stage 3: sliding along the contact").
//! - `--target-actor`: the target actor (the Polyak average of the actor, tau per update) acts
//!   instead of the actor (EXPERIMENTS.md, "Stage 3: the policy without noise").
//!
//! EXPERIMENTS.md, "World: the Panda's held-out seeds 101-103, and where its misses are" reads the
//! finger-touch and gaze-error columns, "Fig. 5: the near-left corner of the table" the fixation
//! column.
//!
//! EXPERIMENTS.md's `GUARD=6 reach_greedy -- D/reach 400` is `reach_greedy -- D/reach 400 --guard 6`.
//!
//! The evaluation itself is `within-reach eval reach` ([`evaluate_greedy`]), whose objects come
//! from a stream of their own; the figures of EXPERIMENTS.md dated before 2026-12-24 were
//! measured with placements drawn from the fixation's stream (the commits they cite), so that a
//! changed start search changed the objects (309 reachable of 1000 before the one-eye search,
//! 304 after it).
//! Run time on 2 cores (estimate): 1-2 min for 300 episodes (a ground-truth label each).
use std::path::PathBuf;
use within_reach_eval::reach::evaluate_greedy;
use within_reach_experiments::Args;
use within_reach_learn::ddpg::Ddpg;
use within_reach_stages::reach::Slide;
use within_reach_stages::run_dir::load_reach;
use within_reach_stages::run_robot::world_of;

fn main() {
    let args = Args::parse(
        "usage: reach_greedy STAGE3_DIR [N] [SEED] [--guard K] [--slide MODE] [--target-actor]",
        &["target-actor"],
    );
    let dir: PathBuf = args.required(0, "STAGE3_DIR");
    let n: usize = args.positional_or(1, "N", 300);
    let seed: u64 = args.positional_or(2, "SEED", 77);
    let guard: Option<usize> = args.option("guard");
    let slide: Option<Slide> = args.option("slide");
    let target_actor = args.switch("target-actor");
    args.finish();
    let dir = dir.as_path();
    let world = world_of(dir, None).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    let mut art = load_reach(dir, &world).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    if let Some(k) = guard {
        art.run.reach.guarded_halvings = k;
    }
    if let Some(m) = slide {
        art.run.reach.slide = m;
    }
    if target_actor {
        match &mut art.agent {
            Ddpg::Mlp(a) => a.actor = a.actor_target.clone(),
            _ => panic!("--target-actor: a stage-3 agent on the MLP path was expected"),
        }
    }
    let r = evaluate_greedy(&world, &mut art, n, seed).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    println!("miss: x y kind steps stalled_steps finger_object_steps palm_dist_cm gaze_err_rad fixation_px");
    for e in r.misses() {
        println!(
            "miss: {:.3} {:.3} {:?} {} {} {} {:.1} {:.3} {:.1}",
            e.position[0],
            e.position[1],
            e.kind,
            e.steps,
            e.stalled_steps,
            e.finger_object_steps,
            e.palm_distance_m * 100.0,
            e.gaze_error_rad,
            e.fixation_px
        );
    }
    println!(
        "greedy: {}/{} reachable touched ({:.1}%), median steps {}; {} of {} unreachable touched",
        r.touched_reachable,
        r.reachable,
        100.0 * r.success,
        r.median_steps_touched,
        r.touched_unreachable,
        n - r.reachable
    );
    let misses: Vec<_> = r.misses().collect();
    println!(
        "misses with a finger on the object: {} of {} at some step",
        misses.iter().filter(|e| e.finger_object_steps > 0).count(),
        misses.len()
    );
}
