//! A robot as data: its URDF, its roles file and its collision meshes, read from a folder (or
//! two files) or built in, and copied into every run directory so that a run is evaluated and
//! resumed on the body it trained on.

use std::collections::BTreeMap;
use std::path::{Component, Path, PathBuf};

use crate::error::SimError;
use crate::robot::Robot;
use crate::roles::Roles;

/// Name of the roles file in a robot folder.
pub const ROLES_FILE: &str = "roles.toml";

/// The files that make a robot: what `--robot` names and what a run directory keeps.
#[derive(Debug, Clone)]
pub struct RobotFiles {
    /// Where they were read from, for messages: a folder, a URDF path, or the built-in robot.
    pub origin: String,
    /// File name of the URDF inside the folder (`robot.urdf` for the built-in robot).
    pub urdf_name: String,
    /// The URDF's text.
    pub urdf: String,
    /// The roles file's text.
    pub roles: String,
    /// How the URDF and the roles file are named in messages (their paths).
    pub labels: [String; 2],
    /// The meshes (collision and visual) the URDF names, by the filename it gives them.
    pub meshes: MeshFiles,
}

/// A robot's mesh files, by the filename its URDF gives (`package://...`, a relative path).
pub type MeshFiles = BTreeMap<String, MeshFile>;

/// One mesh file: where it was read from (its extension gives the format) and its bytes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MeshFile {
    pub path: PathBuf,
    pub bytes: Vec<u8>,
}

impl RobotFiles {
    /// The robot shipped in `assets/robots/within-reach` (compiled in).
    pub fn builtin() -> Self {
        RobotFiles {
            origin: format!("the built-in robot ({})", crate::DEFAULT_ROBOT),
            urdf_name: "robot.urdf".into(),
            urdf: crate::assets::URDF.into(),
            roles: crate::assets::ROLES.into(),
            labels: [crate::DEFAULT_URDF.into(), crate::DEFAULT_ROLES.into()],
            meshes: MeshFiles::new(),
        }
    }

    /// Reads a robot: `path` is a folder holding one `*.urdf` and `roles.toml`, or a URDF file
    /// whose roles file is `roles` (default: `roles.toml` beside it).
    pub fn load(path: &Path, roles: Option<&Path>) -> Result<Self, SimError> {
        let (urdf_path, roles_path) = if path.is_dir() {
            (
                find_urdf(path)?,
                roles.map_or_else(|| path.join(ROLES_FILE), Path::to_path_buf),
            )
        } else {
            let beside = path.parent().unwrap_or(Path::new(".")).join(ROLES_FILE);
            (path.to_path_buf(), roles.map_or(beside, Path::to_path_buf))
        };
        let read = |p: &Path| std::fs::read_to_string(p).map_err(|e| SimError::io(p, e));
        let urdf_dir = urdf_path.parent().unwrap_or(Path::new("."));
        let label = urdf_path.display().to_string();
        let urdf = crate::mount::resolve_mounts(&read(&urdf_path)?, &label, urdf_dir)?;
        let meshes = read_meshes(&urdf, &label, urdf_dir)?;
        Ok(RobotFiles {
            meshes,
            origin: path.display().to_string(),
            urdf_name: urdf_path
                .file_name()
                .map_or_else(|| "robot.urdf".into(), |n| n.to_string_lossy().into_owned()),
            urdf,
            roles: read(&roles_path)?,
            labels: [urdf_path.display().to_string(), roles_path.display().to_string()],
        })
    }

    /// The robot and its roles, parsed and checked; errors name the file as `origin` shows it.
    pub fn parse(&self) -> Result<(Robot, Roles), SimError> {
        let mut robot = Robot::from_urdf_with_meshes(&self.urdf, &self.labels[0], &self.meshes)?;
        let roles = Roles::from_toml_str(&self.roles, &self.labels[1], &robot)?;
        robot.decompose_meshes(&roles.decompose_links);
        Ok((robot, roles))
    }

    /// Writes the robot into the folder `dir` (created): the URDF under its name, `roles.toml`,
    /// and each mesh where the URDF's filename finds it from there (a relative path under `dir`,
    /// `package://PKG/REST` as `dir/PKG/REST`). `RobotFiles::load(dir, None)` reads back the same
    /// texts and meshes. A mesh named by an absolute path (or one leaving the folder with `..`)
    /// is not copied: the copy's URDF names the same file.
    pub fn save(&self, dir: &Path) -> Result<(), SimError> {
        std::fs::create_dir_all(dir).map_err(|e| SimError::io(dir, e))?;
        for (name, text) in [(self.urdf_name.as_str(), &self.urdf), (ROLES_FILE, &self.roles)] {
            let p = dir.join(name);
            std::fs::write(&p, text).map_err(|e| SimError::io(&p, e))?;
        }
        for (filename, mesh) in &self.meshes {
            let rel = filename.strip_prefix("package://").unwrap_or(filename);
            let rel = Path::new(rel);
            if filename.starts_with("file://") || !rel.components().all(|c| matches!(c, Component::Normal(_))) {
                continue;
            }
            let p = dir.join(rel);
            if let Some(parent) = p.parent() {
                std::fs::create_dir_all(parent).map_err(|e| SimError::io(parent, e))?;
            }
            std::fs::write(&p, &mesh.bytes).map_err(|e| SimError::io(&p, e))?;
        }
        Ok(())
    }

