//! # within-reach-py: the simulator and the three stages' tasks for Python
//!
//! The extension module `within_reach._within_reach`, wrapped by the Python package
//! `within_reach` (`python/within_reach`): [`world::PyWorld`] (the simulator), the oracle's
//! functions (imported by `within_reach.oracle` only), and the environment cores
//! ([`EnvCore`], [`VecEnvCore`]) that `within_reach.envs` turns into Gymnasium environments. A
//! vector core steps its environments in parallel with the GIL released.

mod convert;
mod envs;
mod error;
mod world;

use convert::{array_bool, array_f32, array_u8, numbers};
use envs::{Core, HeadCore, Info, Obs, ReachCore, RewardKind, Spaces, Step, load_stage12, parse_preset};
use numpy::PyArrayMethods;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rayon::prelude::*;
use std::path::PathBuf;
use within_reach_stages::config::Preset;
use within_reach_stages::reach::ReachConfig;
use within_reach_stages::run_dir::{PipelineRun, WHOLE_RUN, stage_config};
use world::{PyWorld, load_world, object_set};

/// How to build a core: what a constructor was given.
#[derive(Clone)]
struct Spec {
    task: String,
    run: Option<PathBuf>,
    reward: RewardKind,
    objects: String,
    preset: Option<String>,
    ground_truth: bool,
    overrides: Vec<(String, String)>,
    urdf: Option<PathBuf>,
    roles: Option<PathBuf>,
    sim_config: Option<PathBuf>,
}

impl Spec {
    /// Builds `n` cores (the world, the run's artifacts and the ground truth loaded once).
    fn build(&self, py: Python<'_>, n: usize) -> PyResult<Vec<Core>> {
        let world = load_world(
            self.urdf.clone(),
            self.roles.clone(),
            self.sim_config.clone(),
            self.run.as_deref(),
        )?;
        let set = object_set(&self.objects)?;
        let spec = self.clone();
        py.detach(move || -> PyResult<Vec<Core>> {
            match spec.task.as_str() {
                "fixation" => (0..n)
                    .map(|_| {
                        HeadCore::fixation(&world, spec.run.as_deref(), spec.reward, set).map(|c| Core::Head(Box::new(c)))
                    })
                    .collect(),
                "hand_eye" => Ok((0..n)
                    .map(|_| Core::Head(Box::new(HeadCore::hand_eye(&world, spec.reward))))
                    .collect()),
                "reach" => {
                    let run = spec
                        .run
                        .as_deref()
                        .ok_or_else(|| PyValueError::new_err("run: Reach needs a trained run directory (a whole run, or a stage-2 directory)"))?;
                    if !run.is_dir() {
                        return Err(error::Error::new_err(format!(
                            "run: {} is not a directory (a whole run of `within-reach run`, or a stage-2 directory of `within-reach train hand-eye`)",
                            run.display()
                        )));
                    }
                    let mut cfg = match &spec.preset {
                        Some(p) => ReachConfig::preset(parse_preset(p).map_err(PyValueError::new_err)?),
                        None => run_reach_config(run).unwrap_or_else(|| ReachConfig::preset(Preset::Quick)),
                    };
                    cfg.object_set = set;
                    let cfg = apply_overrides(cfg, &spec.overrides)?;
                    let labeller = spec
                        .ground_truth
                        .then(|| within_reach_eval::reach::Labeller::new(&world, 5));
                    (0..n)
                        .map(|_| {
                            let s12 = load_stage12(run, &world)?;
                            ReachCore::new(&world, cfg.clone(), s12, spec.reward, labeller.clone()).map(|c| Core::Reach(Box::new(c)))
                        })
                        .collect()
                }
                other => Err(PyValueError::new_err(format!("unknown task {other:?}"))),
            }
        })
    }
}

/// The stage-3 settings a whole run was trained with (its `config.toml`), if `dir` is one.
fn run_reach_config(dir: &std::path::Path) -> Option<ReachConfig> {
    stage_config::<PipelineRun>(dir, WHOLE_RUN, "pipeline")
        .ok()
        .map(|r| r.pipeline.reach)
}

