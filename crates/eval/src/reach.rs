//! Stage 3 measured with the simulator's geometry: the ground-truth label of each episode, the
//! paper's reaching performance and reachability prediction error (Fig. 4), and the reachability
//! map of the table (Fig. 5).

use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::thread;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use within_reach_sim::World;
use within_reach_sim::oracle::oracle;
use within_reach_sim::scene::{Colour, Object, ObjectKind, ObjectShape, TABLE_X, TABLE_Y};
use within_reach_stages::hand_eye::predict;
use within_reach_stages::reach::{EpisodeLabeller, Fixator, predict_reachable, run_greedy_episode};
use within_reach_stages::run_dir::{ReachArtifacts, files, read_csv};

use crate::fixation::{EvalError, csv_column, fixation_error};
use crate::ground_truth::{GroundTruth, GroundTruthConfig, ReachabilityGrid};
use crate::plot::{HeatMap, LinePlot, Reference, Region, Series, convex_hull, write_heat_map, write_line_plot_with};

/// The ground-truth labeller of stage-3 episodes: whether the palm can touch the object now on
/// the table, by the simulator's own kinematics ([`GroundTruth`]). Stateless between queries
/// (each search draws from a stream seeded by the labeller's seed and the object), so that a
/// resumed run gets the labels an uninterrupted one got.
#[derive(Clone)]
pub struct Labeller {
    pub gt: GroundTruth,
    seed: u64,
}

impl Labeller {
    /// Builds the ground truth's libraries for `world`'s robot (about 6 s on 2 cores).
    pub fn new(world: &World, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let gt = GroundTruth::build(world, &GroundTruthConfig::default(), &mut rng);
        Labeller { gt, seed }
    }

    /// The labeller of a stage-3 run trained from the stream `run_seed` (its seed, drawn apart
    /// from the run's own stream): `train reach`, its `--resume` and the pipeline's stage 3 label
    /// with it, so a resumed run's labels are the uninterrupted one's.
    pub fn for_run(world: &World, run_seed: u64) -> Self {
        Labeller::new(world, run_seed ^ 0x6774)
    }

    /// Whether the object on the table of `world` is within reach (`false` without an object).
    pub fn label(&mut self, world: &World) -> bool {
        match oracle(world).object() {
            Some(o) => {
                let mut w = world.clone();
                w.place_object(None);
                let mut h = self.seed;
                for v in o.position.iter().chain(&o.size) {
                    h = (h ^ v.to_bits() as u64).wrapping_mul(0x0100_0000_01B3);
                }
                let mut rng = ChaCha8Rng::seed_from_u64(h);
                self.gt.witness(&w, o, &mut rng).is_some()
            }
            None => false,
        }
    }
}

/// A [`Labeller`] on a thread of its own: [`EpisodeLabeller::ask`] hands it a copy of the world
/// and returns, [`EpisodeLabeller::answer`] waits for its label, so the ground truth's search
/// runs beside the episode's steps. The labels are [`Labeller::label`]'s, in order: a label
/// depends on the labeller's seed and the object only.
pub struct BackgroundLabeller {
    questions: Option<mpsc::Sender<World>>,
    answers: mpsc::Receiver<bool>,
    worker: Option<thread::JoinHandle<()>>,
}

impl BackgroundLabeller {
    pub fn new(mut labeller: Labeller) -> Self {
        let (questions, asked) = mpsc::channel::<World>();
        let (answered, answers) = mpsc::channel();
        let worker = thread::Builder::new()
            .name("ground-truth labeller".into())
            .spawn(move || {
                for world in asked {
                    if answered.send(labeller.label(&world)).is_err() {
                        break;
                    }
                }
            })
            .expect("a thread for the labeller");
        BackgroundLabeller {
            questions: Some(questions),
            answers,
            worker: Some(worker),
        }
    }
}

impl EpisodeLabeller for BackgroundLabeller {
    fn ask(&mut self, world: &World) {
        let sent = self.questions.as_ref().is_some_and(|q| q.send(world.clone()).is_ok());
        assert!(sent, "the labeller's thread ended early");
    }

