//! Stages as run directories: each stage writes its resolved config before the first step, its
//! per-episode metrics as it goes, and its checkpoints at the end; the next stage reads them.
//!
//! A stage-1 directory (`within-reach train fixation --out DIR`):
//!
//! | file | what |
//! |---|---|
//! | `config.toml` | the seed and the resolved [`FixationConfig`], written first |
//! | `metrics.csv` | one row per training episode ([`EpisodeMetrics`]), flushed as it goes |
//! | `localiser.json`, `localiser.safetensors` | the anomaly localiser's settings and autoencoder (a background memory is recorded again at load) |
//! | `policy.safetensors` | pi_fix: the DDPG actor, critic, targets and Adam states |
//! | `checkpoints/` | while it runs: the last checkpoint (agent, replay, random stream, counters) |
//! | `learning_curve.png/.svg` | written by the evaluation crate from `metrics.csv` |

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use within_reach_learn::checkpoint::{atomic_write, load_json, save_json};
use within_reach_learn::{Ddpg, LearnError};
use within_reach_sim::World;

use crate::config::{ConfigError, Preset, from_toml_file, to_toml};
use crate::fixation::{ActorInput, EpisodeMetrics, FixationConfig, FixationPolicy, PolicyState, RewardSource, train};
use crate::perception::{AnomalyConfig, AnomalyLocaliser, BackgroundModel, Foreground, ObjectLocaliser};

/// File names inside a stage directory.
pub mod files {
    pub const CONFIG: &str = "config.toml";
    pub const METRICS: &str = "metrics.csv";
    pub const LOCALISER: &str = "localiser.safetensors";
    pub const LOCALISER_CONFIG: &str = "localiser.json";
    pub const POLICY: &str = "policy.safetensors";
    pub const CURVE: &str = "learning_curve";
    /// The last checkpoint of a running stage (removed when it finishes).
    pub const CHECKPOINTS: &str = "checkpoints";
    /// Written last: the stage is finished.
    pub const SUMMARY: &str = "summary.json";
}

impl From<within_reach_sim::SimError> for RunDirError {
    fn from(e: within_reach_sim::SimError) -> Self {
        RunDirError::Sim(Box::new(e))
    }
}

/// What went wrong running or reading a stage directory.
#[derive(Debug, thiserror::Error)]
pub enum RunDirError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Learn(#[from] LearnError),
    /// The robot a run keeps could not be read or built (boxed: the error stays small).
    #[error(transparent)]
    Sim(Box<within_reach_sim::SimError>),
    /// A run or stage asked to continue on a robot other than the one it trained on: `--robot
    /// X: DIR was trained on another robot (...): the first difference`.
    #[error("{0}; leave --robot out to use the run's own copy, nothing was changed")]
    OtherRobot(String),
    /// A file or directory could not be read, written or created.
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A file holds something other than what this module wrote.
    #[error("{path}: {message}")]
    Data { path: String, message: String },
    #[error("`{path}` already holds a run (its {file} exists); choose another --out, nothing was changed")]
    Exists { path: String, file: String },
    #[error("`{path}` is not a finished {stage} directory: {file} is missing")]
    Missing { path: String, stage: String, file: String },
    #[error("`{path}` holds {found}, not a {stage} directory")]
    WrongStage { path: String, stage: String, found: String },
    #[error("`{path}` was trained with reward = {found:?}, but this needs {wanted:?}")]
    Reward {
        path: String,
        found: RewardSource,
        wanted: RewardSource,
    },
}

fn io_err(path: &Path, source: std::io::Error) -> RunDirError {
    RunDirError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn data_err(path: &Path, message: impl std::fmt::Display) -> RunDirError {
    RunDirError::Data {
        path: path.display().to_string(),
        message: message.to_string(),
    }
}

/// A stage-1 run: its seed and its config (what `config.toml` holds).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FixationRun {
    /// Seed of the run's one random stream (localiser views, weights, placements, noise).
    pub seed: u64,
    /// The stage's config.
    pub fixation: FixationConfig,
}

/// Creates `dir` for a new run; refuses one that already holds a run's config.
pub fn create_run_dir(dir: &Path) -> Result<(), RunDirError> {
    let config = dir.join(files::CONFIG);
    if config.exists() {
        return Err(RunDirError::Exists {
            path: dir.display().to_string(),
            file: files::CONFIG.into(),
        });
    }
    std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))
}

/// Per-episode rows of a CSV file, flushed row by row so a killed run keeps its history.
pub struct CsvLog {
    out: BufWriter<File>,
    path: PathBuf,
    /// The first failed write of [`CsvLog::record`], reported by [`CsvLog::finish`].
    failed: Option<RunDirError>,
}

impl CsvLog {
    /// Creates `path` with the `header` row.
    pub fn create(path: &Path, header: &[&str]) -> Result<Self, RunDirError> {
        let f = File::create(path).map_err(|e| io_err(path, e))?;
        let mut log = CsvLog {
            out: BufWriter::new(f),
            path: path.to_path_buf(),
            failed: None,
        };
        log.row(header.iter().map(|s| s.to_string()))?;
        Ok(log)
    }

    /// Opens `path` (a log this module wrote) to append rows.
    pub fn append(path: &Path) -> Result<Self, RunDirError> {
        let f = std::fs::OpenOptions::new()
            .append(true)
            .open(path)
            .map_err(|e| io_err(path, e))?;
        Ok(CsvLog {
            out: BufWriter::new(f),
            path: path.to_path_buf(),
            failed: None,
        })
    }

    /// Appends one row.
    pub fn row(&mut self, cells: impl IntoIterator<Item = String>) -> Result<(), RunDirError> {
        let line = cells.into_iter().collect::<Vec<_>>().join(",");
        writeln!(self.out, "{line}")
            .and_then(|_| self.out.flush())
            .map_err(|e| io_err(&self.path, e))
    }

    /// Appends one row from inside a training loop's episode callback, which cannot return an
    /// error: the first failure is kept (later rows are not written) for [`CsvLog::finish`].
    pub fn record(&mut self, cells: impl IntoIterator<Item = String>) {
        if self.failed.is_none()
            && let Err(e) = self.row(cells)
        {
            self.failed = Some(e);
        }
    }

    /// The first failure of [`CsvLog::record`], if any.
    pub fn finish(self) -> Result<(), RunDirError> {
        self.failed.map_or(Ok(()), Err)
    }
}

/// The share of successes over the last tenth of `successes` (at least one episode).
fn last_tenth_rate(successes: &[bool]) -> f64 {
    let tail = successes.len().div_ceil(10).max(1);
    let last = &successes[successes.len().saturating_sub(tail)..];
    last.iter().filter(|&&s| s).count() as f64 / last.len().max(1) as f64
}