/// `key=value` settings of stage 3's config, as `--set` takes them on the command line.
fn apply_overrides(cfg: ReachConfig, overrides: &[(String, String)]) -> PyResult<ReachConfig> {
    if overrides.is_empty() {
        return Ok(cfg);
    }
    let mut table = toml::Value::try_from(&cfg).map_err(|e| error::Error::new_err(e.to_string()))?;
    for (key, value) in overrides {
        let parsed: toml::Value = toml::from_str::<toml::Table>(&format!("v = {value}"))
            .ok()
            .and_then(|mut t| t.remove("v"))
            .unwrap_or_else(|| toml::Value::String(value.clone()));
        let mut node = &mut table;
        let parts: Vec<&str> = key.split('.').collect();
        for (i, part) in parts.iter().enumerate() {
            let t = node
                .as_table_mut()
                .ok_or_else(|| error::Error::new_err(format!("config: {key}: {part} is not a table")))?;
            if !t.contains_key(*part) {
                return Err(error::Error::new_err(format!(
                    "config: unknown key {key:?} of stage 3 (reach); known keys: {}",
                    t.keys().cloned().collect::<Vec<_>>().join(", ")
                )));
            }
            if i + 1 == parts.len() {
                t.insert(part.to_string(), parsed.clone());
                break;
            }
            node = t.get_mut(*part).expect("checked above");
        }
        // each setting read back on its own, so that an error names its key
        table
            .clone()
            .try_into::<ReachConfig>()
            .map_err(|e: toml::de::Error| error::Error::new_err(format!("config: {key} = {value}: {}", e.message())))?;
    }
    let cfg: ReachConfig = table
        .try_into()
        .map_err(|e: toml::de::Error| error::Error::new_err(format!("config: {}", e.message())))?;
    cfg.validate().map_err(error::learn_error)?;
    Ok(cfg)
}

fn spaces_dict<'py>(py: Python<'py>, s: &Spaces, kind: &str) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("kind", kind)?;
    d.set_item(
        "vector_low",
        array_f32(py, s.vector_low.clone(), &[s.vector_low.len()])?,
    )?;
    d.set_item(
        "vector_high",
        array_f32(py, s.vector_high.clone(), &[s.vector_high.len()])?,
    )?;
    d.set_item("image_shape", s.image_shape.clone())?;
    d.set_item(
        "action_low",
        array_f32(py, s.action_low.clone(), &[s.action_low.len()])?,
    )?;
    d.set_item(
        "action_high",
        array_f32(py, s.action_high.clone(), &[s.action_high.len()])?,
    )?;
    Ok(d)
}

/// An observation as Python: Reach's (18,) array, or a head task's dict of images and angles.
/// `n` stacks `n` environments' observations (a leading axis).
fn obs_py<'py>(py: Python<'py>, obs: Obs, s: &Spaces, n: Option<usize>) -> PyResult<Bound<'py, PyAny>> {
    let lead = |shape: &[usize]| -> Vec<usize> { n.into_iter().chain(shape.iter().copied()).collect() };
    let vshape = lead(&[s.vector_low.len()]);
    let vector = array_f32(py, obs.vector, &vshape)?;
    if s.image_shape.is_empty() {
        return Ok(vector);
    }
    let d = PyDict::new(py);
    let ishape = lead(&s.image_shape);
    d.set_item("left", array_u8(py, obs.left, &ishape)?)?;
    d.set_item("right", array_u8(py, obs.right, &ishape)?)?;
    d.set_item("head", vector)?;
    Ok(d.into_any())
}

/// Where the reward's localiser sees the target, (u, v) pixels per eye, -1 where unseen (the
/// `seen` flags say which; NaN would make equal infos compare unequal).
fn perceived_values(info: &Info) -> Vec<f32> {
    info.perceived
        .iter()
        .flat_map(|p| p.map_or([-1.0; 2], |uv| uv))
        .collect()
}

fn seen_values(info: &Info) -> Vec<bool> {
    info.perceived.iter().map(Option::is_some).collect()
}

/// One environment's `info`.
fn info_py<'py>(py: Python<'py>, info: &Info, kind: &str) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("is_success", info.success)?;
    if kind == "reach" {
        d.set_item("blocked", info.blocked)?;
        if let Some(r) = info.reachable {
            d.set_item("reachable", r)?;
        }
        d.set_item("touch", array_bool(py, info.outcome.touch.to_vec()))?;
        d.set_item("palm_table", info.outcome.palm_table)?;
        d.set_item("t", info.t)?;
    } else {
        d.set_item("perceived", array_f32(py, perceived_values(info), &[2, 2])?)?;
        d.set_item("seen", array_bool(py, seen_values(info)))?;
    }
    Ok(d)
}

