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

use crate::config::{ConfigError, from_toml_file, to_toml};
use crate::fixation::{EpisodeMetrics, FixationConfig, FixationPolicy, RewardSource, train};
use crate::perception::{AnomalyConfig, AnomalyLocaliser, BackgroundModel, ObjectLocaliser};

/// File names inside a stage directory.
pub mod files {
    pub const CONFIG: &str = "config.toml";
    pub const METRICS: &str = "metrics.csv";
    pub const LOCALISER: &str = "localiser.safetensors";
    pub const LOCALISER_CONFIG: &str = "localiser.json";
    pub const POLICY: &str = "policy.safetensors";
    pub const CURVE: &str = "learning_curve";
}

/// What went wrong running or reading a stage directory.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Learn(#[from] LearnError),
    #[error("{path}: {message}")]
    Io { path: String, message: String },
    #[error("`{path}` already holds a run (its {file} exists); choose another --out, nothing was changed")]
    Exists { path: String, file: String },
    #[error("`{path}` is not a finished {stage} directory: {file} is missing")]
    Missing { path: String, stage: String, file: String },
    #[error("`{path}` was trained with reward = {found:?}, but this needs {wanted:?}")]
    Reward {
        path: String,
        found: RewardSource,
        wanted: RewardSource,
    },
}

fn io_err(path: &Path, e: impl std::fmt::Display) -> PipelineError {
    PipelineError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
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
pub fn create_run_dir(dir: &Path) -> Result<(), PipelineError> {
    let config = dir.join(files::CONFIG);
    if config.exists() {
        return Err(PipelineError::Exists {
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
}

impl CsvLog {
    /// Creates `path` with the `header` row.
    pub fn create(path: &Path, header: &[&str]) -> Result<Self, PipelineError> {
        let f = File::create(path).map_err(|e| io_err(path, e))?;
        let mut log = CsvLog {
            out: BufWriter::new(f),
            path: path.to_path_buf(),
        };
        log.row(header.iter().map(|s| s.to_string()))?;
        Ok(log)
    }

    /// Appends one row.
    pub fn row(&mut self, cells: impl IntoIterator<Item = String>) -> Result<(), PipelineError> {
        let line = cells.into_iter().collect::<Vec<_>>().join(",");
        writeln!(self.out, "{line}")
            .and_then(|_| self.out.flush())
            .map_err(|e| io_err(&self.path, e))
    }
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
    mut on_episode: impl FnMut(&EpisodeMetrics),
) -> Result<FixationOutcome, PipelineError> {
    run.fixation.validate()?;
    let wanted = run.fixation.reward;
    if (wanted == RewardSource::Oracle) != oracle_reward.is_some() {
        return Err(PipelineError::Reward {
            path: dir.display().to_string(),
            found: if oracle_reward.is_some() {
                RewardSource::Oracle
            } else {
                RewardSource::Anomaly
            },
            wanted,
        });
    }
    create_run_dir(dir)?;
    let config_path = dir.join(files::CONFIG);
    atomic_write(&config_path, to_toml(run)?.as_bytes())?;
    let start = std::time::Instant::now();
    let mut rng = ChaCha8Rng::seed_from_u64(run.seed);
    let (mut localiser, localiser_mse) = AnomalyLocaliser::train(world, &run.fixation.anomaly, &mut rng)?;
    localiser.save(&dir.join(files::LOCALISER))?;
    save_json(&dir.join(files::LOCALISER_CONFIG), &localiser.config)?;
    let mut log = CsvLog::create(&dir.join(files::METRICS), &FIXATION_COLUMNS)?;
    let mut log_err = None;
    let mut successes = Vec::with_capacity(run.fixation.episodes);
    let reward_localiser: &mut dyn ObjectLocaliser = match oracle_reward {
        Some(o) => o,
        None => &mut localiser,
    };
    let policy = train(world, &run.fixation, reward_localiser, &mut rng, |m| {
        if log_err.is_none()
            && let Err(e) = log.row(fixation_row(m))
        {
            log_err = Some(e);
        }
        successes.push(m.perceived_success);
        on_episode(m);
    })?;
    if let Some(e) = log_err {
        return Err(e);
    }
    policy.agent.save(&dir.join(files::POLICY))?;
    let tail = successes.len().div_ceil(10).max(1);
    let last = &successes[successes.len().saturating_sub(tail)..];
    Ok(FixationOutcome {
        episodes: successes.len(),
        perceived_success_last10: last.iter().filter(|&&s| s).count() as f64 / last.len().max(1) as f64,
        localiser_mse,
        wall_s: start.elapsed().as_secs_f64(),
    })
}

/// A finished stage-1 directory, loaded.
pub struct FixationArtifacts {
    pub run: FixationRun,
    pub localiser: AnomalyLocaliser,
    pub policy: FixationPolicy,
}

fn require(dir: &Path, file: &str, stage: &str) -> Result<PathBuf, PipelineError> {
    let p = dir.join(file);
    if p.exists() {
        Ok(p)
    } else {
        Err(PipelineError::Missing {
            path: dir.display().to_string(),
            stage: stage.into(),
            file: file.into(),
        })
    }
}

/// Loads what [`train_fixation`] wrote (a background memory is recorded again from `world`).
pub fn load_fixation(dir: &Path, world: &World) -> Result<FixationArtifacts, PipelineError> {
    let stage = "stage-1 (fixation)";
    let run: FixationRun = from_toml_file(&require(dir, files::CONFIG, stage)?)?;
    run.fixation.validate()?;
    let loc_cfg: AnomalyConfig = load_json(&require(dir, files::LOCALISER_CONFIG, stage)?)?;
    let loc_path = match loc_cfg.model {
        BackgroundModel::Autoencoder => require(dir, files::LOCALISER, stage)?,
        BackgroundModel::Memory => dir.join(files::LOCALISER),
    };
    let localiser = AnomalyLocaliser::load(&loc_path, &loc_cfg, world)?;
    let agent = Ddpg::load(&require(dir, files::POLICY, stage)?, &run.fixation.ddpg)?;
    Ok(FixationArtifacts {
        policy: FixationPolicy::new(agent, run.fixation.downsample, run.fixation.actor_input),
        run,
        localiser,
    })
}

/// Reads a metrics CSV back: the header and the rows as numbers (`NaN` where a cell is not one).
pub fn read_csv(path: &Path) -> Result<(Vec<String>, Vec<Vec<f64>>), PipelineError> {
    let text = std::fs::read_to_string(path).map_err(|e| io_err(path, e))?;
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .ok_or_else(|| io_err(path, "empty file, no header"))?
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split(',').map(|c| c.trim().parse().unwrap_or(f64::NAN)).collect())
        .collect();
    Ok((header, rows))
}
