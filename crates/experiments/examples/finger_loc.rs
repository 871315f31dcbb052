//! Error of the finger-motion hand localiser (stage 2's) against the oracle's projections of
//! the palm centre and of a point of the index finger, on 300 random arm poses with the hand in
//! view (seed 5). Backs EXPERIMENTS.md, "Stage 2: the hand localiser and the hand's point" and
//! "World: design-time poses and points (q0, the rest pose, the hand point)" (the hand point
//! `hand_point_links` in crates/eval/src/hand_eye.rs: the mean of the index's medial and distal
//! link origins over the motion, `--point sweep`):
//!
//! `cargo run --release -p within-reach-experiments --example finger_loc -- [OPTIONS]`
//!
//! - `--point medial|distal|sweep|eval` (default `medial`): the finger's point: the medial link's
//!   origin, the distal link's, the mean of both over the motion's angles, or the evaluation's
//!   hand point (`within_reach_eval::hand_eye::hand_point`, the one for any robot).
//! - `--robot DIR`: a robot folder instead of the built-in robot (only `--point eval` applies
//!   to a robot without the index's links).
//! - `--angles A,B,..`: the finger motion's angles (`FingerMotionConfig::angles`) instead of the
//!   default.
//! - `--rest RAD`: the finger's angle before the motion.
//!
//! EXPERIMENTS.md's `POINT=sweep finger_loc` is `finger_loc -- --point sweep`.
//! Run time on 2 cores: about 1 s (measured).
use rand::{Rng, SeedableRng};
use within_reach_experiments::Args;
use within_reach_sim::oracle::oracle;
use within_reach_sim::{ObjectSet, Side};
use within_reach_stages::perception::{FingerMotionConfig, locate_hand_by_finger_motion};

const USAGE: &str = "usage: finger_loc [--point medial|distal|sweep|eval] [--robot DIR] [--angles A,B,..] [--rest RAD]";

fn main() {
    let args = Args::parse(USAGE, &[]);
    let point: String = args.option_or("point", "medial".to_string());
    if !matches!(point.as_str(), "medial" | "distal" | "sweep" | "eval") {
        args.fail(format!("--point {point}: expected medial, distal, sweep or eval"));
    }
    let angles: Option<Vec<f32>> = args.list("angles");
    let rest: Option<f32> = args.option("rest");
    let mut w = args.world();
    args.finish();
    if point != "eval" && oracle(&w).link_pose("index_medial").is_none() {
        args.fail(format!(
            "--point {point}: this robot has no index_medial link (use --point eval)"
        ));
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let lim = w.arm_limits();
    let (mut e_palm, mut e_finger, mut missed, mut n) = (Vec::<f32>::new(), Vec::<f32>::new(), 0, 0);
    while n < 300 {
        w.place_random_object(ObjectSet::Seen, &mut rng);
        let q: Vec<f32> = lim.iter().map(|l| rng.random_range(l[0]..l[1])).collect();
        if w.reset_arm(&q).blocked {
            continue;
        }
        let palm = oracle(&w).palm_centre();
        if palm.z < 0.02 {
            continue;
        }
        let Some(mut head) = oracle(&w).fixation_angles(palm) else {
            continue;
        };
        for h in head.iter_mut() {
            *h += rng.random_range(-0.08..0.08);
        }
        w.set_head(&head);
        n += 1;
        let mut motion = FingerMotionConfig::default();
        if let Some(a) = &angles {
            motion.angles = Some(a.clone());
        }
        if let Some(r) = rest {
            w.set_finger(r);
        }
        let found = locate_hand_by_finger_motion(&mut w, &motion);
        let finger = match point.as_str() {
            "eval" => within_reach_eval::hand_eye::hand_point(&w, &motion),
            "sweep" => {
                // mean of the medial and distal links' origins over the motion's angles
                let start = w.finger_angle();
                let mut acc = within_reach_sim::math::Vec3::ZERO;
                let angles = [start, -1.1, 0.3];
                for a in angles {
                    w.set_finger(a);
                    acc += oracle(&w).link_pose("index_medial").unwrap().translation;
                    acc += oracle(&w).link_pose("index_distal").unwrap().translation;
                }
                w.set_finger(start);
                acc / (2.0 * angles.len() as f32)
            }
            "distal" => oracle(&w).link_pose("index_distal").expect("index").translation,
            _ => oracle(&w).link_pose("index_medial").expect("index").translation,
        };
        for side in Side::BOTH {
            let s = side as usize;
            match (
                found[s],
                oracle(&w).project(side, palm),
                oracle(&w).project(side, finger),
            ) {
                (Some(f), Some(p), Some(g)) => {
                    e_palm.push(((f[0] - p[0]).powi(2) + (f[1] - p[1]).powi(2)).sqrt());
                    e_finger.push(((f[0] - g[0]).powi(2) + (f[1] - g[1]).powi(2)).sqrt());
                }
                _ => missed += 1,
            }
        }
    }
    let q = |v: &mut Vec<f32>, p: f32| {
        v.sort_by(f32::total_cmp);
        v[((v.len() - 1) as f32 * p) as usize]
    };
    println!("{} views, {missed} missed", 2 * n);
    println!(
        "vs palm centre: median {:.2} px, p90 {:.2} px",
        q(&mut e_palm, 0.5),
        q(&mut e_palm, 0.9)
    );
    let within_2px = e_finger.iter().filter(|e| **e <= 2.0).count() as f32 / e_finger.len() as f32;
    println!(
        "vs the finger's point ({point}): median {:.2} px, p90 {:.2} px, within 2 px {:.1}%",
        q(&mut e_finger, 0.5),
        q(&mut e_finger, 0.9),
        100.0 * within_2px
    );
}
