//! The evaluation of a whole run directory (`within-reach run`, `within-reach eval DIR`): the
//! headline figures (`summary.json`), Fig. 4 and Fig. 5, and `within-reach report` over several
//! runs. It reads run directories and measures with the oracle; it never trains.

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize};
use within_reach_learn::checkpoint::{atomic_write, load_json, save_json};
use within_reach_sim::World;
use within_reach_stages::config::Preset;
use within_reach_stages::run_dir::{
    PipelineRun, RunDirError, STAGE_DONE, WHOLE_RUN, files, load_hand_eye, load_reach, reach_dir_of, run_dirs,
    stage_config,
};

use crate::fixation::{EvalError, evaluate_fixation};
use crate::hand_eye::{evaluate_hand_eye, hand_positions};
use crate::plot::{LinePlot, Series, mean_ci95, write_line_plot_with};
use crate::reach::{
    GREEDY_EPISODES, GREEDY_SEED, Labeller, ReachLog, evaluate_greedy, reach_map, read_reach_log, write_reach_map,
};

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
    /// Fig. 5: IoU of the predicted cells and those where at least half of random seen objects
    /// are reachable (the truth for the objects stage 3 trained on; absent from summaries
    /// written before it was measured).
    #[serde(default)]
    pub reachability_map_iou_seen_objects: Option<f64>,
    /// Stage 3's policy without exploration noise or learning ([`evaluate_greedy`], the
    /// placements of [`EvalOptions::greedy_seed`]): the share of the reachable placements it
    /// touched (absent when none was reachable), and how many placements were reachable (both absent
    /// from summaries written before it was measured, and when `greedy_episodes` is 0).
    #[serde(default)]
    pub reaching_without_noise: Option<f64>,
    #[serde(default)]
    pub reachable_without_noise: Option<usize>,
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
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvalOptions {
    /// Stage-1 held-out episodes per object set.
    pub fixation_episodes: usize,
    /// Stage-2 held-out episodes and arm poses.
    pub hand_episodes: usize,
    pub hand_poses: usize,
    /// Fig. 5's grid cell, metres.
    pub map_cell: f32,
    /// Random seen objects per cell of Fig. 5's grid for the seen objects' truth (default 8;
    /// an `evaluation.json` written before it was measured reads the default).
    #[serde(default = "default_map_objects")]
    pub map_objects: usize,
    pub seed: u64,
    /// Placements for stage 3's policy without noise ([`evaluate_greedy`]; 0: not measured) and
    /// their seed (runs evaluated with one seed meet the same objects). An `evaluation.json`
    /// written before it was measured reads the defaults, [`GREEDY_EPISODES`] and [`GREEDY_SEED`].
    #[serde(default = "default_greedy_episodes")]
    pub greedy_episodes: usize,
    #[serde(default = "default_greedy_seed")]
    pub greedy_seed: u64,
}

fn default_map_objects() -> usize {
    8
}

fn default_greedy_episodes() -> usize {
    GREEDY_EPISODES
}

fn default_greedy_seed() -> u64 {
    GREEDY_SEED
}

impl Default for EvalOptions {
    fn default() -> Self {
        EvalOptions {
            fixation_episodes: 200,
            hand_episodes: 200,
            hand_poses: 1000,
            map_cell: 0.05,
            map_objects: default_map_objects(),
            seed: 1_000_003,
            greedy_episodes: GREEDY_EPISODES,
            greedy_seed: GREEDY_SEED,
        }
    }
}

impl EvalOptions {
    /// The evaluation that goes with a preset: [`EvalOptions::tiny`] for `tiny`, the default
    /// otherwise.
    pub fn for_preset(preset: Preset) -> Self {
        match preset {
            Preset::Tiny => EvalOptions::tiny(),
            Preset::Quick | Preset::Paper => EvalOptions::default(),
        }
    }