/// The columns of stage 1's `metrics.csv`.
pub const FIXATION_COLUMNS: [&str; 8] = [
    "episode",
    "steps",
    "return",
    "perceived_success",
    "perceived_error_px",
    "critic_loss",
    "mean_q",
    "wall_s",
];

fn fixation_row(m: &EpisodeMetrics) -> Vec<String> {
    vec![
        m.episode.to_string(),
        m.steps.to_string(),
        format!("{:.5}", m.episode_return),
        (m.perceived_success as u8).to_string(),
        format!("{:.3}", m.perceived_error_px),
        format!("{:.6}", m.critic_loss),
        format!("{:.5}", m.mean_q),
        format!("{:.3}", m.wall_s),
    ]
}

/// What a finished stage-1 run reports.
#[derive(Debug, Clone, Serialize)]
pub struct FixationOutcome {
    pub episodes: usize,
    /// The robot's own success rate over the last 10% of training episodes.
    pub perceived_success_last10: f64,
    pub localiser_mse: f32,
    pub wall_s: f64,
}

/// Trains stage 1 into `dir`: writes `config.toml`, trains the anomaly localiser (always: later
/// stages use it to decide when a fixation is done), then pi_fix with the reward from
/// `oracle_reward` when the config says `reward = oracle` (the caller, the evaluation crate's
/// user, builds it) or from the anomaly localiser. `on_episode` sees each episode's metrics after
/// its CSV row is written.
pub fn train_fixation(
    dir: &Path,
    run: &FixationRun,
    world: &World,
    oracle_reward: Option<&mut dyn ObjectLocaliser>,
    on_episode: impl FnMut(&EpisodeMetrics),
) -> Result<FixationOutcome, RunDirError> {
    run.fixation.validate()?;
    check_reward(dir, run, oracle_reward.is_some())?;
    create_run_dir(dir)?;
    let config_path = dir.join(files::CONFIG);
    atomic_write(&config_path, to_toml(run)?.as_bytes())?;
    let start = std::time::Instant::now();
    let mut rng = ChaCha8Rng::seed_from_u64(run.seed);
    let (localiser, localiser_mse) = AnomalyLocaliser::train(world, &run.fixation.anomaly, &mut rng)?;
    localiser.save(&dir.join(files::LOCALISER))?;
    save_json(&dir.join(files::LOCALISER_CONFIG), &localiser.config)?;
    let setup_s = start.elapsed().as_secs_f64();
    fixation_loop(
        dir,
        run,
        world,
        localiser,
        localiser_mse,
        oracle_reward,
        rng,
        (None, setup_s),
        on_episode,
    )
}

/// Continues a killed [`train_fixation`] in `dir` exactly from its last checkpoint (agent, replay
/// buffer, random stream, counters; the localiser from its files); `metrics.csv` is cut back to
/// the checkpoint's episode and the finished stage is the one that was never interrupted (but for
/// the wall times). An error if `dir` holds no checkpoint.
pub fn resume_fixation(
    dir: &Path,
    world: &World,
    oracle_reward: Option<&mut dyn ObjectLocaliser>,
    on_episode: impl FnMut(&EpisodeMetrics),
) -> Result<FixationOutcome, RunDirError> {
    let stage = "stage-1 (fixation)";
    let run: FixationRun = stage_config(dir, stage, "fixation")?;
    run.fixation.validate()?;
    check_reward(dir, &run, oracle_reward.is_some())?;
    let (state, side) = load_policy_checkpoint(dir, &run.fixation.ddpg)?;
    let localiser = load_localiser(dir, world)?;
    let mse = f32::from_bits(side.localiser_mse_bits);
    fixation_loop(
        dir,
        &run,
        world,
        localiser,
        mse,
        oracle_reward,
        side.rng,
        (Some(state), side.setup_s),
        on_episode,
    )
}

/// The reward the config asks for must be the one given: an oracle localiser exactly when
/// `reward = oracle`.
fn check_reward(dir: &Path, run: &FixationRun, oracle_given: bool) -> Result<(), RunDirError> {
    let wanted = run.fixation.reward;
    if (wanted == RewardSource::Oracle) != oracle_given {
        return Err(RunDirError::Reward {
            path: dir.display().to_string(),
            found: if oracle_given {
                RewardSource::Oracle
            } else {
                RewardSource::Anomaly
            },
            wanted,
        });
    }
    Ok(())
}

/// A checkpoint's side file for stages 1 and 2: the counters, the random stream, the last losses
/// and stage 2's pair collection.
#[derive(Serialize, Deserialize)]
struct PolicyCheckpoint {
    next_episode: usize,
    rng: ChaCha8Rng,
    /// critic loss and mean Q as f32 bits (NaN before the first update, which JSON cannot hold).
    losses_bits: [u32; 2],
    /// Seconds the stage spent before its first episode (for the summary's wall time).
    setup_s: f64,
    /// Stage 1: the localiser's training error (for the summary), as f32 bits (NaN in stage 2).
    localiser_mse_bits: u32,
    /// Stage 2: the pairs so far and the success window.
    collection: Option<PairCollection>,
}

/// Writes `<dir>/checkpoints/episode-N/` and keeps only it.
fn save_policy_checkpoint(
    dir: &Path,
    st: &PolicyState,
    rng: &ChaCha8Rng,
    (setup_s, localiser_mse): (f64, f32),
    collection: Option<&PairCollection>,
) -> within_reach_learn::Result<()> {
    use within_reach_learn::checkpoint::CheckpointWriter;
    let root = dir.join(files::CHECKPOINTS);
    let ck = CheckpointWriter::begin(&root, &format!("episode-{:08}", st.next_episode))?;
    st.agent.save(&ck.path("agent.safetensors"))?;
    st.replay.save(&ck.path("replay.safetensors"))?;
    save_json(
        &ck.path("state.json"),
        &PolicyCheckpoint {
            next_episode: st.next_episode,
            rng: rng.clone(),
            losses_bits: [st.critic_loss.to_bits(), st.mean_q.to_bits()],
            setup_s,
            localiser_mse_bits: localiser_mse.to_bits(),
            collection: collection.cloned(),
        },
    )?;
    keep_only(&root, &ck.commit()?);
    Ok(())
}

/// Removes every checkpoint under `root` but `done` (the one just committed).
fn keep_only(root: &Path, done: &Path) {
    if let Ok(entries) = std::fs::read_dir(root) {
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() && p != done {
                let _ = std::fs::remove_dir_all(&p);
            }
        }
    }
}

