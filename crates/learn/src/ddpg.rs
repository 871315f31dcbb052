//! The one DDPG interface the stages use: "DDPG with MLP actor/critic" (fast path) or "DDPG
//! with conv encoder" (burn path), chosen by [`DdpgConfig::encoder`].

use std::path::Path;

use rand::Rng;

use crate::burn_nets::{BurnDdpg, DeviceKind};
use crate::ddpg_config::DdpgConfig;
use crate::error::Result;
use crate::mlp_ddpg::{MlpDdpg, UpdateStats};
use crate::replay::ReplayBuffer;

/// A DDPG agent on either path.
pub enum Ddpg {
    /// Vector observations: hand-written MLPs on a GEMM (stage 3).
    Mlp(Box<MlpDdpg>),
    /// Image observations: conv encoder + MLP heads on burn (fixation stages 1-2).
    Conv(Box<BurnDdpg>),
}

impl Ddpg {
    /// The fast path without an encoder, burn on the flex device with one.
    pub fn new(config: &DdpgConfig, rng: &mut impl Rng) -> Result<Self> {
        Self::with_device(config, DeviceKind::default(), rng)
    }

    /// As [`Ddpg::new`], with the burn path on `device`.
    pub fn with_device(config: &DdpgConfig, device: DeviceKind, rng: &mut impl Rng) -> Result<Self> {
        Ok(match config.encoder {
            None => Ddpg::Mlp(Box::new(MlpDdpg::new(config, rng)?)),
            Some(_) => Ddpg::Conv(Box::new(BurnDdpg::new(config, device, rng)?)),
        })
    }

    /// The config.
    pub fn config(&self) -> &DdpgConfig {
        match self {
            Ddpg::Mlp(a) => a.config(),
            Ddpg::Conv(a) => a.config(),
        }
    }

    /// Updates done so far.
    pub fn updates(&self) -> u64 {
        match self {
            Ddpg::Mlp(a) => a.updates(),
            Ddpg::Conv(a) => a.updates(),
        }
    }

    /// The deterministic action `pi(s)` (the caller adds noise and applies bounds).
    pub fn act(&mut self, obs: &[f32], out: &mut [f32]) -> Result<()> {
        match self {
            Ddpg::Mlp(a) => a.act(obs, out),
            Ddpg::Conv(a) => a.act(obs, out),
        }
    }

    /// One update on N_b transitions sampled from `replay` with `rng`.
    pub fn update(&mut self, replay: &ReplayBuffer, rng: &mut impl Rng) -> Result<UpdateStats> {
        match self {
            Ddpg::Mlp(a) => a.update(replay, rng),
            Ddpg::Conv(a) => a.update(replay, rng),
        }
    }

    /// Saves networks, targets and Adam state in one safetensors file (atomic).
    pub fn save(&self, path: &Path) -> Result<()> {
        match self {
            Ddpg::Mlp(a) => a.save(path),
            Ddpg::Conv(a) => a.save(path),
        }
    }

    /// Loads an agent saved by [`Ddpg::save`] for `config`.
    pub fn load(path: &Path, config: &DdpgConfig) -> Result<Self> {
        match config.encoder {
            None => Ok(Ddpg::Mlp(Box::new(MlpDdpg::load(path, config)?))),
            Some(_) => Ok(Ddpg::Conv(Box::new(BurnDdpg::load(
                path,
                config,
                DeviceKind::default(),
            )?))),
        }
    }
}
