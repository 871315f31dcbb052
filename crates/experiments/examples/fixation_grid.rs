//! Design-time look at where pi_fix fails on Fig. 5's grid: for each cell of a run's `fig5.csv`,
//! Fig. 5's cube is placed at the cell's centre and fixated with the run's pi_fix as the map does,
//! then the oracle measures the fixation (the object centre's distance from the image centre,
//! worse eye) and asks whether head angles that fixate it exist within the joint limits and, if
//! so, whether their tilt is inside the roles file's `head.tilt_range`. Prints the share of failed
//! fixations (over 2 px) among the cells the ground truth calls reachable and a map of the table:
//! `.` fixated (`#` on a cell the ground truth calls reachable), `x` failed though fixatable inside
//! the tilt range, `t` fixatable only with a tilt outside it, `o` not fixatable within the limits,
//! these three in capitals on the reachable cells. Backs
//! EXPERIMENTS.md, "Fig. 5: the near-left corner of the table":
//!
//! `cargo run --release -p within-reach-experiments --example fixation_grid -- RUN_DIR [--trace]`
//!
//! - `RUN_DIR`: a finished run directory (`within-reach run`): its `fig5.csv`, `robot/` and
//!   `fixation/` are read.
//! - `--trace`: for each failed reachable cell, the episode again step by step (the same random
//!   stream): head angles, what the localiser reports in each eye, the object's true pixel
//!   position (the oracle's projection), pi_fix's action.
//!
//! Run time on 2 cores: 9 s on an idle machine, about 4 min niced beside two training runs
//! (measured; 512 fixations of up to 16 steps).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::PathBuf;
use within_reach_eval::fixation::fixation_error;
use within_reach_eval::reach::map_object;
use within_reach_experiments::{Args, read_fig5};
use within_reach_sim::Side;
use within_reach_sim::math::Vec3;
use within_reach_sim::oracle::oracle;
use within_reach_sim::render::PixelLabel;
use within_reach_sim::scene::Object;
use within_reach_stages::fixation::saccade_until_seen;
use within_reach_stages::perception::ObjectLocaliser;
use within_reach_stages::reach::Fixator;
use within_reach_stages::run_dir::load_fixation;

fn main() {
    let args = Args::parse("usage: fixation_grid RUN_DIR [--trace]", &["trace"]);
    let dir: PathBuf = args.required(0, "RUN_DIR");
    let trace = args.switch("trace");
    args.finish();
    let world = within_reach_stages::run_robot::world_of(&dir, None).unwrap_or_else(|e| panic!("{e}"));
    let cells = read_fig5(&dir);
    let mut stage1 = load_fixation(&dir.join("fixation"), &world).unwrap_or_else(|e| panic!("{e}"));
    let fix_cfg = stage1.run.fixation.clone();
    let mut task = fix_cfg.head_task(&world);
    let tilt_range = world.roles().posture.tilt_range;
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let (kind, size) = map_object();
    let mut marks = Vec::with_capacity(cells.len());
    let (mut reachable, mut failed) = (0usize, 0usize);
    for cell in &cells {
        let (x, y, r) = (cell.x, cell.y, cell.reachable);
        let object = Object::on_table(kind, size, x, y, 0.0);
        let stream = rng.clone();
        let mut fixator = Fixator {
            config: &fix_cfg,
            policy: &mut stage1.policy,
            localiser: &mut stage1.localiser,
        };
        fixator.fixate_object(&mut task, object.clone(), &mut rng);
        let err = fixation_error(&task.world).0;
        let ok = err <= 2.0;
        let centre = Vec3::from_array(object.position);
        let angles = oracle(&task.world).fixation_angles(centre);
        if let (Some(a), false) = (angles, ok) {
            // what the cameras see when they fixate it: object and robot pixels, per eye
            let mut w = task.world.clone();
            w.set_head(&a);
            let o = oracle(&w);
            let count = |side, f: &dyn Fn(&PixelLabel) -> bool| o.labels(side).iter().filter(|l| f(l)).count();
            let px: Vec<(usize, usize)> = Side::BOTH
                .iter()
                .map(|&s| {
                    (
                        count(s, &|l| *l == PixelLabel::Object),
                        count(s, &|l| matches!(l, PixelLabel::Robot(_))),
                    )
                })
                .collect();
            println!(
                "failed at ({x:.3}, {y:.3}){}: {err:.1} px; the fixating angles {a:.2?}: (object, robot) pixels \
                 per eye {px:?}",
                if r { ", reachable" } else { "" }
            );
        }
        if trace && r && !ok {
            // the same episode again, step by step, as Fixator::fixate_object runs it
            let mut rng = stream;
            task.rest_arm();
            task.world.place_object(Some(object.clone()));
            task.t = 0;
            let head = task.random_head(&mut rng);
            task.world.set_head(&head);
            task.render();
            let mut perceived = saccade_until_seen(&mut task, &mut stage1.localiser, &mut rng);
            let rule = fix_cfg.reward_rule();
            let (w, h) = (task.left.width, task.left.height);
            for t in 0..task.config.max_steps {
                let o = oracle(&task.world);
                let truth: Vec<Option<[f32; 2]>> = Side::BOTH.iter().map(|&s| o.project(s, centre)).collect();
                let a = stage1
                    .policy
                    .act(&task.left, &task.right, &perceived, task.world.head_angles());
                println!(
                    "    step {t}: head {:.2?}, localiser {:.1?}, true {:.1?}, action {:.3?}",
                    task.world.head_angles(),
                    perceived,
                    truth,
                    a
                );
                let timeout = task.step(&a);
                perceived = stage1.localiser.locate(&task.world, &task.left, &task.right);
                if rule.reward(&perceived, w, h).1 || timeout {
                    break;
                }
            }
            println!(
                "    end: head {:.2?}, localiser {:.1?}",
                task.world.head_angles(),
                perceived
            );
        }
        let mark = match angles {
            _ if ok && r => '#',
            _ if ok => '.',
            None => 'o',
            Some(a) if !(tilt_range[0]..=tilt_range[1]).contains(&a[0]) => 't',
            Some(_) => 'x',
        };
        if r {
            reachable += 1;
            failed += usize::from(!ok);
        }
        marks.push(if r { mark.to_ascii_uppercase() } else { mark });
    }
    println!(
        "failed fixations (over 2 px) among the {reachable} reachable cells: {failed} ({:.1}%)",
        100.0 * failed as f64 / reachable.max(1) as f64
    );
    let nx = cells.iter().filter(|c| c.y == cells[0].y).count();
    println!(
        "the table, far edge on top, x from {:.3} to the right (cells of {nx} columns):",
        cells[0].x
    );
    for row in marks.chunks(nx).rev() {
        println!("  {}", row.iter().collect::<String>());
    }
}