/// The last checkpoint of the stage in `dir`: the loop's state and the side file.
fn load_policy_checkpoint(
    dir: &Path,
    ddpg: &within_reach_learn::DdpgConfig,
) -> Result<(PolicyState, PolicyCheckpoint), RunDirError> {
    let root = dir.join(files::CHECKPOINTS);
    let ck = within_reach_learn::checkpoint::latest_checkpoint(&root)?.ok_or_else(|| RunDirError::Missing {
        path: dir.display().to_string(),
        stage: "checkpointed".into(),
        file: format!("{}/LATEST", files::CHECKPOINTS),
    })?;
    let side: PolicyCheckpoint = load_json(&ck.join("state.json"))?;
    let state = PolicyState {
        next_episode: side.next_episode,
        agent: Ddpg::load(&ck.join("agent.safetensors"), ddpg)?,
        replay: within_reach_learn::ReplayBuffer::load(&ck.join("replay.safetensors"))?,
        critic_loss: f32::from_bits(side.losses_bits[0]),
        mean_q: f32::from_bits(side.losses_bits[1]),
    };
    Ok((state, side))
}

/// Opens a stage's `metrics.csv` for its loop: created with `columns` for a fresh stage, or cut
/// back to the first `next` episodes for a resumed one (whose rows are returned).
fn open_metrics(
    metrics: &Path,
    columns: &[&str],
    resume_at: Option<usize>,
) -> Result<(CsvLog, Vec<Vec<f64>>), RunDirError> {
    let Some(next) = resume_at else {
        return Ok((CsvLog::create(metrics, columns)?, Vec::new()));
    };
    // keep the rows of the episodes the checkpoint covers, drop the ones after it
    let text = std::fs::read_to_string(metrics).map_err(|e| io_err(metrics, e))?;
    let kept: Vec<&str> = text.lines().take(1 + next).collect();
    if kept.len() != 1 + next {
        return Err(data_err(
            metrics,
            format!(
                "holds {} episodes, fewer than the checkpoint's {next}",
                kept.len().saturating_sub(1)
            ),
        ));
    }
    let kept = kept.join("\n") + "\n";
    let (_, rows) = parse_csv(&kept, metrics)?;
    atomic_write(metrics, kept.as_bytes())?;
    Ok((CsvLog::append(metrics)?, rows))
}

/// Stage 1's policy loop into `dir` (config and localiser already written), fresh or resumed.
#[allow(clippy::too_many_arguments)]
fn fixation_loop(
    dir: &Path,
    run: &FixationRun,
    world: &World,
    mut localiser: AnomalyLocaliser,
    localiser_mse: f32,
    oracle_reward: Option<&mut dyn ObjectLocaliser>,
    mut rng: ChaCha8Rng,
    (resume, setup_s): (Option<PolicyState>, f64),
    mut on_episode: impl FnMut(&EpisodeMetrics),
) -> Result<FixationOutcome, RunDirError> {
    let start = std::time::Instant::now();
    let col = |name: &str| {
        FIXATION_COLUMNS
            .iter()
            .position(|c| *c == name)
            .expect("a stage-1 column")
    };
    let resume_at = resume.as_ref().map(|st| st.next_episode);
    let (mut log, rows) = open_metrics(&dir.join(files::METRICS), &FIXATION_COLUMNS, resume_at)?;
    let mut successes: Vec<bool> = rows.iter().map(|r| r[col("perceived_success")] > 0.5).collect();
    // (at most a million ahead: a huge `episodes` grows as it goes rather than failing here)
    successes.reserve(run.fixation.episodes.min(1 << 20));
    // the episodes' wall clock continues from the checkpoint's last row
    let wall0 = rows.last().map_or(0.0, |r| r[col("wall_s")]);
    // an `anomaly` actor sees through the robot's own memory of the empty scene, whichever
    // localiser gives the reward
    let foreground = Foreground::of(&localiser);
    let reward_localiser: &mut dyn ObjectLocaliser = match oracle_reward {
        Some(o) => o,
        None => &mut localiser,
    };
    let mut hook =
        |st: &PolicyState, rng: &ChaCha8Rng| save_policy_checkpoint(dir, st, rng, (setup_s, localiser_mse), None);
    let policy = train(
        world,
        &run.fixation,
        reward_localiser,
        foreground,
        &mut rng,
        resume,
        Some(&mut hook),
        |m| {
            let mut m = m.clone();
            m.wall_s += wall0;
            log.record(fixation_row(&m));
            successes.push(m.perceived_success);
            on_episode(&m);
        },
    )?;
    log.finish()?;
    policy.agent.save(&dir.join(files::POLICY))?;
    let outcome = FixationOutcome {
        episodes: successes.len(),
        perceived_success_last10: last_tenth_rate(&successes),
        localiser_mse,
        wall_s: setup_s + wall0 + start.elapsed().as_secs_f64(),
    };
    save_json(&dir.join(files::SUMMARY), &outcome)?;
    // the final artifacts supersede the checkpoints
    let _ = std::fs::remove_dir_all(dir.join(files::CHECKPOINTS));
    Ok(outcome)
}

/// A finished stage-1 directory, loaded.
pub struct FixationArtifacts {
    pub run: FixationRun,
    pub localiser: AnomalyLocaliser,
    pub policy: FixationPolicy,
}

fn require(dir: &Path, file: &str, stage: &str) -> Result<PathBuf, RunDirError> {
    let p = dir.join(file);
    if p.exists() {
        Ok(p)
    } else {
        Err(RunDirError::Missing {
            path: dir.display().to_string(),
            stage: stage.into(),
            file: file.into(),
        })
    }
}

/// Reads the `config.toml` of a `stage` directory whose top-level table is `table` (`fixation`,
/// `hand_eye`, `reach`, or `pipeline` for a whole run); a directory of another stage, or a whole
/// run's, is named as such rather than reported as a config with unknown fields.
pub fn stage_config<T: serde::de::DeserializeOwned>(dir: &Path, stage: &str, table: &str) -> Result<T, RunDirError> {
    let path = require(dir, files::CONFIG, stage)?;
    if let Some(tables) = std::fs::read_to_string(&path)
        .ok()
        .and_then(|t| toml::from_str::<toml::Table>(&t).ok())
        && !tables.contains_key(table)
    {
        let has = |k: &str| tables.contains_key(k);
        let found = if has("pipeline") {
            Some(format!(
                "a whole run of `within-reach run` (its stage directories are {0}/fixation, {0}/hand_eye and {0}/reach)",
                dir.display()
            ))
        } else if has("hand_eye") {
            Some("a stage-2 (hand-eye) run".to_string())
        } else if has("reach") {
            Some("a stage-3 (reach) run".to_string())
        } else if has("fixation") {
            Some("a stage-1 (fixation) run".to_string())
        } else {
            None
        };
        if let Some(found) = found {
            return Err(RunDirError::WrongStage {
                path: dir.display().to_string(),
                stage: stage.into(),
                found,
            });
        }
    }
    Ok(from_toml_file(&path)?)
}

