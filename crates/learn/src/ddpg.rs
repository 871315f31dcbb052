//! The one DDPG interface the stages use: DDPG with MLP actor and critic (fast path), with a
//! conv encoder on the fast path (asymmetric), or with a conv encoder on burn, chosen by
//! [`DdpgConfig::encoder`], [`DdpgConfig::asymmetric`] and [`DdpgConfig::conv_backend`].

use std::path::Path;

use rand::Rng;

use crate::burn_nets::{BurnDdpg, DeviceKind};
use crate::checkpoint::SafeFile;
use crate::conv_ddpg::{self, ConvDdpg};
use crate::ddpg_config::{ConvBackend, DdpgConfig};
use crate::error::Result;
use crate::mlp_ddpg::{MlpDdpg, UpdateStats};
use crate::replay::ReplayBuffer;

/// A DDPG agent on one of the paths.
pub enum Ddpg {
    /// Vector observations: hand-written MLPs on a GEMM (stage 3).
    Mlp(Box<MlpDdpg>),
    /// Image observations, asymmetric: hand-written conv encoder and MLPs (fixation stages 1-2).
    Conv(Box<ConvDdpg>),
    /// Image observations on burn's autodiff (the reference; symmetric conv configs).
    Burn(Box<BurnDdpg>),
}

/// True when `config` runs on the fast conv path.
fn fast_conv(config: &DdpgConfig) -> bool {
    config.encoder.is_some() && config.asymmetric && config.conv_backend == ConvBackend::Fast
}

impl Ddpg {
    /// The fast paths where they apply, burn on the flex device otherwise.
    pub fn new(config: &DdpgConfig, rng: &mut impl Rng) -> Result<Self> {
        Self::with_device(config, DeviceKind::default(), rng)
    }

    /// As [`Ddpg::new`], with the burn path on `device`.
    pub fn with_device(config: &DdpgConfig, device: DeviceKind, rng: &mut impl Rng) -> Result<Self> {
        Ok(match config.encoder {
            None => Ddpg::Mlp(Box::new(MlpDdpg::new(config, rng)?)),
            Some(_) if fast_conv(config) => Ddpg::Conv(Box::new(ConvDdpg::new(config, rng)?)),
            Some(_) => Ddpg::Burn(Box::new(BurnDdpg::new(config, device, rng)?)),
        })
    }

    /// The config.
    pub fn config(&self) -> &DdpgConfig {
        match self {
            Ddpg::Mlp(a) => a.config(),
            Ddpg::Conv(a) => a.config(),
            Ddpg::Burn(a) => a.config(),
        }
    }

    /// Updates done so far.
    pub fn updates(&self) -> u64 {
        match self {
            Ddpg::Mlp(a) => a.updates(),
            Ddpg::Conv(a) => a.updates(),
            Ddpg::Burn(a) => a.updates(),
        }
    }

    /// The deterministic action `pi(s)` (the caller adds noise and applies bounds).
    pub fn act(&mut self, obs: &[f32], out: &mut [f32]) -> Result<()> {
        match self {
            Ddpg::Mlp(a) => a.act(obs, out),
            Ddpg::Conv(a) => a.act(obs, out),
            Ddpg::Burn(a) => a.act(obs, out),
        }
    }

    /// One update on N_b transitions sampled from `replay` with `rng`.
    pub fn update(&mut self, replay: &ReplayBuffer, rng: &mut impl Rng) -> Result<UpdateStats> {
        match self {
            Ddpg::Mlp(a) => a.update(replay, rng),
            Ddpg::Conv(a) => a.update(replay, rng),
            Ddpg::Burn(a) => a.update(replay, rng),
        }
    }

    /// Saves networks, targets and Adam state in one safetensors file (atomic).
    pub fn save(&self, path: &Path) -> Result<()> {
        match self {
            Ddpg::Mlp(a) => a.save(path),
            Ddpg::Conv(a) => a.save(path),
            Ddpg::Burn(a) => a.save(path),
        }
    }

    /// Loads an agent saved by [`Ddpg::save`] for `config`. A conv agent is loaded by the path
    /// that wrote it (the file's `format` tag), whatever `config.conv_backend` says, so runs
    /// saved by either path stay usable.
    pub fn load(path: &Path, config: &DdpgConfig) -> Result<Self> {
        if config.encoder.is_none() {
            return Ok(Ddpg::Mlp(Box::new(MlpDdpg::load(path, config)?)));
        }
        let f = SafeFile::open(path)?;
        if f.metadata().get("format").map(String::as_str) == Some(conv_ddpg::FORMAT) {
            Ok(Ddpg::Conv(Box::new(ConvDdpg::load(path, config)?)))
        } else {
            Ok(Ddpg::Burn(Box::new(BurnDdpg::load(
                path,
                config,
                DeviceKind::default(),
            )?)))
        }
    }
}
