//! The robot model read from URDF: a `Vec` of links with parent joints and a pure forward
//! kinematics function. Revolute, prismatic and fixed joints are supported.

use std::collections::HashMap;
use std::path::Path;

use crate::body::MeshFiles;
use crate::error::SimError;
use crate::math::{Pose, Rot3, Vec3, pose_from_xyz_rpy};
use crate::shape::{PlacedShape, Primitive};

/// One rigid link: its name, the joint that carries it, its shapes.
#[derive(Debug, Clone)]
pub struct Link {
    /// URDF link name.
    pub name: String,
    /// Index into [`Robot::joints`] of the joint whose child this link is (`None` for the root).
    pub parent_joint: Option<usize>,
    /// Collision shapes in the link frame: contacts and touch.
    pub shapes: Vec<PlacedShape>,
    /// What the cameras draw, in the link frame: the URDF's visual shapes, each in its own
    /// material's colour, or the collision shapes for a link without visuals.
    pub visuals: Vec<PlacedShape>,
}

/// The kind of a joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Rigid.
    Fixed,
    /// Rotation about `axis`, within limits (radians).
    Revolute,
    /// Translation along `axis`, within limits (metres): a sliding finger.
    Prismatic,
}

/// One joint of the tree.
#[derive(Debug, Clone)]
pub struct Joint {
    /// URDF joint name.
    pub name: String,
    /// Fixed or revolute.
    pub kind: JointKind,
    /// Index of the parent link.
    pub parent: usize,
    /// Index of the child link.
    pub child: usize,
    /// Pose of the joint frame in the parent link frame (URDF `origin`).
    pub origin: Pose,
    /// Unit rotation axis in the joint frame.
    pub axis: Vec3,
    /// Lower limit, radians.
    pub lower: f32,
    /// Upper limit, radians.
    pub upper: f32,
    /// Index of this joint's angle in the configuration vector (revolute joints only).
    pub q_index: Option<usize>,
    /// A URDF `<mimic>`: this joint's value is `multiplier * q[source] + offset`, where `source`
    /// is the followed joint's configuration index (its own entry of the configuration vector
    /// is then ignored).
    pub mimic: Option<Mimic>,
}

/// A joint that follows another (URDF `<mimic joint multiplier offset>`): a gripper's second
/// finger, say.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mimic {
    /// Configuration index of the followed joint.
    pub source: usize,
    pub multiplier: f32,
    pub offset: f32,
}

/// A kinematic tree read from URDF.
#[derive(Debug, Clone)]
pub struct Robot {
    /// The robot's URDF name.
    pub name: String,
    /// All links; index 0 is the root.
    pub links: Vec<Link>,
    /// All joints, in an order where a joint's parent link is placed before it (topological).
    pub joints: Vec<Joint>,
    /// Number of revolute joints, the length of a configuration vector.
    pub dof: usize,
    link_index: HashMap<String, usize>,
    joint_index: HashMap<String, usize>,
}

impl Robot {
    /// Makes the collision meshes of the links `links` collide as convex decompositions
    /// ([`crate::mesh::MeshShape::decomposed`]); other shapes are left as they are.
    pub fn decompose_meshes(&mut self, links: &[usize]) {
        for &l in links {
            for s in &mut self.links[l].shapes {
                if let Primitive::Mesh(m) = &s.primitive {
                    *s = PlacedShape::new(Primitive::Mesh(m.decomposed()), s.pose_in_link, s.albedo);
                }
            }
        }
    }

    /// Reads a URDF file.
    pub fn from_urdf_file(path: &Path) -> Result<Self, SimError> {
        let text = std::fs::read_to_string(path).map_err(|e| SimError::io(path, e))?;
        Self::from_urdf_str(&text, &path.display().to_string())
    }

    /// Parses URDF text; `file` names it in errors. Its collision meshes, if any, cannot be read
    /// from text alone: [`Robot::from_urdf_with_meshes`] (or a robot folder, `RobotFiles`).
    pub fn from_urdf_str(text: &str, file: &str) -> Result<Self, SimError> {
        Self::from_urdf_with_meshes(text, file, &MeshFiles::new())
    }