    fn answer(&mut self) -> bool {
        self.answers
            .recv()
            .expect("the labeller's thread answers every question")
    }
}

impl Drop for BackgroundLabeller {
    fn drop(&mut self) {
        // closing the questions ends the worker's loop once it has answered what it was asked
        self.questions = None;
        if let Some(w) = self.worker.take() {
            let _ = w.join();
        }
    }
}

/// [`evaluate_greedy`]'s placements in a run's evaluation and in `within-reach eval reach`, and
/// their seed.
pub const GREEDY_EPISODES: usize = 1000;
pub const GREEDY_SEED: u64 = 77;

/// A joint this close to a limit (radians) counts as at it ([`GreedyEpisode::joints_at_limit`]).
pub const AT_LIMIT_RAD: f32 = 0.01;

/// One episode of the trained reaching policy without exploration noise ([`evaluate_greedy`]).
#[derive(Debug, Clone, Serialize)]
pub struct GreedyEpisode {
    /// The object's centre on the table, metres.
    pub position: [f32; 3],
    pub kind: ObjectKind,
    /// The ground truth's verdict.
    pub reachable: bool,
    pub touched: bool,
    pub steps: usize,
    /// Steps after which the arm stood exactly where it stood before (a refused command or a
    /// command clamped away at the joint limits).
    pub stalled_steps: usize,
    /// Steps that ended with a finger on the object.
    pub finger_object_steps: usize,
    /// The palm centre's distance to the object's centre at the end, and the least over the
    /// episode (q0 included), metres.
    pub palm_distance_m: f32,
    pub min_palm_distance_m: f32,
    /// Arm joints within [`AT_LIMIT_RAD`] of a limit at the end.
    pub joints_at_limit: usize,
    /// The robot's own view of the end: `|f_eta(q_robot) - q_cam_fix|`, radians (eq. (10)'s
    /// distance).
    pub gaze_error_rad: f32,
    /// pi_fix's fixation error before the arm moves: the object centre's distance from the
    /// image centre in the worse eye, pixels (40 outside an image).
    pub fixation_px: f32,
}

/// The trained reaching policy without exploration noise or learning on fresh placements
/// (`within-reach eval reach`), each labelled by the ground truth.
#[derive(Debug, Clone, Serialize)]
pub struct GreedyEval {
    pub episodes: usize,
    /// The placements' seed (the fixations and the labels draw from streams derived from it).
    pub seed: u64,
    /// Placements the ground truth calls within reach, and those of them touched.
    pub reachable: usize,
    pub touched_reachable: usize,
    /// `touched_reachable / reachable`: the reaching performance without noise.
    pub success: f64,
    /// Placements called out of reach that were touched all the same (the truth's missed
    /// witnesses).
    pub touched_unreachable: usize,
    /// Median steps of the touched episodes (0 without any).
    pub median_steps_touched: usize,
    pub per_episode: Vec<GreedyEpisode>,
}

impl GreedyEval {
    /// The reachable placements that were not touched.
    pub fn misses(&self) -> impl Iterator<Item = &GreedyEpisode> {
        self.per_episode.iter().filter(|e| e.reachable && !e.touched)
    }
}