/// Loads the anomaly localiser of a stage-1 directory (a background memory is recorded again
/// from `world`).
fn load_localiser(dir: &Path, world: &World) -> Result<AnomalyLocaliser, RunDirError> {
    let stage = "stage-1 (fixation)";
    let loc_cfg: AnomalyConfig = load_json(&require(dir, files::LOCALISER_CONFIG, stage)?)?;
    let loc_path = match loc_cfg.model {
        BackgroundModel::Autoencoder => require(dir, files::LOCALISER, stage)?,
        BackgroundModel::Memory => dir.join(files::LOCALISER),
    };
    Ok(AnomalyLocaliser::load(&loc_path, &loc_cfg, world)?)
}

/// Checks, without loading the weights or recording a memory, that `dir` looks like a finished
/// stage-1 directory: its config parses and validates, and the localiser's settings and the
/// policy are there. Lets a command refuse a wrong `--from` before it announces any work;
/// [`load_fixation`] still checks everything it reads.
pub fn check_fixation_dir(dir: &Path) -> Result<FixationRun, RunDirError> {
    let stage = "stage-1 (fixation)";
    let run: FixationRun = stage_config(dir, stage, "fixation")?;
    run.fixation.validate()?;
    let loc_cfg: AnomalyConfig = load_json(&require(dir, files::LOCALISER_CONFIG, stage)?)?;
    if loc_cfg.model == BackgroundModel::Autoencoder {
        require(dir, files::LOCALISER, stage)?;
    }
    require(dir, files::POLICY, stage)?;
    Ok(run)
}

/// Loads what [`train_fixation`] wrote (a background memory is recorded again from `world`).
pub fn load_fixation(dir: &Path, world: &World) -> Result<FixationArtifacts, RunDirError> {
    let stage = "stage-1 (fixation)";
    let run: FixationRun = stage_config(dir, stage, "fixation")?;
    run.fixation.validate()?;
    let localiser = load_localiser(dir, world)?;
    let agent = Ddpg::load(&require(dir, files::POLICY, stage)?, &run.fixation.ddpg)?;
    Ok(FixationArtifacts {
        policy: FixationPolicy::new(
            agent,
            run.fixation.downsample,
            run.fixation.actor_input,
            Foreground::of(&localiser),
        )?,
        run,
        localiser,
    })
}

/// Reads a metrics CSV back: the header and the rows as numbers (`NaN` where a cell is not one).
/// A row with another number of cells than the header (a file cut while a row was written, or
/// edited) is refused, naming the file and the line.
pub fn read_csv(path: &Path) -> Result<(Vec<String>, Vec<Vec<f64>>), RunDirError> {
    let text = std::fs::read_to_string(path).map_err(|e| io_err(path, e))?;
    parse_csv(&text, path)
}

fn parse_csv(text: &str, path: &Path) -> Result<(Vec<String>, Vec<Vec<f64>>), RunDirError> {
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .ok_or_else(|| data_err(path, "empty file, no header"))?
        .split(',')
        .map(str::to_string)
        .collect();
    let mut rows = Vec::new();
    for (i, l) in lines.enumerate() {
        if l.trim().is_empty() {
            continue;
        }
        let row: Vec<f64> = l.split(',').map(|c| c.trim().parse().unwrap_or(f64::NAN)).collect();
        // every row is written with its line's end: a last line without one was cut
        let torn = i + 2 == text.lines().count() && !text.ends_with('\n');
        if row.len() != header.len() || torn {
            return Err(data_err(
                path,
                format!(
                    "line {} has {} cells (the header {}){}",
                    i + 2,
                    row.len(),
                    header.len(),
                    if torn {
                        ": a torn last row (the file was cut while it was written); `--resume` the run, which \
                         cuts it back to its checkpoint, or remove the line"
                    } else {
                        ""
                    }
                ),
            ));
        }
        rows.push(row);
    }
    Ok((header, rows))
}

// ------------------------------------------------------------------------------------------
// Stage 2: hand-eye
// ------------------------------------------------------------------------------------------
//
// A stage-2 directory (`within-reach train hand-eye --from STAGE1_DIR --out DIR`):
//
// | file | what |
// |---|---|
// | `config.toml` | the seed, the stage-1 directory it starts from, the resolved [`HandEyeConfig`] |
// | `metrics.csv` | one row per episode: the policy's figures and the pairs kept so far |
// | `policy.safetensors` | the hand-fixation policy (DDPG agent) |
// | `f_eta.safetensors` | f_eta(q_robot) -> q_cam_virt |
// | `pairs.csv` | the pairs (q_robot, q_cam) f_eta was fitted on, in the order they came |
// | `summary.json` | episodes, pairs, f_eta's held-out error in the robot's own terms, wall time |

use crate::hand_eye::{HandEye, HandEyeConfig, HandEyeEpisode, HandEyePair, PairCollection, PolicyInit};
use within_reach_learn::Regressor;

/// Files of a stage-2 directory (besides [`files::CONFIG`], [`files::METRICS`], [`files::POLICY`]).
pub mod hand_eye_files {
    pub const F_ETA: &str = "f_eta.safetensors";
    pub const PAIRS: &str = "pairs.csv";
    pub const SUMMARY: &str = super::files::SUMMARY;
}

/// A stage-2 run: its seed, where stage 1 is, its config (what `config.toml` holds).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HandEyeRun {
    /// Seed of the run's random stream (arm poses, heads, noise, f_eta's weights).
    pub seed: u64,
    /// The stage-1 directory (pi_fix and, with `init = "stage1"`, the starting weights).
    pub from: String,
    /// The stage's config.
    pub hand_eye: HandEyeConfig,
}

/// The columns of stage 2's `metrics.csv`.
pub const HAND_EYE_COLUMNS: [&str; 9] = [
    "episode",
    "steps",
    "return",
    "perceived_success",
    "perceived_error_px",
    "critic_loss",
    "mean_q",
    "wall_s",
    "pairs",
];

/// What a finished stage-2 run reports (`summary.json`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct HandEyeOutcome {
    pub episodes: usize,
    pub pairs: usize,
    /// The robot's own success rate over the last 10% of episodes.
    pub perceived_success_last10: f64,
    /// f_eta's rmse on the held-out pairs, degrees (the robot's own measure: no oracle).
    pub f_eta_holdout_rmse_deg: f32,
    pub f_eta_train_mse: f32,
    pub wall_s: f64,
}

/// Resolves a run's `from` against the directory that holds it: absolute paths as they are,
/// relative ones from `dir`'s parent (how the pipeline writes them) or the working directory.
pub fn resolve_from(dir: &Path, from: &str) -> PathBuf {
    let p = Path::new(from);
    if p.is_absolute() {
        return p.to_path_buf();
    }
    match dir.parent().map(|parent| parent.join(p)) {
        Some(q) if q.exists() => q,
        _ => p.to_path_buf(),
    }
}

