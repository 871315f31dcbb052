//! The paper's noise, eq. (11) as printed: stationary moments against the closed form.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use within_reach_learn::{NoiseConfig, PaperNoise};

fn moments(config: NoiseConfig, steps: usize, seed: u64) -> (Vec<f64>, Vec<f64>) {
    let n = config.sigma.len();
    let mut noise = PaperNoise::new(config);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for _ in 0..100 {
        noise.sample(&mut rng); // burn-in
    }
    let (mut s, mut s2) = (vec![0.0f64; n], vec![0.0f64; n]);
    for _ in 0..steps {
        for (i, &j) in noise.sample(&mut rng).iter().enumerate() {
            s[i] += j as f64;
            s2[i] += (j as f64) * (j as f64);
        }
    }
    let mean: Vec<f64> = s.iter().map(|v| v / steps as f64).collect();
    let var = s2.iter().zip(&mean).map(|(v, m)| v / steps as f64 - m * m).collect();
    (mean, var)
}

#[test]
fn stationary_mean_and_variance_match_the_closed_form() {
    // mu != 0 and a slow theta, so that the test can tell the printed form from OU's.
    let config = NoiseConfig {
        theta: 0.3,
        mu: 0.5,
        sigma: vec![0.2, 1.0],
    };
    let steps = 200_000;
    let (mean, var) = moments(config.clone(), steps, 7);
    let noise = PaperNoise::new(config.clone());
    let a = 1.0 - config.theta as f64;
    for i in 0..2 {
        let v_true = noise.stationary_variance(i) as f64;
        assert!((v_true - (config.sigma[i] as f64).powi(2) / (1.0 - a * a)).abs() < 1e-6);
        // AR(1): the sample mean's variance is v / n * (1 + a) / (1 - a); allow 5 standard errors.
        let se_mean = (v_true / steps as f64 * (1.0 + a) / (1.0 - a)).sqrt();
        assert!(
            (mean[i] - 0.5).abs() < 5.0 * se_mean,
            "mean[{i}] = {} vs 0.5 (se {se_mean})",
            mean[i]
        );
        // Sample variance of a Gaussian AR(1): se ~ v * sqrt(2 (1 + a^2) / ((1 - a^2) n)).
        let se_var = v_true * (2.0 * (1.0 + a * a) / ((1.0 - a * a) * steps as f64)).sqrt();
        assert!(
            (var[i] - v_true).abs() < 5.0 * se_var,
            "var[{i}] = {} vs {v_true} (se {se_var})",
            var[i]
        );
    }
}

#[test]
fn paper_values_and_reset() {
    let config = NoiseConfig::default();
    assert_eq!(config.theta, 0.8);
    assert_eq!(config.mu, 0.0);
    assert_eq!(config.sigma, vec![0.01, 0.01, 0.01, 0.01, 0.04, 0.04, 0.04]);
    let mut noise = PaperNoise::new(config);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    noise.sample(&mut rng);
    assert!(noise.j.iter().any(|&j| j != 0.0));
    noise.reset();
    assert!(noise.j.iter().all(|&j| j == 0.0));
    // Same seed, same numbers.
    let mut a = PaperNoise::new(NoiseConfig::default());
    let mut b = PaperNoise::new(NoiseConfig::default());
    let (mut ra, mut rb) = (ChaCha8Rng::seed_from_u64(3), ChaCha8Rng::seed_from_u64(3));
    for _ in 0..10 {
        assert_eq!(a.sample(&mut ra).to_vec(), b.sample(&mut rb).to_vec());
    }
}

#[test]
fn validate_names_the_bad_field() {
    let bad = NoiseConfig {
        theta: 1.5,
        ..NoiseConfig::default()
    };
    assert!(
        bad.validate("noise", 7)
            .unwrap_err()
            .to_string()
            .contains("noise.theta")
    );
    let bad = NoiseConfig::default();
    assert!(
        bad.validate("noise", 3)
            .unwrap_err()
            .to_string()
            .contains("noise.sigma")
    );
    let bad = NoiseConfig {
        sigma: vec![0.1, -0.1],
        ..NoiseConfig::default()
    };
    assert!(
        bad.validate("noise", 2)
            .unwrap_err()
            .to_string()
            .contains("noise.sigma[1]")
    );
}
