//! # Stage 3: learning to touch, and to predict reachability (Algorithm 1)
//!
//! The paper's Section II.E. The robot fixates the object with pi_fix (stage 1), so that its
//! camera angles `q_cam_fix` encode where the object is; then DDPG moves the arm's joints until the
//! palm touches it. The shaping reward compares `q_cam_fix` with `f_eta(q_robot)` (stage 2), the
//! camera angles that would fixate the hand: no kinematic model anywhere. From episode `N_start`
//! on, the pairs `(q_cam_fix, success)` fill a circular database D on which the reachability net
//! `Re_alpha(q_cam) -> P` learns to tell, from the gaze alone, whether the object is within reach.
//!
//! [`train`] is Algorithm 1 top to bottom; its comments quote the lines of the listing as
//! printed in the paper (`A1: "..."`), in order.
//!
//! ## Deviations from the paper (and choices it leaves open)
//! - **State** (18 values on the paper's body): `q_cam_fix` (3), `q_robot` (one per arm joint:
//!   7), the touch bits (one per touch area: 8), raw radians and 0/1, as in the paper. Another
//!   body's widths come from its roles file ([`ReachConfig::for_body`]); Table III's per-joint
//!   sigma, written for 7 joints, is read proportionally on an arm of another joint count (the
//!   joints nearer the shoulder small, those nearer the wrist large: [`crate::config::per_joint`]).
//! - **Action bound** (not given): each `delta q` component within `ddpg.action_bounds` (the
//!   paper preset +-0.05 rad per step, the quick preset +-0.1: EXPERIMENTS.md, "Stage 3: the
//!   action bound"), enforced by inverting gradients (the learning core) and clamped, with the
//!   noise added, before the simulator sees it.
//! - **"Blocked"** is the simulator's refusal of a move that would push a link into the table, the
//!   object or the body (`ArmOutcome::blocked`). The refused step is still a transition (the arm did
//!   not move, its reward is charged); the next step is the backward action (`A1: "if blocked:
//!   apply a backward action"`, one step of the episode's budget): the arm
//!   returns to the last configuration that touched nothing, no transition, no update.
//! - **A refused step's s_{t+1}** is the state sensed after the refused step, as the listing
//!   orders it; the state is the paper's 18 values (a bit for "refused" and storing the state
//!   after the backward action instead were not adopted: EXPERIMENTS.md, "Stage 3: the
//!   refused-command bit" and "Stage 3: a refused step's next state").
//! - **Guarded steps** (`guarded_halvings`, default 0 = off, the quick preset 2): the simulator
//!   refuses a whole step that would penetrate, where Gazebo's arm stops at the contact; with
//!   k > 0 the robot's motor layer creeps to the contact by halving the refused command
//!   ([`guarded_step`]). The quick preset uses 2 (EXPERIMENTS.md, "Stage 3: guarded steps").
//! - **Sliding along the contact** (`slide`: `off` in the paper preset, `stay` in the quick
//!   preset, adopted on the held-out seeds: EXPERIMENTS.md, "Stage 3: sliding along the contact,
//!   the held-out seeds 101-105"): Gazebo's arm is
//!   stopped by a contact only in the direction that pushes into it; with `then_backward` or
//!   `stay` the motor layer moves what the contact refused of a command joint by joint, keeping
//!   each accepted part ([`contact_step`]). Under `then_backward` the step is still blocked (`A1:
//!   "if blocked: apply a backward action"` follows, as after a guarded step); under `stay` only a
//!   command that moved the arm not at all is, so the listing's `A1: "else: ... apply a_t"` branch
//!   continues from where the arm slid, as the paper's arm would, where its "blocked" is an arm
//!   whose movement the contact stops (EXPERIMENTS.md, "Stage 3: sliding along the contact").
//! - **T_buf's rows** are one-step, as the listing's `(s_t, a_t, r_t, s_{t+1})` (n-step rows
//!   were not adopted: EXPERIMENTS.md, "Stage 3: n-step rows").
//! - **q0** (not given) is the robot's `arm.q0`, from its roles file (a person's choice when
//!   setting the robot up; the built-in robot's is the centre of stage 2's arm domain, the hand
//!   above the middle of the table). During fixation the arm is at the robot's `arm.rest`, out of
//!   the cameras' view, as in stage 1.
//! - **Moving the arm to q0** (`A1: "move the arm to q0_robot"`): where q0 itself would
//!   penetrate the placed object (a body whose q0 holds the hand low over the table), the arm
//!   stops at the first contact-free configuration on the line from its rest posture back from
//!   q0 (`World::drive_arm_to`, [`Q0_CHECKS`] points), as Gazebo's arm stops at the contact.
//!   Before, such an episode started inside the object and every step was refused (EXPERIMENTS.md,
//!   "World: the Panda's held-out seeds 101-103, and where its misses are"). The built-in robot's
//!   q0 meets none of 1 000 000 random placements (touches none), so its episodes are unchanged.
//! - **Eq. (10)'s norm** is read as the squared 2-norm; the exponent is `shaping_exponent`; the
//!   angles' unit (not given) is radians, the simulator's (a unit folds into `shaping_scale`;
//!   degrees were not adopted: EXPERIMENTS.md, "Stage 3: eq. (10) in degrees, squared").
//! - **Re_alpha's update** (`A1: "update Re_alpha"`, not detailed): `re_alpha_batches` mini-batches of
//!   `re_alpha.batch_size` pairs drawn uniformly from D, per episode.
//! - **Presets**: `Default` and `paper` are Tables I-III; `quick` (8000 episodes) changes gamma
//!   (0.95), eq. (10)'s scale and exponent (0.3, plain distance), the action bound, batch, tau,
//!   the critic's learning rate (3e-4), the noise (4x Table III's sigma), N_trans (240 000),
//!   N_start and N_D, and adds guarded steps and sliding, each explained with its EXPERIMENTS.md entry at
//!   [`ReachConfig::preset`].
//! - **DDPG's own settings** (the paper gives none): Lillicrap et al.'s, learning rates 1e-4
//!   (actor) and 1e-3 (critic), tau 0.001, and their L2 weight decay 1e-2 on the critic, without
//!   which the paper preset (eq. (10) in radians) diverged (EXPERIMENTS.md, "Stage 3: the paper
//!   preset as transcribed (Tables I-III, eq. (10) in radians)").
//! - **The paper preset does not learn to touch here** in the time tried: with gamma 0.99 and
//!   eq. (10) in radians the critic's values run away, and what holds them (the decay, twin
//!   critics, a TD-target clip) also flattens them; the quick preset's departures that matter are
//!   gamma 0.95, the larger shaping and the 4x noise (EXPERIMENTS.md, "Stage 3: an ablation from
//!   the quick preset towards Tables I-III"; other readings of eq. (10): "Stage 3: eq. (10) as
//!   the plain 2-norm in degrees, and the critic's decay").
//! - **Checkpoints** (not in the paper): every `checkpoint_every` episodes the caller may save the
//!   loop's whole state ([`ReachState`] and the random stream) and resume exactly.
//! - **pi_fix beside the training** (`fixation_beside`, not in the paper; the quick preset's):
//!   each episode's object placement and fixation run on a thread of their own, ahead of the
//!   training, each from a random stream of its own (the stage's seed, stream `1 + episode`), so
//!   that the fixation, about a quarter of the stage's time in the training's thread
//!   (BENCHMARKS.md, 2026-12-24), runs beside the updates on a second core. The same method with
//!   other random draws; the quick preset adopted it on the held-out seeds' figures
//!   (EXPERIMENTS.md, "Stage 3: pi_fix beside the training, the held-out seeds 101-105").
//! - **Ground truth** never enters this file: the caller may pass a labeller (the evaluation
//!   crate's) whose answer is written to the metrics beside the robot's own figures, never read.

