//! Design-time check of f_eta's fit spread: fits `K` nets on a stage-2 directory's own pairs from
//! different initialisations, and measures each, their mean, and one net distilled from their
//! mean against the oracle's fixation angles of the hand on held-out poses of the arm domain;
//! first the pairs' own labels against the oracle (their noise and bias) and the same net fitted
//! on the same poses with the oracle's labels. Backs EXPERIMENTS.md, "Stage 2: fitting f_eta
//! (epochs, restarts, ensembles, standardisation, the network)" (no ensemble) and "Stage 2:
//! f_eta's error floor (what separates it from perfect labels)":
//!
//! `cargo run --release -p within-reach-experiments --example feta_ensemble -- STAGE2_DIR [K] [POSES] [--syn N] [--depochs N]`
//!
//! - `STAGE2_DIR`: a stage-2 directory (`RUN/hand_eye`).
//! - `K` (default 5): nets fitted.
//! - `POSES` (default 1000): held-out poses (seed 1000003, as `eval hand-eye` draws them).
//! - `--syn N` (default 3000): poses drawn from the domain and labelled by the mean, for the
//!   distilled net; `--depochs N` (default 1000): its training epochs.
//!
//! Run time on 2 cores (estimate): under a minute at the defaults (K + 1 fits of 8000 epochs on
//! a few hundred pairs, and the distillation).
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::PathBuf;
use within_reach_eval::hand_eye::{angle_error_deg, hand_point, labelled_pose};
use within_reach_experiments::Args;
use within_reach_learn::Regressor;
use within_reach_sim::oracle::oracle;
/// The built-in robot's arm joints (this experiment is about its f_eta).
const ARM_DOF: usize = 7;
use within_reach_sim::{SimConfig, World};
use within_reach_stages::hand_eye::{fit_f_eta, predict};
use within_reach_stages::run_dir::load_hand_eye;

fn median(mut v: Vec<f32>) -> f32 {
    v.sort_by(f32::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let args = Args::parse(
        "usage: feta_ensemble STAGE2_DIR [K] [POSES] [--syn N] [--depochs N]",
        &[],
    );
    let dir: PathBuf = args.required(0, "STAGE2_DIR");
    let k: usize = args.positional_or(1, "K", 5);
    let poses: usize = args.positional_or(2, "POSES", 1000);
    let n_syn: usize = args.option_or("syn", 3000);
    let epochs: usize = args.option_or("depochs", 1000);
    args.finish();
    if k == 0 || poses == 0 || n_syn == 0 {
        args.fail("K, POSES and --syn must be positive");
    }
    let dir = dir.as_path();
    let world = World::default_robot(SimConfig::default()).unwrap();
    let art = load_hand_eye(dir, &world).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    let cfg = art.run.hand_eye.clone();
    let domain = cfg.domain(&world);
    // held-out labelled poses (oracle), as `eval hand-eye` draws them
    let mut rng = ChaCha8Rng::seed_from_u64(1_000_003);
    let mut w = world.clone();
    w.place_object(None);
    let mut test = Vec::new();
    while test.len() < poses {
        let q: [f32; ARM_DOF] = std::array::from_fn(|i| rng.random_range(domain[i][0]..=domain[i][1]));
        if let Some((a, _palm)) = labelled_pose(&mut w, &q, &cfg.finger) {
            test.push((q, a));
        }
    }
    // the pairs' own labels against the oracle: their noise and bias
    let mut lab = Vec::new();
    let mut bias = [0.0f32; 3];
    for p in &art.pairs {
        w.reset_arm(&p.q_robot);
        if let Some(a) = oracle(&w).fixation_angles(hand_point(&w, &cfg.finger)) {
            lab.push(angle_error_deg(&p.q_cam, &a));
            for j in 0..3 {
                bias[j] += (p.q_cam[j] - a[j]).to_degrees();
            }
        }
    }
    let n_lab = lab.len();
    bias.iter_mut().for_each(|b| *b /= n_lab.max(1) as f32);
    let mut sorted = lab.clone();
    sorted.sort_by(f32::total_cmp);
    println!(
        "labels: {n_lab} pairs, error median {:.3} deg, p90 {:.3} deg, mean offset (tilt, pan_l, pan_r) {:.3?} deg",
        sorted[n_lab / 2],
        sorted[n_lab * 9 / 10],
        bias
    );
    // the same net fitted on the same arm poses with the oracle's labels
    {
        let mut oracle_pairs = art.pairs.clone();
        for p in oracle_pairs.iter_mut() {
            w.reset_arm(&p.q_robot);
            if let Some(a) = oracle(&w).fixation_angles(hand_point(&w, &cfg.finger)) {
                p.q_cam = a;
            }
        }
        let mut r = ChaCha8Rng::seed_from_u64(art.run.seed);
        let (mut f, _, _) = fit_f_eta(&cfg, &oracle_pairs, &mut r).unwrap();
        let e = test
            .iter()
            .map(|(q, a)| angle_error_deg(&predict(&mut f, q), a))
            .collect::<Vec<_>>();
        println!("oracle labels on the same poses: oracle median {:.3} deg", median(e));
    }
    let eval = |f: &mut dyn FnMut(&[f32; ARM_DOF]) -> [f32; 3]| {
        median(test.iter().map(|(q, a)| angle_error_deg(&f(q), a)).collect())
    };
    let mut nets: Vec<Regressor> = Vec::new();
    for s in 0..k {
        let mut r = ChaCha8Rng::seed_from_u64(art.run.seed.wrapping_add(s as u64 * 7919));
        let (mut f, mse, hold) = fit_f_eta(&cfg, &art.pairs, &mut r).unwrap();
        let e = eval(&mut |q| predict(&mut f, q));
        println!("fit {s}: train mse {mse:.2e}, held-out rmse {hold:.2} deg, oracle median {e:.3} deg");
        nets.push(f);
    }
    let mut mean = |q: &[f32; ARM_DOF]| {
        let mut m = [0.0f32; 3];
        for f in nets.iter_mut() {
            let p = predict(f, q);
            for j in 0..3 {
                m[j] += p[j] / k as f32;
            }
        }
        m
    };
    println!("mean of {k}: oracle median {:.3} deg", eval(&mut mean));
    // distil the mean into one net: the real pairs plus arm poses drawn from the domain,
    // labelled by the mean
    let mut r = ChaCha8Rng::seed_from_u64(99);
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for _ in 0..n_syn {
        let q: [f32; ARM_DOF] = std::array::from_fn(|i| r.random_range(domain[i][0]..=domain[i][1]));
        x.extend_from_slice(&q);
        y.extend_from_slice(&mean(&q));
    }
    let mut d = Regressor::new(&cfg.f_eta, &mut r).unwrap();
    let mse = d.fit(&x, &y, n_syn, epochs, &mut r).unwrap();
    println!(
        "distilled ({n_syn} poses, {epochs} epochs, mse to the mean {mse:.2e}): oracle median {:.3} deg",
        eval(&mut |q| predict(&mut d, q))
    );
}
