//! Design-time check: where the changed pixels of a pre-defined motion centre, for the index
//! finger's flexion (stage 2's) and for a back-and-forth turn of one wrist joint, against the
//! oracle's projection of the palm centre, on stage 2's arm domain (`arm_centre` +- 0.8 rad) with
//! the hand in view (300 poses, seed 5). A check of whether a wrist motion would give a point
//! nearer the palm; EXPERIMENTS.md, "World: design-time poses and points (q0, the rest pose,
//! the hand point)" (no figure recorded):
//!
//! `cargo run --release -p within-reach-experiments --example wrist_loc -- [--joint J] [--amp RAD]`
//!
//! - `--joint J` (default 6): the arm joint turned (0-6).
//! - `--amp RAD` (default 0.3): the turn's amplitude.
//!
//! EXPERIMENTS.md's `J=6 A=0.3 wrist_loc` is `wrist_loc -- --joint 6 --amp 0.3`.
//! Run time on 2 cores: about 1 s (measured).
use rand::{Rng, SeedableRng};
use within_reach_experiments::Args;
use within_reach_sim::oracle::oracle;
use within_reach_sim::{GreyImage, ObjectSet, Side, SimConfig, World};
use within_reach_stages::perception::{FingerMotionConfig, locate_hand_by_finger_motion, weighted_centroid};

fn main() {
    let args = Args::parse("usage: wrist_loc [--joint J] [--amp RAD]", &[]);
    let joint: usize = args.option_or("joint", 6);
    let amp: f32 = args.option_or("amp", 0.3);
    args.finish();
    if joint >= 7 {
        args.fail(format!("--joint {joint}: expected 0 to 6"));
    }
    let mut w = World::default_robot(SimConfig::default()).expect("robot");
    let arm_centre = w.roles().posture.q0.clone();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let lim = w.arm_limits();
    let (iw, ih) = (w.config().image_width, w.config().image_height);
    let (mut e_finger, mut e_wrist, mut miss_f, mut miss_w, mut n, mut views) = (Vec::new(), Vec::new(), 0, 0, 0, 0);
    while n < 300 {
        w.place_random_object(ObjectSet::Seen, &mut rng);
        let q: [f32; 7] =
            std::array::from_fn(|i| (arm_centre[i] + rng.random_range(-0.8..0.8)).clamp(lim[i][0], lim[i][1]));
        if w.reset_arm(&q).blocked {
            continue;
        }
        let palm = oracle(&w).palm_centre();
        let Some(mut head) = oracle(&w).fixation_angles(palm) else {
            continue;
        };
        for h in head.iter_mut() {
            *h += rng.random_range(-0.08..0.08);
        }
        w.set_head(&head);
        n += 1;
        let found = locate_hand_by_finger_motion(&mut w, &FingerMotionConfig::default());
        // the wrist motion: q, q + amp, q - amp, q on one joint (a pose that would penetrate
        // something is not photographed)
        let grab = |w: &World| {
            let (mut l, mut r) = (GreyImage::default(), GreyImage::default());
            w.render_stereo(&mut l, &mut r);
            [l, r]
        };
        let mut frames = vec![grab(&w)];
        for d in [amp, -amp, 0.0] {
            let mut qq = q;
            qq[joint] = (q[joint] + d).clamp(lim[joint][0], lim[joint][1]);
            if !w.reset_arm(&qq).blocked {
                frames.push(grab(&w));
            }
        }
        w.reset_arm(&q);
        for side in Side::BOTH {
            let s = side as usize;
            let Some(p) = oracle(&w).project(side, palm) else {
                continue;
            };
            views += 1;
            let mut map = vec![0.0f32; iw * ih];
            for pair in frames.windows(2) {
                for (k, m) in map.iter_mut().enumerate() {
                    *m = m.max((pair[0][s].pixels[k] as f32 - pair[1][s].pixels[k] as f32).abs());
                }
            }
            let d = |f: [f32; 2]| ((f[0] - p[0]).powi(2) + (f[1] - p[1]).powi(2)).sqrt();
            match weighted_centroid(&map, iw, 12.0).filter(|b| b.pixels >= 3) {
                Some(b) => e_wrist.push(d(b.centroid)),
                None => miss_w += 1,
            }
            match found[s] {
                Some(f) => e_finger.push(d(f)),
                None => miss_f += 1,
            }
        }
    }
    let q = |v: &mut Vec<f32>, p: f32| {
        v.sort_by(f32::total_cmp);
        v.get(((v.len().max(1) - 1) as f32 * p) as usize)
            .copied()
            .unwrap_or(f32::NAN)
    };
    println!("{views} views of {n} poses; against the palm centre's projection:");
    println!(
        "  index flexion: median {:.2} px, p90 {:.2} px, {miss_f} missed",
        q(&mut e_finger, 0.5),
        q(&mut e_finger, 0.9)
    );
    println!(
        "  joint {joint} +-{amp}: median {:.2} px, p90 {:.2} px, {miss_w} missed",
        q(&mut e_wrist, 0.5),
        q(&mut e_wrist, 0.9)
    );
}
