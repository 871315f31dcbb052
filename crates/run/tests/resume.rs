//! The whole pipeline, killed at several points (in each stage, before and after a stage's first
//! checkpoint) and resumed, gives the files of a run that was never interrupted, every one of
//! them (wall times apart); a finished run is not resumed.
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

use within_reach_eval::summary::Evaluation;
use within_reach_run::Progress;
use within_reach_run::pipeline::{resumable, resume_pipeline, run_pipeline};
use within_reach_sim::{SimConfig, World};
use within_reach_stages::run_dir::{PipelineConfig, PipelineRun};

fn metrics_without_wall_time(dir: &Path, stage: &str) -> Vec<String> {
    let text = std::fs::read_to_string(dir.join(stage).join("metrics.csv")).unwrap();
    text.lines()
        .map(|l| {
            // wall_s is the last column of stage 3 and the eighth of stages 1-2
            let cells: Vec<&str> = l.split(',').collect();
            let keep: Vec<&str> = cells
                .iter()
                .enumerate()
                .filter(|(i, _)| {
                    if stage == "reach" {
                        *i + 1 != cells.len()
                    } else {
                        *i != 7
                    }
                })
                .map(|(_, c)| *c)
                .collect();
            keep.join(",")
        })
        .collect()
}

#[test]
fn a_pipeline_killed_in_each_stage_and_resumed_equals_an_uninterrupted_one() {
    let world = World::default_robot(SimConfig::default()).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let mut pipeline = PipelineConfig::preset(within_reach_stages::config::Preset::Tiny);
    pipeline.fixation.episodes = 5;
    pipeline.fixation.checkpoint_every = 2;
    pipeline.hand_eye.episodes = 5;
    pipeline.hand_eye.checkpoint_every = 2;
    pipeline.reach.episodes = 10;
    pipeline.reach.checkpoint_every = 3;
    let run = PipelineRun { seed: 5, pipeline };
    let eval = Evaluation::for_preset(within_reach_stages::config::Preset::Tiny);

    let straight = tmp.path().join("straight");
    run_pipeline(&straight, &run, &world, &eval, &mut |_| {}).unwrap();

    // kill points: (stage name prefix, episode done)
    let killed = tmp.path().join("killed");
    let kill = |stage: &'static str, at: usize| {
        let mut current = String::new();
        move |p: Progress<'_>| match p {
            Progress::Stage { name, .. } => current = name.to_string(),
            Progress::Episode { done, .. } if current.starts_with(stage) && done == at => {
                panic!("killed in {stage} after episode {at}")
            }
            _ => {}
        }
    };
    // stage 1 killed before its first checkpoint (moved aside, trained again), then after it
    let mut k = kill("stage 1", 1);
    // (the kill is a panic: the run's own result is never reached)
    let r = catch_unwind(AssertUnwindSafe(|| {
        drop(run_pipeline(&killed, &run, &world, &eval, &mut k))
    }));
    assert!(r.is_err(), "killed in stage 1");
    for (stage, at) in [
        ("stage 1", 3),
        ("stage 2", 3),
        ("stage 2", 5),
        ("stage 3", 5),
        ("stage 3", 8),
    ] {
        let mut k = kill(stage, at);
        let r = catch_unwind(AssertUnwindSafe(|| drop(resume_pipeline(&killed, &world, &mut k))));
        assert!(r.is_err(), "killed in {stage} at {at}");
    }
    resume_pipeline(&killed, &world, &mut |_| {}).unwrap();

    for stage in ["fixation", "hand_eye", "reach"] {
        assert_eq!(
            metrics_without_wall_time(&straight, stage),
            metrics_without_wall_time(&killed, stage),
            "{stage}: the same episodes"
        );
    }
    // every file of the uninterrupted run, and no other, but the stage kept aside
    let (a, b) = (files_of(&straight), files_of(&killed));
    let b: Vec<String> = b
        .into_iter()
        .filter(|f| !f.starts_with("fixation.interrupted-"))
        .collect();
    assert_eq!(a, b, "the same files");
    for f in &a {
        let (x, y) = (straight.join(f), killed.join(f));
        if f.ends_with("metrics.csv") {
            continue; // compared above, wall times apart
        }
        if f.ends_with("summary.json") {
            assert_eq!(without_wall_times(&x), without_wall_times(&y), "{f}: the same figures");
            continue;
        }
        assert!(
            std::fs::read(&x).unwrap() == std::fs::read(&y).unwrap(),
            "{f} identical"
        );
    }
    // a finished run is not resumed (nothing changes)
    let err = resumable(&killed).unwrap_err().to_string();
    assert!(err.contains("finished") && err.contains("within-reach eval"), "{err}");
    // the stage killed before its first checkpoint was kept aside, not deleted; the others
    // continued from their checkpoints, which went when they finished
    assert!(killed.join("fixation.interrupted-1").exists());
    assert!(!killed.join("fixation.interrupted-2").exists());
    assert!(!killed.join("hand_eye.interrupted-1").exists());
    for stage in ["fixation", "hand_eye", "reach"] {
        assert!(
            !killed.join(stage).join("checkpoints").exists(),
            "{stage}: checkpoints removed"
        );
    }
}

/// Every file under `dir`, relative, sorted.
fn files_of(dir: &Path) -> Vec<String> {
    fn walk(root: &Path, d: &Path, out: &mut Vec<String>) {
        for e in std::fs::read_dir(d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                out.push(p.strip_prefix(root).unwrap().display().to_string());
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out.sort();
    out
}

/// A summary's JSON without the keys measured by the clock (wall times, steps per second).
fn without_wall_times(path: &Path) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap();
    if let Some(m) = v.as_object_mut() {
        m.retain(|k, _| !k.contains("wall") && !k.ends_with("per_s"));
    }
    v
}
