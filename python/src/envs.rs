//! The three stages' tasks as environment cores: plain Rust (no Python inside), so that a vector
//! of them steps in parallel with the GIL released. The Python classes of `within_reach.envs`
//! wrap them in Gymnasium's API.
//!
//! - **Fixation** (stage 1, the paper's Section II.C): the arm at rest, a random object on the
//!   table, the head at random until the robot's localiser sees it in both images; actions move
//!   the head (tilt, pan_left, pan_right); the reward is stage 1's (`FixationReward`) on where
//!   the robot's anomaly localiser finds the object (`reward="robot"`), or on the object's
//!   projected centre (`reward="oracle"`, ref. [11]'s comparison); terminated when both eyes
//!   centre it within `success_px`, truncated after `max_steps`.
//! - **HandEye** (stage 2, Section II.D): the arm at a random pose of stage 2's domain, the
//!   head at random until the finger motion shows the hand in both images; the same actions and
//!   reward rule on where the finger motion finds the hand (`"robot"`), or on the palm centre's
//!   projection (`"oracle"`).
//! - **Reach** (stage 3, Algorithm 1): a random object placed and fixated by the run's pi_fix
//!   (`q_cam_fix`), the arm at q0; the state is the paper's 18 values; actions are `delta q`
//!   within the preset's bounds, executed with its guarded steps (and sliding, when set); the reward is eq. (10) with the
//!   run's f_eta (`"robot"`), or with the palm centre's true fixation angles in its place
//!   (`"oracle"`, a perfect f_eta); terminated when the palm touches the object, truncated after
//!   N_max steps. A refused step is followed at once by the backward action (one step of the
//!   budget, as in the listing), and the observation returned is the state after it: the state
//!   the policy acts from next (the listing stores the state before the backward action;
//!   EXPERIMENTS.md, "Stage 3: a refused step's next state", found the two equivalent).
//!   The ground truth (is the object within reach) is in `info`, never in the observation.

use crate::error::{learn_error, run_dir_error};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};
use within_reach_eval::fixation::OracleLocaliser;
use within_reach_eval::reach::Labeller;
use within_reach_learn::Regressor;
use within_reach_sim::oracle::oracle;
use within_reach_sim::scene::Object;
use within_reach_sim::{ArmOutcome, ObjectSet, Side, World, WorldState};
use within_reach_stages::config::Preset;
use within_reach_stages::fixation::{
    FixationConfig, FixationPolicy, FixationReward, FixationTarget, Perceived, start_episode,
};
use within_reach_stages::hand_eye::{HandEyeConfig, HandTarget, predict};
use within_reach_stages::perception::{AnomalyLocaliser, ObjectLocaliser};
use within_reach_stages::reach::{Fixator, Q0_CHECKS, ReachConfig, contact_step, reward, state, state_dim_of};
use within_reach_stages::run_dir::{load_fixation, load_hand_eye, run_dirs};
use within_reach_stages::tasks::HeadTask;

/// Where a stage's reward comes from: the robot's own perception (the paper's weak
/// supervision) or the simulator's geometry (the oracle, named as such).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RewardKind {
    Robot,
    Oracle,
}

impl RewardKind {
    pub fn parse(s: &str) -> Result<Self, String> {
        match s {
            "robot" => Ok(RewardKind::Robot),
            "oracle" => Ok(RewardKind::Oracle),
            other => Err(format!(
                "reward: unknown {other:?}; expected \"robot\" (the robot's own perception, the paper's) or \"oracle\" (the simulator's geometry)"
            )),
        }
    }
}

/// A preset by name.
pub fn parse_preset(s: &str) -> Result<Preset, String> {
    Preset::ALL
        .into_iter()
        .find(|p| p.name() == s)
        .ok_or_else(|| format!("preset: unknown {s:?}; expected one of \"quick\", \"paper\", \"tiny\""))
}

/// One step's outcome.
#[derive(Debug, Clone, Copy, Default)]
pub struct Step {
    pub reward: f32,
    pub terminated: bool,
    pub truncated: bool,
}

/// What `info` reports (each task fills its own fields).
#[derive(Debug, Clone, Copy, Default)]
pub struct Info {
    pub success: bool,
    /// Head tasks: where the reward's localiser sees the target, per eye.
    pub perceived: Perceived,
    /// Reach: the step was refused (and the backward action followed).
    pub blocked: bool,
    /// Reach: the ground truth, is the object within reach (the oracle's; never observed).
    pub reachable: Option<bool>,
    /// Reach: the touch report after the step.
    pub outcome: ArmOutcome,
    /// Steps of the episode so far (a backward action counts one).
    pub t: usize,
}

