//! # Stage 1: learning to fixate objects from stereo pixels
//!
//! The paper's Section II.C and its ref. \[11\]: the robot moves its 3 camera joints (a common
//! tilt, two pans) until the object is at the centre of both images. The reward is weakly
//! supervised: an anomaly-detection localiser ([`crate::perception::AnomalyLocaliser`]) says where
//! the object is in each image; nothing comes from the simulator's geometry. After fixation the
//! camera angles `q_cam_fix` encode the object's position for stages 2-3.
//!
//! ## Deviations from the paper (and from ref. \[11\])
//! - **Asymmetric critic.** The actor sees pixels only (both images, downsampled 2x to 32x32);
//!   the critic sees the robot's own perceived object offsets in both images (from the anomaly
//!   localiser) and the head angles, not pixels. A conv DDPG update with pixel critics costs
//!   ~0.1 s here (`BENCHMARKS.md`), too slow for a laptop budget; the policy is still a map from
//!   raw pixels to actions, learned by DDPG.
//! - **Reward and termination** (not given in the paper): `r = -(e_L + e_R) / w`, `e` the
//!   perceived distance of the object from each image centre in pixels (`miss_px` when it is not
//!   seen), `w` the image width; when both are within `success_px` the episode ends with
//!   `r = success_reward` (terminal). Otherwise it is cut after `max_steps` (a time-out, which
//!   bootstraps).
//! - **Episode start.** Random object, random head; random saccades (up to 50) until the robot's
//!   own localiser sees the object in both images, so that episodes are about fixating, not
//!   searching (an eye that has lost the object has nothing to go by; with starts that needed one
//!   eye only, most failures were an eye that never found the object). While neither eye sees it
//!   the whole head is drawn again, once one eye does only the other eye's pan ([`saccade_until_seen`]:
//!   drawing the whole head until both saw it at once left one eye blind on objects that only a
//!   narrow band of pans sees, EXPERIMENTS.md, "Stage 1: the start search, one eye at a time").
//! - **The actor's encoder** ends in a spatial soft-argmax (Levine et al. 2016): each conv
//!   channel becomes an image position, the natural currency of a fixation policy. It also
//!   learns, through an auxiliary squared-error head, to predict the critic's perceived offsets
//!   from the pixels (`ddpg.actor_aux_targets = 6`): the weak supervision that makes the reward
//!   shapes the features too, instead of only dQ/da reaching them.
//! - **The localiser** is by default a memory of the empty scene indexed by the head angles, not
//!   the paper's convolutional autoencoder (still available: `anomaly.model = "autoencoder"`).
//!   The autoencoder reported blobs in nearly every view without the object and policies trained
//!   on its reward learned to fixate its false blobs (EXPERIMENTS.md, "Stage 1: the localiser
//!   (memory of the empty scene or the paper's autoencoder)"). See
//!   [`crate::perception::BackgroundModel`].
//! - **The actor's input** (`actor_input = "anomaly"`, the default) is not the raw images but
//!   what the robot's own anomaly detection makes of them: each eye's difference from its memory
//!   of the empty scene at the current head angles, scaled to its peak
//!   ([`crate::perception::Foreground`]), downsampled like the images. Still pixels in, DDPG's conv
//!   actor, no oracle; but an object whose grey is close to the table's (green, orange, cyan)
//!   shows at full scale, where the raw images (`actor_input = "pixels"`) failed most
//!   (EXPERIMENTS.md, "Stage 1: the actor's input (raw pixels, foreground maps, the perceived
//!   vector)").
//! - **Colour cameras** (`anomaly.colour`): the memory of the empty scene, the anomaly map and
//!   the actor's foreground read each pixel's R, G, B (the error is the mean over the three)
//!   instead of its grey; the simulator's cameras are grey by default and become
//!   colour ones for every task pi_fix runs in ([`FixationConfig::head_task`]). The paper does
//!   not say; ref. \[11\] trained and tested on objects "of various shapes and colours". Under the
//!   grey cameras the unseen orange and cyan boxes' faces are within a few grey levels of the
//!   table and the localiser is biased on them; in colour the fixation of unseen objects rises
//!   to 99.0-99.5% on seeds 1-5, as with the oracle reward (EXPERIMENTS.md, "Stage 1: colour or
//!   grey cameras"). The default; `anomaly.colour = false` is grey.
//! - **Ablation** `actor_input = "perceived"`: the actor reads the critic's vector instead of the
//!   pixels (the fast MLP path): a check of the RL part independent of the pixels.
//! - The exploration noise is the paper's eq. (11) with `sigma` per head joint (the paper gives
//!   stage-3 values only).
//! - **Two update threads** (`ddpg.threads = 2`): the batch's halves are summed in a fixed order,
//!   so a run is deterministic for a given thread count, but 1 and 2 threads give different runs.
//! - **Checkpoints** (not in the paper): every `checkpoint_every` episodes the caller may save the
//!   loop's whole state ([`PolicyState`] and the random stream) and resume exactly; the noise needs
//!   none, being reset at each episode's start.

use std::time::Instant;