use std::collections::VecDeque;
use std::time::Instant;

use rand::Rng;
use serde::{Deserialize, Serialize};
use within_reach_learn::{
    ActionBounds, AdamConfig, BinaryClassifier, ClassifierConfig, Ddpg, DdpgConfig, NoiseConfig, PaperNoise, Regressor,
    ReplayBuffer,
};
use within_reach_sim::scene::Object;
use within_reach_sim::{ArmOutcome, ObjectSet, Touch, World, WorldState};

use crate::config::Preset;
use crate::fixation::{
    FixationConfig, FixationPolicy, FixationTarget, Perceived, after_episode, run_policy_episode, run_target_episode,
    saccade_until_seen,
};
use crate::hand_eye::predict;
use crate::perception::ObjectLocaliser;
use crate::tasks::HeadTask;

/// The paper's robot's arm joints (q_robot is 7-dimensional there): the width Table III's per-joint
/// noise and the presets' stage-3 widths are written for, until [`ReachConfig::for_body`] binds a
/// config to a robot.
pub const PAPER_ARM_JOINTS: usize = 7;
/// The paper's robot's touch areas (3 fingers x 3 areas, less one proximal area).
pub const PAPER_TOUCH_AREAS: usize = 8;

/// Configurations checked on the line back from q0 when q0 itself penetrates the placed object
/// (`World::drive_arm_to`): 20, so the arm stops within 5% of the line before the contact.
pub const Q0_CHECKS: usize = 20;

/// Width of the state on a body of `arm_joints` arm joints and `touch_areas` touch areas: camera
/// angles, arm angles, touch bits (the paper's: 3 + 7 + 8 = 18).
pub fn state_dim(arm_joints: usize, touch_areas: usize) -> usize {
    3 + arm_joints + touch_areas
}

/// The state's width on `world`'s robot.
pub fn state_dim_of(world: &World) -> usize {
    state_dim(world.arm_dof(), world.touch_areas())
}

/// Stage 3's `ddpg` table with its widths derived: the state, the arm's joints.
mod arm_ddpg {
    use within_reach_learn::DdpgConfig;

    pub fn serialize<S: serde::Serializer>(c: &DdpgConfig, s: S) -> Result<S::Ok, S::Error> {
        crate::config::serialize_derived_ddpg(c, s)
    }

    pub fn deserialize<'de, D: serde::Deserializer<'de>>(d: D) -> Result<DdpgConfig, D::Error> {
        crate::config::deserialize_derived_ddpg(d, |_| {
            (
                super::state_dim(super::PAPER_ARM_JOINTS, super::PAPER_TOUCH_AREAS),
                super::PAPER_ARM_JOINTS,
            )
        })
    }
}

