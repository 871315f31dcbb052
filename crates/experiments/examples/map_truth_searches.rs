//! Design-time look at how decisive Fig. 5's ground truth is: one search for a configuration that
//! touches the object with the palm is randomised (its library of arm poses and its refinement
//! draw from a generator), so a cell near the border may be found reachable by one search and not
//! by another (the evaluation's truth is the union of `GroundTruthConfig::searches` of them; this
//! looks at single searches). For each cell of a run's `fig5.csv`, Fig. 5's cube at the
//! cell's centre is searched `N` times with independent seeds (libraries seeded 1 ... N); prints
//! the cells on which the searches disagree, and the run's IoU against its own `fig5.csv` truth,
//! against the cells any search reaches (a witness is a proof: the palm touches, nothing else
//! penetrates) and against the cells most searches reach. Backs EXPERIMENTS.md, "Fig. 5: how
//! decisive the ground truth is":
//!
//! `cargo run --release -p within-reach-experiments --example map_truth_searches -- RUN_DIR [N]`
//!
//! - `RUN_DIR`: a finished run directory (`within-reach run`): its `fig5.csv` and `robot/`.
//! - `N` (default 5): searches per cell.
//!
//! Run time on 2 cores: 12 s at N = 5 (measured).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::path::PathBuf;
use within_reach_eval::ground_truth::{GroundTruth, GroundTruthConfig};
use within_reach_eval::reach::map_object;
use within_reach_experiments::{Args, map_iou, read_fig5};
use within_reach_sim::scene::Object;

fn main() {
    let args = Args::parse("usage: map_truth_searches RUN_DIR [N]", &[]);
    let dir: PathBuf = args.required(0, "RUN_DIR");
    let n: u64 = args.positional_or(1, "N", 5);
    args.finish();
    let world = within_reach_stages::run_robot::world_of(&dir, None).unwrap_or_else(|e| panic!("{e}"));
    let cells = read_fig5(&dir);
    let (kind, size) = map_object();
    let mut found = vec![0u64; cells.len()];
    for s in 1..=n {
        let one = GroundTruthConfig {
            searches: 1,
            ..GroundTruthConfig::default()
        };
        let gt = GroundTruth::build(&world, &one, &mut ChaCha8Rng::seed_from_u64(s));
        let hits: Vec<bool> = cells
            .par_iter()
            .enumerate()
            .map(|(c, cell)| {
                let (x, y) = (cell.x, cell.y);
                let mut rng = ChaCha8Rng::seed_from_u64(s.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ c as u64);
                gt.witness(&world, &Object::on_table(kind, size, x, y, 0.0), &mut rng)
                    .is_some()
            })
            .collect();
        for (f, h) in found.iter_mut().zip(hits) {
            *f += h as u64;
        }
    }
    println!("cells where the {n} searches disagree (x, y, searches that reach it, the run's truth, P):");
    for (c, &k) in cells.iter().zip(&found) {
        if k > 0 && k < n {
            println!(
                "  ({:.3}, {:.3}): {k} of {n}, fig5.csv {}, P {:.2}",
                c.x, c.y, c.reachable as u8, c.probability
            );
        }
    }
    for (name, truth) in [
        (
            "fig5.csv's truth",
            Box::new(|i: usize| cells[i].reachable) as Box<dyn Fn(usize) -> bool>,
        ),
        ("any of the searches", Box::new(|i: usize| found[i] > 0)),
        ("most of the searches", Box::new(|i: usize| 2 * found[i] > n)),
    ] {
        let (v, fp, fn_) = map_iou(&cells, &*truth);
        let t = (0..cells.len()).filter(|&i| truth(i)).count();
        println!(
            "IoU against {name}: {v:.3} ({t} reachable cells; predicted but not true {fp}, true but not predicted {fn_})"
        );
    }
}
