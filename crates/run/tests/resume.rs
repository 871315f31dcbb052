//! The whole pipeline, killed at several points (in each stage, before and after a stage's first
//! checkpoint) and resumed, gives the metrics of a run that was never interrupted.
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

use within_reach_eval::summary::EvalOptions;
use within_reach_run::Progress;
use within_reach_run::pipeline::{resume_pipeline, run_pipeline};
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
    let eval = EvalOptions::tiny();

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
        let r = catch_unwind(AssertUnwindSafe(|| {
            drop(resume_pipeline(&killed, &world, &eval, &mut k))
        }));
        assert!(r.is_err(), "killed in {stage} at {at}");
    }
    resume_pipeline(&killed, &world, &eval, &mut |_| {}).unwrap();

    for stage in ["fixation", "hand_eye", "reach"] {
        assert_eq!(
            metrics_without_wall_time(&straight, stage),
            metrics_without_wall_time(&killed, stage),
            "{stage}: the same episodes"
        );
    }
    for f in ["hand_eye/pairs.csv", "reach/database.csv", "fig5.csv", "fig4.csv"] {
        assert!(
            std::fs::read(straight.join(f)).unwrap() == std::fs::read(killed.join(f)).unwrap(),
            "{f} identical"
        );
    }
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
