//! # Stage 2: hand-eye coordination: fixating the own hand, and the map f_eta
//!
//! The paper's Section II.D and its ref. \[6\]. Each episode puts the arm in a random configuration
//! of a domain of joint angles and the head at random angles; the robot moves its 3 camera joints
//! until its hand is at the centre of both images. Where the hand is comes from a pre-defined
//! finger motion ([`crate::perception::locate_hand_by_finger_motion`]: the index flexes and
//! extends, the changed pixels are the hand), never from the simulator's geometry. The pairs
//! `(q_robot, q_cam)` of the fixations the robot judges done train the hand-eye map
//! `f_eta(q_robot) -> q_cam_virt` (eq. 6; 7 -> 10 -> 5 -> 3): the camera angles that would fixate
//! the hand, which stands in for forward kinematics in stage 3's shaping reward (eq. 10).
//!
//! ## Deviations from the paper (and from ref. \[6\])
//! - **The policy** is stage 1's DDPG setup (asymmetric: pixel actor, critic on the perceived
//!   offsets and head angles; see [`crate::fixation`]) on the same observation layout, and by
//!   default starts from stage 1's trained weights (`init = "stage1"`; `"scratch"` for fresh
//!   ones). The replay buffer starts empty. The actor reads what stage 1's reads (default the
//!   foreground maps through stage 1's memory of the empty scene, in which the arm, absent from
//!   the memory, shows as new); with `init = "stage1"` a different `actor_input` is refused.
//! - **The hand's point** is what the finger motion localises: the moving index finger, ~9 cm
//!   beyond the palm centre (EXPERIMENTS.md, "Stage 2: the hand localiser and the hand's point").
//!   f_eta therefore maps to the angles that fixate the finger, not the palm; the evaluation
//!   reports both.
//! - **Which pairs train f_eta** (the paper: "collected while it learns"): from the first
//!   episode, as the paper does, the final `(q_robot, q_cam)` of every episode that ends with
//!   both perceived offsets within `refine_from_px` (default: its successes), after the fixation
//!   is refined ([`refine_fixation`], not in the paper) and if the refined offsets are within
//!   `pair_px`.
//!   The refinement is a Gauss-Newton step or two on the robot's own sensing: it moves each
//!   camera joint by a small probe, watches where the finger motion finds the hand, and moves
//!   the head by the least-squares step that centres it in both images. The policy stops within
//!   `success_px` (2 px, about 1.5 deg): that residual was most of f_eta's error (EXPERIMENTS.md,
//!   "Stage 2: refining each pair's fixation"). With `refine_steps = 0`, the pairs are the policy's own
//!   successes, as in the paper. f_eta is fitted on them after the policy's last episode
//!   (`f_eta_epochs` passes, a held-out `f_eta_holdout` share of the pairs for a validation
//!   error in the robot's own terms).
//! - **The arm's domain** (not given): each joint uniform within `arm_half_width` (default
//!   0.8 rad, clamped to the limits) of the robot's `arm.q0`, or the robot's `arm.domain`, or
//!   the explicit `arm_domain`. Wide,
//!   because stage 3 reaches over the whole table on f_eta's word, as the paper's discussion of
//!   its Fig. 5 suggests (EXPERIMENTS.md, "Stage 2: the arm domain's width (0.5 or 0.8 rad)"). A draw is kept if the arm touches nothing, and
//!   the head is redrawn (up to [`START_DRAWS`] times, the arm too) until the finger motion shows
//!   the hand in both images. No object on the table (`with_object = true` puts one there, which
//!   the finger motion ignores).
//! - **Checkpoints** (not in the paper): every `checkpoint_every` episodes the caller may save the
//!   policy loop's state, the pairs so far and the success window ([`PairCollection`]) with the
//!   random stream, and resume exactly.

use rand::Rng;
use serde::{Deserialize, Serialize};
use within_reach_learn::{Ddpg, DdpgConfig, NoiseConfig, Regressor, RegressorConfig, ReplayBuffer};
use within_reach_sim::World;

