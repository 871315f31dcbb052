//! Perception without an oracle, checked against the oracle.
use rand::{Rng, SeedableRng};
use within_reach_sim::math::Vec3;
use within_reach_sim::oracle::oracle;
use within_reach_sim::{GreyImage, ObjectSet, Side, SimConfig, World};
use within_reach_stages::perception::{FingerMotionConfig, largest_blob, locate_hand_by_finger_motion};

#[test]
fn largest_blob_picks_the_heaviest_component_and_its_weighted_centroid() {
    let (w, h) = (10, 8);
    let mut map = vec![0.0f32; w * h];
    // a light 3-pixel blob and a heavy 2-pixel one
    for i in 0..3 {
        map[w + i] = 1.0;
    }
    map[5 * w + 7] = 3.0;
    map[5 * w + 8] = 1.0;
    let b = largest_blob(&map, w, h, 0.5).expect("two blobs");
    assert_eq!(b.pixels, 2);
    assert!((b.mass - 4.0).abs() < 1e-6);
    // weighted: (3 * 7.5 + 1 * 8.5) / 4 = 7.75, row 5.5
    assert!((b.centroid[0] - 7.75).abs() < 1e-6 && (b.centroid[1] - 5.5).abs() < 1e-6);
    assert!(largest_blob(&map, w, h, 5.0).is_none());
    // diagonal neighbours are not connected (4-connectivity)
    let mut diag = vec![0.0f32; w * h];
    diag[0] = 1.0;
    diag[w + 1] = 2.0;
    assert_eq!(largest_blob(&diag, w, h, 0.5).expect("blobs").pixels, 1);
}

#[test]
fn finger_motion_finds_the_hand_near_the_oracles_projection_of_the_finger() {
    let mut w = World::default_robot(SimConfig::default()).expect("robot");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let lim = w.arm_limits();
    let (mut errors, mut views) = (Vec::new(), 0);
    while views < 40 {
        w.place_random_object(ObjectSet::Seen, &mut rng);
        let q: [f32; 7] = std::array::from_fn(|i| rng.random_range(lim[i][0]..lim[i][1]));
        if w.reset_arm(&q).blocked || oracle(&w).palm_centre().z < 0.02 {
            continue;
        }
        let palm = oracle(&w).palm_centre();
        let Some(head) = oracle(&w).fixation_angles(palm) else {
            continue;
        };
        w.set_head(&head);
        views += 1;
        let before = w.state();
        let found = locate_hand_by_finger_motion(&mut w, &FingerMotionConfig::default());
        // the motion leaves the world as it was
        assert_eq!(w.state(), before);
        let finger = oracle(&w).link_pose("index_medial").expect("index finger").translation;
        for side in Side::BOTH {
            if let (Some(f), Some(p)) = (found[side as usize], oracle(&w).project(side, finger)) {
                errors.push(((f[0] - p[0]).powi(2) + (f[1] - p[1]).powi(2)).sqrt());
            }
        }
    }
    assert!(
        errors.len() >= 40,
        "the finger was seen in only {} of 80 views",
        errors.len()
    );
    errors.sort_by(f32::total_cmp);
    let median = errors[errors.len() / 2];
    assert!(median < 3.0, "median error {median} px");
}

/// The visible-pixel centroid of the object in `side`'s image, if any pixel shows it.
fn visible_centroid(w: &World, side: Side) -> Option<[f32; 2]> {
    let labels = oracle(w).labels(side);
    let (mut k, mut su, mut sv) = (0.0f32, 0.0f32, 0.0f32);
    for (idx, l) in labels.iter().enumerate() {
        if *l == within_reach_sim::oracle::Label::Object {
            k += 1.0;
            su += (idx % 64) as f32 + 0.5;
            sv += (idx / 64) as f32 + 0.5;
        }
    }
    (k >= 12.0).then(|| [su / k, sv / k])
}

