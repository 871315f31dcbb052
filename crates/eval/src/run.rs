//! The whole pipeline (`within-reach run`): stage 1 -> 2 -> 3 into one run directory, each stage
//! reading the previous one's artifacts, then the evaluation: the summary, Fig. 4 and Fig. 5.
//! It lives here, not in the stages crate, because it labels stage 3's episodes with the ground
//! truth (written to the metrics, never read by the learner) and measures with the oracle.
//!
//! A run directory:
//!
//! | path | what |
//! |---|---|
//! | `config.toml` | the seed and the three resolved configs, written before the first step |
//! | `fixation/` | stage 1 (`within-reach train fixation`'s layout) |
//! | `hand_eye/` | stage 2, `from = "fixation"` |
//! | `reach/` | stage 3, `from = "hand_eye"`, with `fig4.*` |
//! | `fig4.png/.svg/.csv` | reaching performance and prediction error against episodes |
//! | `fig5.png/.svg/.csv` | the reachability map of the table, ground-truth border, hand hull |
//! | `summary.json` | the headline figures ([`Summary`]) |
//!
//! `--resume` skips the stages that finished (their `summary.json` exists); an unfinished stage
//! continues exactly from its last checkpoint (`<stage>/checkpoints/`, every
//! `<stage>.checkpoint_every` episodes); one killed before its first checkpoint is moved aside
//! to `<stage>.interrupted-<n>` (nothing is deleted) and trained again from its beginning, which
//! gives the same result since each stage's stream starts from its seed.

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize};
use within_reach_learn::checkpoint::{atomic_write, load_json, save_json};
use within_reach_sim::World;
use within_reach_stages::config::to_toml;
use within_reach_stages::fixation::RewardSource;
use within_reach_stages::pipeline::{
    FixationRun, HandEyeRun, PipelineError, PipelineRun, ReachRun, create_run_dir, files, hand_eye_files,
    load_hand_eye, load_reach, reach_files, resume_fixation, resume_hand_eye, resume_reach, run_dirs, stage_config,
    train_fixation, train_hand_eye, train_reach,
};

use crate::fixation::{EvalError, OracleLocaliser, evaluate_fixation, write_policy_curves};
use crate::hand_eye::{evaluate_hand_eye, hand_positions};
use crate::plot::{LinePlot, Series, mean_ci95, write_line_plot};
use crate::reach::{Labeller, ReachLog, reach_map, read_reach_log, write_reach_curves, write_reach_map};

/// The headline figures of a run (`summary.json`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Summary {
    /// Stage 1: oracle-judged fixation success on held-out placements, seen and unseen objects.
    pub fixation_success_seen: f64,
    pub fixation_success_unseen: f64,
    pub fixation_median_px_unseen: f64,
    /// Stage 2: f_eta's median and p90 error inside the arm domain, degrees; hand fixation.
    pub f_eta_median_deg: f64,
    pub f_eta_p90_deg: f64,
    pub f_eta_outside_median_deg: f64,
    pub hand_fixation_success: f64,
    pub hand_eye_pairs: usize,
    /// Stage 3 over the last 10% of episodes (the paper's Fig. 4 at its end).
    pub reaching_performance: f64,
    pub reachability_prediction_error: f64,
    /// Fig. 5: IoU of the predicted (P > 1/2) and true reachable cells, and their disagreement.
    pub reachability_map_iou: f64,
    pub reachability_map_error: f64,
    /// Stage-3 episodes (N_tot).
    pub episodes: usize,
    /// Training episodes of the three stages.
    pub episodes_per_stage: [usize; 3],
    /// Wall time of the training, per stage and in all, and of this evaluation, seconds.
    pub train_wall_s: [f64; 3],
    pub eval_wall_s: f64,
    pub wall_s: f64,
}

/// Settings of the evaluation.
#[derive(Debug, Clone)]
pub struct EvalOptions {
    /// Stage-1 held-out episodes per object set.
    pub fixation_episodes: usize,
    /// Stage-2 held-out episodes and arm poses.
    pub hand_episodes: usize,
    pub hand_poses: usize,
    /// Fig. 5's grid cell, metres.
    pub map_cell: f32,
    pub seed: u64,
}

