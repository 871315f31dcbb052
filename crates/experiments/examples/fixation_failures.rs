//! Where a trained pi_fix fails: per held-out episode (seen objects seed 11, unseen seed 12), the
//! steps taken and the worse eye's projection error at the end, split into time-outs (the policy
//! never met its own `success_px` rule) and stops (it judged itself done) that missed the 2 px
//! oracle criterion; then the success per object kind (shape and colour). Backs EXPERIMENTS.md,
//! "Stage 1: where the fixations fail (grey cameras)", "Stage 1: the stopping threshold
//! (success_px 1.5 or 1.0)" and "Stage 1: the actor's input (raw pixels, foreground maps, the
//! perceived vector)":
//!
//! `cargo run --release -p within-reach-experiments --example fixation_failures -- STAGE1_DIR [EPISODES]`
//!
//! - `STAGE1_DIR`: a stage-1 directory (`RUN/fixation`).
//! - `EPISODES` (default 200): held-out episodes per object set.
//!
//! Run time on 2 cores (estimate): about a minute (the memory recorded again, 2 x EPISODES
//! episodes of up to 16 steps).
use rand::SeedableRng;
use within_reach_eval::fixation::fixation_error;
use within_reach_experiments::Args;
use within_reach_sim::{ObjectSet, SimConfig, World};
use within_reach_stages::fixation::run_policy_episode;
use within_reach_stages::run_dir::load_fixation;

fn main() {
    let args = Args::parse("usage: fixation_failures STAGE1_DIR [EPISODES]", &[]);
    let dir: std::path::PathBuf = args.required(0, "STAGE1_DIR");
    let n: usize = args.positional_or(1, "EPISODES", 200);
    args.finish();
    let world = World::default_robot(SimConfig::default()).expect("robot");
    let mut art = load_fixation(&dir, &world).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    for (set, seed) in [(ObjectSet::Seen, 11u64), (ObjectSet::Unseen, 12)] {
        let cfg = art.run.fixation.clone();
        let mut task = cfg.head_task(&world);
        task.config.object_set = set;
        task.world.reset_arm(&world.roles().posture.rest.clone());
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let (mut ok, mut timeout_fail, mut stop_fail, mut timeout_ok) = (0, 0, 0, 0);
        let mut stop_errs = Vec::new();
        let mut timeout_errs = Vec::new();
        let mut per_kind: std::collections::BTreeMap<String, (usize, usize)> = Default::default();
        for _ in 0..n {
            let steps = run_policy_episode(&cfg, &mut task, &mut art.policy, &mut art.localiser, &mut rng);
            let (p, _) = fixation_error(&task.world);
            let timed_out = steps >= cfg.task.max_steps;
            let kind = within_reach_sim::oracle::oracle(&task.world)
                .object()
                .map(|o| format!("{:?}/{:?}", o.kind.shape, o.kind.colour));
            let e = per_kind.entry(kind.unwrap_or_default()).or_default();
            e.0 += (p <= 2.0) as usize;
            e.1 += 1;
            match (p <= 2.0, timed_out) {
                (true, false) => ok += 1,
                (true, true) => timeout_ok += 1,
                (false, true) => {
                    timeout_fail += 1;
                    timeout_errs.push(p)
                }
                (false, false) => {
                    stop_fail += 1;
                    stop_errs.push(p)
                }
            }
        }
        stop_errs.sort_by(f32::total_cmp);
        timeout_errs.sort_by(f32::total_cmp);
        let med = |v: &[f32]| if v.is_empty() { f32::NAN } else { v[v.len() / 2] };
        println!(
            "{set:?}: success {ok} (+{timeout_ok} at the time-out) of {n}; failed stops {stop_fail} (median {:.2} px), failed time-outs {timeout_fail} (median {:.2} px)",
            med(&stop_errs),
            med(&timeout_errs)
        );
        let kinds: Vec<String> = per_kind.iter().map(|(k, (ok, n))| format!("{k} {ok}/{n}")).collect();
        println!("  per kind: {}", kinds.join(", "));
    }
}
