//! Replay ring buffer: wrap-around keeps the newest N, sampling is uniform, flags are kept apart.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use within_reach_learn::{Batch, LearnError, ReplayBuffer};

fn push_id(b: &mut ReplayBuffer, id: usize, terminal: bool, timeout: bool) {
    let v = id as f32;
    b.push(&[v, v + 0.5], &[-v], v * 10.0, &[v + 1.0, v + 1.5], terminal, timeout)
        .unwrap();
}

#[test]
fn wrap_around_keeps_the_newest_n() {
    let mut b = ReplayBuffer::new(5, 2, 1).unwrap();
    for id in 0..12 {
        push_id(&mut b, id, false, false);
    }
    assert_eq!(b.len(), 5);
    assert_eq!(b.pushed(), 12);
    let mut ids: Vec<usize> = (0..5).map(|i| b.get(i).0[0] as usize).collect();
    ids.sort();
    assert_eq!(ids, vec![7, 8, 9, 10, 11]);
    // Every field of a row belongs to the same transition.
    for i in 0..5 {
        let (s, a, r, s2, _, _) = b.get(i);
        let v = s[0];
        assert_eq!((s[1], a[0], r, s2[0], s2[1]), (v + 0.5, -v, v * 10.0, v + 1.0, v + 1.5));
    }
}

#[test]
fn sampling_is_uniform_chi_square() {
    let n = 20;
    let mut b = ReplayBuffer::new(n, 2, 1).unwrap();
    for id in 0..n + 7 {
        push_id(&mut b, id, false, false);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut batch = Batch::new(64, 2, 1);
    let mut counts = vec![0u64; n + 7];
    let draws = 2000;
    for _ in 0..draws {
        b.sample_into(&mut rng, &mut batch).unwrap();
        for k in 0..batch.size {
            counts[batch.s[k * 2] as usize] += 1;
        }
    }
    // Overwritten transitions are never drawn.
    assert!(counts[..7].iter().all(|&c| c == 0));
    let total = (draws * batch.size) as f64;
    let expected = total / n as f64;
    let chi2: f64 = counts[7..]
        .iter()
        .map(|&c| (c as f64 - expected).powi(2) / expected)
        .sum();
    // 19 degrees of freedom: the 99.9% quantile is 43.8.
    assert!(chi2 < 43.8, "chi-square {chi2} too large for uniform sampling");
    // And not suspiciously perfect either (0.1% quantile 5.4).
    assert!(chi2 > 5.4, "chi-square {chi2} too small");
}

#[test]
fn terminal_and_timeout_are_stored_apart() {
    let mut b = ReplayBuffer::new(3, 2, 1).unwrap();
    push_id(&mut b, 0, true, false);
    push_id(&mut b, 1, false, true);
    push_id(&mut b, 2, false, false);
    assert_eq!((b.get(0).4, b.get(0).5), (true, false));
    assert_eq!((b.get(1).4, b.get(1).5), (false, true));
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut batch = Batch::new(50, 2, 1);
    b.sample_into(&mut rng, &mut batch).unwrap();
    for k in 0..batch.size {
        let id = batch.s[2 * k] as usize;
        // Only success is terminal; the time-out still bootstraps.
        assert_eq!(batch.bootstrap[k], if id == 0 { 0.0 } else { 1.0 });
    }
}

#[test]
fn errors_instead_of_panics() {
    let mut b = ReplayBuffer::new(3, 2, 1).unwrap();
    assert!(matches!(
        b.push(&[0.0], &[0.0], 0.0, &[0.0, 0.0], false, false),
        Err(LearnError::Shape { .. })
    ));
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut batch = Batch::new(2, 2, 1);
    assert!(matches!(
        b.sample_into(&mut rng, &mut batch),
        Err(LearnError::NotEnoughTransitions { .. })
    ));
    assert!(ReplayBuffer::new(0, 2, 1).is_err());
}

#[test]
fn save_load_round_trip_and_truncation() {
    let dir = std::env::temp_dir().join(format!("wr-learn-replay-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut b = ReplayBuffer::new(4, 2, 1).unwrap();
    for id in 0..6 {
        push_id(&mut b, id, id % 2 == 0, id % 3 == 0);
    }
    let path = dir.join("replay.safetensors");
    b.save(&path).unwrap();
    assert_eq!(ReplayBuffer::load(&path).unwrap(), b);
    let bytes = std::fs::read(&path).unwrap();
    std::fs::write(&path, &bytes[..bytes.len() - 9]).unwrap();
    let err = ReplayBuffer::load(&path).unwrap_err();
    assert!(matches!(err, LearnError::Safetensors { .. }), "{err}");
    assert!(err.to_string().contains("replay.safetensors"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn pixels_are_stored_as_bytes_and_come_back_exactly_for_grey_levels() {
    let mut b = ReplayBuffer::with_pixels(4, 6, 1, 4).unwrap();
    let s = [0.0, 1.0, 128.0 / 255.0, 0.3, -7.5, 2.25];
    let s2 = [1.0, 0.0, 2.0, -1.0, 0.5, 0.25];
    b.push(&s, &[0.1], 1.0, &s2, false, true).unwrap();
    let (gs, _, _, gs2, _, timeout) = b.get(0);
    assert_eq!(&gs[..3], &s[..3]); // exact grey levels
    assert!((gs[3] - 0.3).abs() <= 0.5 / 255.0); // quantised to 1/255
    assert_eq!(&gs[4..], &s[4..]); // the vector part stays f32
    assert_eq!(gs2, vec![1.0, 0.0, 1.0, 0.0, 0.5, 0.25]); // clamped to [0, 1]
    assert!(timeout);
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut batch = Batch::new(1, 6, 1);
    b.sample_into(&mut rng, &mut batch).unwrap();
    assert_eq!(&batch.s[..6], &gs[..]);
    let dir = std::env::temp_dir().join(format!("wr-learn-replay-px-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("replay.safetensors");
    b.save(&path).unwrap();
    assert_eq!(ReplayBuffer::load(&path).unwrap(), b);
    std::fs::remove_dir_all(&dir).unwrap();
    assert!(ReplayBuffer::with_pixels(4, 3, 1, 4).is_err());
}