impl Default for EvalOptions {
    fn default() -> Self {
        EvalOptions {
            fixation_episodes: 200,
            hand_episodes: 200,
            hand_poses: 1000,
            map_cell: 0.05,
            seed: 1_000_003,
        }
    }
}

impl EvalOptions {
    /// A few episodes of each: seconds, for tests and the tiny preset.
    pub fn tiny() -> Self {
        EvalOptions {
            fixation_episodes: 2,
            hand_episodes: 2,
            hand_poses: 20,
            map_cell: 0.2,
            seed: 1_000_003,
        }
    }
}

/// What the pipeline reports as it goes: a stage starts, an episode ends (`done` of `total`,
/// a short text of the stage's running figures).
pub enum Progress<'a> {
    Stage {
        name: &'a str,
        episodes: usize,
    },
    Episode {
        done: usize,
        message: String,
    },
    Evaluating,
    /// Something the researcher should know before the next stage starts (e.g. few stage-2
    /// pairs for f_eta).
    Warning(String),
}

/// Fewer stage-2 pairs than this and f_eta, which stage 3's shaping reward reads, is fitted on
/// little (the quick preset collects 200-270).
pub const FEW_PAIRS: usize = 50;

fn running_rate(recent: &mut std::collections::VecDeque<bool>, v: bool) -> f64 {
    recent.push_back(v);
    if recent.len() > 100 {
        recent.pop_front();
    }
    recent.iter().filter(|&&s| s).count() as f64 / recent.len() as f64
}

/// The completion file of each stage directory: written last.
const DONE: [(&str, &str); 3] = [
    (run_dirs::FIXATION, files::SUMMARY),
    (run_dirs::HAND_EYE, hand_eye_files::SUMMARY),
    (run_dirs::REACH, reach_files::SUMMARY),
];