use crate::config::Preset;
use crate::fixation::{
    ActorInput, EpisodeMetrics, FixationConfig, FixationPolicy, FixationReward, FixationTarget, Perceived, PolicyLoop,
    PolicyState, START_DRAWS, after_episode, check_foreground, train_policy,
};
use crate::perception::{FingerMotionConfig, Foreground, locate_hand_by_finger_motion};
use crate::tasks::{FixationTaskConfig, HeadTask};

/// Fewer stage-2 pairs than this and f_eta, which stage 3's shaping reward reads, is fitted on
/// little (the quick preset collects about 250-430 on the three bodies of `assets/robots`:
/// EXPERIMENTS.md, "World: pairs from the first episode on every body, the held-out seeds"):
/// the run warns.
pub const FEW_PAIRS: usize = 50;

/// Where the hand-fixation policy's weights start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PolicyInit {
    /// Stage 1's trained pi_fix (actor, critic, targets, Adam states).
    Stage1,
    /// Fresh random weights.
    Scratch,
}

/// Everything stage 2 trains with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HandEyeConfig {
    /// The head task: episode length, action bound, initial head range (`object_set` is used
    /// only with `with_object`).
    pub task: FixationTaskConfig,
    /// The finger motion that localises the hand.
    pub finger: FingerMotionConfig,
    /// Centre of the arm poses drawn, one angle per arm joint, radians (default: the robot's
    /// `arm.q0`, in its roles file; the built-in robot's puts the hand above the middle of the
    /// table).
    pub arm_centre: Option<Vec<f32>>,
    /// Half-width of each joint's range around `arm_centre`, radians (clamped to the limits,
    /// which cut joints 1, 2, 3, 5 and 7 to 0.43-0.68 at 0.8). Ignored when `arm_domain` is given.
    /// Default 0.8 (both presets): stage 3 reaches over the whole table, and where f_eta has no
    /// data its shaping reward is wrong (the paper's own reading of its Fig. 5); kept for that
    /// coverage, its gain in reaching being within the seeds' spread (EXPERIMENTS.md, "Stage 2:
    /// the arm domain's width (0.5 or 0.8 rad)").
    pub arm_half_width: f32,
    /// Explicit per-joint ranges `[[low, high], ...]` of the arm poses, one per arm joint, radians (default: the
    /// robot's `arm.domain` if its roles file gives one, else `arm_half_width` around
    /// `arm_centre`).
    pub arm_domain: Option<Vec<[f32; 2]>>,
    /// Puts a random object on the table each episode (default false).
    pub with_object: bool,
    /// DDPG, as stage 1's (its networks must match stage 1's to start from them); its widths are
    /// derived, as stage 1's.
    #[serde(with = "crate::fixation::head_ddpg")]
    pub ddpg: DdpgConfig,
    /// Exploration noise, eq. (11), one sigma per head joint.
    pub noise: NoiseConfig,
    /// Where the policy starts (default `stage1`, both presets: more pairs and a better f_eta than
    /// `scratch`; EXPERIMENTS.md, "Stage 2: starting from stage 1's weights").
    pub init: PolicyInit,
    /// What the actor reads (default stage 1's: `anomaly`, the foreground maps through stage 1's
    /// memory of the empty scene, in which the arm shows as new; `pixels`; `perceived`: the
    /// finger localiser's offsets and the head angles, the fast MLP path, which then needs
    /// `init = "scratch"` or a stage-1 run of the same ablation). With `perceived` the DDPG networks are derived from
    /// `ddpg` by [`HandEyeConfig::policy_ddpg`] (no encoder, a 9-value observation).
    pub actor_input: ActorInput,
    /// Training episodes of the hand-fixation policy (the quick preset 800, the paper preset 4000;
    /// more episodes buy little: EXPERIMENTS.md, "Stage 2: more stage-2 episodes (pair
    /// collection)").
    pub episodes: usize,
    /// Transitions collected before the first update (default 300).
    pub warmup_transitions: usize,
    /// Perceived distance in pixels under which both eyes count as fixating (default 2.0: the
    /// finger-motion localiser jitters by about 0.5 px between neighbouring head angles, and 2.0
    /// gives more pairs and as good an f_eta as 1.5; EXPERIMENTS.md, "Stage 2: the success and
    /// pair thresholds").
    pub success_px: f32,
    /// Perceived distance charged for an eye that does not see the hand (default 40).
    pub miss_px: f32,
    /// Reward of the terminal success step (default 0).
    pub success_reward: f32,
    /// Downsampling of the camera images for the actor (default 2, as stage 1).
    pub downsample: usize,
    /// A pair is kept only if both perceived errors are within this many pixels at the end,
    /// after the refinement if any (default 2.0: fewer, tighter pairs fit worse; EXPERIMENTS.md,
    /// "Stage 2: the success and pair thresholds").
    pub pair_px: f32,
    /// Gauss-Newton steps that refine a fixation before its pair is kept (default 2; 0: the
    /// policy's final angles as they are). Each step localises the hand at the current angles
    /// and after a probe move of each camera joint (`refine_probe_rad`), the robot's own
    /// finite-difference image Jacobian, and moves the head by its least-squares step to the
    /// image centres; the angles with the smallest perceived error seen are kept. No geometry:
    /// the robot wiggles its eyes and watches where its hand goes. Four steps are no better than
    /// two (EXPERIMENTS.md, "Stage 2: refining each pair's fixation").
    pub refine_steps: usize,
    /// The probe move of each camera joint, radians (default 0.04: about 3 px, above the
    /// localiser's jitter of about 0.5 px; EXPERIMENTS.md, "Stage 2: refining each pair's
    /// fixation").
    pub refine_probe_rad: f32,
    /// With `refine_steps > 0`, the episodes refined are those whose final perceived errors are
    /// both within this many pixels (default 2.0, `success_px`: the robot's own successes; their
    /// pair is kept if the refined errors are within `pair_px`). Refining from 2 px lowers f_eta's
    /// error on the same pairs; from 6 px, near misses too, it adds pairs, not accuracy
    /// (EXPERIMENTS.md, "Stage 2: refining each pair's fixation").
    pub refine_from_px: f32,
    /// f_eta's network and Adam (default 7 -> 10 -> 5 -> 3, tanh, lr 1e-3, batch 32). The input
    /// width is the robot's arm joints, derived ([`HandEyeConfig::f_eta_for`]): the first entry
    /// of `f_eta.sizes` is replaced by it.
    pub f_eta: RegressorConfig,
    /// Passes over the pairs when fitting f_eta (default 8000: the 153-weight net converges
    /// slowly; EXPERIMENTS.md, "Stage 2: fitting f_eta (epochs, restarts, ensembles,
    /// standardisation, the network)").
    pub f_eta_epochs: usize,
    /// Initialisations fitted; the one with the lowest training loss is kept (default 1: a closer
    /// fit of the pairs fits their bias; EXPERIMENTS.md, "Stage 2: fitting f_eta (epochs,
    /// restarts, ensembles, standardisation, the network)").
    pub f_eta_restarts: usize,
    /// Share of the pairs held out for f_eta's validation error (default 0.1).
    pub f_eta_holdout: f64,
    /// Episodes between checkpoints of everything the loop carries (agent, replay, the pairs
    /// so far and the success window, the random stream, counters), for an exact resume
    /// (default 200; 0: none).
    pub checkpoint_every: usize,
}