/// The observation buffers a core writes into (flat, row-major).
#[derive(Debug, Default)]
pub struct Obs {
    /// Reach: the 18 state values; head tasks: the head angles (3).
    pub vector: Vec<f32>,
    /// Head tasks: the left and right images, (height, width[, 3]) uint8.
    pub left: Vec<u8>,
    pub right: Vec<u8>,
}

/// The shapes of a core's observation and action (for the Python spaces).
#[derive(Debug, Clone)]
pub struct Spaces {
    pub vector_low: Vec<f32>,
    pub vector_high: Vec<f32>,
    /// (height, width) or (height, width, 3); empty for Reach.
    pub image_shape: Vec<usize>,
    pub action_low: Vec<f32>,
    pub action_high: Vec<f32>,
}

// ------------------------------------------------------------------------------------------
// Stages 1 and 2: moving the head to look at something
// ------------------------------------------------------------------------------------------

/// What a head task looks at.
pub enum HeadTarget {
    /// Stage 1: an object, found by the robot's anomaly localiser or the oracle's projection.
    Object {
        localiser: Box<AnomalyLocaliser>,
        kind: RewardKind,
    },
    /// Stage 2: the own hand, found by the finger motion or the oracle's palm projection.
    Hand { target: HandTarget, kind: RewardKind },
}

/// Stage 1's or stage 2's task.
pub struct HeadCore {
    task: HeadTask,
    /// The world at construction: every reset starts from it, so that an episode depends on
    /// its seed only (the finger motion moves the finger; a reset puts it back).
    initial: WorldState,
    target: HeadTarget,
    rule: FixationReward,
    rng: ChaCha8Rng,
    perceived: Perceived,
    colour: bool,
    fixation: bool,
}

/// The palm centre's projection in each image (the oracle's hand point).
fn palm_projection(world: &World, width: usize, height: usize) -> Perceived {
    let o = oracle(world);
    let c = o.palm_centre();
    Side::BOTH.map(|side| {
        o.project(side, c)
            .filter(|&[u, v]| (0.0..width as f32).contains(&u) && (0.0..height as f32).contains(&v))
    })
}

impl HeadCore {
    /// Stage 1's task with the quick preset's settings; the localiser is a stage-1 run's
    /// (`run`: a stage-1 directory or a whole run) or, without one, recorded here from the
    /// empty scene as stage 1 does (a few seconds).
    pub fn fixation(
        world: &World,
        run: Option<&Path>,
        kind: RewardKind,
        objects: ObjectSet,
    ) -> Result<Self, pyo3::PyErr> {
        let (cfg, localiser) = match run {
            Some(dir) => {
                let d = stage_dir(dir, run_dirs::FIXATION);
                let a = load_fixation(&d, world).map_err(|e| run_dir_error(&d, e))?;
                (a.run.fixation, a.localiser)
            }
            None => {
                let cfg = FixationConfig::preset(Preset::Quick);
                let mut rng = ChaCha8Rng::seed_from_u64(0);
                let (loc, _) = AnomalyLocaliser::train(world, &cfg.anomaly, &mut rng).map_err(learn_error)?;
                (cfg, loc)
            }
        };
        let mut task = cfg.head_task(world);
        task.config.object_set = objects;
        task.rest_arm();
        Ok(HeadCore {
            initial: task.world.state(),
            colour: task.world.config().colour_cameras,
            task,
            target: HeadTarget::Object {
                localiser: Box::new(localiser),
                kind,
            },
            rule: cfg.reward_rule(),
            rng: ChaCha8Rng::seed_from_u64(0),
            perceived: [None, None],
            fixation: true,
        })
    }

    /// Stage 2's task with the quick preset's settings (grey cameras, as the finger motion reads).
    pub fn hand_eye(world: &World, kind: RewardKind) -> Self {
        let cfg = HandEyeConfig::preset(Preset::Quick);
        let task = cfg.head_task(world, None);
        HeadCore {
            initial: task.world.state(),
            colour: task.world.config().colour_cameras,
            target: HeadTarget::Hand {
                target: HandTarget::new(&cfg, &task.world),
                kind,
            },
            task,
            rule: cfg.reward_rule(),
            rng: ChaCha8Rng::seed_from_u64(0),
            perceived: [None, None],
            fixation: false,
        }
    }

