//! `within_reach.World`: the simulator as the learner sees it (joint angles, pixels, touch), and
//! the oracle's geometry in functions of their own that `within_reach.oracle` exposes.

use crate::convert::{array_bool, array_f32, array_u8, numbers, vector};
use crate::error::{Error, sim_error};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::PathBuf;
use within_reach_sim::scene::{Colour, Object, ObjectKind, ObjectSet, ObjectShape};
use within_reach_sim::{ArmOutcome, GreyImage, RgbImage, RobotFiles, SimConfig, World};

/// The simulated robot, table and object.
///
/// `World()` is the built-in robot; `World(urdf=FOLDER)` (a robot folder: its URDF and roles.toml) or
/// `World(urdf=URDF, roles=TOML)` loads another one;
/// `sim_config=PATH` reads the simulator's settings (image size, contact tolerance, step bounds)
/// from a TOML file. Angles are radians, positions metres, images uint8 (height, width[, 3]).
#[pyclass(name = "World", module = "within_reach")]
#[derive(Clone)]
pub struct PyWorld {
    pub world: World,
}

/// The robot and simulator a constructor asks for: `urdf` a robot folder or a URDF file (its
/// roles `roles`, else `roles.toml` beside it), the built-in robot without it; with `run`, that
/// run's own robot (refused if `urdf` names another).
pub fn load_world(
    urdf: Option<PathBuf>,
    roles: Option<PathBuf>,
    sim_config: Option<PathBuf>,
    run: Option<&std::path::Path>,
) -> PyResult<World> {
    let config = match &sim_config {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .map_err(|e| Error::new_err(format!("sim_config {}: cannot read it: {e}", p.display())))?;
            SimConfig::from_toml_str(&text, &p.display().to_string()).map_err(sim_error)?
        }
        None => SimConfig::default(),
    };
    let asked = match (urdf, roles) {
        (None, None) => None,
        (Some(u), r) => Some(RobotFiles::load(&u, r.as_deref()).map_err(sim_error)?),
        (None, Some(_)) => {
            return Err(PyValueError::new_err(
                "roles needs urdf: a robot folder or URDF file (roles names its roles file when it is not the \
                 roles.toml beside it)",
            ));
        }
    };
    let files = match run.filter(|d| d.is_dir()) {
        Some(dir) => {
            let trained =
                within_reach_stages::run_robot::trained_robot(dir).map_err(|e| Error::new_err(e.to_string()))?;
            if let Some(a) = &asked {
                within_reach_stages::run_robot::refuse_other(dir, &trained, a)
                    .map_err(|e| Error::new_err(e.to_string()))?;
            }
            trained
        }
        None => asked.unwrap_or_else(RobotFiles::builtin),
    };
    World::from_robot(files, config).map_err(sim_error)
}

/// The outcome of an arm move as a dict.
pub fn outcome_dict<'py>(py: Python<'py>, o: &ArmOutcome) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("blocked", o.blocked)?;
    d.set_item("touch", array_bool(py, o.touch.to_vec()))?;
    d.set_item("palm_object", o.palm_object)?;
    d.set_item("palm_table", o.palm_table)?;
    d.set_item("finger_table", o.finger_table)?;
    d.set_item("finger_object", o.finger_object)?;
    Ok(d)
}

/// A camera image as numpy: grey (height, width), or colour (height, width, 3).
pub fn image_array<'py>(py: Python<'py>, img: &GreyImage, colour: bool) -> PyResult<Bound<'py, PyAny>> {
    if colour && img.has_colour() {
        array_u8(py, img.rgb.clone(), &[img.height, img.width, 3])
    } else {
        array_u8(py, img.pixels.clone(), &[img.height, img.width])
    }
}

fn parse_set(objects: &str) -> PyResult<ObjectSet> {
    match objects {
        "seen" => Ok(ObjectSet::Seen),
        "unseen" => Ok(ObjectSet::Unseen),
        other => Err(PyValueError::new_err(format!(
            "objects: unknown set {other:?}; expected \"seen\" (the training set) or \"unseen\" (the held-out objects)"
        ))),
    }
}

pub fn object_set(objects: &str) -> PyResult<ObjectSet> {
    parse_set(objects)
}