impl Default for HandEyeConfig {
    /// The `paper` preset (the paper gives no stage-2 settings: the quick preset's readings,
    /// trained longer).
    fn default() -> Self {
        HandEyeConfig::preset(Preset::Paper)
    }
}

impl HandEyeConfig {
    /// The quick preset, which the others derive from.
    fn quick() -> Self {
        let stage1 = FixationConfig::preset(Preset::Quick);
        HandEyeConfig {
            task: stage1.task.clone(),
            finger: FingerMotionConfig::default(),
            arm_centre: None,
            arm_half_width: 0.8,
            arm_domain: None,
            with_object: false,
            ddpg: stage1.ddpg.clone(),
            noise: stage1.noise.clone(),
            init: PolicyInit::Stage1,
            actor_input: stage1.actor_input,
            episodes: 800,
            warmup_transitions: 300,
            success_px: 2.0,
            miss_px: stage1.miss_px,
            success_reward: stage1.success_reward,
            downsample: stage1.downsample,
            pair_px: 2.0,
            refine_steps: 2,
            refine_probe_rad: 0.04,
            refine_from_px: 2.0,
            f_eta: RegressorConfig {
                batch_size: 32,
                ..RegressorConfig::default()
            },
            f_eta_epochs: 8000,
            f_eta_restarts: 1,
            f_eta_holdout: 0.1,
            checkpoint_every: 200,
        }
    }
}

