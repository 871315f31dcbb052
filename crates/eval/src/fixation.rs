//! Stage 1 measured with the simulator's geometry: where the object really is in both images at
//! the end of a fixation, on the seen objects and on the held-out shapes/colours; the oracle
//! localiser for the noiseless-reward comparison of ref. \[11\]; the learning-curve figure.

use std::path::{Path, PathBuf};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use within_reach_sim::oracle::{Label, oracle};
use within_reach_sim::{GreyImage, ObjectSet, Side, World};
use within_reach_stages::fixation::run_policy_episode;
use within_reach_stages::perception::ObjectLocaliser;
use within_reach_stages::run_dir::{FixationArtifacts, RunDirError, files, read_csv};

use crate::plot::{LinePlot, PlotError, Series, write_line_plot};

/// Pixel error charged for an object that is outside an image at the end (half the diagonal of
/// a 64 x 64 image: as far as a visible object can be).
pub const MISS_PX: f32 = 45.25;

/// The noiseless localiser: the projection of the object's centre into each image, `None` when
/// it falls outside the image or behind the camera. Only for the comparison of ref. \[11\] and for
/// tests; the method's localiser is [`within_reach_stages::perception::AnomalyLocaliser`].
#[derive(Debug, Clone, Copy, Default)]
pub struct OracleLocaliser;

impl ObjectLocaliser for OracleLocaliser {
    fn locate(&mut self, world: &World, left: &GreyImage, _right: &GreyImage) -> [Option<[f32; 2]>; 2] {
        let o = oracle(world);
        let Some(c) = o.object_centre() else {
            return [None, None];
        };
        let (w, h) = (left.width as f32, left.height as f32);
        Side::BOTH.map(|side| {
            o.project(side, c)
                .filter(|&[u, v]| (0.0..w).contains(&u) && (0.0..h).contains(&v))
        })
    }
}

/// Distance of the object's projected centre from the image centre, worse eye (`MISS_PX` when
/// outside an image), and the same for the centroid of the object's visible pixels.
pub fn fixation_error(world: &World) -> (f32, f32) {
    let o = oracle(world);
    let cfg = world.config();
    let (w, h) = (cfg.image_width, cfg.image_height);
    let centre = [w as f32 / 2.0, h as f32 / 2.0];
    let dist = |p: [f32; 2]| ((p[0] - centre[0]).powi(2) + (p[1] - centre[1]).powi(2)).sqrt();
    let inside = |p: &[f32; 2]| (0.0..w as f32).contains(&p[0]) && (0.0..h as f32).contains(&p[1]);
    let (mut proj_err, mut centroid_err) = (0.0f32, 0.0f32);
    for side in Side::BOTH {
        let p = o.object_centre().and_then(|c| o.project(side, c)).filter(inside);
        proj_err = proj_err.max(p.map_or(MISS_PX, dist).min(MISS_PX));
        let (mut k, mut su, mut sv) = (0.0f32, 0.0f32, 0.0f32);
        for (idx, l) in o.labels(side).iter().enumerate() {
            if *l == Label::Object {
                k += 1.0;
                su += (idx % w) as f32 + 0.5;
                sv += (idx / w) as f32 + 0.5;
            }
        }
        let e = if k > 0.0 {
            dist([su / k, sv / k]).min(MISS_PX)
        } else {
            MISS_PX
        };
        centroid_err = centroid_err.max(e);
    }
    (proj_err, centroid_err)
}

/// Figures over one object set.
#[derive(Debug, Clone, Serialize)]
pub struct SetEval {
    pub episodes: usize,
    /// Share of episodes ending with the projected centre within 2 px of both image centres.
    pub success: f64,
    pub median_px: f64,
    pub p90_px: f64,
    pub median_steps: f64,
    /// As `success`, for the centroid of the object's visible pixels (what the anomaly map sees).
    pub success_centroid: f64,
    pub median_centroid_px: f64,
}

/// `within-reach eval fixation` (JSON keys as printed).
#[derive(Debug, Clone, Serialize)]
pub struct FixationEval {
    pub success_seen: f64,
    pub success_unseen: f64,
    pub median_px_seen: f64,
    pub median_px_unseen: f64,
    pub p90_px_seen: f64,
    pub p90_px_unseen: f64,
    pub median_steps_seen: f64,
    pub median_steps_unseen: f64,
    pub seen: SetEval,
    pub unseen: SetEval,
}

/// The `q`-quantile (nearest rank) of sorted values.
pub fn quantile(sorted: &[f32], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted[i] as f64
}

