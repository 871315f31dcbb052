//! Design-time look at what touching takes near the ground truth's border: for random placements
//! that the ground truth calls reachable, its witness configuration (how far from stage 3's q0,
//! how near the joint limits, which way the palm faces) and whether the straight joint-space path
//! from q0 to it, in steps of at most 0.1 rad, passes no configuration the simulator refuses (a
//! refused step leaves the arm where it was; the later ones go on); grouped by the placement's
//! distance to the centre of the nearest out-of-reach cell of a run's `fig5.csv` (5 cm cells:
//! "0-5 cm" is about one cell along the border). Backs EXPERIMENTS.md, "Stage 3: where the misses
//! are (the reach border)":
//!
//! `cargo run --release -p within-reach-experiments --example border_witness -- FIG5_CSV [PLACEMENTS]`
//!
//! - `FIG5_CSV`: a run's `fig5.csv` (written by `within-reach eval`).
//! - `PLACEMENTS` (default 600): random placements of seen objects (seed 11).
//!
//! Run time on 2 cores (estimate): 10-30 s (BENCHMARKS.md: 18 s for 6000 placements beside one
//! job).
use std::path::PathBuf;

use rand::SeedableRng;
use within_reach_eval::ground_truth::{GroundTruth, GroundTruthConfig};
use within_reach_eval::reach::{nearest_distance, read_out_of_reach_cells};
use within_reach_experiments::Args;
use within_reach_sim::math::Vec3;
use within_reach_sim::oracle::oracle;
use within_reach_sim::scene::Object;
use within_reach_sim::{ObjectSet, SimConfig, World};

#[derive(Default)]
struct Band {
    n: usize,
    travel: f32,
    at_limit: usize,
    palm_down: f32,
    free: usize,
}

fn main() {
    let args = Args::parse("usage: border_witness FIG5_CSV [PLACEMENTS]", &[]);
    let fig5: PathBuf = args.required(0, "FIG5_CSV");
    let placements: usize = args.positional_or(1, "PLACEMENTS", 600);
    args.finish();
    let out_of_reach = read_out_of_reach_cells(&fig5).unwrap_or_else(|e| args.fail(e));

    let world = World::default_robot(SimConfig::default()).expect("the shipped robot");
    let arm_centre = world.roles().posture.q0.clone();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let gt = GroundTruth::build(&world, &GroundTruthConfig::default(), &mut rng);
    let limits = world.arm_limits();
    let edges = [0.05, 0.10, f64::INFINITY];
    const BANDS: [&str; 3] = ["0-5 cm", "5-10 cm", "10 cm or more"];
    let mut bands: Vec<Band> = (0..edges.len()).map(|_| Band::default()).collect();
    let mut w = world.clone();
    for _ in 0..placements {
        let object = Object::random(ObjectSet::Seen, &mut rng);
        let Some(q) = gt.witness(&world, &object, &mut rng) else {
            continue;
        };
        let (x, y) = (object.position[0], object.position[1]);
        let d = nearest_distance(&out_of_reach, (x as f64, y as f64));
        let b = &mut bands[edges.iter().position(|&e| d < e).unwrap_or(edges.len() - 1)];
        b.n += 1;
        b.travel += (0..7).map(|i| (q[i] - arm_centre[i]).abs()).fold(0.0, f32::max);
        let margin = (0..7)
            .map(|i| (q[i] - limits[i][0]).min(limits[i][1] - q[i]))
            .fold(f32::INFINITY, f32::min);
        b.at_limit += (margin < 0.05) as usize;
        w.place_object(Some(object.clone()));
        w.reset_arm(&q);
        // the palm pad is on the hand's -z side
        b.palm_down += -(oracle(&w).palm_pose().rotation * Vec3::new(0.0, 0.0, -1.0)).z;
        // the straight path from q0 in steps of at most 0.1 rad
        w.reset_arm(&arm_centre);
        let span = (0..7).map(|i| (q[i] - arm_centre[i]).abs()).fold(0.0, f32::max);
        let steps = (span / 0.1).ceil().max(1.0) as usize;
        let mut refused = 0;
        for k in 1..=steps {
            let t = k as f32 / steps as f32;
            let next: [f32; 7] = std::array::from_fn(|i| arm_centre[i] + t * (q[i] - arm_centre[i]));
            let out = w.move_arm_to(&next);
            refused += out.blocked as usize;
        }
        b.free += (refused == 0) as usize;
    }
    for (label, b) in BANDS.iter().zip(&bands) {
        let n = b.n.max(1) as f32;
        println!(
            "{label}: {} reachable placements; witness up to {:.2} rad from q0 (mean largest joint change), \
             {:.0}% within 0.05 rad of a limit, palm facing down {:.2} (mean cosine); straight path from q0 \
             free of refusals {:.0}%",
            b.n,
            b.travel / n,
            100.0 * b.at_limit as f32 / n,
            b.palm_down / n,
            100.0 * b.free as f32 / n,
        );
    }
}
