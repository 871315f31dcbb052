//! The world the learner acts in: joint angles in, joint angles, pixels and touch out.
//!
//! Everything geometric stays private to the crate; [`crate::oracle`] is the only public door to
//! it (for evaluation and tests).

use std::path::Path;
use std::sync::Arc;

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::body::RobotFiles;
use crate::config::SimConfig;
use crate::error::SimError;
use crate::image::GreyImage;
use crate::math::{Pose, Vec3};
use crate::render::{Camera, Renderer};
use crate::robot::Robot;
use crate::roles::Roles;
use crate::scene::{Object, ObjectSet, Scene};
use crate::touch::Touch;

/// Which robot camera.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    Left,
    Right,
}

impl Side {
    /// Both sides, left first.
    pub const BOTH: [Side; 2] = [Side::Left, Side::Right];

    pub(crate) fn index(self) -> usize {
        match self {
            Side::Left => 0,
            Side::Right => 1,
        }
    }
}

/// What an arm step (or an arm reset) reports: the senses the paper's stage 3 uses.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ArmOutcome {
    /// The move was refused: it would have pushed a link into the table, the object or the body
    /// beyond the contact tolerance. The arm did not move.
    pub blocked: bool,
    /// The touch areas (the roles file's `touch.areas`, in order), each in contact with the
    /// table or the object.
    pub touch: Touch,
    /// The palm touches the object: success.
    pub palm_object: bool,
    /// The palm touches the table.
    pub palm_table: bool,
    /// A finger (a touch area, not the palm) touches the table: the paper's r_contact.
    pub finger_table: bool,
    /// A finger (not the palm) touches the object.
    pub finger_object: bool,
}

/// The state needed to restore a world exactly (for checkpoints). It holds the object's pose:
/// checkpointing code may save and restore it, learner code must not read it (the object's
/// position is the evaluation's business, see [`crate::oracle`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WorldState {
    /// Every revolute joint's angle, in the robot's configuration order.
    pub q: Vec<f32>,
    /// The object on the table, if any.
    pub object: Option<Object>,
}

/// One collision shape of the robot, flattened for the contact loop.
#[derive(Debug, Clone)]
pub(crate) struct ShapeRef {
    pub link: usize,
    pub shape: usize,
}

/// What a shape is, for the contact loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Obstacle {
    Body(usize),
    Table,
    Object,
}

/// Precomputed lists for contact checks.
#[derive(Debug, Clone)]
struct ContactModel {
    /// Shapes carried by the arm (they move with arm steps).
    arm_shapes: Vec<ShapeRef>,
    /// Per arm shape: the palm, a touch area, or nothing.
    arm_shape_sensor: Vec<Option<Sensor>>,
    /// Shapes of the body (not carried by the arm): obstacles for the arm.
    body_shapes: Vec<ShapeRef>,
    /// Per (arm shape, body shape): skip this pair.
    skip: Vec<bool>,
}

/// The simulated robot at its table.
#[derive(Debug, Clone)]
pub struct World {
    files: Arc<RobotFiles>,
    robot: Arc<Robot>,
    roles: Arc<Roles>,
    config: SimConfig,
    scene: Scene,
    q: Vec<f32>,
    poses: Vec<Pose>,
    contact: Arc<ContactModel>,
    renderer: Arc<Renderer>,
    limits: Arc<Vec<[f32; 2]>>,
    last_outcome: ArmOutcome,
    /// A report of no contact, with this hand's number of touch areas.
    no_touch: ArmOutcome,
    /// World (parry) poses of the body shapes, in `contact.body_shapes` order. The body moves only
    /// with the head, so this is refreshed when the head moves, not at every arm step.
    body_poses: Vec<Pose>,
    scratch_q: Vec<f32>,
    scratch_poses: Vec<Pose>,
}

/// What an arm shape senses with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Sensor {
    Palm,
    Area(usize),
}

impl World {
    /// A world with the robot shipped in `assets/robots/within-reach` (compiled in).
    pub fn default_robot(config: SimConfig) -> Result<Self, SimError> {
        Self::from_robot(RobotFiles::builtin(), config)
    }

    /// A world from a URDF file and a roles file.
    pub fn from_files(urdf: &Path, roles: &Path, config: SimConfig) -> Result<Self, SimError> {
        Self::from_robot(RobotFiles::load(urdf, Some(roles))?, config)
    }