    /// Parses URDF text with the bytes of the collision meshes it names (`meshes`, by the
    /// filename the URDF gives); `file` names it in errors.
    pub fn from_urdf_with_meshes(text: &str, file: &str, meshes: &MeshFiles) -> Result<Self, SimError> {
        if crate::mount::has_mount(text) {
            return Err(SimError::UrdfInvalid {
                file: file.to_string(),
                item: "<mount>".into(),
                message: "a mounted URDF is found beside the body's: read the body from its file or folder \
                          (`--robot FOLDER`)"
                    .into(),
            });
        }
        let urdf = urdf_rs::read_from_string(text).map_err(|e| SimError::UrdfParse {
            file: file.to_string(),
            message: e.to_string(),
        })?;
        let invalid = |item: String, message: String| SimError::UrdfInvalid {
            file: file.to_string(),
            item,
            message,
        };
        if urdf.links.is_empty() {
            return Err(invalid("robot".into(), "has no links".into()));
        }
        for m in &urdf.materials {
            if let Some(c) = &m.color {
                finite(&c.rgba.0, "color rgba").map_err(|e| invalid(format!("material `{}`", m.name), e))?;
            }
        }
        let materials: HashMap<&str, [f32; 3]> = urdf
            .materials
            .iter()
            .filter_map(|m| {
                m.color
                    .as_ref()
                    .map(|c| (m.name.as_str(), [c.rgba[0] as f32, c.rgba[1] as f32, c.rgba[2] as f32]))
            })
            .collect();

        let mut link_index = HashMap::new();
        // a mesh file named twice at one scale and use (two links' visuals, say) is read once; a
        // visual and a collision use are read apart, since only the latter must enclose a volume
        let mut mesh_cache: HashMap<(String, [u32; 3], bool), std::sync::Arc<crate::mesh::MeshShape>> = HashMap::new();
        let mut links = Vec::with_capacity(urdf.links.len());
        for l in &urdf.links {
            if link_index.insert(l.name.clone(), links.len()).is_some() {
                return Err(invalid(format!("link `{}`", l.name), "is defined twice".into()));
            }
            check_inertial(&l.inertial).map_err(|e| invalid(format!("link `{}` inertial", l.name), e))?;
            let material_colour = |m: Option<&urdf_rs::Material>| {
                m.and_then(|m| {
                    m.color
                        .as_ref()
                        .map(|c| [c.rgba[0] as f32, c.rgba[1] as f32, c.rgba[2] as f32])
                        .or_else(|| materials.get(m.name.as_str()).copied())
                })
            };
            // a link's collision shapes take the colour of its first visual (what the cameras
            // draw of a link that has no visual), each visual its own
            let albedo = material_colour(l.visual.first().and_then(|v| v.material.as_ref())).unwrap_or([0.7, 0.7, 0.7]);
            let mut shape_of = |geometry: &urdf_rs::Geometry, item: &dyn Fn() -> String, contacts: bool| {
                if let Some(p) = primitive_of(geometry).map_err(|e| invalid(item(), e))? {
                    return Ok(p);
                }
                let urdf_rs::Geometry::Mesh { filename, scale } = geometry else {
                    unreachable!("primitive_of gives None for meshes only")
                };
                let Some(mesh) = meshes.get(filename) else {
                    return Err(invalid(
                        item(),
                        format!(
                            "mesh `{filename}` was not read: a URDF with meshes is read from its file or \
                             folder (`--robot FOLDER`), where its mesh paths resolve"
                        ),
                    ));
                };
                let scale = scale.map_or([1.0; 3], |s| [s[0] as f32, s[1] as f32, s[2] as f32]);
                let key = (filename.clone(), scale.map(f32::to_bits), contacts);
                if let Some(shape) = mesh_cache.get(&key) {
                    return Ok(Primitive::Mesh(std::sync::Arc::clone(shape)));
                }
                let shape = crate::mesh::MeshShape::from_bytes(&mesh.bytes, &mesh.path, scale, contacts)
                    .map_err(|e| invalid(item(), format!("mesh `{filename}` ({}) {e}", mesh.path.display())))?;
                mesh_cache.insert(key, std::sync::Arc::clone(&shape));
                Ok(Primitive::Mesh(shape))
            };
            let mut shapes = Vec::new();
            for (k, c) in l.collision.iter().enumerate() {
                let item = || format!("link `{}` collision #{k}", l.name);
                check_pose(&c.origin).map_err(|e| invalid(item(), e))?;
                let primitive = shape_of(&c.geometry, &item, true)?;
                let pose = pose_from_xyz_rpy(c.origin.xyz.0, c.origin.rpy.0);
                shapes.push(PlacedShape::new(primitive, pose, albedo));
            }
            let mut visuals = Vec::new();
            for (k, v) in l.visual.iter().enumerate() {
                let item = || format!("link `{}` visual #{k}", l.name);
                check_pose(&v.origin).map_err(|e| invalid(item(), e))?;
                if let Some(c) = v.material.as_ref().and_then(|m| m.color.as_ref()) {
                    finite(&c.rgba.0, "material color rgba").map_err(|e| invalid(item(), e))?;
                }
                let primitive = shape_of(&v.geometry, &item, false)?;
                let pose = pose_from_xyz_rpy(v.origin.xyz.0, v.origin.rpy.0);
                let colour = material_colour(v.material.as_ref()).unwrap_or(albedo);
                visuals.push(PlacedShape::new(primitive, pose, colour));
            }
            if visuals.is_empty() {
                visuals = shapes.clone();
            }
            links.push(Link {
                name: l.name.clone(),
                parent_joint: None,
                shapes,
                visuals,
            });
        }

        // joints, then a topological order from the root
        let mut raw = Vec::with_capacity(urdf.joints.len());
        // (raw joint, followed joint's name, multiplier, offset)
        let mut mimics: Vec<(usize, String, f32, f32)> = Vec::new();
        let mut joint_index_raw = HashMap::new();
        for j in &urdf.joints {
            let item = format!("joint `{}`", j.name);
            let parent = *link_index
                .get(&j.parent.link)
                .ok_or_else(|| invalid(item.clone(), format!("parent link `{}` does not exist", j.parent.link)))?;
            let child = *link_index
                .get(&j.child.link)
                .ok_or_else(|| invalid(item.clone(), format!("child link `{}` does not exist", j.child.link)))?;
            if links[child].parent_joint.is_some() {
                return Err(invalid(item, format!("link `{}` has two parent joints", j.child.link)));
            }
            let kind = match j.joint_type {
                urdf_rs::JointType::Fixed => JointKind::Fixed,
                urdf_rs::JointType::Revolute => JointKind::Revolute,
                urdf_rs::JointType::Prismatic => JointKind::Prismatic,
                ref other => {
                    return Err(invalid(
                        item,
                        format!("type {other:?} is not supported (revolute, prismatic or fixed)"),
                    ));
                }
            };
            check_joint_numbers(j, kind).map_err(|e| invalid(item.clone(), e))?;
            let axis = Vec3::new(j.axis.xyz[0] as f32, j.axis.xyz[1] as f32, j.axis.xyz[2] as f32);
            let (lower, upper) = (j.limit.lower as f32, j.limit.upper as f32);
            if kind != JointKind::Fixed {
                if axis.length() <= 1e-6 {
                    let [x, y, z] = j.axis.xyz.0;
                    let moves = if kind == JointKind::Revolute {
                        "a revolute joint turns about"
                    } else {
                        "a prismatic joint slides along"
                    };
                    return Err(invalid(
                        item,
                        format!(
                            "axis xyz=\"{x} {y} {z}\" has (nearly) zero length; {moves} a non-zero axis, e.g. \
                             xyz=\"0 0 1\""
                        ),
                    ));
                }
                if lower > upper {
                    let (l, u) = (j.limit.lower, j.limit.upper);
                    return Err(invalid(
                        item,
                        format!(
                            "limit lower = {l} is above upper = {u}; lower must not exceed upper, \
                             e.g. lower=\"{u}\" upper=\"{l}\""
                        ),
                    ));
                }
            }
            if joint_index_raw.insert(j.name.clone(), raw.len()).is_some() {
                return Err(invalid(item, "is defined twice".into()));
            }
            links[child].parent_joint = Some(raw.len());
            if let Some(m) = &j.mimic {
                let (mult, off) = (m.multiplier.unwrap_or(1.0), m.offset.unwrap_or(0.0));
                if !(mult.is_finite() && off.is_finite()) || kind == JointKind::Fixed {
                    return Err(invalid(
                        item,
                        "mimic needs finite multiplier and offset, on a revolute or prismatic joint".into(),
                    ));
                }
                mimics.push((raw.len(), m.joint.clone(), mult as f32, off as f32));
            }
            raw.push(Joint {
                name: j.name.clone(),
                kind,
                parent,
                child,
                origin: pose_from_xyz_rpy(j.origin.xyz.0, j.origin.rpy.0),
                axis: axis.normalize_or_zero(),
                lower,
                upper,
                q_index: None,
                mimic: None,
            });
        }
        let roots: Vec<usize> = (0..links.len()).filter(|&i| links[i].parent_joint.is_none()).collect();
        if roots.len() != 1 {
            let names: Vec<&str> = roots.iter().map(|&i| links[i].name.as_str()).collect();
            return Err(invalid(
                "robot".into(),
                format!("must have exactly one root link, found {names:?}"),
            ));
        }
        // order joints breadth-first from the root; renumber links so that the root is 0
        let root = roots[0];
        let mut order_links = vec![root];
        let mut order_joints = Vec::with_capacity(raw.len());
        let mut k = 0;
        while k < order_links.len() {
            let l = order_links[k];
            for (ji, j) in raw.iter().enumerate() {
                if j.parent == l {
                    order_joints.push(ji);
                    order_links.push(j.child);
                }
            }
            k += 1;
        }
        if order_links.len() != links.len() {
            return Err(invalid(
                "robot".into(),
                "the joints do not form a tree (a cycle or a detached link)".into(),
            ));
        }
        let mut new_of_old = vec![0usize; links.len()];
        for (new, &old) in order_links.iter().enumerate() {
            new_of_old[old] = new;
        }
        let mut joints = Vec::with_capacity(raw.len());
        let mut dof = 0;
        for &ji in &order_joints {
            let mut j = raw[ji].clone();
            j.parent = new_of_old[j.parent];
            j.child = new_of_old[j.child];
            if j.kind != JointKind::Fixed {
                j.q_index = Some(dof);
                dof += 1;
            }
            joints.push(j);
        }
        let followers: Vec<&str> = mimics.iter().map(|m| raw[m.0].name.as_str()).collect();
        for &(raw_j, ref source, multiplier, offset) in &mimics {
            let item = format!("joint `{}` mimic", raw[raw_j].name);
            let new_j = order_joints
                .iter()
                .position(|&o| o == raw_j)
                .expect("every joint is ordered");
            let src = joints.iter().find(|j| &j.name == source).ok_or_else(|| {
                invalid(
                    item.clone(),
                    format!("follows joint `{source}`, which the URDF does not have"),
                )
            })?;
            let Some(src_q) = src.q_index.filter(|_| src.kind != JointKind::Fixed) else {
                return Err(invalid(item, format!("follows joint `{source}`, which does not move")));
            };
            if followers.contains(&source.as_str()) {
                return Err(invalid(
                    item,
                    format!("follows joint `{source}`, which follows another itself"),
                ));
            }
            joints[new_j].mimic = Some(Mimic {
                source: src_q,
                multiplier,
                offset,
            });
        }
        let mut new_links: Vec<Link> = order_links.iter().map(|&old| links[old].clone()).collect();
        for (ji, j) in joints.iter().enumerate() {
            new_links[j.child].parent_joint = Some(ji);
        }
        new_links[0].parent_joint = None;
        let link_index = new_links.iter().enumerate().map(|(i, l)| (l.name.clone(), i)).collect();
        let joint_index = joints.iter().enumerate().map(|(i, j)| (j.name.clone(), i)).collect();
        Ok(Robot {
            name: urdf.name,
            links: new_links,
            joints,
            dof,
            link_index,
            joint_index,
        })
    }