use rand::Rng;
use serde::{Deserialize, Serialize};
use within_reach_learn::burn_nets::ConvEncoderConfig;
use within_reach_learn::{ActionBounds, AdamConfig, Ddpg, DdpgConfig, NoiseConfig, PaperNoise, ReplayBuffer};
use within_reach_sim::{GreyImage, World};

use crate::config::Preset;
use crate::perception::{AnomalyConfig, BackgroundModel, Foreground, ObjectLocaliser};
use crate::tasks::{FixationTaskConfig, HeadTask};

/// Head draws at most at the start of an episode, looking for the object in both images.
pub const START_DRAWS: usize = 50;

/// Width of the critic's vector: per eye (du, dv, seen), then the 3 head angles.
pub const CRITIC_OBS: usize = 9;

/// The widths of a head-fixation DDPG (stages 1 and 2): the encoder's pixels (if any) then the
/// perceived state; the 3 head joints.
pub fn head_ddpg_dims(ddpg: &DdpgConfig) -> (usize, usize) {
    (ddpg.encoder.as_ref().map_or(0, |e| e.pixels()) + CRITIC_OBS, 3)
}

/// A head stage's `ddpg` table with its widths derived ([`head_ddpg_dims`]).
pub(crate) mod head_ddpg {
    use within_reach_learn::DdpgConfig;

    pub fn serialize<S: serde::Serializer>(c: &DdpgConfig, s: S) -> Result<S::Ok, S::Error> {
        crate::config::serialize_derived_ddpg(c, s)
    }

    pub fn deserialize<'de, D: serde::Deserializer<'de>>(d: D) -> Result<DdpgConfig, D::Error> {
        crate::config::deserialize_derived_ddpg(d, super::head_ddpg_dims)
    }
}

/// Where stage 1's reward comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RewardSource {
    /// The robot's own anomaly localiser (the method).
    Anomaly,
    /// The simulator's noiseless projection of the object (the comparison of ref. \[11\]; built by
    /// the evaluation crate, never by stage code).
    Oracle,
}

/// What the actor sees.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ActorInput {
    /// Both camera images (the method: a conv actor from pixels).
    Pixels,
    /// The critic's vector: the localiser's perceived offsets and the head angles (an ablation:
    /// the policy then needs the localiser at run time too; the fast MLP path, no encoder).
    Perceived,
    /// Both eyes' foreground maps instead of the raw images: the difference from the robot's own
    /// memory of the empty scene, normalised to its peak ([`crate::perception::Foreground`]);
    /// the same conv actor. Needs `anomaly.model = "memory"`.
    Anomaly,
}

/// Everything stage 1 trains with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FixationConfig {
    /// The task: episode length, action bound, initial head range, objects.
    pub task: FixationTaskConfig,
    /// The anomaly localiser that gives the reward (default: the memory of the empty scene, in
    /// colour: `anomaly.colour = true`, both presets; `false` gives the simulator's default grey cameras;
    /// EXPERIMENTS.md, "Stage 1: colour or grey cameras").
    pub anomaly: AnomalyConfig,
    /// DDPG (asymmetric): actor on `[2, 32, 32]` pixels, critic on the 9-value perceived state;
    /// it runs on the learning core's fast conv path (`ddpg.conv_backend = "fast"`; `"burn"` is
    /// the autodiff reference, slower per update). With `ddpg.encoder.channels = 4` and
    /// `ddpg.obs_dim = 4105` the actor also sees both image centres at full resolution (the
    /// foveae, see [`observe`]); off by default, being no better (EXPERIMENTS.md, "Stage 1: the
    /// actor's input (raw pixels, foreground maps, the perceived vector)"). `ddpg.obs_dim` and
    /// `ddpg.action_dim` are derived ([`head_ddpg_dims`]), not keys.
    #[serde(with = "head_ddpg")]
    pub ddpg: DdpgConfig,
    /// Exploration noise, eq. (11), one sigma per head joint.
    pub noise: NoiseConfig,
    /// Training episodes (the quick preset 3000, the paper preset 8000; EXPERIMENTS.md, "Stage 1:
    /// the training length (2000, 3000 or 4000 episodes)").
    pub episodes: usize,
    /// Transitions collected before the first update (default 500).
    pub warmup_transitions: usize,
    /// Perceived distance in pixels under which both eyes count as fixating (default 1.0, both
    /// presets). The robot stops on its own verdict, so the true error is the localiser's bias
    /// plus up to this: 1.0 fixates unseen objects better than 1.5, in longer episodes
    /// (EXPERIMENTS.md, "Stage 1: the stopping threshold (success_px 1.5 or 1.0)").
    pub success_px: f32,
    /// Perceived distance charged for an eye that does not see the object (default 40).
    pub miss_px: f32,
    /// Reward of the terminal success step (default 0; 1 gave no gain: EXPERIMENTS.md, "Stage 1:
    /// DDPG settings, threads and the seed-to-seed spread").
    pub success_reward: f32,
    /// Downsampling of the camera images for the actor (default 2: 64x64 -> 32x32).
    pub downsample: usize,
    /// The reward's localiser (default `anomaly`; `oracle` for the comparison of ref. \[11\]).
    pub reward: RewardSource,
    /// The actor's input (default `anomaly`: the foreground maps of both images; `pixels`: the
    /// raw images; `perceived` for the ablation, which also needs `ddpg.encoder` unset and
    /// `ddpg.obs_dim = 9`: use [`FixationConfig::perceived_actor`]). `anomaly` fixates better and
    /// in fewer steps than `pixels` (EXPERIMENTS.md, "Stage 1: the actor's input (raw pixels,
    /// foreground maps, the perceived vector)").
    pub actor_input: ActorInput,
    /// Episodes between checkpoints of everything the loop carries (agent with its Adam states
    /// and targets, replay buffer, the random stream, counters), for an exact resume (default
    /// 500; 0: none).
    pub checkpoint_every: usize,
}

