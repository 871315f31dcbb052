//! n-step rows (`NStepWriter`): against a brute-force reading of the definition over seeded
//! random episodes; n = 1 is the one-step buffer exactly; the discount reaches the sampled batch
//! (and the TD target: `ddpg_targets.rs`).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use within_reach_learn::{Batch, NStepWriter, ReplayBuffer};

/// How an episode ends: on a success, at the time-out, or on a step that pushed nothing.
#[derive(Clone, Copy, Debug, PartialEq)]
enum End {
    Terminal,
    Timeout,
    Finish,
}

/// One random episode: states `s_0..=s_T` (2 values each), actions, rewards, and its end.
struct Episode {
    s: Vec<[f32; 2]>,
    a: Vec<[f32; 1]>,
    r: Vec<f32>,
    end: End,
}

fn episode(rng: &mut ChaCha8Rng, id: usize) -> Episode {
    let len = rng.random_range(1..9);
    let s = (0..=len).map(|t| [id as f32, t as f32]).collect();
    let a = (0..len).map(|_| [rng.random_range(-1.0..1.0)]).collect();
    let r = (0..len).map(|_| rng.random_range(-1.0..1.0)).collect();
    let end = [End::Terminal, End::Timeout, End::Finish][rng.random_range(0..3)];
    Episode { s, a, r, end }
}

fn write(writer: &mut NStepWriter, replay: &mut ReplayBuffer, ep: &Episode) {
    let len = ep.r.len();
    for t in 0..len {
        let last = t + 1 == len;
        let (terminal, timeout) = (last && ep.end == End::Terminal, last && ep.end == End::Timeout);
        writer
            .push(replay, &ep.s[t], &ep.a[t], ep.r[t], &ep.s[t + 1], terminal, timeout)
            .unwrap();
    }
    writer.finish(replay).unwrap();
    assert_eq!(writer.held(), 0, "nothing is held between episodes");
}

#[test]
fn rows_are_the_discounted_sums_of_the_next_n_steps() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for n in 1..=5 {
        let gamma = rng.random_range(0.5f32..1.0);
        let mut writer = NStepWriter::new(n, gamma).unwrap();
        let mut replay = ReplayBuffer::new(1000, 2, 1).unwrap();
        let episodes: Vec<Episode> = (0..40).map(|id| episode(&mut rng, id)).collect();
        let mut expected = Vec::new();
        for ep in &episodes {
            write(&mut writer, &mut replay, ep);
            let len = ep.r.len();
            for t in 0..len {
                // m steps from t: n, or what is left of the episode
                let m = n.min(len - t);
                let ret: f32 = (0..m).map(|k| gamma.powi(k as i32) * ep.r[t + k]).sum();
                let terminal = ep.end == End::Terminal && t + m == len;
                expected.push((ep.s[t], ep.a[t], ret, ep.s[t + m], terminal, gamma.powi(m as i32 - 1)));
            }
        }
        assert_eq!(replay.len(), expected.len(), "n = {n}: one row per step");
        // rows of one episode come out oldest first, so storage order is the episodes' order
        for (i, (s, a, ret, s2, terminal, discount)) in expected.into_iter().enumerate() {
            let (gs, ga, gr, gs2, gterm, _) = replay.get(i);
            assert_eq!((gs.as_slice(), ga), (&s[..], &a[..]), "n = {n}, row {i}");
            assert!((gr - ret).abs() < 1e-5, "n = {n}, row {i}: return {gr} vs {ret}");
            assert_eq!(gs2.as_slice(), &s2[..], "n = {n}, row {i}: s' is s_(t+m)");
            assert_eq!(gterm, terminal, "n = {n}, row {i}: terminal");
            assert!(
                (replay.discount(i) - discount).abs() < 1e-6,
                "n = {n}, row {i}: discount"
            );
        }
    }
}

#[test]
fn one_step_writer_is_the_plain_buffer() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut writer = NStepWriter::new(1, 0.95).unwrap();
    let (mut a, mut b) = (
        ReplayBuffer::new(50, 2, 1).unwrap(),
        ReplayBuffer::new(50, 2, 1).unwrap(),
    );
    for id in 0..20 {
        let ep = episode(&mut rng, id);
        write(&mut writer, &mut a, &ep);
        for t in 0..ep.r.len() {
            let last = t + 1 == ep.r.len();
            b.push(
                &ep.s[t],
                &ep.a[t],
                ep.r[t],
                &ep.s[t + 1],
                last && ep.end == End::Terminal,
                last && ep.end == End::Timeout,
            )
            .unwrap();
        }
    }
    assert_eq!(a, b);
}