    /// Index of a link by name.
    pub fn link(&self, name: &str) -> Option<usize> {
        self.link_index.get(name).copied()
    }

    /// Index of a joint by name.
    pub fn joint(&self, name: &str) -> Option<usize> {
        self.joint_index.get(name).copied()
    }

    /// Pure forward kinematics: the world pose of every link for configuration `q`
    /// (one angle per revolute joint, in `q_index` order). `out` must hold `links.len()` poses.
    pub fn forward_kinematics(&self, q: &[f32], out: &mut [Pose]) {
        debug_assert_eq!(q.len(), self.dof);
        debug_assert_eq!(out.len(), self.links.len());
        out[0] = Pose::IDENTITY;
        for j in &self.joints {
            let mut pose = out[j.parent] * j.origin;
            if let Some(qi) = j.q_index {
                let v = match j.mimic {
                    Some(m) => m.multiplier * q[m.source] + m.offset,
                    None => q[qi],
                };
                if j.kind == JointKind::Revolute {
                    pose.rotation *= Rot3::from_axis_angle(j.axis, v);
                } else {
                    pose.translation += pose.rotation * (j.axis * v);
                }
            }
            out[j.child] = pose;
        }
    }

    /// Whether `link` is `ancestor` or lies in the subtree `ancestor` carries.
    pub fn carries(&self, ancestor: usize, link: usize) -> bool {
        let mut l = link;
        // the parent chain of a tree ends at the root; the bound only guards against a bad index
        for _ in 0..=self.links.len() {
            if l == ancestor {
                return true;
            }
            match self.links.get(l).and_then(|x| x.parent_joint) {
                Some(j) => l = self.joints[j].parent,
                None => return false,
            }
        }
        false
    }