impl Default for FixationConfig {
    /// The `paper` preset (the paper gives no stage-1 settings: the quick preset's readings,
    /// trained longer).
    fn default() -> Self {
        FixationConfig::preset(Preset::Paper)
    }
}

impl FixationConfig {
    /// The quick preset, which the others derive from.
    fn quick() -> Self {
        let task = FixationTaskConfig::default();
        let side = 32;
        let b = task.action_bound;
        FixationConfig {
            ddpg: DdpgConfig {
                obs_dim: 2 * side * side + CRITIC_OBS,
                action_dim: 3,
                actor_hidden: vec![128],
                critic_hidden: vec![128, 128],
                // gamma 0.5, nearly myopic: the greedy move is the right one here (EXPERIMENTS.md,
                // "Stage 1: DDPG settings, threads and the seed-to-seed spread")
                gamma: 0.5,
                tau: 0.005,
                batch_size: 32,
                replay_capacity: 30_000,
                // learning rates 1e-3 with auxiliary weight 10 (below): better than 3e-4 with
                // weight 1 (EXPERIMENTS.md, "Stage 1: DDPG settings, threads and the seed-to-seed
                // spread", as for the strides 2/1/1 and the spatial soft-argmax)
                actor_adam: AdamConfig::with_lr(1e-3),
                critic_adam: AdamConfig::with_lr(1e-3),
                action_bounds: ActionBounds::uniform(3, -b, b),
                encoder: Some(ConvEncoderConfig {
                    channels: 2,
                    height: side,
                    width: side,
                    conv_channels: vec![17, 32, 32],
                    kernels: vec![5, 3, 3],
                    strides: vec![2, 1, 1],
                    features: 128,
                    spatial_softmax: true,
                }),
                asymmetric: true,
                actor_aux_targets: 6,
                actor_aux_weight: 10.0,
                // two update threads (the batch's halves, the second on rayon's pool): a faster
                // update (EXPERIMENTS.md, "Stage 1: DDPG settings, threads and the seed-to-seed
                // spread"; BENCHMARKS.md)
                threads: 2,
                ..DdpgConfig::default()
            },
            // eq. (11) with sigma 0.03 per head joint (EXPERIMENTS.md, "Stage 1: DDPG settings,
            // threads and the seed-to-seed spread")
            noise: NoiseConfig {
                theta: 0.8,
                mu: 0.0,
                sigma: vec![0.03, 0.03, 0.03],
            },
            task,
            // colour cameras: the grey ones bias the localiser on low-contrast objects
            // (EXPERIMENTS.md, "Stage 1: colour or grey cameras"); the simulator's default
            // camera stays grey
            anomaly: AnomalyConfig {
                colour: true,
                ..AnomalyConfig::default()
            },
            // 3000 episodes: better than 2000, no worse than 4000 (EXPERIMENTS.md, "Stage 1: the
            // training length (2000, 3000 or 4000 episodes)")
            episodes: 3000,
            warmup_transitions: 500,
            success_px: 1.0,
            miss_px: 40.0,
            success_reward: 0.0,
            downsample: 2,
            reward: RewardSource::Anomaly,
            actor_input: ActorInput::Anomaly,
            checkpoint_every: 500,
        }
    }
}

impl FixationConfig {
    /// A named preset: `quick` (fits a laptop's 10 minutes), `paper` (longer training; the paper
    /// gives no stage-1 settings), `tiny` (seconds, for tests).
    pub fn preset(preset: Preset) -> Self {
        let d = FixationConfig::quick();
        match preset {
            Preset::Quick => d,
            // the paper gives no stage-1 settings: the quick preset, trained longer
            Preset::Paper => FixationConfig { episodes: 8000, ..d },
            Preset::Tiny => {
                let mut c = FixationConfig {
                    episodes: 3,
                    warmup_transitions: 8,
                    checkpoint_every: 2,
                    anomaly: AnomalyConfig {
                        memory_step: 0.1,
                        ..d.anomaly.clone()
                    },
                    ..d
                };
                c.task.max_steps = 4;
                c.ddpg.batch_size = 4;
                c
            }
        }
    }

    /// The reward and success rule.
    pub fn reward_rule(&self) -> FixationReward {
        FixationReward {
            success_px: self.success_px,
            miss_px: self.miss_px,
            success_reward: self.success_reward,
        }
    }

