//! Design-time look at where stage 3 misses: reads a stage-3 `metrics.csv` and the stage-2 run it
//! started from, places each episode's object by its fixation angles (the nearest of the oracle's
//! fixation angles over a 1 cm grid of the table, at a 3 cm object centre height), and prints the
//! reaching performance over the last `FRACTION` of the episodes inside and outside the convex
//! hull of the hand positions seen in stage 2 (Fig. 5's hull, where f_eta has data), and a coarse
//! map of it. Given a run's `fig5.csv` too (its ground-truth grid), it also splits them by the
//! distance from each placement to the centre of the nearest cell the ground truth says is out
//! of reach (5 cm cells: "0-5 cm" is about one cell along the border). The run's own robot (its
//! `robot/` copy) is used. Backs EXPERIMENTS.md,
//! "Stage 3: where the misses are (the reach border)", "Stage 2: the arm domain's width (0.5 or
//! 0.8 rad)" (the hull's share) and "Stage 3: guarded steps" (the border band):
//!
//! `cargo run --release -p within-reach-experiments --example reach_regions -- STAGE3_DIR STAGE2_DIR [FRACTION] [FIG5_CSV]`
//!
//! - `STAGE3_DIR`: a stage-3 directory (`RUN/reach`); `STAGE2_DIR`: the stage 2 it started from.
//! - `FRACTION` (default 0.1): the last share of the episodes read.
//! - `FIG5_CSV`: a run's `fig5.csv`, for the split by distance to the border.
//!
//! Run time on 2 cores (estimate): seconds (BENCHMARKS.md).
use std::path::PathBuf;
use within_reach_eval::fixation::csv_column;
use within_reach_eval::hand_eye::hand_positions;
use within_reach_eval::plot::convex_hull;
use within_reach_eval::reach::{nearest_distance, read_out_of_reach_cells};
use within_reach_experiments::Args;
use within_reach_sim::math::Vec3;
use within_reach_sim::oracle::oracle;
use within_reach_sim::scene::{TABLE_TOP_Z, TABLE_X, TABLE_Y};
use within_reach_stages::run_dir::{load_hand_eye, read_csv};
use within_reach_stages::run_robot::world_of;

/// Whether `p` is inside the counter-clockwise convex polygon `hull`.
fn inside(hull: &[(f64, f64)], p: (f64, f64)) -> bool {
    hull.len() >= 3
        && (0..hull.len()).all(|i| {
            let (a, b) = (hull[i], hull[(i + 1) % hull.len()]);
            (b.0 - a.0) * (p.1 - a.1) - (b.1 - a.1) * (p.0 - a.0) >= 0.0
        })
}

