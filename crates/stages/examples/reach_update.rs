//! Times stage 3's DDPG update (quick preset sizes) for a fresh agent and for a trained one (a
//! run's `reach/policy.safetensors`), on random replay rows of the preset's capacity, with and
//! without denormals flushed to zero: `reach_update PATH [iters] [rows]`.
use rand::SeedableRng;
use within_reach_learn::Ddpg;
use within_reach_learn::bench::{filled_replay, percentiles, time_ms};
use within_reach_stages::reach::ReachConfig;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = std::path::PathBuf::from(&args[1]);
    let iters: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(300);
    let rows: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(240_000);
    let config = ReachConfig::preset("quick").expect("quick preset").ddpg;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let replay = filled_replay(&config, rows, &mut rng).unwrap();
    for trained in [false, true] {
        for flush in [false, true] {
            let agent = if trained {
                Ddpg::load(&path, &config).unwrap()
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
