//! Primitive shapes: the one description used for contacts (through `parry3d`) and for rendering
//! (analytic ray intersections, much faster per pixel than parry's support-map ray casts for
//! capsules and cylinders; `tests/render.rs` checks both agree).

use std::sync::Arc;

use parry3d::shape::{Ball, Capsule, Cuboid, Cylinder, SharedShape};

use crate::math::{Pose, Rot3, Vec3};
use crate::mesh::MeshShape;

/// A shape in its own local frame: a convex primitive, or a triangle mesh. Capsules and cylinders
/// lie along local z, as in URDF.
#[derive(Debug, Clone)]
pub enum Primitive {
    /// A box of the given half extents.
    Cuboid { half: Vec3 },
    /// A sphere.
    Sphere { radius: f32 },
    /// A capsule: a segment from `-half_length` to `half_length` on z, swept by `radius`.
    Capsule { half_length: f32, radius: f32 },
    /// A solid cylinder of height `2 * half_length` along z.
    Cylinder { half_length: f32, radius: f32 },
    /// A triangle mesh: the cameras see its triangles, contacts use its convex hull.
    Mesh(Arc<MeshShape>),
}

impl PartialEq for Primitive {
    fn eq(&self, other: &Self) -> bool {
        use Primitive::*;
        match (self, other) {
            (Cuboid { half: a }, Cuboid { half: b }) => a == b,
            (Sphere { radius: a }, Sphere { radius: b }) => a == b,
            (
                Capsule {
                    half_length: a,
                    radius: r,
                },
                Capsule {
                    half_length: b,
                    radius: s,
                },
            ) => a == b && r == s,
            (
                Cylinder {
                    half_length: a,
                    radius: r,
                },
                Cylinder {
                    half_length: b,
                    radius: s,
                },
            ) => a == b && r == s,
            (Mesh(a), Mesh(b)) => Arc::ptr_eq(a, b),
            _ => false,
        }
    }
}

impl Primitive {
    /// Radius of a sphere about the local origin that contains the shape.
    pub fn bounding_radius(&self) -> f32 {
        match *self {
            Primitive::Cuboid { half } => half.length(),
            Primitive::Sphere { radius } => radius,
            Primitive::Capsule { half_length, radius } => half_length + radius,
            Primitive::Cylinder { half_length, radius } => (half_length * half_length + radius * radius).sqrt(),
            Primitive::Mesh(ref m) => m.radius,
        }
    }

    /// The shape's centre in its own frame: the origin for a primitive, the bounding box's centre
    /// for a mesh.
    pub fn local_centre(&self) -> Vec3 {
        match *self {
            Primitive::Mesh(ref m) => m.centre,
            _ => Vec3::ZERO,
        }
    }

    /// The `parry3d` shape and the offset from this primitive's frame to parry's frame
    /// (parry's cylinders lie along y, this crate's along z).
    pub fn to_parry(&self) -> (SharedShape, Pose) {
        match *self {
            Primitive::Cuboid { half } => (SharedShape::new(Cuboid::new(half)), Pose::IDENTITY),
            Primitive::Sphere { radius } => (SharedShape::new(Ball::new(radius)), Pose::IDENTITY),
            Primitive::Capsule { half_length, radius } => {
                (SharedShape::new(Capsule::new_z(half_length, radius)), Pose::IDENTITY)
            }
            Primitive::Cylinder { half_length, radius } => (
                SharedShape::new(Cylinder::new(half_length, radius)),
                // Rx(+90 deg) maps parry's y axis onto this crate's z axis.
                Pose::from_rotation(Rot3::from_rotation_x(std::f32::consts::FRAC_PI_2)),
            ),
            Primitive::Mesh(ref m) => (m.hull.clone(), Pose::IDENTITY),
        }
    }

    /// First intersection of the ray `origin + t * dir` (local frame, `t > 0`) with the surface,
    /// as `(t, outward normal in the local frame)`. `dir` need not be unit length.
    #[inline]
    pub fn ray_local(&self, origin: Vec3, dir: Vec3) -> Option<(f32, Vec3)> {
        match *self {
            Primitive::Cuboid { half } => ray_box(origin, dir, half),
            Primitive::Sphere { radius } => ray_sphere(origin, dir, Vec3::ZERO, radius),
            Primitive::Capsule { half_length, radius } => ray_capsule(origin, dir, half_length, radius),
            Primitive::Cylinder { half_length, radius } => ray_cylinder(origin, dir, half_length, radius),
            Primitive::Mesh(ref m) => m.ray_local(origin, dir),
        }
    }
}

