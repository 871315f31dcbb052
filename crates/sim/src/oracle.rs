//! Geometry, for evaluation and tests only.
//!
//! The paper's learner never sees the robot's kinematics: stage code must not call anything here.
//! Ground truth (reachability, fixation targets, where the object really is) and the figures do.

use crate::image::RgbImage;
use crate::math::{Pose, Vec3};
use crate::render::{Camera, PixelLabel};
use crate::scene::Object;
use crate::world::{Side, World};

pub use crate::render::PixelLabel as Label;

/// Read-only geometric access to a world.
#[derive(Debug, Clone, Copy)]
pub struct Oracle<'a> {
    world: &'a World,
}

/// The oracle of `world`.
pub fn oracle(world: &World) -> Oracle<'_> {
    Oracle { world }
}

/// Where the third-person overview camera stands and looks.
pub const OVERVIEW_EYE: [f32; 3] = [0.55, 1.95, 0.95];
/// The point the overview camera looks at.
pub const OVERVIEW_TARGET: [f32; 3] = [-0.2, 0.45, 0.05];

impl<'a> Oracle<'a> {
    /// World pose of a link by name.
    pub fn link_pose(&self, name: &str) -> Option<Pose> {
        self.world.robot().link(name).map(|l| self.world.poses()[l])
    }

    /// World centre of what the cameras draw of a link by name: the mean of its visual shapes'
    /// centres ([`crate::shape::PlacedShape::centre_in_link`]), its origin when it draws nothing.
    pub fn link_visual_centre(&self, name: &str) -> Option<Vec3> {
        let l = self.world.robot().link(name)?;
        let pose = self.world.poses()[l];
        let visuals = &self.world.robot().links[l].visuals;
        if visuals.is_empty() {
            return Some(pose.translation);
        }
        let sum = visuals
            .iter()
            .fold(Vec3::ZERO, |acc, v| acc + (pose * v.centre_in_link()).translation);
        Some(sum / visuals.len() as f32)
    }

    /// Every link's name and world pose.
    pub fn link_poses(&self) -> Vec<(String, Pose)> {
        let r = self.world.robot();
        r.links
            .iter()
            .zip(self.world.poses())
            .map(|(l, p)| (l.name.clone(), *p))
            .collect()
    }

    /// World pose of the palm link (the first palm link of the roles file).
    pub fn palm_pose(&self) -> Pose {
        self.world.poses()[self.world.roles().palm_links[0]]
    }

    /// World centre of the palm's first shape (the touch pad; a mesh's bounding-box centre): the
    /// hand's reference point.
    pub fn palm_centre(&self) -> Vec3 {
        let l = self.world.roles().palm_links[0];
        if self.world.robot().links[l].shapes.is_empty() {
            return self.world.poses()[l].translation;
        }
        self.world.centre_of(l, 0)
    }

    /// The palm centre for the arm at `q_arm`, the rest of the robot as it is.
    pub fn palm_centre_at(&self, q_arm: &[f32]) -> Vec3 {
        let mut w = self.world.clone();
        w.reset_arm(q_arm);
        oracle(&w).palm_centre()
    }