/// Trains stage 2 into `dir` from the stage-1 directory `run.from`.
pub fn train_hand_eye(
    dir: &Path,
    run: &HandEyeRun,
    world: &World,
    on_episode: impl FnMut(&HandEyeEpisode),
) -> Result<HandEyeOutcome, RunDirError> {
    run.hand_eye.validate()?;
    run.hand_eye.check_body(world)?;
    let stage1_dir = resolve_from(dir, &run.from);
    let stage1 = load_fixation(&stage1_dir, world)?;
    let (input1, input2) = (stage1.run.fixation.actor_input, run.hand_eye.actor_input);
    if run.hand_eye.init == PolicyInit::Stage1 && input1 != input2 {
        return Err(LearnError::InvalidConfig {
            field: "hand_eye.actor_input".into(),
            reason: format!(
                "{input2:?}, but stage 1's actor ({}) reads {input1:?}: with init = \"stage1\" they must agree",
                stage1_dir.join(files::CONFIG).display()
            ),
        }
        .into());
    }
    // refused here, before anything is written, when an `anomaly` actor has no memory to see through
    let foreground = stage2_foreground(&run.hand_eye, &stage1.localiser);
    crate::fixation::check_foreground(run.hand_eye.actor_input, foreground.as_ref())?;
    create_run_dir(dir)?;
    atomic_write(&dir.join(files::CONFIG), to_toml(run)?.as_bytes())?;
    let start = std::time::Instant::now();
    let init = match run.hand_eye.init {
        PolicyInit::Stage1 => Some(
            Ddpg::load(&stage1_dir.join(files::POLICY), &run.hand_eye.policy_ddpg()).map_err(|e| {
                RunDirError::Data {
                    path: stage1_dir.join(files::POLICY).display().to_string(),
                    message: format!("cannot start stage 2 from this stage-1 policy (init = \"stage1\"): {e}"),
                }
            })?,
        ),
        PolicyInit::Scratch => None,
    };
    drop(stage1);
    let rng = ChaCha8Rng::seed_from_u64(run.seed);
    let setup_s = start.elapsed().as_secs_f64();
    hand_eye_loop(dir, run, world, (init, foreground), rng, (None, setup_s), on_episode)
}

/// What stage 2's `anomaly` actor sees through: stage 1's memory of the empty scene (`None` for
/// the other inputs).
fn stage2_foreground(cfg: &HandEyeConfig, stage1_localiser: &AnomalyLocaliser) -> Option<Foreground> {
    (cfg.actor_input == ActorInput::Anomaly)
        .then(|| Foreground::of(stage1_localiser))
        .flatten()
}

/// [`stage2_foreground`] for a stage-2 directory whose stage 1 is at `stage1_dir` (its memory
/// recorded again from `world`; nothing is loaded for the other inputs).
fn stage2_foreground_from(
    cfg: &HandEyeConfig,
    stage1_dir: &Path,
    world: &World,
) -> Result<Option<Foreground>, RunDirError> {
    if cfg.actor_input != ActorInput::Anomaly {
        return Ok(None);
    }
    Ok(stage2_foreground(cfg, &load_localiser(stage1_dir, world)?))
}

/// Continues a killed [`train_hand_eye`] in `dir` exactly from its last checkpoint (agent,
/// replay buffer, the pairs so far and the success window, random stream, counters);
/// `metrics.csv` is cut back to the checkpoint's episode and the finished stage is the one that
/// was never interrupted (but for the wall times). An error if `dir` holds no checkpoint.
pub fn resume_hand_eye(
    dir: &Path,
    world: &World,
    on_episode: impl FnMut(&HandEyeEpisode),
) -> Result<HandEyeOutcome, RunDirError> {
    let stage = "stage-2 (hand-eye)";
    let run: HandEyeRun = stage_config(dir, stage, "hand_eye")?;
    run.hand_eye.validate()?;
    let (state, side) = load_policy_checkpoint(dir, &run.hand_eye.policy_ddpg())?;
    let collection = side.collection.ok_or_else(|| {
        data_err(
            &dir.join(files::CHECKPOINTS),
            "the checkpoint holds no stage-2 pair collection (is this a stage-1 directory?)",
        )
    })?;
    let start = (Some((state, collection)), side.setup_s);
    let foreground = stage2_foreground_from(&run.hand_eye, &resolve_from(dir, &run.from), world)?;
    hand_eye_loop(dir, &run, world, (None, foreground), side.rng, start, on_episode)
}

/// Stage 2's loop into `dir` (its config already written), fresh or resumed.
#[allow(clippy::too_many_arguments)]
fn hand_eye_loop(
    dir: &Path,
    run: &HandEyeRun,
    world: &World,
    (init, foreground): (Option<Ddpg>, Option<Foreground>),
    mut rng: ChaCha8Rng,
    (resume, setup_s): (Option<(PolicyState, PairCollection)>, f64),
    mut on_episode: impl FnMut(&HandEyeEpisode),
) -> Result<HandEyeOutcome, RunDirError> {
    let start = std::time::Instant::now();
    let col = |name: &str| {
        HAND_EYE_COLUMNS
            .iter()
            .position(|c| *c == name)
            .expect("a stage-2 column")
    };
    let resume_at = resume.as_ref().map(|(st, _)| st.next_episode);
    let (mut log, rows) = open_metrics(&dir.join(files::METRICS), &HAND_EYE_COLUMNS, resume_at)?;
    let mut successes: Vec<bool> = rows.iter().map(|r| r[col("perceived_success")] > 0.5).collect();
    let wall0 = rows.last().map_or(0.0, |r| r[col("wall_s")]);
    let mut hook = |st: &PolicyState, c: &PairCollection, rng: &ChaCha8Rng| {
        save_policy_checkpoint(dir, st, rng, (setup_s, f32::NAN), Some(c))
    };
    let out: HandEye = crate::hand_eye::train(
        world,
        &run.hand_eye,
        init,
        foreground,
        &mut rng,
        resume,
        Some(&mut hook),
        |e| {
            let mut e = e.clone();
            e.policy.wall_s += wall0;
            let mut row = fixation_row(&e.policy);
            row.push(e.pairs.to_string());
            log.record(row);
            successes.push(e.policy.perceived_success);
            on_episode(&e);
        },
    )?;
    log.finish()?;
    out.policy.agent.save(&dir.join(files::POLICY))?;
    out.f_eta.save(&dir.join(hand_eye_files::F_ETA))?;
    write_pairs(&dir.join(hand_eye_files::PAIRS), world.arm_dof(), &out.pairs)?;
    let outcome = HandEyeOutcome {
        episodes: successes.len(),
        pairs: out.pairs.len(),
        perceived_success_last10: last_tenth_rate(&successes),
        f_eta_holdout_rmse_deg: out.holdout_rmse_deg,
        f_eta_train_mse: out.train_mse,
        wall_s: setup_s + wall0 + start.elapsed().as_secs_f64(),
    };
    save_json(&dir.join(hand_eye_files::SUMMARY), &outcome)?;
    // the final artifacts supersede the checkpoints
    let _ = std::fs::remove_dir_all(dir.join(files::CHECKPOINTS));
    Ok(outcome)
}

