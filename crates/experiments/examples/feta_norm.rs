//! Design-time check: does standardising f_eta's inputs and targets (by the pairs' own mean and
//! spread) help the paper's 7 -> 10 -> 5 -> 3 net? Refits a stage-2 directory's own pairs both
//! ways with the same seeds and measures each on held-out poses of the run's domain, against the
//! oracle's fixation angles of the hand point. Backs EXPERIMENTS.md, "Stage 2: fitting f_eta
//! (epochs, restarts, ensembles, standardisation, the network)" (no standardisation):
//!
//! `cargo run --release -p within-reach-experiments --example feta_norm -- STAGE2_DIR [FITS] [POSES]`
//!
//! - `STAGE2_DIR`: a stage-2 directory (`RUN/hand_eye`).
//! - `FITS` (default 3): fits each way (seeds 1..=FITS).
//! - `POSES` (default 1000): held-out poses (seed 1000003, as `eval hand-eye` draws them).
//!
//! Run time on 2 cores (estimate): under a minute at the defaults (2 x FITS fits of 8000 epochs
//! on a few hundred pairs).
use std::path::PathBuf;

use rand::{Rng, SeedableRng};
use within_reach_eval::hand_eye::{angle_error_deg, labelled_pose};
use within_reach_experiments::Args;
use within_reach_learn::Regressor;
/// The built-in robot's arm joints (this experiment is about its f_eta).
const ARM_DOF: usize = 7;
use within_reach_sim::{SimConfig, World};
use within_reach_stages::hand_eye::{HandEyePair, fit_f_eta, predict};
use within_reach_stages::run_dir::load_hand_eye;

/// Per-column mean and spread of rows of width `d`.
fn stats(v: &[f32], d: usize) -> Vec<(f32, f32)> {
    (0..d)
        .map(|j| {
            let c: Vec<f32> = v.iter().skip(j).step_by(d).copied().collect();
            let m = c.iter().sum::<f32>() / c.len() as f32;
            let s = (c.iter().map(|x| (x - m).powi(2)).sum::<f32>() / c.len() as f32).sqrt();
            (m, s.max(1e-6))
        })
        .collect()
}

fn median(mut v: Vec<f32>) -> f32 {
    v.sort_by(f32::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let args = Args::parse("usage: feta_norm STAGE2_DIR [FITS] [POSES]", &[]);
    let dir: PathBuf = args.required(0, "STAGE2_DIR");
    let fits: u64 = args.positional_or(1, "FITS", 3);
    let poses: usize = args.positional_or(2, "POSES", 1000);
    args.finish();
    if fits == 0 || poses == 0 {
        args.fail("FITS and POSES must be positive");
    }
    let dir = dir.as_path();
    let mut world = World::default_robot(SimConfig::default()).expect("robot");
    let art = load_hand_eye(dir, &world).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    let cfg = art.run.hand_eye.clone();
    world.place_object(None);

    // held-out poses of the run's domain, labelled by the oracle (as `eval hand-eye` draws them)
    let domain = cfg.domain(&world);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1_000_003);
    let mut held: Vec<([f32; ARM_DOF], [f32; 3])> = Vec::new();
    while held.len() < poses {
        let q: [f32; ARM_DOF] = std::array::from_fn(|i| rng.random_range(domain[i][0]..=domain[i][1]));
        if let Some((hand, _)) = labelled_pose(&mut world, &q, &cfg.finger) {
            held.push((q, hand));
        }
    }

    let xs: Vec<f32> = art.pairs.iter().flat_map(|p| p.q_robot.iter().copied()).collect();
    let ys: Vec<f32> = art.pairs.iter().flat_map(|p| p.q_cam).collect();
    let (sx, sy) = (stats(&xs, ARM_DOF), stats(&ys, 3));
    let scaled: Vec<HandEyePair> = art
        .pairs
        .iter()
        .map(|p| HandEyePair {
            q_robot: (0..ARM_DOF).map(|i| (p.q_robot[i] - sx[i].0) / sx[i].1).collect(),
            q_cam: std::array::from_fn(|i| (p.q_cam[i] - sy[i].0) / sy[i].1),
        })
        .collect();
    let eval = |f: &mut Regressor, standardised: bool| -> f32 {
        median(
            held.iter()
                .map(|(q, hand)| {
                    let v = if standardised {
                        let z: [f32; ARM_DOF] = std::array::from_fn(|i| (q[i] - sx[i].0) / sx[i].1);
                        let o = predict(f, &z);
                        std::array::from_fn(|i| o[i] * sy[i].1 + sy[i].0)
                    } else {
                        predict(f, q)
                    };
                    angle_error_deg(&v, hand)
                })
                .collect(),
        )
    };
    let (mut plain, mut standard) = (Vec::new(), Vec::new());
    for seed in 0..fits {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed + 1);
        let (mut f, _, _) = fit_f_eta(&cfg, &art.pairs, &mut rng).expect("fit");
        plain.push(eval(&mut f, false));
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed + 1);
        let (mut g, _, _) = fit_f_eta(&cfg, &scaled, &mut rng).expect("fit");
        standard.push(eval(&mut g, true));
    }
    let show = |v: &[f32]| v.iter().map(|x| format!("{x:.2}")).collect::<Vec<_>>().join(" / ");
    let mean = |v: &[f32]| v.iter().sum::<f32>() / v.len() as f32;
    println!(
        "{}: {} pairs; held-out median (deg) plain {} (mean {:.2}), standardised {} (mean {:.2})",
        dir.display(),
        art.pairs.len(),
        show(&plain),
        mean(&plain),
        show(&standard),
        mean(&standard)
    );
}
