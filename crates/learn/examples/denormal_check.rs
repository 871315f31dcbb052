//! Times updates of a trained conv agent (a stage-1 `policy.safetensors`) on random replay rows,
//! with denormals flushed to zero (`ConvDdpg`'s default) and with IEEE arithmetic, one after the
//! other in one run: `denormal_check PATH [iters]` (env `THREADS=2` for the 2-thread mode).
use rand::SeedableRng;
use within_reach_learn::bench::{filled_replay, fixation_ddpg_config, percentiles, time_ms};
use within_reach_learn::{ConvBackend, Ddpg};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = std::path::PathBuf::from(&args[1]);
    let iters: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(40);
    let threads: usize = std::env::var("THREADS").ok().and_then(|s| s.parse().ok()).unwrap_or(1);
    let mut config = fixation_ddpg_config(ConvBackend::Fast);
    config.threads = threads;
    config.replay_capacity = 30_000;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let replay = filled_replay(&config, 500, &mut rng).unwrap();
    for flush in [false, true] {
        let mut agent = match Ddpg::load(&path, &config).unwrap() {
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