/// Writes stage 2's `pairs.csv` (what [`read_pairs`] reads): one column per arm joint
/// (`q0` ... `q{n-1}`, `arm_joints` of them), then the three camera angles.
pub fn write_pairs(path: &Path, arm_joints: usize, pairs: &[HandEyePair]) -> Result<(), RunDirError> {
    let mut names: Vec<String> = (0..arm_joints).map(|k| format!("q{k}")).collect();
    names.extend(["tilt", "pan_left", "pan_right"].map(String::from));
    let mut text = names.join(",");
    text.push('\n');
    for p in pairs {
        let cells: Vec<String> = p.q_robot.iter().chain(&p.q_cam).map(|v| format!("{v:.6}")).collect();
        text.push_str(&cells.join(","));
        text.push('\n');
    }
    atomic_write(path, text.as_bytes())?;
    Ok(())
}

/// Reads `pairs.csv` back.
pub fn read_pairs(path: &Path) -> Result<Vec<HandEyePair>, RunDirError> {
    let (header, rows) = read_csv(path)?;
    let n = header.len().saturating_sub(3);
    let expected: Vec<String> = (0..n)
        .map(|k| format!("q{k}"))
        .chain(["tilt", "pan_left", "pan_right"].map(String::from))
        .collect();
    if n == 0 || header != expected {
        return Err(data_err(
            path,
            format!(
                "expected the columns q0, ..., q<n-1> (one per arm joint), tilt, pan_left, pan_right; found {}",
                header.join(",")
            ),
        ));
    }
    let width = n + 3;
    rows.iter()
        .enumerate()
        .map(|(i, r)| {
            if r.len() != width || r.iter().any(|v| !v.is_finite()) {
                return Err(data_err(path, format!("row {}: expected {width} numbers", i + 2)));
            }
            Ok(HandEyePair {
                q_robot: r[..n].iter().map(|&v| v as f32).collect(),
                q_cam: std::array::from_fn(|k| r[n + k] as f32),
            })
        })
        .collect()
}

/// A finished stage-2 directory, loaded (with the stage-1 run it started from).
pub struct HandEyeArtifacts {
    pub run: HandEyeRun,
    pub stage1_dir: PathBuf,
    pub policy: FixationPolicy,
    pub f_eta: Regressor,
    pub pairs: Vec<HandEyePair>,
}

/// Checks, without loading weights or recording a memory, that `dir` looks like a finished
/// stage-2 directory whose stage 1 does too (see [`check_fixation_dir`]).
pub fn check_hand_eye_dir(dir: &Path) -> Result<HandEyeRun, RunDirError> {
    let stage = "stage-2 (hand-eye)";
    let run: HandEyeRun = stage_config(dir, stage, "hand_eye")?;
    run.hand_eye.validate()?;
    for file in [files::POLICY, hand_eye_files::F_ETA, hand_eye_files::PAIRS] {
        require(dir, file, stage)?;
    }
    check_fixation_dir(&resolve_from(dir, &run.from))?;
    Ok(run)
}

/// Loads what [`train_hand_eye`] wrote (an `anomaly` policy's foreground is recorded again from
/// `world`).
pub fn load_hand_eye(dir: &Path, world: &World) -> Result<HandEyeArtifacts, RunDirError> {
    let stage = "stage-2 (hand-eye)";
    let run: HandEyeRun = stage_config(dir, stage, "hand_eye")?;
    run.hand_eye.validate()?;
    let cfg = &run.hand_eye;
    let agent = Ddpg::load(&require(dir, files::POLICY, stage)?, &cfg.policy_ddpg())?;
    let f_eta = Regressor::load(
        &require(dir, hand_eye_files::F_ETA, stage)?,
        &cfg.f_eta_for(world.arm_dof()),
    )?;
    let pairs = read_pairs(&require(dir, hand_eye_files::PAIRS, stage)?)?;
    let stage1_dir = resolve_from(dir, &run.from);
    let foreground = stage2_foreground_from(cfg, &stage1_dir, world)?;
    Ok(HandEyeArtifacts {
        stage1_dir,
        policy: FixationPolicy::new(agent, cfg.downsample, cfg.actor_input, foreground)?,
        f_eta,
        pairs,
        run,
    })
}

// ------------------------------------------------------------------------------------------
// Stage 3: reach
// ------------------------------------------------------------------------------------------
//
// A stage-3 directory (`within-reach train reach --from STAGE2_DIR --out DIR`):
//
// | file | what |
// |---|---|
// | `config.toml` | the seed, the stage-2 directory it starts from, the resolved [`ReachConfig`] |
// | `metrics.csv` | one row per episode ([`ReachEpisode`]; `reachable` is the evaluation's label) |
// | `policy.safetensors` | the reaching DDPG agent |
// | `re_alpha.safetensors` | Re_alpha(q_cam) -> P |
// | `database.csv` | D at the end: (tilt, pan_left, pan_right, success) |
// | `summary.json` | episodes, steps, wall time, the robot's own success rate |

use crate::reach::{EpisodeLabeller, Fixator, Reach, ReachConfig, ReachEpisode, ReachState};
use within_reach_learn::BinaryClassifier;

/// Files of a stage-3 directory (besides [`files::CONFIG`], [`files::METRICS`], [`files::POLICY`]).
pub mod reach_files {
    pub const RE_ALPHA: &str = "re_alpha.safetensors";
    pub const DATABASE: &str = "database.csv";
    pub const SUMMARY: &str = super::files::SUMMARY;
    /// The last checkpoint of a running stage 3 (removed when it finishes).
    pub const CHECKPOINTS: &str = super::files::CHECKPOINTS;
}

/// A stage-3 run: its seed, where stage 2 is, its config (what `config.toml` holds).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReachRun {
    /// Seed of the run's random stream (placements, fixations, weights, noise, batches).
    pub seed: u64,
    /// The stage-2 directory (f_eta; through it, stage 1's pi_fix and localiser).
    pub from: String,
    /// The stage's config.
    pub reach: ReachConfig,
}

/// The columns of stage 3's `metrics.csv`.
pub const REACH_COLUMNS: [&str; 16] = [
    "episode",
    "steps",
    "success",
    "reachable",
    "predicted",
    "return",
    "critic_loss",
    "mean_q",
    "re_alpha_loss",
    "d_size",
    "backward",
    "final_gaze_error",
    "tilt",
    "pan_left",
    "pan_right",
    "wall_s",
];