    /// The training loop's settings (`foreground`: what an `anomaly` actor sees through).
    pub fn policy_loop(&self, foreground: Option<Foreground>) -> PolicyLoop {
        PolicyLoop {
            episodes: self.episodes,
            warmup_transitions: self.warmup_transitions,
            noise: self.noise.clone(),
            rule: self.reward_rule(),
            downsample: self.downsample,
            input: self.actor_input,
            foreground,
        }
    }

    /// This config with the actor on the perceived vector instead of pixels (the ablation).
    pub fn perceived_actor(mut self) -> Self {
        self.actor_input = ActorInput::Perceived;
        self.ddpg.encoder = None;
        self.ddpg.asymmetric = false;
        self.ddpg.actor_aux_targets = 0;
        self.ddpg.actor_aux_bottleneck = false;
        self.ddpg.obs_dim = CRITIC_OBS;
        self
    }

    /// A head task on `world` with this stage's task settings, its cameras the ones the
    /// localiser and the actor's foreground read (colour ones with `anomaly.colour`). Every task
    /// pi_fix runs in is made here.
    pub fn head_task(&self, world: &World) -> HeadTask {
        let mut task = HeadTask::new(world.clone(), self.task.clone());
        task.world.set_colour_cameras(self.anomaly.colour);
        task
    }

    /// Range checks; the error names the key.
    pub fn validate(&self) -> within_reach_learn::Result<()> {
        use within_reach_learn::LearnError;
        let bad = |key: &str, reason: String| LearnError::InvalidConfig {
            field: key.to_string(),
            reason,
        };
        if self.episodes == 0 {
            return Err(bad("episodes", "must be positive".into()));
        }
        if !(self.success_px > 0.0 && self.success_px.is_finite()) {
            return Err(bad("success_px", format!("must be positive, got {}", self.success_px)));
        }
        if !(self.miss_px >= self.success_px && self.miss_px.is_finite()) {
            return Err(bad(
                "miss_px",
                format!("must be at least success_px, got {}", self.miss_px),
            ));
        }
        if self.downsample == 0 || 64 % self.downsample != 0 {
            return Err(bad("downsample", format!("must divide 64, got {}", self.downsample)));
        }
        let t = &self.task;
        if t.max_steps == 0 {
            return Err(bad("task.max_steps", "must be positive".into()));
        }
        if !(t.action_bound > 0.0 && t.action_bound.is_finite()) {
            return Err(bad(
                "task.action_bound",
                format!("must be positive, got {}", t.action_bound),
            ));
        }
        for (key, [lo, hi]) in [
            ("task.initial_tilt", t.initial_tilt),
            ("task.initial_pan", t.initial_pan),
            ("task.tilt_range", t.tilt_range),
        ]
        .into_iter()
        .filter_map(|(k, r)| r.map(|r| (k, r)))
        {
            if !(lo <= hi && lo.is_finite() && hi.is_finite()) {
                return Err(bad(
                    key,
                    format!("must be [low, high] with low <= high, got [{lo}, {hi}]"),
                ));
            }
        }
        let a = &self.anomaly;
        if a.background_views < 2 || a.epochs == 0 {
            return Err(bad(
                "anomaly.background_views",
                "needs at least 2 views and 1 epoch".into(),
            ));
        }
        // sigma's length (one per head joint), every value finite and in range
        self.noise.validate("noise", 3)?;
        // the localiser's views of the empty scene: two 64 x 64 colour images each, as floats
        within_reach_learn::resources::check_memory(
            "anomaly.background_views",
            &format!("{} views of the empty scene", a.background_views),
            a.background_views as u128 * 2 * 64 * 64 * 3 * 4,
        )?;
        self.ddpg.validate()?;
        if self.ddpg.action_dim != 3 {
            return Err(bad("ddpg.action_dim", "must be 3 (tilt, pan_left, pan_right)".into()));
        }
        crate::perception::check_colour(&self.anomaly)?;
        if self.actor_input == ActorInput::Perceived {
            if self.ddpg.encoder.is_some() || self.ddpg.obs_dim != CRITIC_OBS {
                return Err(bad(
                    "actor_input",
                    format!("`perceived` needs no ddpg.encoder and ddpg.obs_dim = {CRITIC_OBS}"),
                ));
            }
            return Ok(());
        }
        if self.actor_input == ActorInput::Anomaly && self.anomaly.model != BackgroundModel::Memory {
            return Err(bad(
                "actor_input",
                "`anomaly` needs anomaly.model = \"memory\" (the foreground is the memory's difference); \
                 use actor_input = \"pixels\" with the autoencoder"
                    .into(),
            ));
        }
        let want = self.ddpg.encoder.as_ref().map(|e| (e.channels, e.height, e.width));
        let side = 64 / self.downsample;
        let c = if uses_fovea(&self.ddpg) { 4 } else { 2 };
        if want != Some((c, side, side)) || self.ddpg.obs_dim != c * side * side + CRITIC_OBS {
            return Err(bad(
                "ddpg.encoder",
                format!(
                    "must take {c} x {side} x {side} pixels (downsample {}; 2 channels, or 4 with \
                     the foveae) and ddpg.obs_dim {}",
                    self.downsample,
                    c * side * side + CRITIC_OBS
                ),
            ));
        }
        Ok(())
    }
}