/// Everything stage 3 trains with. `Default` is the paper's Tables I-III.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReachConfig {
    /// DDPG (Table I: gamma 0.99, N_b 256, N_trans 60 000; critic 250-200, actor 200-150); the
    /// quick preset's changes and their reasons are at [`ReachConfig::preset`]. `ddpg.obs_dim`
    /// ([`state_dim`]) and `ddpg.action_dim` (the arm's joints) are derived from the robot, not
    /// keys ([`ReachConfig::for_body`]).
    #[serde(with = "arm_ddpg")]
    pub ddpg: DdpgConfig,
    /// Exploration noise, eq. (11) (Table III: theta 0.8, mu 0, sigma 0.01 for joints 1-4, 0.04
    /// for 5-7; the quick preset 4x sigma: EXPERIMENTS.md, "Stage 3: the exploration noise").
    /// `sigma` holds one value per arm joint, or one for all, or the paper's 7, which an arm of
    /// another joint count reads proportionally ([`crate::config::per_joint`]).
    pub noise: NoiseConfig,
    /// N_tot: training episodes (Table I: 40 000; the quick preset 8000: EXPERIMENTS.md, "Stage 3:
    /// the episode count and the episode length").
    pub episodes: usize,
    /// N_max: steps per episode (Table I: 100, both presets: EXPERIMENTS.md, "Stage 3: the episode
    /// count and the episode length").
    pub max_steps: usize,
    /// q0: where the arm starts each episode after the fixation, one angle per arm joint
    /// (default: the robot's `arm.q0`, in its roles file).
    pub q0: Option<Vec<f32>>,
    /// Objects drawn (default the seen set).
    pub object_set: ObjectSet,
    /// r_touch (eq. 8: 1).
    pub touch_reward: f32,
    /// r_contact when a finger touches the table (eq. 9: -0.01).
    pub contact_reward: f32,
    /// Scale of r_shaping (eq. 10: 1/30; the quick preset 0.3: EXPERIMENTS.md, "Stage 3: an
    /// ablation from the quick preset towards Tables I-III"). A unit of the angles folds into it.
    pub shaping_scale: f32,
    /// Exponent of the norm in r_shaping (eq. 10 read as squared: 2; the quick preset 1, the plain
    /// distance: EXPERIMENTS.md, "Stage 3: eq. (10) as printed inside the quick preset").
    pub shaping_exponent: f32,
    /// Transitions before the first update (default N_b, 256; the quick preset 1000).
    pub warmup_transitions: usize,
    /// N_start: first episode whose pair enters D (Table II: 20 000; the quick preset 1000).
    pub n_start: usize,
    /// N_upd: pairs in D before Re_alpha trains (Table II: 200).
    pub n_upd: usize,
    /// N_D: capacity of the circular database D (Table II: 20 000; the quick preset 3000).
    pub n_d: usize,
    /// Re_alpha's network (3 -> 5 -> 5 -> 1, sigmoid) and Adam.
    pub re_alpha: ClassifierConfig,
    /// Mini-batches of Re_alpha per episode once D holds N_upd pairs (default 1; the quick preset
    /// 4).
    pub re_alpha_batches: usize,
    /// Episodes between checkpoints of everything the loop carries (networks, Adam states,
    /// replay buffer, D, the random stream, counters), for an exact resume (default 500; 0: none).
    pub checkpoint_every: usize,
    /// How a step the simulator refuses is executed (not in the paper; see [`guarded_step`]):
    /// 0 (default, the paper preset) leaves the arm where it was; k > 0 lets the robot's motor layer
    /// creep towards the contact in k halvings of the command, so that the arm stops at the
    /// contact and feels it, as Gazebo's arm does. The quick preset uses 2: objects near the reach
    /// border are touched more often at no cost in speed, where 6 loses near the body what it
    /// gains at the border (EXPERIMENTS.md, "Stage 3: guarded steps").
    pub guarded_halvings: usize,
    /// What the motor layer does with the part of a command the contact refused (not in the
    /// paper; see [`contact_step`]): `off` (default, the paper preset) nothing; `then_backward` moves
    /// the refused remainder along the contact, joint by joint, and the step stays a blockage
    /// (Algorithm 1's backward action follows); `stay` the same, and the step is a blockage only
    /// when the arm could not move at all, the quick preset's (EXPERIMENTS.md, "Stage 3: sliding
    /// along the contact" and the held-out entry after it).
    pub slide: Slide,
    /// pi_fix's fixation of each episode's object on a thread of its own, ahead of the training
    /// (not in the paper; the paper and tiny presets' false, the quick preset's true): each
    /// episode's object and pi_fix's start search then draw from a stream of their own (the
    /// stage's seed, stream `1 + episode`) instead of the training's stream, so the run's numbers
    /// differ from `false`'s while the method is the same; the fixation (about a quarter of the
    /// stage's time in the training's thread) runs on the second core beside the updates. A
    /// resumed run is still the same run (the streams depend on the episode only).
    pub fixation_beside: bool,
}

/// How a refused step slides along the contact ([`ReachConfig::slide`], [`contact_step`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Slide {
    /// No sliding: the arm stays where the (guarded) step stopped it.
    #[default]
    Off,
    /// Slide; the step is still "blocked" unless the whole command got done, so Algorithm 1's
    /// backward action returns the arm to its last contact-free configuration next.
    ThenBackward,
    /// Slide; the step is "blocked" only when no part of the command moved the arm: an arm that
    /// moved along the contact stays there, as Gazebo's does, and the policy acts from there.
    Stay,
}

impl std::str::FromStr for Slide {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "off" => Ok(Slide::Off),
            "then_backward" => Ok(Slide::ThenBackward),
            "stay" => Ok(Slide::Stay),
            _ => Err(format!("expected off, then_backward or stay, got {s:?}")),
        }
    }
}

impl Default for ReachConfig {
    /// The `paper` preset: Tables I-III.
    fn default() -> Self {
        ReachConfig::preset(Preset::Paper)
    }
}

impl ReachConfig {
    /// The paper preset, Tables I-III, which the others derive from.
    fn paper() -> Self {
        let action_bound = 0.05;
        ReachConfig {
            ddpg: DdpgConfig {
                obs_dim: state_dim(PAPER_ARM_JOINTS, PAPER_TOUCH_AREAS),
                action_dim: PAPER_ARM_JOINTS,
                action_bounds: ActionBounds::uniform(PAPER_ARM_JOINTS, -action_bound, action_bound),
                // two update threads (the second on rayon's pool): faster at the paper's batch
                // of 256 (EXPERIMENTS.md, "Stage 3: threads and other speed-neutral changes")
                threads: 2,
                // L2 weight decay 1e-2 on the critic, as in Lillicrap et al.'s DDPG (the paper
                // gives no DDPG settings): without it the critic diverged (EXPERIMENTS.md, "Stage
                // 3: the paper preset as transcribed (Tables I-III, eq. (10) in radians)")
                critic_adam: AdamConfig {
                    weight_decay: 1e-2,
                    ..DdpgConfig::default().critic_adam
                },
                ..DdpgConfig::default()
            },
            noise: NoiseConfig {
                theta: 0.8,
                mu: 0.0,
                sigma: vec![0.01, 0.01, 0.01, 0.01, 0.04, 0.04, 0.04],
            },
            episodes: 40_000,
            max_steps: 100,
            q0: None,
            object_set: ObjectSet::Seen,
            touch_reward: 1.0,
            contact_reward: -0.01,
            shaping_scale: 1.0 / 30.0,
            shaping_exponent: 2.0,
            warmup_transitions: 256,
            n_start: 20_000,
            n_upd: 200,
            n_d: 20_000,
            re_alpha: ClassifierConfig::default(),
            re_alpha_batches: 1,
            checkpoint_every: 500,
            guarded_halvings: 0,
            slide: Slide::Off,
            fixation_beside: false,
        }
    }
}

impl ReachConfig {
    /// q0 on `world`'s robot: the config's, else the robot's `arm.q0`.
    pub fn q0(&self, world: &World) -> Vec<f32> {
        self.q0.clone().unwrap_or_else(|| world.roles().posture.q0.clone())
    }

    /// This config bound to `world`'s robot: the DDPG's widths derived from its arm joints and
    /// touch areas ([`state_dim`]), the action bounds and the noise's sigma one per arm joint
    /// ([`crate::config::per_joint`]), and `q0`, if given, checked to have one angle per joint.
    /// On the paper's 7-joint, 8-area body (the built-in robot) it is the config itself.
    pub fn for_body(&self, world: &World) -> within_reach_learn::Result<ReachConfig> {
        use crate::config::per_joint;
        let n = world.arm_dof();
        let mut c = self.clone();
        c.ddpg.obs_dim = state_dim_of(world);
        c.ddpg.action_dim = n;
        c.ddpg.action_bounds = ActionBounds {
            min: per_joint("ddpg.action_bounds.min", &self.ddpg.action_bounds.min, n)?,
            max: per_joint("ddpg.action_bounds.max", &self.ddpg.action_bounds.max, n)?,
        };
        c.noise.sigma = per_joint("noise.sigma", &self.noise.sigma, n)?;
        if let Some(q0) = &self.q0
            && q0.len() != n
        {
            return Err(within_reach_learn::LearnError::InvalidConfig {
                field: "q0".into(),
                reason: format!("has {} angles; this robot's arm has {n} joints", q0.len()),
            });
        }
        c.validate()?;
        Ok(c)
    }

