//! The scene around the robot: the table, the room, and the objects placed at random on the table.

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::math::{Pose, Rot3, Vec3};
use crate::shape::{PlacedShape, Primitive};

/// Table top extent in x, metres (paper Fig. 5: x in [-0.8, 0.8]).
pub const TABLE_X: [f32; 2] = [-0.8, 0.8];
/// Table top extent in y, metres (paper Fig. 5: y in [0.4, 1.2]).
pub const TABLE_Y: [f32; 2] = [0.4, 1.2];
/// Height of the table top (the world's z = 0).
pub const TABLE_TOP_Z: f32 = 0.0;
/// Thickness of the table top.
pub const TABLE_THICKNESS: f32 = 0.04;
/// Height of the floor below the table top.
pub const FLOOR_Z: f32 = -0.75;
/// Position of the back wall along y.
pub const WALL_Y: f32 = 2.6;

/// Shapes of objects.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObjectShape {
    Box,
    Cylinder,
    Sphere,
}

/// Colours of objects (linear RGB albedos in [`Colour::albedo`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Colour {
    Red,
    Green,
    Blue,
    Yellow,
    Purple,
    Orange,
    White,
    Cyan,
}

impl Colour {
    /// Every colour.
    pub const ALL: [Colour; 8] = [
        Colour::Red,
        Colour::Green,
        Colour::Blue,
        Colour::Yellow,
        Colour::Purple,
        Colour::Orange,
        Colour::White,
        Colour::Cyan,
    ];

    /// Linear RGB albedo.
    pub fn albedo(self) -> [f32; 3] {
        match self {
            Colour::Red => [0.85, 0.12, 0.10],
            Colour::Green => [0.15, 0.75, 0.20],
            Colour::Blue => [0.12, 0.25, 0.90],
            Colour::Yellow => [0.95, 0.85, 0.15],
            Colour::Purple => [0.55, 0.15, 0.65],
            Colour::Orange => [0.95, 0.50, 0.10],
            Colour::White => [0.95, 0.95, 0.95],
            Colour::Cyan => [0.15, 0.80, 0.85],
        }
    }
}

impl ObjectShape {
    /// Every shape.
    pub const ALL: [ObjectShape; 3] = [ObjectShape::Box, ObjectShape::Cylinder, ObjectShape::Sphere];
}

/// A shape and a colour: what varies between objects.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct ObjectKind {
    pub shape: ObjectShape,
    pub colour: Colour,
}

/// Which objects to draw from: the training set, or the held-out combinations reserved for
/// testing generalisation (the fixation paper tested on new objects).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObjectSet {
    /// Every shape/colour combination except the held-out ones.
    Seen,
    /// Only the held-out combinations.
    Unseen,
}

/// The shape/colour combinations held out from training: each shape appears once, with dark,
/// mid and bright colours so that the grey images see new intensities too.
pub const HELD_OUT: [ObjectKind; 4] = [
    ObjectKind {
        shape: ObjectShape::Box,
        colour: Colour::Cyan,
    },
    ObjectKind {
        shape: ObjectShape::Cylinder,
        colour: Colour::Purple,
    },
    ObjectKind {
        shape: ObjectShape::Sphere,
        colour: Colour::Yellow,
    },
    ObjectKind {
        shape: ObjectShape::Box,
        colour: Colour::Orange,
    },
];

impl ObjectSet {
    /// The object kinds of this set, in a fixed order.
    pub fn kinds(self) -> Vec<ObjectKind> {
        let mut out = Vec::new();
        for shape in ObjectShape::ALL {
            for colour in Colour::ALL {
                let k = ObjectKind { shape, colour };
                if HELD_OUT.contains(&k) == (self == ObjectSet::Unseen) {
                    out.push(k);
                }
            }
        }
        out
    }
}

