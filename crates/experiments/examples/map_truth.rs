//! Design-time look at Fig. 5's ground truth: a run's predicted map (`fig5.csv`, drawn for a 6 cm
//! red cube) against the truth for that cube and against the truth for the objects stage 3
//! trained on. The predictor sees only the gaze, so what it can learn at a place is the share of
//! the seen objects (6-10 cm across, 6-12 cm tall) touchable there; a larger object is touched
//! from farther away. For each cell, `K` random seen objects (seed 3) are placed at its centre and
//! labelled by the ground truth; the "mixture" truth is the cells where at least half are
//! reachable. Prints the IoU against both truths, the cells where each disagrees, and the maps.
//! Backs EXPERIMENTS.md, "Fig. 5: the map's object against the trained objects":
//!
//! `cargo run --release -p within-reach-experiments --example map_truth -- RUN_DIR [K]`
//!
//! - `RUN_DIR`: a run directory (`within-reach run`), its `fig5.csv` and `robot/` read.
//! - `K` (default 8): seen objects per cell.
//!
//! Run time on 2 cores (estimate): 1-2 min at K = 8 (512 cells).
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::path::PathBuf;
use within_reach_eval::ground_truth::{GroundTruth, GroundTruthConfig};
use within_reach_experiments::{Args, map_iou, read_fig5};
use within_reach_sim::ObjectSet;
use within_reach_sim::scene::Object;

fn main() {
    let args = Args::parse("usage: map_truth RUN_DIR [K]", &[]);
    let dir: PathBuf = args.required(0, "RUN_DIR");
    let k: usize = args.positional_or(1, "K", 8);
    args.finish();
    let world = within_reach_stages::run_robot::world_of(&dir, None).unwrap_or_else(|e| panic!("{e}"));
    let cells = read_fig5(&dir);
    let gt = GroundTruth::build(&world, &GroundTruthConfig::default(), &mut ChaCha8Rng::seed_from_u64(1));
    let kinds = ObjectSet::Seen.kinds();
    let share: Vec<f64> = cells
        .par_iter()
        .enumerate()
        .map(|(c, cell)| {
            let (x, y) = (cell.x, cell.y);
            let mut rng = ChaCha8Rng::seed_from_u64(3 ^ (c as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
            let mut hits = 0;
            for _ in 0..k {
                let kind = kinds[rng.random_range(0..kinds.len())];
                let size = Object::random_size(kind.shape, &mut rng);
                let yaw = rng.random_range(-std::f32::consts::PI..std::f32::consts::PI);
                let object = Object::on_table(kind, size, x, y, yaw);
                hits += gt.witness(&world, &object, &mut rng).is_some() as usize;
            }
            hits as f64 / k as f64
        })
        .collect();
    let iou = |truth: &dyn Fn(usize) -> bool| map_iou(&cells, truth);
    let (a, afp, afn) = iou(&|i| cells[i].reachable);
    let (b, bfp, bfn) = iou(&|i| share[i] >= 0.5);
    println!(
        "IoU against the 6 cm cube's truth (fig5.csv): {a:.3} (predicted but not true {afp}, true but not predicted {afn})"
    );
    println!(
        "IoU against the seen objects' truth (>= half of {k} reachable): {b:.3} (predicted but not true {bfp}, true but not predicted {bfn})"
    );
    let cube = cells.iter().filter(|c| c.reachable).count();
    let mixture = share.iter().filter(|&&s| s >= 0.5).count();
    println!(
        "reachable cells: cube {cube}, seen objects {mixture} of {}",
        cells.len()
    );
    let err: f64 = cells
        .iter()
        .zip(&share)
        .map(|(c, s)| (c.probability as f64 - s).abs())
        .sum::<f64>()
        / cells.len() as f64;
    println!("mean |P_predicted - share reachable| over the cells: {err:.3}");
    // maps: far row first; '#' both, '+' predicted only, 'o' true only, '.' neither
    let mut ys: Vec<f32> = cells.iter().map(|c| c.y).collect();
    ys.dedup();
    for (name, truth) in [
        (
            "6 cm cube",
            Box::new(|i: usize| cells[i].reachable) as Box<dyn Fn(usize) -> bool>,
        ),
        ("seen objects", Box::new(|i: usize| share[i] >= 0.5)),
    ] {
        println!("map against the {name}'s truth ('#' both, '+' predicted only, 'o' true only):");
        for &y in ys.iter().rev() {
            let row: String = cells
                .iter()
                .enumerate()
                .filter(|(_, c)| c.y == y)
                .map(|(i, c)| match (c.probability > 0.5, truth(i)) {
                    (true, true) => '#',
                    (true, false) => '+',
                    (false, true) => 'o',
                    (false, false) => '.',
                })
                .collect();
            println!("{y:.3} {row}");
        }
    }
}