/// A vector of environments' `info`, as Gymnasium's vector API lays it out (each key an array
/// over the environments, with its `_key` mask).
fn infos_py<'py>(py: Python<'py>, infos: &[Info], kind: &str) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let n = infos.len();
    let all = || array_bool(py, vec![true; n]);
    d.set_item("is_success", array_bool(py, infos.iter().map(|i| i.success).collect()))?;
    d.set_item("_is_success", all())?;
    if kind == "reach" {
        d.set_item("blocked", array_bool(py, infos.iter().map(|i| i.blocked).collect()))?;
        d.set_item("_blocked", all())?;
        if infos.iter().any(|i| i.reachable.is_some()) {
            d.set_item(
                "reachable",
                array_bool(py, infos.iter().map(|i| i.reachable.unwrap_or(false)).collect()),
            )?;
            d.set_item(
                "_reachable",
                array_bool(py, infos.iter().map(|i| i.reachable.is_some()).collect()),
            )?;
        }
        let touch: Vec<bool> = infos.iter().flat_map(|i| i.outcome.touch.to_vec()).collect();
        let areas = touch.len() / n.max(1);
        d.set_item(
            "touch",
            PyArrayMethods::reshape(&numpy::PyArray1::from_vec(py, touch), [n, areas])?,
        )?;
        d.set_item("_touch", all())?;
        d.set_item(
            "palm_table",
            array_bool(py, infos.iter().map(|i| i.outcome.palm_table).collect()),
        )?;
        d.set_item("_palm_table", all())?;
        d.set_item(
            "t",
            numpy::PyArray1::from_vec(py, infos.iter().map(|i| i.t as i64).collect()),
        )?;
        d.set_item("_t", all())?;
    } else {
        let p: Vec<f32> = infos.iter().flat_map(perceived_values).collect();
        d.set_item("perceived", array_f32(py, p, &[n, 2, 2])?)?;
        d.set_item("_perceived", all())?;
        let seen: Vec<bool> = infos.iter().flat_map(seen_values).collect();
        d.set_item(
            "seen",
            PyArrayMethods::reshape(&numpy::PyArray1::from_vec(py, seen), [n, 2])?,
        )?;
        d.set_item("_seen", all())?;
    }
    Ok(d)
}

#[allow(clippy::too_many_arguments)]
fn spec(
    task: &str,
    run: Option<PathBuf>,
    reward: &str,
    objects: &str,
    preset: Option<&str>,
    ground_truth: bool,
    config: Option<&Bound<'_, PyDict>>,
    urdf: Option<PathBuf>,
    roles: Option<PathBuf>,
    sim_config: Option<PathBuf>,
) -> PyResult<Spec> {
    let reward = RewardKind::parse(reward).map_err(PyValueError::new_err)?;
    object_set(objects)?;
    if let Some(p) = preset {
        parse_preset(p).map_err(PyValueError::new_err)?;
    }
    let mut overrides = Vec::new();
    if let Some(c) = config {
        if task != "reach" {
            return Err(PyValueError::new_err(
                "config: only Reach takes settings (stage 3's keys, e.g. {\"max_steps\": 50})",
            ));
        }
        for (k, v) in c.iter() {
            let key: String = k
                .extract()
                .map_err(|_| PyValueError::new_err("config: keys must be strings (stage 3's keys)"))?;
            let value = if let Ok(b) = v.extract::<bool>() {
                b.to_string()
            } else if let Ok(i) = v.extract::<i64>() {
                i.to_string()
            } else if let Ok(f) = v.extract::<f64>() {
                format!("{f:?}")
            } else if let Ok(s) = v.extract::<String>() {
                format!("{s:?}")
            } else {
                let l = v.cast::<PyList>().map_err(|_| {
                    PyValueError::new_err(format!(
                        "config: {key}: a number, a bool, a string or a list of numbers"
                    ))
                })?;
                let nums = numbers(l.as_any(), &[l.len()], &format!("config: {key}"))?;
                format!(
                    "[{}]",
                    nums.iter().map(|v| format!("{v:?}")).collect::<Vec<_>>().join(", ")
                )
            };
            overrides.push((key, value));
        }
    }
    Ok(Spec {
        task: task.into(),
        run,
        reward,
        objects: objects.into(),
        preset: preset.map(String::from),
        ground_truth,
        overrides,
        urdf,
        roles,
        sim_config,
    })
}

/// One environment of a stage's task, stepped in Rust (wrapped by `within_reach.envs`).
#[pyclass(module = "within_reach")]
struct EnvCore {
    core: Core,
    spaces: Spaces,
}