/// Runs the policy of the stage-3 artefacts `art` without noise ([`run_greedy_episode`]) on
/// `episodes` random objects of the run's object set. The objects come from the stream `seed`
/// alone, so two runs' policies evaluated with the same seed meet the same objects; pi_fix's start
/// searches draw from a second stream and the ground truth's searches from a third.
pub fn evaluate_greedy(
    world: &World,
    art: &mut ReachArtifacts,
    episodes: usize,
    seed: u64,
) -> Result<GreedyEval, EvalError> {
    let mut labeller = Labeller::new(world, seed ^ 0x6774);
    let mut placements = ChaCha8Rng::seed_from_u64(seed);
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xF1C5);
    let mut task = art.stage1.run.fixation.head_task(world);
    let limits = world.arm_limits();
    let mut per_episode = Vec::with_capacity(episodes);
    for _ in 0..episodes {
        let object = Object::random(art.run.reach.object_set, &mut placements);
        let mut fixator = Fixator {
            config: &art.stage1.run.fixation,
            policy: &mut art.stage1.policy,
            localiser: &mut art.stage1.localiser,
        };
        let (mut stalled, mut finger_object, mut min_palm) = (0, 0, f32::INFINITY);
        let mut last_angles: Option<Vec<f32>> = None;
        let mut start: Option<([f32; 3], f32)> = None;
        let (touched, steps) = run_greedy_episode(
            &art.run.reach,
            &mut task,
            &mut fixator,
            &mut art.agent,
            object,
            &mut rng,
            |w| {
                min_palm = min_palm.min(palm_distance(w));
                if start.is_none() {
                    // the world after the fixation, the arm at q0: no step yet
                    start = Some((w.head_angles(), fixation_error(w).0));
                    last_angles = Some(w.arm_angles());
                    return;
                }
                finger_object += usize::from(w.touch().finger_object);
                let a = w.arm_angles();
                stalled += usize::from(last_angles.as_ref() == Some(&a));
                last_angles = Some(a);
            },
        )
        .map_err(|e| EvalError::RunDir(e.into()))?;
        let w = &task.world;
        let (q_cam, fixation_px) = start.expect("the episode shows its start");
        let q = w.arm_angles();
        let virt = predict(&mut art.stage2.f_eta, &q);
        let o = oracle(w).object().expect("an object on the table").clone();
        per_episode.push(GreedyEpisode {
            position: o.position,
            kind: o.kind,
            reachable: labeller.label(w),
            touched,
            steps,
            stalled_steps: stalled,
            finger_object_steps: finger_object,
            palm_distance_m: palm_distance(w),
            min_palm_distance_m: min_palm,
            joints_at_limit: q
                .iter()
                .zip(&limits)
                .filter(|(v, [lo, hi])| **v - lo < AT_LIMIT_RAD || hi - **v < AT_LIMIT_RAD)
                .count(),
            gaze_error_rad: virt
                .iter()
                .zip(&q_cam)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f32>()
                .sqrt(),
            fixation_px,
        });
    }
    let reachable = per_episode.iter().filter(|e| e.reachable).count();
    let touched_reachable = per_episode.iter().filter(|e| e.reachable && e.touched).count();
    let mut steps: Vec<usize> = per_episode.iter().filter(|e| e.touched).map(|e| e.steps).collect();
    steps.sort_unstable();
    Ok(GreedyEval {
        episodes,
        seed,
        reachable,
        touched_reachable,
        success: touched_reachable as f64 / reachable.max(1) as f64,
        touched_unreachable: per_episode.iter().filter(|e| !e.reachable && e.touched).count(),
        median_steps_touched: steps.get(steps.len() / 2).copied().unwrap_or(0),
        per_episode,
    })
}

/// The palm centre's distance to the object's centre, metres.
fn palm_distance(world: &World) -> f32 {
    let o = oracle(world);
    o.object_centre()
        .map_or(f32::INFINITY, |c| (o.palm_centre() - c).length())
}

/// Per-episode columns of a stage-3 `metrics.csv` needed for Fig. 4.
#[derive(Debug, Clone, Default)]
pub struct ReachLog {
    pub success: Vec<bool>,
    pub reachable: Vec<Option<bool>>,
    pub predicted: Vec<f64>,
}

/// Reads the columns of `dir/metrics.csv` that Fig. 4 needs.
pub fn read_reach_log(dir: &Path) -> Result<ReachLog, EvalError> {
    let path = dir.join(files::METRICS);
    let (header, rows) = read_csv(&path)?;
    let col = |name: &str| csv_column(&header, name, &path);
    let (s, r, p) = (col("success")?, col("reachable")?, col("predicted")?);
    let mut log = ReachLog::default();
    for row in &rows {
        let get = |i: usize| row.get(i).copied().unwrap_or(f64::NAN);
        log.success.push(get(s) > 0.5);
        log.reachable.push(get(r).is_finite().then(|| get(r) > 0.5));
        log.predicted.push(get(p));
    }
    Ok(log)
}

