//! Runs conv DDPG updates (2x64x64, batch 32) in a loop, for profilers.
fn main() {
    let n: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(10);
    let opts = within_reach_learn::bench::BenchOptions {
        conv_iters: 3 * n,
        warmup: 1,
        ..Default::default()
    };
    let ms = within_reach_learn::bench::conv_ddpg_update_ms(&opts).expect("bench runs");
    println!("{ms:.1} ms per conv DDPG update");
}