    /// A world of the robot `files` (which it keeps: [`World::robot_files`]).
    pub fn from_robot(files: RobotFiles, config: SimConfig) -> Result<Self, SimError> {
        let (robot, roles) = files.parse()?;
        let mut world = Self::new(robot, roles, config)?;
        world.files = Arc::new(files);
        Ok(world)
    }

    /// The files this world's robot was read from (a run directory keeps a copy of them).
    /// A world made with [`World::new`] from parsed parts has no files but its origin.
    pub fn robot_files(&self) -> &RobotFiles {
        &self.files
    }

    /// The roles of this world's robot: which joints and links do what, and the postures and
    /// ranges chosen for it ([`crate::roles::Posture`]).
    pub fn roles(&self) -> &Roles {
        &self.roles
    }

    /// A world from a robot and its roles; the arm and head start at the zero configuration
    /// (clamped to the limits), with no object.
    pub fn new(robot: Robot, roles: Roles, config: SimConfig) -> Result<Self, SimError> {
        config.validate("simulator settings")?;
        let arm_links = robot.subtree(robot.joints[roles.arm_first_joint].child);
        let mut arm_shapes = Vec::new();
        let mut arm_shape_sensor = Vec::new();
        let mut body_shapes = Vec::new();
        for (li, link) in robot.links.iter().enumerate() {
            for si in 0..link.shapes.len() {
                let r = ShapeRef { link: li, shape: si };
                if arm_links.contains(&li) {
                    let sensor = if roles.palm_links.contains(&li) {
                        Some(Sensor::Palm)
                    } else {
                        roles.touch_links.iter().position(|&t| t == li).map(Sensor::Area)
                    };
                    arm_shapes.push(r);
                    arm_shape_sensor.push(sensor);
                } else {
                    body_shapes.push(r);
                }
            }
        }
        let mut skip = vec![false; arm_shapes.len() * body_shapes.len()];
        for (a, sa) in arm_shapes.iter().enumerate() {
            for (b, sb) in body_shapes.iter().enumerate() {
                skip[a * body_shapes.len() + b] = roles
                    .ignore_pairs
                    .iter()
                    .any(|&(x, y)| (x == sa.link && y == sb.link) || (x == sb.link && y == sa.link));
            }
        }
        let contact = ContactModel {
            arm_shapes,
            arm_shape_sensor,
            body_shapes,
            skip,
        };
        let renderer = Renderer::new(&robot, &roles, &config);
        let touch_areas = roles.touch_areas();
        let mut limits = vec![[0.0f32; 2]; robot.dof];
        for j in &robot.joints {
            if let Some(qi) = j.q_index {
                limits[qi] = [j.lower, j.upper];
            }
        }
        let q = robot.zero_configuration();
        let mut poses = vec![Pose::IDENTITY; robot.links.len()];
        robot.forward_kinematics(&q, &mut poses);
        let mut world = World {
            files: Arc::new(RobotFiles {
                origin: "a robot built in memory".into(),
                urdf_name: "robot.urdf".into(),
                urdf: String::new(),
                roles: String::new(),
                labels: [String::new(), String::new()],
                meshes: Default::default(),
            }),
            scratch_q: q.clone(),
            scratch_poses: poses.clone(),
            robot: Arc::new(robot),
            roles: Arc::new(roles),
            config,
            scene: Scene::new(),
            q,
            poses,
            contact: Arc::new(contact),
            renderer: Arc::new(renderer),
            limits: Arc::new(limits),
            last_outcome: ArmOutcome::default(),
            no_touch: ArmOutcome {
                touch: Touch::none(touch_areas),
                ..ArmOutcome::default()
            },
            body_poses: Vec::new(),
        };
        world.refresh_body_poses();
        world.last_outcome = world.sense_current();
        Ok(world)
    }

    // ---------------------------------------------------------------------------------------
    // Senses: what the learner may read
    // ---------------------------------------------------------------------------------------

    /// The number of arm joints (q_robot's width: the roles file's `arm.joints`).
    pub fn arm_dof(&self) -> usize {
        self.roles.arm_q.len()
    }

    /// The number of touch areas (the roles file's `touch.areas`).
    pub fn touch_areas(&self) -> usize {
        self.roles.touch_links.len()
    }

