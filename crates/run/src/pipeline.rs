//! The whole pipeline (`within-reach run`): stage 1 -> 2 -> 3 into one run directory, each stage
//! reading the previous one's artifacts, then the evaluation: the summary, Fig. 4 and Fig. 5.
//!
//! A run directory:
//!
//! | path | what |
//! |---|---|
//! | `config.toml` | the seed and the three resolved configs, written before the first step |
//! | `robot/` | the robot trained on: its URDF and roles file ([`within_reach_stages::run_robot`]) |
//! | `fixation/` | stage 1 (`within-reach train fixation`'s layout) |
//! | `hand_eye/` | stage 2, `from = "fixation"` |
//! | `reach/` | stage 3, `from = "hand_eye"`, with `fig4.*` |
//! | `fig4.png/.svg/.csv` | reaching performance and prediction error against episodes |
//! | `fig5.png/.svg/.csv` | the reachability map of the table, the ground-truth borders (the map's object, the trained objects), hand hull |
//! | `evaluation.json` | the preset asked and the evaluation's options ([`Evaluation`]), written with `config.toml` |
//! | `greedy.json` | stage 3's policy without noise on the evaluation's placements, every episode (`within-reach eval reach --json`'s object) |
//! | `summary.json` | the headline figures ([`Summary`]), written last |
//! | `lock` | while a process works in it: who ([`crate::lock`]) |
//!
//! `--resume` skips the stages that finished (their `summary.json` exists); an unfinished stage
//! continues exactly from its last checkpoint (`<stage>/checkpoints/`, every
//! `<stage>.checkpoint_every` episodes); one killed before its first checkpoint is moved aside
//! to `<stage>.interrupted-<n>` (nothing is deleted) and trained again from its beginning, which
//! gives the same result since each stage's stream starts from its seed. The evaluation is the
//! one `evaluation.json` records, so a resumed run's `summary.json` and figures are the
//! uninterrupted run's (wall times apart). A finished run (its `summary.json` exists) is not
//! resumed: `within-reach eval DIR` evaluates it again.

use std::path::{Path, PathBuf};

use within_reach_eval::summary::{EVALUATION, EvalOptions, Evaluation, Summary, evaluate_run};
use within_reach_learn::checkpoint::atomic_write;
use within_reach_sim::World;
use within_reach_stages::config::{Preset, resolve, to_toml};
use within_reach_stages::run_dir::{
    FixationRun, HandEyeRun, PipelineConfig, PipelineRun, ReachRun, RunDirError, STAGE_DONE, WHOLE_RUN, create_run_dir,
    files, has_checkpoint, run_dirs, stage_config,
};

use crate::lock::RunLock;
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
    refuse_existing(out)?;
    // several runs: `out` is locked for all of them (each run's directory is locked inside it)
    let _lock = if req.runs > 1 {
        Some(RunLock::acquire(out)?)
    } else {
        None
    };
    refuse_existing(out)?;
    let eval = Evaluation::for_preset(req.preset);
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

fn refuse_existing(out: &Path) -> Result<(), RunError> {
    if out.join(files::CONFIG).exists() || out.join("run-1").exists() {
        return Err(RunError::refused(
            format!("--out {}", out.display()),
            format!(
                "already holds a run; choose another directory (or `--resume {}` to continue it), nothing was changed",
                out.display()
            ),
        ));
    }
    Ok(())
}