    /// Number of joints between `link` and the root.
    pub fn depth(&self, link: usize) -> usize {
        let mut l = link;
        let mut d = 0;
        while let Some(j) = self.links.get(l).and_then(|x| x.parent_joint) {
            if d > self.links.len() {
                break;
            }
            l = self.joints[j].parent;
            d += 1;
        }
        d
    }

    /// The links downstream of (and including) `link`, the subtree it carries.
    pub fn subtree(&self, link: usize) -> Vec<usize> {
        let mut out = vec![link];
        let mut k = 0;
        while k < out.len() {
            let l = out[k];
            for j in &self.joints {
                if j.parent == l {
                    out.push(j.child);
                }
            }
            k += 1;
        }
        out
    }

    /// The configuration with every joint at the middle of its range, clamped to include 0 when
    /// 0 is inside the limits.
    pub fn zero_configuration(&self) -> Vec<f32> {
        let mut q = vec![0.0; self.dof];
        for j in &self.joints {
            if let Some(qi) = j.q_index {
                q[qi] = 0.0f32.clamp(j.lower, j.upper);
            }
        }
        q
    }
}

/// The sentence every refused number ends with.
const FINITE: &str = "every number must be finite";

/// Why `v` cannot be used as a number, or `None` when it is finite, also as the `f32` the
/// simulator computes with.
fn not_finite(v: f64) -> Option<String> {
    if v.is_nan() {
        Some("is NaN".into())
    } else if v.is_infinite() {
        Some(format!("is {v}"))
    } else if !(v as f32).is_finite() {
        Some(format!("is {v}, beyond the simulator's 32-bit range"))
    } else {
        None
    }
}