#[test]
fn the_background_memory_localiser_finds_objects_and_ignores_the_empty_scene() {
    use within_reach_stages::perception::{AnomalyConfig, AnomalyLocaliser, ObjectLocaliser};
    let mut w = World::default_robot(SimConfig::default()).expect("robot");
    w.reset_arm(&w.roles().posture.rest.clone());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let cfg = AnomalyConfig {
        memory_step: 0.03,
        tilt: Some([-1.1, -0.3]),
        pan: Some([-0.8, 0.8]),
        ..Default::default()
    };
    let (mut loc, _) = AnomalyLocaliser::train(&w, &cfg, &mut rng).expect("records");
    let (mut l, mut r) = (GreyImage::default(), GreyImage::default());
    let (mut errors, mut shown, mut found) = (Vec::new(), 0, 0);
    for set in [ObjectSet::Seen, ObjectSet::Unseen] {
        for _ in 0..60 {
            w.place_random_object(set, &mut rng);
            let c = oracle(&w).object_centre().expect("placed");
            let Some(mut head) = oracle(&w).fixation_angles(c) else {
                continue;
            };
            for (h, s) in head.iter_mut().zip([0.1, 0.2, 0.2]) {
                *h += rng.random_range(-s..s);
            }
            head[0] = head[0].clamp(-1.1, -0.3);
            w.set_head(&head);
            w.render_stereo(&mut l, &mut r);
            let got = loc.locate(&w, &l, &r);
            for side in Side::BOTH {
                if let Some(p) = visible_centroid(&w, side) {
                    shown += 1;
                    if let Some(g) = got[side as usize] {
                        found += 1;
                        errors.push(((g[0] - p[0]).powi(2) + (g[1] - p[1]).powi(2)).sqrt());
                    }
                }
            }
        }
    }
    errors.sort_by(f32::total_cmp);
    let median = errors[errors.len() / 2];
    let p90 = errors[errors.len() * 9 / 10];
    assert!(found as f32 >= 0.85 * shown as f32, "found {found} of {shown}");
    assert!(median < 1.2, "median {median} px");
    assert!(p90 < 4.0, "p90 {p90} px");
    // the empty scene: (almost) never a detection
    let false_detections = empty_scene_detections(&mut w, &mut loc, &mut rng, 100);
    assert!(
        false_detections <= 5,
        "{false_detections} detections in 200 empty images"
    );
}

