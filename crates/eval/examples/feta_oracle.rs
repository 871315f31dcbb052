//! Design-time upper bound for stage 3's shaping: a copy of a stage-2 directory whose f_eta is
//! refitted, on the same arm poses and with the stage's own fit, to the oracle's fixation angles
//! of a chosen point instead of the robot's own fixations. `hand` is the point the finger motion
//! localises (what stage 2 learns: only its labels' noise is removed); `palm` is the palm centre
//! (what stage 3 must bring to the object: the hand point's offset is removed too). Then
//! `within-reach train reach --from OUT` runs stage 3 on it as on any stage 2. The copy's config
//! names STAGE2_DIR's stage 1 by its absolute path, its `pairs.csv` holds the oracle's labels (the
//! poses the oracle cannot fixate dropped) and it has no `summary.json` (that was the robot's
//! f_eta). OUT must not exist:
//! `cargo run --release -p within-reach-eval --example feta_oracle -- STAGE2_DIR OUT hand|palm [SEED]`
use std::path::Path;

use rand::SeedableRng;
use within_reach_eval::hand_eye::{angle_error_deg, hand_point};
use within_reach_sim::oracle::oracle;
use within_reach_sim::{SimConfig, World};
use within_reach_stages::hand_eye::{HandEyePair, fit_f_eta, predict};
use within_reach_stages::pipeline::{files, hand_eye_files, load_hand_eye, write_pairs};

fn median(mut v: Vec<f32>) -> f32 {
    v.sort_by(f32::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f32::NAN)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 4 || !matches!(args[3].as_str(), "hand" | "palm") {
        eprintln!("usage: feta_oracle STAGE2_DIR OUT hand|palm [SEED]");
        std::process::exit(2);
    }
    let (d2, out) = (Path::new(&args[1]), Path::new(&args[2]));
    let palm = args[3] == "palm";
    let seed: u64 = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(1);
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
            q_robot: p.q_robot,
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
    write_pairs(&out.join(hand_eye_files::PAIRS), &pairs).expect("write pairs");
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
