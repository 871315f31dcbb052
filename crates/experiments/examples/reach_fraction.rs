//! Measures the share of the table top the palm can be brought to (see `Oracle::palm_reach_map`:
//! random arm configurations within the limits, seed 7; a 4 cm cell counts when the palm pad's
//! centre comes within 10 cm above it), and the share of it at x < 0, with an ASCII map. Backs
//! EXPERIMENTS.md, "World: how much of the table the arm reaches" (25.6%, all of it at x < 0):
//!
//! `cargo run --release -p within-reach-experiments --example reach_fraction -- [SAMPLES]`
//!
//! - `SAMPLES` (default 2000000): arm configurations sampled (EXPERIMENTS.md: 1000000).
//!
//! Run time on 2 cores: 0.5 s for 10^5 samples (measured), so about 5 s for 10^6 and 10 s at the
//! default (estimate).
use rand::SeedableRng;
use within_reach_experiments::Args;
use within_reach_sim::oracle::oracle;
use within_reach_sim::{SimConfig, World};

fn main() {
    let args = Args::parse("usage: reach_fraction [SAMPLES]", &[]);
    let samples: usize = args.positional_or(0, "SAMPLES", 2_000_000);
    args.finish();
    let w = World::default_robot(SimConfig::default()).expect("the shipped robot loads");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let map = oracle(&w).palm_reach_map(samples, 0.10, 0.04, &mut rng);
    println!(
        "samples {samples}: reachable fraction {:.3}, share of it at x < 0: {:.3}",
        map.fraction(),
        map.left_share()
    );
    for iy in (0..map.ny).rev() {
        let row: String = (0..map.nx)
            .map(|ix| if map.cells[iy * map.nx + ix] { '#' } else { '.' })
            .collect();
        println!("{row}");
    }
}
