//! Debug: how the finger-motion localiser's answer moves with the head (oracle used only to start
//! near the hand).
use rand::SeedableRng;
use within_reach_sim::oracle::oracle;
use within_reach_sim::{SimConfig, World};
use within_reach_stages::hand_eye::{HandEyeConfig, HandTarget};
use within_reach_stages::perception::locate_hand_by_finger_motion;
fn main() {
    let mut w = World::default_robot(SimConfig::default()).unwrap();
    let cfg = HandEyeConfig::default();
    let t = HandTarget::new(&cfg, &w);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    for _ in 0..6 {
        t.random_arm(&mut w, &mut rng);
        let p = oracle(&w).link_pose("index_medial").unwrap().translation;
        let Some(h) = oracle(&w).fixation_angles(p) else {
            continue;
        };
        print!("finger {:.2} |", w.finger_angle());
        for d in [-0.02f32, -0.01, 0.0, 0.01, 0.02] {
            w.set_head(&[h[0], h[1] + d, h[2]]);
            let f = locate_hand_by_finger_motion(&mut w, &cfg.finger);
            match f[0] {
                Some([u, v]) => print!(" ({:.1},{:.1})", u - 32.0, v - 32.0),
                None => print!(" none"),
            }
        }
        println!();
    }
}