fn main() {
    let args = Args::parse("usage: reach_regions STAGE3_DIR STAGE2_DIR [FRACTION] [FIG5_CSV]", &[]);
    let d3: PathBuf = args.required(0, "STAGE3_DIR");
    let d2: PathBuf = args.required(1, "STAGE2_DIR");
    let fraction: f64 = args.positional_or(2, "FRACTION", 0.1);
    let fig5: Option<PathBuf> = args.positional(3, "FIG5_CSV");
    args.finish();
    if !(fraction > 0.0 && fraction <= 1.0) {
        args.fail(format!("FRACTION {fraction}: expected a share in (0, 1]"));
    }
    let (d3, d2) = (d3.as_path(), d2.as_path());
    // the ground truth's out-of-reach cells (x, y), from a run's fig5.csv
    let out_of_reach = fig5.map_or_else(Vec::new, |f| {
        read_out_of_reach_cells(&f).unwrap_or_else(|e| panic!("{e}"))
    });
    // touched / reachable by distance to the nearest out-of-reach cell centre
    let bands = [0.05, 0.10, 0.15, f64::INFINITY];
    const BANDS: [&str; 4] = ["0-5 cm", "5-10 cm", "10-15 cm", "15 cm or more"];
    let mut by_band = [(0usize, 0usize); 4];
    let world = world_of(d3, None).unwrap_or_else(|e| panic!("{}: {e}", d3.display()));
    let art2 = load_hand_eye(d2, &world).unwrap_or_else(|e| panic!("{}: {e}", d2.display()));
    let hands = hand_positions(&world, &art2.pairs, &art2.run.hand_eye.finger);
    let hull = convex_hull(&hands.iter().map(|p| (p.x as f64, p.y as f64)).collect::<Vec<_>>());

    // the oracle's fixation angles over the table
    let o = oracle(&world);
    let mut grid: Vec<((f64, f64), [f32; 3])> = Vec::new();
    let cell = 0.01f32;
    let (nx, ny) = (
        ((TABLE_X[1] - TABLE_X[0]) / cell) as usize,
        ((TABLE_Y[1] - TABLE_Y[0]) / cell) as usize,
    );
    for iy in 0..ny {
        for ix in 0..nx {
            let (x, y) = (
                TABLE_X[0] + (ix as f32 + 0.5) * cell,
                TABLE_Y[0] + (iy as f32 + 0.5) * cell,
            );
            if let Some(q) = o.fixation_angles(Vec3::new(x, y, TABLE_TOP_Z + 0.03)) {
                grid.push(((x as f64, y as f64), q));
            }
        }
    }

    let path = d3.join("metrics.csv");
    let (header, rows) = read_csv(&path).unwrap_or_else(|e| panic!("{e}"));
    let col = |n: &str| csv_column(&header, n, &path).unwrap_or_else(|e| panic!("{e}"));
    let (cs, cr, ct, cl, cp) = (
        col("success"),
        col("reachable"),
        col("tilt"),
        col("pan_left"),
        col("pan_right"),
    );
    let first = rows.len() - ((rows.len() as f64 * fraction).round() as usize).min(rows.len());
    // [inside, outside] x [reachable, touched]
    let mut tally = [[0usize; 2]; 2];
    // coarse map: 0.1 m cells, (reachable, touched)
    let (mx, my) = (16usize, 8usize);
    let mut map = vec![(0usize, 0usize); mx * my];
    for row in &rows[first..] {
        if row[cr] < 0.5 {
            continue;
        }
        let q = [row[ct] as f32, row[cl] as f32, row[cp] as f32];
        let Some(&(xy, _)) = grid.iter().min_by(|a, b| {
            let d = |g: &[f32; 3]| g.iter().zip(&q).map(|(u, v)| (u - v).powi(2)).sum::<f32>();
            d(&a.1).total_cmp(&d(&b.1))
        }) else {
            continue;
        };
        let ok = row[cs] > 0.5;
        let k = if inside(&hull, xy) { 0 } else { 1 };
        tally[k][0] += 1;
        tally[k][1] += ok as usize;
        let ix = (((xy.0 - TABLE_X[0] as f64) / 0.1) as usize).min(mx - 1);
        let iy = (((xy.1 - TABLE_Y[0] as f64) / 0.1) as usize).min(my - 1);
        map[iy * mx + ix].0 += 1;
        map[iy * mx + ix].1 += ok as usize;
        if !out_of_reach.is_empty() {
            let d = nearest_distance(&out_of_reach, xy);
            let b = bands.iter().position(|&e| d < e).unwrap_or(bands.len() - 1);
            by_band[b].0 += 1;
            by_band[b].1 += ok as usize;
        }
    }
    println!(
        "{}: episodes {}..{}, stage 2 {} ({} pairs, hull of {} vertices)",
        d3.display(),
        first,
        rows.len(),
        d2.display(),
        art2.pairs.len(),
        hull.len()
    );
    for (name, t) in ["inside the hull", "outside the hull"].iter().zip(&tally) {
        println!(
            "{name:>17}: {} of {} reachable touched ({:.1}%)",
            t[1],
            t[0],
            100.0 * t[1] as f64 / t[0].max(1) as f64
        );
    }
    if !out_of_reach.is_empty() {
        for (label, (n, k)) in BANDS.iter().zip(by_band) {
            println!(
                "{label} to an out-of-reach cell centre: {k} of {n} reachable touched ({:.1}%)",
                100.0 * k as f64 / n.max(1) as f64
            );
        }
    }
    println!(
        "touched / reachable per 10 cm cell (rows y from {:.1} m down, columns x from {:.1} m):",
        TABLE_Y[1], TABLE_X[0]
    );
    for iy in (0..my).rev() {
        let line: Vec<String> = (0..mx)
            .map(|ix| {
                let (n, k) = map[iy * mx + ix];
                if n == 0 {
                    "   .  ".into()
                } else {
                    format!("{k:>2}/{n:<3}")
                }
            })
            .collect();
        println!("y {:.1} {}", TABLE_Y[0] + 0.1 * iy as f32, line.join(""));
    }
}