impl HandEyeConfig {
    /// A named preset: `quick`, `paper` (longer), `tiny` (seconds, for tests).
    pub fn preset(preset: Preset) -> Self {
        let d = HandEyeConfig::quick();
        match preset {
            Preset::Quick => d,
            Preset::Paper => HandEyeConfig { episodes: 4000, ..d },
            Preset::Tiny => {
                let mut c = HandEyeConfig {
                    episodes: 4,
                    warmup_transitions: 8,
                    f_eta_epochs: 5,
                    checkpoint_every: 2,
                    ..d
                };
                c.task.max_steps = 4;
                c.ddpg.batch_size = 4;
                c
            }
        }
    }

    /// The DDPG config the policy is built with: `ddpg`, or for `actor_input = "perceived"` the
    /// same without the encoder and the auxiliary head, on the 9-value perceived vector.
    pub fn policy_ddpg(&self) -> DdpgConfig {
        match self.actor_input {
            ActorInput::Pixels | ActorInput::Anomaly => self.ddpg.clone(),
            ActorInput::Perceived => {
                let f = FixationConfig {
                    ddpg: self.ddpg.clone(),
                    ..FixationConfig::default()
                }
                .perceived_actor();
                f.ddpg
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

    /// The per-joint ranges arm poses are drawn from on `world`'s robot: `arm_domain`, else the
    /// robot's `arm.domain`, else `arm_half_width` around `arm_centre` (the robot's q0 unless
    /// given), clamped to the joints' limits.
    /// The overrides' lengths are [`HandEyeConfig::check_body`]'s to check.
    pub fn domain(&self, world: &World) -> Vec<[f32; 2]> {
        let posture = &world.roles().posture;
        if let Some(d) = &self.arm_domain {
            return d.clone();
        }
        if let Some(d) = &posture.domain {
            return d.clone();
        }
        let limits = world.arm_limits();
        let centre = self.arm_centre.as_ref().unwrap_or(&posture.q0);
        limits
            .iter()
            .zip(centre)
            .map(|(&[lo, hi], &c)| [(c - self.arm_half_width).max(lo), (c + self.arm_half_width).min(hi)])
            .collect()
    }

    /// f_eta's network for an arm of `arm_joints` joints: `f_eta` with its input width derived.
    pub fn f_eta_for(&self, arm_joints: usize) -> RegressorConfig {
        let mut c = self.f_eta.clone();
        if let Some(first) = c.sizes.first_mut() {
            *first = arm_joints;
        }
        c
    }

    /// Checks the per-joint overrides (`arm_centre`, `arm_domain`) against `world`'s arm: one
    /// value per joint. The error names the key.
    pub fn check_body(&self, world: &World) -> within_reach_learn::Result<()> {
        let n = world.arm_dof();
        let bad = |key: &str, len: usize| within_reach_learn::LearnError::InvalidConfig {
            field: key.to_string(),
            reason: format!("has {len} entries; this robot's arm has {n} joints (one per joint)"),
        };
        if let Some(c) = &self.arm_centre
            && c.len() != n
        {
            return Err(bad("arm_centre", c.len()));
        }
        if let Some(d) = &self.arm_domain
            && d.len() != n
        {
            return Err(bad("arm_domain", d.len()));
        }
        Ok(())
    }

    /// A head task on `world` with this stage's task settings, its cameras the ones the actor's
    /// `foreground` (stage 1's memory) reads: colour ones if it remembers colour. The finger
    /// motion reads the grey either way.
    pub fn head_task(&self, world: &World, foreground: Option<&Foreground>) -> HeadTask {
        let mut task = HeadTask::new(world.clone(), self.task.clone());
        task.world
            .set_colour_cameras(foreground.is_some_and(Foreground::colour));
        task
    }

    /// Range checks; the error names the key.
    pub fn validate(&self) -> within_reach_learn::Result<()> {
        use within_reach_learn::LearnError;
        let bad = |key: &str, reason: String| LearnError::InvalidConfig {
            field: key.to_string(),
            reason,
        };
        // the head task, the policy and the reward are stage 1's: check them with its rules
        FixationConfig {
            task: self.task.clone(),
            ddpg: self.policy_ddpg(),
            actor_input: self.actor_input,
            noise: self.noise.clone(),
            episodes: self.episodes,
            success_px: self.success_px,
            miss_px: self.miss_px,
            downsample: self.downsample,
            ..FixationConfig::default()
        }
        .validate()?;
        if !(self.arm_half_width > 0.0 && self.arm_half_width.is_finite()) {
            return Err(bad(
                "arm_half_width",
                format!("must be positive, got {}", self.arm_half_width),
            ));
        }
        if let Some(c) = &self.arm_centre
            && c.iter().any(|v| !v.is_finite())
        {
            return Err(bad("arm_centre", format!("must be finite, got {c:?}")));
        }
        if let Some(d) = &self.arm_domain {
            if d.is_empty() {
                return Err(bad("arm_domain", "needs one [low, high] range per arm joint".into()));
            }
            if let Some((i, [lo, hi])) = d
                .iter()
                .enumerate()
                .find(|(_, [lo, hi])| !(lo <= hi && lo.is_finite() && hi.is_finite()))
            {
                return Err(bad("arm_domain", format!("joint {i}: [{lo}, {hi}] is not [low, high]")));
            }
        }
        for (key, v) in [
            ("pair_px", self.pair_px),
            ("refine_probe_rad", self.refine_probe_rad),
            ("refine_from_px", self.refine_from_px),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(bad(key, format!("must be positive, got {v}")));
            }
        }
        if !(0.0..1.0).contains(&self.f_eta_holdout) {
            return Err(bad(
                "f_eta_holdout",
                format!("must be in [0, 1), got {}", self.f_eta_holdout),
            ));
        }
        self.f_eta.validate()?;
        let s = &self.f_eta.sizes;
        if s.len() < 2 || s.last() != Some(&3) {
            return Err(bad(
                "f_eta.sizes",
                format!("must map the arm angles (the first width, derived) to 3 camera angles, got {s:?}"),
            ));
        }
        if self.f_eta_epochs == 0 {
            return Err(bad("f_eta_epochs", "must be positive".into()));
        }
        if self.f_eta_restarts == 0 {
            return Err(bad("f_eta_restarts", "must be positive".into()));
        }
        Ok(())
    }
}

/// Stage 2's target: the own hand at a random arm pose, found by the finger motion.
pub struct HandTarget {
    pub domain: Vec<[f32; 2]>,
    pub finger: FingerMotionConfig,
    pub with_object: bool,
}

impl HandTarget {
    /// The target of `cfg` for `world`'s arm.
    pub fn new(cfg: &HandEyeConfig, world: &World) -> Self {
        HandTarget {
            domain: cfg.domain(world),
            finger: cfg.finger.clone(),
            with_object: cfg.with_object,
        }
    }

    /// A random arm pose of the domain that touches nothing (up to 100 draws; the last one
    /// otherwise).
    pub fn random_arm(&self, world: &mut World, rng: &mut impl Rng) -> Vec<f32> {
        let mut q = vec![0.0; self.domain.len()];
        for _ in 0..100 {
            for (qi, &[lo, hi]) in q.iter_mut().zip(&self.domain) {
                *qi = rng.random_range(lo..=hi);
            }
            let out = world.reset_arm(&q);
            if !out.blocked && !out.palm_table && !out.palm_object && !out.touch.any() {
                break;
            }
        }
        q
    }
}

impl FixationTarget for HandTarget {
    fn start<R: Rng>(&mut self, task: &mut HeadTask, rng: &mut R) -> Perceived {
        if self.with_object {
            task.world.place_random_object(task.config.object_set, rng);
        } else {
            task.world.place_object(None);
        }
        task.t = 0;
        let mut perceived = [None, None];
        // a new arm pose every 10 head draws: some poses hide the hand from every head angle
        'draws: for _ in 0..START_DRAWS / 10 {
            self.random_arm(&mut task.world, rng);
            for _ in 0..10 {
                let head = task.random_head(rng);
                task.world.set_head(&head);
                perceived = locate_hand_by_finger_motion(&mut task.world, &self.finger);
                if perceived.iter().all(Option::is_some) {
                    break 'draws;
                }
            }
        }
        task.render();
        perceived
    }

    fn perceive(&mut self, task: &mut HeadTask) -> Perceived {
        locate_hand_by_finger_motion(&mut task.world, &self.finger)
    }
}

/// The hand's perceived offsets from both image centres, `[du_l, dv_l, du_r, dv_r]` pixels,
/// from the finger motion; `None` unless both eyes see it.
fn hand_offsets(world: &mut World, finger: &FingerMotionConfig) -> Option<[f32; 4]> {
    let (cx, cy) = (
        world.config().image_width as f32 / 2.0,
        world.config().image_height as f32 / 2.0,
    );
    match locate_hand_by_finger_motion(world, finger) {
        [Some([ul, vl]), Some([ur, vr])] => Some([ul - cx, vl - cy, ur - cx, vr - cy]),
        _ => None,
    }
}

/// Refines a fixation of the hand by Gauss-Newton steps on the robot's own sensing (see
/// `HandEyeConfig::refine_steps`): at the current head angles `q` it localises the hand (the
/// offsets `r`, 4 pixels), then after a probe move `probe` of each camera joint, giving the
/// finite-difference Jacobian `J` (4 x 3, pixels per radian), and moves the head by
/// `-(J^T J)^-1 J^T r`. Returns the visited head angles with the smallest perceived error and
/// that error per eye (left, right), `None` if the hand is not seen in both eyes at the start.
/// The world is left at the returned angles.
pub fn refine_fixation(
    world: &mut World,
    finger: &FingerMotionConfig,
    steps: usize,
    probe: f32,
) -> Option<([f32; 3], [f32; 2])> {
    let errors = |r: &[f32; 4]| [r[0].hypot(r[1]), r[2].hypot(r[3])];
    let worst = |e: &[f32; 2]| e[0].max(e[1]);
    let mut q = world.head_angles();
    let mut r = hand_offsets(world, finger)?;
    let mut best = (q, errors(&r));
    for _ in 0..steps {
        // the robot's own image Jacobian at q, one probe move per camera joint
        let mut jac = [[0.0f32; 3]; 4];
        for j in 0..3 {
            let mut qp = q;
            qp[j] += probe;
            world.set_head(&qp);
            let dq = world.head_angles()[j] - q[j];
            let Some(rp) = hand_offsets(world, finger).filter(|_| dq.abs() > 1e-6) else {
                world.set_head(&best.0);
                return Some(best);
            };
            for i in 0..4 {
                jac[i][j] = (rp[i] - r[i]) / dq;
            }
        }
        // least squares: (J^T J) dq = -J^T r
        let mut a = [[0.0f32; 3]; 3];
        let mut b = [0.0f32; 3];
        for i in 0..4 {
            for j in 0..3 {
                b[j] -= jac[i][j] * r[i];
                for k in 0..3 {
                    a[j][k] += jac[i][j] * jac[i][k];
                }
            }
        }
        let Some(step) = solve3(&a, &b) else { break };
        for j in 0..3 {
            q[j] += step[j];
        }
        world.set_head(&q);
        q = world.head_angles();
        match hand_offsets(world, finger) {
            Some(rn) => {
                r = rn;
                if worst(&errors(&r)) < worst(&best.1) {
                    best = (q, errors(&r));
                }
            }
            None => break,
        }
    }
    world.set_head(&best.0);
    Some(best)
}

/// Solves the 3 x 3 system `a x = b` by Cramer's rule; `None` if `a` is (nearly) singular.
fn solve3(a: &[[f32; 3]; 3], b: &[f32; 3]) -> Option<[f32; 3]> {
    let det = |m: &[[f32; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(a);
    let scale = a.iter().flatten().map(|v| v.abs()).fold(0.0f32, f32::max).powi(3);
    if !d.is_finite() || d.abs() <= 1e-9 * scale {
        return None;
    }
    let mut x = [0.0f32; 3];
    for (c, xc) in x.iter_mut().enumerate() {
        let mut m = *a;
        for r in 0..3 {
            m[r][c] = b[r];
        }
        *xc = det(&m) / d;
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// One pair of the hand-eye database: the arm angles and the camera angles that fixated the hand.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HandEyePair {
    /// One angle per arm joint.
    pub q_robot: Vec<f32>,
    pub q_cam: [f32; 3],
}

/// Stage 2's per-episode metrics: the policy's, and how many pairs are kept so far.
#[derive(Debug, Clone, Serialize)]
pub struct HandEyeEpisode {
    pub policy: EpisodeMetrics,
    pub pairs: usize,
}

/// What stage 2 collects beside the policy loop's state: the pairs so far. (Checkpoints of commit
/// 48f557f and before also hold a success window and a `collecting` flag, read and ignored: pairs
/// are kept from the first episode.)
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PairCollection {
    pub pairs: Vec<HandEyePair>,
}

/// A checkpoint hook of stage 2: called with the policy loop's state, the pairs collected and the
/// random stream after every `checkpoint_every` episodes.
pub type HandEyeCheckpointHook<'a, R> =
    &'a mut dyn FnMut(&PolicyState, &PairCollection, &R) -> within_reach_learn::Result<()>;

/// What stage 2 produces.
pub struct HandEye {
    /// The hand-fixation policy.
    pub policy: FixationPolicy,
    /// f_eta(q_robot) -> q_cam_virt.
    pub f_eta: Regressor,
    /// The pairs it was fitted on (training and held-out).
    pub pairs: Vec<HandEyePair>,
    /// f_eta's root-mean-square error over the held-out pairs, degrees (NaN with none).
    pub holdout_rmse_deg: f32,
    /// f_eta's final training loss (mean squared error, rad^2).
    pub train_mse: f32,
}

/// The camera angles f_eta predicts for `q_robot`: eq. (6).
/// Panics if `q_robot` is not as wide as f_eta's input (the robot's arm joints, which the
/// stages check when they load f_eta).
pub fn predict(f_eta: &mut Regressor, q_robot: &[f32]) -> [f32; 3] {
    let mut out = [0.0f32; 3];
    f_eta
        .predict(q_robot, 1, &mut out)
        .expect("f_eta maps the robot's arm angles to 3 camera angles");
    out
}

/// Fits f_eta on `pairs` (the last `holdout` share held out); returns the net, its training mse
/// and the held-out rmse in degrees.
pub fn fit_f_eta(
    cfg: &HandEyeConfig,
    pairs: &[HandEyePair],
    rng: &mut impl Rng,
) -> within_reach_learn::Result<(Regressor, f32, f32)> {
    let n_val = ((pairs.len() as f64 * cfg.f_eta_holdout).round() as usize).min(pairs.len().saturating_sub(1));
    let (train, val) = pairs.split_at(pairs.len() - n_val);
    let xs = |p: &[HandEyePair]| p.iter().flat_map(|p| p.q_robot.iter().copied()).collect::<Vec<f32>>();
    // f_eta's input is as wide as the pairs' arm angles
    let net = match pairs.first() {
        Some(p) => cfg.f_eta_for(p.q_robot.len()),
        None => cfg.f_eta.clone(),
    };
    let ys = |p: &[HandEyePair]| p.iter().flat_map(|p| p.q_cam).collect::<Vec<f32>>();
    // the best of `f_eta_restarts` initialisations by training loss (the robot's own measure)
    let (mut f, mut mse) = (Regressor::new(&net, rng)?, f32::NAN);
    if !train.is_empty() {
        let (x, y) = (xs(train), ys(train));
        mse = f.fit(&x, &y, train.len(), cfg.f_eta_epochs, rng)?;
        for _ in 1..cfg.f_eta_restarts {
            let mut g = Regressor::new(&net, rng)?;
            let m = g.fit(&x, &y, train.len(), cfg.f_eta_epochs, rng)?;
            if m < mse {
                (f, mse) = (g, m);
            }
        }
    }
    let rmse = if val.is_empty() {
        f32::NAN
    } else {
        // mse is per output component: the norm of the 3-angle error is sqrt(3 * mse)
        (3.0 * f.mse(&xs(val), &ys(val), val.len())?).sqrt().to_degrees()
    };
    Ok((f, mse, rmse))
}

/// Stage 2's training loop: the hand-fixation policy (from `init`, stage 1's agent, or fresh),
/// collecting pairs as it goes, then f_eta on them; or (`resume`) from a checkpoint's state with
/// `rng` restored to its stream (`init` is then unused). `foreground` is what an `anomaly`
/// actor sees through (stage 1's memory of the empty scene). `checkpoint` is called every
/// `checkpoint_every` episodes; `on_episode` sees each episode's metrics.
#[allow(clippy::too_many_arguments)]
pub fn train<R: Rng>(
    world: &World,
    cfg: &HandEyeConfig,
    init: Option<Ddpg>,
    foreground: Option<Foreground>,
    rng: &mut R,
    resume: Option<(PolicyState, PairCollection)>,
    mut checkpoint: Option<HandEyeCheckpointHook<'_, R>>,
    mut on_episode: impl FnMut(&HandEyeEpisode),
) -> within_reach_learn::Result<HandEye> {
    cfg.validate()?;
    cfg.check_body(world)?;
    // f_eta's input is this robot's arm (its width derived, as the run directory loads it)
    let cfg = &HandEyeConfig {
        f_eta: cfg.f_eta_for(world.arm_dof()),
        ..cfg.clone()
    };
    check_foreground(cfg.actor_input, foreground.as_ref())?;
    let mut task = cfg.head_task(world, foreground.as_ref());
    let (mut state, mut collection) = match resume {
        Some(r) => r,
        None => {
            let agent = match (cfg.init, init) {
                (PolicyInit::Stage1, Some(agent)) => agent,
                (PolicyInit::Stage1, None) => {
                    return Err(within_reach_learn::LearnError::InvalidConfig {
                        field: "init".into(),
                        reason: "`stage1` needs stage 1's policy".into(),
                    });
                }
                (PolicyInit::Scratch, _) => Ddpg::new(&cfg.policy_ddpg(), rng)?,
            };
            let replay = ReplayBuffer::for_config(&cfg.policy_ddpg())?;
            (PolicyState::new(agent, replay), PairCollection::default())
        }
    };
    let mut target = HandTarget::new(cfg, world);
    let settings = PolicyLoop {
        episodes: cfg.episodes,
        warmup_transitions: cfg.warmup_transitions,
        noise: cfg.noise.clone(),
        rule: cfg.reward_rule(),
        downsample: cfg.downsample,
        input: cfg.actor_input,
        foreground,
    };
    train_policy(
        &mut task,
        &mut state,
        &settings,
        &mut target,
        rng,
        |m, task, st, rng| {
            let c = &mut collection;
            // the pair of a fixation the robot judges done: (q_robot, q_cam at fixation)
            let q_robot = task.world.arm_angles();
            let refined = if cfg.refine_steps == 0 {
                m.perceived_success
                    .then(|| (task.world.head_angles(), m.perceived_errors_px))
            } else if m.perceived_errors_px.iter().all(|&e| e <= cfg.refine_from_px) {
                let mut w = task.world.clone();
                refine_fixation(&mut w, &cfg.finger, cfg.refine_steps, cfg.refine_probe_rad)
            } else {
                None
            };
            if let Some((q_cam, _)) = refined.filter(|(_, e)| e.iter().all(|&e| e <= cfg.pair_px)) {
                c.pairs.push(HandEyePair { q_robot, q_cam });
            }
            on_episode(&HandEyeEpisode {
                policy: m.clone(),
                pairs: c.pairs.len(),
            });
            let (save, stop) = after_episode(st.next_episode, cfg.checkpoint_every, cfg.episodes);
            if let Some(hook) = checkpoint.as_mut().filter(|_| save) {
                hook(st, c, rng)?;
            }
            stop.map_or(Ok(()), |s| Err(within_reach_learn::stop::stopped(s, st.next_episode)))
        },
    )?;
    let PairCollection { pairs, .. } = collection;
    let agent = state.agent;
    let (f_eta, train_mse, holdout_rmse_deg) = fit_f_eta(cfg, &pairs, rng)?;
    Ok(HandEye {
        policy: FixationPolicy::new(agent, cfg.downsample, cfg.actor_input, settings.foreground)?,
        f_eta,
        pairs,
        holdout_rmse_deg,
        train_mse,
    })
}

impl crate::config::ConfigFile for HandEyeConfig {
    const TABLE: Option<&'static str> = Some("hand_eye");
}
