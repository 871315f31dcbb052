//! Stage-3 experiments in one process: `cargo run --release -p within-reach-eval --example
//! reach_try -- STAGE2_DIR [episodes] [key=value ...]` (keys as `--set`), printing the robot's
//! and the ground truth's figures every 10% of the episodes. `PRESET=paper` starts from the
//! paper preset instead of the quick one.
use rand::SeedableRng;
use std::path::Path;
use within_reach_eval::reach::Labeller;
use within_reach_sim::{SimConfig, World};
use within_reach_stages::pipeline::{load_fixation, load_hand_eye};
use within_reach_stages::reach::{Fixator, ReachConfig, train};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let dir = Path::new(&args[1]);
    let episodes: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1000);
    let sets: Vec<String> = args.iter().skip(3).cloned().collect();
    let world = World::default_robot(SimConfig::default()).unwrap();
    let mut s2 = load_hand_eye(dir, &world).unwrap();
    let mut s1 = load_fixation(&s2.stage1_dir, &world).unwrap();
    let preset = std::env::var("PRESET").unwrap_or_else(|_| "quick".into());
    let mut base = ReachConfig::preset(&preset).unwrap_or_else(|| panic!("PRESET={preset}: no such preset"));
    base.episodes = episodes;
    let cfg: ReachConfig = within_reach_stages::config::resolve(&base, None, &sets).unwrap();
    let mut fixator = Fixator {
        config: &s1.run.fixation,
        policy: &mut s1.policy,
        localiser: &mut s1.localiser,
    };
    let mut labeller = Labeller::new(&world, 5);
    let mut label = |w: &World| labeller.label(w);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mut win: Vec<(bool, Option<bool>, f32, f32, usize)> = Vec::new();
    let mut gaze: Vec<(bool, f32)> = Vec::new();
    train(&world, &cfg, &mut fixator, &mut s2.f_eta, &mut rng, Some(&mut label), None, None, |m| {
        win.push((m.success, m.reachable, m.predicted, m.mean_q, m.steps));
        if m.reachable == Some(true) {
            gaze.push((m.success, m.final_gaze_error));
        }
        if (m.episode + 1) % (episodes / 10).max(1) == 0 {
            let (mut reach, mut touched, mut wrong, mut n, mut succ, mut steps) = (0, 0, 0, 0, 0, 0);
            for &(s, r, p, _, st) in &win {
                succ += s as usize;
                steps += st;
                if let Some(r) = r {
                    n += 1;
                    reach += r as usize;
                    touched += (r && s) as usize;
                    wrong += ((p > 0.5) != r) as usize;
                }
            }
            println!(
                "ep {:>6}: success {:>5.1}%, reaching {:>5.1}% of {reach}, pred err {:>5.1}%, mean_q {:>8.3}, steps/ep {:>5.1}, {:.0} s",
                m.episode + 1,
                100.0 * succ as f64 / win.len() as f64,
                100.0 * touched as f64 / reach.max(1) as f64,
                100.0 * wrong as f64 / n.max(1) as f64,
                m.mean_q,
                steps as f64 / win.len() as f64,
                m.wall_s
            );
            let med = |ok: bool| {
                let mut v: Vec<f32> = gaze.iter().filter(|g| g.0 == ok).map(|g| g.1).collect();
                v.sort_by(f32::total_cmp);
                v.get(v.len() / 2).copied().unwrap_or(f32::NAN)
            };
            println!("           reachable: final gaze error median {:.3} rad touched, {:.3} rad missed", med(true), med(false));
            win.clear();
            gaze.clear();
        }
    })
    .unwrap();
}