/// An object standing on the table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Object {
    /// Shape and colour.
    pub kind: ObjectKind,
    /// Half extents (box), or (radius, radius, half height) (cylinder), or (radius, radius, radius).
    pub size: [f32; 3],
    /// Position of the object's centre in the world, metres.
    pub position: [f32; 3],
    /// Rotation about the vertical axis, radians.
    pub yaw: f32,
}

impl Object {
    /// An object of `kind` and `size` standing on the table at (x, y).
    pub fn on_table(kind: ObjectKind, size: [f32; 3], x: f32, y: f32, yaw: f32) -> Self {
        Object {
            kind,
            size,
            position: [x, y, TABLE_TOP_Z + size[2]],
            yaw,
        }
    }

    /// Draws a random object of `set` at a uniformly random place on the table.
    pub fn random(set: ObjectSet, rng: &mut impl Rng) -> Self {
        let kinds = set.kinds();
        let kind = kinds[rng.random_range(0..kinds.len())];
        let size = Self::random_size(kind.shape, rng);
        // the centre stays on the table; the object may overhang its edge by less than its radius
        let x = rng.random_range(TABLE_X[0] + 0.02..TABLE_X[1] - 0.02);
        let y = rng.random_range(TABLE_Y[0] + 0.02..TABLE_Y[1] - 0.02);
        let yaw = rng.random_range(-std::f32::consts::PI..std::f32::consts::PI);
        Object::on_table(kind, size, x, y, yaw)
    }

    /// A random size for a shape: 6-10 cm across, 6-12 cm tall.
    pub fn random_size(shape: ObjectShape, rng: &mut impl Rng) -> [f32; 3] {
        match shape {
            ObjectShape::Box => [
                rng.random_range(0.03..0.05),
                rng.random_range(0.03..0.05),
                rng.random_range(0.03..0.05),
            ],
            ObjectShape::Cylinder => {
                let r = rng.random_range(0.03..0.045);
                [r, r, rng.random_range(0.03..0.06)]
            }
            ObjectShape::Sphere => {
                let r = rng.random_range(0.035..0.05);
                [r, r, r]
            }
        }
    }

    /// The object as a placed shape in world coordinates.
    pub fn shape(&self) -> PlacedShape {
        let primitive = match self.kind.shape {
            ObjectShape::Box => Primitive::Cuboid {
                half: Vec3::from_array(self.size),
            },
            ObjectShape::Cylinder => Primitive::Cylinder {
                half_length: self.size[2],
                radius: self.size[0],
            },
            ObjectShape::Sphere => Primitive::Sphere { radius: self.size[0] },
        };
        let pose = Pose::from_parts(Vec3::from_array(self.position), Rot3::from_rotation_z(self.yaw));
        PlacedShape::new(primitive, pose, self.kind.colour.albedo())
    }
}

/// Surface appearance of the static scene.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Surface {
    /// A plain albedo.
    Plain,
    /// The table top's wood-like stripes.
    Wood,
}

/// The static scene: the table and the object on it.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The table top as a placed box (world frame).
    pub table: PlacedShape,
    /// The object, if one is placed.
    pub object: Option<Object>,
    /// The object's shape, cached from `object`.
    pub(crate) object_shape: Option<PlacedShape>,
}

impl Default for Scene {
    fn default() -> Self {
        Self::new()
    }
}

impl Scene {
    /// The table without an object.
    pub fn new() -> Self {
        let half = Vec3::new(
            (TABLE_X[1] - TABLE_X[0]) / 2.0,
            (TABLE_Y[1] - TABLE_Y[0]) / 2.0,
            TABLE_THICKNESS / 2.0,
        );
        let centre = Vec3::new(
            (TABLE_X[0] + TABLE_X[1]) / 2.0,
            (TABLE_Y[0] + TABLE_Y[1]) / 2.0,
            TABLE_TOP_Z - TABLE_THICKNESS / 2.0,
        );
        Scene {
            table: PlacedShape::new(
                Primitive::Cuboid { half },
                Pose::from_translation(centre),
                [0.62, 0.45, 0.30],
            ),
            object: None,
            object_shape: None,
        }
    }