    /// The arm joint angles (q_robot, [`World::arm_dof`] values), radians, shoulder to wrist.
    pub fn arm_angles(&self) -> Vec<f32> {
        self.roles.arm_q.iter().map(|&qi| self.q[qi]).collect()
    }

    /// The 3 camera joint angles (tilt, pan_left, pan_right), radians.
    pub fn head_angles(&self) -> [f32; 3] {
        std::array::from_fn(|i| self.q[self.roles.head_q[i]])
    }

    /// The driven finger joint's angle, radians.
    pub fn finger_angle(&self) -> f32 {
        self.q[self.roles.finger_q]
    }

    /// Lower and upper limits of the arm joints, shoulder to wrist.
    pub fn arm_limits(&self) -> Vec<[f32; 2]> {
        self.roles.arm_q.iter().map(|&qi| self.limits_of(qi)).collect()
    }

    /// Lower and upper limits of the 3 head joints.
    pub fn head_limits(&self) -> [[f32; 2]; 3] {
        std::array::from_fn(|i| self.limits_of(self.roles.head_q[i]))
    }

    /// Lower and upper limits of the driven finger joint.
    pub fn finger_limits(&self) -> [f32; 2] {
        self.limits_of(self.roles.finger_q)
    }

    fn limits_of(&self, qi: usize) -> [f32; 2] {
        self.limits[qi]
    }

    /// The touch report of the current configuration (the last accepted step).
    pub fn touch(&self) -> ArmOutcome {
        ArmOutcome {
            blocked: false,
            ..self.last_outcome
        }
    }

    /// The settings this world was built with.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// Renders one robot camera into `out` (resized to the configured size if needed), with its
    /// colour in [`GreyImage::rgb`] when the cameras are colour ones
    /// ([`SimConfig::colour_cameras`]).
    pub fn render_camera(&self, side: Side, out: &mut GreyImage) {
        let cam = self.renderer.robot_camera(side, &self.poses);
        out.resize(self.config.image_width, self.config.image_height);
        let colour = self.config.colour_cameras;
        self.renderer
            .render_grey(&cam, &self.poses, &self.scene, &self.robot, colour, out);
    }

    /// Makes the robot cameras colour ones (or grey ones again): the sensor a stage chooses,
    /// [`SimConfig::colour_cameras`].
    pub fn set_colour_cameras(&mut self, on: bool) {
        self.config.colour_cameras = on;
    }

    /// Renders one robot camera in colour (the same rays and shading as [`Self::render_camera`],
    /// whose grey is this image's luma), as an RGB image: for figures and design-time
    /// measurements. The simulator's cameras are grey by default; colour ones
    /// ([`Self::set_colour_cameras`]) give the same colour in [`GreyImage::rgb`].
    pub fn render_camera_rgb(&self, side: Side, out: &mut crate::image::RgbImage) {
        let cam = self.renderer.robot_camera(side, &self.poses);
        out.resize(self.config.image_width, self.config.image_height);
        self.renderer
            .render_rgb(&cam, &self.poses, &self.scene, &self.robot, true, out);
    }

    /// Renders both robot cameras (in parallel on the current rayon pool).
    pub fn render_stereo(&self, left: &mut GreyImage, right: &mut GreyImage) {
        rayon::join(
            || self.render_camera(Side::Left, left),
            || self.render_camera(Side::Right, right),
        );
    }

    // ---------------------------------------------------------------------------------------
    // Actions
    // ---------------------------------------------------------------------------------------

    /// Moves the arm by `delta` (one value per arm joint, radians), each clamped to
    /// `max_arm_delta`, the result clamped to the joint limits. A move that would push a link
    /// into the table, the object or the body beyond `contact_tolerance` is refused: the arm
    /// stays and `blocked` is set. Panics if `delta` is not [`World::arm_dof`] long.
    pub fn step_arm(&mut self, delta: &[f32]) -> ArmOutcome {
        self.check_arm_len("step_arm's delta", delta.len());
        let m = self.config.max_arm_delta;
        self.scratch_q.copy_from_slice(&self.q);
        for (&qi, d) in self.roles.arm_q.iter().zip(delta) {
            // a NaN request is no move at all
            let d = if d.is_finite() { d.clamp(-m, m) } else { 0.0 };
            let [lo, hi] = self.limits[qi];
            self.scratch_q[qi] = (self.q[qi] + d).clamp(lo, hi);
        }
        self.try_commit()
    }

