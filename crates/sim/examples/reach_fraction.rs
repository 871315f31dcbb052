//! Measures the share of the table top the palm can be brought to (see `Oracle::palm_reach_map`).
//! `cargo run --release -p within-reach-sim --example reach_fraction -- [samples]`
use rand::SeedableRng;
use within_reach_sim::oracle::oracle;
use within_reach_sim::{SimConfig, World};

fn main() {
    let samples: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(2_000_000);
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
