//! Times the fixation stages' conv DDPG update on both paths (`bench::fixation_ddpg_update_ms`),
//! in one run so that the two can be compared as a ratio: `cargo run --release -p
//! within-reach-learn --example fixation_update [iters]`. Also a loop for profilers:
//! `fixation_update fast-only N`.
use within_reach_learn::ConvBackend;
use within_reach_learn::bench::{BenchOptions, fixation_ddpg_update_ms};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let fast_only = args.get(1).is_some_and(|a| a == "fast-only");
    let iters: usize = args.last().and_then(|s| s.parse().ok()).unwrap_or(30);
    let opts = BenchOptions {
        conv_iters: iters,
        ..Default::default()
    };
    let fast = fixation_ddpg_update_ms(ConvBackend::Fast, 1, &opts).expect("bench runs");
    println!("fast conv path, 1 thread:  {fast:.2} ms per update");
    if !fast_only {
        let two = fixation_ddpg_update_ms(ConvBackend::Fast, 2, &opts).expect("bench runs");
        println!("fast conv path, 2 threads: {two:.2} ms per update ({:.2}x)", fast / two);
        let burn = fixation_ddpg_update_ms(ConvBackend::Burn, 1, &opts).expect("bench runs");
        println!(
            "burn:                      {burn:.2} ms per update ({:.2}x the 1-thread time)",
            burn / fast
        );
    }
}