/// Runs pi_fix with the robot's own termination rule on `episodes` placements of `set` (held-out
/// placements: the stream of `seed`, not the training one) and measures the end of each.
pub fn evaluate_set(world: &World, art: &mut FixationArtifacts, set: ObjectSet, episodes: usize, seed: u64) -> SetEval {
    let cfg = &art.run.fixation;
    let mut task = cfg.head_task(world);
    task.config.object_set = set;
    task.rest_arm();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut proj, mut centroid, mut steps) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..episodes {
        let n = run_policy_episode(cfg, &mut task, &mut art.policy, &mut art.localiser, &mut rng);
        let (p, c) = fixation_error(&task.world);
        proj.push(p);
        centroid.push(c);
        steps.push(n as f32);
    }
    for v in [&mut proj, &mut centroid, &mut steps] {
        v.sort_by(f32::total_cmp);
    }
    let share = |v: &[f32]| v.iter().filter(|&&e| e <= 2.0).count() as f64 / v.len().max(1) as f64;
    SetEval {
        episodes,
        success: share(&proj),
        median_px: quantile(&proj, 0.5),
        p90_px: quantile(&proj, 0.9),
        median_steps: quantile(&steps, 0.5),
        success_centroid: share(&centroid),
        median_centroid_px: quantile(&centroid, 0.5),
    }
}

/// Both object sets (seeds `seed` and `seed + 1`).
pub fn evaluate_fixation(world: &World, art: &mut FixationArtifacts, episodes: usize, seed: u64) -> FixationEval {
    let seen = evaluate_set(world, art, ObjectSet::Seen, episodes, seed);
    let unseen = evaluate_set(world, art, ObjectSet::Unseen, episodes, seed.wrapping_add(1));
    FixationEval {
        success_seen: seen.success,
        success_unseen: unseen.success,
        median_px_seen: seen.median_px,
        median_px_unseen: unseen.median_px,
        p90_px_seen: seen.p90_px,
        p90_px_unseen: unseen.p90_px,
        median_steps_seen: seen.median_steps,
        median_steps_unseen: unseen.median_steps,
        seen,
        unseen,
    }
}

/// What can go wrong reading a run or drawing its figures.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    #[error(transparent)]
    RunDir(#[from] RunDirError),
    #[error(transparent)]
    Plot(#[from] PlotError),
    #[error("{path}: {message}")]
    Data { path: String, message: String },
    #[error(transparent)]
    Sim(#[from] within_reach_sim::SimError),
}

/// The index of column `name` in the `header` of the CSV file at `path`, or an error naming both.
pub fn csv_column(header: &[String], name: &str, path: &Path) -> Result<usize, EvalError> {
    header.iter().position(|h| h == name).ok_or_else(|| EvalError::Data {
        path: path.display().to_string(),
        message: format!("no `{name}` column"),
    })
}

/// Moving average of `values` over `window` entries (shorter at the start).
pub fn moving_average(values: &[f64], window: usize) -> Vec<f64> {
    let w = window.max(1);
    let mut out = Vec::with_capacity(values.len());
    let mut sum = 0.0;
    for (i, v) in values.iter().enumerate() {
        sum += v;
        if i >= w {
            sum -= values[i - w];
        }
        out.push(sum / (i + 1).min(w) as f64);
    }
    out
}

/// Stage 1's learning curves from `dir/metrics.csv`: `learning_curve.png/.svg` (the robot's own
/// success rate and final perceived error, moving averages). Returns the PNG's path.
pub fn write_fixation_curves(dir: &Path) -> Result<PathBuf, EvalError> {
    write_policy_curves(
        dir,
        "Stage 1: object fixation while learning (the robot's own perception)",
    )
}

/// The learning curves of a head-fixation stage's `dir/metrics.csv` (stages 1 and 2), titled
/// `title`.
pub fn write_policy_curves(dir: &Path, title: &str) -> Result<PathBuf, EvalError> {
    let path = dir.join(files::METRICS);
    let (header, rows) = read_csv(&path)?;
    let col = |name: &str| csv_column(&header, name, &path);
    let (ep, succ, err) = (col("episode")?, col("perceived_success")?, col("perceived_error_px")?);
    let x: Vec<f64> = rows.iter().map(|r| r[ep] + 1.0).collect();
    let window = (rows.len() / 25).max(10);
    let s: Vec<f64> = rows.iter().map(|r| 100.0 * r[succ]).collect();
    let e: Vec<f64> = rows.iter().map(|r| r[err]).collect();
    let stem = dir.join(files::CURVE);
    write_line_plot(
        &stem,
        &LinePlot {
            title,
            x_label: "episode",
            y_label: "% or px",
            series: vec![
                Series {
                    label: format!("perceived success, % (moving mean of {window})"),
                    x: x.clone(),
                    y: moving_average(&s, window),
                    band: None,
                },
                Series {
                    label: format!("final perceived error, px (moving mean of {window})"),
                    x,
                    y: moving_average(&e, window),
                    band: None,
                },
            ],
            y_range: Some((0.0, 100.0)),
        },
    )?;
    Ok(stem.with_extension("png"))
}
