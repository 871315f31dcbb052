//! The perception autoencoder: trained on backgrounds, its error map finds a new object.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use within_reach_learn::burn_nets::{AutoencoderConfig, ConvAutoencoder, DeviceKind};

const S: usize = 32;

/// A smooth textured background: stripes of random phase and a vertical gradient.
fn background(rng: &mut impl Rng) -> Vec<f32> {
    let (phase, freq, tilt) = (
        rng.random_range(0.0..std::f32::consts::TAU),
        rng.random_range(0.08..0.15f32),
        rng.random_range(-0.2..0.2f32),
    );
    let mut img = vec![0.0; S * S];
    for y in 0..S {
        for x in 0..S {
            let v = 0.4
                + 0.15 * ((x as f32 + tilt * y as f32) * freq * std::f32::consts::TAU + phase).sin()
                + 0.2 * y as f32 / S as f32;
            img[y * S + x] = v;
        }
    }
    img
}

fn config() -> AutoencoderConfig {
    AutoencoderConfig {
        height: S,
        width: S,
        conv_channels: vec![8, 16, 8],
        batch_size: 16,
        ..AutoencoderConfig::default()
    }
}

#[test]
fn error_map_centroid_finds_an_unseen_object() {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let n = 256;
    let data: Vec<f32> = (0..n).flat_map(|_| background(&mut rng)).collect();
    let mut ae = ConvAutoencoder::new(&config(), DeviceKind::Flex, &mut rng).unwrap();
    let first = ae.fit(&data, n, 1, &mut rng).unwrap();
    let last = ae.fit(&data, n, 25, &mut rng).unwrap();
    eprintln!("autoencoder mse: first epoch {first}, last {last}");
    assert!(
        last < 0.3 * first,
        "training did not reduce the error: {first} -> {last}"
    );
    let mut misses = Vec::new();
    for _ in 0..6 {
        let mut img = background(&mut rng);
        let (cx, cy) = (rng.random_range(6..S - 6), rng.random_range(6..S - 6));
        for y in cy - 2..cy + 2 {
            for x in cx - 2..cx + 2 {
                img[y * S + x] = 0.95; // a bright 4x4 object, centre (cx - 0.5, cy - 0.5)
            }
        }
        let mut map = vec![0.0; S * S];
        ae.error_map(&img, 1, &mut map).unwrap();
        let mean = map.iter().sum::<f32>() / map.len() as f32;
        let (mut sw, mut sx, mut sy) = (0.0f32, 0.0f32, 0.0f32);
        for y in 0..S {
            for x in 0..S {
                let w = (map[y * S + x] - mean).max(0.0).powi(2);
                sw += w;
                sx += w * x as f32;
                sy += w * y as f32;
            }
        }
        let (ex, ey) = (sx / sw, sy / sw);
        misses.push(((ex - (cx as f32 - 0.5)).powi(2) + (ey - (cy as f32 - 0.5)).powi(2)).sqrt());
    }
    eprintln!("centroid misses (pixels): {misses:?}");
    assert!(
        misses.iter().all(|&m| m < 3.0),
        "the error map does not locate the object: {misses:?}"
    );
}

#[test]
fn save_load_continues_identically() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let data: Vec<f32> = (0..8).flat_map(|_| background(&mut rng)).collect();
    let mut a = ConvAutoencoder::new(&config(), DeviceKind::Flex, &mut rng).unwrap();
    a.train_step(&data, 8).unwrap();
    let dir = std::env::temp_dir().join(format!("wr-learn-ae-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("ae.safetensors");
    a.save(&path).unwrap();
    let mut b = ConvAutoencoder::load(&path, &config(), DeviceKind::Flex).unwrap();
    assert_eq!(
        a.train_step(&data, 8).unwrap().to_bits(),
        b.train_step(&data, 8).unwrap().to_bits()
    );
    let (mut ra, mut rb) = (vec![0.0; 8 * S * S], vec![0.0; 8 * S * S]);
    a.reconstruct(&data, 8, &mut ra).unwrap();
    b.reconstruct(&data, 8, &mut rb).unwrap();
    assert_eq!(ra, rb);
    let other = AutoencoderConfig {
        conv_channels: vec![8, 16, 4],
        ..config()
    };
    assert!(ConvAutoencoder::load(&path, &other, DeviceKind::Flex).is_err());
    std::fs::remove_dir_all(&dir).unwrap();
    assert!(
        AutoencoderConfig { height: 30, ..config() }
            .validate()
            .unwrap_err()
            .to_string()
            .contains("autoencoder.height")
    );
}