/// The centres (x, y) of the cells that a run's `fig5.csv` (as [`write_reach_map`] writes it)
/// calls out of reach: the ground truth's border, for the diagnostics that split stage 3's
/// placements by their distance to it (the `reach_regions` and `border_witness` examples).
pub fn read_out_of_reach_cells(path: &Path) -> Result<Vec<(f64, f64)>, EvalError> {
    let (header, rows) = read_csv(path)?;
    let col = |name: &str| csv_column(&header, name, path);
    let (x, y, r) = (col("x")?, col("y")?, col("reachable")?);
    Ok(rows
        .iter()
        .filter(|row| row.get(r).is_some_and(|&v| v < 0.5))
        .map(|row| (row[x], row[y]))
        .collect())
}

/// Distance from `p` to the nearest of `cells`, in their units (infinite when there are none).
pub fn nearest_distance(cells: &[(f64, f64)], p: (f64, f64)) -> f64 {
    cells
        .iter()
        .map(|c| ((c.0 - p.0).powi(2) + (c.1 - p.1).powi(2)).sqrt())
        .fold(f64::INFINITY, f64::min)
}

/// The paper's two figures over a span of episodes.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct ReachFigures {
    /// Share of ground-truth-reachable objects touched.
    pub reaching_performance: f64,
    /// Share of episodes where Re_alpha's prediction (P > 1/2) disagrees with ground truth.
    pub prediction_error: f64,
    /// Episodes in the span with a label.
    pub labelled: usize,
    pub reachable: usize,
    /// Episodes that touched an object the ground truth calls out of reach: witnesses its
    /// searches missed (the truth's own false negatives, a handful per run).
    pub touched_unreachable: usize,
}

impl ReachLog {
    /// Appends one episode as it ends (for running figures during training).
    pub fn push(&mut self, m: &within_reach_stages::reach::ReachEpisode) {
        self.success.push(m.success);
        self.reachable.push(m.reachable);
        self.predicted.push(m.predicted as f64);
    }

    /// The figures over episodes `range`.
    pub fn figures(&self, range: std::ops::Range<usize>) -> ReachFigures {
        let (mut reach, mut touched, mut wrong, mut labelled, mut missed) = (0, 0, 0, 0, 0);
        for i in range {
            let Some(r) = self.reachable[i] else { continue };
            labelled += 1;
            if r {
                reach += 1;
                touched += self.success[i] as usize;
            } else {
                missed += self.success[i] as usize;
            }
            wrong += ((self.predicted[i] > 0.5) != r) as usize;
        }
        ReachFigures {
            reaching_performance: touched as f64 / reach.max(1) as f64,
            prediction_error: wrong as f64 / labelled.max(1) as f64,
            labelled,
            reachable: reach,
            touched_unreachable: missed,
        }
    }

    /// The figures over the last 10% of the episodes (how the paper's Fig. 4 ends).
    pub fn last10(&self) -> ReachFigures {
        let n = self.success.len();
        self.figures(n - n.div_ceil(10).min(n)..n)
    }

    /// Fig. 4's curves: reaching performance and prediction error (percent) in consecutive
    /// windows of `window` episodes, at the windows' last episode.
    pub fn curves(&self, window: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let (mut x, mut perf, mut err) = (Vec::new(), Vec::new(), Vec::new());
        let n = self.success.len();
        let w = window.max(1);
        let mut start = 0;
        while start < n {
            let end = (start + w).min(n);
            let f = self.figures(start..end);
            x.push(end as f64);
            perf.push(100.0 * f.reaching_performance);
            err.push(100.0 * f.prediction_error);
            start = end;
        }
        (x, perf, err)
    }
}

/// The paper's own figures, Fig. 4's dashed reference lines (Section III: reaching performance
/// converges to about 95%, the reachability prediction error falls below 10%).
pub fn fig4_references() -> Vec<Reference> {
    vec![paper_reaching(), Reference::new(10.0, "paper <10%")]
}