    /// A named preset: `paper` (Tables I-III), `quick` (the same method at a laptop's scale),
    /// `tiny` (seconds, for tests).
    pub fn preset(preset: Preset) -> Self {
        let paper = ReachConfig::paper();
        match preset {
            Preset::Paper => paper,
            Preset::Quick => {
                // N_max stays the paper's 100 (50 steps plateaued lower); 8000 episodes, where
                // the curve has levelled off (EXPERIMENTS.md, "Stage 3: the episode count and the
                // episode length"); N_start, N_D, Re_alpha's batches and the warm-up scaled to
                // that length (Table II's N_start of 20 000 would leave D empty)
                let mut c = ReachConfig {
                    episodes: 8000,
                    n_start: 1000,
                    n_d: 3000,
                    re_alpha_batches: 4,
                    warmup_transitions: 1000,
                    ..paper
                };
                // gamma 0.95 and the shaping as a plain distance at scale 0.3: with gamma 0.99
                // and eq. (10) in radians the critic diverged (EXPERIMENTS.md, "Stage 3: an
                // ablation from the quick preset towards Tables I-III", "Stage 3: the discount")
                c.ddpg.gamma = 0.95;
                c.shaping_scale = 0.3;
                c.shaping_exponent = 1.0;
                // batch 64: Table I's 256 learns no better per episode and takes 3.7x the time
                // (EXPERIMENTS.md, "Stage 3: an ablation from the quick preset towards Tables I-III")
                c.ddpg.batch_size = 64;
                // one update thread: at batch 64 a second one does not pay (EXPERIMENTS.md,
                // "Stage 3: threads and other speed-neutral changes")
                c.ddpg.threads = 1;
                // tau 5e-3: Lillicrap's 1e-3 (with their critic lr and decay) stops this preset
                // (EXPERIMENTS.md, "Stage 3: an ablation from the quick preset towards Tables I-III")
                c.ddpg.tau = 0.005;
                // +-0.1 rad per step: the paper preset's 0.05 ended lower at 8000 episodes
                // (EXPERIMENTS.md, "Stage 3: the action bound")
                c.ddpg.action_bounds = ActionBounds::uniform(PAPER_ARM_JOINTS, -0.1, 0.1);
                // noise sigma 4x Table III's: learns faster and ends higher than 2x or 3x, and
                // the policy relies on its noise to get out of a refused step (EXPERIMENTS.md,
                // "Stage 3: the exploration noise")
                c.noise.sigma = vec![0.04, 0.04, 0.04, 0.04, 0.16, 0.16, 0.16];
                // N_trans 240 000 instead of Table I's 60 000: later and rarer collapses
                // (EXPERIMENTS.md, "Stage 3: the replay size N_trans")
                c.ddpg.replay_capacity = 240_000;
                // critic lr 3e-4 instead of Lillicrap's 1e-3, with which a seed's reaching
                // collapsed (EXPERIMENTS.md, "Stage 3: the critic's learning rate and DDPG's
                // collapses")
                c.ddpg.critic_adam.lr = 3e-4;
                // no weight decay (the paper preset's 1e-2): every figure of this preset was
                // measured without it (EXPERIMENTS.md, "Stage 3: the quick preset's figures,
                // preset by preset")
                c.ddpg.critic_adam.weight_decay = 0.0;
                // guarded steps with 2 halvings: more touches at the reach border, at the same
                // speed (EXPERIMENTS.md, "Stage 3: guarded steps")
                c.guarded_halvings = 2;
                // sliding along the contact, the arm staying where it slid: chosen on seeds 1-5,
                // it held on the held-out seeds 101-105 (reaching 97.2 +- 1.6% over the last 10%
                // against 94.1 +- 2.5%, the policy without noise at 89.8-95.4% against 74-81%:
                // EXPERIMENTS.md, "Stage 3: sliding along the contact, the held-out seeds 101-105")
                c.slide = Slide::Stay;
                // pi_fix on a thread of its own beside the training: the same method with other
                // random draws, stage 3 in 0.92x the time alone (BENCHMARKS.md, 2026-12-25); it
                // held the targets on the held-out seeds 101-105 (EXPERIMENTS.md, "Stage 3:
                // pi_fix beside the training, the held-out seeds 101-105")
                c.fixation_beside = true;
                c
            }
            Preset::Tiny => {
                let mut c = ReachConfig {
                    episodes: 6,
                    max_steps: 5,
                    n_start: 2,
                    n_upd: 2,
                    n_d: 10,
                    warmup_transitions: 8,
                    checkpoint_every: 2,
                    ..paper
                };
                c.ddpg.batch_size = 8;
                c.ddpg.replay_capacity = 100;
                c
            }
        }
    }