/// Refuses a non-finite value among `values`, named `what[i]` (or `what` alone for one value).
fn finite(values: &[f64], what: &str) -> Result<(), String> {
    for (i, &v) in values.iter().enumerate() {
        if let Some(problem) = not_finite(v) {
            return Err(if values.len() == 1 {
                format!("{what} {problem}; {FINITE}")
            } else {
                format!("{what}[{i}] {problem}; {FINITE}")
            });
        }
    }
    Ok(())
}

/// Refuses a NaN among `values` (infinity is allowed: URDF 1.2 writes an omitted limit as one).
fn not_nan(values: &[(f64, &str)]) -> Result<(), String> {
    match values.iter().find(|(v, _)| v.is_nan()) {
        Some((_, what)) => Err(format!("{what} is NaN; {FINITE}")),
        None => Ok(()),
    }
}

/// An `<origin>` must have finite `xyz` and `rpy`.
fn check_pose(p: &urdf_rs::Pose) -> Result<(), String> {
    finite(&p.xyz.0, "origin xyz")?;
    finite(&p.rpy.0, "origin rpy")
}

/// The simulator is kinematic and does not use the inertial values; they must be finite all the
/// same, as a NaN there means a broken file.
fn check_inertial(i: &urdf_rs::Inertial) -> Result<(), String> {
    check_pose(&i.origin)?;
    finite(&[i.mass.value], "mass value")?;
    let t = &i.inertia;
    for (v, what) in [
        (t.ixx, "inertia ixx"),
        (t.ixy, "inertia ixy"),
        (t.ixz, "inertia ixz"),
        (t.iyy, "inertia iyy"),
        (t.iyz, "inertia iyz"),
        (t.izz, "inertia izz"),
    ] {
        finite(&[v], what)?;
    }
    Ok(())
}