    pub fn spaces(&self) -> Spaces {
        let w = &self.task.world;
        let limits = w.head_limits();
        let mut low: Vec<f32> = limits.iter().map(|l| l[0]).collect();
        let mut high: Vec<f32> = limits.iter().map(|l| l[1]).collect();
        let [lo, hi] = self.task.tilt_range();
        low[0] = low[0].max(lo);
        high[0] = high[0].min(hi);
        let c = w.config();
        let mut image_shape = vec![c.image_height, c.image_width];
        if self.colour {
            image_shape.push(3);
        }
        let b = self.task.config.action_bound.min(c.max_head_delta);
        Spaces {
            vector_low: low,
            vector_high: high,
            image_shape,
            action_low: vec![-b; 3],
            action_high: vec![b; 3],
        }
    }

    fn perceive(&mut self) -> Perceived {
        let task = &mut self.task;
        let (w, h) = (task.left.width, task.left.height);
        match &mut self.target {
            HeadTarget::Object { localiser, kind } => match kind {
                RewardKind::Robot => localiser.locate(&task.world, &task.left, &task.right),
                RewardKind::Oracle => OracleLocaliser.locate(&task.world, &task.left, &task.right),
            },
            HeadTarget::Hand { target, kind } => match kind {
                RewardKind::Robot => target.perceive(task),
                RewardKind::Oracle => palm_projection(&task.world, w, h),
            },
        }
    }
}

/// A stage's directory inside a whole run (`dir/<stage>`), or `dir` itself.
fn stage_dir(dir: &Path, stage: &str) -> PathBuf {
    let d = dir.join(stage);
    if d.join("config.toml").exists() {
        d
    } else {
        dir.to_path_buf()
    }
}

// ------------------------------------------------------------------------------------------
// Stage 3: touching (Algorithm 1's step loop)
// ------------------------------------------------------------------------------------------

/// What the robot brought from stages 1 and 2 for stage 3.
pub struct Stage12 {
    pub fixation: FixationConfig,
    pub policy: FixationPolicy,
    pub localiser: AnomalyLocaliser,
    pub f_eta: Regressor,
}

/// Loads a run's stage 2 (a stage-2 directory or a whole run) and the stage 1 behind it.
pub fn load_stage12(dir: &Path, world: &World) -> Result<Stage12, pyo3::PyErr> {
    let d2 = stage_dir(dir, run_dirs::HAND_EYE);
    let s2 = load_hand_eye(&d2, world).map_err(|e| run_dir_error(&d2, e))?;
    let s1 = load_fixation(&s2.stage1_dir, world).map_err(|e| run_dir_error(&s2.stage1_dir, e))?;
    Ok(Stage12 {
        fixation: s1.run.fixation,
        policy: s1.policy,
        localiser: s1.localiser,
        f_eta: s2.f_eta,
    })
}

/// Stage 3's task.
pub struct ReachCore {
    task: HeadTask,
    initial: WorldState,
    cfg: ReachConfig,
    s12: Stage12,
    kind: RewardKind,
    labeller: Option<Labeller>,
    rng: ChaCha8Rng,
    q_cam: [f32; 3],
    out: ArmOutcome,
    last_free: Vec<f32>,
    t: usize,
    reachable: Option<bool>,
    info: Info,
}

fn restore(world: &mut World, state: &WorldState) {
    world
        .restore(state)
        .expect("a state saved from the same world restores");
}

fn contact_free(out: &ArmOutcome) -> bool {
    !out.blocked && !out.palm_object && !out.palm_table && !out.touch.any()
}

impl ReachCore {
    /// Stage 3 on `world` with `cfg` and a run's stages 1-2; `labeller` gives `info`'s ground truth.
    pub fn new(
        world: &World,
        cfg: ReachConfig,
        s12: Stage12,
        kind: RewardKind,
        labeller: Option<Labeller>,
    ) -> Result<Self, pyo3::PyErr> {
        // the config bound to this robot's arm and hand (it validates)
        let cfg = cfg.for_body(world).map_err(learn_error)?;
        let task = s12.fixation.head_task(world);
        Ok(ReachCore {
            initial: task.world.state(),
            task,
            last_free: cfg.q0(world),
            cfg,
            s12,
            kind,
            labeller,
            rng: ChaCha8Rng::seed_from_u64(0),
            q_cam: [0.0; 3],
            out: world.touch(),
            t: 0,
            reachable: None,
            info: Info::default(),
        })
    }