/// One episode's figures, as written to `metrics.csv`.
#[derive(Debug, Clone, Serialize)]
pub struct EpisodeMetrics {
    pub episode: usize,
    pub steps: usize,
    pub episode_return: f32,
    /// The robot's own verdict: both perceived errors within `success_px` at the end.
    pub perceived_success: bool,
    /// Perceived error at the end (mean of both eyes, pixels).
    pub perceived_error_px: f32,
    /// Perceived error at the end in each eye (left, right), pixels.
    pub perceived_errors_px: [f32; 2],
    pub critic_loss: f32,
    pub mean_q: f32,
    pub wall_s: f64,
}

/// True when `ddpg`'s encoder takes 4 channels: both whole images (downsampled) and both
/// foveae (see [`observe`]).
pub fn uses_fovea(ddpg: &DdpgConfig) -> bool {
    ddpg.encoder.as_ref().is_some_and(|e| e.channels == 4)
}

/// The observation: the actor's downsampled pixels, then the critic's perceived state. With
/// `fovea`, the two downsampled images are followed by each image's centre at full resolution
/// (the central `w / downsample` square): 4 channels, coarse left, coarse right, fovea left,
/// fovea right. With `input = Anomaly` the actor's two channels are `foreground`'s maps of the
/// images (downsampled the same way) instead of the images.
#[allow(clippy::too_many_arguments)]
pub fn observe(
    left: &GreyImage,
    right: &GreyImage,
    perceived: &Perceived,
    head: [f32; 3],
    downsample: usize,
    fovea: bool,
    input: ActorInput,
    foreground: Option<&Foreground>,
    out: &mut Vec<f32>,
) {
    out.clear();
    if input == ActorInput::Anomaly {
        let fg = foreground.expect("actor_input = anomaly needs the foreground (checked where the policy is built)");
        let mut maps = Vec::with_capacity(2 * left.pixels.len());
        fg.maps(head, left, right, &mut maps);
        let (w, h) = (left.width, left.height);
        for map in maps.chunks_exact(w * h) {
            downsampled_map(map, w, h, downsample, out);
        }
    }
    let images: &[&GreyImage] = if input == ActorInput::Pixels {
        &[left, right]
    } else {
        &[]
    };
    downsampled(images, downsample, out);
    if fovea && !images.is_empty() {
        for img in images {
            let (w, h) = (img.width / downsample, img.height / downsample);
            let (x0, y0) = ((img.width - w) / 2, (img.height - h) / 2);
            for j in 0..h {
                for i in 0..w {
                    out.push(img.get(x0 + i, y0 + j) as f32 / 255.0);
                }
            }
        }
    }
    let half = [left.width as f32 / 2.0, left.height as f32 / 2.0];
    for p in perceived {
        match p {
            Some([u, v]) => out.extend([(u - half[0]) / half[0], (v - half[1]) / half[1], 1.0]),
            None => out.extend([0.0, 0.0, 0.0]),
        }
    }
    out.extend(head);
}

/// Appends a `w x h` map averaged over `downsample x downsample` blocks.
fn downsampled_map(map: &[f32], w: usize, h: usize, downsample: usize, out: &mut Vec<f32>) {
    let norm = 1.0 / (downsample * downsample) as f32;
    for j in 0..h / downsample {
        for i in 0..w / downsample {
            let mut s = 0.0f32;
            for dj in 0..downsample {
                let row = &map[(j * downsample + dj) * w + i * downsample..];
                s += row[..downsample].iter().sum::<f32>();
            }
            out.push(s * norm);
        }
    }
}

/// Appends each image averaged over `downsample x downsample` blocks, in [0, 1].
fn downsampled(images: &[&GreyImage], downsample: usize, out: &mut Vec<f32>) {
    for img in images {
        let (w, h) = (img.width / downsample, img.height / downsample);
        let norm = 1.0 / (255.0 * (downsample * downsample) as f32);
        for j in 0..h {
            for i in 0..w {
                let mut s = 0u32;
                for dj in 0..downsample {
                    for di in 0..downsample {
                        s += img.get(i * downsample + di, j * downsample + dj) as u32;
                    }
                }
                out.push(s as f32 * norm);
            }
        }
    }
}

/// When a head fixation is done and what each step is worth (stages 1 and 2 share it): the
/// reward is `-(e_L + e_R) / w` with `e` each eye's perceived distance from the image centre
/// (`miss_px` when unseen) and `w` the image width, `success_reward` on the terminal success.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FixationReward {
    pub success_px: f32,
    pub miss_px: f32,
    pub success_reward: f32,
}

impl FixationReward {
    /// Each eye's perceived distance from its image centre.
    pub fn errors(&self, perceived: &Perceived, width: usize, height: usize) -> [f32; 2] {
        perceived_errors(perceived, width, height, self.miss_px)
    }

    /// The reward of reaching `perceived`, and whether it is the terminal success.
    pub fn reward(&self, perceived: &Perceived, width: usize, height: usize) -> (f32, bool) {
        let e = self.errors(perceived, width, height);
        let success = perceived.iter().all(Option::is_some) && e.iter().all(|&e| e < self.success_px);
        if success {
            (self.success_reward, true)
        } else {
            (-(e[0] + e[1]) / width as f32, false)
        }
    }
}

