//! The whole pipeline (`within-reach run`): stage 1 -> 2 -> 3 into one run directory, each stage
//! reading the previous one's artifacts, then the evaluation: the summary, Fig. 4 and Fig. 5.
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

use within_reach_eval::summary::{EvalOptions, Summary, evaluate_run};
use within_reach_learn::checkpoint::atomic_write;
use within_reach_sim::World;
use within_reach_stages::config::{Preset, resolve, to_toml};
use within_reach_stages::run_dir::{
    FixationRun, HandEyeRun, PipelineConfig, PipelineRun, ReachRun, RunDirError, STAGE_DONE, WHOLE_RUN, create_run_dir,
    files, has_checkpoint, run_dirs, stage_config,
};

use crate::stage::{StageRun, stage_name, train};
use crate::{Progress, RunError};

/// What `within-reach run` asks for.
#[derive(Debug, Clone)]
pub struct RunRequest<'a> {
    pub preset: Preset,
    /// A TOML file over the preset: tables `[fixation]`, `[hand_eye]`, `[reach]`.
    pub config: Option<&'a Path>,
    /// `key=value` overrides (`reach.episodes=2000`), applied last.
    pub sets: &'a [String],
    /// The seed of the (first) run; run k of several has `seed + k`.
    pub seed: u64,
    /// Independent runs: 1 trains into the directory itself, K > 1 into `run-1` ... `run-K`.
    pub runs: usize,
}

/// The pipeline's config a request describes, resolved and checked before any work.
pub fn prepare(req: &RunRequest<'_>) -> Result<PipelineConfig, RunError> {
    if req.runs == 0 {
        return Err(RunError::refused("--runs 0", "expected at least one run"));
    }
    let pipeline = resolve(&PipelineConfig::preset(req.preset), req.config, req.sets)?;
    pipeline.validate()?;
    Ok(pipeline)
}

/// The run directories of a request into `out`: `out` itself, or `out/run-1` ... `out/run-K`.
pub fn run_dirs_of(out: &Path, runs: usize) -> Vec<PathBuf> {
    if runs == 1 {
        vec![out.to_path_buf()]
    } else {
        (1..=runs).map(|k| out.join(format!("run-{k}"))).collect()
    }
}

/// Trains and evaluates every run of `req` into `out`, one after the other; `on_run` sees each
/// run as it starts (its directory and seed) and `on_summary` each run's summary as it ends.
/// Refused, with nothing changed, if `out` already holds a run.
pub fn run(
    out: &Path,
    req: &RunRequest<'_>,
    world: &World,
    progress: &mut dyn FnMut(Progress<'_>),
    on_run: &mut dyn FnMut(&Path, u64),
    on_summary: &mut dyn FnMut(&Path, &Summary),
) -> Result<Vec<PathBuf>, RunError> {
    let pipeline = prepare(req)?;
    if out.join(files::CONFIG).exists() || out.join("run-1").exists() {
        return Err(RunError::refused(
            format!("--out {}", out.display()),
            format!(
                "already holds a run; choose another directory (or `--resume {}` to continue it), nothing was changed",
                out.display()
            ),
        ));
    }
    let eval = EvalOptions::for_preset(req.preset);
    let dirs = run_dirs_of(out, req.runs);
    for (k, dir) in dirs.iter().enumerate() {
        let run = PipelineRun {
            seed: req.seed + k as u64,
            pipeline: pipeline.clone(),
        };
        on_run(dir, run.seed);
        let s = run_pipeline(dir, &run, world, &eval, progress)?;
        on_summary(dir, &s);
    }
    Ok(dirs)
}

/// Trains the three stages into `dir` (a new directory) and evaluates the run.
pub fn run_pipeline(
    dir: &Path,
    run: &PipelineRun,
    world: &World,
    eval: &EvalOptions,
    progress: &mut dyn FnMut(Progress<'_>),
) -> Result<Summary, RunError> {
    run.pipeline.validate()?;
    create_run_dir(dir)?;
    atomic_write(
        &dir.join(files::CONFIG),
        to_toml(run).map_err(RunDirError::from)?.as_bytes(),
    )?;
    train_stages(dir, run, world, progress)?;
    progress(Progress::Evaluating);
    Ok(evaluate_run(dir, world, eval)?)
}

/// Continues a killed [`run_pipeline`] in `dir`: finished stages are kept, an unfinished one
/// continues from its last checkpoint or, without one, is moved aside and trained again; then the
/// rest and the evaluation.
pub fn resume_pipeline(
    dir: &Path,
    world: &World,
    eval: &EvalOptions,
    progress: &mut dyn FnMut(Progress<'_>),
) -> Result<Summary, RunError> {
    let run = resumable(dir)?;
    for (stage, done) in STAGE_DONE {
        let d = dir.join(stage);
        if d.exists() && !d.join(done).exists() && !has_checkpoint(&d) {
            let mut n = 1;
            while dir.join(format!("{stage}.interrupted-{n}")).exists() {
                n += 1;
            }
            let aside = dir.join(format!("{stage}.interrupted-{n}"));
            std::fs::rename(&d, &aside).map_err(|source| RunError::Io {
                path: d.clone(),
                context: format!("cannot move the unfinished stage aside to {}", aside.display()),
                source,
            })?;
        }
    }
    train_stages(dir, &run, world, progress)?;
    progress(Progress::Evaluating);
    Ok(evaluate_run(dir, world, eval)?)
}

/// The run `run --resume DIR` would continue: DIR's config, read and checked (refused, nothing
/// changed, when DIR is not a run directory of `within-reach run`).
pub fn resumable(dir: &Path) -> Result<PipelineRun, RunError> {
    if !dir.join(files::CONFIG).exists() {
        return Err(RunError::refused(
            format!("--resume {}", dir.display()),
            format!("no {} there, not a run directory of `within-reach run`", files::CONFIG),
        ));
    }
    let run: PipelineRun = stage_config(dir, WHOLE_RUN, "pipeline")?;
    run.pipeline.validate()?;
    Ok(run)
}

/// Trains every stage of `dir` that has not finished, in order, each from its stream.
fn train_stages(
    dir: &Path,
    run: &PipelineRun,
    world: &World,
    progress: &mut dyn FnMut(Progress<'_>),
) -> Result<(), RunError> {
    let p = &run.pipeline;
    let stages = [
        (
            "stage 1: object fixation",
            run_dirs::FIXATION,
            StageRun::Fixation(FixationRun {
                seed: run.stage_seed(1),
                fixation: p.fixation.clone(),
            }),
        ),
        (
            "stage 2: hand-eye",
            run_dirs::HAND_EYE,
            StageRun::HandEye(HandEyeRun {
                seed: run.stage_seed(2),
                from: run_dirs::FIXATION.into(),
                hand_eye: p.hand_eye.clone(),
            }),
        ),
        (
            "stage 3: reach",
            run_dirs::REACH,
            StageRun::Reach(ReachRun {
                seed: run.stage_seed(3),
                from: run_dirs::HAND_EYE.into(),
                reach: p.reach.clone(),
            }),
        ),
    ];
    for (name, sub, stage_run) in stages {
        let d = dir.join(sub);
        if d.join(files::SUMMARY).exists() {
            continue;
        }
        progress(Progress::Stage {
            name: &stage_name(name, &d),
            episodes: stage_run.episodes(),
        });
        train(&d, &stage_run, has_checkpoint(&d), world, progress)?;
    }
    Ok(())
}
