//! The evaluation's ground-truth reachability over a grid of the table (an 8 cm red box at each
//! cell centre), built twice with independent seeds (1 and 2): the reachable share, the two
//! searches' agreement, an ASCII map. Backs EXPERIMENTS.md, "World: how much of the table the arm
//! reaches" (one search: 32.1% of a 2 cm grid, 99.7% agreement; the union of 5: 32.4%, 99.7%):
//!
//! `cargo run --release -p within-reach-experiments --example gt_grid -- [CELL_M] [--searches N] [--figure STEM]`
//!
//! - `CELL_M` (default 0.02): the grid's cell size in metres.
//! - `--searches N` (default: the evaluation's, 5): independent searches whose union each grid is.
//! - `--figure STEM`: also draws the first grid as `STEM.png` and `STEM.svg` (off by default).
//!
//! Run time on 2 cores: about 39 s at 2 cm (13 s with `--searches 1`), 4 s at 10 cm (measured).
use rand::SeedableRng;
use std::time::Instant;
use within_reach_eval::{GroundTruth, GroundTruthConfig, ReachabilityGrid};
use within_reach_experiments::Args;
use within_reach_sim::scene::{Colour, ObjectKind, ObjectShape};
use within_reach_sim::{SimConfig, World};

fn main() {
    let args = Args::parse("usage: gt_grid [CELL_M] [--searches N] [--figure STEM]", &[]);
    let cell: f32 = args.positional_or(0, "CELL_M", 0.02);
    let config = GroundTruthConfig {
        searches: args.option("searches").unwrap_or(GroundTruthConfig::default().searches),
        ..GroundTruthConfig::default()
    };
    let figure: Option<std::path::PathBuf> = args.option("figure");
    args.finish();
    if config.searches == 0 {
        args.fail("--searches 0: expected at least one search".to_string());
    }
    if !(cell > 0.0 && cell <= 0.8) {
        args.fail(format!("CELL_M {cell}: expected a size in (0, 0.8] m"));
    }
    let world = World::default_robot(SimConfig::default()).expect("the shipped robot");
    let kind = ObjectKind {
        shape: ObjectShape::Box,
        colour: Colour::Red,
    };
    let size = [0.04, 0.04, 0.04];
    let mut grids = Vec::new();
    for seed in [1u64, 2] {
        let t = Instant::now();
        let gt = GroundTruth::build(&world, &config, &mut rand_chacha::ChaCha8Rng::seed_from_u64(seed));
        let built = t.elapsed().as_secs_f64();
        let g = ReachabilityGrid::compute(&gt, &world, kind, size, cell, seed);
        println!(
            "seed {seed}: {} searches, libraries of {} in {built:.1} s, grid {}x{} in {:.1} s, reachable {:.3}",
            gt.searches(),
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
    let Some(out) = figure else { return };
    let g = &grids[0];
    let map = within_reach_eval::plot::HeatMap {
        title: "ground-truth reachability (8 cm box)",
        x_range: (-0.8, 0.8),
        y_range: (0.4, 1.2),
        nx: g.nx,
        ny: g.ny,
        values: g.reachable.iter().map(|&r| if r { 0.8 } else { 0.1 }).collect(),
        regions: vec![within_reach_eval::plot::Region::truth(
            g.reachable.clone(),
            "ground-truth border",
        )],
        polygon: None,
        value_label: "reachable",
    };
    within_reach_eval::plot::write_heat_map(&out, &map).expect("figure written");
    println!("wrote {}", out.with_extension("png").display());
}
