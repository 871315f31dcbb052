//! Pinhole cameras rendered by casting one ray per pixel against the scene's primitives, with
//! Lambert shading, a textured table and a textured room.
//!
//! Speed: each shape's bounding sphere is projected to a screen rectangle once per frame (exact
//! tangent bounds), so a pixel only tests the few shapes whose rectangle covers it; the ray is
//! intersected analytically in the shape's frame.

use parry3d::math::Mat3;
use rayon::prelude::*;

use crate::config::SimConfig;
use crate::image::{GreyImage, RgbImage};
use crate::math::{Pose, Rot3, Vec3};
use crate::robot::Robot;
use crate::roles::Roles;
use crate::scene::{Scene, room_albedo, wood_albedo};
use crate::shape::{PlacedShape, Primitive};
use crate::world::Side;

/// Direction toward the light (unit), from above, in front and to the robot's left.
const LIGHT: Vec3 = Vec3::new(-0.3, -0.45, 0.84);
const AMBIENT: f32 = 0.35;
const DIFFUSE: f32 = 0.65;

/// A pinhole camera: pose in the world (looks along its +y, image up is +z), focal length in
/// pixels, image size. Pixel (i, j) has its centre at (i + 0.5, j + 0.5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    pub pose: Pose,
    pub focal_px: f32,
    pub width: usize,
    pub height: usize,
}

impl Camera {
    /// A camera at `eye` looking at `target`, with `up` roughly up.
    pub fn look_at(eye: Vec3, target: Vec3, up: Vec3, fov_deg: f32, width: usize, height: usize) -> Self {
        let forward = (target - eye).normalize();
        let right = forward.cross(up).normalize();
        let true_up = right.cross(forward);
        let rot = Rot3::from_mat3(&Mat3::from_cols(right, forward, true_up));
        Camera {
            pose: Pose::from_parts(eye, rot),
            focal_px: focal_from_fov(fov_deg, width),
            width,
            height,
        }
    }

    /// Projects a world point to continuous pixel coordinates (u right, v down), or `None` if it
    /// is behind the camera.
    pub fn project(&self, p: Vec3) -> Option<[f32; 2]> {
        let c = self.pose.inverse_transform_point(p);
        if c.y <= 1e-6 {
            return None;
        }
        Some([
            self.width as f32 / 2.0 + self.focal_px * c.x / c.y,
            self.height as f32 / 2.0 - self.focal_px * c.z / c.y,
        ])
    }

    /// The ray direction through pixel centre (i, j), in the camera frame (forward component 1).
    #[inline]
    pub fn pixel_dir(&self, i: usize, j: usize) -> Vec3 {
        Vec3::new(
            (i as f32 + 0.5 - self.width as f32 / 2.0) / self.focal_px,
            1.0,
            -(j as f32 + 0.5 - self.height as f32 / 2.0) / self.focal_px,
        )
    }
}

/// Focal length in pixels for a horizontal field of view.
pub fn focal_from_fov(fov_deg: f32, width: usize) -> f32 {
    (width as f32 / 2.0) / (fov_deg.to_radians() / 2.0).tan()
}

/// What a pixel sees.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PixelLabel {
    /// Nothing but the room.
    Background,
    /// The table top.
    Table,
    /// The object.
    Object,
    /// A robot link (index into the robot's links).
    Robot(usize),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Surface {
    Plain,
    Wood,
}

/// The fixed part of rendering: which shapes each camera draws.
#[derive(Debug, Clone)]
pub struct Renderer {
    camera_links: [usize; 2],
    /// Per link: hidden from the robot's own cameras (the head, which carries them).
    hidden_from_robot_cameras: Vec<bool>,
    focal_px: f32,
    width: usize,
    height: usize,
}

/// A shape prepared for one frame.
struct Item<'a> {
    primitive: &'a Primitive,
    albedo: [f32; 3],
    surface: Surface,
    label: PixelLabel,
    /// Camera-frame direction -> shape-local direction.
    cam_to_local: Mat3,
    /// Camera centre in the shape's local frame.
    origin_local: Vec3,
    rot_world: Rot3,
    rect: [usize; 4],
    /// Smallest forward depth of the bounding sphere: no hit of this shape is nearer.
    near: f32,
    /// For the table seen from above: its top face (z, x0, x1, y0, y1) in the world, tested
    /// first without a change of frame (the first hit whenever the ray crosses it).
    top_face: Option<[f32; 5]>,
    _shape: &'a PlacedShape,
}

impl Renderer {
    pub(crate) fn new(robot: &Robot, roles: &Roles, config: &SimConfig) -> Self {
        let head = robot.subtree(robot.joints[roles.head_tilt_joint].child);
        let hidden = (0..robot.links.len()).map(|l| head.contains(&l)).collect();
        Renderer {
            camera_links: roles.camera_links,
            hidden_from_robot_cameras: hidden,
            focal_px: focal_from_fov(config.fov_deg, config.image_width),
            width: config.image_width,
            height: config.image_height,
        }
    }

