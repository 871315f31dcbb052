//! The one DDPG configuration, for both the fast MLP path and the burn conv path.

use serde::{Deserialize, Serialize};

use crate::activation::Activation;
use crate::burn_nets::ConvEncoderConfig;
use crate::error::{Result, invalid};
use crate::fast::{AdamConfig, MlpConfig};
use crate::inverting::ActionBounds;

/// DDPG (Section II.A), with inverting gradients (Section II.C). Defaults are the stage-3
/// networks and Table I; where the paper gives no value the field says what was chosen and why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DdpgConfig {
    /// Observation width: stage 3 uses 3 camera angles + one per arm joint + one bit per touch
    /// area (18 on the paper's robot). With an
    /// `encoder`, the observation is the image's `channels * height * width` pixels (row-major
    /// `[c, h, w]`) followed by `obs_dim - c*h*w` vector values.
    pub obs_dim: usize,
    /// Action width: stage 3's `delta q_robot`, one per arm joint (7 on the paper's robot).
    pub action_dim: usize,
    /// Actor hidden widths (Section II.C: 200, 150).
    pub actor_hidden: Vec<usize>,
    /// Critic hidden widths (Section II.C: 250, 200); the action enters at the first layer.
    pub critic_hidden: Vec<usize>,
    /// Hidden activation of both networks (default ReLU; not given in the paper).
    pub hidden_activation: Activation,
    /// Half-width of the uniform init of both output layers (default 3e-3, Lillicrap et al.
    /// 2016; not given in the paper).
    pub final_layer_bound: f32,
    /// gamma, discount (Table I: 0.99, stage 3's paper preset; its quick preset 0.95: EXPERIMENTS.md,
    /// "Stage 3: the discount"; the fixation stages 0.5).
    pub gamma: f32,
    /// tau, soft target update rate (default 0.001, Lillicrap et al. 2016: with one update per
    /// environment step and millions of updates, slow targets are the stable choice; not given
    /// in the paper).
    pub tau: f32,
    /// N_b, replay batch size (Table I: 256, stage 3's paper preset; its quick preset 64).
    pub batch_size: usize,
    /// N_trans, replay capacity (Table I: 60 000, stage 3's paper preset; its quick preset 240 000:
    /// EXPERIMENTS.md, "Stage 3: the replay size N_trans").
    pub replay_capacity: usize,
    /// Actor's Adam (default lr 1e-4, Lillicrap et al. 2016; not given in the paper).
    pub actor_adam: AdamConfig,
    /// Critic's Adam (default lr 1e-3, Lillicrap et al. 2016; not given in the paper; stage 3's
    /// quick preset 3e-4: EXPERIMENTS.md, "Stage 3: the critic's learning rate and DDPG's
    /// collapses").
    pub critic_adam: AdamConfig,
    /// Per-component action bounds for inverting gradients (default [-1, 1] for each of 7
    /// components; the paper gives none, the stage sets them from its step size).
    pub action_bounds: ActionBounds,
    /// Image encoder for the fixation stages; `None` (default) selects the fast MLP path.
    pub encoder: Option<ConvEncoderConfig>,
    /// Asymmetric actor-critic (Pinto et al. 2018; requires an `encoder`): the actor sees the
    /// image only, the critic sees the vector part of the observation only and has no encoder.
    /// The fixation stages use it with the robot's own perceived object position as the
    /// critic's vector: a conv update then costs one conv backward pass instead of three.
    /// Default false (the paper's symmetric DDPG).
    pub asymmetric: bool,
    /// Asymmetric mode only: the actor's encoder also learns to predict the first
    /// `actor_aux_targets` values of the critic's vector from the image (a linear head on its
    /// features, squared error), an auxiliary loss beside eq. (4). The fixation stages use it with
    /// the robot's own perceived object offsets: a weak, self-supervised signal that shapes the
    /// pixel features far faster than dQ/da alone. Default 0 (none).
    pub actor_aux_targets: usize,
    /// Weight of the auxiliary loss against the actor's `-Q` (default 1).
    pub actor_aux_weight: f32,
    /// With `actor_aux_targets > 0`: the actor's MLP head reads the auxiliary head's predictions
    /// instead of the image features (default false). The policy is then "pixels -> predicted
    /// offsets -> action", trained end to end by eq. (4) and the auxiliary loss, and the MLP
    /// part learns as fast as on the vector itself.
    pub actor_aux_bottleneck: bool,
    /// Threads of the fast paths' update, MLP and conv (default 1). With 2 the batch is split in
    /// halves whose gradients are summed: still deterministic for a given thread count, but the
    /// summation order differs, so results differ in the last bits from the 1-thread run. Not
    /// an algorithm parameter; the burn path ignores it.
    pub threads: usize,
    /// Which implementation runs an `encoder` config (default `fast`): `fast` is
    /// [`crate::ConvDdpg`], hand-written forward and backward passes on a GEMM, for asymmetric
    /// configs (the fixation stages'); `burn` is [`crate::burn_nets::BurnDdpg`] on burn's
    /// autodiff, the reference the fast path is tested against and the only one for a critic
    /// with its own encoder (a symmetric conv config always runs on burn). Not an algorithm
    /// parameter: both compute the same update, to float rounding.
    pub conv_backend: ConvBackend,
}