    /// The object on the table.
    pub fn object(&self) -> Option<&'a Object> {
        self.world.scene().object.as_ref()
    }

    /// The object's centre.
    pub fn object_centre(&self) -> Option<Vec3> {
        self.object().map(|o| Vec3::from_array(o.position))
    }

    /// The robot camera of `side` as it is now.
    pub fn camera(&self, side: Side) -> Camera {
        self.world.renderer().robot_camera(side, self.world.poses())
    }

    /// Projects a world point into the image of `side` (continuous pixel coordinates, u right,
    /// v down, pixel (i, j) centred at (i + 0.5, j + 0.5)); `None` if behind the camera.
    pub fn project(&self, side: Side, p: Vec3) -> Option<[f32; 2]> {
        self.camera(side).project(p)
    }

    /// What each pixel of the robot camera `side` sees, row-major.
    pub fn labels(&self, side: Side) -> Vec<PixelLabel> {
        self.world.render_labels(&self.camera(side), true)
    }

    /// The third-person overview camera.
    pub fn overview_camera(&self) -> Camera {
        let c = self.world.config();
        Camera::look_at(
            Vec3::from_array(OVERVIEW_EYE),
            Vec3::from_array(OVERVIEW_TARGET),
            Vec3::Z,
            55.0,
            c.overview_width,
            c.overview_height,
        )
    }

    /// Renders the overview (robot, table, object) in colour.
    pub fn render_overview(&self, out: &mut RgbImage) {
        self.world.render_rgb(&self.overview_camera(), out);
    }

    /// Renders any camera in colour (the head included).
    pub fn render_rgb(&self, cam: &Camera, out: &mut RgbImage) {
        self.world.render_rgb(cam, out);
    }

    /// The head angles (tilt, pan_left, pan_right) that put `p` at the centre of both images, by
    /// damped Gauss-Newton on the robot's own kinematics, within the joint limits. `None` if no
    /// angles within the limits centre it to 1e-3 rad.
    pub fn fixation_angles(&self, p: Vec3) -> Option<[f32; 3]> {
        let w = self.world;
        let roles = w.roles();
        let limits = w.head_limits();
        let mut q = w.q().to_vec();
        // residual: sines of the horizontal and vertical angles of p off each optical axis
        let residual = |q: &[f32]| -> Option<[f64; 4]> {
            let mut r = [0.0f64; 4];
            for (k, side) in Side::BOTH.iter().enumerate() {
                let cam = w.camera_at(*side, q);
                let c = cam.pose.inverse_transform_point(p);
                if c.y <= 0.0 {
                    return None;
                }
                let n = c.length() as f64;
                r[2 * k] = c.x as f64 / n;
                r[2 * k + 1] = c.z as f64 / n;
            }
            Some(r)
        };
        // start looking straight at the point from the head
        let cam = w.camera_at(Side::Left, &q);
        let head = cam.pose.translation;
        let d = p - head;
        let start = [
            d.z.atan2((d.x * d.x + d.y * d.y).sqrt()),
            (-(d.x + 0.05)).atan2(d.y),
            (-(d.x - 0.05)).atan2(d.y),
        ];
        for i in 0..3 {
            q[roles.head_q[i]] = start[i].clamp(limits[i][0], limits[i][1]);
        }
        let mut lambda = 1e-3f64;
        let mut r = residual(&q)?;
        let norm = |r: &[f64; 4]| r.iter().map(|v| v * v).sum::<f64>();
        for _ in 0..60 {
            if norm(&r) < 1e-12 {
                break;
            }
            // numerical Jacobian, 4 x 3
            let mut jac = [[0.0f64; 3]; 4];
            let eps = 1e-3f32;
            for i in 0..3 {
                let mut qp = q.clone();
                let mut qm = q.clone();
                qp[roles.head_q[i]] += eps;
                qm[roles.head_q[i]] -= eps;
                let (rp, rm) = (residual(&qp)?, residual(&qm)?);
                for k in 0..4 {
                    jac[k][i] = (rp[k] - rm[k]) / (2.0 * eps as f64);
                }
            }
            // (J^T J + lambda Id) dx = -J^T r
            let mut a = [[0.0f64; 3]; 3];
            let mut b = [0.0f64; 3];
            for i in 0..3 {
                for j in 0..3 {
                    a[i][j] = (0..4).map(|k| jac[k][i] * jac[k][j]).sum();
                }
                a[i][i] += lambda;
                b[i] = -(0..4).map(|k| jac[k][i] * r[k]).sum::<f64>();
            }
            let dx = crate::math::solve3(a, b)?;
            let mut qn = q.clone();
            for i in 0..3 {
                let qi = roles.head_q[i];
                qn[qi] = (q[qi] as f64 + dx[i]).clamp(limits[i][0] as f64, limits[i][1] as f64) as f32;
            }
            match residual(&qn) {
                Some(rn) if norm(&rn) < norm(&r) => {
                    q = qn;
                    r = rn;
                    lambda = (lambda * 0.3).max(1e-9);
                }
                _ => {
                    lambda *= 10.0;
                    if lambda > 1e6 {
                        break;
                    }
                }
            }
        }
        if norm(&r).sqrt() > 1e-3 {
            return None;
        }
        Some(std::array::from_fn(|i| q[roles.head_q[i]]))
    }
}