    /// The robot camera of `side` for link poses `poses`.
    pub(crate) fn robot_camera(&self, side: Side, poses: &[Pose]) -> Camera {
        Camera {
            pose: poses[self.camera_links[side.index()]],
            focal_px: self.focal_px,
            width: self.width,
            height: self.height,
        }
    }

    fn prepare<'a>(
        &self,
        cam: &Camera,
        robot: &'a Robot,
        poses: &[Pose],
        scene: &'a Scene,
        robot_camera: bool,
    ) -> Vec<Item<'a>> {
        let cam_rot = Mat3::from_quat(cam.pose.rotation);
        let mut items = Vec::with_capacity(32);
        let mut add = |shape: &'a PlacedShape, world: Pose, surface: Surface, label: PixelLabel| {
            let radius = shape.primitive.bounding_radius();
            let Some(mut rect) = screen_rect(cam, world.translation, radius) else {
                return;
            };
            // boxes, capsules and cylinders: the projected corners of their local bounding box
            // are tighter than the bounding sphere's when the box is wholly in front
            if let Some(tight) = box_rect(cam, &world, local_half_extents(&shape.primitive)) {
                rect = [
                    rect[0].max(tight[0]),
                    rect[1].min(tight[1]),
                    rect[2].max(tight[2]),
                    rect[3].min(tight[3]),
                ];
                if rect[0] > rect[1] || rect[2] > rect[3] {
                    return;
                }
            }
            let near = cam.pose.inverse_transform_point(world.translation).y - radius;
            let rot_inv = Mat3::from_quat(world.rotation.inverse());
            items.push(Item {
                primitive: &shape.primitive,
                albedo: shape.albedo,
                surface,
                label,
                cam_to_local: rot_inv * cam_rot,
                origin_local: rot_inv * (cam.pose.translation - world.translation),
                rot_world: world.rotation,
                rect,
                near,
                top_face: None,
                _shape: shape,
            });
        };
        add(&scene.table, scene.table.pose_in_link, Surface::Wood, PixelLabel::Table);
        if let Some(o) = scene.object_shape.as_ref() {
            add(o, o.pose_in_link, Surface::Plain, PixelLabel::Object);
        }
        for (li, link) in robot.links.iter().enumerate() {
            if robot_camera && self.hidden_from_robot_cameras[li] {
                continue;
            }
            for s in &link.visuals {
                add(s, poses[li] * s.pose_in_link, Surface::Plain, PixelLabel::Robot(li));
            }
        }
        if let Primitive::Cuboid { half } = &scene.table.primitive {
            let half = *half;
            let c = scene.table.pose_in_link.translation;
            let axis_aligned = scene.table.pose_in_link.rotation.abs_diff_eq(Rot3::IDENTITY, 1e-7);
            if axis_aligned && cam.pose.translation.z > c.z + half.z {
                for it in items.iter_mut().filter(|it| it.label == PixelLabel::Table) {
                    it.top_face = Some([c.z + half.z, c.x - half.x, c.x + half.x, c.y - half.y, c.y + half.y]);
                }
            }
        }
        // nearest first, so that a pixel can stop once the next shape cannot be nearer
        items.sort_by(|a, b| a.near.total_cmp(&b.near));
        items
    }

    /// Traces every pixel of `cam`, calling `write(pixel index, rgb, label)` row chunk by row chunk.
    fn trace<F>(
        &self,
        cam: &Camera,
        items: &[Item<'_>],
        row: usize,
        out_row: &mut [F],
        write: impl Fn(&mut F, [f32; 3], PixelLabel),
    ) where
        F: Send,
    {
        let cam_rot = cam.pose.rotation;
        let cands: Vec<usize> = (0..items.len())
            .filter(|&k| row >= items[k].rect[2] && row <= items[k].rect[3])
            .collect();
        let origin = cam.pose.translation;
        for (i, px) in out_row.iter_mut().enumerate() {
            let d_cam = cam.pixel_dir(i, row);
            let d_world = cam_rot * d_cam;
            let mut best_t = f32::INFINITY;
            let mut best: Option<(usize, Vec3)> = None;
            for &k in &cands {
                let it = &items[k];
                // t is the forward depth (the camera-frame direction has a forward component of 1)
                if it.near > best_t {
                    break;
                }
                if i < it.rect[0] || i > it.rect[1] {
                    continue;
                }
                if let Some([z, x0, x1, y0, y1]) = it.top_face
                    && d_world.z < 0.0
                {
                    let t = (z - origin.z) / d_world.z;
                    let (x, y) = (origin.x + t * d_world.x, origin.y + t * d_world.y);
                    if x >= x0 && x <= x1 && y >= y0 && y <= y1 {
                        if t < best_t {
                            best_t = t;
                            // the normal in the table's frame, which is the world's
                            best = Some((k, Vec3::Z));
                        }
                        continue;
                    }
                }
                let d_local = it.cam_to_local * d_cam;
                if let Some((t, nrm)) = it.primitive.ray_local(it.origin_local, d_local)
                    && t < best_t
                {
                    best_t = t;
                    best = Some((k, nrm));
                }
            }
            let (rgb, label) = match best {
                None => {
                    let a = room_albedo(cam.pose.translation, d_world);
                    let s = AMBIENT + DIFFUSE * 0.55;
                    ([a[0] * s, a[1] * s, a[2] * s], PixelLabel::Background)
                }
                Some((k, n_local)) => {
                    let it = &items[k];
                    let n_world = it.rot_world * n_local;
                    let albedo = match it.surface {
                        Surface::Plain => it.albedo,
                        Surface::Wood => wood_albedo(cam.pose.translation + d_world * best_t, it.albedo),
                    };
                    let s = AMBIENT + DIFFUSE * n_world.dot(LIGHT).max(0.0);
                    ([albedo[0] * s, albedo[1] * s, albedo[2] * s], it.label)
                }
            };
            write(px, rgb, label);
        }
    }

    /// Traces every row of `cam` into `out` (row-major, `width` values a row) in parallel.
    fn render_rows<T: Send>(
        &self,
        cam: &Camera,
        items: &[Item<'_>],
        out: &mut [T],
        write: impl Fn(&mut T, [f32; 3], PixelLabel) + Sync,
    ) {
        out.par_chunks_mut(cam.width)
            .enumerate()
            .for_each(|(j, row)| self.trace(cam, items, j, row, &write));
    }

    /// A robot camera's grey image (the links hidden from the robot's cameras left out), with
    /// its colour too when `colour`.
    pub(crate) fn render_grey(
        &self,
        cam: &Camera,
        poses: &[Pose],
        scene: &Scene,
        robot: &Robot,
        colour: bool,
        out: &mut GreyImage,
    ) {
        let items = self.prepare(cam, robot, poses, scene, true);
        out.resize(cam.width, cam.height);
        let luma = |rgb: [f32; 3]| {
            let g = 0.299 * rgb[0] + 0.587 * rgb[1] + 0.114 * rgb[2];
            (g.clamp(0.0, 1.0) * 255.0 + 0.5) as u8
        };
        if !colour {
            self.render_rows(cam, &items, &mut out.pixels, |px: &mut u8, rgb, _| *px = luma(rgb));
            return;
        }
        let mut both = vec![(0u8, [0u8; 3]); cam.width * cam.height];
        self.render_rows(cam, &items, &mut both, |px: &mut (u8, [u8; 3]), rgb, _| {
            *px = (luma(rgb), rgb.map(|v| (v.clamp(0.0, 1.0) * 255.0 + 0.5) as u8));
        });
        out.rgb.resize(3 * both.len(), 0);
        for ((g, dst), (luma, rgb)) in out.pixels.iter_mut().zip(out.rgb.chunks_exact_mut(3)).zip(&both) {
            *g = *luma;
            dst.copy_from_slice(rgb);
        }
    }

    pub(crate) fn render_rgb(
        &self,
        cam: &Camera,
        poses: &[Pose],
        scene: &Scene,
        robot: &Robot,
        robot_camera: bool,
        out: &mut RgbImage,
    ) {
        let items = self.prepare(cam, robot, poses, scene, robot_camera);
        out.resize(cam.width, cam.height);
        let mut rgb = vec![[0u8; 3]; cam.width * cam.height];
        self.render_rows(cam, &items, &mut rgb, |px: &mut [u8; 3], c, _| {
            *px = c.map(|v| (v.clamp(0.0, 1.0) * 255.0 + 0.5) as u8);
        });
        for (dst, src) in out.pixels.chunks_exact_mut(3).zip(&rgb) {
            dst.copy_from_slice(src);
        }
    }

    #[cfg_attr(not(feature = "oracle"), allow(dead_code))]
    pub(crate) fn render_labels(
        &self,
        cam: &Camera,
        poses: &[Pose],
        scene: &Scene,
        robot: &Robot,
        robot_camera: bool,
    ) -> Vec<PixelLabel> {
        let items = self.prepare(cam, robot, poses, scene, robot_camera);
        let mut labels = vec![PixelLabel::Background; cam.width * cam.height];
        self.render_rows(cam, &items, &mut labels, |px: &mut PixelLabel, _, l| *px = l);
        labels
    }
}

/// Half extents of a primitive's local axis-aligned bounding box.
fn local_half_extents(p: &Primitive) -> Vec3 {
    match *p {
        Primitive::Cuboid { half } => half,
        Primitive::Sphere { radius } => Vec3::splat(radius),
        Primitive::Capsule { half_length, radius } => Vec3::new(radius, radius, half_length + radius),
        Primitive::Cylinder { half_length, radius } => Vec3::new(radius, radius, half_length),
        Primitive::Mesh(ref m) => m.half_extents,
    }
}

/// The pixel rectangle covered by the projection of a posed box's 8 corners, when all of them are
/// in front of the camera (a conservative bound of anything inside the box); `None` otherwise.
fn box_rect(cam: &Camera, pose: &Pose, half: Vec3) -> Option<[usize; 4]> {
    let (w, h) = (cam.width as f32, cam.height as f32);
    let (mut u0, mut u1, mut v0, mut v1) = (f32::INFINITY, f32::NEG_INFINITY, f32::INFINITY, f32::NEG_INFINITY);
    for k in 0..8 {
        let corner = Vec3::new(
            if k & 1 == 0 { -half.x } else { half.x },
            if k & 2 == 0 { -half.y } else { half.y },
            if k & 4 == 0 { -half.z } else { half.z },
        );
        let c = cam.pose.inverse_transform_point(pose.transform_point(corner));
        if c.y <= 1e-3 {
            return None;
        }
        let u = w / 2.0 + cam.focal_px * c.x / c.y;
        let v = h / 2.0 - cam.focal_px * c.z / c.y;
        u0 = u0.min(u);
        u1 = u1.max(u);
        v0 = v0.min(v);
        v1 = v1.max(v);
    }
    let to_index = |lo: f32, hi: f32, n: f32| -> [usize; 2] {
        let k0 = (lo - 1.5).floor().clamp(0.0, n - 1.0);
        let k1 = (hi + 0.5).ceil().clamp(0.0, n - 1.0);
        [k0 as usize, k1 as usize]
    };
    let [i0, i1] = to_index(u0, u1, w);
    let [j0, j1] = to_index(v0, v1, h);
    Some([i0, i1, j0, j1])
}

/// The pixel rectangle [i0, i1, j0, j1] (inclusive) that a sphere can cover, from its exact
/// tangent planes; `None` when it is wholly behind the camera or off screen.
fn screen_rect(cam: &Camera, centre_world: Vec3, radius: f32) -> Option<[usize; 4]> {
    let c = cam.pose.inverse_transform_point(centre_world);
    let (w, h) = (cam.width, cam.height);
    let full = [0, w - 1, 0, h - 1];
    if c.y + radius <= 1e-4 {
        return None;
    }
    if c.y - radius <= 1e-3 {
        return Some(full);
    }
    // angular half-extent in the (x, y) and (z, y) planes
    let range = |lateral: f32| -> (f32, f32) {
        let d = (lateral * lateral + c.y * c.y).sqrt();
        let a = lateral.atan2(c.y);
        let b = (radius / d).clamp(-1.0, 1.0).asin();
        let lo = if a - b <= -std::f32::consts::FRAC_PI_2 + 1e-4 {
            f32::NEG_INFINITY
        } else {
            (a - b).tan()
        };
        let hi = if a + b >= std::f32::consts::FRAC_PI_2 - 1e-4 {
            f32::INFINITY
        } else {
            (a + b).tan()
        };
        (lo, hi)
    };
    let (x_lo, x_hi) = range(c.x);
    let (z_lo, z_hi) = range(c.z);
    let u_lo = w as f32 / 2.0 + cam.focal_px * x_lo;
    let u_hi = w as f32 / 2.0 + cam.focal_px * x_hi;
    let v_lo = h as f32 / 2.0 - cam.focal_px * z_hi;
    let v_hi = h as f32 / 2.0 - cam.focal_px * z_lo;
    let to_index = |lo: f32, hi: f32, n: usize| -> Option<(usize, usize)> {
        // pixel k's centre is k + 0.5; keep one pixel of slack for rounding
        let k0 = (lo - 1.5).floor();
        let k1 = (hi + 0.5).ceil();
        if k1 < 0.0 || k0 > (n - 1) as f32 {
            return None;
        }
        Some((k0.max(0.0) as usize, (k1.min((n - 1) as f32)) as usize))
    };
    let (i0, i1) = to_index(u_lo, u_hi, w)?;
    let (j0, j1) = to_index(v_lo, v_hi, h)?;
    Some([i0, i1, j0, j1])
}

#[allow(dead_code)]
fn _assert_send() {
    fn is_send<T: Send>() {}
    is_send::<Renderer>();
}