    /// Tries to put the arm at `q_arm` (clamped to the limits) in one move, with the same
    /// refusal rule as [`World::step_arm`] but no bound on the size of the move. Panics if
    /// `q_arm` is not [`World::arm_dof`] long.
    pub fn move_arm_to(&mut self, q_arm: &[f32]) -> ArmOutcome {
        self.check_arm_len("move_arm_to's q_arm", q_arm.len());
        self.scratch_q.copy_from_slice(&self.q);
        for (&qi, &v) in self.roles.arm_q.iter().zip(q_arm) {
            let [lo, hi] = self.limits[qi];
            let v = if v.is_finite() { v } else { self.q[qi] };
            self.scratch_q[qi] = v.clamp(lo, hi);
        }
        self.try_commit()
    }

    fn check_arm_len(&self, what: &str, len: usize) {
        assert_eq!(
            len,
            self.arm_dof(),
            "{what} has {len} values; this robot's arm has {} joints",
            self.arm_dof()
        );
    }

    /// Sets the driven finger joint (clamped), refused like an arm step if it would penetrate.
    pub fn set_finger(&mut self, angle: f32) -> ArmOutcome {
        self.scratch_q.copy_from_slice(&self.q);
        let qi = self.roles.finger_q;
        let [lo, hi] = self.limits_of(qi);
        self.scratch_q[qi] = if angle.is_finite() {
            angle.clamp(lo, hi)
        } else {
            self.q[qi]
        };
        self.try_commit()
    }

    /// Drives the arm to `q_arm` (clamped) as a position-controlled arm that a contact stops: it is
    /// put at `q_arm` as [`World::reset_arm`] does, and if it would penetrate there, it stops
    /// instead at the first that does not of `checks` configurations equally spaced on the
    /// joint-space line from `q_arm` back to where the arm is now, the last of them being where
    /// it is now (where it ends, penetrating, if none is free), as an arm driven from there stops
    /// before the contact. The outcome is that of where it stopped. Without penetration at `q_arm`
    /// the world is exactly as after `reset_arm(q_arm)`. Panics if `q_arm` is not
    /// [`World::arm_dof`] long or `checks` is 0.
    pub fn drive_arm_to(&mut self, q_arm: &[f32], checks: usize) -> ArmOutcome {
        assert!(checks > 0, "drive_arm_to needs at least one check");
        let from = self.arm_angles();
        let out = self.reset_arm(q_arm);
        if !out.blocked {
            return out;
        }
        let target = self.arm_angles();
        let mut q = from.clone();
        let mut out = out;
        for k in 1..=checks {
            let lambda = 1.0 - k as f32 / checks as f32;
            for ((qi, a), b) in q.iter_mut().zip(&from).zip(&target) {
                *qi = a + lambda * (b - a);
            }
            out = self.reset_arm(&q);
            if !out.blocked {
                break;
            }
        }
        out
    }

    /// Places the arm at `q_arm` (clamped) unconditionally, as a reset does, even if it is in
    /// contact; the outcome's `blocked` says whether it penetrates beyond the tolerance.
    /// Panics if `q_arm` is not [`World::arm_dof`] long.
    pub fn reset_arm(&mut self, q_arm: &[f32]) -> ArmOutcome {
        self.check_arm_len("reset_arm's q_arm", q_arm.len());
        for (&qi, &v) in self.roles.arm_q.iter().zip(q_arm) {
            let [lo, hi] = self.limits[qi];
            if v.is_finite() {
                self.q[qi] = v.clamp(lo, hi);
            }
        }
        self.robot.forward_kinematics(&self.q, &mut self.poses);
        let (penetrating, outcome) = self.check(&self.poses);
        self.last_outcome = outcome;
        ArmOutcome {
            blocked: penetrating,
            ..outcome
        }
    }

    /// Moves the head by `delta` (tilt, pan_left, pan_right), each clamped to `max_head_delta`,
    /// the result clamped to the limits. The head never collides.
    pub fn step_head(&mut self, delta: &[f32; 3]) {
        let m = self.config.max_head_delta;
        let mut target = self.head_angles();
        for (t, d) in target.iter_mut().zip(delta) {
            if d.is_finite() {
                *t += d.clamp(-m, m);
            }
        }
        self.set_head(&target);
    }