impl EnvCore {
    fn observation<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let mut obs = Obs::default();
        self.core.observe(&mut obs);
        obs_py(py, obs, &self.spaces, None)
    }
}

#[pymethods]
impl EnvCore {
    /// `task`: "fixation", "hand_eye" or "reach"; see `within_reach.envs` for the arguments.
    #[new]
    #[pyo3(signature = (task, run=None, reward="robot", objects="seen", preset=None, ground_truth=true, config=None, urdf=None, roles=None, sim_config=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        task: &str,
        run: Option<PathBuf>,
        reward: &str,
        objects: &str,
        preset: Option<&str>,
        ground_truth: bool,
        config: Option<&Bound<'_, PyDict>>,
        urdf: Option<PathBuf>,
        roles: Option<PathBuf>,
        sim_config: Option<PathBuf>,
    ) -> PyResult<Self> {
        let s = spec(
            task,
            run,
            reward,
            objects,
            preset,
            ground_truth,
            config,
            urdf,
            roles,
            sim_config,
        )?;
        let core = s.build(py, 1)?.pop().expect("one core");
        Ok(EnvCore {
            spaces: core.spaces(),
            core,
        })
    }

    /// The observation and action spaces' bounds and shapes.
    fn spaces<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        spaces_dict(py, &self.spaces, self.core.kind())
    }

    /// Starts an episode; `seed` restarts the random stream. Returns (observation, info).
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>)> {
        let core = &mut self.core;
        let info = py.detach(|| core.reset(seed));
        Ok((self.observation(py)?, info_py(py, &info, self.core.kind())?))
    }

    /// One step. Returns (observation, reward, terminated, truncated, info).
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyAny>, f32, bool, bool, Bound<'py, PyDict>)> {
        let a = numbers(action, &[self.core.action_dim()], "action")?;
        let core = &mut self.core;
        let (s, info): (Step, Info) = py.detach(|| core.step(&a));
        Ok((
            self.observation(py)?,
            s.reward,
            s.terminated,
            s.truncated,
            info_py(py, &info, self.core.kind())?,
        ))
    }

    /// The overview camera's colour image (height, width, 3).
    fn render<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        world::overview(py, self.core.world())
    }

    /// A copy of the environment's world (the simulator as it is now).
    fn world(&self) -> PyWorld {
        PyWorld {
            world: self.core.world().clone(),
        }
    }

    /// A seed drawn from the core's own stream.
    fn draw_seed(&mut self) -> u64 {
        self.core.draw_seed()
    }

    /// Stage 3's settings as a dict (Reach only; None otherwise).
    fn reach_config<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        match &self.core {
            Core::Reach(c) => {
                let json = serde_json::to_string(c.config()).map_err(|e| PyValueError::new_err(e.to_string()))?;
                let m = py.import("json")?;
                Ok(Some(m.call_method1("loads", (json,))?))
            }
            Core::Head(_) => Ok(None),
        }
    }
}

/// `n` environments of one task, stepped in parallel in Rust with the GIL released; finished
/// environments reset at their next step (Gymnasium's next-step autoreset).
#[pyclass(module = "within_reach")]
struct VecEnvCore {
    cores: Vec<Core>,
    needs_reset: Vec<bool>,
    spaces: Spaces,
    kind: &'static str,
}

impl VecEnvCore {
    fn observations<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let mut obs = Obs::default();
        for c in &self.cores {
            c.observe(&mut obs);
        }
        obs_py(py, obs, &self.spaces, Some(self.cores.len()))
    }
}