/// A target's pixel position in (left, right) images, `None` where it is not seen.
pub type Perceived = [Option<[f32; 2]>; 2];

/// Perceived distance of each eye's detection from its image centre (`miss` when unseen).
pub fn perceived_errors(perceived: &Perceived, width: usize, height: usize, miss: f32) -> [f32; 2] {
    let c = [width as f32 / 2.0, height as f32 / 2.0];
    perceived.map(|p| {
        p.map_or(miss, |[u, v]| {
            ((u - c[0]).powi(2) + (v - c[1]).powi(2)).sqrt().min(miss)
        })
    })
}

/// The reward of reaching `perceived`, and whether it is the terminal success.
pub fn reward(cfg: &FixationConfig, perceived: &Perceived, width: usize, height: usize) -> (f32, bool) {
    cfg.reward_rule().reward(perceived, width, height)
}

/// The trained fixation policy pi_fix: a DDPG actor on pixels (or, in the ablation, on the
/// perceived vector).
pub struct FixationPolicy {
    pub agent: Ddpg,
    pub downsample: usize,
    pub input: ActorInput,
    /// What an `anomaly` actor sees through (`None` for the other inputs).
    pub foreground: Option<Foreground>,
    obs: Vec<f32>,
}

impl FixationPolicy {
    /// Wraps a trained agent; an `anomaly` actor needs its `foreground` (an error names the key
    /// when it is missing).
    pub fn new(
        agent: Ddpg,
        downsample: usize,
        input: ActorInput,
        foreground: Option<Foreground>,
    ) -> within_reach_learn::Result<Self> {
        check_foreground(input, foreground.as_ref())?;
        Ok(FixationPolicy {
            agent,
            downsample,
            input,
            foreground,
            obs: Vec::new(),
        })
    }

    /// The head action for the current images; `perceived` (the localiser's output) is read by
    /// the ablation's actor only: the pixel actor ignores the critic's vector.
    pub fn act(&mut self, left: &GreyImage, right: &GreyImage, perceived: &Perceived, head: [f32; 3]) -> [f32; 3] {
        let p = if self.input == ActorInput::Perceived {
            perceived
        } else {
            &[None, None]
        };
        let fovea = uses_fovea(self.agent.config());
        let fg = self.foreground.as_ref();
        observe(
            left,
            right,
            p,
            head,
            self.downsample,
            fovea,
            self.input,
            fg,
            &mut self.obs,
        );
        let mut a = [0.0f32; 3];
        self.agent
            .act(&self.obs, &mut a)
            .expect("the policy's observation matches its config");
        a
    }
}

/// An `anomaly` actor needs a foreground: the error names the key.
pub fn check_foreground(input: ActorInput, foreground: Option<&Foreground>) -> within_reach_learn::Result<()> {
    if input == ActorInput::Anomaly && foreground.is_none() {
        return Err(within_reach_learn::LearnError::InvalidConfig {
            field: "actor_input".into(),
            reason: "an `anomaly` actor needs the localiser's memory of the empty scene".into(),
        });
    }
    Ok(())
}

/// What a head-fixation episode looks at: how an episode starts and how the robot perceives its
/// target. Stage 1's is the object through the anomaly localiser ([`ObjectTarget`]), stage 2's
/// the hand through the finger motion (`crate::hand_eye::HandTarget`).
pub trait FixationTarget {
    /// Sets up an episode (the object or the arm, the head) and returns the first perception.
    fn start<R: Rng>(&mut self, task: &mut HeadTask, rng: &mut R) -> Perceived;
    /// Where the target is in the current images of `task`.
    fn perceive(&mut self, task: &mut HeadTask) -> Perceived;
}

/// Stage 1's target: a random object, found by an object localiser.
pub struct ObjectTarget<'a> {
    pub localiser: &'a mut dyn ObjectLocaliser,
}

impl FixationTarget for ObjectTarget<'_> {
    fn start<R: Rng>(&mut self, task: &mut HeadTask, rng: &mut R) -> Perceived {
        start_episode(task, self.localiser, rng)
    }

    fn perceive(&mut self, task: &mut HeadTask) -> Perceived {
        self.localiser.locate(&task.world, &task.left, &task.right)
    }
}

/// Starts an episode: random object, random head until the localiser sees the object in both
/// images (up to [`START_DRAWS`] draws; random saccades, the search is not what stage 1 learns).
/// Returns the perception of the first view.
pub fn start_episode(task: &mut HeadTask, localiser: &mut dyn ObjectLocaliser, rng: &mut impl Rng) -> Perceived {
    task.reset_object(rng);
    saccade_until_seen(task, localiser, rng)
}

