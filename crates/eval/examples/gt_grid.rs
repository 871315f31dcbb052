//! Ground-truth reachability over a grid, twice with different seeds:
//! `cargo run --release -p within-reach-eval --example gt_grid -- [cell_m]`
use rand::SeedableRng;
use std::time::Instant;
use within_reach_eval::{GroundTruth, GroundTruthConfig, ReachabilityGrid};
use within_reach_sim::scene::{Colour, ObjectKind, ObjectShape};
use within_reach_sim::{SimConfig, World};

fn main() {
    let cell: f32 = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(0.02);
    let world = World::default_robot(SimConfig::default()).expect("the shipped robot");
    let kind = ObjectKind {
        shape: ObjectShape::Box,
        colour: Colour::Red,
    };
    let size = [0.04, 0.04, 0.04];
    let mut grids = Vec::new();
    for seed in [1u64, 2] {
        let t = Instant::now();
        let gt = GroundTruth::build(
            &world,
            &GroundTruthConfig::default(),
            &mut rand_chacha::ChaCha8Rng::seed_from_u64(seed),
        );
        let built = t.elapsed().as_secs_f64();
        let g = ReachabilityGrid::compute(&gt, &world, kind, size, cell, seed);
        println!(
            "seed {seed}: library {} in {built:.1} s, grid {}x{} in {:.1} s, reachable {:.3}",
            gt.library_size(),
            g.nx,
            g.ny,
            t.elapsed().as_secs_f64() - built,
            g.fraction()
        );
        grids.push(g);
    }
    println!("agreement {:.4}", grids[0].agreement(&grids[1]));
    print!("{}", grids[0].ascii());
    let g = &grids[0];
    let map = within_reach_eval::plot::HeatMap {
        title: "ground-truth reachability (8 cm box)",
        x_range: (-0.8, 0.8),
        y_range: (0.4, 1.2),
        nx: g.nx,
        ny: g.ny,
        values: g.reachable.iter().map(|&r| if r { 0.8 } else { 0.1 }).collect(),
        region: Some(g.reachable.clone()),
        polygon: None,
        value_label: "reachable",
    };
    let out = std::env::temp_dir().join("ground_truth");
    within_reach_eval::plot::write_heat_map(&out, &map).expect("figure written");
    println!("wrote {}", out.with_extension("png").display());
}