fn lower_debug(v: impl std::fmt::Debug) -> String {
    format!("{v:?}").to_lowercase()
}

fn limits_array<'py>(py: Python<'py>, l: &[[f32; 2]]) -> PyResult<Bound<'py, PyAny>> {
    array_f32(py, l.iter().flatten().copied().collect(), &[l.len(), 2])
}

#[pymethods]
impl PyWorld {
    #[new]
    #[pyo3(signature = (urdf=None, roles=None, sim_config=None))]
    fn new(urdf: Option<PathBuf>, roles: Option<PathBuf>, sim_config: Option<PathBuf>) -> PyResult<Self> {
        Ok(PyWorld {
            world: load_world(urdf, roles, sim_config, None)?,
        })
    }

    /// The arm's joint angles (arm_dof,), shoulder to wrist.
    #[getter]
    fn arm_angles<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array_f32(py, self.world.arm_angles(), &[self.world.arm_dof()])
    }

    /// The number of arm joints (the roles file's `arm.joints`).
    #[getter]
    fn arm_dof(&self) -> usize {
        self.world.arm_dof()
    }

    /// The head's angles (tilt, pan_left, pan_right).
    #[getter]
    fn head_angles<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array_f32(py, self.world.head_angles().to_vec(), &[3])
    }

    /// The driven finger joint's angle.
    #[getter]
    fn finger_angle(&self) -> f32 {
        self.world.finger_angle()
    }

    /// The arm's joint limits (arm_dof, 2): low, high.
    #[getter]
    fn arm_limits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        limits_array(py, &self.world.arm_limits())
    }

    /// The head's joint limits (3, 2).
    #[getter]
    fn head_limits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        limits_array(py, &self.world.head_limits())
    }

    /// The cameras' image size (width, height).
    #[getter]
    fn image_size(&self) -> (usize, usize) {
        let c = self.world.config();
        (c.image_width, c.image_height)
    }

    /// The largest arm step per joint, radians (a step's components are clamped to it).
    #[getter]
    fn max_arm_delta(&self) -> f32 {
        self.world.config().max_arm_delta
    }

    /// The number of touch areas (the roles file's `touch.areas`).
    #[getter]
    fn touch_areas(&self) -> usize {
        self.world.touch_areas()
    }

    /// Moves the arm by `delta` (arm_dof,), each component clamped to `max_arm_delta` and the result
    /// to the limits. A move that would push a link into the table, the object or the body is
    /// refused: the arm stays and the outcome's `blocked` is set.
    fn step_arm<'py>(&mut self, py: Python<'py>, delta: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyDict>> {
        let d = numbers(delta, &[self.world.arm_dof()], "delta")?;
        outcome_dict(py, &self.world.step_arm(&d))
    }

    /// Moves the arm to `q` (arm_dof,) (clamped), refused like a step if it would penetrate.
    fn move_arm_to<'py>(&mut self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyDict>> {
        let q = numbers(q, &[self.world.arm_dof()], "q")?;
        outcome_dict(py, &self.world.move_arm_to(&q))
    }

    /// Places the arm at `q` (arm_dof,) unconditionally, as a reset does; `blocked` says whether it
    /// penetrates.
    fn reset_arm<'py>(&mut self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyDict>> {
        let q = numbers(q, &[self.world.arm_dof()], "q")?;
        outcome_dict(py, &self.world.reset_arm(&q))
    }

    /// Sets the driven finger joint, refused like an arm step if it would penetrate.
    fn set_finger<'py>(&mut self, py: Python<'py>, angle: f32) -> PyResult<Bound<'py, PyDict>> {
        if !angle.is_finite() {
            return Err(PyValueError::new_err(format!("angle: {angle} is not a finite number")));
        }
        outcome_dict(py, &self.world.set_finger(angle))
    }

    /// The touch report of the arm where it is.
    fn touch<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        outcome_dict(py, &self.world.touch())
    }

    /// Moves the head by `delta` (3,), each component clamped; the head never collides.
    fn step_head(&mut self, delta: &Bound<'_, PyAny>) -> PyResult<()> {
        let d: [f32; 3] = vector(delta, "delta")?;
        self.world.step_head(&d);
        Ok(())
    }

    /// Puts the head at `angles` (3,) (clamped to the limits).
    fn set_head(&mut self, angles: &Bound<'_, PyAny>) -> PyResult<()> {
        let a: [f32; 3] = vector(angles, "angles")?;
        self.world.set_head(&a);
        Ok(())
    }

    /// Puts an object on the table: `shape` ("box", "cylinder", "sphere"), `colour` ("red",
    /// "green", "blue", "yellow", "purple", "orange", "white", "cyan"), `size` (3,) half extents
    /// (box) or (radius, radius, half height) (cylinder) or (radius, radius, radius), metres, at
    /// (`x`, `y`) on the table top, turned by `yaw` radians.
    #[pyo3(signature = (shape, colour, size, x, y, yaw=0.0))]
    fn place_object(
        &mut self,
        shape: &str,
        colour: &str,
        size: &Bound<'_, PyAny>,
        x: f32,
        y: f32,
        yaw: f32,
    ) -> PyResult<()> {
        let shape = ObjectShape::ALL
            .into_iter()
            .find(|s| lower_debug(s) == shape)
            .ok_or_else(|| {
                PyValueError::new_err(format!(
                    "shape: unknown {shape:?}; expected one of {:?}",
                    ObjectShape::ALL.map(lower_debug)
                ))
            })?;
        let colour = Colour::ALL
            .into_iter()
            .find(|c| lower_debug(c) == colour)
            .ok_or_else(|| {
                PyValueError::new_err(format!(
                    "colour: unknown {colour:?}; expected one of {:?}",
                    Colour::ALL.map(lower_debug)
                ))
            })?;
        let size: [f32; 3] = vector(size, "size")?;
        if size.iter().any(|&s| s <= 0.0 || s > 0.5) {
            return Err(PyValueError::new_err(format!(
                "size: {size:?} m; each half extent must be in (0, 0.5]"
            )));
        }
        for (v, name) in [(x, "x"), (y, "y"), (yaw, "yaw")] {
            if !v.is_finite() {
                return Err(PyValueError::new_err(format!("{name}: {v} is not a finite number")));
            }
        }
        let object = Object::on_table(ObjectKind { shape, colour }, size, x, y, yaw);
        self.world.place_object(Some(object));
        Ok(())
    }

    /// Draws a random object of `objects` ("seen" or "unseen") at a random place on the table,
    /// from the stream of `seed`.
    #[pyo3(signature = (seed, objects="seen"))]
    fn place_random_object(&mut self, seed: u64, objects: &str) -> PyResult<()> {
        let set = parse_set(objects)?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        self.world.place_random_object(set, &mut rng);
        Ok(())
    }

    /// Takes the object off the table.
    fn clear_object(&mut self) {
        self.world.place_object(None);
    }

    /// Whether an object is on the table (the learner may know that there is one, not where).
    #[getter]
    fn has_object(&self) -> bool {
        self.world.has_object()
    }

    /// Whether the cameras render colour (`cameras()` then gives (height, width, 3) images).
    #[getter]
    fn colour_cameras(&self) -> bool {
        self.world.config().colour_cameras
    }

    #[setter]
    fn set_colour_cameras(&mut self, on: bool) {
        self.world.set_colour_cameras(on);
    }

    /// Both camera images, (left, right): uint8 (height, width), or (height, width, 3) with
    /// colour cameras.
    fn cameras<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let (mut l, mut r) = (GreyImage::default(), GreyImage::default());
        self.world.render_stereo(&mut l, &mut r);
        let colour = self.world.config().colour_cameras;
        Ok((image_array(py, &l, colour)?, image_array(py, &r, colour)?))
    }

    /// A copy of this world.
    fn copy(&self) -> Self {
        self.clone()
    }

    fn __repr__(&self) -> String {
        format!(
            "World(arm={:?}, head={:?}, object={})",
            self.world.arm_angles(),
            self.world.head_angles(),
            if self.world.has_object() { "yes" } else { "none" }
        )
    }
}

