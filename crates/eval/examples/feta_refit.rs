//! Refits f_eta on a stage-2 directory's own pairs with other settings and measures it against
//! the oracle (design-time check of the fit, not of the pairs):
//! `cargo run --release -p within-reach-eval --example feta_refit -- STAGE2_DIR [key=value ...]`
//! (keys of `HandEyeConfig`, e.g. `f_eta_epochs=6000 f_eta.adam.lr=0.003`).
use rand::SeedableRng;
use std::path::Path;
use within_reach_eval::hand_eye::evaluate_hand_eye;
use within_reach_sim::{SimConfig, World};
use within_reach_stages::hand_eye::fit_f_eta;
use within_reach_stages::pipeline::load_hand_eye;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let dir = Path::new(&args[1]);
    let sets: Vec<String> = args.iter().skip(2).cloned().collect();
    let world = World::default_robot(SimConfig::default()).unwrap();
    let mut art = load_hand_eye(dir, &world).unwrap();
    let cfg = within_reach_stages::config::resolve(&art.run.hand_eye, None, &sets).unwrap();
    let seed = std::env::var("SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(art.run.seed);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let (f, mse, holdout) = fit_f_eta(&cfg, &art.pairs, &mut rng).unwrap();
    art.f_eta = f;
    let r = evaluate_hand_eye(&world, &mut art, 1, 1000, 1_000_003);
    println!(
        "{} pairs, {sets:?}: train mse {mse:.2e}, held-out rmse {holdout:.2} deg; oracle: median {:.2} deg, p90 {:.2} deg, outside {:.2} deg",
        art.pairs.len(),
        r.f_eta_median_deg,
        r.f_eta_p90_deg,
        r.f_eta_outside_median_deg
    );
}