    /// Range checks; the error names the key.
    pub fn validate(&self) -> within_reach_learn::Result<()> {
        use within_reach_learn::LearnError;
        let bad = |key: &str, reason: String| LearnError::InvalidConfig {
            field: key.to_string(),
            reason,
        };
        self.ddpg.validate()?;
        let n = self.ddpg.action_dim;
        if self.ddpg.encoder.is_some() {
            return Err(bad("ddpg", "stage 3's DDPG has no encoder".into()));
        }
        if self.ddpg.obs_dim < state_dim(n, 0) {
            return Err(bad(
                "ddpg.obs_dim",
                format!(
                    "must be the state's width, 3 + {n} arm joints + the touch areas, got {}",
                    self.ddpg.obs_dim
                ),
            ));
        }
        if self.noise.sigma.len() != n && self.noise.sigma.len() != 1 && self.noise.sigma.len() != PAPER_ARM_JOINTS {
            return Err(bad(
                "noise.sigma",
                format!(
                    "needs one value per arm joint ({n}), one for all, or the paper's {PAPER_ARM_JOINTS}; got {}",
                    self.noise.sigma.len()
                ),
            ));
        }
        if self.noise.sigma.len() == n {
            self.noise.validate("noise", n)?;
        } else {
            self.noise.validate("noise", self.noise.sigma.len())?;
        }
        self.re_alpha.validate()?;
        if self.re_alpha.sizes.first() != Some(&3) || self.re_alpha.sizes.last() != Some(&1) {
            return Err(bad(
                "re_alpha.sizes",
                format!("must map 3 camera angles to 1 logit, got {:?}", self.re_alpha.sizes),
            ));
        }
        for (key, v) in [
            ("episodes", self.episodes),
            ("max_steps", self.max_steps),
            ("n_d", self.n_d),
            ("n_upd", self.n_upd),
        ] {
            if v == 0 {
                return Err(bad(key, "must be positive".into()));
            }
        }
        // the database D of (q_cam_fix, touched) pairs
        within_reach_learn::resources::check_memory(
            "n_d",
            &format!("a database of {} entries", self.n_d),
            self.n_d as u128 * std::mem::size_of::<([f32; 3], bool)>() as u128,
        )?;
        if self.n_upd > self.n_d {
            return Err(bad(
                "n_upd",
                format!("must be at most n_d = {}, got {}", self.n_d, self.n_upd),
            ));
        }
        if !(self.shaping_scale >= 0.0 && self.shaping_scale.is_finite()) {
            return Err(bad(
                "shaping_scale",
                format!("must be >= 0, got {}", self.shaping_scale),
            ));
        }
        if !(self.shaping_exponent > 0.0 && self.shaping_exponent.is_finite()) {
            return Err(bad(
                "shaping_exponent",
                format!("must be positive, got {}", self.shaping_exponent),
            ));
        }
        // 2^-20 of a 0.1 rad step is below f32's resolution of an angle: more halvings only cost
        if self.guarded_halvings > 20 {
            return Err(bad(
                "guarded_halvings",
                format!("must be at most 20, got {}", self.guarded_halvings),
            ));
        }
        if let Some(q0) = &self.q0
            && q0.iter().any(|v| !v.is_finite())
        {
            return Err(bad("q0", format!("must be finite, got {q0:?}")));
        }
        Ok(())
    }
}

/// The state vector s_t: `q_cam_fix`, `q_robot`, the touch bits.
pub fn state(q_cam: &[f32; 3], q_robot: &[f32], touch: &Touch, out: &mut Vec<f32>) {
    out.clear();
    out.extend(q_cam);
    out.extend(q_robot);
    out.extend(touch.iter().map(|t| t as u8 as f32));
}

/// r = r_touch + r_contact + r_shaping (eqs. 7-10) after a step with outcome `out`, the arm now at
/// `q_robot`: returns the reward and whether it is the success (the palm touches the object).
pub fn reward(cfg: &ReachConfig, out: &ArmOutcome, q_cam_fix: &[f32; 3], q_cam_virt: &[f32; 3]) -> (f32, bool) {
    // eq. (8): r_touch
    if out.palm_object {
        return (cfg.touch_reward, true);
    }
    // eq. (9): r_contact
    let contact = if out.finger_table { cfg.contact_reward } else { 0.0 };
    // eq. (10): r_shaping = -(1/30) ||q_cam_fix - f_eta(q_robot)||^2 (camera angles in radians)
    let d2: f32 = q_cam_fix.iter().zip(q_cam_virt).map(|(a, b)| (a - b).powi(2)).sum();
    let d = d2.sqrt();
    let shaping = -cfg.shaping_scale * d.powf(cfg.shaping_exponent);
    (contact + shaping, false)
}

/// One arm step of the command `a` with `halvings` guarded halvings
/// (`ReachConfig::guarded_halvings`). The simulator refuses a move that would push a link into something (`blocked`, the arm stays).
/// Gazebo's arm, in the paper, moves until the contact stops it and its touch sensors feel it;
/// this is the robot's motor layer doing the same with nothing but the refusal: after a refused
/// command it tries half of what is left, keeps it if accepted, and halves again, so that after
/// `k` halvings the arm is within `2^-k` of the command from where the contact stopped it. The
/// outcome is that of the last accepted move (its touch bits, a palm touch), `blocked` set when
/// the whole command could not be done, so that Algorithm 1's backward action follows unless the
/// palm touches the object. No geometry: the refusal is the only signal.
pub fn guarded_step(world: &mut World, a: &[f32], halvings: usize) -> ArmOutcome {
    let out = world.step_arm(a);
    if !out.blocked || halvings == 0 {
        return out;
    }
    let (mut moved, mut last) = (false, out);
    // halves of the command the simulator executes (each component within its step bound)
    let m = world.config().max_arm_delta;
    let mut rest: Vec<f32> = a
        .iter()
        .map(|&v| if v.is_finite() { v.clamp(-m, m) } else { 0.0 })
        .collect();
    for _ in 0..halvings {
        rest.iter_mut().for_each(|v| *v *= 0.5);
        let o = world.step_arm(&rest);
        if !o.blocked {
            moved = true;
            last = o;
        }
    }
    if moved {
        ArmOutcome { blocked: true, ..last }
    } else {
        out
    }
}

/// One arm step of the command `a` as the robot's motor layer executes it
/// (`ReachConfig::guarded_halvings`, `ReachConfig::slide`): the [`guarded_step`], then, with
/// `slide` on and the command not done, the slide along the contact. Gazebo's arm, in the paper,
/// is stopped by a contact in the direction that pushes into it and keeps moving in the others;
/// with nothing but the simulator's refusal the motor layer does the same: what the guarded step
/// left of the (clamped) command, `a - (q_after - q_before)`, is tried one joint at a time, the
/// joint with the largest remainder first (ties: the lower index), each as a guarded step of its
/// own (so a joint moves up to the contact too), and every accepted part is kept. No geometry,
/// any arm. A palm touch ends the slide (the success is felt when it happens). The outcome is
/// the touch report where the arm ended; `blocked` is, for [`Slide::ThenBackward`], whether any
/// part of the command was refused, and for [`Slide::Stay`], whether the arm did not move at all.
/// With [`Slide::Off`] this is [`guarded_step`].
pub fn contact_step(world: &mut World, a: &[f32], halvings: usize, slide: Slide) -> ArmOutcome {
    if slide == Slide::Off {
        return guarded_step(world, a, halvings);
    }
    let before = world.arm_angles();
    let mut out = guarded_step(world, a, halvings);
    if !out.blocked || out.palm_object {
        return out;
    }
    let m = world.config().max_arm_delta;
    let done = world.arm_angles();
    let rest: Vec<f32> = (0..a.len())
        .map(|i| {
            if a[i].is_finite() {
                a[i].clamp(-m, m) - (done[i] - before[i])
            } else {
                0.0
            }
        })
        .collect();
    let mut order: Vec<usize> = (0..a.len()).collect();
    // stable: equal remainders keep the joints' order
    order.sort_by(|&i, &j| rest[j].abs().total_cmp(&rest[i].abs()));
    let mut refused = false;
    for i in order {
        if rest[i] == 0.0 {
            continue;
        }
        let mut d = vec![0.0f32; a.len()];
        d[i] = rest[i];
        // a refused part leaves the arm and its touch report as they were: `o` always reports
        // where the arm is now
        let o = guarded_step(world, &d, halvings);
        refused |= o.blocked;
        out = o;
        if o.palm_object {
            break;
        }
    }
    let blocked = match slide {
        Slide::Stay => world.arm_angles() == before,
        _ => refused,
    };
    ArmOutcome { blocked, ..out }
}