/// The paper's reaching performance, about 95% (Section III), as a reference line.
pub fn paper_reaching() -> Reference {
    Reference::new(95.0, "paper ~95%")
}

/// Fig. 4 of one run: `fig4.png/.svg` and `fig4.csv` in `dir`, from `dir/metrics.csv`, with the
/// paper's figures as reference lines ([`fig4_references`]).
pub fn write_reach_curves(dir: &Path) -> Result<PathBuf, EvalError> {
    let log = read_reach_log(dir)?;
    let window = (log.success.len() / 40).max(10);
    let (x, perf, err) = log.curves(window);
    let mut csv = String::from("episode,reaching_performance_pct,prediction_error_pct\n");
    for i in 0..x.len() {
        csv.push_str(&format!("{},{:.3},{:.3}\n", x[i], perf[i], err[i]));
    }
    within_reach_learn::checkpoint::atomic_write(&dir.join("fig4.csv"), csv.as_bytes()).map_err(|e| {
        EvalError::Data {
            path: dir.join("fig4.csv").display().to_string(),
            message: e.to_string(),
        }
    })?;
    let stem = dir.join("fig4");
    write_line_plot_with(
        &stem,
        &LinePlot {
            title: "Reaching performance and reachability prediction error",
            x_label: "episode",
            y_label: "%",
            series: vec![
                Series {
                    label: format!("reaching performance (windows of {window})"),
                    x: x.clone(),
                    y: perf,
                    band: None,
                },
                Series {
                    label: format!("prediction error (windows of {window})"),
                    x,
                    y: err,
                    band: None,
                },
            ],
            y_range: Some((0.0, 100.0)),
        },
        &fig4_references(),
    )?;
    Ok(stem.with_extension("png"))
}

/// Fig. 5's numbers: Re_alpha's probability over a grid of table positions after fixating an
/// object there with pi_fix, the ground truth on the same grid, and their agreement.
#[derive(Debug, Clone, Serialize)]
pub struct ReachMap {
    pub nx: usize,
    pub ny: usize,
    pub cell: f32,
    pub probability: Vec<f32>,
    pub reachable: Vec<bool>,
    /// Intersection over union of the predicted (P > 1/2) and true reachable cells.
    pub iou: f64,
    /// Share of cells where prediction and truth disagree.
    pub error: f64,
    /// Per cell, the share of random seen objects (6-10 cm across, 6-12 cm tall: what stage 3
    /// trained on) standing at its centre that are reachable.
    pub seen_share: Vec<f32>,
    /// IoU of the predicted cells and those where at least half the seen objects are reachable:
    /// the truth a predictor of the gaze alone can learn, since a larger object is touched from
    /// farther away (EXPERIMENTS.md, "Fig. 5: the map's object against the trained objects").
    pub iou_seen: f64,
}

/// The object Fig. 5 is drawn for: a 6 cm red cube (a seen colour and shape).
pub fn map_object() -> (ObjectKind, [f32; 3]) {
    (
        ObjectKind {
            shape: ObjectShape::Box,
            colour: Colour::Red,
        },
        [0.03, 0.03, 0.03],
    )
}

