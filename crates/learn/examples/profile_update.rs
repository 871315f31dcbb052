//! Runs fast-path DDPG updates at the paper's sizes in a loop, for profilers:
//! `cargo run --release --example profile_update -- 2000`.
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use within_reach_learn::{DdpgConfig, MlpDdpg, bench::filled_replay};

fn main() {
    let n: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(2000);
    let config = DdpgConfig::default();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let replay = filled_replay(&config, 10_000, &mut rng).expect("replay fills");
    let mut agent = MlpDdpg::new(&config, &mut rng).expect("agent builds");
    let t = std::time::Instant::now();
    for _ in 0..n {
        agent.update(&replay, &mut rng).expect("update runs");
    }
    println!("{:.3} ms per update", t.elapsed().as_secs_f64() * 1e3 / n as f64);
}