/// Whether an outcome touches nothing (the backward action returns to such configurations).
fn contact_free(out: &ArmOutcome) -> bool {
    !out.blocked && !out.palm_object && !out.palm_table && !out.touch.any()
}

/// pi_fix and what it needs: stage 1's config (its task and termination rule), its policy and the
/// anomaly localiser that tells when a fixation is done.
pub struct Fixator<'a> {
    pub config: &'a FixationConfig,
    pub policy: &'a mut FixationPolicy,
    pub localiser: &'a mut (dyn ObjectLocaliser + Send),
}

impl Fixator<'_> {
    /// Algorithm 1's "reset arm joints and place the object ... fixate the object with pi_fix": the arm to its rest pose, a random object of `set` on the table, the head at
    /// random, then pi_fix until it is done; returns `q_cam_fix`.
    pub fn place_and_fixate(&mut self, task: &mut HeadTask, set: ObjectSet, rng: &mut impl Rng) -> [f32; 3] {
        task.rest_arm();
        task.config.object_set = set;
        run_policy_episode(self.config, task, self.policy, self.localiser, rng);
        task.world.head_angles()
    }

    /// pi_fix on a given object (Fig. 5's grid): the arm at rest, the object placed, the head at
    /// random until the localiser sees it in both images, pi_fix until done; returns `q_cam_fix`.
    pub fn fixate_object(&mut self, task: &mut HeadTask, object: Object, rng: &mut impl Rng) -> [f32; 3] {
        task.rest_arm();
        task.world.place_object(Some(object));
        let mut target = FixedObjectTarget {
            localiser: &mut *self.localiser,
        };
        run_target_episode(&self.config.reward_rule(), task, self.policy, &mut target, rng);
        task.world.head_angles()
    }
}

/// An object already on the table, found by a localiser: the head drawn at random until it is
/// seen in both images (as stage 1's episodes start), then pi_fix.
struct FixedObjectTarget<'a> {
    localiser: &'a mut dyn ObjectLocaliser,
}

impl FixationTarget for FixedObjectTarget<'_> {
    fn start<R: Rng>(&mut self, task: &mut HeadTask, rng: &mut R) -> Perceived {
        task.t = 0;
        let head = task.random_head(rng);
        task.world.set_head(&head);
        task.render();
        saccade_until_seen(task, self.localiser, rng)
    }

    fn perceive(&mut self, task: &mut HeadTask) -> Perceived {
        self.localiser.locate(&task.world, &task.left, &task.right)
    }
}

/// One episode's figures, as written to `metrics.csv`.
#[derive(Debug, Clone, Serialize)]
pub struct ReachEpisode {
    pub episode: usize,
    pub steps: usize,
    pub success: bool,
    /// The caller's ground-truth label (the evaluation crate's); never read here.
    pub reachable: Option<bool>,
    /// Re_alpha's P(reachable | q_cam_fix) for this episode, before its update.
    pub predicted: f32,
    pub episode_return: f32,
    pub critic_loss: f32,
    pub mean_q: f32,
    pub re_alpha_loss: f32,
    /// Pairs in D after the episode.
    pub d_size: usize,
    /// Backward actions taken.
    pub backward: usize,
    /// `||q_cam_fix - f_eta(q_robot)||` at the end, radians: how far the hand ended from where
    /// the robot looked, in its own terms.
    pub final_gaze_error: f32,
    pub q_cam_fix: [f32; 3],
    pub wall_s: f64,
}

/// Everything Algorithm 1 carries from one episode to the next (besides the random stream, which
/// the caller owns): what a checkpoint holds, and what [`train`] returns.
pub struct ReachState {
    /// The next episode to run (n_eps).
    pub next_episode: usize,
    /// Q_phi, pi_theta, their targets and Adam states.
    pub agent: Ddpg,
    /// T_buf.
    pub replay: ReplayBuffer,
    /// Re_alpha and its Adam state.
    pub re_alpha: BinaryClassifier,
    /// D: (q_cam_fix, success), oldest first.
    pub database: VecDeque<([f32; 3], bool)>,
    /// The last losses, as the metrics report them.
    pub critic_loss: f32,
    pub mean_q: f32,
    pub re_alpha_loss: f32,
}

impl ReachState {
    /// Algorithm 1's "initialise D, T_buf, Q_phi, pi_theta, Re_alpha; n_eps <- 0".
    pub fn new(cfg: &ReachConfig, rng: &mut impl Rng) -> within_reach_learn::Result<Self> {
        Ok(ReachState {
            next_episode: 0,
            replay: ReplayBuffer::for_config(&cfg.ddpg)?,
            agent: Ddpg::new(&cfg.ddpg, rng)?,
            re_alpha: BinaryClassifier::new(&cfg.re_alpha, rng)?,
            database: VecDeque::with_capacity(cfg.n_d),
            critic_loss: f32::NAN,
            mean_q: f32::NAN,
            re_alpha_loss: f32::NAN,
        })
    }
}

/// What stage 3 produces: the state after the last episode.
pub type Reach = ReachState;

/// Re_alpha's probability for `q_cam`.
pub fn predict_reachable(re_alpha: &mut BinaryClassifier, q_cam: &[f32; 3]) -> f32 {
    let mut p = [0.0f32];
    re_alpha
        .predict_proba(q_cam, 1, &mut p)
        .expect("Re_alpha maps 3 camera angles to a probability");
    p[0]
}

