//! `within-reach eval`: a whole run's summary and figures again, or one stage's directory.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use within_reach_eval::summary::{EvalOptions, Summary};
use within_reach_stages::hand_eye::FEW_PAIRS;

use crate::common::BodyArgs;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// A directory written by `within-reach run`.
    dir: Option<PathBuf>,
    /// The tiny evaluation (a few episodes: seconds) instead of the one the run recorded in its
    /// `evaluation.json`.
    #[arg(long)]
    fast: bool,
    #[command(subcommand)]
    stage: Option<Stage>,
    #[command(flatten)]
    body: BodyArgs,
}

#[derive(Debug, clap::Subcommand)]
enum Stage {
    /// Stage 1: success and pixel error on held-out placements, seen and unseen objects.
    Fixation {
        /// A directory written by `within-reach train fixation`.
        dir: PathBuf,
        /// Episodes per object set.
        #[arg(long, default_value_t = 200)]
        episodes: usize,
        /// Seed of the held-out placements.
        #[arg(long, default_value_t = 1_000_003)]
        seed: u64,
        /// Print one JSON object instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Stage 2: f_eta's error against the true fixation angles of the hand, fixation success.
    HandEye {
        /// A directory written by `within-reach train hand-eye`.
        dir: PathBuf,
        /// Held-out hand-fixation episodes.
        #[arg(long, default_value_t = 200)]
        episodes: usize,
        /// Held-out arm poses for f_eta, inside the domain and as many outside.
        #[arg(long, default_value_t = 1000)]
        poses: usize,
        /// Seed of the held-out poses and episodes.
        #[arg(long, default_value_t = 1_000_003)]
        seed: u64,
        /// Half-width (radians) of the domain to evaluate on, around the run's arm centre,
        /// instead of the run's own domain (poses and episodes are drawn from it), e.g. 0.5 to
        /// compare runs trained on different domains on the same poses.
        #[arg(long)]
        half_width: Option<f32>,
        /// Print one JSON object instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Stage 3: the trained policy without exploration noise or learning on fresh placements,
    /// each labelled by the ground truth: the reaching performance without noise, and what the
    /// misses look like.
    Reach {
        /// A directory written by `within-reach train reach` (a run's `reach/`).
        dir: PathBuf,
        /// Placements (the ground truth calls about three in ten of them reachable).
        #[arg(long, default_value_t = within_reach_eval::reach::GREEDY_EPISODES)]
        episodes: usize,
        /// Seed of the placements: runs evaluated with the same seed meet the same objects (a
        /// run's `summary.json` and `greedy.json` are of the defaults).
        #[arg(long, default_value_t = within_reach_eval::reach::GREEDY_SEED)]
        seed: u64,
        /// Also list every reachable placement that was not touched.
        #[arg(long)]
        misses: bool,
        /// Print one JSON object (every episode) instead of a table.
        #[arg(long)]
        json: bool,
    },
}

pub fn run(args: Args) -> Result<()> {
    match args.stage {
        None => {
            let dir = args.dir.context(
                "expected a run directory (`within-reach eval DIR`) or a stage (`within-reach eval fixation DIR`)",
            )?;
            let world = args.body.world_of(&dir)?;
            let fast = args.fast.then(EvalOptions::tiny);
            let s = within_reach_run::pipeline::evaluate(&dir, &world, fast.as_ref(), &mut |p| {
                if let within_reach_run::Progress::Warning(w) = p {
                    eprintln!("warning: {w}");
                }
            })?;
            print_summary(&dir, &s);
            Ok(())
        }
        Some(Stage::Fixation {
            dir,
            episodes,
            seed,
            json,
        }) => fixation(&args.body, &dir, episodes, seed, json),
        Some(Stage::HandEye {
            dir,
            episodes,
            poses,
            seed,
            half_width,
            json,
        }) => hand_eye(&args.body, &dir, episodes, poses, seed, half_width, json),
        Some(Stage::Reach {
            dir,
            episodes,
            seed,
            misses,
            json,
        }) => reach(&args.body, &dir, episodes, seed, misses, json),
    }
}

/// Prints a run's headline figures beside the paper's.
pub fn print_summary(dir: &Path, s: &Summary) {
    println!("run {}:", dir.display());
    println!("  figure                                   this run    paper");
    println!(
        "  stage 1: fixation success, unseen objects {:>7.1}%    (ref. [11]: similar to seen)",
        100.0 * s.fixation_success_unseen
    );
    println!(
        "  stage 2: f_eta median error               {:>7.2} deg",
        s.f_eta_median_deg
    );
    println!(
        "  stage 3: reaching performance (last 10%)  {:>7.1}%    ~95%",
        100.0 * s.reaching_performance
    );
    println!(
        "  stage 3: reachability prediction error    {:>7.1}%    <10%",
        100.0 * s.reachability_prediction_error
    );
    if let (Some(g), Some(n)) = (s.reaching_without_noise, s.reachable_without_noise) {
        println!(
            "  stage 3: reaching without noise           {:>7.1}%    (of {n} reachable placements, greedy.json)",
            100.0 * g
        );
    }
    println!(
        "  Fig. 5: IoU predicted / true reachable    {:>7.2}",
        s.reachability_map_iou
    );
    if let Some(iou) = s.reachability_map_iou_seen_objects {
        println!("  Fig. 5: IoU, truth of the seen objects    {iou:>7.2}");
    }
    println!(
        "  episodes (stages 1/2/3): {}/{}/{}; wall time {:.0} s (training {:.0} + {:.0} + {:.0}, evaluation {:.0})",
        s.episodes_per_stage[0],
        s.episodes_per_stage[1],
        s.episodes_per_stage[2],
        s.wall_s,
        s.train_wall_s[0],
        s.train_wall_s[1],
        s.train_wall_s[2],
        s.eval_wall_s
    );
    println!(
        "  wrote summary.json, greedy.json, fig4.png/.svg/.csv, fig5.png/.svg/.csv in {}",
        dir.display()
    );
    if s.hand_eye_pairs < FEW_PAIRS {
        eprintln!(
            "warning: f_eta was fitted on {} stage-2 pairs only (fewer than {}): stage 3's figures rest on it",
            s.hand_eye_pairs, FEW_PAIRS
        );
    }
}

fn fixation(body: &BodyArgs, dir: &Path, episodes: usize, seed: u64, json: bool) -> Result<()> {
    if episodes == 0 {
        bail!("--episodes 0: expected at least one episode per object set");
    }
    let world = body.world_of(dir)?;
    let mut art = within_reach_stages::run_dir::load_fixation(dir, &world)?;
    let r = within_reach_eval::fixation::evaluate_fixation(&world, &mut art, episodes, seed);
    if json {
        println!("{}", serde_json::to_string(&r)?);
        return Ok(());
    }
    println!(
        "stage 1 (fixation) in {}: {} episodes per object set",
        dir.display(),
        episodes
    );
    println!("                 success  median px  p90 px  median steps  success (visible centroid)");
    for (name, s) in [("seen objects", &r.seen), ("unseen objects", &r.unseen)] {
        println!(
            "{name:<16} {:>6.1}%  {:>9.2}  {:>6.2}  {:>12.0}  {:>6.1}%",
            100.0 * s.success,
            s.median_px,
            s.p90_px,
            s.median_steps,
            100.0 * s.success_centroid
        );
    }
    Ok(())
}

fn hand_eye(
    body: &BodyArgs,
    dir: &Path,
    episodes: usize,
    poses: usize,
    seed: u64,
    half_width: Option<f32>,
    json: bool,
) -> Result<()> {
    if episodes == 0 || poses == 0 {
        bail!("--episodes and --poses must be at least 1");
    }
    if let Some(w) = half_width
        && !(w > 0.0 && w.is_finite())
    {
        bail!("--half-width {w}: must be a positive number of radians");
    }
    let world = body.world_of(dir)?;
    let mut art = within_reach_stages::run_dir::load_hand_eye(dir, &world)?;
    let trained = art.run.hand_eye.domain(&world);
    if let Some(w) = half_width {
        within_reach_eval::hand_eye::evaluate_on_half_width(&mut art, w);
    }
    let r = within_reach_eval::hand_eye::evaluate_hand_eye(&world, &mut art, episodes, poses, seed);
    if json {
        let mut v = serde_json::to_value(&r)?;
        if let (Some(w), Some(m)) = (half_width, v.as_object_mut()) {
            m.insert("evaluated_half_width".into(), serde_json::json!(w));
        }
        println!("{v}");
        return Ok(());
    }
    println!("stage 2 (hand-eye) in {}: {} pairs", dir.display(), r.pairs);
    if let Some(w) = half_width {
        let ranges: Vec<String> = trained.iter().map(|[lo, hi]| format!("[{lo:.2}, {hi:.2}]")).collect();
        println!(
            "evaluated on the domain of half-width {w} rad around the run's arm centre, clamped to the limits (trained on {} rad)",
            ranges.join(" ")
        );
    }
    println!("f_eta, degrees            poses  median    p90  (palm centre: median, p90)");
    for (name, m) in [("inside the arm domain", &r.inside), ("outside it", &r.outside)] {
        println!(
            "{name:<24} {:>6} {:>7.2} {:>6.2}  ({:.2}, {:.2})",
            m.poses, m.median_deg, m.p90_deg, m.palm_median_deg, m.palm_p90_deg
        );
    }
    println!(
        "hand fixation: {:.1}% within 2 px of both centres over {} episodes, median {:.2} px, p90 {:.2} px",
        100.0 * r.fixation_success,
        r.episodes,
        r.fixation_median_px,
        r.fixation_p90_px
    );
    Ok(())
}

fn reach(body: &BodyArgs, dir: &Path, episodes: usize, seed: u64, list_misses: bool, json: bool) -> Result<()> {
    if episodes == 0 {
        bail!("--episodes 0: expected at least one placement");
    }
    let world = body.world_of(dir)?;
    let mut art = within_reach_stages::run_dir::load_reach(dir, &world)?;
    let r = within_reach_eval::reach::evaluate_greedy(&world, &mut art, episodes, seed)?;
    if json {
        println!("{}", serde_json::to_string(&r)?);
        return Ok(());
    }
    println!(
        "stage 3 (reach) in {}: the policy without noise on {} placements (seed {})",
        dir.display(),
        r.episodes,
        r.seed
    );
    println!(
        "reachable placements touched: {} of {} ({:.1}%; paper, with noise: ~95%), median {} steps",
        r.touched_reachable,
        r.reachable,
        100.0 * r.success,
        r.median_steps_touched
    );
    println!(
        "out-of-reach placements touched: {} of {}",
        r.touched_unreachable,
        r.episodes - r.reachable
    );
    let misses: Vec<_> = r.misses().collect();
    let count = |f: &dyn Fn(&&within_reach_eval::reach::GreedyEpisode) -> bool| misses.iter().filter(|e| f(e)).count();
    println!(
        "misses: {}; a finger on the object at some step: {}; a joint at its limit at the end: {}; \
         stalled for half the steps or more: {}; pi_fix more than 2 px off: {}",
        misses.len(),
        count(&|e| e.finger_object_steps > 0),
        count(&|e| e.joints_at_limit > 0),
        count(&|e| 2 * e.stalled_steps >= e.steps),
        count(&|e| e.fixation_px > 2.0)
    );
    if list_misses && !misses.is_empty() {
        println!(
            "    x      y      z  kind             steps stalled finger  palm_cm  min_cm  at_limit  gaze_rad  fixation_px"
        );
        for e in misses {
            println!(
                "{:.3}  {:.3}  {:.3}  {:<15}  {:>5} {:>7} {:>6}  {:>7.1}  {:>6.1}  {:>8}  {:>8.3}  {:>11.1}",
                e.position[0],
                e.position[1],
                e.position[2],
                format!("{:?} {:?}", e.kind.colour, e.kind.shape),
                e.steps,
                e.stalled_steps,
                e.finger_object_steps,
                100.0 * e.palm_distance_m,
                100.0 * e.min_palm_distance_m,
                e.joints_at_limit,
                e.gaze_error_rad,
                e.fixation_px
            );
        }
    }
    Ok(())
}