/// Trains the three stages into `dir` (a new directory, locked while it runs) and evaluates the
/// run as `eval` says (recorded in `evaluation.json` for later commands).
pub fn run_pipeline(
    dir: &Path,
    run: &PipelineRun,
    world: &World,
    eval: &Evaluation,
    progress: &mut dyn FnMut(Progress<'_>),
) -> Result<Summary, RunError> {
    run.pipeline.validate()?;
    // the per-joint settings must fit this robot's arm before anything is written
    run.pipeline.hand_eye.check_body(world)?;
    run.pipeline.reach.for_body(world)?;
    let _lock = RunLock::acquire(dir)?;
    create_run_dir(dir)?;
    within_reach_stages::run_robot::keep_robot(dir, world)?;
    atomic_write(
        &dir.join(files::CONFIG),
        to_toml(run).map_err(RunDirError::from)?.as_bytes(),
    )?;
    eval.save(dir)?;
    train_stages(dir, run, world, progress)?;
    progress(Progress::Evaluating);
    Ok(evaluate_run(dir, world, &eval.options)?)
}

/// How `dir` is evaluated: its `evaluation.json`, or (a run directory written before it was
/// recorded) the quick preset's, with a warning.
pub fn evaluation_of(dir: &Path, progress: &mut dyn FnMut(Progress<'_>)) -> Result<Evaluation, RunError> {
    Ok(match Evaluation::load(dir)? {
        Some(e) => e,
        None => {
            progress(Progress::Warning(format!(
                "{} has no {EVALUATION} (written before runs recorded their evaluation): evaluated with the \
                 quick preset's options",
                dir.display()
            )));
            Evaluation::for_preset(Preset::Quick)
        }
    })
}

/// What [`run_if_needed`] did.
#[derive(Debug, Clone)]
pub enum IfNeeded {
    /// The run was finished already: left as it was.
    Done,
    /// The run was started, or resumed, and finished: its summary.
    Ran { resumed: bool, summary: Box<Summary> },
}

/// `within-reach run --if-needed` (each line of a sweep's manifest): the run `req` asks for in
/// `out`, whatever state `out` is in. A finished run is left as it is; an unfinished one (killed,
/// stopped, preempted) is resumed exactly; a missing one is started. A directory holding another
/// run (another seed or config) is refused, naming the first difference. A failure other than a
/// stop or a lock held by another process is recorded in `out/failed.txt` for `sweep --status`.
pub fn run_if_needed(
    out: &Path,
    req: &RunRequest<'_>,
    world: &World,
    progress: &mut dyn FnMut(Progress<'_>),
) -> Result<IfNeeded, RunError> {
    if req.runs != 1 {
        return Err(RunError::refused("--if-needed", "runs one run: not with --runs"));
    }
    let wanted = PipelineRun {
        seed: req.seed,
        pipeline: prepare(req)?,
    };
    let failed = out.join(crate::sweep::FAILED_FILE);
    let result = (|| {
        if out.join(files::CONFIG).exists() {
            let found: PipelineRun = stage_config(out, WHOLE_RUN, "pipeline")?;
            if found != wanted {
                return Err(RunError::refused(
                    format!("--out {}", out.display()),
                    format!(
                        "holds another run: {}; nothing was changed",
                        first_difference(&found, &wanted)
                    ),
                ));
            }
            if crate::sweep::finished(out) {
                return Ok(IfNeeded::Done);
            }
            let _ = std::fs::remove_file(&failed);
            let summary = resume_pipeline(out, world, progress)?;
            return Ok(IfNeeded::Ran {
                resumed: true,
                summary: Box::new(summary),
            });
        }
        let _ = std::fs::remove_file(&failed);
        let summary = run_pipeline(out, &wanted, world, &Evaluation::for_preset(req.preset), progress)?;
        Ok(IfNeeded::Ran {
            resumed: false,
            summary: Box::new(summary),
        })
    })();
    if let Err(e) = &result
        && !e.is_stop()
        && !matches!(e, RunError::Locked { .. })
        && out.is_dir()
    {
        let mut text = e.to_string();
        let mut cause = std::error::Error::source(e);
        while let Some(c) = cause {
            text.push_str(&format!("\n  caused by: {c}"));
            cause = c.source();
        }
        let _ = atomic_write(&failed, (text + "\n").as_bytes());
    }
    result
}

/// The first key whose value differs between two runs' configs, as `key: a (found) vs b (asked)`.
fn first_difference(found: &PipelineRun, wanted: &PipelineRun) -> String {
    fn walk(a: &toml::Value, b: &toml::Value, key: &str) -> Option<String> {
        match (a, b) {
            (toml::Value::Table(x), toml::Value::Table(y)) => {
                let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
                keys.sort();
                keys.dedup();
                keys.into_iter().find_map(|k| {
                    let sub = if key.is_empty() {
                        k.clone()
                    } else {
                        format!("{key}.{k}")
                    };
                    match (x.get(k), y.get(k)) {
                        (Some(p), Some(q)) => walk(p, q, &sub),
                        (p, q) => Some(format!(
                            "`{sub}` is {} there, {} asked",
                            p.map_or("unset".into(), |v| v.to_string()),
                            q.map_or("unset".into(), |v| v.to_string())
                        )),
                    }
                })
            }
            _ if a != b => Some(format!("`{key}` is {a} there, {b} asked")),
            _ => None,
        }
    }
    let (a, b) = (toml::Value::try_from(found), toml::Value::try_from(wanted));
    match (a, b) {
        (Ok(a), Ok(b)) => walk(&a, &b, "").unwrap_or_else(|| "the configs differ".into()),
        _ => "the configs differ".into(),
    }
}

/// `within-reach eval DIR`: evaluates the finished run in `dir` again (locked meanwhile) with the
/// options it recorded, or `options` when given; rewrites `summary.json` and the figures.
pub fn evaluate(
    dir: &Path,
    world: &World,
    options: Option<&EvalOptions>,
    progress: &mut dyn FnMut(Progress<'_>),
) -> Result<Summary, RunError> {
    if !dir.join(files::CONFIG).exists() {
        return Err(RunError::refused(
            dir.display().to_string(),
            format!("no {} there, not a run directory of `within-reach run`", files::CONFIG),
        ));
    }
    let _lock = RunLock::acquire(dir)?;
    let options = match options {
        Some(o) => o.clone(),
        None => evaluation_of(dir, progress)?.options,
    };
    progress(Progress::Evaluating);
    Ok(evaluate_run(dir, world, &options)?)
}

/// Continues a killed [`run_pipeline`] in `dir`: finished stages are kept, an unfinished one
/// continues from its last checkpoint or, without one, is moved aside and trained again; then the
/// rest and the evaluation.
pub fn resume_pipeline(dir: &Path, world: &World, progress: &mut dyn FnMut(Progress<'_>)) -> Result<Summary, RunError> {
    let _lock = RunLock::acquire(dir)?;
    let run = resumable(dir)?;
    within_reach_stages::run_robot::keep_robot(dir, world)?;
    let eval = evaluation_of(dir, progress)?;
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
    Ok(evaluate_run(dir, world, &eval.options)?)
}

/// The run `run --resume DIR` would continue: DIR's config, read and checked (refused, nothing
/// changed, when DIR is not a run directory of `within-reach run`, when its run is finished, or
/// while another process works in it).
pub fn resumable(dir: &Path) -> Result<PipelineRun, RunError> {
    let what = format!("--resume {}", dir.display());
    if !dir.join(files::CONFIG).exists() {
        let hint = if dir.join("run-1").join(files::CONFIG).exists() {
            format!(
                "; it holds several runs: resume each one (`--resume {}`)",
                dir.join("run-1").display()
            )
        } else {
            String::new()
        };
        return Err(RunError::refused(
            what,
            format!(
                "no {} there, not a run directory of `within-reach run`{hint}",
                files::CONFIG
            ),
        ));
    }
    if let Some(h) = crate::lock::live_holder(dir) {
        return Err(RunError::Locked {
            dir: dir.to_path_buf(),
            reason: format!(
                "in use by {}; wait for it to end or stop it, nothing was changed",
                h.describe()
            ),
        });
    }
    let stages_done = STAGE_DONE
        .iter()
        .all(|(stage, done)| dir.join(stage).join(done).exists());
    if dir.join(files::SUMMARY).exists() && stages_done {
        return Err(RunError::refused(
            what,
            format!(
                "this run is finished ({} is there); nothing to resume, nothing was changed (`within-reach eval {}` \
                 evaluates it again)",
                files::SUMMARY,
                dir.display()
            ),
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