/// Computes Fig. 5's map on a grid of `cell` metres over the table, with `objects` random seen
/// objects per cell for the seen objects' truth.
pub fn reach_map(
    world: &World,
    art: &mut ReachArtifacts,
    labeller: &Labeller,
    cell: f32,
    objects: usize,
    seed: u64,
) -> ReachMap {
    let (kind, size) = map_object();
    let truth = ReachabilityGrid::compute(&labeller.gt, world, kind, size, cell, seed);
    let (nx, ny) = (truth.nx, truth.ny);
    let fix_cfg = art.stage1.run.fixation.clone();
    let mut task = fix_cfg.head_task(world);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut probability = Vec::with_capacity(nx * ny);
    for iy in 0..ny {
        for ix in 0..nx {
            let (x, y) = truth.centre(ix, iy);
            let object = within_reach_sim::scene::Object::on_table(kind, size, x, y, 0.0);
            let mut fixator = Fixator {
                config: &fix_cfg,
                policy: &mut art.stage1.policy,
                localiser: &mut art.stage1.localiser,
            };
            let q_cam = fixator.fixate_object(&mut task, object, &mut rng);
            probability.push(predict_reachable(&mut art.re_alpha, &q_cam));
        }
    }
    let (mut inter, mut union, mut wrong) = (0usize, 0usize, 0usize);
    for (p, &r) in probability.iter().zip(&truth.reachable) {
        let pr = *p > 0.5;
        inter += (pr && r) as usize;
        union += (pr || r) as usize;
        wrong += (pr != r) as usize;
    }
    let seen_share = ReachabilityGrid::seen_objects_share(&labeller.gt, world, cell, objects, seed ^ 0x5EE7);
    let (mut inter_seen, mut union_seen) = (0usize, 0usize);
    for (p, &s) in probability.iter().zip(&seen_share) {
        let (pr, r) = (*p > 0.5, s >= SEEN_REACHABLE_SHARE);
        inter_seen += (pr && r) as usize;
        union_seen += (pr || r) as usize;
    }
    ReachMap {
        seen_share,
        iou_seen: if union_seen == 0 {
            1.0
        } else {
            inter_seen as f64 / union_seen as f64
        },
        nx,
        ny,
        cell,
        probability,
        reachable: truth.reachable.clone(),
        iou: if union == 0 { 1.0 } else { inter as f64 / union as f64 },
        error: wrong as f64 / (nx * ny).max(1) as f64,
    }
}

/// A cell is reachable for the trained objects when at least this share of random seen objects
/// placed there is ([`ReachMap::iou_seen`]).
pub const SEEN_REACHABLE_SHARE: f32 = 0.5;

/// Fig. 5: `fig5.png/.svg` and `fig5.csv` in `dir`, with the hull of `hand_xy` (the hand's
/// positions seen in stage 2, on the table plane).
pub fn write_reach_map(dir: &Path, map: &ReachMap, hand_xy: &[(f64, f64)]) -> Result<PathBuf, EvalError> {
    let mut csv = String::from("x,y,probability,reachable,seen_reachable_share\n");
    for iy in 0..map.ny {
        for ix in 0..map.nx {
            let k = iy * map.nx + ix;
            let x = TABLE_X[0] + (ix as f32 + 0.5) * map.cell;
            let y = TABLE_Y[0] + (iy as f32 + 0.5) * map.cell;
            csv.push_str(&format!(
                "{x:.3},{y:.3},{:.4},{},{:.4}\n",
                map.probability[k], map.reachable[k] as u8, map.seen_share[k]
            ));
        }
    }
    within_reach_learn::checkpoint::atomic_write(&dir.join("fig5.csv"), csv.as_bytes()).map_err(|e| {
        EvalError::Data {
            path: dir.join("fig5.csv").display().to_string(),
            message: e.to_string(),
        }
    })?;
    let stem = dir.join("fig5");
    let title = format!("Predicted reachability (IoU with ground truth {:.2})", map.iou);
    write_heat_map(
        &stem,
        &HeatMap {
            title: &title,
            x_range: (TABLE_X[0] as f64, TABLE_X[1] as f64),
            y_range: (TABLE_Y[0] as f64, TABLE_Y[1] as f64),
            nx: map.nx,
            ny: map.ny,
            values: map.probability.iter().map(|&p| p as f64).collect(),
            regions: vec![
                Region::truth(map.reachable.clone(), "ground-truth border (the map's object)"),
                Region::other_truth(
                    map.seen_share.iter().map(|&v| v >= SEEN_REACHABLE_SHARE).collect(),
                    "border for the trained objects (half of them reachable)",
                ),
            ],
            polygon: (!hand_xy.is_empty()).then(|| convex_hull(hand_xy)),
            value_label: "P(reachable)",
        },
    )?;
    Ok(stem.with_extension("png"))
}