/// The localiser's view of the current images, then random saccades (up to [`START_DRAWS`])
/// until it sees the object in both; the last perception. While neither eye sees the object the
/// whole head is drawn again; once one eye sees it, only the other eye's pan is, the tilt and the
/// seeing eye staying where they are. Before, the whole head was drawn until both eyes saw the
/// object at once, and objects that only a narrow band of pans sees (the table's corner near the
/// body) often started with one eye blind (EXPERIMENTS.md, "Stage 1: the start search, one eye at a
/// time").
pub fn saccade_until_seen(task: &mut HeadTask, localiser: &mut dyn ObjectLocaliser, rng: &mut impl Rng) -> Perceived {
    let mut perceived = localiser.locate(&task.world, &task.left, &task.right);
    for _ in 0..START_DRAWS {
        let head = match perceived {
            [Some(_), Some(_)] => break,
            [None, None] => task.random_head(rng),
            [seen_left, _] => {
                let mut head = task.world.head_angles();
                head[if seen_left.is_some() { 2 } else { 1 }] = task.random_pan(rng);
                head
            }
        };
        task.world.set_head(&head);
        task.render();
        perceived = localiser.locate(&task.world, &task.left, &task.right);
    }
    perceived
}

/// Runs one episode of `policy` (no noise) on `target` with the robot's own termination rule;
/// returns the number of steps.
pub fn run_target_episode<T: FixationTarget>(
    rule: &FixationReward,
    task: &mut HeadTask,
    policy: &mut FixationPolicy,
    target: &mut T,
    rng: &mut impl Rng,
) -> usize {
    let mut perceived = target.start(task, rng);
    let (w, h) = (task.left.width, task.left.height);
    for t in 0..task.config.max_steps {
        let a = policy.act(&task.left, &task.right, &perceived, task.world.head_angles());
        let timeout = task.step(&a);
        perceived = target.perceive(task);
        if rule.reward(&perceived, w, h).1 || timeout {
            return t + 1;
        }
    }
    task.config.max_steps
}

/// [`run_target_episode`] on stage 1's target.
pub fn run_policy_episode(
    cfg: &FixationConfig,
    task: &mut HeadTask,
    policy: &mut FixationPolicy,
    localiser: &mut dyn ObjectLocaliser,
    rng: &mut impl Rng,
) -> usize {
    run_target_episode(&cfg.reward_rule(), task, policy, &mut ObjectTarget { localiser }, rng)
}

/// What the DDPG loop of stages 1 and 2 carries from one episode to the next: what a checkpoint
/// holds (with the caller's random stream and the caller's own state), and where a resumed loop
/// starts. The exploration noise needs no place here: it is reset to mu at each episode's start.
pub struct PolicyState {
    /// The next episode to run (0 at the start).
    pub next_episode: usize,
    /// The agent: networks, targets, Adam states, update count.
    pub agent: Ddpg,
    /// The replay buffer.
    pub replay: ReplayBuffer,
    /// The last update's critic loss and mean Q (NaN before the first update), for the metrics.
    pub critic_loss: f32,
    pub mean_q: f32,
}

impl PolicyState {
    /// The state before the first episode.
    pub fn new(agent: Ddpg, replay: ReplayBuffer) -> Self {
        PolicyState {
            next_episode: 0,
            agent,
            replay,
            critic_loss: f32::NAN,
            mean_q: f32::NAN,
        }
    }

    /// True when a checkpoint is due after the episode just finished (see [`checkpoint_due`]).
    pub fn checkpoint_due(&self, every: usize, episodes: usize) -> bool {
        checkpoint_due(self.next_episode, every, episodes)
    }
}

/// The checkpoint rule of every stage: with `next_episode` episodes done, one is due every
/// `every` episodes (0: never), not after the last of `episodes` (the stage's final artifacts
/// follow it).
pub fn checkpoint_due(next_episode: usize, every: usize, episodes: usize) -> bool {
    every > 0 && next_episode.is_multiple_of(every) && next_episode < episodes
}

/// What every stage's loop does after an episode, with `next_episode` episodes done: whether to
/// write a checkpoint (one is due, or a stop was asked with episodes left: the stop's checkpoint
/// is where `--resume` continues), and the stop asked ([`within_reach_learn::stop`]), if any.
pub fn after_episode(next_episode: usize, every: usize, episodes: usize) -> (bool, Option<i32>) {
    let stop = within_reach_learn::stop::requested().filter(|_| next_episode < episodes);
    (stop.is_some() || checkpoint_due(next_episode, every, episodes), stop)
}

/// A checkpoint hook of stage 1: called with the loop's state and the random stream after every
/// `checkpoint_every` episodes.
pub type PolicyCheckpointHook<'a, R> = &'a mut dyn FnMut(&PolicyState, &R) -> within_reach_learn::Result<()>;

/// The settings of the DDPG loop shared by stages 1 and 2.
#[derive(Debug, Clone)]
pub struct PolicyLoop {
    pub episodes: usize,
    pub warmup_transitions: usize,
    pub noise: NoiseConfig,
    pub rule: FixationReward,
    pub downsample: usize,
    pub input: ActorInput,
    /// What an `anomaly` actor sees through.
    pub foreground: Option<Foreground>,
}