fn reach_row(m: &ReachEpisode) -> Vec<String> {
    vec![
        m.episode.to_string(),
        m.steps.to_string(),
        (m.success as u8).to_string(),
        m.reachable.map_or(String::new(), |r| (r as u8).to_string()),
        format!("{:.4}", m.predicted),
        format!("{:.4}", m.episode_return),
        format!("{:.6}", m.critic_loss),
        format!("{:.4}", m.mean_q),
        format!("{:.5}", m.re_alpha_loss),
        m.d_size.to_string(),
        m.backward.to_string(),
        format!("{:.5}", m.final_gaze_error),
        format!("{:.5}", m.q_cam_fix[0]),
        format!("{:.5}", m.q_cam_fix[1]),
        format!("{:.5}", m.q_cam_fix[2]),
        format!("{:.3}", m.wall_s),
    ]
}

/// What a finished stage-3 run reports (`summary.json`; the ground-truth figures are the
/// evaluation's, from `metrics.csv`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ReachOutcome {
    pub episodes: usize,
    pub steps: usize,
    /// The robot's own success rate (palm touches) over the last 10% of episodes, reachable or not.
    pub success_last10: f64,
    pub wall_s: f64,
    pub steps_per_s: f64,
}

/// Trains stage 3 into `dir` from the stage-2 directory `run.from`. `label` (the evaluation
/// crate's ground truth) only goes into `metrics.csv`. Every `checkpoint_every` episodes the
/// loop's whole state is checkpointed under `checkpoints/` (see [`resume_reach`]).
pub fn train_reach(
    dir: &Path,
    run: &ReachRun,
    world: &World,
    label: Option<&mut dyn EpisodeLabeller>,
    on_episode: impl FnMut(&ReachEpisode),
) -> Result<ReachOutcome, RunDirError> {
    run.reach.validate()?;
    // the config must fit this robot's arm, and the stages it starts from must load, before
    // anything is written
    run.reach.for_body(world)?;
    load_hand_eye(&resolve_from(dir, &run.from), world)?;
    create_run_dir(dir)?;
    atomic_write(&dir.join(files::CONFIG), to_toml(run)?.as_bytes())?;
    reach_loop(dir, run, world, label, None, on_episode)
}

/// Continues a killed [`train_reach`] in `dir` exactly from its last checkpoint: networks, Adam
/// states, replay buffer, D, the random stream and the counters are restored, `metrics.csv` is
/// cut back to the checkpoint's episode, and the finished run is the one that was never
/// interrupted (but for the wall times). Without a checkpoint it starts the stage again.
pub fn resume_reach(
    dir: &Path,
    world: &World,
    label: Option<&mut dyn EpisodeLabeller>,
    on_episode: impl FnMut(&ReachEpisode),
) -> Result<ReachOutcome, RunDirError> {
    let stage = "stage-3 (reach)";
    let run: ReachRun = stage_config(dir, stage, "reach")?;
    run.reach.validate()?;
    let resume = match within_reach_learn::checkpoint::latest_checkpoint(&dir.join(reach_files::CHECKPOINTS))? {
        Some(ck) => Some(load_reach_checkpoint(&ck, &run.reach.for_body(world)?)?),
        None => None,
    };
    reach_loop(dir, &run, world, label, resume, on_episode)
}

/// The checkpoint's side file: the counters, D and the random stream.
#[derive(Serialize, Deserialize)]
struct ReachCheckpoint {
    next_episode: usize,
    database: Vec<([f32; 3], bool)>,
    rng: ChaCha8Rng,
    /// critic loss, mean Q, Re_alpha's loss as f32 bits (NaN before the first update, which
    /// JSON cannot hold).
    losses_bits: [u32; 3],
}

fn save_reach_checkpoint(root: &Path, st: &ReachState, rng: &ChaCha8Rng) -> within_reach_learn::Result<()> {
    use within_reach_learn::checkpoint::CheckpointWriter;
    let name = format!("episode-{:08}", st.next_episode);
    let ck = CheckpointWriter::begin(root, &name)?;
    st.agent.save(&ck.path("agent.safetensors"))?;
    st.replay.save(&ck.path("replay.safetensors"))?;
    st.re_alpha.save(&ck.path("re_alpha.safetensors"))?;
    save_json(
        &ck.path("state.json"),
        &ReachCheckpoint {
            next_episode: st.next_episode,
            database: st.database.iter().copied().collect(),
            rng: rng.clone(),
            losses_bits: [
                st.critic_loss.to_bits(),
                st.mean_q.to_bits(),
                st.re_alpha_loss.to_bits(),
            ],
        },
    )?;
    // only the last complete checkpoint is kept
    keep_only(root, &ck.commit()?);
    Ok(())
}

fn load_reach_checkpoint(ck: &Path, cfg: &ReachConfig) -> Result<(ReachState, ChaCha8Rng), RunDirError> {
    let side: ReachCheckpoint = load_json(&ck.join("state.json"))?;
    let st = ReachState {
        next_episode: side.next_episode,
        agent: Ddpg::load(&ck.join("agent.safetensors"), &cfg.ddpg)?,
        replay: within_reach_learn::ReplayBuffer::load(&ck.join("replay.safetensors"))?,
        re_alpha: BinaryClassifier::load(&ck.join("re_alpha.safetensors"), &cfg.re_alpha)?,
        database: side.database.into_iter().collect(),
        critic_loss: f32::from_bits(side.losses_bits[0]),
        mean_q: f32::from_bits(side.losses_bits[1]),
        re_alpha_loss: f32::from_bits(side.losses_bits[2]),
    };
    Ok((st, side.rng))
}

