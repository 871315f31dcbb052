//! One stage of the paper into its directory: `within-reach train fixation|hand-eye|reach`, its
//! `--resume`, and each stage of `within-reach run`, all through [`train`].

use std::collections::VecDeque;
use std::path::{Path, PathBuf};

use within_reach_eval::fixation::{OracleLocaliser, write_policy_curves};
use within_reach_eval::reach::{BackgroundLabeller, Labeller, ReachLog, read_reach_log, write_reach_curves};
use within_reach_learn::checkpoint::latest_checkpoint;
use within_reach_sim::World;
use within_reach_stages::config::{Preset, resolve};
use within_reach_stages::fixation::{EpisodeMetrics, FixationConfig, RewardSource};
use within_reach_stages::hand_eye::{FEW_PAIRS, HandEyeConfig, HandEyeEpisode};
use within_reach_stages::perception::ObjectLocaliser;
use within_reach_stages::reach::{ReachConfig, ReachEpisode};
use within_reach_stages::run_dir::{
    self, FixationRun, HandEyeRun, ReachRun, files, hand_eye_files, has_checkpoint, reach_files, stage_config,
};

use crate::{Progress, RunError};

/// The paper's three stages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    Fixation,
    HandEye,
    Reach,
}

impl Stage {
    /// How the stage is named to people: `stage 1 (fixation)`.
    pub fn title(self) -> &'static str {
        match self {
            Stage::Fixation => "stage 1 (fixation)",
            Stage::HandEye => "stage 2 (hand-eye)",
            Stage::Reach => "stage 3 (reach)",
        }
    }

    /// How a directory of the stage is named in errors.
    fn kind(self) -> &'static str {
        match self {
            Stage::Fixation => "stage-1 (fixation)",
            Stage::HandEye => "stage-2 (hand-eye)",
            Stage::Reach => "stage-3 (reach)",
        }
    }

    /// The table of the stage's config in its `config.toml`.
    fn table(self) -> &'static str {
        match self {
            Stage::Fixation => "fixation",
            Stage::HandEye => "hand_eye",
            Stage::Reach => "reach",
        }
    }

    /// The command that evaluates a directory of the stage, if there is one.
    fn eval_command(self) -> Option<&'static str> {
        match self {
            Stage::Fixation => Some("within-reach eval fixation"),
            Stage::HandEye => Some("within-reach eval hand-eye"),
            Stage::Reach => None,
        }
    }
}

/// A stage's run as its directory's `config.toml` holds it: the seed, where the previous stage
/// is, the resolved config.
#[derive(Debug, Clone)]
pub enum StageRun {
    Fixation(FixationRun),
    HandEye(HandEyeRun),
    Reach(ReachRun),
}

impl StageRun {
    pub fn stage(&self) -> Stage {
        match self {
            StageRun::Fixation(_) => Stage::Fixation,
            StageRun::HandEye(_) => Stage::HandEye,
            StageRun::Reach(_) => Stage::Reach,
        }
    }

    /// Training episodes.
    pub fn episodes(&self) -> usize {
        match self {
            StageRun::Fixation(r) => r.fixation.episodes,
            StageRun::HandEye(r) => r.hand_eye.episodes,
            StageRun::Reach(r) => r.reach.episodes,
        }
    }

    /// Where the previous stage is and what the stage will do, for the line announcing it.
    pub fn describe(&self) -> String {
        match self {
            StageRun::Fixation(r) => format!("({} episodes, reward {:?})", r.fixation.episodes, r.fixation.reward),
            StageRun::HandEye(r) => format!(
                "from {} ({} episodes, policy from {:?})",
                r.from, r.hand_eye.episodes, r.hand_eye.init
            ),
            StageRun::Reach(r) => format!(
                "from {} ({} episodes of at most {} steps)",
                r.from, r.reach.episodes, r.reach.max_steps
            ),
        }
    }
}

/// What `within-reach train <stage>` asks for.
#[derive(Debug, Clone)]
pub struct TrainRequest<'a> {
    pub stage: Stage,
    pub preset: Preset,
    /// A TOML file over the preset: the stage's keys, or a run directory's `config.toml`.
    pub config: Option<&'a Path>,
    /// `key=value` overrides, applied last.
    pub sets: &'a [String],
    pub seed: u64,
    /// The previous stage's directory (stages 2 and 3).
    pub from: Option<&'a Path>,
}