/// The numbers of a joint: a finite origin and axis; finite limits for a revolute joint (a fixed
/// joint has no use for them, and URDF 1.2 writes omitted ones as infinite), never NaN.
fn check_joint_numbers(j: &urdf_rs::Joint, kind: JointKind) -> Result<(), String> {
    check_pose(&j.origin)?;
    finite(&j.axis.xyz.0, "axis xyz")?;
    let l = &j.limit;
    if kind != JointKind::Fixed {
        for (v, what) in [(l.lower, "limit lower"), (l.upper, "limit upper")] {
            if let Some(problem) = not_finite(v) {
                return Err(if kind == JointKind::Revolute {
                    format!(
                        "{what} {problem}; a revolute joint needs finite limits in radians, e.g. \
                         lower=\"-1.57\" upper=\"1.57\""
                    )
                } else {
                    format!(
                        "{what} {problem}; a prismatic joint needs finite limits in metres, e.g. \
                         lower=\"0\" upper=\"0.04\""
                    )
                });
            }
        }
    }
    not_nan(&[
        (l.lower, "limit lower"),
        (l.upper, "limit upper"),
        (l.effort, "limit effort"),
        (l.velocity, "limit velocity"),
        (l.acceleration, "limit acceleration"),
        (l.deceleration, "limit deceleration"),
        (l.jerk, "limit jerk"),
    ])
}

/// The primitive of a URDF geometry, or why it cannot be used: every size a positive finite
/// length. `Ok(None)` for a mesh (its scale must be finite), which collisions cannot use.
fn primitive_of(g: &urdf_rs::Geometry) -> Result<Option<Primitive>, String> {
    let positive = |v: f64, what: &str| -> Result<f32, String> {
        if let Some(problem) = not_finite(v) {
            return Err(format!("{what} {problem}; {FINITE}"));
        }
        let s = v as f32;
        if s > 0.0 {
            Ok(s)
        } else {
            Err(format!(
                "{what} must be positive, got {v}; sizes are lengths in metres, e.g. 0.05"
            ))
        }
    };
    Ok(Some(match g {
        urdf_rs::Geometry::Box { size } => Primitive::Cuboid {
            half: Vec3::new(
                positive(size[0], "box size x")? / 2.0,
                positive(size[1], "box size y")? / 2.0,
                positive(size[2], "box size z")? / 2.0,
            ),
        },
        urdf_rs::Geometry::Sphere { radius } => Primitive::Sphere {
            radius: positive(*radius, "sphere radius")?,
        },
        urdf_rs::Geometry::Capsule { radius, length } => Primitive::Capsule {
            half_length: positive(*length, "capsule length")? / 2.0,
            radius: positive(*radius, "capsule radius")?,
        },
        urdf_rs::Geometry::Cylinder { radius, length } => Primitive::Cylinder {
            half_length: positive(*length, "cylinder length")? / 2.0,
            radius: positive(*radius, "cylinder radius")?,
        },
        urdf_rs::Geometry::Mesh { scale, .. } => {
            if let Some(scale) = scale {
                finite(&scale.0, "mesh scale")?;
            }
            return Ok(None);
        }
    }))
}