/// A coarse map of where on the table the palm can be brought low (its pad centre between the
/// table top and `max_height` above it) in a collision-free configuration within the limits,
/// found by sampling arm configurations uniformly. Cells are `cell` metres wide over the table
/// top; `cells[iy * nx + ix]`. A lower bound of the true region (sampling can miss cells); the
/// exact ground truth of the reaching stage lives in the evaluation crate.
#[derive(Debug, Clone)]
pub struct PalmReachMap {
    pub cell: f32,
    pub nx: usize,
    pub ny: usize,
    pub cells: Vec<bool>,
}

impl PalmReachMap {
    /// Share of the table's cells that are reachable.
    pub fn fraction(&self) -> f64 {
        self.cells.iter().filter(|&&c| c).count() as f64 / self.cells.len() as f64
    }

    /// Share of the reachable cells with x < 0 (on the robot's left).
    pub fn left_share(&self) -> f64 {
        let (mut left, mut all) = (0usize, 0usize);
        for iy in 0..self.ny {
            for ix in 0..self.nx {
                if self.cells[iy * self.nx + ix] {
                    all += 1;
                    let x = crate::scene::TABLE_X[0] + (ix as f32 + 0.5) * self.cell;
                    left += (x < 0.0) as usize;
                }
            }
        }
        left as f64 / all.max(1) as f64
    }
}

impl Oracle<'_> {
    /// Samples `samples` arm configurations uniformly within the limits (no object on the table)
    /// and marks the cells under the palm where it is low and the arm collision-free.
    pub fn palm_reach_map(&self, samples: usize, max_height: f32, cell: f32, rng: &mut impl rand::Rng) -> PalmReachMap {
        use crate::scene::{TABLE_TOP_Z, TABLE_X, TABLE_Y};
        let nx = ((TABLE_X[1] - TABLE_X[0]) / cell).round() as usize;
        let ny = ((TABLE_Y[1] - TABLE_Y[0]) / cell).round() as usize;
        let mut cells = vec![false; nx * ny];
        let mut w = self.world.clone();
        w.place_object(None);
        let limits = w.arm_limits();
        for _ in 0..samples {
            let q: Vec<f32> = limits.iter().map(|&[lo, hi]| rng.random_range(lo..=hi)).collect();
            let out = w.reset_arm(&q);
            if out.blocked {
                continue;
            }
            let p = oracle(&w).palm_centre();
            if p.z < TABLE_TOP_Z || p.z > TABLE_TOP_Z + max_height {
                continue;
            }
            let ix = ((p.x - TABLE_X[0]) / cell).floor();
            let iy = ((p.y - TABLE_Y[0]) / cell).floor();
            if ix >= 0.0 && iy >= 0.0 && (ix as usize) < nx && (iy as usize) < ny {
                cells[iy as usize * nx + ix as usize] = true;
            }
        }
        PalmReachMap { cell, nx, ny, cells }
    }
}

/// Who a shape belongs to.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ShapeOwner {
    /// A robot link; `arm` when the arm carries it.
    Link { index: usize, name: String, arm: bool },
    /// The table top.
    Table,
    /// The object.
    Object,
}

/// A shape placed in the world, for brute-force checks in tests.
#[derive(Debug, Clone)]
pub struct WorldShape {
    pub owner: ShapeOwner,
    pub primitive: crate::shape::Primitive,
    /// World pose of the primitive.
    pub pose: Pose,
    /// The parry shape and its world pose.
    pub parry: parry3d::shape::SharedShape,
    pub parry_pose: Pose,
}

