//! Triangle meshes of a URDF (STL, OBJ, COLLADA, read by `mesh-loader`): where a mesh's file is
//! (`package://`, `file://` and relative paths, resolved without ROS), and the shape made of it:
//! its convex hull for contacts, its triangles (in a bounding-volume hierarchy, parry's) for the
//! cameras' rays.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use parry3d::query::{Ray, RayCast};
use parry3d::shape::{SharedShape, TriMesh};

use crate::math::Vec3;

/// Largest distance of a mesh's vertex from its frame's origin, metres, before the mesh is taken
/// for a mistake of scale (millimetres read as metres, say).
pub const MAX_MESH_RADIUS: f32 = 5.0;
/// Smallest extent a mesh may have, metres: below it, it is a point or a mistake of scale.
pub const MIN_MESH_EXTENT: f32 = 1e-4;

/// A mesh shape in its own frame (after the URDF's `scale`).
#[derive(Debug)]
pub struct MeshShape {
    /// The triangles, for the cameras.
    pub triangles: TriMesh,
    /// The convex hull, for contacts (a bounding ball for a flat visual mesh, never queried; a
    /// compound of convex parts after [`MeshShape::decomposed`]).
    pub hull: SharedShape,
    /// Largest distance of a vertex from the origin.
    pub radius: f32,
    /// Half extents of the smallest box centred on the origin that holds the mesh.
    pub half_extents: Vec3,
    /// Centre of the mesh's axis-aligned bounding box: the shape's centre (a mesh's origin is
    /// wherever its author put it, often a joint or a flange).
    pub centre: Vec3,
    /// The file it was read from, for messages.
    pub file: PathBuf,
    /// Where the surface is not a closed 2-manifold: see [`EdgeDefects`].
    pub defects: EdgeDefects,
}

/// Edges of a triangle mesh where its surface is not a closed 2-manifold, counted after vertices
/// at the same position are merged (STL and COLLADA repeat a vertex for each triangle). Real
/// robots' meshes often have them (the Panda's `panda_link6` collision mesh: 480 open edges,
/// `within-reach check --robot assets/robots/panda`): the convex hull (contacts) and the ray casts
/// (cameras) need no closed surface; a convex decomposition, which fills the inside, does.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct EdgeDefects {
    /// Edges of an odd number of triangles: one is the rim of a hole or of an open shell, three a
    /// fin or a duplicated face. With none, the surface bounds an inside (a point's side is the
    /// parity of a ray's crossings), even where shells touch along an edge.
    pub open: usize,
    /// Edges of more than two triangles: shells glued along an edge (harmless when even), fins,
    /// duplicated faces.
    pub shared: usize,
}

impl EdgeDefects {
    /// Counts the defects of the triangles `indices` over `vertices`; degenerate triangles (two
    /// corners at the same position) are skipped.
    pub fn of(vertices: &[Vec3], indices: &[[u32; 3]]) -> Self {
        use std::collections::HashMap;
        let mut weld: HashMap<[u32; 3], u32> = HashMap::with_capacity(vertices.len());
        let id: Vec<u32> = vertices
            .iter()
            .map(|v| {
                let n = weld.len() as u32;
                *weld.entry([v.x, v.y, v.z].map(|c| (c + 0.0).to_bits())).or_insert(n)
            })
            .collect();
        let mut edges: HashMap<(u32, u32), u32> = HashMap::with_capacity(indices.len() * 2);
        for t in indices {
            let [a, b, c] = t.map(|i| id[i as usize]);
            if a == b || b == c || a == c {
                continue;
            }
            for (p, q) in [(a, b), (b, c), (c, a)] {
                *edges.entry((p.min(q), p.max(q))).or_insert(0) += 1;
            }
        }
        EdgeDefects {
            open: edges.values().filter(|&&n| n % 2 == 1).count(),
            shared: edges.values().filter(|&&n| n > 2).count(),
        }
    }

    /// Whether the surface bounds an inside: no edge has an odd number of triangles.
    pub fn closed(&self) -> bool {
        self.open == 0
    }
}

