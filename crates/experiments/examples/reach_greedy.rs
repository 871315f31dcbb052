//! Design-time look at a trained stage 3 without exploration noise or learning: runs `N` greedy
//! episodes of the policy of a stage-3 directory (placement and fixation as in training, seen
//! objects), labels each with the ground truth, and prints the greedy reaching performance and
//! what the misses look like (object position and kind, steps, steps where the arm did not move,
//! steps where a finger touched the object, the palm's final distance to the object's centre, the
//! robot's own final gaze error, pi_fix's fixation error: the object centre's distance from the
//! image centre in the worse eye, in pixels, 40 outside an image). The run's own robot (its `robot/` copy) is used. Backs
//! EXPERIMENTS.md, "Stage 3: the policy without noise" and the greedy column of "Stage 3: guarded
//! steps" (`guarded_halvings = 2`):
//!
//! `cargo run --release -p within-reach-experiments --example reach_greedy -- STAGE3_DIR [N] [SEED] [--guard K] [--slide MODE]`
//!
//! - `STAGE3_DIR`: a stage-3 directory (`RUN/reach`).
//! - `N` (default 300): episodes.
//! - `SEED` (default 77): the placements' seed.
//! - `--guard K`: `guarded_halvings = K` at evaluation instead of the run's own.
//! - `--slide MODE`: `slide = MODE` (`off`, `then_backward`, `stay`) at evaluation instead of the
//!   run's own (EXPERIMENTS.md, "Stage 3: sliding along the contact").
//!
//! EXPERIMENTS.md, "World: the Panda's held-out seeds 101-103, and where its misses are" reads the
//! finger-touch and gaze-error columns, "Fig. 5: the near-left corner of the table" the fixation
//! column.
//!
//! EXPERIMENTS.md's `GUARD=6 reach_greedy -- D/reach 400` is `reach_greedy -- D/reach 400 --guard 6`.
//! Run time on 2 cores (estimate): 1-2 min for 300 episodes (a ground-truth label each).
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::PathBuf;
use within_reach_eval::fixation::fixation_error;
use within_reach_eval::reach::Labeller;
use within_reach_experiments::Args;
use within_reach_sim::oracle::oracle;
use within_reach_stages::hand_eye::predict;
use within_reach_stages::reach::{Fixator, Slide, run_greedy_episode};
use within_reach_stages::run_dir::{ReachArtifacts, load_reach};
use within_reach_stages::run_robot::world_of;

fn main() {
    let args = Args::parse(
        "usage: reach_greedy STAGE3_DIR [N] [SEED] [--guard K] [--slide MODE]",
        &[],
    );
    let dir: PathBuf = args.required(0, "STAGE3_DIR");
    let n: usize = args.positional_or(1, "N", 300);
    let seed: u64 = args.positional_or(2, "SEED", 77);
    let guard: Option<usize> = args.option("guard");
    let slide: Option<Slide> = args.option("slide");
    args.finish();
    let dir = dir.as_path();
    let world = world_of(dir, None).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    let ReachArtifacts {
        mut run,
        mut stage1,
        mut stage2,
        mut agent,
        ..
    } = load_reach(dir, &world).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    if let Some(k) = guard {
        run.reach.guarded_halvings = k;
    }
    if let Some(m) = slide {
        run.reach.slide = m;
    }
    let mut labeller = Labeller::new(&world, 5);
    let mut task = stage1.run.fixation.head_task(&world);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut reach_n, mut reach_ok, mut unreach_ok) = (0, 0, 0);
    // misses where a finger touched the object at some step, and where it touched it at the end
    let (mut miss_finger, mut miss_finger_end) = (0, 0);
    let mut steps_ok = Vec::new();
    println!("miss: x y kind steps stalled_steps finger_object_steps palm_dist_cm gaze_err_rad fixation_px");
    for _ in 0..n {
        let mut fixator = Fixator {
            config: &stage1.run.fixation,
            policy: &mut stage1.policy,
            localiser: &mut stage1.localiser,
        };
        let mut stalled = 0;
        let mut finger_object = 0;
        let mut last_angles = None;
        let mut q_cam = [0.0f32; 3];
        let mut fixation_px = 0.0f32;
        let mut first = true;
        let (ok, steps) = run_greedy_episode(&run.reach, &mut task, &mut fixator, &mut agent, &mut rng, |w| {
            if first {
                q_cam = w.head_angles();
                fixation_px = fixation_error(w).0;
                first = false;
            }
            if w.touch().finger_object {
                finger_object += 1;
            }
            let a = w.arm_angles();
            if last_angles.as_ref() == Some(&a) {
                stalled += 1;
            }
            last_angles = Some(a);
        })
        .unwrap();
        let w = &task.world;
        let reachable = labeller.label(w);
        let o = oracle(w).object().unwrap().clone();
        if reachable {
            reach_n += 1;
            if ok {
                reach_ok += 1;
                steps_ok.push(steps);
            } else {
                let palm = oracle(w).palm_centre();
                let c = oracle(w).object_centre().unwrap();
                let virt = predict(&mut stage2.f_eta, &w.arm_angles());
                let gaze: f32 = virt
                    .iter()
                    .zip(&q_cam)
                    .map(|(a, b)| (a - b).powi(2))
                    .sum::<f32>()
                    .sqrt();
                miss_finger += usize::from(finger_object > 0);
                miss_finger_end += usize::from(w.touch().finger_object);
                println!(
                    "miss: {:.3} {:.3} {:?} {steps} {stalled} {finger_object} {:.1} {gaze:.3} {fixation_px:.1}",
                    o.position[0],
                    o.position[1],
                    o.kind,
                    (palm - c).length() * 100.0,
                );
            }
        } else if ok {
            unreach_ok += 1;
        }
    }
    steps_ok.sort();
    println!(
        "greedy: {reach_ok}/{reach_n} reachable touched ({:.1}%), median steps {}; {unreach_ok} of {} unreachable touched",
        100.0 * reach_ok as f64 / reach_n.max(1) as f64,
        steps_ok.get(steps_ok.len() / 2).copied().unwrap_or(0),
        n - reach_n
    );
    println!(
        "misses with a finger on the object: {miss_finger} of {} at some step, {miss_finger_end} at the end",
        reach_n - reach_ok
    );
}
