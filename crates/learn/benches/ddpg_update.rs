//! Criterion benches of the hot path: `cargo bench -p within-reach-learn --bench ddpg_update`.
//! `within-reach bench learn` gives the same figures as medians through `bench::run`, plus the
//! conv step.

use criterion::{Criterion, criterion_group, criterion_main};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use within_reach_learn::bench::filled_replay;
use within_reach_learn::burn_nets::{BurnDdpg, DeviceKind};
use within_reach_learn::{DdpgConfig, MlpDdpg};

fn ddpg(c: &mut Criterion) {
    for threads in [1, 2] {
        let config = DdpgConfig {
            threads,
            ..DdpgConfig::default()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let replay = filled_replay(&config, 10_000, &mut rng).expect("replay fills");
        let mut agent = MlpDdpg::new(&config, &mut rng).expect("agent builds");
        c.bench_function(&format!("fast ddpg update, paper sizes, {threads} thread(s)"), |b| {
            b.iter(|| agent.update(&replay, &mut rng).expect("update runs"))
        });
    }
    let config = DdpgConfig::default();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let replay = filled_replay(&config, 10_000, &mut rng).expect("replay fills");
    let mut agent = BurnDdpg::new(&config, DeviceKind::Flex, &mut rng).expect("agent builds");
    let mut group = c.benchmark_group("burn");
    group.sample_size(20);
    group.bench_function("burn ddpg update, paper sizes", |b| {
        b.iter(|| agent.update(&replay, &mut rng).expect("update runs"))
    });
    group.finish();
}

criterion_group!(benches, ddpg);
criterion_main!(benches);
