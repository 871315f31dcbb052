//! The regressor (f_eta) and the classifier (Re_alpha) fit smooth targets.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use within_reach_learn::{AdamConfig, BinaryClassifier, ClassifierConfig, Regressor, RegressorConfig};

#[test]
fn regressor_fits_a_smooth_map_at_the_hand_eye_sizes() {
    // A smooth stand-in for the hand-eye map: 7 joint angles -> 3 camera angles.
    let target = |q: &[f32]| -> [f32; 3] {
        [
            0.5 * (q[0] + 0.5 * q[1]).sin(),
            0.3 * (q[2] - q[3]).cos() + 0.2 * q[4],
            0.4 * (q[5] * q[6]).tanh() - 0.1 * q[0],
        ]
    };
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let n = 2000;
    let x: Vec<f32> = (0..n * 7).map(|_| rng.random_range(-1.0..1.0)).collect();
    let y: Vec<f32> = x.chunks(7).flat_map(target).collect();
    let config = RegressorConfig::default();
    assert_eq!(config.sizes, vec![7, 10, 5, 3]);
    let mut reg = Regressor::new(&config, &mut rng).unwrap();
    let var: f32 = {
        let mean: Vec<f32> = (0..3)
            .map(|j| y.iter().skip(j).step_by(3).sum::<f32>() / n as f32)
            .collect();
        y.iter()
            .enumerate()
            .map(|(i, v)| (v - mean[i % 3]).powi(2))
            .sum::<f32>()
            / y.len() as f32
    };
    let before = reg.mse(&x, &y, n).unwrap();
    reg.fit(&x, &y, n, 150, &mut rng).unwrap();
    // Held-out points.
    let xt: Vec<f32> = (0..500 * 7).map(|_| rng.random_range(-1.0..1.0)).collect();
    let yt: Vec<f32> = xt.chunks(7).flat_map(target).collect();
    let after = reg.mse(&xt, &yt, 500).unwrap();
    eprintln!("regressor mse before {before}, held-out after {after}, target variance {var}");
    assert!(
        after < 0.05 * var,
        "held-out MSE {after} is not below 5% of the variance {var}"
    );
}

#[test]
fn classifier_fits_a_smooth_boundary_at_the_reachability_sizes() {
    // Reachable when inside a disc: a curved border, as for the arm's reach.
    let label = |p: &[f32]| -> f32 {
        if p[0] * p[0] + (p[1] - 0.2).powi(2) + 0.5 * p[2] * p[2] < 0.5 {
            1.0
        } else {
            0.0
        }
    };
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let n = 3000;
    let x: Vec<f32> = (0..n * 3).map(|_| rng.random_range(-1.0..1.0)).collect();
    let t: Vec<f32> = x.chunks(3).map(label).collect();
    let config = ClassifierConfig {
        adam: AdamConfig::with_lr(1e-2),
        ..ClassifierConfig::default()
    };
    assert_eq!(config.sizes, vec![3, 5, 5, 1]);
    let mut clf = BinaryClassifier::new(&config, &mut rng).unwrap();
    clf.fit(&x, &t, n, 200, &mut rng).unwrap();
    let m = 1000;
    let xt: Vec<f32> = (0..m * 3).map(|_| rng.random_range(-1.0..1.0)).collect();
    let mut p = vec![0.0; m];
    clf.predict_proba(&xt, m, &mut p).unwrap();
    let errors = xt
        .chunks(3)
        .zip(&p)
        .filter(|(x, p)| (**p >= 0.5) != (label(x) == 1.0))
        .count();
    let rate = errors as f32 / m as f32;
    eprintln!("classifier held-out error rate {rate}");
    assert!(rate < 0.06, "error rate {rate} too high");
    assert!(p.iter().all(|p| (0.0..=1.0).contains(p)));
}

#[test]
fn save_load_round_trip() {
    let dir = std::env::temp_dir().join(format!("wr-learn-sup-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let config = ClassifierConfig::default();
    let mut a = BinaryClassifier::new(&config, &mut rng).unwrap();
    let x: Vec<f32> = (0..64 * 3).map(|_| rng.random_range(-1.0..1.0)).collect();
    let t: Vec<f32> = x.chunks(3).map(|p| (p[0] > 0.0) as u8 as f32).collect();
    a.train_step(&x, &t, 64).unwrap();
    let path = dir.join("re_alpha.safetensors");
    a.save(&path).unwrap();
    let mut b = BinaryClassifier::load(&path, &config).unwrap();
    assert_eq!(a.train_step(&x, &t, 64).unwrap(), b.train_step(&x, &t, 64).unwrap());
    assert_eq!(a.net().params, b.net().params);
    assert!(Regressor::load(&path, &RegressorConfig::default()).is_err());
    std::fs::remove_dir_all(&dir).unwrap();
}