/// Trains the three stages into `dir` (a new directory) and evaluates the run.
pub fn run_pipeline(
    dir: &Path,
    run: &PipelineRun,
    world: &World,
    eval: &EvalOptions,
    progress: &mut dyn FnMut(Progress<'_>),
) -> Result<Summary, EvalError> {
    run.pipeline.validate()?;
    create_run_dir(dir)?;
    atomic_write(
        &dir.join(files::CONFIG),
        to_toml(run).map_err(PipelineError::from)?.as_bytes(),
    )
    .map_err(PipelineError::from)?;
    train_stages(dir, run, world, progress)?;
    progress(Progress::Evaluating);
    evaluate_run(dir, world, eval)
}

/// What a run directory of `within-reach run` is called in errors.
const WHOLE_RUN: &str = "whole-run (`within-reach run`)";

/// Continues a killed `run_pipeline` in `dir`: finished stages are kept, the first unfinished one
/// is moved aside and trained again, then the rest and the evaluation.
pub fn resume_pipeline(
    dir: &Path,
    world: &World,
    eval: &EvalOptions,
    progress: &mut dyn FnMut(Progress<'_>),
) -> Result<Summary, EvalError> {
    let run: PipelineRun = stage_config(dir, WHOLE_RUN, "pipeline")?;
    run.pipeline.validate()?;
    // an unfinished stage with a checkpoint continues from it (in `train_stages`); one without is
    // moved aside and trained again from its seed
    for (stage, done) in DONE {
        let d = dir.join(stage);
        if d.exists() && !d.join(done).exists() && !has_checkpoint(&d) {
            let mut n = 1;
            while dir.join(format!("{stage}.interrupted-{n}")).exists() {
                n += 1;
            }
            let aside = dir.join(format!("{stage}.interrupted-{n}"));
            std::fs::rename(&d, &aside).map_err(|e| EvalError::Data {
                path: d.display().to_string(),
                message: format!("cannot move the unfinished stage aside to {}: {e}", aside.display()),
            })?;
        }
    }
    train_stages(dir, &run, world, progress)?;
    progress(Progress::Evaluating);
    evaluate_run(dir, world, eval)
}

/// `name`, with a note when the stage continues from a checkpoint.
fn stage_name(name: &str, d: &Path) -> String {
    if has_checkpoint(d) {
        format!("{name} (resumed from its last checkpoint)")
    } else {
        name.to_string()
    }
}

/// True when the stage directory `d` holds a committed checkpoint (and its config).
fn has_checkpoint(d: &Path) -> bool {
    d.join(files::CONFIG).exists() && d.join(files::CHECKPOINTS).join("LATEST").exists()
}

fn stage_wall(dir: &Path) -> f64 {
    #[derive(Deserialize)]
    struct Wall {
        wall_s: f64,
    }
    load_json::<Wall>(&dir.join("summary.json"))
        .map(|w| w.wall_s)
        .unwrap_or(f64::NAN)
}

fn train_stages(
    dir: &Path,
    run: &PipelineRun,
    world: &World,
    progress: &mut dyn FnMut(Progress<'_>),
) -> Result<(), EvalError> {
    let p = &run.pipeline;
    // --- stage 1: fixation ---
    let d1 = dir.join(run_dirs::FIXATION);
    if !d1.join(files::SUMMARY).exists() {
        let r1 = FixationRun {
            seed: run.stage_seed(1),
            fixation: p.fixation.clone(),
        };
        progress(Progress::Stage {
            name: &stage_name("stage 1: object fixation", &d1),
            episodes: r1.fixation.episodes,
        });
        let mut oracle = OracleLocaliser;
        let oracle_reward: Option<&mut dyn within_reach_stages::perception::ObjectLocaliser> =
            (r1.fixation.reward == RewardSource::Oracle).then_some(&mut oracle as _);
        let mut recent = Default::default();
        let on_episode = |m: &within_reach_stages::fixation::EpisodeMetrics| {
            let rate = running_rate(&mut recent, m.perceived_success);
            progress(Progress::Episode {
                done: m.episode + 1,
                message: format!("perceived success {:.0}% (last 100)", 100.0 * rate),
            });
        };
        if has_checkpoint(&d1) {
            resume_fixation(&d1, world, oracle_reward, on_episode)?;
        } else {
            train_fixation(&d1, &r1, world, oracle_reward, on_episode)?;
        }
        write_policy_curves(
            &d1,
            "Stage 1: object fixation while learning (the robot's own perception)",
        )?;
    }
    // --- stage 2: hand-eye ---
    let d2 = dir.join(run_dirs::HAND_EYE);
    if !d2.join(hand_eye_files::SUMMARY).exists() {
        let r2 = HandEyeRun {
            seed: run.stage_seed(2),
            from: run_dirs::FIXATION.into(),
            hand_eye: p.hand_eye.clone(),
        };
        progress(Progress::Stage {
            name: &stage_name("stage 2: hand-eye", &d2),
            episodes: r2.hand_eye.episodes,
        });
        let mut recent = Default::default();
        let on_episode = |e: &within_reach_stages::hand_eye::HandEyeEpisode| {
            let rate = running_rate(&mut recent, e.policy.perceived_success);
            progress(Progress::Episode {
                done: e.policy.episode + 1,
                message: format!("perceived success {:.0}% (last 100), {} pairs", 100.0 * rate, e.pairs),
            });
        };
        let outcome = if has_checkpoint(&d2) {
            resume_hand_eye(&d2, world, on_episode)?
        } else {
            train_hand_eye(&d2, &r2, world, on_episode)?
        };
        if outcome.pairs < FEW_PAIRS {
            progress(Progress::Warning(format!(
                "stage 2 kept {} hand-eye pairs (fewer than {FEW_PAIRS}): f_eta, which stage 3's shaping \
                 reads, is fitted on little; more `hand_eye.episodes` or a lower \
                 `hand_eye.collect_from_success` give more",
                outcome.pairs
            )));
        }
        write_policy_curves(
            &d2,
            "Stage 2: hand fixation while learning (the robot's own perception)",
        )?;
    }
    // --- stage 3: reach ---
    let d3 = dir.join(run_dirs::REACH);
    if !d3.join(reach_files::SUMMARY).exists() {
        let r3 = ReachRun {
            seed: run.stage_seed(3),
            from: run_dirs::HAND_EYE.into(),
            reach: p.reach.clone(),
        };
        progress(Progress::Stage {
            name: &stage_name("stage 3: reach", &d3),
            episodes: r3.reach.episodes,
        });
        let mut labeller = Labeller::for_run(world, run.stage_seed(3));
        let mut label = |w: &World| labeller.label(w);
        let mut log = ReachLog::default();
        let on_episode = |m: &within_reach_stages::reach::ReachEpisode| {
            log.push(m);
            let n = log.success.len();
            let f = log.figures(n.saturating_sub(200)..n);
            progress(Progress::Episode {
                done: m.episode + 1,
                message: format!(
                    "reaching {:.0}%, prediction error {:.0}% (last 200), |D| {}",
                    100.0 * f.reaching_performance,
                    100.0 * f.prediction_error,
                    m.d_size
                ),
            });
        };
        if has_checkpoint(&d3) {
            resume_reach(&d3, world, Some(&mut label), on_episode)?;
        } else {
            train_reach(&d3, &r3, world, Some(&mut label), on_episode)?;
        }
        write_reach_curves(&d3)?;
    }
    Ok(())
}

/// Recomputes the summary, Fig. 4 and Fig. 5 of a finished run directory without retraining.
pub fn evaluate_run(dir: &Path, world: &World, opt: &EvalOptions) -> Result<Summary, EvalError> {
    let start = Instant::now();
    let run: PipelineRun = stage_config(dir, WHOLE_RUN, "pipeline")?;
    let (d1, d2, d3) = (
        dir.join(run_dirs::FIXATION),
        dir.join(run_dirs::HAND_EYE),
        dir.join(run_dirs::REACH),
    );
    for (stage, done) in DONE {
        if !dir.join(stage).join(done).exists() {
            return Err(PipelineError::Missing {
                path: dir.join(stage).display().to_string(),
                stage: stage.into(),
                file: done.into(),
            }
            .into());
        }
    }
    // stage 1
    let mut art1 = within_reach_stages::pipeline::load_fixation(&d1, world)?;
    let fix = evaluate_fixation(world, &mut art1, opt.fixation_episodes, opt.seed);
    drop(art1);
    // stage 2
    let mut art2 = load_hand_eye(&d2, world)?;
    let he = evaluate_hand_eye(world, &mut art2, opt.hand_episodes, opt.hand_poses, opt.seed);
    let hands = hand_positions(world, &art2.pairs, &art2.run.hand_eye.finger);
    let hand_xy: Vec<(f64, f64)> = hands.iter().map(|p| (p.x as f64, p.y as f64)).collect();
    drop(art2);
    // stage 3: Fig. 4 from the metrics, Fig. 5 from the trained nets
    let log = read_reach_log(&d3)?;
    let last = log.last10();
    write_fig4(dir, std::slice::from_ref(&log))?;
    let mut art3 = load_reach(&d3, world)?;
    let labeller = Labeller::new(world, opt.seed ^ 0x6774);
    let map = reach_map(world, &mut art3, &labeller, opt.map_cell, opt.seed);
    write_reach_map(dir, &map, &hand_xy)?;
    let train_wall_s = [stage_wall(&d1), stage_wall(&d2), stage_wall(&d3)];
    let eval_wall_s = start.elapsed().as_secs_f64();
    let p = &run.pipeline;
    let summary = Summary {
        fixation_success_seen: fix.success_seen,
        fixation_success_unseen: fix.success_unseen,
        fixation_median_px_unseen: fix.median_px_unseen,
        f_eta_median_deg: he.f_eta_median_deg,
        f_eta_p90_deg: he.f_eta_p90_deg,
        f_eta_outside_median_deg: he.f_eta_outside_median_deg,
        hand_fixation_success: he.fixation_success,
        hand_eye_pairs: he.pairs,
        reaching_performance: last.reaching_performance,
        reachability_prediction_error: last.prediction_error,
        reachability_map_iou: map.iou,
        reachability_map_error: map.error,
        episodes: p.reach.episodes,
        episodes_per_stage: [p.fixation.episodes, p.hand_eye.episodes, p.reach.episodes],
        train_wall_s,
        eval_wall_s,
        wall_s: train_wall_s.iter().sum::<f64>() + eval_wall_s,
    };
    save_json(&dir.join("summary.json"), &summary).map_err(PipelineError::from)?;
    Ok(summary)
}

/// Fig. 4 over one or several runs' logs: per window of episodes, the mean over runs and, with
/// several, the 95% interval `mu +- 1.96 sigma / sqrt(K)` (the paper's Section III). Writes
/// `fig4.png/.svg/.csv` in `dir`.
pub fn write_fig4(dir: &Path, logs: &[ReachLog]) -> Result<PathBuf, EvalError> {
    let n = logs.iter().map(|l| l.success.len()).min().unwrap_or(0);
    let window = (n / 40).max(10);
    let curves: Vec<_> = logs.iter().map(|l| l.curves(window)).collect();
    let points = curves.iter().map(|c| c.0.len()).min().unwrap_or(0);
    let (mut x, mut perf, mut perf_lo, mut perf_hi, mut err, mut err_lo, mut err_hi) =
        (vec![], vec![], vec![], vec![], vec![], vec![], vec![]);
    let mut csv = String::from(
        "episode,reaching_performance_pct,reaching_performance_ci95,prediction_error_pct,prediction_error_ci95,runs\n",
    );
    for i in 0..points {
        let (pm, ph) = mean_ci95(&curves.iter().map(|c| c.1[i]).collect::<Vec<_>>());
        let (em, eh) = mean_ci95(&curves.iter().map(|c| c.2[i]).collect::<Vec<_>>());
        x.push(curves[0].0[i]);
        perf.push(pm);
        perf_lo.push(pm - ph);
        perf_hi.push(pm + ph);
        err.push(em);
        err_lo.push(em - eh);
        err_hi.push(em + eh);
        csv.push_str(&format!(
            "{},{pm:.3},{ph:.3},{em:.3},{eh:.3},{}\n",
            curves[0].0[i],
            logs.len()
        ));
    }
    atomic_write(&dir.join("fig4.csv"), csv.as_bytes()).map_err(PipelineError::from)?;
    let several = logs.len() > 1;
    let stem = dir.join("fig4");
    let title = format!(
        "Reaching performance and reachability prediction error ({} run{})",
        logs.len(),
        if several { "s, mean and 95% interval" } else { "" }
    );
    write_line_plot(
        &stem,
        &LinePlot {
            title: &title,
            x_label: "episode",
            y_label: "%",
            series: vec![
                Series {
                    label: format!("reaching performance (windows of {window} episodes)"),
                    x: x.clone(),
                    y: perf,
                    band: several.then_some((perf_lo, perf_hi)),
                },
                Series {
                    label: format!("prediction error (windows of {window} episodes)"),
                    x,
                    y: err,
                    band: several.then_some((err_lo, err_hi)),
                },
            ],
            y_range: Some((0.0, 100.0)),
        },
    )?;
    Ok(stem.with_extension("png"))
}

/// One run's figures in `within-reach report`.
#[derive(Debug, Clone)]
pub struct RunFigures {
    pub dir: PathBuf,
    /// Over the last 10% of its episodes (the paper's figure).
    pub last10: crate::reach::ReachFigures,
    /// Over its episodes from `--from-episode` on, if asked: many more placements than the last
    /// 10%, so a steadier figure for comparing settings once learning has levelled off.
    pub from: Option<crate::reach::ReachFigures>,
}

/// Merges the stage-3 logs of several run directories into one Fig. 4 (`within-reach report`),
/// written to `out`; returns each run's figures over its last 10% and, with `from_episode`, over
/// its episodes from there on (an error names a run with no episode there).
pub fn report(runs: &[PathBuf], out: &Path, from_episode: Option<usize>) -> Result<Vec<RunFigures>, EvalError> {
    let mut logs = Vec::new();
    let mut figures = Vec::new();
    for r in runs {
        let d3 = if r.join(run_dirs::REACH).exists() {
            r.join(run_dirs::REACH)
        } else {
            r.clone()
        };
        let log = read_reach_log(&d3)?;
        let n = log.success.len();
        let from = match from_episode {
            Some(k) if k >= n => {
                return Err(EvalError::Data {
                    path: d3.display().to_string(),
                    message: format!(
                        "--from-episode {k}: the run has {n} episodes (0 to {})",
                        n.saturating_sub(1)
                    ),
                });
            }
            Some(k) => Some(log.figures(k..n)),
            None => None,
        };
        figures.push(RunFigures {
            dir: r.clone(),
            last10: log.last10(),
            from,
        });
        logs.push(log);
    }
    std::fs::create_dir_all(out).map_err(|e| EvalError::Data {
        path: out.display().to_string(),
        message: e.to_string(),
    })?;
    write_fig4(out, &logs)?;
    Ok(figures)
}
