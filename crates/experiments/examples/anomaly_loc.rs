//! Trains the anomaly localiser (stage 1's object localiser) and measures it against the
//! oracle's projection of the object's centre on held-out views (seen and unseen objects), with
//! the median error per object kind; first the peaks of its anomaly maps on 300 views of the empty
//! table. Backs EXPERIMENTS.md, "Stage 1: the localiser (memory of the empty scene or the paper's
//! autoencoder)":
//!
//! `cargo run --release -p within-reach-experiments --example anomaly_loc -- [VIEWS] [EPOCHS] [OPTIONS]`
//!
//! - `VIEWS` (default 3000): background views recorded (`anomaly.background_views`).
//! - `EPOCHS` (default 6): the autoencoder's training epochs (`anomaly.epochs`).
//! - `--ae`: the paper's autoencoder instead of the memory of the empty scene;
//!   `--ae-ch A,B,..`: its conv channels.
//! - `--mstep RAD`: the memory's head-angle step (`anomaly.memory_step`).
//! - `--sigmas S`, `--minerr E`, `--erode N`, `--floor F`, `--weighted`: the detection's
//!   `threshold_sigmas`, `min_error`, `erode`, `calibrated_floor` and a weighted (not uniform)
//!   centroid, set after training.
//! - `--wide`: head angles within 0.5 rad of fixation instead of 0.25.
//! - `--ascii KIND`: for each view of an object whose kind contains KIND (e.g. `Cyan`), its
//!   left-image window: `#` object and anomalous, `o` object missed, `+` anomalous background,
//!   beside the grey levels (`--mapv`: the anomaly map x 1e4; `--empty`: the empty scene's grey
//!   levels).
//! - `--why`: prints each error above 10 px and the label of the pixel found; `--miss`: prints
//!   the first missed views' anomaly maps' maxima.
//! - `--dump DIR`: writes the empty views with an anomaly peak above 0.03 (up to 40) and their
//!   maps as `DIR/dump_N_view.png` and `DIR/dump_N_map.png` (off by default).
//!
//! EXPERIMENTS.md's command `AE=1 SIGMAS=4 MINERR=0.002 ERODE=0 WEIGHTED=1 WIDE=1 anomaly_loc --
//! 2000 6` is `anomaly_loc -- 2000 6 --ae --sigmas 4 --minerr 0.002 --erode 0 --weighted --wide`.
//! Run time on 2 cores: about 4 s with the memory (measured, `-- 3000 6 --wide`); `--ae` trains the
//! autoencoder first, minutes (estimate).
use rand::{Rng, SeedableRng};
use std::time::Instant;
use within_reach_experiments::Args;
use within_reach_sim::oracle::oracle;
use within_reach_sim::{GreyImage, ObjectSet, Side, SimConfig, World};
use within_reach_stages::perception::{AnomalyConfig, AnomalyLocaliser, ObjectLocaliser};

const USAGE: &str = "usage: anomaly_loc [VIEWS] [EPOCHS] [--ae] [--ae-ch A,B,..] [--mstep RAD] [--sigmas S] \
[--minerr E] [--erode N] [--floor F] [--weighted] [--wide] [--ascii KIND [--mapv | --empty]] [--why] [--miss] \
[--dump DIR]";

