//! Searches for an arm configuration out of the cameras' views (the arm's rest pose while the
//! robot learns about objects): random collision-free configurations within the limits, scored
//! by the arm pixels over 40 random head angles (the anomaly localiser's training range), the
//! best refined on 600 others (seed 7). A design aid that uses the simulator's geometry; the
//! learner only ever receives the resulting joint angles. Backs the roles file's `arm.rest` in
//! crates/stages/src/perception.rs; EXPERIMENTS.md, "World: design-time poses and points (q0,
//! the rest pose, the hand point)":
//!
//! `cargo run --release -p within-reach-experiments --example rest_arm_search -- [CONFIGS]`
//!
//! - `CONFIGS` (default 1500): random configurations screened (besides the current the roles file's `arm.rest`).
//!
//! Run time on 2 cores: about 2 min at the default (measured).
use rand::{Rng, SeedableRng};
use rayon::prelude::*;
use within_reach_experiments::Args;
use within_reach_sim::oracle::{Label, oracle};
use within_reach_sim::{Side, SimConfig, World};

fn arm_pixels(world: &World, q: &[f32; 7], heads: &[[f32; 3]]) -> Option<usize> {
    let mut w = world.clone();
    w.place_object(None);
    if w.reset_arm(q).blocked {
        return None;
    }
    let body: Vec<usize> = ["base_link", "torso", "arm_mount", "head", "eye_left", "eye_right"]
        .iter()
        .filter_map(|n| oracle(&w).robot().links.iter().position(|l| l.name == *n))
        .collect();
    let mut n = 0;
    for h in heads {
        w.set_head(h);
        for side in Side::BOTH {
            n += oracle(&w)
                .labels(side)
                .iter()
                .filter(|l| matches!(l, Label::Robot(i) if !body.contains(i)))
                .count();
        }
    }
    Some(n)
}

fn main() {
    let args = Args::parse("usage: rest_arm_search [CONFIGS]", &[]);
    let configs: usize = args.positional_or(0, "CONFIGS", 1500);
    args.finish();
    let world = World::default_robot(SimConfig::default()).expect("robot");
    let rest_arm: [f32; 7] = world
        .roles()
        .posture
        .rest
        .clone()
        .try_into()
        .expect("the built-in robot's 7 arm joints");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let heads = |n: usize, rng: &mut rand_chacha::ChaCha8Rng| -> Vec<[f32; 3]> {
        (0..n)
            .map(|_| {
                [
                    rng.random_range(-1.3..-0.15),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                ]
            })
            .collect()
    };
    let screen = heads(40, &mut rng);
    let check = heads(600, &mut rng);
    let limits = world.arm_limits();
    let mut cands: Vec<[f32; 7]> = (0..configs)
        .map(|_| std::array::from_fn(|i| rng.random_range(limits[i][0]..=limits[i][1])))
        .collect();
    cands.push(rest_arm);
    let mut scored: Vec<(usize, [f32; 7])> = cands
        .par_iter()
        .filter_map(|q| arm_pixels(&world, q, &screen).map(|n| (n, *q)))
        .collect();
    scored.sort_by_key(|s| s.0);
    println!(
        "arm.rest now: {:?} arm pixels over the check views",
        arm_pixels(&world, &rest_arm, &check)
    );
    // local refinement around the best: perturbations scored on the check views
    let (mut best_n, mut best) = (
        arm_pixels(&world, &scored[0].1, &check).unwrap_or(usize::MAX),
        scored[0].1,
    );
    for round in 0..6 {
        let step = 0.3 / (round + 1) as f32;
        let near: Vec<[f32; 7]> = (0..64)
            .map(|_| {
                std::array::from_fn(|i| (best[i] + rng.random_range(-step..step)).clamp(limits[i][0], limits[i][1]))
            })
            .collect();
        if let Some((n, q)) = near
            .par_iter()
            .filter_map(|q| arm_pixels(&world, q, &check).map(|n| (n, *q)))
            .min_by_key(|s| s.0)
            && n < best_n
        {
            best_n = n;
            best = q;
        }
        println!(
            "refine {round}: {best_n} arm pixels over {} views: {:?}",
            2 * check.len(),
            best.map(|v| (v * 100.0).round() / 100.0)
        );
    }
    for (n, q) in scored.iter().take(3) {
        println!(
            "{n:6} screen, {:?} check: {:?}",
            arm_pixels(&world, q, &check),
            q.map(|v| (v * 100.0).round() / 100.0)
        );
    }
}