    pub fn spaces(&self) -> Spaces {
        let w = &self.task.world;
        let head = w.head_limits();
        let arm = w.arm_limits();
        let mut low: Vec<f32> = head.iter().chain(&arm).map(|l| l[0]).collect();
        let mut high: Vec<f32> = head.iter().chain(&arm).map(|l| l[1]).collect();
        low.extend(vec![0.0; w.touch_areas()]);
        high.extend(vec![1.0; w.touch_areas()]);
        debug_assert_eq!(low.len(), state_dim_of(w));
        let b = &self.cfg.ddpg.action_bounds;
        let m = w.config().max_arm_delta;
        Spaces {
            vector_low: low,
            vector_high: high,
            image_shape: Vec::new(),
            action_low: b.min.iter().map(|v| v.max(-m)).collect(),
            action_high: b.max.iter().map(|v| v.min(m)).collect(),
        }
    }

    /// The episode's configuration (for Python: N_max, q0, the bounds).
    pub fn config(&self) -> &ReachConfig {
        &self.cfg
    }
}

// ------------------------------------------------------------------------------------------
// One interface for both
// ------------------------------------------------------------------------------------------

/// An environment core: the head tasks or Reach.
pub enum Core {
    Head(Box<HeadCore>),
    Reach(Box<ReachCore>),
}

impl Core {
    pub fn action_dim(&self) -> usize {
        match self {
            Core::Head(_) => 3,
            Core::Reach(c) => c.task.world.arm_dof(),
        }
    }

    pub fn spaces(&self) -> Spaces {
        match self {
            Core::Head(c) => c.spaces(),
            Core::Reach(c) => c.spaces(),
        }
    }

    pub fn world(&self) -> &World {
        match self {
            Core::Head(c) => &c.task.world,
            Core::Reach(c) => &c.task.world,
        }
    }

    /// Starts an episode; `seed` restarts the core's random stream (Gymnasium's `reset(seed=...)`).
    pub fn reset(&mut self, seed: Option<u64>) -> Info {
        match self {
            Core::Head(c) => {
                if let Some(s) = seed {
                    c.rng = ChaCha8Rng::seed_from_u64(s);
                }
                restore(&mut c.task.world, &c.initial);
                let rng = &mut c.rng;
                let task = &mut c.task;
                c.perceived = match &mut c.target {
                    HeadTarget::Object { localiser, kind } => {
                        task.rest_arm();
                        match kind {
                            RewardKind::Robot => start_episode(task, localiser.as_mut(), rng),
                            RewardKind::Oracle => start_episode(task, &mut OracleLocaliser, rng),
                        }
                    }
                    HeadTarget::Hand { target, kind } => {
                        let p = target.start(task, rng);
                        match kind {
                            RewardKind::Robot => p,
                            RewardKind::Oracle => palm_projection(&task.world, task.left.width, task.left.height),
                        }
                    }
                };
                Info {
                    perceived: c.perceived,
                    ..Info::default()
                }
            }
            Core::Reach(c) => {
                if let Some(s) = seed {
                    c.rng = ChaCha8Rng::seed_from_u64(s);
                }
                restore(&mut c.task.world, &c.initial);
                // A1: "reset arm joints and place the object at random on the table; fixate the
                // object with pi_fix"; the ground truth's search runs beside the fixation (it
                // depends on the object only, and draws from a stream of its own)
                let object = Object::random(c.cfg.object_set, &mut c.rng);
                let ReachCore {
                    task,
                    s12,
                    labeller,
                    rng,
                    ..
                } = &mut **c;
                let labelled = labeller.as_mut().map(|l| {
                    let mut w = task.world.clone();
                    w.place_object(Some(object.clone()));
                    (l, w)
                });
                let (q_cam, reachable) = rayon::join(
                    || {
                        let mut fixator = Fixator {
                            config: &s12.fixation,
                            policy: &mut s12.policy,
                            localiser: &mut s12.localiser,
                        };
                        fixator.fixate_object(task, object, rng)
                    },
                    || labelled.map(|(l, w)| l.label(&w)),
                );
                c.q_cam = q_cam;
                c.reachable = reachable;
                // A1: "move the arm to q0_robot"
                c.out = c.task.world.drive_arm_to(&c.cfg.q0(&c.task.world), Q0_CHECKS);
                c.last_free = c.task.world.arm_angles();
                c.t = 0;
                c.info = Info {
                    reachable: c.reachable,
                    outcome: c.out,
                    ..Info::default()
                };
                c.info
            }
        }
    }