/// The DDPG loop of a head-fixation policy: episodes `state.next_episode..settings.episodes` of
/// `target`, one update per step once the replay holds `warmup_transitions`. `on_episode` sees
/// each episode's metrics, the task as the episode ended (stage 2 reads the arm and head angles
/// there), and the loop's state and random stream between episodes (for checkpoints); its error
/// stops the loop.
pub fn train_policy<T: FixationTarget, R: Rng>(
    task: &mut HeadTask,
    state: &mut PolicyState,
    settings: &PolicyLoop,
    target: &mut T,
    rng: &mut R,
    mut on_episode: impl FnMut(&EpisodeMetrics, &HeadTask, &PolicyState, &R) -> within_reach_learn::Result<()>,
) -> within_reach_learn::Result<()> {
    let s = settings;
    let mut noise = PaperNoise::new(s.noise.clone());
    let b = task.config.action_bound;
    let batch = state.agent.config().batch_size;
    let fovea = uses_fovea(state.agent.config());
    let (mut obs, mut next_obs) = (Vec::new(), Vec::new());
    let start = Instant::now();
    for episode in state.next_episode..s.episodes {
        // --- reset: the target and the head, noise back to mu ---
        let mut perceived = target.start(task, rng);
        noise.reset();
        let (w, h) = (task.left.width, task.left.height);
        let observe_task = |task: &HeadTask, perceived: &Perceived, out: &mut Vec<f32>| {
            let head = task.world.head_angles();
            observe(
                &task.left,
                &task.right,
                perceived,
                head,
                s.downsample,
                fovea,
                s.input,
                s.foreground.as_ref(),
                out,
            )
        };
        observe_task(task, &perceived, &mut obs);
        let (mut ret, mut steps) = (0.0f32, 0);
        let success = loop {
            // --- a_t = pi(s_t) + noise, eq. (11) ---
            let mut a = [0.0f32; 3];
            state.agent.act(&obs, &mut a)?;
            for (ai, j) in a.iter_mut().zip(noise.sample(rng)) {
                *ai = (*ai + j).clamp(-b, b);
            }
            let timeout = task.step(&a);
            steps += 1;
            // --- reward from the robot's own perception of s_{t+1} ---
            perceived = target.perceive(task);
            let (r, done) = s.rule.reward(&perceived, w, h);
            observe_task(task, &perceived, &mut next_obs);
            // success is terminal; a time-out bootstraps
            state.replay.push(&obs, &a, r, &next_obs, done, timeout && !done)?;
            ret += r;
            if state.replay.len() >= s.warmup_transitions.max(batch) {
                let stats = state.agent.update(&state.replay, rng)?;
                state.critic_loss = stats.critic_loss;
                state.mean_q = stats.mean_q;
            }
            std::mem::swap(&mut obs, &mut next_obs);
            if done || timeout {
                break done;
            }
        };
        let e = s.rule.errors(&perceived, w, h);
        let m = EpisodeMetrics {
            episode,
            steps,
            episode_return: ret,
            perceived_success: success,
            perceived_error_px: (e[0] + e[1]) / 2.0,
            perceived_errors_px: e,
            critic_loss: state.critic_loss,
            mean_q: state.mean_q,
            wall_s: start.elapsed().as_secs_f64(),
        };
        state.next_episode = episode + 1;
        on_episode(&m, task, state, rng)?;
    }
    Ok(())
}

/// Stage 1's training loop, from the start or (`resume`) from a checkpoint's state with `rng`
/// restored to the checkpoint's stream. `localiser` gives the reward (the anomaly localiser; the
/// evaluation crate passes an oracle one for the comparison of ref. \[11\]). `checkpoint` is called
/// every `checkpoint_every` episodes; `on_episode` sees each episode's metrics (progress bars,
/// CSV rows).
#[allow(clippy::too_many_arguments)]
pub fn train<R: Rng>(
    world: &World,
    cfg: &FixationConfig,
    localiser: &mut dyn ObjectLocaliser,
    foreground: Option<Foreground>,
    rng: &mut R,
    resume: Option<PolicyState>,
    mut checkpoint: Option<PolicyCheckpointHook<'_, R>>,
    mut on_episode: impl FnMut(&EpisodeMetrics),
) -> within_reach_learn::Result<FixationPolicy> {
    cfg.validate()?;
    let mut world = world.clone();
    world.reset_arm(&world.roles().posture.rest.clone());
    let mut task = cfg.head_task(&world);
    let mut state = match resume {
        Some(st) => st,
        None => {
            let agent = Ddpg::new(&cfg.ddpg, rng)?;
            PolicyState::new(agent, ReplayBuffer::for_config(&cfg.ddpg)?)
        }
    };
    let settings = cfg.policy_loop(foreground);
    check_foreground(cfg.actor_input, settings.foreground.as_ref())?;
    let mut target = ObjectTarget { localiser };
    train_policy(&mut task, &mut state, &settings, &mut target, rng, |m, _, st, rng| {
        on_episode(m);
        let (save, stop) = after_episode(st.next_episode, cfg.checkpoint_every, cfg.episodes);
        if let Some(hook) = checkpoint.as_mut().filter(|_| save) {
            hook(st, rng)?;
        }
        stop.map_or(Ok(()), |s| Err(within_reach_learn::stop::stopped(s, st.next_episode)))
    })?;
    FixationPolicy::new(state.agent, cfg.downsample, cfg.actor_input, settings.foreground)
}

impl crate::config::ConfigFile for FixationConfig {
    const TABLE: Option<&'static str> = Some("fixation");
}