/// The implementation of a conv DDPG (see [`DdpgConfig::conv_backend`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ConvBackend {
    /// Hand-written passes ([`crate::ConvDdpg`]), asymmetric configs.
    #[default]
    Fast,
    /// burn's autodiff ([`crate::burn_nets::BurnDdpg`]).
    Burn,
}

impl Default for DdpgConfig {
    fn default() -> Self {
        Self {
            obs_dim: 18,
            action_dim: 7,
            actor_hidden: vec![200, 150],
            critic_hidden: vec![250, 200],
            hidden_activation: Activation::Relu,
            final_layer_bound: 3e-3,
            gamma: 0.99,
            tau: 0.001,
            batch_size: 256,
            replay_capacity: 60_000,
            actor_adam: AdamConfig::with_lr(1e-4),
            critic_adam: AdamConfig::with_lr(1e-3),
            action_bounds: ActionBounds::uniform(7, -1.0, 1.0),
            encoder: None,
            asymmetric: false,
            actor_aux_targets: 0,
            actor_aux_weight: 1.0,
            actor_aux_bottleneck: false,
            threads: 1,
            conv_backend: ConvBackend::Fast,
        }
    }
}

impl DdpgConfig {
    /// Width of the vector part of the observation (all of it without an encoder).
    pub fn vector_dim(&self) -> usize {
        self.obs_dim
            .saturating_sub(self.encoder.as_ref().map_or(0, |e| e.pixels()))
    }

    /// Input width of the actor's and critic's MLPs: the observation, or the encoder's features
    /// plus the vector part.
    pub fn feature_dim(&self) -> usize {
        match &self.encoder {
            None => self.obs_dim,
            Some(e) => e.features + self.vector_dim(),
        }
    }

    /// The actor's MLP: features -> hidden -> action, linear output.
    pub fn actor_mlp(&self) -> MlpConfig {
        let input = match (&self.encoder, self.asymmetric) {
            (Some(_), true) if self.actor_aux_bottleneck && self.actor_aux_targets > 0 => self.actor_aux_targets,
            (Some(e), true) => e.features,
            _ => self.feature_dim(),
        };
        let mut sizes = vec![input];
        sizes.extend(&self.actor_hidden);
        sizes.push(self.action_dim);
        MlpConfig {
            sizes,
            hidden: self.hidden_activation,
            output: Activation::Identity,
            final_layer_bound: Some(self.final_layer_bound),
        }
    }

    /// The critic's MLP: features ++ action -> hidden -> 1, linear output.
    pub fn critic_mlp(&self) -> MlpConfig {
        let input = if self.asymmetric {
            self.vector_dim()
        } else {
            self.feature_dim()
        };
        let mut sizes = vec![input + self.action_dim];
        sizes.extend(&self.critic_hidden);
        sizes.push(1);
        MlpConfig {
            sizes,
            hidden: self.hidden_activation,
            output: Activation::Identity,
            final_layer_bound: Some(self.final_layer_bound),
        }
    }