// ------------------------------------------------------------------------------------------
// The oracle: geometry the learner never sees (evaluation, tests, a person's tools)
// ------------------------------------------------------------------------------------------

use within_reach_sim::oracle::oracle;

/// The palm centre's position (3,), metres.
#[pyfunction]
pub fn oracle_palm_centre<'py>(py: Python<'py>, world: &PyWorld) -> PyResult<Bound<'py, PyAny>> {
    let p = oracle(&world.world).palm_centre();
    array_f32(py, vec![p.x, p.y, p.z], &[3])
}

/// The object's centre (3,), or None without an object.
#[pyfunction]
pub fn oracle_object_centre<'py>(py: Python<'py>, world: &PyWorld) -> PyResult<Option<Bound<'py, PyAny>>> {
    oracle(&world.world)
        .object_centre()
        .map(|c| array_f32(py, vec![c.x, c.y, c.z], &[3]))
        .transpose()
}

/// The object as a dict (shape, colour, size, position, yaw), or None.
#[pyfunction]
pub fn oracle_object<'py>(py: Python<'py>, world: &PyWorld) -> PyResult<Option<Bound<'py, PyDict>>> {
    let Some(o) = oracle(&world.world).object() else {
        return Ok(None);
    };
    let d = PyDict::new(py);
    d.set_item("shape", lower_debug(o.kind.shape))?;
    d.set_item("colour", lower_debug(o.kind.colour))?;
    d.set_item("size", array_f32(py, o.size.to_vec(), &[3])?)?;
    d.set_item("position", array_f32(py, o.position.to_vec(), &[3])?)?;
    d.set_item("yaw", o.yaw)?;
    Ok(Some(d))
}

