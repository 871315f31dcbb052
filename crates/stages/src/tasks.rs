//! The tasks of the three stages on top of the simulator: what is observed, how an episode starts
//! and ends. Rewards come from perception (the learner's own localisers), so they live with each
//! stage; the tasks only move the world and hand out pixels, joint angles and touch.

use rand::Rng;
use serde::{Deserialize, Serialize};
use within_reach_sim::{GreyImage, ObjectSet, World};

/// Settings of the fixation tasks (stage 1: the object; stage 2: the hand).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FixationTaskConfig {
    /// Steps per episode (not in the paper; default 16: a saccade and a few corrections).
    pub max_steps: usize,
    /// Bound of each head action component, radians per step (default 0.12: a step can cover
    /// about 9 px of a 64 px, 45 degree image).
    pub action_bound: f32,
    /// Range of the random initial tilt, radians (default: the robot's `head.start_tilt`, in its
    /// roles file; the built-in robot's [-1.05, -0.35] looks at the table).
    pub initial_tilt: Option<[f32; 2]>,
    /// Range of the random initial pans, radians (default: the robot's `head.start_pan`; the
    /// built-in robot's [-0.6, 0.6]).
    pub initial_pan: Option<[f32; 2]>,
    /// Objects drawn for training (default: the seen set).
    pub object_set: ObjectSet,
    /// Range the tilt is kept in during episodes, radians (default: the robot's
    /// `head.tilt_range`; the built-in robot's [-1.1, -0.2] keeps the table in view: below it the
    /// cameras look at the robot's own body, where a policy found false anomalies to fixate).
    pub tilt_range: Option<[f32; 2]>,
}

impl Default for FixationTaskConfig {
    fn default() -> Self {
        FixationTaskConfig {
            max_steps: 16,
            action_bound: 0.12,
            initial_tilt: None,
            initial_pan: None,
            object_set: ObjectSet::Seen,
            tilt_range: None,
        }
    }
}

/// Moving the head to look at something: the world, the current stereo images and the step count.
#[derive(Debug, Clone)]
pub struct HeadTask {
    pub world: World,
    pub config: FixationTaskConfig,
    pub left: GreyImage,
    pub right: GreyImage,
    pub t: usize,
}

impl HeadTask {
    /// A task on `world`.
    pub fn new(world: World, config: FixationTaskConfig) -> Self {
        HeadTask {
            world,
            config,
            left: GreyImage::default(),
            right: GreyImage::default(),
            t: 0,
        }
    }

    /// Random initial head angles (tilt, pan_left, pan_right) within the configured ranges.
    pub fn random_head(&self, rng: &mut impl Rng) -> [f32; 3] {
        let tilt = self
            .config
            .initial_tilt
            .unwrap_or(self.world.roles().posture.start_tilt);
        [
            rng.random_range(tilt[0]..=tilt[1]),
            self.random_pan(rng),
            self.random_pan(rng),
        ]
    }

    /// One pan angle drawn from the range of [`Self::random_head`]'s pans.
    pub fn random_pan(&self, rng: &mut impl Rng) -> f32 {
        let pan = self.config.initial_pan.unwrap_or(self.world.roles().posture.start_pan);
        rng.random_range(pan[0]..=pan[1])
    }

    /// The range the tilt is kept in: the config's `tilt_range`, else the robot's.
    pub fn tilt_range(&self) -> [f32; 2] {
        self.config.tilt_range.unwrap_or(self.world.roles().posture.tilt_range)
    }

    /// The arm to the robot's rest posture (`arm.rest` in its roles file: out of the cameras'
    /// view while they look for an object).
    pub fn rest_arm(&mut self) {
        let rest = self.world.roles().posture.rest.clone();
        self.world.reset_arm(&rest);
    }

    /// Starts an object-fixation episode: a random object at a random place, the head at random
    /// angles, the arm where it is.
    pub fn reset_object(&mut self, rng: &mut impl Rng) {
        self.world.place_random_object(self.config.object_set, rng);
        let head = self.random_head(rng);
        self.world.set_head(&head);
        self.t = 0;
        self.render();
    }

    /// Renders both cameras into `left` and `right`.
    pub fn render(&mut self) {
        self.world.render_stereo(&mut self.left, &mut self.right);
    }

    /// Applies a head action (clamped to `action_bound`), renders, counts the step; returns
    /// whether the episode has reached `max_steps` (a time-out).
    pub fn step(&mut self, action: &[f32; 3]) -> bool {
        let b = self.config.action_bound;
        self.world
            .step_head(&action.map(|a| if a.is_finite() { a.clamp(-b, b) } else { 0.0 }));
        let [lo, hi] = self.tilt_range();
        let mut h = self.world.head_angles();
        if h[0] < lo || h[0] > hi {
            h[0] = h[0].clamp(lo, hi);
            self.world.set_head(&h);
        }
        self.t += 1;
        self.render();
        self.t >= self.config.max_steps
    }
}