    /// A few episodes of each: seconds, for tests and the tiny preset.
    pub fn tiny() -> Self {
        EvalOptions {
            fixation_episodes: 2,
            hand_episodes: 2,
            hand_poses: 20,
            map_cell: 0.2,
            map_objects: 2,
            seed: 1_000_003,
            greedy_episodes: 10,
            greedy_seed: GREEDY_SEED,
        }
    }
}

/// The file of a run directory holding the evaluation of stage 3's policy without noise, every
/// episode (`within-reach eval reach --json`'s object).
pub const GREEDY: &str = "greedy.json";

/// The file of a run directory that records how the run is evaluated.
pub const EVALUATION: &str = "evaluation.json";

/// What a run directory records of its evaluation (`evaluation.json`, written with its
/// `config.toml`): the preset the run was asked with and the evaluation options, so that
/// `run --resume` and `eval` evaluate it as the uninterrupted run did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Evaluation {
    pub preset: Preset,
    pub options: EvalOptions,
}

impl Evaluation {
    /// The evaluation that goes with `preset`.
    pub fn for_preset(preset: Preset) -> Self {
        Evaluation {
            preset,
            options: EvalOptions::for_preset(preset),
        }
    }

    /// Writes `dir/evaluation.json`.
    pub fn save(&self, dir: &Path) -> Result<(), EvalError> {
        save_json(&dir.join(EVALUATION), self).map_err(RunDirError::from)?;
        Ok(())
    }

    /// `dir/evaluation.json`, or `None` for a run directory written before it was recorded.
    pub fn load(dir: &Path) -> Result<Option<Self>, EvalError> {
        let path = dir.join(EVALUATION);
        if !path.exists() {
            return Ok(None);
        }
        Ok(Some(load_json(&path).map_err(RunDirError::from)?))
    }
}

/// The training wall time a finished stage directory's `summary.json` records, seconds (NaN if
/// it records none).
fn stage_wall(dir: &Path) -> f64 {
    #[derive(Deserialize)]
    struct Wall {
        wall_s: f64,
    }
    load_json::<Wall>(&dir.join(files::SUMMARY))
        .map(|w| w.wall_s)
        .unwrap_or(f64::NAN)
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
    for (stage, done) in STAGE_DONE {
        if !dir.join(stage).join(done).exists() {
            return Err(RunDirError::Missing {
                path: dir.join(stage).display().to_string(),
                stage: stage.into(),
                file: done.into(),
            }
            .into());
        }
    }
    // stage 1
    let mut art1 = within_reach_stages::run_dir::load_fixation(&d1, world)?;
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
    let map = reach_map(world, &mut art3, &labeller, opt.map_cell, opt.map_objects, opt.seed);
    write_reach_map(dir, &map, &hand_xy)?;
    let greedy = if opt.greedy_episodes > 0 {
        let g = evaluate_greedy(world, &mut art3, opt.greedy_episodes, opt.greedy_seed)?;
        save_json(&dir.join(GREEDY), &g).map_err(RunDirError::from)?;
        Some(g)
    } else {
        None
    };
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
        reachability_map_iou_seen_objects: Some(map.iou_seen),
        reaching_without_noise: greedy.as_ref().filter(|g| g.reachable > 0).map(|g| g.success),
        reachable_without_noise: greedy.as_ref().map(|g| g.reachable),
        episodes: p.reach.episodes,
        episodes_per_stage: [p.fixation.episodes, p.hand_eye.episodes, p.reach.episodes],
        train_wall_s,
        eval_wall_s,
        wall_s: train_wall_s.iter().sum::<f64>() + eval_wall_s,
    };
    save_json(&dir.join(files::SUMMARY), &summary).map_err(RunDirError::from)?;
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
    atomic_write(&dir.join("fig4.csv"), csv.as_bytes()).map_err(RunDirError::from)?;
    let several = logs.len() > 1;
    let stem = dir.join("fig4");
    let title = format!(
        "Reaching performance and reachability prediction error ({} run{})",
        logs.len(),
        if several { "s, mean and 95% interval" } else { "" }
    );
    write_line_plot_with(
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
        &crate::reach::fig4_references(),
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
    /// Over all its episodes.
    pub all: crate::reach::ReachFigures,
    /// The run's evaluation (`summary.json`), for a run directory that has one.
    pub summary: Option<Summary>,
}

