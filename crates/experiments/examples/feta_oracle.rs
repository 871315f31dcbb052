//! Design-time upper bound for stage 3's shaping: a copy of a stage-2 directory whose f_eta is
//! refitted, on the same arm poses and with the stage's own fit, to the oracle's fixation angles
//! of a chosen point instead of the robot's own fixations. `hand` is the point the finger motion
//! localises (what stage 2 learns: only its labels' noise is removed); `palm` is the palm centre
//! (what stage 3 must bring to the object: the hand point's offset is removed too). Then
//! `within-reach train reach --from OUT` runs stage 3 on it as on any stage 2. The copy's config
//! names STAGE2_DIR's stage 1 by its absolute path, its `pairs.csv` holds the oracle's labels (the
//! poses the oracle cannot fixate dropped) and it has no `summary.json` (that was the robot's
//! f_eta). Backs EXPERIMENTS.md, "Stage 2: f_eta's error floor (what separates it from perfect
//! labels)" and "Stage 3: a perfect palm map":
//!
//! `cargo run --release -p within-reach-experiments --example feta_oracle -- STAGE2_DIR OUT hand|palm [SEED]`
//!
//! - `STAGE2_DIR`: a stage-2 directory (`RUN/hand_eye`).
//! - `OUT`: the new stage-2 directory; it must not exist.
//! - `hand|palm`: the point whose oracle fixation angles label the poses.
//! - `SEED` (default 1): the fit's seed.
//!
//! Run time on 2 cores (estimate): seconds (one fit of f_eta; BENCHMARKS.md: "seconds").
use std::path::PathBuf;

use rand::SeedableRng;
use within_reach_eval::hand_eye::{angle_error_deg, hand_point};
use within_reach_experiments::Args;
use within_reach_sim::oracle::oracle;
use within_reach_sim::{SimConfig, World};
use within_reach_stages::hand_eye::{HandEyePair, fit_f_eta, predict};
use within_reach_stages::run_dir::{files, hand_eye_files, load_hand_eye, write_pairs};

fn median(mut v: Vec<f32>) -> f32 {
    v.sort_by(f32::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f32::NAN)
}

fn main() {
    let args = Args::parse("usage: feta_oracle STAGE2_DIR OUT hand|palm [SEED]", &[]);
    let d2: PathBuf = args.required(0, "STAGE2_DIR");
    let out: PathBuf = args.required(1, "OUT");
    let point: String = args.required(2, "hand|palm");
    let seed: u64 = args.positional_or(3, "SEED", 1);
    args.finish();
    if !matches!(point.as_str(), "hand" | "palm") {
        args.fail(format!("{point}: expected hand or palm"));
    }
    let (d2, out) = (d2.as_path(), out.as_path());
    let palm = point == "palm";
    if out.exists() {
        eprintln!("{} exists: not overwritten", out.display());
        std::process::exit(2);
    }
    let mut world = World::default_robot(SimConfig::default()).expect("the shipped robot");
    let mut art = load_hand_eye(d2, &world).unwrap_or_else(|e| panic!("{}: {e}", d2.display()));
    let motion = art.run.hand_eye.finger.clone();
    world.place_object(None);

    // the oracle's labels for the same arm poses, in the same order
    let (mut pairs, mut own_err, mut skipped) = (Vec::new(), Vec::new(), 0);
    for p in &art.pairs {
        world.reset_arm(&p.q_robot);
        let o = oracle(&world);
        let target = if palm {
            o.palm_centre()
        } else {
            hand_point(&world, &motion)
        };
        let Some(q_cam) = o.fixation_angles(target) else {
            skipped += 1;
            continue;
        };
        own_err.push(angle_error_deg(&p.q_cam, &q_cam));
        pairs.push(HandEyePair {
            q_robot: p.q_robot.clone(),
            q_cam,
        });
    }
    let before: Vec<f32> = pairs
        .iter()
        .map(|p| angle_error_deg(&predict(&mut art.f_eta, &p.q_robot), &p.q_cam))
        .collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let (mut f, mse, _) = fit_f_eta(&art.run.hand_eye, &pairs, &mut rng).expect("fit");
    let after: Vec<f32> = pairs
        .iter()
        .map(|p| angle_error_deg(&predict(&mut f, &p.q_robot), &p.q_cam))
        .collect();

    std::fs::create_dir_all(out).expect("create OUT");
    for entry in std::fs::read_dir(d2).expect("read STAGE2_DIR") {
        let entry = entry.expect("entry");
        let name = entry.file_name();
        if entry.file_type().expect("type").is_file() && name != files::SUMMARY && name != files::CONFIG {
            std::fs::copy(entry.path(), out.join(&name)).expect("copy");
        }
    }
    let mut run = art.run.clone();
    run.from = std::fs::canonicalize(&art.stage1_dir)
        .expect("stage 1 exists")
        .display()
        .to_string();
    let text = within_reach_stages::config::to_toml(&run).expect("config");
    std::fs::write(out.join(files::CONFIG), text).expect("write config");
    write_pairs(&out.join(hand_eye_files::PAIRS), world.arm_dof(), &pairs).expect("write pairs");
    f.save(&out.join(hand_eye_files::F_ETA)).expect("save f_eta");
    println!(
        "{}: {} pairs ({} skipped), target {}; the robot's labels are {:.2} deg (median) from it; \
         its f_eta {:.2} deg, the refit {:.2} deg (training mse {:.2e}); written to {}",
        d2.display(),
        pairs.len(),
        skipped,
        if palm { "palm centre" } else { "hand point" },
        median(own_err),
        median(before),
        median(after),
        mse,
        out.display()
    );
}