/// The run a train request describes, resolved and checked before any work: the config (preset,
/// file, overrides, range checks) and the previous stage's directory, which must be finished.
pub fn prepare(req: &TrainRequest<'_>) -> Result<StageRun, RunError> {
    let from = |needs: &str, file: &str, hint: &str| -> Result<PathBuf, RunError> {
        let from = req
            .from
            .ok_or_else(|| RunError::refused("--from", format!("{} needs {needs}", req.stage.title())))?;
        let what = format!("--from {}", from.display());
        if !from.join(file).exists() {
            return Err(RunError::refused(
                what,
                format!("not a {needs} (no {file}); train one with `{hint}`"),
            ));
        }
        std::fs::canonicalize(from).map_err(|source| RunError::Io {
            path: from.to_path_buf(),
            context: "--from: cannot resolve the path".into(),
            source,
        })
    };
    Ok(match req.stage {
        Stage::Fixation => {
            let fixation = resolve(&FixationConfig::preset(req.preset), req.config, req.sets)?;
            fixation.validate()?;
            StageRun::Fixation(FixationRun {
                seed: req.seed,
                fixation,
            })
        }
        Stage::HandEye => {
            let hand_eye = resolve(&HandEyeConfig::preset(req.preset), req.config, req.sets)?;
            hand_eye.validate()?;
            let from = from(
                "stage-1 directory",
                files::CONFIG,
                "within-reach train fixation --out DIR",
            )?;
            run_dir::check_fixation_dir(&from)?;
            StageRun::HandEye(HandEyeRun {
                seed: req.seed,
                from: from.display().to_string(),
                hand_eye,
            })
        }
        Stage::Reach => {
            let reach = resolve(&ReachConfig::preset(req.preset), req.config, req.sets)?;
            reach.validate()?;
            let from = from(
                "finished stage-2 directory",
                hand_eye_files::F_ETA,
                "within-reach train hand-eye --from STAGE1 --out DIR",
            )?;
            // the canonical path, as the loader gets it: stage 1 is found beside it
            run_dir::check_hand_eye_dir(&from)?;
            StageRun::Reach(ReachRun {
                seed: req.seed,
                from: from.display().to_string(),
                reach,
            })
        }
    })
}

/// The run of `train <stage> --resume DIR`: refused unless DIR holds an unfinished run of that
/// stage with a checkpoint and no other process works in it (nothing is changed then).
pub fn resumable(stage: Stage, dir: &Path) -> Result<StageRun, RunError> {
    let run = match stage {
        Stage::Fixation => StageRun::Fixation(stage_config(dir, stage.kind(), stage.table())?),
        Stage::HandEye => StageRun::HandEye(stage_config(dir, stage.kind(), stage.table())?),
        Stage::Reach => StageRun::Reach(stage_config(dir, stage.kind(), stage.table())?),
    };
    let what = format!("--resume {}", dir.display());
    let absolute = std::path::absolute(dir).unwrap_or_else(|_| dir.to_path_buf());
    if let Some(h) = absolute.ancestors().take(2).find_map(crate::lock::live_holder) {
        return Err(RunError::Locked {
            dir: dir.to_path_buf(),
            reason: format!(
                "in use by {}; wait for it to end or stop it, nothing was changed",
                h.describe()
            ),
        });
    }
    if dir.join(files::SUMMARY).exists() {
        return Err(RunError::refused(
            what,
            format!(
                "this run is finished ({} is there); nothing to resume, nothing was changed",
                files::SUMMARY
            ),
        ));
    }
    if latest_checkpoint(&dir.join(files::CHECKPOINTS))?.is_none() {
        return Err(RunError::refused(
            what,
            "no checkpoint there (the run was stopped before its first, which comes every \
             `checkpoint_every` episodes); nothing was changed: train it again into a new directory \
             (the same seed gives the same run)",
        ));
    }
    Ok(run)
}

/// What a finished stage reports.
#[derive(Debug, Clone)]
pub struct StageDone {
    /// One sentence of the stage's own figures and what it wrote.
    pub summary: String,
    /// The command to look at it next, if any.
    pub next: Option<String>,
}

/// The success rate over the last 100 of the values pushed so far.
fn running_rate(recent: &mut VecDeque<bool>, v: bool) -> f64 {
    recent.push_back(v);
    if recent.len() > 100 {
        recent.pop_front();
    }
    recent.iter().filter(|&&s| s).count() as f64 / recent.len() as f64
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|f| f.to_string_lossy().to_string())
        .unwrap_or_default()
}