/// Merges the stage-3 logs of several run directories into one Fig. 4 (`within-reach report`),
/// written to `out`; returns each run's figures over its last 10% and, with `from_episode`, over
/// its episodes from there on (an error names a run with no episode there).
pub fn report(runs: &[PathBuf], out: &Path, from_episode: Option<usize>) -> Result<Vec<RunFigures>, EvalError> {
    // a run's (or a stage's) own directory keeps its own figures
    if out.join(files::CONFIG).exists() {
        return Err(EvalError::Data {
            path: out.display().to_string(),
            message: format!(
                "holds a run ({} is there), whose fig4 is its own: write the report into another --out \
                 (nothing was changed)",
                files::CONFIG
            ),
        });
    }
    let mut logs = Vec::new();
    let mut figures = Vec::new();
    for r in runs {
        let d3 = reach_dir_of(r);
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
        // a pipeline run's evaluation (a stage directory's summary.json is the stage's own)
        let summary_path = r.join(files::SUMMARY);
        let summary = if d3 != *r && summary_path.exists() {
            Some(load_json::<Summary>(&summary_path).map_err(RunDirError::from)?)
        } else {
            None
        };
        figures.push(RunFigures {
            dir: r.clone(),
            last10: log.last10(),
            from,
            all: log.figures(0..n),
            summary,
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

/// Several runs' headline figures (`summary.json`), each as mean and 95% half-width over the
/// runs (`mu +- 1.96 sigma / sqrt(K)`, half-width 0 for one run): a sweep group's line and the
/// mean line of `within-reach report` over run directories.
#[derive(Debug, Clone, Serialize)]
pub struct SummaryMeans {
    /// The summaries averaged.
    pub runs: usize,
    pub reaching_performance: (f64, f64),
    /// Over the runs whose summary has it (none: `None`).
    pub reaching_without_noise: Option<(f64, f64)>,
    /// How many of the runs have a figure without noise.
    pub runs_without_noise: usize,
    pub reachability_prediction_error: (f64, f64),
    pub reachability_map_iou: (f64, f64),
    pub fixation_success_unseen: (f64, f64),
    pub f_eta_median_deg: (f64, f64),
}

/// The mean and 95% interval of each headline figure over `summaries` (NaN for none).
pub fn summary_means(summaries: &[Summary]) -> SummaryMeans {
    let ci = |f: &dyn Fn(&Summary) -> f64| mean_ci95(&summaries.iter().map(f).collect::<Vec<_>>());
    let greedy: Vec<f64> = summaries.iter().filter_map(|s| s.reaching_without_noise).collect();
    SummaryMeans {
        runs: summaries.len(),
        reaching_performance: ci(&|s| s.reaching_performance),
        reaching_without_noise: (!greedy.is_empty()).then(|| mean_ci95(&greedy)),
        runs_without_noise: greedy.len(),
        reachability_prediction_error: ci(&|s| s.reachability_prediction_error),
        reachability_map_iou: ci(&|s| s.reachability_map_iou),
        fixation_success_unseen: ci(&|s| s.fixation_success_unseen),
        f_eta_median_deg: ci(&|s| s.f_eta_median_deg),
    }
}

/// One group of a sweep in `within-reach report SWEEP_DIR`: its finished runs' headline figures,
/// each as mean and 95% half-width over the runs ([`summary_means`]; `means.runs` of them
/// finished, with a `summary.json`, of `planned`).
#[derive(Debug, Clone, Serialize)]
pub struct GroupFigures {
    pub group: String,
    pub planned: usize,
    #[serde(flatten)]
    pub means: SummaryMeans,
}

/// The report of a sweep into `out`: per group (name and planned run directories), the mean and
/// 95% interval of each headline figure over its finished runs, its Fig. 4 in `out/<group>/`, one
/// figure of the groups' reaching performance side by side (`out/fig4-groups.png/.svg`) and
/// `out/report.csv`. Groups with no finished run are listed with `runs = 0`.
pub fn sweep_report(out: &Path, groups: &[(String, Vec<PathBuf>)]) -> Result<Vec<GroupFigures>, EvalError> {
    let mut table = Vec::new();
    let mut series = Vec::new();
    let mut csv = String::from(
        "group,runs,planned,reaching_performance,ci95,reaching_without_noise,ci95,prediction_error,ci95,map_iou,ci95,\
         fixation_unseen,ci95,f_eta_median_deg,ci95\n",
    );
    for (group, dirs) in groups {
        let done: Vec<PathBuf> = dirs
            .iter()
            .filter(|d| d.join(files::SUMMARY).exists())
            .cloned()
            .collect();
        let summaries: Vec<Summary> = done
            .iter()
            .map(|d| load_json::<Summary>(&d.join(files::SUMMARY)).map_err(RunDirError::from))
            .collect::<Result<_, _>>()?;
        let g = GroupFigures {
            group: group.clone(),
            planned: dirs.len(),
            means: summary_means(&summaries),
        };
        let m = &g.means;
        let cells = [
            Some(m.reaching_performance),
            m.reaching_without_noise,
            Some(m.reachability_prediction_error),
            Some(m.reachability_map_iou),
            Some(m.fixation_success_unseen),
            Some(m.f_eta_median_deg),
        ];
        csv.push_str(&format!("{group},{},{}", m.runs, g.planned));
        for cell in cells {
            match cell {
                Some((m, h)) => csv.push_str(&format!(",{m:.5},{h:.5}")),
                // not measured in any of the group's runs
                None => csv.push_str(",,"),
            }
        }
        csv.push('\n');
        if !done.is_empty() {
            let gdir = out.join(group);
            report(&done, &gdir, None)?;
            let logs: Vec<ReachLog> = done
                .iter()
                .map(|d| read_reach_log(&reach_dir_of(d)))
                .collect::<Result<_, _>>()?;
            let n = logs.iter().map(|l| l.success.len()).min().unwrap_or(0);
            let window = (n / 40).max(10);
            let curves: Vec<_> = logs.iter().map(|l| l.curves(window)).collect();
            let points = curves.iter().map(|c| c.0.len()).min().unwrap_or(0);
            let (mut x, mut y, mut lo, mut hi) = (vec![], vec![], vec![], vec![]);
            for i in 0..points {
                let (m, h) = mean_ci95(&curves.iter().map(|c| c.1[i]).collect::<Vec<_>>());
                x.push(curves[0].0[i]);
                y.push(m);
                lo.push(m - h);
                hi.push(m + h);
            }
            series.push(Series {
                label: format!("{group} ({} runs)", done.len()),
                x,
                y,
                band: (done.len() > 1).then_some((lo, hi)),
            });
        }
        table.push(g);
    }
    std::fs::create_dir_all(out).map_err(|e| EvalError::Data {
        path: out.display().to_string(),
        message: e.to_string(),
    })?;
    atomic_write(&out.join("report.csv"), csv.as_bytes()).map_err(RunDirError::from)?;
    if !series.is_empty() {
        write_line_plot_with(
            &out.join("fig4-groups"),
            &LinePlot {
                title: "Reaching performance per group (mean and 95% interval over runs)",
                x_label: "episode",
                y_label: "%",
                series,
                y_range: Some((0.0, 100.0)),
            },
            &[crate::reach::paper_reaching()],
        )?;
    }
    Ok(table)
}