#[test]
fn a_colour_memory_finds_the_objects_whose_grey_is_the_tables() {
    use within_reach_sim::scene::Colour;
    use within_reach_stages::perception::{AnomalyConfig, AnomalyLocaliser, Foreground, ObjectLocaliser};
    let mut w = World::default_robot(SimConfig::default()).expect("robot");
    w.reset_arm(&w.roles().posture.rest.clone());
    let cfg = AnomalyConfig {
        memory_step: 0.03,
        tilt: Some([-1.1, -0.3]),
        pan: Some([-0.8, 0.8]),
        ..Default::default()
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let (mut grey, _) = AnomalyLocaliser::train(&w, &cfg, &mut rng).expect("records");
    let colour_cfg = AnomalyConfig { colour: true, ..cfg };
    let (mut colour, _) = AnomalyLocaliser::train(&w, &colour_cfg, &mut rng).expect("records");
    let fg = Foreground::of(&colour).expect("a memory");
    assert!(fg.colour() && !Foreground::of(&grey).expect("a memory").colour());
    w.set_colour_cameras(true);
    let (mut l, mut r) = (GreyImage::default(), GreyImage::default());
    // per localiser: errors against the projected centre on the low-contrast kinds, on all
    let (mut low, mut all) = ([Vec::new(), Vec::new()], [Vec::new(), Vec::new()]);
    let mut views = 0;
    while views < 50 {
        w.place_random_object(ObjectSet::Unseen, &mut rng);
        let o = oracle(&w);
        let c = o.object_centre().expect("placed");
        let kind = o.object().expect("placed").kind;
        let Some(mut head) = o.fixation_angles(c) else { continue };
        for (h, s) in head.iter_mut().zip([0.1, 0.2, 0.2]) {
            *h += rng.random_range(-s..s);
        }
        head[0] = head[0].clamp(-1.1, -0.3);
        w.set_head(&head);
        w.render_stereo(&mut l, &mut r);
        let found = [grey.locate(&w, &l, &r), colour.locate(&w, &l, &r)];
        for side in Side::BOTH {
            let Some(p) = oracle(&w).project(side, c) else { continue };
            if !(4.0..60.0).contains(&p[0]) || !(4.0..60.0).contains(&p[1]) {
                continue;
            }
            for (m, f) in found.iter().enumerate() {
                // a miss counts as a large error
                let e = f[side as usize].map_or(64.0, |g| (g[0] - p[0]).hypot(g[1] - p[1]));
                all[m].push(e);
                if matches!(kind.colour, Colour::Orange | Colour::Cyan) {
                    low[m].push(e);
                }
            }
        }
        views += 1;
    }
    let median = |v: &mut Vec<f32>| {
        v.sort_by(f32::total_cmp);
        v[v.len() / 2]
    };
    let (g_low, c_low) = (median(&mut low[0]), median(&mut low[1]));
    let (g_all, c_all) = (median(&mut all[0]), median(&mut all[1]));
    assert!(low[0].len() >= 10, "{} low-contrast views", low[0].len());
    assert!(
        c_low < 0.5 && c_low < 0.6 * g_low,
        "orange/cyan: colour {c_low} px, grey {g_low} px"
    );
    assert!(
        c_all < 0.5 && c_all <= g_all,
        "all unseen: colour {c_all} px, grey {g_all} px"
    );
    // the colour foreground is one map per eye, as large as the image, in [0, 1]
    let mut maps = Vec::new();
    fg.maps(w.head_angles(), &l, &r, &mut maps);
    assert_eq!(maps.len(), 2 * 64 * 64);
    assert!(maps.iter().all(|v| (0.0..=1.0).contains(v)));
    // the empty scene in colour: (almost) never a detection
    let false_detections = empty_scene_detections(&mut w, &mut colour, &mut rng, 60);
    assert!(
        false_detections <= 3,
        "{false_detections} detections in 120 empty images"
    );
    // a colour localiser given grey images is a wiring error, named
    w.set_colour_cameras(false);
    w.render_stereo(&mut l, &mut r);
    let refused = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| colour.locate(&w, &l, &r)));
    assert!(refused.is_err());
    // and the autoencoder has no colour
    let ae = AnomalyConfig {
        colour: true,
        model: within_reach_stages::perception::BackgroundModel::Autoencoder,
        ..Default::default()
    };
    let err = AnomalyLocaliser::train(&w, &ae, &mut rng).err().expect("refused");
    assert!(err.to_string().contains("anomaly.colour"), "{err}");
}

/// Detections of `loc` in `views` stereo views of the empty scene from random head angles (the
/// object removed from `w`).
fn empty_scene_detections(
    w: &mut World,
    loc: &mut within_reach_stages::perception::AnomalyLocaliser,
    rng: &mut impl Rng,
    views: usize,
) -> usize {
    use within_reach_stages::perception::ObjectLocaliser;
    w.place_object(None);
    let (mut l, mut r) = (GreyImage::default(), GreyImage::default());
    let mut detections = 0;
    for _ in 0..views {
        let head = [
            rng.random_range(-1.1..-0.3),
            rng.random_range(-0.8..0.8),
            rng.random_range(-0.8..0.8),
        ];
        w.set_head(&head);
        w.render_stereo(&mut l, &mut r);
        detections += loc.locate(w, &l, &r).iter().filter(|p| p.is_some()).count();
    }
    detections
}