/// Trains `run` into `dir`, or continues it from the last checkpoint there when `resume`, with
/// `dir` locked ([`crate::lock`]); then writes the stage's learning curves. Progress goes to `progress` (episodes, and a warning when
/// stage 2 kept fewer than [`FEW_PAIRS`] pairs).
pub fn train(
    dir: &Path,
    run: &StageRun,
    resume: bool,
    world: &World,
    progress: &mut dyn FnMut(Progress<'_>),
) -> Result<StageDone, RunError> {
    // the per-joint settings must fit this robot's arm before anything is written
    match run {
        StageRun::Fixation(_) => {}
        StageRun::HandEye(r) => r.hand_eye.check_body(world)?,
        StageRun::Reach(r) => {
            r.reach.for_body(world)?;
        }
    }
    let _lock = crate::lock::RunLock::acquire(dir)?;
    within_reach_stages::run_robot::keep_robot(dir, world)?;
    let mut recent = VecDeque::new();
    let next = run.stage().eval_command().map(|c| format!("{c} {}", dir.display()));
    match run {
        StageRun::Fixation(r) => {
            // the oracle's localiser as the reward only when the config asks for it (ref. [11]'s
            // comparison); the policy's input stays the robot's own either way
            let mut oracle = OracleLocaliser;
            let oracle_reward: Option<&mut dyn ObjectLocaliser> =
                (r.fixation.reward == RewardSource::Oracle).then_some(&mut oracle as _);
            let on_episode = |m: &EpisodeMetrics| {
                let rate = running_rate(&mut recent, m.perceived_success);
                progress(Progress::Episode {
                    done: m.episode + 1,
                    message: format!("perceived success {:.0}% (last 100)", 100.0 * rate),
                });
            };
            let outcome = if resume {
                run_dir::resume_fixation(dir, world, oracle_reward, on_episode)?
            } else {
                run_dir::train_fixation(dir, r, world, oracle_reward, on_episode)?
            };
            let curve = write_policy_curves(
                dir,
                "Stage 1: object fixation while learning (the robot's own perception)",
            )?;
            Ok(StageDone {
                summary: format!(
                    "done in {:.0} s: perceived success {:.1}% over the last 10% of episodes; wrote {}, {}, {}, {}",
                    outcome.wall_s,
                    100.0 * outcome.perceived_success_last10,
                    files::CONFIG,
                    files::METRICS,
                    files::POLICY,
                    file_name(&curve)
                ),
                next,
            })
        }
        StageRun::HandEye(r) => {
            let on_episode = |e: &HandEyeEpisode| {
                let rate = running_rate(&mut recent, e.policy.perceived_success);
                progress(Progress::Episode {
                    done: e.policy.episode + 1,
                    message: format!("perceived success {:.0}% (last 100), {} pairs", 100.0 * rate, e.pairs),
                });
            };
            let outcome = if resume {
                run_dir::resume_hand_eye(dir, world, on_episode)?
            } else {
                run_dir::train_hand_eye(dir, r, world, on_episode)?
            };
            let curve = write_policy_curves(
                dir,
                "Stage 2: hand fixation while learning (the robot's own perception)",
            )?;
            if outcome.pairs < FEW_PAIRS {
                progress(Progress::Warning(format!(
                    "stage 2 kept {} hand-eye pairs (fewer than {FEW_PAIRS}): f_eta, which stage 3's shaping \
                     reads, is fitted on little; more `episodes` give more, and `within-reach \
                     check` tells whether the hand and its finger motion are in view at q0, the centre \
                     of stage 2's arm domain",
                    outcome.pairs
                )));
            }
            Ok(StageDone {
                summary: format!(
                    "done in {:.0} s: perceived success {:.1}% over the last 10% of episodes, {} pairs, f_eta \
                     held-out rmse {:.2} deg (own pairs); wrote {}, {}, {}, {}, {}, {}",
                    outcome.wall_s,
                    100.0 * outcome.perceived_success_last10,
                    outcome.pairs,
                    outcome.f_eta_holdout_rmse_deg,
                    files::CONFIG,
                    files::METRICS,
                    files::POLICY,
                    hand_eye_files::F_ETA,
                    hand_eye_files::PAIRS,
                    file_name(&curve)
                ),
                next,
            })
        }
        StageRun::Reach(r) => {
            // the ground truth goes into metrics.csv beside the robot's own figures; it never
            // reaches the learner (its seed is the run's, so a resumed run labels as the
            // uninterrupted one)
            // on a thread of its own: the union of searches runs beside the episode's steps
            let mut label = BackgroundLabeller::new(Labeller::for_run(world, r.seed));
            let mut log = ReachLog::default();
            let on_episode = |m: &ReachEpisode| {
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
            let outcome = if resume {
                run_dir::resume_reach(dir, world, Some(&mut label), on_episode)?
            } else {
                run_dir::train_reach(dir, r, world, Some(&mut label), on_episode)?
            };
            let fig = write_reach_curves(dir)?;
            let f = read_reach_log(dir)?.last10();
            Ok(StageDone {
                summary: format!(
                    "done in {:.0} s ({} steps, {:.0} steps/s): over the last 10% of episodes, reaching \
                     performance {:.1}% ({} reachable), prediction error {:.1}%; wrote {}, {}, {}, {}, {}, {}",
                    outcome.wall_s,
                    outcome.steps,
                    outcome.steps_per_s,
                    100.0 * f.reaching_performance,
                    f.reachable,
                    100.0 * f.prediction_error,
                    files::CONFIG,
                    files::METRICS,
                    files::POLICY,
                    reach_files::RE_ALPHA,
                    reach_files::DATABASE,
                    file_name(&fig)
                ),
                next,
            })
        }
    }
}

/// `name`, with a note when the stage in `dir` continues from a checkpoint.
pub fn stage_name(name: &str, dir: &Path) -> String {
    if has_checkpoint(dir) {
        format!("{name} (resumed from its last checkpoint)")
    } else {
        name.to_string()
    }
}