fn main() {
    let args = Args::parse(USAGE, &["ae", "weighted", "wide", "mapv", "empty", "why", "miss"]);
    let views = args.positional_or(0, "VIEWS", 3000);
    let epochs = args.positional_or(1, "EPOCHS", 6);
    let memory_step: Option<f32> = args.option("mstep");
    let autoencoder = args.switch("ae");
    let ae_channels: Option<Vec<usize>> = args.list("ae-ch");
    let sigmas: Option<f32> = args.option("sigmas");
    let min_error: Option<f32> = args.option("minerr");
    let weighted = args.switch("weighted");
    let erode: Option<usize> = args.option("erode");
    let floor: Option<f32> = args.option("floor");
    let dump: Option<std::path::PathBuf> = args.option("dump");
    let ascii: Option<String> = args.option("ascii");
    let (mapv, empty) = (args.switch("mapv"), args.switch("empty"));
    let wide = args.switch("wide");
    let (why, miss) = (args.switch("why"), args.switch("miss"));
    args.finish();
    if let Some(d) = &dump {
        std::fs::create_dir_all(d).unwrap_or_else(|e| panic!("{}: {e}", d.display()));
    }
    let mut w = World::default_robot(SimConfig::default()).expect("robot");
    w.reset_arm(&w.roles().posture.rest.clone());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mut cfg = AnomalyConfig {
        background_views: views,
        epochs,
        ..Default::default()
    };
    if let Some(v) = memory_step {
        cfg.memory_step = v;
    }
    if autoencoder {
        cfg.model = within_reach_stages::perception::BackgroundModel::Autoencoder;
    }
    if let Some(ch) = ae_channels {
        cfg.autoencoder.conv_channels = ch;
    }
    let t = Instant::now();
    let (mut loc, mse) = AnomalyLocaliser::train(&w, &cfg, &mut rng).expect("trains");
    println!(
        "trained on {views} views, {epochs} epochs in {:.1} s, mse {mse:.5}",
        t.elapsed().as_secs_f64()
    );
    if let Some(v) = sigmas {
        loc.config.threshold_sigmas = v;
    }
    if let Some(v) = min_error {
        loc.config.min_error = v;
    }
    if weighted {
        loc.config.uniform_centroid = false;
    }
    if let Some(v) = erode {
        loc.config.erode = v;
    }
    if let Some(f) = floor {
        loc.config.calibrated_floor = Some(f);
    }
    println!("calibrated floor {:?}", loc.config.calibrated_floor);
    {
        let mut e = w.clone();
        e.place_object(None);
        let mut peaks = Vec::new();
        let (mut l, mut r) = (GreyImage::default(), GreyImage::default());
        for _ in 0..300 {
            e.set_head(&[
                rng.random_range(-1.1..-0.2),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            ]);
            e.render_stereo(&mut l, &mut r);
            let m = loc.anomaly_maps(e.head_angles(), &l, &r);
            let pk = m[..4096].iter().copied().fold(0.0f32, f32::max);
            if let Some(dir) = dump.as_deref()
                && pk > 0.03
                && peaks.len() < 40
            {
                let n = peaks.len();
                l.save_png(&dir.join(format!("dump_{n}_view.png"))).unwrap();
                let mx = pk.max(1e-6);
                let px: Vec<u8> = m[..4096].iter().map(|v| (255.0 * v / mx).min(255.0) as u8).collect();
                GreyImage {
                    width: 64,
                    height: 64,
                    pixels: px,
                    rgb: Vec::new(),
                }
                .save_png(&dir.join(format!("dump_{n}_map.png")))
                .unwrap();
                println!("dump {n}: head {:?} peak {pk:.4}", e.head_angles());
            }
            peaks.push(pk);
            peaks.push(m[4096..].iter().copied().fold(0.0f32, f32::max));
        }
        peaks.sort_by(f32::total_cmp);
        let q = |p: f32| peaks[((peaks.len() - 1) as f32 * p) as usize];
        println!(
            "empty-view peaks: q50 {:.4} q80 {:.4} q90 {:.4} q95 {:.4} q99 {:.4}",
            q(0.5),
            q(0.8),
            q(0.9),
            q(0.95),
            q(0.99)
        );
    }
    for set in [ObjectSet::Seen, ObjectSet::Unseen] {
        let (mut errs, mut missed, mut n) = (Vec::new(), 0, 0);
        let (mut false_pos, mut absent) = (0, 0);
        let mut signed: Vec<(f32, f32)> = Vec::new();
        let mut per_kind: std::collections::BTreeMap<String, Vec<f32>> = Default::default();
        let t = Instant::now();
        for _ in 0..300 {
            w.place_random_object(set, &mut rng);
            let c = oracle(&w).object_centre().expect("placed");
            let mut head = oracle(&w).fixation_angles(c).expect("fixable");
            head[0] += rng.random_range(-0.15..0.15);
            let spread = if wide { 0.5 } else { 0.25 };
            head[1] += rng.random_range(-spread..spread);
            head[2] += rng.random_range(-spread..spread);
            head[0] = head[0].clamp(-1.1, -0.2); // the fixation task's tilt range
            w.set_head(&head);
            let (mut l, mut r) = (GreyImage::default(), GreyImage::default());
            w.render_stereo(&mut l, &mut r);
            let found = loc.locate(&w, &l, &r);
            if let Some(want) = &ascii {
                let kind = oracle(&w).object().map(|o| format!("{:?}", o.kind)).unwrap_or_default();
                if kind.contains(want.as_str()) {
                    let m = loc.anomaly_maps(w.head_angles(), &l, &r);
                    let labels = oracle(&w).labels(Side::Left);
                    let obj: Vec<usize> = (0..4096)
                        .filter(|&i| labels[i] == within_reach_sim::oracle::Label::Object)
                        .collect();
                    let mut e2 = w.clone();
                    e2.place_object(None);
                    let (mut l2, mut r2) = (GreyImage::default(), GreyImage::default());
                    e2.render_stereo(&mut l2, &mut r2);
                    if !obj.is_empty() {
                        let (i0, i1) = (
                            obj.iter().map(|i| i % 64).min().unwrap(),
                            obj.iter().map(|i| i % 64).max().unwrap(),
                        );
                        let (j0, j1) = (
                            obj.iter().map(|i| i / 64).min().unwrap(),
                            obj.iter().map(|i| i / 64).max().unwrap(),
                        );
                        println!("{kind} found {:?}", found[0]);
                        for j in j0.saturating_sub(2)..(j1 + 3).min(64) {
                            let row: String = (i0.saturating_sub(2)..(i1 + 3).min(64))
                                .map(|i| {
                                    let k = j * 64 + i;
                                    let o = labels[k] == within_reach_sim::oracle::Label::Object;
                                    let a = m[k] > 0.0003;
                                    match (o, a) {
                                        (true, true) => '#',
                                        (true, false) => 'o',
                                        (false, true) => '+',
                                        _ => '.',
                                    }
                                })
                                .collect();
                            let grey: String = (i0.saturating_sub(2)..(i1 + 3).min(64))
                                .map(|i| {
                                    if empty {
                                        format!("{:3}", l2.pixels[j * 64 + i])
                                    } else if mapv {
                                        format!("{:3}", ((m[j * 64 + i] * 1e4) as i32).min(999))
                                    } else {
                                        format!("{:3}", l.pixels[j * 64 + i])
                                    }
                                })
                                .collect();
                            println!("  {row}   {grey}");
                        }
                    }
                }
            }
            for side in Side::BOTH {
                // the object's image position: the centroid of its visible pixels
                let labels = oracle(&w).labels(side);
                let (mut k, mut su, mut sv) = (0.0f32, 0.0f32, 0.0f32);
                for (idx, l) in labels.iter().enumerate() {
                    if *l == within_reach_sim::oracle::Label::Object {
                        k += 1.0;
                        su += (idx % 64) as f32 + 0.5;
                        sv += (idx / 64) as f32 + 0.5;
                    }
                }
                if k < 1.0 {
                    absent += 1;
                    false_pos += found[side as usize].is_some() as usize;
                    continue;
                }
                let p = [su / k, sv / k];
                if p[0] < 0.0 || p[1] < 0.0 || p[0] > 64.0 || p[1] > 64.0 {
                    continue;
                }
                n += 1;
                match found[side as usize] {
                    Some(f) => {
                        let e = ((f[0] - p[0]).powi(2) + (f[1] - p[1]).powi(2)).sqrt();
                        if e > 10.0 && why {
                            let labels = oracle(&w).labels(side);
                            let (i, j) = ((f[0] as usize).min(63), (f[1] as usize).min(63));
                            println!("  miss: found {f:?} on {:?}, object at {p:?}", labels[j * 64 + i]);
                        }
                        if e < 10.0 {
                            signed.push((f[0] - p[0], f[1] - p[1]));
                        }
                        let kind = oracle(&w)
                            .object()
                            .map(|o| format!("{:?}/{:?}", o.kind.shape, o.kind.colour));
                        per_kind.entry(kind.unwrap_or_default()).or_default().push(e);
                        errs.push(e)
                    }
                    None => {
                        missed += 1;
                        if miss && missed < 25 {
                            let m = loc.anomaly_maps(w.head_angles(), &l, &r);
                            let map = &m[side as usize * 4096..(side as usize + 1) * 4096];
                            let inside = labels
                                .iter()
                                .zip(map)
                                .filter(|(l, _)| **l == within_reach_sim::oracle::Label::Object)
                                .map(|(_, v)| *v)
                                .fold(0.0f32, f32::max);
                            let all = map.iter().copied().fold(0.0f32, f32::max);
                            let mean = map.iter().sum::<f32>() / 4096.0;
                            if missed < 3 {
                                let mut e2 = w.clone();
                                e2.place_object(None);
                                let (mut l2, mut r2) = (GreyImage::default(), GreyImage::default());
                                e2.render_stereo(&mut l2, &mut r2);
                                let (img, bg) = if side as usize == 0 { (&l, &l2) } else { (&r, &r2) };
                                let vals: Vec<(u8, u8)> = labels
                                    .iter()
                                    .enumerate()
                                    .filter(|(_, l)| **l == within_reach_sim::oracle::Label::Object)
                                    .map(|(i, _)| (img.pixels[i], bg.pixels[i]))
                                    .take(12)
                                    .collect();
                                println!("  object vs empty grey values: {vals:?}");
                            }
                            println!(
                                "  missed: {k} object px at {p:?}, max map on object {inside:.4}, max map {all:.4}, mean {mean:.4}, {:?}",
                                oracle(&w).object().map(|o| o.kind)
                            );
                        }
                    }
                }
            }
        }
        let kinds: Vec<String> = per_kind
            .iter_mut()
            .map(|(k, v)| {
                v.sort_by(f32::total_cmp);
                format!("{k} {:.2}", v[v.len() / 2])
            })
            .collect();
        println!("median error per kind: {}", kinds.join(", "));
        let m = signed.len() as f32;
        println!(
            "mean signed (du, dv) over good detections: ({:.2}, {:.2})",
            signed.iter().map(|s| s.0).sum::<f32>() / m,
            signed.iter().map(|s| s.1).sum::<f32>() / m
        );
        println!("object absent from {absent} images, detected anyway in {false_pos}");
        errs.sort_by(f32::total_cmp);
        let q = |p: f32| errs[((errs.len() - 1) as f32 * p) as usize];
        println!(
            "{set:?}: {n} views with the object in the image, {missed} missed; error median {:.2} px, p90 {:.2} px, p99 {:.2} px ({:.2} ms per stereo pair)",
            q(0.5),
            q(0.9),
            q(0.99),
            t.elapsed().as_secs_f64() * 1000.0 / 300.0
        );
    }
}
