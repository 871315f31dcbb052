//! Design-time search (oracle) for the arm's central pose q0: the palm above the middle of the
//! table, facing down, touching nothing, the hand seen by the finger motion when fixated. Prints
//! the five best poses of 200 000 random ones (seed 7). Backs `ARM_CENTRE` in
//! crates/stages/src/hand_eye.rs (stage 2's domain centre and stage 3's q0); EXPERIMENTS.md,
//! "World: design-time poses and points (q0, the rest pose, the hand point)":
//!
//! `cargo run --release -p within-reach-experiments --example arm_centre_search -- [POSES]`
//!
//! - `POSES` (default 200000): random arm poses scored.
//!
//! Run time on 2 cores: about 1 s (measured).
use rand::{Rng, SeedableRng};
use within_reach_experiments::Args;
use within_reach_sim::oracle::oracle;
use within_reach_sim::{SimConfig, World};
use within_reach_stages::perception::{FingerMotionConfig, locate_hand_by_finger_motion};

fn main() {
    let args = Args::parse("usage: arm_centre_search [POSES]", &[]);
    let poses: usize = args.positional_or(0, "POSES", 200_000);
    args.finish();
    let mut w = World::default_robot(SimConfig::default()).unwrap();
    let lim = w.arm_limits();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let goal = within_reach_sim::math::Vec3::new(0.0, 0.75, 0.15);
    let mut best: Vec<(f32, [f32; 7])> = Vec::new();
    for _ in 0..poses {
        let q: [f32; 7] = std::array::from_fn(|i| rng.random_range(lim[i][0]..lim[i][1]));
        let out = w.reset_arm(&q);
        if out.blocked || out.touch.any() || out.palm_table {
            continue;
        }
        let o = oracle(&w);
        let palm = o.palm_centre();
        // palm normal: the palm pad is on the hand's -z side
        let down = o.palm_pose().rotation * within_reach_sim::math::Vec3::new(0.0, 0.0, -1.0);
        let score = (palm - goal).length() + 0.1 * (1.0 + down.z);
        best.push((score, q));
    }
    best.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut shown = 0;
    for (score, q) in best.iter().take(200) {
        w.reset_arm(q);
        let p = oracle(&w).link_pose("index_medial").unwrap().translation;
        let Some(h) = oracle(&w).fixation_angles(p) else {
            continue;
        };
        w.set_head(&h);
        let seen = locate_hand_by_finger_motion(&mut w, &FingerMotionConfig::default())
            .iter()
            .all(Option::is_some);
        if !seen {
            continue;
        }
        println!(
            "score {score:.3} q {q:.2?} palm {:.2?} head {h:.2?}",
            oracle(&w).palm_centre()
        );
        shown += 1;
        if shown == 5 {
            break;
        }
    }
}