impl MeshShape {
    /// Reads a mesh file's bytes (`path` gives the format by its extension: .stl, .obj, .dae)
    /// and applies `scale`. A mesh for `contacts` must enclose a volume; a visual one (only
    /// drawn) may be flat. The error says what is wrong (for the caller to name file and link).
    pub fn from_bytes(bytes: &[u8], path: &Path, scale: [f32; 3], contacts: bool) -> Result<Arc<Self>, String> {
        if scale.iter().any(|s| !s.is_finite() || *s <= 0.0 || *s > 1000.0) {
            return Err(format!("scale {scale:?} must be three positive factors (at most 1000)"));
        }
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        if !matches!(ext.as_str(), "stl" | "obj" | "dae") {
            return Err(format!(
                "`.{ext}` is not a mesh format this loader reads (STL, OBJ or COLLADA .dae)"
            ));
        }
        let loader = mesh_loader::Loader::default().merge_meshes(true);
        let scene = loader
            .load_from_slice(bytes, path)
            .map_err(|e| format!("cannot be read as {}: {e}", ext.to_uppercase()))?;
        let mut vertices = Vec::new();
        let mut indices = Vec::new();
        for m in &scene.meshes {
            let base = vertices.len() as u32;
            vertices.extend(
                m.vertices
                    .iter()
                    .map(|v| Vec3::new(v[0] * scale[0], v[1] * scale[1], v[2] * scale[2])),
            );
            for f in &m.faces {
                if f.iter().any(|&i| i as usize >= m.vertices.len()) {
                    return Err(format!("a face names vertex {f:?} of {}", m.vertices.len()));
                }
                indices.push([base + f[0], base + f[1], base + f[2]]);
            }
        }
        if indices.is_empty() {
            return Err("holds no triangles (an empty or truncated file?)".into());
        }
        if let Some(v) = vertices.iter().find(|v| !v.is_finite()) {
            return Err(format!("has a vertex that is not a finite number: {v:?}"));
        }
        let radius = vertices.iter().map(|v| v.length()).fold(0.0f32, f32::max);
        let (lo, hi) = vertices
            .iter()
            .fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(lo, hi), v| {
                (lo.min(*v), hi.max(*v))
            });
        let extent = (hi - lo).max_element();
        if radius > MAX_MESH_RADIUS || extent < MIN_MESH_EXTENT {
            return Err(format!(
                "spans {extent} m and reaches {radius} m from its origin after scale {scale:?}: an absurd size \
                 for a robot's part (a mesh in millimetres wants scale=\"0.001 0.001 0.001\")"
            ));
        }
        let flat = || "is flat or degenerate: its convex hull has no volume, so it cannot collide".to_string();
        let hull =
            SharedShape::convex_hull(&vertices).filter(|h| h.mass_properties(1.0).mass() >= MIN_MESH_EXTENT.powi(3));
        let hull = match hull {
            Some(h) => h,
            None if contacts => return Err(flat()),
            // a visual never enters a contact query: its bounding ball stands for the hull
            None => SharedShape::ball(radius.max(MIN_MESH_EXTENT)),
        };
        let half_extents = lo.abs().max(hi.abs());
        let defects = EdgeDefects::of(&vertices, &indices);
        let triangles = TriMesh::new(vertices, indices).map_err(|e| format!("is not a usable triangle mesh: {e}"))?;
        Ok(Arc::new(MeshShape {
            triangles,
            hull,
            radius,
            half_extents,
            centre: (lo + hi) * 0.5,
            file: path.to_path_buf(),
            defects,
        }))
    }

    /// The same mesh colliding as a convex decomposition of its triangles (parry's VHACD with its
    /// default parameters) instead of one hull: concave parts (a gripper's jaws) stay open. VHACD
    /// fills the inside of the surface, so the mesh must be closed ([`EdgeDefects::closed`]; the
    /// roles file's validation refuses a decomposition of an open mesh).
    pub fn decomposed(&self) -> Arc<Self> {
        let parts = SharedShape::convex_decomposition(self.triangles.vertices(), self.triangles.indices());
        Arc::new(MeshShape {
            triangles: self.triangles.clone(),
            hull: parts,
            radius: self.radius,
            half_extents: self.half_extents,
            centre: self.centre,
            file: self.file.clone(),
            defects: self.defects,
        })
    }

    /// First intersection of the ray `origin + t * dir` (`t > 0`) with the triangles, as `(t,
    /// normal facing the ray)`.
    #[inline]
    pub fn ray_local(&self, origin: Vec3, dir: Vec3) -> Option<(f32, Vec3)> {
        let hit = self
            .triangles
            .cast_local_ray_and_get_normal(&Ray::new(origin, dir), f32::MAX, false)?;
        if hit.time_of_impact <= 0.0 {
            return None;
        }
        let n = if hit.normal.dot(dir) > 0.0 {
            -hit.normal
        } else {
            hit.normal
        };
        Some((hit.time_of_impact, n))
    }
}