#[test]
fn sampled_bootstrap_carries_the_discount_and_survives_a_save() {
    let mut writer = NStepWriter::new(3, 0.5).unwrap();
    let mut replay = ReplayBuffer::new(10, 2, 1).unwrap();
    // four steps then a success: rows of 3, 3, 2 and 1 steps, the last two terminal
    let s: Vec<[f32; 2]> = (0..5).map(|t| [0.0, t as f32]).collect();
    for t in 0..4 {
        writer
            .push(&mut replay, &s[t], &[0.0], 1.0, &s[t + 1], t == 3, false)
            .unwrap();
    }
    let discounts: Vec<f32> = (0..4).map(|i| replay.discount(i)).collect();
    assert_eq!(discounts, vec![0.25, 0.25, 0.5, 1.0]);
    let (mut batch, mut rng) = (Batch::new(4, 2, 1), ChaCha8Rng::seed_from_u64(1));
    let mut seen = [false; 4];
    for _ in 0..16 {
        replay.sample_into(&mut rng, &mut batch).unwrap();
        for k in 0..4 {
            let i = batch.indices[k];
            seen[i] = true;
            let want = if replay.get(i).4 { 0.0 } else { replay.discount(i) };
            assert_eq!(batch.bootstrap[k], want, "row {i}");
        }
    }
    assert_eq!(seen, [true; 4]);
    let dir = std::env::temp_dir().join(format!("wr-learn-nstep-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("replay.safetensors");
    replay.save(&path).unwrap();
    assert_eq!(ReplayBuffer::load(&path).unwrap(), replay);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_settings_are_errors() {
    assert!(NStepWriter::new(0, 0.9).is_err());
    assert!(NStepWriter::new(3, 0.0).is_err());
    assert!(NStepWriter::new(3, 1.5).is_err());
    assert!(NStepWriter::new(3, f32::NAN).is_err());
    let mut replay = ReplayBuffer::new(4, 2, 1).unwrap();
    let err = replay
        .push_discounted(&[0.0, 0.0], &[0.0], 0.0, &[0.0, 0.0], false, false, 1.5)
        .unwrap_err();
    assert!(err.to_string().contains("discount"), "{err}");
    let mut writer = NStepWriter::new(2, 0.9).unwrap();
    assert!(
        writer
            .push(&mut replay, &[0.0], &[0.0], 0.0, &[0.0, 0.0], false, false)
            .is_err()
    );
    assert_eq!(replay.len(), 0);
}

/// A buffer saved before n-step rows existed (no `discount` tensor, as earlier versions wrote it)
/// loads as one-step rows, so that an older run's checkpoint resumes.
#[test]
fn buffers_saved_without_discounts_load_as_one_step_rows() {
    use std::collections::HashMap;
    use within_reach_learn::checkpoint::{TensorOut, save_safetensors};
    let dir = std::env::temp_dir().join(format!("wr-learn-nstep-old-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("replay.safetensors");
    let meta = HashMap::from(
        [
            ("capacity", 4),
            ("pixels", 0),
            ("obs_dim", 2),
            ("act_dim", 1),
            ("len", 2),
            ("next", 2),
            ("pushed", 2),
        ]
        .map(|(k, v)| (k.to_string(), v.to_string())),
    );
    let (s, a, r, s2) = ([0.0, 1.0, 2.0, 3.0], [0.5, -0.5], [-1.0, 1.0], [1.0, 2.0, 3.0, 4.0]);
    let flags = ([0u8, 1], [0u8, 0]);
    save_safetensors(
        &path,
        vec![
            TensorOut::F32("s".into(), vec![2, 2], &s),
            TensorOut::F32("a".into(), vec![2, 1], &a),
            TensorOut::F32("r".into(), vec![2], &r),
            TensorOut::F32("s2".into(), vec![2, 2], &s2),
            TensorOut::U8("terminal".into(), vec![2], &flags.0),
            TensorOut::U8("timeout".into(), vec![2], &flags.1),
            TensorOut::U8("s_px".into(), vec![2, 0], &[]),
            TensorOut::U8("s2_px".into(), vec![2, 0], &[]),
        ],
        meta,
    )
    .unwrap();
    let old = ReplayBuffer::load(&path).unwrap();
    let mut now = ReplayBuffer::new(4, 2, 1).unwrap();
    now.push(&[0.0, 1.0], &[0.5], -1.0, &[1.0, 2.0], false, false).unwrap();
    now.push(&[2.0, 3.0], &[-0.5], 1.0, &[3.0, 4.0], true, false).unwrap();
    assert_eq!(old, now);
    assert_eq!((old.discount(0), old.discount(1)), (1.0, 1.0));
    std::fs::remove_dir_all(&dir).unwrap();
}