/// Centroid of the map's values above `t`, and how many there are.
fn bright_centroid(map: &[f32], w: usize, t: f32) -> (usize, [f32; 2]) {
    let (mut k, mut su, mut sv) = (0usize, 0.0f32, 0.0f32);
    for (idx, &v) in map.iter().enumerate() {
        if v > t {
            k += 1;
            su += (idx % w) as f32 + 0.5;
            sv += (idx / w) as f32 + 0.5;
        }
    }
    (k, [su / k.max(1) as f32, sv / k.max(1) as f32])
}

#[test]
fn the_foreground_shows_low_and_high_contrast_objects_alike_at_full_scale() {
    use within_reach_sim::scene::{Colour, Object};
    use within_reach_stages::perception::{AnomalyConfig, AnomalyLocaliser, Foreground};
    let mut w = World::default_robot(SimConfig::default()).expect("robot");
    w.reset_arm(&w.roles().posture.rest.clone());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    let cfg = AnomalyConfig {
        memory_step: 0.03,
        tilt: Some([-1.1, -0.3]),
        pan: Some([-0.8, 0.8]),
        ..Default::default()
    };
    let (loc, _) = AnomalyLocaliser::train(&w, &cfg, &mut rng).expect("records");
    let fg = Foreground::of(&loc).expect("a memory localiser has a foreground");
    let (mut l, mut r) = (GreyImage::default(), GreyImage::default());
    let mut maps = Vec::new();
    let mut checked = 0;
    while checked < 20 {
        w.place_random_object(ObjectSet::Seen, &mut rng);
        let base: Object = oracle(&w).object().expect("placed").clone();
        let Some(head) = oracle(&w).fixation_angles(Vec3::from_array(base.position)) else {
            continue;
        };
        if !(-1.1..-0.3).contains(&head[0]) {
            continue;
        }
        checked += 1;
        w.set_head(&head);
        // green is close to the table's grey (0.51 against about 0.48), white far from it
        for colour in [Colour::Green, Colour::White] {
            let mut o = base.clone();
            o.kind.colour = colour;
            w.place_object(Some(o));
            w.render_stereo(&mut l, &mut r);
            maps.clear();
            fg.maps(head, &l, &r, &mut maps);
            assert_eq!(maps.len(), 2 * 64 * 64);
            for (side, map) in maps.chunks_exact(64 * 64).enumerate() {
                let peak = map.iter().fold(0.0f32, |m, &v| m.max(v));
                assert!((peak - 1.0).abs() < 1e-5, "{colour:?} side {side}: peak {peak}");
                assert!(map.iter().all(|&v| (0.0..=1.0 + 1e-6).contains(&v)));
                let (n, c) = bright_centroid(map, 64, 0.2);
                let off = ((c[0] - 32.0).powi(2) + (c[1] - 32.0).powi(2)).sqrt();
                assert!(
                    n >= 8 && off < 4.0,
                    "{colour:?} side {side}: {n} pixels above 0.2, {off:.1} px from the centre"
                );
            }
        }
    }
    // (in empty views the normalisation stretches the memory's interpolation error: with this
    // test's 0.03 rad grid, 18 pixels per view above 0.2 on average; no claim is made there)
}

#[test]
fn the_localisers_views_on_the_built_in_robot_span_the_ranges_it_was_tuned_with() {
    // the robot's tilt range with the margin, computed from the roles file: the same f32 values
    // as the constants stage 1 was tuned with, so that the default robot's runs are unchanged
    let w = World::default_robot(SimConfig::default()).unwrap();
    let (tilt, pan) = within_reach_stages::perception::AnomalyConfig::default().view_ranges(&w);
    assert_eq!(tilt, [-1.15f32, -0.15]);
    assert_eq!(pan, [-1.2f32, 1.2]);
    let given = within_reach_stages::perception::AnomalyConfig {
        tilt: Some([-0.9, -0.3]),
        ..Default::default()
    };
    assert_eq!(given.view_ranges(&w).0, [-0.9, -0.3]);
}
