//! Times updates of a trained conv agent (a stage-1 `policy.safetensors`) on random replay rows,
//! with IEEE arithmetic and with denormals flushed to zero (`ConvDdpg`'s default), one after the
//! other in one run. Backs BENCHMARKS.md's denormal figures for the fixation stages (IEEE 36.1 ms
//! against 13.5 ms flushed: `ConvDdpg::flush_denormals` is on by default) and its 1- and 2-thread
//! update times of a trained stage-1 agent:
//!
//! `cargo run --release -p within-reach-experiments --example denormal_check -- POLICY [ITERS] [--threads N]`
//!
//! - `POLICY`: a stage-1 agent, `RUN/fixation/policy.safetensors` (the fast conv path).
//! - `ITERS` (default 40): timed updates each way (after 3 untimed ones).
//! - `--threads N` (default 1): `ddpg.threads` (2: the batch's halves on two threads).
//!
//! The `THREADS=2` of earlier commands is `--threads 2`.
//! Run time on 2 cores (estimate): under 10 s at the default.
use rand::SeedableRng;
use within_reach_experiments::Args;
use within_reach_learn::bench::{filled_replay, fixation_ddpg_config, percentiles, time_ms};
use within_reach_learn::{ConvBackend, Ddpg};

fn main() {
    let args = Args::parse("usage: denormal_check POLICY [ITERS] [--threads N]", &[]);
    let path: std::path::PathBuf = args.required(0, "POLICY");
    let iters: usize = args.positional_or(1, "ITERS", 40);
    let threads: usize = args.option_or("threads", 1);
    args.finish();
    if iters == 0 || !(1..=64).contains(&threads) {
        args.fail("ITERS must be positive, --threads 1 to 64");
    }
    let mut config = fixation_ddpg_config(ConvBackend::Fast);
    config.threads = threads;
    config.replay_capacity = 30_000;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let replay = filled_replay(&config, 500, &mut rng).unwrap();
    for flush in [false, true] {
        let loaded = Ddpg::load(&path, &config).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let mut agent = match loaded {
            Ddpg::Conv(a) => a,
            _ => panic!("{} is not a fast-conv-path agent", path.display()),
        };
        agent.flush_denormals = flush;
        let mut s = time_ms(3, iters, || {
            agent.update(&replay, &mut rng).unwrap();
        });
        let (med, p10, p90) = percentiles(&mut s);
        let label = if flush { "flushed to zero" } else { "IEEE denormals" };
        println!("{label}: {med:.2} ms per update (p10 {p10:.2}, p90 {p90:.2})");
    }
}
