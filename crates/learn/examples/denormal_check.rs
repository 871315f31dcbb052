//! Times updates of a trained conv agent (a stage-1 `policy.safetensors`) on random replay rows,
//! with and without flush-to-zero / denormals-are-zero: `denormal_check PATH [iters]`.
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
    if std::env::var("FTZ").is_ok() {
        #[allow(deprecated)]
        unsafe {
            use std::arch::x86_64::{_mm_getcsr, _mm_setcsr};
            _mm_setcsr(_mm_getcsr() | 0x8040);
        }
    }
    let mut agent = Ddpg::load(&path, &config).unwrap();
    let mut s = time_ms(3, iters, || {
        agent.update(&replay, &mut rng).unwrap();
    });
    println!("{:?} ms (median, p10, p90)", percentiles(&mut s));
}