/// The caller's ground truth of each episode's object (the evaluation crate's), written to the
/// metrics and never read by the learner. [`train`] asks once the object is placed and fixated
/// and takes the answer when the episode ends, so a labeller may work beside the episode.
pub trait EpisodeLabeller {
    /// The episode's object is on the table of `world` (the head fixating it, the arm at rest).
    fn ask(&mut self, world: &World);
    /// Whether the object of the oldest unanswered [`Self::ask`] is within reach.
    fn answer(&mut self) -> bool;
}

/// An [`EpisodeLabeller`] that labels at once, with a function of the world.
pub struct LabelNow<F: FnMut(&World) -> bool> {
    f: F,
    answers: VecDeque<bool>,
}

impl<F: FnMut(&World) -> bool> LabelNow<F> {
    pub fn new(f: F) -> Self {
        LabelNow {
            f,
            answers: VecDeque::new(),
        }
    }
}

impl<F: FnMut(&World) -> bool> EpisodeLabeller for LabelNow<F> {
    fn ask(&mut self, world: &World) {
        let a = (self.f)(world);
        self.answers.push_back(a);
    }

    fn answer(&mut self) -> bool {
        self.answers.pop_front().expect("an answer follows its question")
    }
}

/// Where each episode's fixation comes from: pi_fix in the training's thread and stream, or a
/// thread of its own ([`ReachConfig::fixation_beside`]) sending the world as pi_fix left it.
enum Fixations<'f, 'a> {
    Here(&'f mut Fixator<'a>),
    Beside(std::sync::mpsc::Receiver<(WorldState, [f32; 3])>),
}

/// The random stream of episode `n_eps`'s object and fixation under
/// [`ReachConfig::fixation_beside`]: stream `1 + n_eps` of the generator seeded with `seed`.
pub fn fixation_stream(seed: u64, n_eps: usize) -> rand_chacha::ChaCha8Rng {
    use rand::SeedableRng;
    let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(1 + n_eps as u64);
    r
}

/// A checkpoint hook: called with the state and the random stream after every
/// `checkpoint_every` episodes.
pub type CheckpointHook<'a, R> = &'a mut dyn FnMut(&ReachState, &R) -> within_reach_learn::Result<()>;

