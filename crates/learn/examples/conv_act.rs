//! Times `act` on the conv path (2x64x64, default encoder).
use rand::SeedableRng;
use within_reach_learn::{ConvEncoderConfig, Ddpg, DdpgConfig};
fn main() {
    let config = DdpgConfig {
        obs_dim: 2 * 64 * 64,
        encoder: Some(ConvEncoderConfig::default()),
        batch_size: 32,
        replay_capacity: 100,
        ..DdpgConfig::default()
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let mut agent = Ddpg::new(&config, &mut rng).expect("agent builds");
    let obs = vec![0.5; config.obs_dim];
    let mut a = vec![0.0; 7];
    let mut v = within_reach_learn::bench::time_ms(3, 30, || agent.act(&obs, &mut a).expect("act runs"));
    println!("act median {:.2} ms", within_reach_learn::bench::percentiles(&mut v).0);
}