    /// Where `self` and `other` first differ (the file and line, both versions), or `None` when
    /// they are the same robot (same texts; where they were read from does not matter).
    pub fn difference(&self, other: &RobotFiles) -> Option<String> {
        let names = |m: &MeshFiles| m.keys().cloned().collect::<Vec<_>>();
        if names(&self.meshes) != names(&other.meshes) {
            return Some(format!(
                "the meshes differ: {:?} here, {:?} there",
                names(&self.meshes),
                names(&other.meshes)
            ));
        }
        if let Some((f, _)) = self.meshes.iter().find(|(f, m)| other.meshes[*f].bytes != m.bytes) {
            return Some(format!("mesh `{f}` has other contents"));
        }
        for (file, a, b) in [
            (self.urdf_name.as_str(), &self.urdf, &other.urdf),
            (ROLES_FILE, &self.roles, &other.roles),
        ] {
            if a == b {
                continue;
            }
            let (mut la, mut lb) = (a.lines(), b.lines());
            let mut n = 1;
            loop {
                match (la.next(), lb.next()) {
                    (Some(x), Some(y)) if x == y => n += 1,
                    (x, y) => {
                        let show =
                            |l: Option<&str>| l.map_or("(end of file)".to_string(), |l| format!("`{}`", l.trim()));
                        return Some(format!("{file} line {n}: {} here, {} there", show(x), show(y)));
                    }
                }
            }
        }
        None
    }
}

/// The meshes (collision and visual) the URDF `text` (the file `label`, in `urdf_dir`) names, read. A URDF that
/// does not parse has none here: parsing it reports its error.
fn read_meshes(text: &str, label: &str, urdf_dir: &Path) -> Result<MeshFiles, SimError> {
    let mut out = MeshFiles::new();
    let Ok(urdf) = urdf_rs::read_from_string(text) else {
        return Ok(out);
    };
    for l in &urdf.links {
        let collisions = l
            .collision
            .iter()
            .enumerate()
            .map(|(k, c)| (&c.geometry, "collision", k));
        let visuals = l.visual.iter().enumerate().map(|(k, v)| (&v.geometry, "visual", k));
        for (geometry, kind, k) in collisions.chain(visuals) {
            let urdf_rs::Geometry::Mesh { filename, .. } = geometry else {
                continue;
            };
            if out.contains_key(filename) {
                continue;
            }
            let path = crate::mesh::resolve(filename, urdf_dir).map_err(|message| SimError::UrdfInvalid {
                file: label.to_string(),
                item: format!("link `{}` {kind} #{k}", l.name),
                message: format!("mesh {message}"),
            })?;
            let bytes = std::fs::read(&path).map_err(|e| SimError::io(&path, e))?;
            out.insert(filename.clone(), MeshFile { path, bytes });
        }
    }
    Ok(out)
}

/// The one `*.urdf` file in `dir`, or an error saying what the folder holds.
fn find_urdf(dir: &Path) -> Result<PathBuf, SimError> {
    let entries = std::fs::read_dir(dir).map_err(|e| SimError::io(dir, e))?;
    let mut urdfs: Vec<PathBuf> = entries
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.is_file() && p.extension().is_some_and(|x| x.eq_ignore_ascii_case("urdf")))
        .collect();
    urdfs.sort();
    match urdfs.len() {
        1 => Ok(urdfs.remove(0)),
        0 => Err(SimError::RobotFolder {
            dir: dir.to_path_buf(),
            message: format!("holds no .urdf file (a robot folder holds one URDF and {ROLES_FILE})"),
        }),
        _ => Err(SimError::RobotFolder {
            dir: dir.to_path_buf(),
            message: format!(
                "holds {} .urdf files ({}); a robot folder holds one, or name it: --robot FOLDER/NAME.urdf",
                urdfs.len(),
                urdfs
                    .iter()
                    .map(|p| p.file_name().unwrap_or_default().to_string_lossy().into_owned())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        }),
    }
}