    /// Puts `object` on the table (replacing any other), or removes it with `None`.
    pub fn set_object(&mut self, object: Option<Object>) {
        self.object_shape = object.as_ref().map(Object::shape);
        self.object = object;
    }
}

/// Shade factor of the table top's wood-like stripes at (x, y): the analytic pattern.
fn wood_shade(x: f32, y: f32) -> f32 {
    0.88 + 0.10 * (38.0 * x + 2.5 * (9.0 * y).sin()).sin() * (0.6 + 0.4 * (5.0 * y).cos())
}

/// Texels per metre of the tabulated wood pattern (2.5 mm texels: finer than a 64 px camera sees).
const WOOD_TEXELS_PER_M: f32 = 400.0;
const WOOD_NX: usize = 660;
const WOOD_NY: usize = 340;

/// The wood pattern tabulated once over the table top (plus a margin), nearest-texel lookups:
/// the per-pixel sines were a tenth of the render time.
static WOOD: std::sync::LazyLock<Vec<f32>> = std::sync::LazyLock::new(|| {
    let mut t = vec![0.0; WOOD_NX * WOOD_NY];
    for j in 0..WOOD_NY {
        for i in 0..WOOD_NX {
            let x = TABLE_X[0] - 0.02 + (i as f32 + 0.5) / WOOD_TEXELS_PER_M;
            let y = TABLE_Y[0] - 0.02 + (j as f32 + 0.5) / WOOD_TEXELS_PER_M;
            t[j * WOOD_NX + i] = wood_shade(x, y);
        }
    }
    t
});

/// Albedo of the table top at world point `p`: wood-like stripes along x.
#[inline]
pub(crate) fn wood_albedo(p: Vec3, base: [f32; 3]) -> [f32; 3] {
    let i = ((p.x - TABLE_X[0] + 0.02) * WOOD_TEXELS_PER_M) as isize;
    let j = ((p.y - TABLE_Y[0] + 0.02) * WOOD_TEXELS_PER_M) as isize;
    let s = if i >= 0 && j >= 0 && (i as usize) < WOOD_NX && (j as usize) < WOOD_NY {
        WOOD[j as usize * WOOD_NX + i as usize]
    } else {
        wood_shade(p.x, p.y)
    };
    [base[0] * s, base[1] * s, base[2] * s]
}

/// Albedo of the room where a ray leaves the scene: a checkered floor, a striped back wall and
/// side walls, so that the background has texture.
pub(crate) fn room_albedo(origin: Vec3, dir: Vec3) -> [f32; 3] {
    // floor
    if dir.z < -1e-6 {
        let t = (FLOOR_Z - origin.z) / dir.z;
        let p = origin + dir * t;
        if p.y < WALL_Y {
            let c = (floor_i(p.x / 0.3) + floor_i(p.y / 0.3)) & 1;
            let v = if c == 0 { 0.33 } else { 0.39 };
            return [v, v * 0.97, v * 0.92];
        }
    }
    // back wall
    if dir.y > 1e-6 {
        let t = (WALL_Y - origin.y) / dir.y;
        let p = origin + dir * t;
        let stripe = (floor_i(p.x / 0.25) & 1) as f32;
        let band = if floor_i((p.z + 2.0) / 0.6) & 1 == 0 { 1.0 } else { 0.95 };
        let v = (0.57 + 0.05 * stripe) * band;
        return [v * 0.95, v, v * 1.05];
    }
    // behind the robot: a plain darker wall
    [0.35, 0.36, 0.40]
}

/// `x.floor() as i64` without the libm call (the room's textures call it per pixel).
#[inline]
fn floor_i(x: f32) -> i64 {
    let i = x as i64;
    if (i as f32) > x { i - 1 } else { i }
}