    /// Range checks; the error names the field.
    pub fn validate(&self) -> Result<()> {
        if self.obs_dim == 0 {
            return Err(invalid("ddpg.obs_dim", "must be positive"));
        }
        if self.asymmetric && (self.encoder.is_none() || self.vector_dim() == 0) {
            return Err(invalid(
                "ddpg.asymmetric",
                "needs an encoder and a vector part of the observation for the critic",
            ));
        }
        if self.actor_aux_targets > 0 && (!self.asymmetric || self.actor_aux_targets > self.vector_dim()) {
            return Err(invalid(
                "ddpg.actor_aux_targets",
                format!(
                    "needs asymmetric mode and at most the vector's {} values, got {}",
                    self.vector_dim(),
                    self.actor_aux_targets
                ),
            ));
        }
        if self.actor_aux_bottleneck && self.actor_aux_targets == 0 {
            return Err(invalid("ddpg.actor_aux_bottleneck", "needs actor_aux_targets > 0"));
        }
        if !(self.actor_aux_weight >= 0.0 && self.actor_aux_weight.is_finite()) {
            return Err(invalid("ddpg.actor_aux_weight", "must be non-negative and finite"));
        }
        if self.action_dim == 0 {
            return Err(invalid("ddpg.action_dim", "must be positive"));
        }
        if let Some(i) = self.actor_hidden.iter().position(|&h| h == 0) {
            return Err(invalid(&format!("ddpg.actor_hidden[{i}]"), "must be positive"));
        }
        if let Some(i) = self.critic_hidden.iter().position(|&h| h == 0) {
            return Err(invalid(&format!("ddpg.critic_hidden[{i}]"), "must be positive"));
        }
        if !(self.final_layer_bound > 0.0 && self.final_layer_bound.is_finite()) {
            return Err(invalid("ddpg.final_layer_bound", "must be positive and finite"));
        }
        if !(0.0..=1.0).contains(&self.gamma) {
            return Err(invalid("ddpg.gamma", format!("must be in [0, 1], got {}", self.gamma)));
        }
        if !(self.tau > 0.0 && self.tau <= 1.0) {
            return Err(invalid("ddpg.tau", format!("must be in (0, 1], got {}", self.tau)));
        }
        if self.batch_size == 0 {
            return Err(invalid("ddpg.batch_size", "must be positive"));
        }
        if self.replay_capacity == 0 {
            return Err(invalid("ddpg.replay_capacity", "must be positive"));
        }
        if self.batch_size > self.replay_capacity {
            return Err(invalid(
                "ddpg.batch_size",
                format!(
                    "{} is larger than the replay (ddpg.replay_capacity = {}): no batch could ever be drawn",
                    self.batch_size, self.replay_capacity
                ),
            ));
        }
        let pixels = self.encoder.as_ref().map_or(0, |e| e.pixels());
        crate::resources::check_memory(
            "ddpg.replay_capacity",
            &format!("a replay of {} transitions", self.replay_capacity),
            crate::ReplayBuffer::bytes_for(self.replay_capacity, self.obs_dim, self.action_dim, pixels),
        )?;
        // a batch's copies and each layer's activations and gradients, forward and backward (an
        // estimate from below: what it must at least hold)
        let widest = self.actor_hidden.iter().chain(&self.critic_hidden).sum::<usize>() as u128;
        let per_sample = 2 * self.obs_dim as u128 + self.action_dim as u128 + 4 + 4 * widest;
        crate::resources::check_memory(
            "ddpg.batch_size",
            &format!("a batch of {}", self.batch_size),
            4 * self.batch_size as u128 * per_sample,
        )?;
        if !(1..=64).contains(&self.threads) {
            return Err(invalid(
                "ddpg.threads",
                format!("must be in 1..=64, got {}", self.threads),
            ));
        }
        self.actor_adam.validate("ddpg.actor_adam")?;
        self.critic_adam.validate("ddpg.critic_adam")?;
        self.action_bounds.validate("ddpg.action_bounds", self.action_dim)?;
        if let Some(e) = &self.encoder {
            e.validate("ddpg.encoder")?;
            if e.pixels() > self.obs_dim {
                return Err(invalid(
                    "ddpg.obs_dim",
                    format!("smaller than the encoder's image ({} values)", e.pixels()),
                ));
            }
        }
        Ok(())
    }
}
