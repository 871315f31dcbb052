//! Times stage 3's DDPG update (the quick preset's sizes) for a fresh agent and for a trained one
//! (a run's `reach/policy.safetensors`), on random replay rows of the preset's capacity, with IEEE
//! arithmetic and with denormals flushed to zero, in one run. Backs BENCHMARKS.md, "Denormals in
//! the MLP path, the second thread on a persistent pool" (a trained agent's update 2.0x slower
//! with IEEE denormals: `MlpDdpg` flushes them, `MlpDdpg::flush_denormals`):
//!
//! `cargo run --release -p within-reach-experiments --example reach_update -- POLICY [ITERS] [ROWS]`
//!
//! - `POLICY`: a stage-3 agent, `RUN/reach/policy.safetensors` of the quick preset.
//! - `ITERS` (default 300): timed updates per case (after 20 untimed ones).
//! - `ROWS` (default 240000): random replay rows.
//!
//! Run time on 2 cores (estimate): under 10 s at the default.
use rand::SeedableRng;
use within_reach_experiments::Args;
use within_reach_learn::Ddpg;
use within_reach_learn::bench::{filled_replay, percentiles, time_ms};
use within_reach_stages::config::Preset;
use within_reach_stages::reach::ReachConfig;

fn main() {
    let args = Args::parse("usage: reach_update POLICY [ITERS] [ROWS]", &[]);
    let path: std::path::PathBuf = args.required(0, "POLICY");
    let iters: usize = args.positional_or(1, "ITERS", 300);
    let rows: usize = args.positional_or(2, "ROWS", 240_000);
    args.finish();
    if iters == 0 || rows == 0 {
        args.fail("ITERS and ROWS must be positive");
    }
    let config = ReachConfig::preset(Preset::Quick).ddpg;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let replay = filled_replay(&config, rows, &mut rng).unwrap();
    for trained in [false, true] {
        for flush in [false, true] {
            let agent = if trained {
                Ddpg::load(&path, &config).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
            } else {
                Ddpg::new(&config, &mut rng).unwrap()
            };
            let Ddpg::Mlp(mut agent) = agent else {
                panic!("{} is not an MLP agent", path.display())
            };
            agent.flush_denormals = flush;
            let mut s = time_ms(20, iters, || {
                agent.update(&replay, &mut rng).unwrap();
            });
            let (med, p10, p90) = percentiles(&mut s);
            println!(
                "{} agent, {}: {med:.3} ms per update (p10 {p10:.3}, p90 {p90:.3})",
                if trained { "trained" } else { "fresh" },
                if flush { "flushed" } else { "IEEE" }
            );
        }
    }
}
