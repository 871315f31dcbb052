//! Stage-3 experiments in one process: trains stage 3 from a stage-2 directory (its stage 1's
//! pi_fix fixating, seed 1) for EPISODES with settings given as `--set` takes them, printing the
//! robot's and the ground truth's figures every 10% of the episodes (success, reaching, prediction
//! error, mean Q, steps per episode, final gaze error). Backs EXPERIMENTS.md's stage-3 entries
//! measured on one stage 2 ("Stage 3: an ablation from the quick preset towards Tables I-III",
//! "Stage 3: eq. (10) in degrees, squared", "Stage 3: eq. (10) as the plain 2-norm in degrees, and
//! the critic's decay", "Stage 3: the episode count and the episode length", ...; the section
//! "How to read the entries"):
//!
//! `cargo run --release -p within-reach-experiments --example reach_try -- STAGE2_DIR [EPISODES] [KEY=VALUE ...] [--preset NAME]`
//!
//! - `STAGE2_DIR`: a stage-2 directory (`RUN/hand_eye`).
//! - `EPISODES` (default 1000): training episodes.
//! - `KEY=VALUE`: keys of `ReachConfig` as `--set` takes them, e.g. `ddpg.threads=1
//!   shaping_scale=1.909859`. Keys of switches removed since (EXPERIMENTS.md names them, with the
//!   commit that still has them) are refused.
//! - `--preset NAME` (default `quick`): the preset the settings start from (`quick`, `paper`,
//!   `tiny`).
//!
//! EXPERIMENTS.md's `PRESET=paper reach_try -- S2 3000 ...` is `reach_try -- S2 3000 ... --preset
//! paper`. Run time on 2 cores (estimate): about 2 min for 2000 episodes of the quick preset
//! (BENCHMARKS.md: 129 s alone); the paper preset's longer episodes take several times that.
use rand::SeedableRng;
use std::path::PathBuf;
use within_reach_eval::reach::{BackgroundLabeller, Labeller};
use within_reach_experiments::Args;
use within_reach_sim::{SimConfig, World};
use within_reach_stages::config::Preset;
use within_reach_stages::reach::{Fixator, ReachConfig, train};
use within_reach_stages::run_dir::{load_fixation, load_hand_eye};

fn main() {
    let args = Args::parse(
        "usage: reach_try STAGE2_DIR [EPISODES] [KEY=VALUE ...] [--preset quick|paper|tiny]",
        &[],
    );
    let dir: PathBuf = args.required(0, "STAGE2_DIR");
    let episodes: usize = args.positional_or(1, "EPISODES", 1000);
    let sets: Vec<String> = args.rest(2);
    let preset: Preset = args.option_or("preset", Preset::Quick);
    args.finish();
    if episodes == 0 {
        args.fail("EPISODES must be positive");
    }
    let dir = dir.as_path();
    let world = World::default_robot(SimConfig::default()).unwrap();
    let mut s2 = load_hand_eye(dir, &world).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    let mut s1 = load_fixation(&s2.stage1_dir, &world).unwrap();
    let mut base = ReachConfig::preset(preset);
    base.episodes = episodes;
    let cfg: ReachConfig = within_reach_stages::config::resolve(&base, None, &sets).unwrap_or_else(|e| args.fail(e));
    let mut fixator = Fixator {
        config: &s1.run.fixation,
        policy: &mut s1.policy,
        localiser: &mut s1.localiser,
    };
    let mut label = BackgroundLabeller::new(Labeller::new(&world, 5));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mut win: Vec<(bool, Option<bool>, f32, f32, usize)> = Vec::new();
    let mut gaze: Vec<(bool, f32)> = Vec::new();
    train(&world, &cfg, &mut fixator, &mut s2.f_eta, &mut rng, 1, Some(&mut label), None, None, |m| {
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