/// Stage 3's loop into `dir` (its config already written), fresh or from a checkpoint.
fn reach_loop(
    dir: &Path,
    run: &ReachRun,
    world: &World,
    label: Option<&mut dyn EpisodeLabeller>,
    resume: Option<(ReachState, ChaCha8Rng)>,
    mut on_episode: impl FnMut(&ReachEpisode),
) -> Result<ReachOutcome, RunDirError> {
    let stage2_dir = resolve_from(dir, &run.from);
    let mut stage2 = load_hand_eye(&stage2_dir, world)?;
    let mut stage1 = load_fixation(&stage2.stage1_dir, world)?;
    let start = std::time::Instant::now();
    let metrics = dir.join(files::METRICS);
    let (resume, mut rng) = match resume {
        None => (None, ChaCha8Rng::seed_from_u64(run.seed)),
        Some((st, rng)) => (Some(st), rng),
    };
    let resume_at = resume.as_ref().map(|st: &ReachState| st.next_episode);
    let (mut log, rows) = open_metrics(&metrics, &REACH_COLUMNS, resume_at)?;
    let col = |name: &str| REACH_COLUMNS.iter().position(|c| *c == name).expect("a stage-3 column");
    let mut successes: Vec<bool> = rows.iter().map(|r| r[col("success")] > 0.5).collect();
    let mut steps: usize = rows.iter().map(|r| r[col("steps")] as usize).sum();
    let wall0 = rows.last().map_or(0.0, |r| r[col("wall_s")]);
    let mut fixator = Fixator {
        config: &stage1.run.fixation,
        policy: &mut stage1.policy,
        localiser: &mut stage1.localiser,
    };
    let ck_root = dir.join(reach_files::CHECKPOINTS);
    let mut hook = |st: &ReachState, rng: &ChaCha8Rng| save_reach_checkpoint(&ck_root, st, rng);
    let out: Reach = crate::reach::train(
        world,
        &run.reach,
        &mut fixator,
        &mut stage2.f_eta,
        &mut rng,
        run.seed,
        label,
        resume,
        Some(&mut hook),
        |m| {
            let mut m = m.clone();
            m.wall_s += wall0;
            log.record(reach_row(&m));
            successes.push(m.success);
            steps += m.steps;
            on_episode(&m);
        },
    )?;
    log.finish()?;
    out.agent.save(&dir.join(files::POLICY))?;
    out.re_alpha.save(&dir.join(reach_files::RE_ALPHA))?;
    let mut text = String::from("tilt,pan_left,pan_right,success\n");
    for (q, s) in &out.database {
        text.push_str(&format!("{:.6},{:.6},{:.6},{}\n", q[0], q[1], q[2], *s as u8));
    }
    atomic_write(&dir.join(reach_files::DATABASE), text.as_bytes())?;
    let wall_s = wall0 + start.elapsed().as_secs_f64();
    let outcome = ReachOutcome {
        episodes: successes.len(),
        steps,
        success_last10: last_tenth_rate(&successes),
        wall_s,
        steps_per_s: steps as f64 / wall_s.max(1e-9),
    };
    save_json(&dir.join(reach_files::SUMMARY), &outcome)?;
    // the final artifacts supersede the checkpoints
    let _ = std::fs::remove_dir_all(&ck_root);
    Ok(outcome)
}

/// A finished stage-3 directory, loaded (with the stages it started from).
pub struct ReachArtifacts {
    pub run: ReachRun,
    pub stage2: HandEyeArtifacts,
    pub stage1: FixationArtifacts,
    pub agent: Ddpg,
    pub re_alpha: BinaryClassifier,
}

/// Loads what [`train_reach`] wrote, and the stage-2 and stage-1 directories behind it.
pub fn load_reach(dir: &Path, world: &World) -> Result<ReachArtifacts, RunDirError> {
    let stage = "stage-3 (reach)";
    let run: ReachRun = stage_config(dir, stage, "reach")?;
    run.reach.validate()?;
    let agent = Ddpg::load(&require(dir, files::POLICY, stage)?, &run.reach.for_body(world)?.ddpg)?;
    let re_alpha = BinaryClassifier::load(&require(dir, reach_files::RE_ALPHA, stage)?, &run.reach.re_alpha)?;
    let stage2 = load_hand_eye(&resolve_from(dir, &run.from), world)?;
    let stage1 = load_fixation(&stage2.stage1_dir, world)?;
    Ok(ReachArtifacts {
        run,
        stage2,
        stage1,
        agent,
        re_alpha,
    })
}

// ------------------------------------------------------------------------------------------
// The whole pipeline's config
// ------------------------------------------------------------------------------------------

/// The three stages' configs, as `within-reach run` resolves them (`--set reach.episodes=...`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PipelineConfig {
    pub fixation: FixationConfig,
    pub hand_eye: HandEyeConfig,
    pub reach: ReachConfig,
}

impl Default for PipelineConfig {
    /// Every stage's `paper` preset, as each stage's `Default`.
    fn default() -> Self {
        PipelineConfig::preset(Preset::Paper)
    }
}

impl PipelineConfig {
    /// Each stage's preset of that name.
    pub fn preset(preset: Preset) -> Self {
        PipelineConfig {
            fixation: FixationConfig::preset(preset),
            hand_eye: HandEyeConfig::preset(preset),
            reach: ReachConfig::preset(preset),
        }
    }

    /// Every stage's range checks, before any work; the error names the stage and the key.
    pub fn validate(&self) -> Result<(), RunDirError> {
        let prefix = |stage: &str, e: LearnError| match e {
            LearnError::InvalidConfig { field, reason } => LearnError::InvalidConfig {
                field: format!("{stage}.{field}"),
                reason,
            },
            e => e,
        };
        self.fixation.validate().map_err(|e| prefix("fixation", e))?;
        self.hand_eye.validate().map_err(|e| prefix("hand_eye", e))?;
        self.reach.validate().map_err(|e| prefix("reach", e))?;
        Ok(())
    }
}

/// A pipeline run: its seed and the three configs (the run directory's `config.toml`). Stage k
/// draws from the stream of [`PipelineRun::stage_seed`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PipelineRun {
    pub seed: u64,
    pub pipeline: PipelineConfig,
}

impl PipelineRun {
    /// The seed of stage `k` (1, 2, 3): stage 1 uses the run's seed itself, so that its directory
    /// is the one `within-reach train fixation --seed S` writes.
    pub fn stage_seed(&self, k: u64) -> u64 {
        self.seed.wrapping_add((k - 1).wrapping_mul(1_000_003))
    }
}

/// The stage directories inside a pipeline run directory.
pub mod run_dirs {
    pub const FIXATION: &str = "fixation";
    pub const HAND_EYE: &str = "hand_eye";
    pub const REACH: &str = "reach";
}

/// The completion file of each stage directory of a whole run: written last.
pub const STAGE_DONE: [(&str, &str); 3] = [
    (run_dirs::FIXATION, files::SUMMARY),
    (run_dirs::HAND_EYE, hand_eye_files::SUMMARY),
    (run_dirs::REACH, reach_files::SUMMARY),
];

/// What a run directory of `within-reach run` is called in errors.
pub const WHOLE_RUN: &str = "whole-run (`within-reach run`)";

/// True when the stage directory `d` holds a committed checkpoint (and its config).
pub fn has_checkpoint(d: &Path) -> bool {
    d.join(files::CONFIG).exists() && d.join(files::CHECKPOINTS).join("LATEST").exists()
}

/// The stage-3 directory a command was pointed at: `dir/reach` of a whole run, or `dir` itself.
pub fn reach_dir_of(dir: &Path) -> PathBuf {
    let d3 = dir.join(run_dirs::REACH);
    if d3.join(files::CONFIG).exists() {
        d3
    } else {
        dir.to_path_buf()
    }
}

impl crate::config::ConfigFile for PipelineConfig {
    const TABLE: Option<&'static str> = None;
}