#[pymethods]
impl VecEnvCore {
    #[new]
    #[pyo3(signature = (task, num_envs, run=None, reward="robot", objects="seen", preset=None, ground_truth=true, config=None, urdf=None, roles=None, sim_config=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        task: &str,
        num_envs: usize,
        run: Option<PathBuf>,
        reward: &str,
        objects: &str,
        preset: Option<&str>,
        ground_truth: bool,
        config: Option<&Bound<'_, PyDict>>,
        urdf: Option<PathBuf>,
        roles: Option<PathBuf>,
        sim_config: Option<PathBuf>,
    ) -> PyResult<Self> {
        if num_envs == 0 || num_envs > 4096 {
            return Err(PyValueError::new_err(format!(
                "num_envs: {num_envs}; expected 1 to 4096"
            )));
        }
        let s = spec(
            task,
            run,
            reward,
            objects,
            preset,
            ground_truth,
            config,
            urdf,
            roles,
            sim_config,
        )?;
        let cores = s.build(py, num_envs)?;
        Ok(VecEnvCore {
            spaces: cores[0].spaces(),
            kind: cores[0].kind(),
            needs_reset: vec![false; cores.len()],
            cores,
        })
    }

    #[getter]
    fn num_envs(&self) -> usize {
        self.cores.len()
    }

    fn spaces<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        spaces_dict(py, &self.spaces, self.kind)
    }

    /// Resets every environment; `seeds` (one per environment, or None each) restart their
    /// streams. Returns (observations, infos).
    #[pyo3(signature = (seeds=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seeds: Option<Vec<Option<u64>>>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>)> {
        let n = self.cores.len();
        let seeds = seeds.unwrap_or_else(|| vec![None; n]);
        if seeds.len() != n {
            return Err(PyValueError::new_err(format!(
                "seed: {} seeds for {n} environments",
                seeds.len()
            )));
        }
        let cores = &mut self.cores;
        let infos: Vec<Info> = py.detach(|| cores.par_iter_mut().zip(seeds).map(|(c, s)| c.reset(s)).collect());
        self.needs_reset.iter_mut().for_each(|r| *r = false);
        Ok((self.observations(py)?, infos_py(py, &infos, self.kind)?))
    }

    /// Steps every environment with its row of `actions` (num_envs, action_dim); an environment
    /// that ended at the previous step resets instead (its action ignored, reward 0). Returns
    /// (observations, rewards, terminations, truncations, infos).
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
    ) -> PyResult<(
        Bound<'py, PyAny>,
        Bound<'py, PyAny>,
        Bound<'py, PyAny>,
        Bound<'py, PyAny>,
        Bound<'py, PyDict>,
    )> {
        let n = self.cores.len();
        let ad = self.cores[0].action_dim();
        let a = numbers(actions, &[n, ad], "actions")?;
        let cores = &mut self.cores;
        let resets = &self.needs_reset;
        let out: Vec<(Step, Info)> = py.detach(|| {
            cores
                .par_iter_mut()
                .zip(a.par_chunks(ad))
                .zip(resets.par_iter())
                .map(|((c, a), &reset)| {
                    if reset {
                        (Step::default(), c.reset(None))
                    } else {
                        c.step(a)
                    }
                })
                .collect()
        });
        for (r, (s, _)) in self.needs_reset.iter_mut().zip(&out) {
            *r = s.terminated || s.truncated;
        }
        let infos: Vec<Info> = out.iter().map(|(_, i)| *i).collect();
        Ok((
            self.observations(py)?,
            array_f32(py, out.iter().map(|(s, _)| s.reward).collect(), &[n])?,
            array_bool(py, out.iter().map(|(s, _)| s.terminated).collect()),
            array_bool(py, out.iter().map(|(s, _)| s.truncated).collect()),
            infos_py(py, &infos, self.kind)?,
        ))
    }

    /// The overview image of environment `index`.
    #[pyo3(signature = (index=0))]
    fn render<'py>(&self, py: Python<'py>, index: usize) -> PyResult<Bound<'py, PyAny>> {
        let c = self.cores.get(index).ok_or_else(|| {
            PyValueError::new_err(format!("index: {index}; there are {} environments", self.cores.len()))
        })?;
        world::overview(py, c.world())
    }

    /// Seeds drawn from each environment's own stream.
    fn draw_seeds(&mut self) -> Vec<u64> {
        self.cores.iter_mut().map(Core::draw_seed).collect()
    }
}

#[pymodule]
fn _within_reach(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("Error", m.py().get_type::<error::Error>())?;
    m.add_class::<PyWorld>()?;
    m.add_class::<EnvCore>()?;
    m.add_class::<VecEnvCore>()?;
    m.add_class::<world::Reachability>()?;
    m.add_function(wrap_pyfunction!(world::oracle_palm_centre, m)?)?;
    m.add_function(wrap_pyfunction!(world::oracle_object_centre, m)?)?;
    m.add_function(wrap_pyfunction!(world::oracle_object, m)?)?;
    m.add_function(wrap_pyfunction!(world::oracle_overview, m)?)?;
    m.add_function(wrap_pyfunction!(world::oracle_project, m)?)?;
    m.add_function(wrap_pyfunction!(world::oracle_fixation_angles, m)?)?;
    Ok(())
}