/// Slab test against an axis-aligned box centred at the origin.
#[inline]
fn ray_box(o: Vec3, d: Vec3, half: Vec3) -> Option<(f32, Vec3)> {
    let inv = Vec3::ONE / d;
    let t1 = (-half - o) * inv;
    let t2 = (half - o) * inv;
    let tmin = t1.min(t2);
    let tmax = t1.max(t2);
    let t_near = tmin.max_element();
    let t_far = tmax.min_element();
    if t_far < t_near.max(0.0) || t_near <= 0.0 {
        return None;
    }
    // the axis of the entering slab gives the normal
    let normal = if t_near == tmin.x {
        Vec3::new(-d.x.signum(), 0.0, 0.0)
    } else if t_near == tmin.y {
        Vec3::new(0.0, -d.y.signum(), 0.0)
    } else {
        Vec3::new(0.0, 0.0, -d.z.signum())
    };
    Some((t_near, normal))
}

#[inline]
fn ray_sphere(o: Vec3, d: Vec3, c: Vec3, r: f32) -> Option<(f32, Vec3)> {
    let oc = o - c;
    let a = d.dot(d);
    let b = oc.dot(d);
    let cc = oc.dot(oc) - r * r;
    let disc = b * b - a * cc;
    if disc < 0.0 {
        return None;
    }
    let t = (-b - disc.sqrt()) / a;
    if t <= 0.0 {
        return None;
    }
    Some((t, (oc + d * t) / r))
}

#[inline]
fn ray_capsule(o: Vec3, d: Vec3, hl: f32, r: f32) -> Option<(f32, Vec3)> {
    // infinite cylinder about z, kept where |z| <= hl; otherwise the end spheres
    let a = d.x * d.x + d.y * d.y;
    let mut best: Option<(f32, Vec3)> = None;
    if a > 1e-12 {
        let b = o.x * d.x + o.y * d.y;
        let c = o.x * o.x + o.y * o.y - r * r;
        let disc = b * b - a * c;
        if disc >= 0.0 {
            let t = (-b - disc.sqrt()) / a;
            if t > 0.0 {
                let p = o + d * t;
                if p.z.abs() <= hl {
                    return Some((t, Vec3::new(p.x / r, p.y / r, 0.0)));
                }
            }
        }
    }
    for zc in [-hl, hl] {
        if let Some(hit) = ray_sphere(o, d, Vec3::new(0.0, 0.0, zc), r)
            && best.is_none_or(|b| hit.0 < b.0)
        {
            best = Some(hit);
        }
    }
    best
}

#[inline]
fn ray_cylinder(o: Vec3, d: Vec3, hl: f32, r: f32) -> Option<(f32, Vec3)> {
    let mut best: Option<(f32, Vec3)> = None;
    let a = d.x * d.x + d.y * d.y;
    if a > 1e-12 {
        let b = o.x * d.x + o.y * d.y;
        let c = o.x * o.x + o.y * o.y - r * r;
        let disc = b * b - a * c;
        if disc >= 0.0 {
            let t = (-b - disc.sqrt()) / a;
            if t > 0.0 {
                let p = o + d * t;
                if p.z.abs() <= hl {
                    best = Some((t, Vec3::new(p.x / r, p.y / r, 0.0)));
                }
            }
        }
    }
    if d.z.abs() > 1e-12 {
        for (zc, nz) in [(hl, 1.0), (-hl, -1.0)] {
            let t = (zc - o.z) / d.z;
            if t > 0.0 && best.is_none_or(|b| t < b.0) {
                let p = o + d * t;
                // a cap is hit from outside only when the ray travels against its normal
                if p.x * p.x + p.y * p.y <= r * r && d.z * nz < 0.0 {
                    best = Some((t, Vec3::new(0.0, 0.0, nz)));
                }
            }
        }
    }
    best
}

/// A primitive placed in a link (or in the world), with its surface colour.
#[derive(Debug, Clone)]
pub struct PlacedShape {
    /// The primitive.
    pub primitive: Primitive,
    /// Pose of the primitive in its link's frame.
    pub pose_in_link: Pose,
    /// Linear RGB albedo in [0, 1].
    pub albedo: [f32; 3],
    /// The parry shape for contact queries.
    pub parry: SharedShape,
    /// Offset from the primitive's frame to the parry shape's frame.
    pub parry_offset: Pose,
}

impl PlacedShape {
    /// The pose of the shape's centre ([`Primitive::local_centre`]) in its link's frame:
    /// `pose_in_link` itself for a primitive.
    pub fn centre_in_link(&self) -> Pose {
        match self.primitive {
            Primitive::Mesh(ref m) => self.pose_in_link * Pose::from_translation(m.centre),
            _ => self.pose_in_link,
        }
    }

    /// Places `primitive` at `pose_in_link`.
    pub fn new(primitive: Primitive, pose_in_link: Pose, albedo: [f32; 3]) -> Self {
        let (parry, parry_offset) = primitive.to_parry();
        PlacedShape {
            primitive,
            pose_in_link,
            albedo,
            parry,
            parry_offset,
        }
    }
}