    /// One step of `action` (finite, `action_dim` long; clamped to the action space).
    pub fn step(&mut self, action: &[f32]) -> (Step, Info) {
        match self {
            Core::Head(c) => {
                let a = [action[0], action[1], action[2]];
                let timeout = c.task.step(&a);
                c.perceived = c.perceive();
                let (w, h) = (c.task.left.width, c.task.left.height);
                let (r, done) = c.rule.reward(&c.perceived, w, h);
                (
                    Step {
                        reward: r,
                        terminated: done,
                        truncated: timeout && !done,
                    },
                    Info {
                        success: done,
                        perceived: c.perceived,
                        t: c.task.t,
                        ..Info::default()
                    },
                )
            }
            Core::Reach(c) => {
                let b = &c.cfg.ddpg.action_bounds;
                let a: Vec<f32> = (0..b.len()).map(|i| action[i].clamp(b.min[i], b.max[i])).collect();
                let world = &mut c.task.world;
                // A1: "apply a_t", with the preset's guarded steps and sliding
                let out = contact_step(world, &a, c.cfg.guarded_halvings, c.cfg.slide);
                c.t += 1;
                // A1: "compute r_t, sense s_{t+1}"
                let q2 = world.arm_angles();
                let virt = match c.kind {
                    RewardKind::Robot => predict(&mut c.s12.f_eta, &q2),
                    RewardKind::Oracle => {
                        let o = oracle(world);
                        // a palm no gaze within the head's limits fixates: 1 rad off on each angle
                        o.fixation_angles(o.palm_centre()).unwrap_or(c.q_cam.map(|v| v + 1.0))
                    }
                };
                let (r, done) = reward(&c.cfg, &out, &c.q_cam, &virt);
                if contact_free(&out) {
                    c.last_free = q2;
                }
                let mut now = out;
                if out.blocked && !done {
                    // A1: "if blocked: apply a backward action" (one step of the budget)
                    now = world.move_arm_to(&c.last_free);
                    if now.blocked {
                        now = world.reset_arm(&c.last_free);
                    }
                    c.t += 1;
                }
                c.out = now;
                let truncated = !done && c.t >= c.cfg.max_steps;
                c.info = Info {
                    success: done,
                    blocked: out.blocked,
                    reachable: c.reachable,
                    outcome: now,
                    t: c.t,
                    ..Info::default()
                };
                (
                    Step {
                        reward: r,
                        terminated: done,
                        truncated,
                    },
                    c.info,
                )
            }
        }
    }

    /// Writes the current observation (appending to `obs`'s buffers).
    pub fn observe(&self, obs: &mut Obs) {
        match self {
            Core::Head(c) => {
                obs.vector.extend(c.task.world.head_angles());
                for (img, out) in [(&c.task.left, &mut obs.left), (&c.task.right, &mut obs.right)] {
                    if c.colour && img.has_colour() {
                        out.extend_from_slice(&img.rgb);
                    } else {
                        out.extend_from_slice(&img.pixels);
                    }
                }
            }
            Core::Reach(c) => {
                let mut s = Vec::with_capacity(state_dim_of(&c.task.world));
                state(&c.q_cam, &c.task.world.arm_angles(), &c.out.touch, &mut s);
                obs.vector.extend(s);
            }
        }
    }

    /// Which task this is ("fixation", "hand_eye", "reach").
    pub fn kind(&self) -> &'static str {
        match self {
            Core::Head(c) if c.fixation => "fixation",
            Core::Head(_) => "hand_eye",
            Core::Reach(_) => "reach",
        }
    }

    /// A fresh random seed from this core's stream (for a first reset without a seed).
    pub fn draw_seed(&mut self) -> u64 {
        match self {
            Core::Head(c) => c.rng.random(),
            Core::Reach(c) => c.rng.random(),
        }
    }
}
