//! Would colour cameras help the anomaly localiser? A design-time measurement: on views near
//! fixation (seen and unseen objects), the object's position from the error against the empty
//! scene rendered at the very same head angles (a perfect memory, the upper bound of any model
//! of the empty scene), in grey (the robot's cameras) and in colour, through the localiser's own
//! filtering and threshold; and from the robot's real memories, grey and colour
//! (`anomaly.colour`), for reference. Errors against the oracle's projection of the object's
//! centre (what `eval fixation` scores), per object kind. Backs EXPERIMENTS.md, "Stage 1: colour
//! or grey cameras" (`fixation.anomaly.colour = true`, stage 1's default):
//!
//! `cargo run --release -p within-reach-experiments --example colour_loc -- [VIEWS]`
//!
//! - `VIEWS` (default 300): stereo views per object set.
//!
//! Run time on 2 cores: about 7 s for `-- 100` (measured), about 20 s at the default (estimate).
use rand::{Rng, SeedableRng};
use std::collections::BTreeMap;
use within_reach_experiments::Args;
use within_reach_sim::oracle::oracle;
use within_reach_sim::{GreyImage, ObjectSet, RgbImage, Side, SimConfig, World};
use within_reach_stages::perception::{AnomalyConfig, AnomalyLocaliser, ObjectLocaliser};

fn main() {
    let args = Args::parse("usage: colour_loc [VIEWS]", &[]);
    let n: usize = args.positional_or(0, "VIEWS", 300);
    args.finish();
    let mut w = World::default_robot(SimConfig::default()).expect("robot");
    w.reset_arm(&w.roles().posture.rest.clone());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let grey_cfg = AnomalyConfig {
        colour: false,
        ..Default::default()
    };
    let (mut loc, _) = AnomalyLocaliser::train(&w, &grey_cfg, &mut rng).expect("trains");
    let colour_cfg = AnomalyConfig {
        colour: true,
        ..grey_cfg
    };
    let (mut colour_loc, _) = AnomalyLocaliser::train(&w, &colour_cfg, &mut rng).expect("trains");
    w.set_colour_cameras(true); // the grey is the same to the bit
    const MODELS: [&str; 5] = [
        "memory (grey)",
        "perfect grey",
        "perfect colour (mean)",
        "perfect colour (max)",
        "memory (colour)",
    ];
    for set in [ObjectSet::Seen, ObjectSet::Unseen] {
        // per model: errors, misses; per model and kind: errors
        let mut errs: Vec<Vec<f32>> = vec![Vec::new(); MODELS.len()];
        let mut missed = vec![0usize; MODELS.len()];
        let mut per_kind: Vec<BTreeMap<String, Vec<f32>>> = vec![BTreeMap::new(); MODELS.len()];
        let mut views = 0;
        while views < n {
            w.place_random_object(set, &mut rng);
            let o = oracle(&w);
            let c = o.object_centre().expect("placed");
            let Some(mut head) = o.fixation_angles(c) else { continue };
            let kind = o
                .object()
                .map(|b| format!("{:?}/{:?}", b.kind.shape, b.kind.colour))
                .unwrap_or_default();
            head[0] = (head[0] + rng.random_range(-0.15..0.15)).clamp(-1.1, -0.2);
            head[1] += rng.random_range(-0.25..0.25);
            head[2] += rng.random_range(-0.25..0.25);
            w.set_head(&head);
            let (mut l, mut r) = (GreyImage::default(), GreyImage::default());
            w.render_stereo(&mut l, &mut r);
            let real = loc.locate(&w, &l, &r);
            let real_colour = colour_loc.locate(&w, &l, &r);
            let mut empty = w.clone();
            empty.place_object(None);
            for side in Side::BOTH {
                let Some(truth) = oracle(&w).project(side, c) else {
                    continue;
                };
                if !(0.0..64.0).contains(&truth[0]) || !(0.0..64.0).contains(&truth[1]) {
                    continue;
                }
                let (mut g, mut g0) = (GreyImage::default(), GreyImage::default());
                let (mut rgb, mut rgb0) = (RgbImage::default(), RgbImage::default());
                w.render_camera(side, &mut g);
                empty.render_camera(side, &mut g0);
                w.render_camera_rgb(side, &mut rgb);
                empty.render_camera_rgb(side, &mut rgb0);
                let d = |a: u8, b: u8| ((a as f32 - b as f32) / 255.0).powi(2);
                let grey: Vec<f32> = g.pixels.iter().zip(&g0.pixels).map(|(&a, &b)| d(a, b)).collect();
                let channels = |k: usize| (0..3).map(move |ch| (3 * k + ch, 3 * k + ch));
                let mean: Vec<f32> = (0..g.pixels.len())
                    .map(|k| channels(k).map(|(i, j)| d(rgb.pixels[i], rgb0.pixels[j])).sum::<f32>() / 3.0)
                    .collect();
                let max: Vec<f32> = (0..g.pixels.len())
                    .map(|k| {
                        channels(k)
                            .map(|(i, j)| d(rgb.pixels[i], rgb0.pixels[j]))
                            .fold(0.0, f32::max)
                    })
                    .collect();
                let found = [
                    real[side as usize],
                    loc.locate_in_error_map(&grey),
                    loc.locate_in_error_map(&mean),
                    loc.locate_in_error_map(&max),
                    real_colour[side as usize],
                ];
                for (m, f) in found.iter().enumerate() {
                    match f {
                        Some(f) => {
                            let e = (f[0] - truth[0]).hypot(f[1] - truth[1]);
                            errs[m].push(e);
                            per_kind[m].entry(kind.clone()).or_default().push(e);
                        }
                        None => missed[m] += 1,
                    }
                }
            }
            views += 1;
        }
        println!("{set:?} objects, {n} stereo views near fixation, error against the projected centre:");
        for (m, name) in MODELS.iter().enumerate() {
            let e = &mut errs[m];
            e.sort_by(f32::total_cmp);
            let q = |p: f64| {
                e.get(((e.len().max(1) - 1) as f64 * p) as usize)
                    .copied()
                    .unwrap_or(f32::NAN)
            };
            let within = e.iter().filter(|&&v| v <= 1.0).count() as f64 / e.len().max(1) as f64;
            let kinds: Vec<String> = per_kind[m]
                .iter_mut()
                .map(|(k, v)| {
                    v.sort_by(f32::total_cmp);
                    format!("{k} {:.2}", v[v.len() / 2])
                })
                .collect();
            println!(
                "  {name:22} median {:.2} px, p90 {:.2} px, within 1 px {:.1}%, missed {}; per kind: {}",
                q(0.5),
                q(0.9),
                100.0 * within,
                missed[m],
                kinds.join(", ")
            );
        }
    }
}