impl<'a> Oracle<'a> {
    /// The robot model.
    pub fn robot(&self) -> &'a crate::robot::Robot {
        self.world.robot()
    }

    /// The resolved roles.
    pub fn roles(&self) -> &'a crate::roles::Roles {
        self.world.roles()
    }

    /// Every shape of the world (robot links, table, object) with its world pose.
    pub fn world_shapes(&self) -> Vec<WorldShape> {
        let robot = self.world.robot();
        let arm = robot.subtree(robot.joints[self.world.roles().arm_first_joint].child);
        let mut out = Vec::new();
        for (li, link) in robot.links.iter().enumerate() {
            for s in &link.shapes {
                let pose = self.world.poses()[li] * s.pose_in_link;
                out.push(WorldShape {
                    owner: ShapeOwner::Link {
                        index: li,
                        name: link.name.clone(),
                        arm: arm.contains(&li),
                    },
                    primitive: s.primitive.clone(),
                    pose,
                    parry: s.parry.clone(),
                    parry_pose: pose * s.parry_offset,
                });
            }
        }
        let scene = self.world.scene();
        let mut add = |owner: ShapeOwner, s: &crate::shape::PlacedShape| {
            out.push(WorldShape {
                owner,
                primitive: s.primitive.clone(),
                pose: s.pose_in_link,
                parry: s.parry.clone(),
                parry_pose: s.pose_in_link * s.parry_offset,
            })
        };
        add(ShapeOwner::Table, &scene.table);
        if let Some(o) = scene.object_shape.as_ref() {
            add(ShapeOwner::Object, o);
        }
        out
    }
}

/// Forward kinematics of the palm alone, without contacts: for searches over arm configurations
/// (ground truth), where cloning a world per evaluation would dominate.
#[derive(Debug, Clone)]
pub struct PalmProbe {
    robot: std::sync::Arc<crate::robot::Robot>,
    arm_q: Vec<usize>,
    palm_link: usize,
    pad_in_link: Pose,
    q: Vec<f32>,
    poses: Vec<Pose>,
}

impl PalmProbe {
    /// The palm centre (as [`Oracle::palm_centre`]) for the arm at `q_arm` (not clamped).
    pub fn palm_centre(&mut self, q_arm: &[f32]) -> Vec3 {
        assert_eq!(q_arm.len(), self.arm_q.len(), "one angle per arm joint");
        for (&qi, &v) in self.arm_q.iter().zip(q_arm) {
            self.q[qi] = v;
        }
        self.robot.forward_kinematics(&self.q, &mut self.poses);
        (self.poses[self.palm_link] * self.pad_in_link).translation
    }

    /// The 3 x n Jacobian of the palm centre with respect to the n arm angles (one column per
    /// joint), by central differences, and the palm centre itself.
    pub fn palm_jacobian(&mut self, q_arm: &[f32]) -> (Vec3, Vec<Vec3>) {
        let p = self.palm_centre(q_arm);
        let eps = 1e-3;
        let mut jac = vec![Vec3::ZERO; q_arm.len()];
        for i in 0..q_arm.len() {
            let mut qp = q_arm.to_vec();
            let mut qm = q_arm.to_vec();
            qp[i] += eps;
            qm[i] -= eps;
            jac[i] = (self.palm_centre(&qp) - self.palm_centre(&qm)) / (2.0 * eps);
        }
        (p, jac)
    }
}

impl Oracle<'_> {
    /// A palm forward-kinematics probe with the rest of the robot as it is now.
    pub fn palm_probe(&self) -> PalmProbe {
        let l = self.world.roles().palm_links[0];
        let pad_in_link = self.world.robot().links[l]
            .shapes
            .first()
            .map(|s| s.centre_in_link())
            .unwrap_or(Pose::IDENTITY);
        PalmProbe {
            robot: self.world.robot_arc(),
            arm_q: self.world.roles().arm_q.clone(),
            palm_link: l,
            pad_in_link,
            q: self.world.q().to_vec(),
            poses: self.world.poses().to_vec(),
        }
    }
}
