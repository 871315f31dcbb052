//! How well can f_eta (7 -> 10 -> 5 -> 3, and a 7 -> 64 -> 64 -> 3 net for comparison) fit the
//! oracle's fixation angles of the hand, as a function of the number of pairs and the arm domain
//! (a design-time check, oracle labels, uniform poses around `ARM_CENTRE`, 1000 held-out; seed 3).
//! Backs EXPERIMENTS.md, "Stage 2: fitting f_eta (epochs, restarts, ensembles, standardisation,
//! the network)" (the paper's network kept):
//!
//! `cargo run --release -p within-reach-experiments --example feta_fit -- [PAIRS] [EPOCHS] [HALF_WIDTH]`
//!
//! - `PAIRS` (default 2000): oracle-labelled training poses.
//! - `EPOCHS` (default 200): training epochs of each net (errors printed every quarter).
//! - `HALF_WIDTH` (default 0.35): the domain's half width around `ARM_CENTRE`, radians.
//!
//! Run time on 2 cores: 0.1 s for `-- 500 40 0.5` (measured); seconds at the defaults, under a
//! minute for `-- 1500 3000 0.5` or `-- 336 8000 0.8` (estimate).
use rand::{Rng, SeedableRng};
use within_reach_experiments::Args;
use within_reach_learn::{Regressor, RegressorConfig};
use within_reach_sim::oracle::oracle;
use within_reach_sim::{SimConfig, World};

fn main() {
    let args = Args::parse("usage: feta_fit [PAIRS] [EPOCHS] [HALF_WIDTH]", &[]);
    let n: usize = args.positional_or(0, "PAIRS", 2000);
    let epochs: usize = args.positional_or(1, "EPOCHS", 200);
    let scale: f32 = args.positional_or(2, "HALF_WIDTH", 0.35);
    args.finish();
    if n == 0 || epochs == 0 || scale <= 0.0 {
        args.fail("PAIRS, EPOCHS and HALF_WIDTH must be positive");
    }
    let mut w = World::default_robot(SimConfig::default()).expect("robot");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let lim = w.arm_limits();
    let mid = w.roles().posture.q0.clone();
    let mut sample = |count: usize, rng: &mut rand_chacha::ChaCha8Rng| {
        let (mut x, mut y, mut tries) = (Vec::new(), Vec::new(), 0);
        while x.len() / 7 < count {
            tries += 1;
            let q: [f32; 7] = std::array::from_fn(|i| {
                rng.random_range((mid[i] - scale).max(lim[i][0])..(mid[i] + scale).min(lim[i][1]))
            });
            if w.reset_arm(&q).blocked {
                continue;
            }
            let p = oracle(&w).link_pose("index_medial").unwrap().translation;
            if p.z < 0.03 {
                continue;
            }
            let Some(h) = oracle(&w).fixation_angles(p) else {
                continue;
            };
            if h[0] < -1.1 || h[0] > -0.2 {
                continue;
            }
            x.extend(q);
            y.extend(h);
        }
        println!("kept {count} of {tries}");
        (x, y)
    };
    let (xt, yt) = sample(n, &mut rng);
    let (xv, yv) = sample(1000, &mut rng);
    for hidden in [vec![10, 5], vec![64, 64]] {
        let mut sizes = vec![7];
        sizes.extend(&hidden);
        sizes.push(3);
        let cfg = RegressorConfig {
            sizes,
            batch_size: 32,
            ..RegressorConfig::default()
        };
        let mut f = Regressor::new(&cfg, &mut rng).unwrap();
        let t = std::time::Instant::now();
        for e in 0..epochs {
            f.fit(&xt, &yt, n, 1, &mut rng).unwrap();
            if (e + 1) % (epochs / 4).max(1) == 0 {
                let mut out = vec![0.0; 3000];
                f.predict(&xv, 1000, &mut out).unwrap();
                let mut err: Vec<f32> = (0..1000)
                    .map(|k| {
                        (0..3)
                            .map(|d| (out[3 * k + d] - yv[3 * k + d]).powi(2))
                            .sum::<f32>()
                            .sqrt()
                            .to_degrees()
                    })
                    .collect();
                err.sort_by(f32::total_cmp);
                println!(
                    "{hidden:?} epoch {}: median {:.2} deg, p90 {:.2} deg ({:.1} s)",
                    e + 1,
                    err[500],
                    err[900],
                    t.elapsed().as_secs_f64()
                );
            }
        }
    }
}
