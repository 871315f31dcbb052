//! Exact resume of each stage: a run killed at several points and resumed ends identical to one that
//! was never interrupted; a broken checkpoint is a clear error.
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

use within_reach_sim::{SimConfig, World};
use within_reach_stages::fixation::FixationConfig;
use within_reach_stages::hand_eye::HandEyeConfig;
use within_reach_stages::reach::{LabelNow, ReachConfig};
use within_reach_stages::run_dir::{
    FixationRun, HandEyeRun, ReachRun, reach_files, resume_reach, train_fixation, train_hand_eye, train_reach,
};

fn without_wall_time(csv: &str) -> Vec<String> {
    csv.lines().map(|l| l.rsplit_once(',').unwrap().0.to_string()).collect()
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Tiny stages 1 and 2 in a temporary directory, and a tiny stage-3 run of `episodes` episodes
/// checkpointed every `every` (to be trained into `tmp/<something>`, `from = "hand_eye"`).
fn stages_1_2_and_a_tiny_stage_3(episodes: usize, every: usize) -> (World, tempfile::TempDir, ReachRun) {
    let world = World::default_robot(SimConfig::default()).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let fixation = FixationRun {
        seed: 1,
        fixation: FixationConfig::preset(within_reach_stages::config::Preset::Tiny),
    };
    train_fixation(&tmp.path().join("fixation"), &fixation, &world, None, |_| {}).unwrap();
    let hand_eye = HandEyeRun {
        seed: 2,
        from: "fixation".into(),
        hand_eye: HandEyeConfig::preset(within_reach_stages::config::Preset::Tiny),
    };
    train_hand_eye(&tmp.path().join("hand_eye"), &hand_eye, &world, |_| {}).unwrap();
    let mut reach = ReachConfig::preset(within_reach_stages::config::Preset::Tiny);
    reach.episodes = episodes;
    reach.checkpoint_every = every;
    let run = ReachRun {
        seed: 3,
        from: "hand_eye".into(),
        reach,
    };
    (world, tmp, run)
}

#[test]
fn a_killed_and_resumed_stage_3_equals_an_uninterrupted_one() {
    killed_and_resumed_equals_uninterrupted(false);
}

/// The same with pi_fix on a thread of its own: a kill leaves that thread ahead of the training,
/// and the resumed run still fixates each episode's object as the uninterrupted one did.
#[test]
fn a_killed_and_resumed_stage_3_with_the_fixation_beside_equals_an_uninterrupted_one() {
    killed_and_resumed_equals_uninterrupted(true);
}

fn killed_and_resumed_equals_uninterrupted(fixation_beside: bool) {
    let (world, tmp, mut run) = stages_1_2_and_a_tiny_stage_3(14, 3);
    run.reach.fixation_beside = fixation_beside;
    // a labeller that depends on the world only, as the evaluation's does
    let label = |w: &World| w.arm_angles()[0] > 0.0;

    let straight = tmp.path().join("straight");
    let mut l = LabelNow::new(label);
    train_reach(&straight, &run, &world, Some(&mut l), |_| {}).unwrap();
    assert!(
        !straight.join(reach_files::CHECKPOINTS).exists(),
        "checkpoints go when the stage is done"
    );

    // killed after episodes 4 (one past a checkpoint), 8 (two past) and 9 (right at one)
    let killed = tmp.path().join("killed");
    let kill_at = |k: usize| {
        move |m: &within_reach_stages::reach::ReachEpisode| {
            if m.episode == k {
                panic!("killed at episode {k}");
            }
        }
    };
    let mut l = LabelNow::new(label);
    let r = catch_unwind(AssertUnwindSafe(|| {
        train_reach(&killed, &run, &world, Some(&mut l), kill_at(4))
    }));
    assert!(r.is_err(), "the first run was killed");
    assert!(killed.join(reach_files::CHECKPOINTS).join("LATEST").exists());
    for k in [8, 9] {
        let mut l = LabelNow::new(label);
        let r = catch_unwind(AssertUnwindSafe(|| {
            resume_reach(&killed, &world, Some(&mut l), kill_at(k))
        }));
        if let Ok(res) = &r {
            panic!(
                "resume at {k} did not panic: {:?}",
                res.as_ref().err().map(|e| e.to_string())
            );
        }
    }
    // a stale staging directory of a checkpoint being written when the process died
    let stale = killed.join(reach_files::CHECKPOINTS).join("episode-00000012.tmp");
    std::fs::create_dir_all(&stale).unwrap();
    std::fs::write(stale.join("agent.safetensors"), b"half a file").unwrap();
    let mut l = LabelNow::new(label);
    resume_reach(&killed, &world, Some(&mut l), |_| {}).unwrap();

    assert_eq!(
        without_wall_time(&std::fs::read_to_string(straight.join("metrics.csv")).unwrap()),
        without_wall_time(&std::fs::read_to_string(killed.join("metrics.csv")).unwrap()),
        "the same episodes, step for step"
    );
    assert!(
        read(&straight.join(reach_files::DATABASE)) == read(&killed.join(reach_files::DATABASE)),
        "the same database D"
    );
    // the same networks (the files' metadata order may differ, the numbers may not)
    let (mut a, mut b) = (
        within_reach_learn::Ddpg::load(&straight.join("policy.safetensors"), &run.reach.ddpg).unwrap(),
        within_reach_learn::Ddpg::load(&killed.join("policy.safetensors"), &run.reach.ddpg).unwrap(),
    );
    let (mut ra, mut rb) = (
        within_reach_learn::BinaryClassifier::load(&straight.join(reach_files::RE_ALPHA), &run.reach.re_alpha).unwrap(),
        within_reach_learn::BinaryClassifier::load(&killed.join(reach_files::RE_ALPHA), &run.reach.re_alpha).unwrap(),
    );
    assert_eq!(a.updates(), b.updates());
    for k in 0..10 {
        let s: Vec<f32> = (0..18).map(|i| ((i * 7 + k * 13) % 11) as f32 / 11.0 - 0.5).collect();
        let (mut x, mut y) = ([0.0f32; 7], [0.0f32; 7]);
        a.act(&s, &mut x).unwrap();
        b.act(&s, &mut y).unwrap();
        assert_eq!(x.map(f32::to_bits), y.map(f32::to_bits), "the same actor");
        let (mut p, mut q) = ([0.0f32], [0.0f32]);
        ra.predict_proba(&s[..3], 1, &mut p).unwrap();
        rb.predict_proba(&s[..3], 1, &mut q).unwrap();
        assert_eq!(p[0].to_bits(), q[0].to_bits(), "the same Re_alpha");
    }
    assert!(
        !killed.join(reach_files::CHECKPOINTS).exists(),
        "stale and finished checkpoints cleaned up"
    );
}

#[test]
fn a_truncated_checkpoint_is_a_clear_error_and_changes_nothing() {
    let (world, tmp, run) = stages_1_2_and_a_tiny_stage_3(8, 2);
    let dir = tmp.path().join("reach");
    let r = catch_unwind(AssertUnwindSafe(|| {
        train_reach(&dir, &run, &world, None, |m| {
            if m.episode == 5 {
                panic!("killed");
            }
        })
    }));
    assert!(r.is_err());
    let ck = within_reach_learn::checkpoint::latest_checkpoint(&dir.join(reach_files::CHECKPOINTS))
        .unwrap()
        .expect("a checkpoint");
    let replay = ck.join("replay.safetensors");
    let bytes = read(&replay);
    std::fs::write(&replay, &bytes[..bytes.len() / 2]).unwrap();
    let metrics = std::fs::read_to_string(dir.join("metrics.csv")).unwrap();
    let e = resume_reach(&dir, &world, None, |_| {}).expect_err("a truncated replay buffer is refused");
    assert!(e.to_string().contains("replay.safetensors"), "{e}");
    assert_eq!(
        metrics,
        std::fs::read_to_string(dir.join("metrics.csv")).unwrap(),
        "nothing changed"
    );
    // mended, the same checkpoint resumes
    std::fs::write(&replay, &bytes).unwrap();
    resume_reach(&dir, &world, None, |_| {}).unwrap();
    assert_eq!(
        std::fs::read_to_string(dir.join("metrics.csv"))
            .unwrap()
            .lines()
            .count(),
        1 + 8
    );
}

/// The actions of two saved fixation agents on a few fixed observations, bit for bit.
fn same_fixation_actor(a: &Path, b: &Path, ddpg: &within_reach_learn::DdpgConfig) {
    let mut a = within_reach_learn::Ddpg::load(a, ddpg).unwrap();
    let mut b = within_reach_learn::Ddpg::load(b, ddpg).unwrap();
    assert_eq!(a.updates(), b.updates(), "the same number of updates");
    assert!(a.updates() > 0, "the test covers updates");
    for k in 0..4 {
        let s: Vec<f32> = (0..ddpg.obs_dim)
            .map(|i| ((i * 7 + k * 13) % 11) as f32 / 11.0)
            .collect();
        let (mut x, mut y) = ([0.0f32; 3], [0.0f32; 3]);
        a.act(&s, &mut x).unwrap();
        b.act(&s, &mut y).unwrap();
        assert_eq!(x.map(f32::to_bits), y.map(f32::to_bits), "the same actor");
    }
}

#[test]
fn killed_and_resumed_stages_1_and_2_equal_uninterrupted_ones() {
    use within_reach_stages::fixation::EpisodeMetrics;
    use within_reach_stages::hand_eye::HandEyeEpisode;
    use within_reach_stages::run_dir::{files, hand_eye_files, resume_fixation, resume_hand_eye};
    let world = World::default_robot(SimConfig::default()).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let mut fixation = FixationConfig::preset(within_reach_stages::config::Preset::Tiny);
    fixation.episodes = 7;
    fixation.checkpoint_every = 2;
    let run1 = FixationRun { seed: 1, fixation };
    let mut hand_eye = HandEyeConfig::preset(within_reach_stages::config::Preset::Tiny);
    hand_eye.episodes = 7;
    hand_eye.checkpoint_every = 2;
    let run2 = HandEyeRun {
        seed: 2,
        from: "fixation".into(),
        hand_eye,
    };
    let (straight, killed) = (tmp.path().join("straight"), tmp.path().join("killed"));
    train_fixation(&straight.join("fixation"), &run1, &world, None, |_| {}).unwrap();
    train_hand_eye(&straight.join("hand_eye"), &run2, &world, |_| {}).unwrap();

    // stage 1: killed after episodes 5 (checkpoints at 2 and 4) and 6 (resumed from 4)
    let kill = |k: usize| move |m: &EpisodeMetrics| assert!(m.episode != k, "killed at episode {k}");
    let d1 = killed.join("fixation");
    let r = catch_unwind(AssertUnwindSafe(|| train_fixation(&d1, &run1, &world, None, kill(4))));
    assert!(r.is_err(), "the first run was killed");
    // a truncated checkpoint is refused with the file's name, and nothing changes
    let ck = within_reach_learn::checkpoint::latest_checkpoint(&d1.join(files::CHECKPOINTS))
        .unwrap()
        .expect("a checkpoint");
    let agent = ck.join("agent.safetensors");
    let bytes = read(&agent);
    std::fs::write(&agent, &bytes[..bytes.len() / 3]).unwrap();
    let metrics = std::fs::read_to_string(d1.join(files::METRICS)).unwrap();
    let e = resume_fixation(&d1, &world, None, |_| {}).expect_err("a truncated agent is refused");
    assert!(e.to_string().contains("agent.safetensors"), "{e}");
    assert_eq!(
        metrics,
        std::fs::read_to_string(d1.join(files::METRICS)).unwrap(),
        "nothing changed"
    );
    std::fs::write(&agent, &bytes).unwrap();
    let r = catch_unwind(AssertUnwindSafe(|| resume_fixation(&d1, &world, None, kill(5))));
    if let Ok(res) = &r {
        panic!(
            "the resumed run was not killed: {:?}",
            res.as_ref().err().map(|e| e.to_string())
        );
    }
    resume_fixation(&d1, &world, None, |_| {}).unwrap();
    assert!(
        !d1.join(files::CHECKPOINTS).exists(),
        "checkpoints go when the stage is done"
    );

    // stage 2: killed after episodes 3 and 6
    let kill = |k: usize| move |e: &HandEyeEpisode| assert!(e.policy.episode != k, "killed at episode {k}");
    let d2 = killed.join("hand_eye");
    let r = catch_unwind(AssertUnwindSafe(|| train_hand_eye(&d2, &run2, &world, kill(2))));
    assert!(r.is_err(), "the first run was killed");
    let r = catch_unwind(AssertUnwindSafe(|| resume_hand_eye(&d2, &world, kill(5))));
    if let Ok(res) = &r {
        panic!(
            "the resumed run was not killed: {:?}",
            res.as_ref().err().map(|e| e.to_string())
        );
    }
    // a stage-1 directory's checkpoint is not a stage-2 one
    assert!(resume_hand_eye(&d1, &world, |_| {}).is_err());
    resume_hand_eye(&d2, &world, |_| {}).unwrap();

    for stage in ["fixation", "hand_eye"] {
        let csv = |d: &Path| std::fs::read_to_string(d.join(stage).join(files::METRICS)).unwrap();
        let (a, b) = (csv(&straight), csv(&killed));
        // wall_s is the eighth column
        let cut = |t: &str| -> Vec<String> {
            t.lines()
                .map(|l| {
                    let mut c: Vec<&str> = l.split(',').collect();
                    c.remove(7);
                    c.join(",")
                })
                .collect()
        };
        assert_eq!(cut(&a), cut(&b), "{stage}: the same episodes, losses included");
        assert_eq!(a.lines().count(), 1 + 7);
    }
    same_fixation_actor(
        &straight.join("fixation").join(files::POLICY),
        &killed.join("fixation").join(files::POLICY),
        &run1.fixation.ddpg,
    );
    same_fixation_actor(
        &straight.join("hand_eye").join(files::POLICY),
        &killed.join("hand_eye").join(files::POLICY),
        &run2.hand_eye.policy_ddpg(),
    );
    assert!(
        read(&straight.join("hand_eye").join(hand_eye_files::PAIRS))
            == read(&killed.join("hand_eye").join(hand_eye_files::PAIRS)),
        "the same pairs"
    );
}