/// The overview camera's colour image (height, width, 3): robot, table and object from above.
#[pyfunction]
pub fn oracle_overview<'py>(py: Python<'py>, world: &PyWorld) -> PyResult<Bound<'py, PyAny>> {
    overview(py, &world.world)
}

pub fn overview<'py>(py: Python<'py>, world: &World) -> PyResult<Bound<'py, PyAny>> {
    let mut img = RgbImage::default();
    oracle(world).render_overview(&mut img);
    array_u8(py, img.pixels, &[img.height, img.width, 3])
}

/// Where a world point (3,) falls in a camera's image ("left" or "right"): (u, v) pixels, or
/// None behind the camera.
#[pyfunction]
pub fn oracle_project<'py>(
    py: Python<'py>,
    world: &PyWorld,
    side: &str,
    point: &Bound<'py, PyAny>,
) -> PyResult<Option<Bound<'py, PyAny>>> {
    let side = match side {
        "left" => within_reach_sim::Side::Left,
        "right" => within_reach_sim::Side::Right,
        other => {
            return Err(PyValueError::new_err(format!(
                "side: {other:?}; expected \"left\" or \"right\""
            )));
        }
    };
    let p: [f32; 3] = vector(point, "point")?;
    oracle(&world.world)
        .project(side, within_reach_sim::math::Vec3::new(p[0], p[1], p[2]))
        .map(|uv| array_f32(py, uv.to_vec(), &[2]))
        .transpose()
}

/// The head angles (3,) that fixate a world point with both cameras, or None.
#[pyfunction]
pub fn oracle_fixation_angles<'py>(
    py: Python<'py>,
    world: &PyWorld,
    point: &Bound<'py, PyAny>,
) -> PyResult<Option<Bound<'py, PyAny>>> {
    let p: [f32; 3] = vector(point, "point")?;
    oracle(&world.world)
        .fixation_angles(within_reach_sim::math::Vec3::new(p[0], p[1], p[2]))
        .map(|q| array_f32(py, q.to_vec(), &[3]))
        .transpose()
}

/// The ground truth of reachability: whether the palm can touch the object on the table, by
/// the simulator's own kinematics (a search over a library of arm configurations, built once
/// for the robot in about a second).
#[pyclass(name = "Reachability", module = "within_reach.oracle")]
pub struct Reachability {
    labeller: within_reach_eval::reach::Labeller,
}

#[pymethods]
impl Reachability {
    #[new]
    #[pyo3(signature = (world, seed=5))]
    fn new(py: Python<'_>, world: &PyWorld, seed: u64) -> Self {
        let w = world.world.clone();
        Reachability {
            labeller: py.detach(move || within_reach_eval::reach::Labeller::new(&w, seed)),
        }
    }

    /// Whether the object now on the table of `world` is within reach (False without one).
    fn __call__(&mut self, world: &PyWorld) -> bool {
        self.labeller.label(&world.world)
    }
}