    /// Puts the head at `angles` (clamped to the limits).
    pub fn set_head(&mut self, angles: &[f32; 3]) {
        for i in 0..3 {
            let qi = self.roles.head_q[i];
            let [lo, hi] = self.limits_of(qi);
            if angles[i].is_finite() {
                self.q[qi] = angles[i].clamp(lo, hi);
            }
        }
        self.robot.forward_kinematics(&self.q, &mut self.poses);
        self.refresh_body_poses();
        // the arm may now touch the moved head; touches are about the table and object only
    }

    /// Puts `object` on the table (or clears it with `None`). The touch report is refreshed.
    pub fn place_object(&mut self, object: Option<Object>) {
        self.scene.set_object(object);
        self.last_outcome = self.sense_current();
    }

    /// Draws a random object from `set` and places it at a random position on the table.
    pub fn place_random_object(&mut self, set: ObjectSet, rng: &mut impl Rng) {
        self.place_object(Some(Object::random(set, rng)));
    }

    /// Whether an object is on the table (the learner may know that there is one, not where).
    pub fn has_object(&self) -> bool {
        self.scene.object.is_some()
    }

    /// Everything needed to restore this world exactly.
    pub fn state(&self) -> WorldState {
        WorldState {
            q: self.q.clone(),
            object: self.scene.object.clone(),
        }
    }

    /// Restores a state saved with [`World::state`].
    pub fn restore(&mut self, state: &WorldState) -> Result<(), SimError> {
        if state.q.len() != self.q.len() {
            return Err(SimError::Dimension {
                what: "world state q",
                expected: self.q.len(),
                got: state.q.len(),
            });
        }
        self.q.copy_from_slice(&state.q);
        self.robot.forward_kinematics(&self.q, &mut self.poses);
        self.refresh_body_poses();
        self.place_object(state.object.clone());
        Ok(())
    }

    // ---------------------------------------------------------------------------------------
    // Internals (geometry: reachable from the oracle only)
    // ---------------------------------------------------------------------------------------

    fn refresh_body_poses(&mut self) {
        let poses = &self.poses;
        self.body_poses = self
            .contact
            .body_shapes
            .iter()
            .map(|br| {
                let s = &self.robot.links[br.link].shapes[br.shape];
                poses[br.link] * s.pose_in_link * s.parry_offset
            })
            .collect();
    }

    /// Checks `scratch_q`; commits it if no link penetrates beyond the tolerance.
    fn try_commit(&mut self) -> ArmOutcome {
        let mut poses = std::mem::take(&mut self.scratch_poses);
        self.robot.forward_kinematics(&self.scratch_q, &mut poses);
        let (penetrating, outcome) = self.check(&poses);
        if penetrating {
            self.scratch_poses = poses;
            return ArmOutcome {
                blocked: true,
                ..self.last_outcome
            };
        }
        std::mem::swap(&mut self.q, &mut self.scratch_q);
        self.scratch_poses = std::mem::replace(&mut self.poses, poses);
        self.last_outcome = outcome;
        outcome
    }

    fn sense_current(&self) -> ArmOutcome {
        self.check(&self.poses).1
    }

