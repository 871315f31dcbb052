//! Refits f_eta on a stage-2 directory's own pairs with other settings and measures it against
//! the oracle (a design-time check of the fit, not of the pairs). Backs EXPERIMENTS.md, "Stage 2:
//! refining each pair's fixation" (the fit's spread over initialisations) and "Stage 2: fitting
//! f_eta (epochs, restarts, ensembles, standardisation, the network)" (8000 epochs, one
//! initialisation):
//!
//! `cargo run --release -p within-reach-experiments --example feta_refit -- STAGE2_DIR [KEY=VALUE ...] [--seed N]`
//!
//! - `STAGE2_DIR`: a stage-2 directory (`RUN/hand_eye`).
//! - `KEY=VALUE`: keys of `HandEyeConfig` as `--set` takes them, e.g. `f_eta_epochs=6000
//!   f_eta.adam.lr=0.003`.
//! - `--seed N` (default: the run's seed): the fit's seed.
//!
//! Run time on 2 cores (estimate): seconds (one fit of 8000 epochs on a few hundred pairs, 1000
//! oracle-labelled poses).
use rand::SeedableRng;
use std::path::PathBuf;
use within_reach_eval::hand_eye::evaluate_hand_eye;
use within_reach_experiments::Args;
use within_reach_sim::{SimConfig, World};
use within_reach_stages::hand_eye::fit_f_eta;
use within_reach_stages::run_dir::load_hand_eye;

fn main() {
    let args = Args::parse("usage: feta_refit STAGE2_DIR [KEY=VALUE ...] [--seed N]", &[]);
    let dir: PathBuf = args.required(0, "STAGE2_DIR");
    let sets: Vec<String> = args.rest(1);
    let seed: Option<u64> = args.option("seed");
    args.finish();
    let dir = dir.as_path();
    let world = World::default_robot(SimConfig::default()).unwrap();
    let mut art = load_hand_eye(dir, &world).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    let cfg = within_reach_stages::config::resolve(&art.run.hand_eye, None, &sets);
    let cfg = cfg.unwrap_or_else(|e| args.fail(e));
    let seed = seed.unwrap_or(art.run.seed);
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