/// Where the mesh `filename` of a URDF in the folder `urdf_dir` is: `package://PKG/REST` is REST
/// in a folder named PKG found in the URDF's folder or one of its parents (or their children),
/// or in `ROS_PACKAGE_PATH`'s folders; `file://PATH` is PATH; anything else is relative to the
/// URDF's folder. The error lists where it looked.
pub fn resolve(filename: &str, urdf_dir: &Path) -> Result<PathBuf, String> {
    if let Some(rest) = filename.strip_prefix("package://") {
        let (pkg, rel) = rest
            .split_once('/')
            .ok_or_else(|| format!("`{filename}` names no file in its package"))?;
        let mut roots: Vec<PathBuf> = urdf_dir.ancestors().map(Path::to_path_buf).collect();
        if let Ok(rpp) = std::env::var("ROS_PACKAGE_PATH") {
            roots.extend(std::env::split_paths(&rpp));
        }
        let mut tried = Vec::new();
        for root in &roots {
            // the package folder is the root itself, or one of its children
            for candidate in [root.clone(), root.join(pkg)] {
                if candidate.file_name().is_some_and(|n| n == pkg) {
                    let p = candidate.join(rel);
                    if p.is_file() {
                        return Ok(p);
                    }
                    tried.push(p.display().to_string());
                }
            }
        }
        return Err(format!(
            "`{filename}`: no folder `{pkg}` holding `{rel}` in the URDF's folder, its parents or ROS_PACKAGE_PATH \
             (looked for {})",
            if tried.is_empty() {
                "none".into()
            } else {
                tried.join(", ")
            }
        ));
    }
    let p = match filename.strip_prefix("file://") {
        Some(abs) => PathBuf::from(abs),
        None => urdf_dir.join(filename),
    };
    if p.is_file() {
        Ok(p)
    } else {
        Err(format!("`{filename}`: {} does not exist", p.display()))
    }
}

/// The mesh twin of a URDF made of primitives, for tests and benchmarks: every `<box size="..."/>`
/// of `urdf` becomes an ASCII STL file `dir/PACKAGE/meshes/box{n}.stl` in millimetres, named by
/// `package://PACKAGE/meshes/box{n}.stl` with the URDF's scale 0.001, so that the twin is the same
/// body through the mesh path (loader, scale, package lookup, convex hulls, triangle ray casts).
/// Returns the twin's URDF text (save it in `dir` with the roles file) and the number of boxes.
pub fn write_boxes_as_meshes(urdf: &str, dir: &Path, package: &str) -> std::io::Result<(String, usize)> {
    let meshes = dir.join(package).join("meshes");
    std::fs::create_dir_all(&meshes)?;
    let mut urdf = urdf.to_string();
    let mut n = 0;
    let open = "<box size=\"";
    while let Some(start) = urdf.find(open) {
        let rest = &urdf[start + open.len()..];
        let end = rest
            .find('"')
            .ok_or_else(|| std::io::Error::other("a <box size=\"...\"> without its closing quote"))?;
        let size: Vec<f32> = rest[..end]
            .split_whitespace()
            .map(|v| v.parse().map_err(|_| std::io::Error::other(format!("box size {v:?}"))))
            .collect::<Result<_, _>>()?;
        if size.len() != 3 {
            return Err(std::io::Error::other(format!("a box of {} sizes", size.len())));
        }
        let h = [size[0] * 500.0, size[1] * 500.0, size[2] * 500.0];
        let corner = |i: usize| {
            let s = |b: usize| if i & b != 0 { 1.0 } else { -1.0 };
            [s(1) * h[0], s(2) * h[1], s(4) * h[2]]
        };
        let quads = [
            [0, 2, 6, 4],
            [1, 5, 7, 3],
            [0, 4, 5, 1],
            [2, 3, 7, 6],
            [0, 1, 3, 2],
            [4, 6, 7, 5],
        ];
        let mut stl = String::from("solid b\n");
        for q in quads {
            for f in [[q[0], q[1], q[2]], [q[0], q[2], q[3]]] {
                stl += "facet normal 0 0 0\nouter loop\n";
                for i in f {
                    let c = corner(i);
                    stl += &format!("vertex {} {} {}\n", c[0], c[1], c[2]);
                }
                stl += "endloop\nendfacet\n";
            }
        }
        stl += "endsolid b\n";
        std::fs::write(meshes.join(format!("box{n}.stl")), stl)?;
        let mesh = format!("<mesh filename=\"package://{package}/meshes/box{n}.stl\" scale=\"0.001 0.001 0.001\"/>");
        // the element's end: the size's closing quote and "/>"
        let tail = rest[end..].find("/>").map_or(end + 1, |k| end + k + 2);
        urdf.replace_range(start..start + open.len() + tail, &mesh);
        n += 1;
    }
    Ok((urdf, n))
}