/// Algorithm 1, from the start or (`resume`) from a checkpoint's state with `rng` restored to the
/// checkpoint's stream. `label` (the evaluation crate's ground truth, or `None`) is asked once
/// per episode after the fixation, answers when the episode ends and is only written to the
/// metrics; `checkpoint` is called every
/// `checkpoint_every` episodes; `on_episode` sees each episode.
#[allow(clippy::too_many_arguments)]
pub fn train<R: Rng>(
    world: &World,
    cfg: &ReachConfig,
    fixator: &mut Fixator<'_>,
    f_eta: &mut Regressor,
    rng: &mut R,
    fixation_seed: u64,
    mut label: Option<&mut dyn EpisodeLabeller>,
    resume: Option<ReachState>,
    mut checkpoint: Option<CheckpointHook<'_, R>>,
    mut on_episode: impl FnMut(&ReachEpisode),
) -> within_reach_learn::Result<Reach> {
    let cfg = &cfg.for_body(world)?;
    if f_eta.config().sizes.first() != Some(&world.arm_dof()) {
        return Err(within_reach_learn::LearnError::InvalidConfig {
            field: "f_eta".into(),
            reason: format!(
                "maps {:?} arm angles, but this robot's arm has {} joints (was stage 2 trained on another robot?)",
                f_eta.config().sizes.first(),
                world.arm_dof()
            ),
        });
    }
    // A1: "initialise D, T_buf, Q_phi, pi_theta, Re_alpha; n_eps <- 0" (or where a checkpoint left them)
    let mut st = match resume {
        Some(st) => st,
        None => ReachState::new(cfg, rng)?,
    };
    let mut noise = PaperNoise::new(cfg.noise.clone());
    let mut task = fixator.config.head_task(world);
    let dim = state_dim_of(world);
    let (mut s, mut s2) = (Vec::with_capacity(dim), Vec::with_capacity(dim));
    let mut a = vec![0.0f32; world.arm_dof()];
    let (mut xb, mut yb) = (Vec::new(), Vec::new());
    let bounds = &cfg.ddpg.action_bounds;
    let start = Instant::now();
    std::thread::scope(|scope| -> within_reach_learn::Result<()> {
        // pi_fix here, from the training's stream, or on a thread of its own ahead of the
        // training, each episode from its own stream (`fixation_beside`)
        let mut source = if cfg.fixation_beside {
            let (tx, rx) = std::sync::mpsc::sync_channel::<(WorldState, [f32; 3])>(2);
            let (fx, first, set) = (&mut *fixator, st.next_episode, cfg.object_set);
            scope.spawn(move || {
                let mut task = fx.config.head_task(world);
                for n_eps in first..cfg.episodes {
                    let mut r = fixation_stream(fixation_seed, n_eps);
                    let q_cam = fx.place_and_fixate(&mut task, set, &mut r);
                    if tx.send((task.world.state(), q_cam)).is_err() {
                        return; // the training stopped
                    }
                }
            });
            Fixations::Beside(rx)
        } else {
            Fixations::Here(&mut *fixator)
        };
        // A1: "while n_eps < N_tot:"
        for n_eps in st.next_episode..cfg.episodes {
            // A1: "t <- 0; cond <- false" (the step loop below)
            // A1: "reset arm joints and place the object at random on the table"
            // A1: "fixate the object with pi_fix"
            let q_cam = match &mut source {
                Fixations::Here(fx) => fx.place_and_fixate(&mut task, cfg.object_set, rng),
                Fixations::Beside(rx) => {
                    let (state, q_cam) = rx.recv().expect("the fixation thread runs until the last episode");
                    task.world
                        .restore(&state)
                        .expect("a state of this world, from its own copy");
                    q_cam
                }
            };
            if let Some(l) = label.as_mut() {
                l.ask(&task.world);
            }
            let predicted = predict_reachable(&mut st.re_alpha, &q_cam);
            // A1: "move the arm to q0_robot"
            let world = &mut task.world;
            let mut out = world.drive_arm_to(&cfg.q0(world), Q0_CHECKS);
            let mut last_free = world.arm_angles();
            noise.reset();
            let (mut ret, mut steps, mut backward, mut success) = (0.0f32, 0usize, 0usize, false);
            // A1: "while not cond:"
            for t in 0..cfg.max_steps {
                steps = t + 1;
                if out.blocked {
                    // A1: "if blocked: apply a backward action" (to the last contact-free configuration)
                    out = world.move_arm_to(&last_free);
                    if out.blocked {
                        // it cannot be refused from a free configuration, but a reset may start in one
                        out = world.reset_arm(&last_free);
                    }
                    backward += 1;
                } else {
                    // A1: "else: update the OU noise; apply a_t <- pi_theta(s_t) + noise"
                    let q = world.arm_angles();
                    state(&q_cam, &q, &out.touch, &mut s);
                    st.agent.act(&s, &mut a)?;
                    for (i, (ai, j)) in a.iter_mut().zip(noise.sample(rng)).enumerate() {
                        *ai = (*ai + j).clamp(bounds.min[i], bounds.max[i]);
                    }
                    out = contact_step(world, &a, cfg.guarded_halvings, cfg.slide);
                    // A1: "compute r_t, sense s_{t+1}; add (s_t, a_t, r_t, s_{t+1}) to T_buf"
                    let q2 = world.arm_angles();
                    let (r, done) = reward(cfg, &out, &q_cam, &predict(f_eta, &q2));
                    state(&q_cam, &q2, &out.touch, &mut s2);
                    // a refused step is a transition too: s_{t+1} is the state sensed after it, where
                    // the arm was stopped (the listing's order: the backward action comes next)
                    let timeout = t + 1 == cfg.max_steps;
                    st.replay.push(&s, &a, r, &s2, done, timeout && !done)?;
                    ret += r;
                    if contact_free(&out) {
                        last_free = q2;
                    }
                    // A1: "sample N_b transitions; update Q_phi and pi_theta with DDPG"
                    if st.replay.len() >= cfg.warmup_transitions.max(cfg.ddpg.batch_size) {
                        let stats = st.agent.update(&st.replay, rng)?;
                        st.critic_loss = stats.critic_loss;
                        st.mean_q = stats.mean_q;
                    }
                    success = done;
                }
                // A1: "cond <- success or t == N_max - 1; t <- t + 1" (the loop's bound is N_max)
                if success {
                    break;
                }
            }
            // A1: "if n_eps >= N_start: append (q_cam, success) to D" (circular: the oldest goes)
            let d = &mut st.database;
            if n_eps >= cfg.n_start {
                if d.len() == cfg.n_d {
                    d.pop_front();
                }
                d.push_back((q_cam, success));
            }
            // A1: "if |D| >= N_upd: update Re_alpha"
            if d.len() >= cfg.n_upd {
                let n = cfg.re_alpha.batch_size.min(d.len());
                for _ in 0..cfg.re_alpha_batches {
                    xb.clear();
                    yb.clear();
                    for _ in 0..n {
                        let (x, y) = d[rng.random_range(0..d.len())];
                        xb.extend(x);
                        yb.push(y as u8 as f32);
                    }
                    st.re_alpha_loss = st.re_alpha.train_step(&xb, &yb, n)?;
                }
            }
            let reachable = label.as_mut().map(|l| l.answer());
            // A1: "n_eps <- n_eps + 1"
            on_episode(&ReachEpisode {
                episode: n_eps,
                steps,
                success,
                reachable,
                predicted,
                episode_return: ret,
                critic_loss: st.critic_loss,
                mean_q: st.mean_q,
                re_alpha_loss: st.re_alpha_loss,
                d_size: st.database.len(),
                backward,
                final_gaze_error: {
                    let v = predict(f_eta, &task.world.arm_angles());
                    q_cam.iter().zip(&v).map(|(a, b)| (a - b).powi(2)).sum::<f32>().sqrt()
                },
                q_cam_fix: q_cam,
                wall_s: start.elapsed().as_secs_f64(),
            });
            let (save, stop) = after_episode(n_eps + 1, cfg.checkpoint_every, cfg.episodes);
            if let Some(hook) = checkpoint.as_mut().filter(|_| save) {
                st.next_episode = n_eps + 1;
                hook(&st, rng)?;
            }
            if let Some(s) = stop {
                return Err(within_reach_learn::stop::stopped(s, n_eps + 1));
            }
        }
        Ok(())
    })?;
    st.next_episode = cfg.episodes;
    Ok(st)
}

/// One episode of a trained reaching policy, as Algorithm 1 runs it but without noise or
/// learning (for evaluation and pictures): `object` placed, pi_fix fixates it (its start search
/// drawing from `rng`), q0, at most N_max steps with the backward action when blocked. The
/// caller draws the object from a stream of its own, so that two policies meet the same objects
/// whatever their fixations draw. `on_step` sees the world after the fixation and after every
/// step. Returns whether the palm touched the object, and the steps taken.
pub fn run_greedy_episode(
    cfg: &ReachConfig,
    task: &mut HeadTask,
    fixator: &mut Fixator<'_>,
    agent: &mut Ddpg,
    object: Object,
    rng: &mut impl Rng,
    mut on_step: impl FnMut(&World),
) -> within_reach_learn::Result<(bool, usize)> {
    let cfg = &cfg.for_body(&task.world)?;
    let q_cam = fixator.fixate_object(task, object, rng);
    let world = &mut task.world;
    let mut out = world.drive_arm_to(&cfg.q0(world), Q0_CHECKS);
    let mut last_free = world.arm_angles();
    let bounds = &cfg.ddpg.action_bounds;
    let mut s = Vec::with_capacity(state_dim_of(world));
    let mut a = vec![0.0f32; world.arm_dof()];
    on_step(world);
    for t in 0..cfg.max_steps {
        if out.blocked {
            out = world.move_arm_to(&last_free);
            if out.blocked {
                out = world.reset_arm(&last_free);
            }
        } else {
            state(&q_cam, &world.arm_angles(), &out.touch, &mut s);
            agent.act(&s, &mut a)?;
            for (i, ai) in a.iter_mut().enumerate() {
                *ai = ai.clamp(bounds.min[i], bounds.max[i]);
            }
            out = contact_step(world, &a, cfg.guarded_halvings, cfg.slide);
            if contact_free(&out) {
                last_free = world.arm_angles();
            }
        }
        on_step(world);
        if out.palm_object {
            return Ok((true, t + 1));
        }
    }
    Ok((false, cfg.max_steps))
}

impl crate::config::ConfigFile for ReachConfig {
    const TABLE: Option<&'static str> = Some("reach");
}