    /// Contact check of the arm at link poses `poses` against the body, the table and the
    /// object: (penetrates beyond the tolerance, touch report).
    fn check(&self, poses: &[Pose]) -> (bool, ArmOutcome) {
        let tol = self.config.contact_tolerance;
        let margin = self.config.touch_margin;
        let cm = &*self.contact;
        let mut out = self.no_touch;
        let mut penetrating = false;
        let table = &self.scene.table;
        let table_pose = table.pose_in_link * table.parry_offset;
        let object = self.scene.object_shape.as_ref();
        let object_pose = object.map(|o| o.pose_in_link * o.parry_offset);
        let nb = cm.body_shapes.len();
        for (a, sr) in cm.arm_shapes.iter().enumerate() {
            let shape = &self.robot.links[sr.link].shapes[sr.shape];
            let pose_a = poses[sr.link] * shape.pose_in_link;
            let centre_a = pose_a.translation;
            let reach_a = shape.primitive.bounding_radius() + margin.max(tol);
            let parry_pose_a = pose_a * shape.parry_offset;
            let sensor = cm.arm_shape_sensor[a];
            let mut test = |obstacle: Obstacle, other: &crate::shape::PlacedShape, pose_b: &Pose| {
                // cheap culling: bounding spheres, then the exact distance from the arm shape's centre
                let centre_b = pose_b.translation;
                let reach = reach_a + other.primitive.bounding_radius();
                if centre_a.distance_squared(centre_b) > reach * reach {
                    return;
                }
                let d_centre = other.parry.distance_to_point(pose_b, centre_a, true);
                if d_centre > reach_a {
                    return;
                }
                let contact = parry3d::query::contact(&parry_pose_a, &*shape.parry, pose_b, &*other.parry, margin)
                    .ok()
                    .flatten();
                let Some(c) = contact else { return };
                if c.dist < -tol {
                    penetrating = true;
                }
                if c.dist < margin {
                    match (sensor, obstacle) {
                        (Some(Sensor::Palm), Obstacle::Object) => out.palm_object = true,
                        (Some(Sensor::Palm), Obstacle::Table) => out.palm_table = true,
                        (Some(Sensor::Area(k)), Obstacle::Table) => {
                            out.touch.set(k, true);
                            out.finger_table = true;
                        }
                        (Some(Sensor::Area(k)), Obstacle::Object) => {
                            out.touch.set(k, true);
                            out.finger_object = true;
                        }
                        _ => {}
                    }
                }
            };
            test(Obstacle::Table, table, &table_pose);
            if let (Some(o), Some(op)) = (object, object_pose.as_ref()) {
                test(Obstacle::Object, o, op);
            }
            for (b, br) in cm.body_shapes.iter().enumerate() {
                if cm.skip[a * nb + b] {
                    continue;
                }
                let other = &self.robot.links[br.link].shapes[br.shape];
                test(Obstacle::Body(br.link), other, &self.body_poses[b]);
            }
        }
        (penetrating, out)
    }

    #[cfg_attr(not(feature = "oracle"), allow(dead_code))]
    pub(crate) fn robot(&self) -> &Robot {
        &self.robot
    }

    #[cfg_attr(not(feature = "oracle"), allow(dead_code))]
    pub(crate) fn robot_arc(&self) -> Arc<Robot> {
        self.robot.clone()
    }

    #[cfg_attr(not(feature = "oracle"), allow(dead_code))]
    pub(crate) fn poses(&self) -> &[Pose] {
        &self.poses
    }

    #[cfg_attr(not(feature = "oracle"), allow(dead_code))]
    pub(crate) fn scene(&self) -> &Scene {
        &self.scene
    }

    #[cfg_attr(not(feature = "oracle"), allow(dead_code))]
    pub(crate) fn q(&self) -> &[f32] {
        &self.q
    }

    #[cfg_attr(not(feature = "oracle"), allow(dead_code))]
    pub(crate) fn renderer(&self) -> &Renderer {
        &self.renderer
    }

    /// The robot camera for `side` with the head at `q` (all joints): for the oracle.
    #[cfg_attr(not(feature = "oracle"), allow(dead_code))]
    pub(crate) fn camera_at(&self, side: Side, q: &[f32]) -> Camera {
        let mut poses = vec![Pose::IDENTITY; self.robot.links.len()];
        self.robot.forward_kinematics(q, &mut poses);
        self.renderer.robot_camera(side, &poses)
    }

    /// Renders an arbitrary camera (the overview) in colour, the head included.
    #[cfg_attr(not(feature = "oracle"), allow(dead_code))]
    pub(crate) fn render_rgb(&self, cam: &Camera, out: &mut crate::image::RgbImage) {
        self.renderer
            .render_rgb(cam, &self.poses, &self.scene, &self.robot, false, out);
    }

    /// What each pixel of `cam` sees; `robot_camera` hides the head as the robot cameras do.
    #[cfg_attr(not(feature = "oracle"), allow(dead_code))]
    pub(crate) fn render_labels(&self, cam: &Camera, robot_camera: bool) -> Vec<crate::render::PixelLabel> {
        self.renderer
            .render_labels(cam, &self.poses, &self.scene, &self.robot, robot_camera)
    }

    /// World centre of shape `shape` of link `link`.
    #[cfg_attr(not(feature = "oracle"), allow(dead_code))]
    pub(crate) fn centre_of(&self, link: usize, shape: usize) -> Vec3 {
        let s = &self.robot.links[link].shapes[shape];
        (self.poses[link] * s.centre_in_link()).translation
    }
}
