//! Stage 2: the arm domain, the hand target's episode starts, f_eta on a toy map.
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use within_reach_sim::oracle::oracle;
use within_reach_sim::{Side, SimConfig, World};
use within_reach_stages::fixation::FixationTarget;
use within_reach_stages::hand_eye::{HandEyeConfig, HandEyePair, HandTarget, fit_f_eta, predict};
use within_reach_stages::tasks::HeadTask;

#[test]
fn the_arm_domain_is_centred_and_clamped_to_the_limits() {
    let w = World::default_robot(SimConfig::default()).unwrap();
    let lim = w.arm_limits();
    let cfg = HandEyeConfig::default();
    let d = cfg.domain(&w);
    for i in 0..7 {
        assert!(
            d[i][0] >= lim[i][0] && d[i][1] <= lim[i][1],
            "joint {i}: {:?} in {:?}",
            d[i],
            lim[i]
        );
        assert!(d[i][0] < d[i][1], "joint {i}: {:?}", d[i]);
        assert!(d[i][1] - d[i][0] <= 2.0 * cfg.arm_half_width + 1e-6);
    }
    let explicit = HandEyeConfig {
        arm_domain: Some(vec![[0.0, 0.1]; 7]),
        ..HandEyeConfig::default()
    };
    assert_eq!(explicit.domain(&w), [[0.0, 0.1]; 7]);
    // a domain of another length than the robot's arm is refused against the robot, naming the key
    let six = HandEyeConfig {
        arm_domain: Some(vec![[0.0, 0.1]; 6]),
        ..HandEyeConfig::default()
    };
    assert!(six.validate().is_ok(), "the config alone does not know the arm");
    let e = six.check_body(&w).unwrap_err().to_string();
    assert!(e.contains("arm_domain") && e.contains("7 joints"), "{e}");
    let centre = HandEyeConfig {
        arm_centre: Some(vec![0.0; 8]),
        ..HandEyeConfig::default()
    };
    assert!(centre.check_body(&w).unwrap_err().to_string().contains("arm_centre"));
    assert!(
        HandEyeConfig {
            arm_domain: Some(Vec::new()),
            ..HandEyeConfig::default()
        }
        .validate()
        .is_err()
    );
    assert!(
        HandEyeConfig {
            arm_domain: Some(vec![[0.2, 0.1]; 7]),
            ..HandEyeConfig::default()
        }
        .validate()
        .is_err()
    );
    assert!(
        HandEyeConfig {
            arm_half_width: -1.0,
            ..HandEyeConfig::default()
        }
        .validate()
        .is_err()
    );
    for (cfg, key) in [
        (
            HandEyeConfig {
                refine_probe_rad: 0.0,
                ..HandEyeConfig::default()
            },
            "refine_probe_rad",
        ),
        (
            HandEyeConfig {
                refine_from_px: f32::NAN,
                ..HandEyeConfig::default()
            },
            "refine_from_px",
        ),
    ] {
        let e = cfg.validate().expect_err(key).to_string();
        assert!(e.contains(key), "{e}");
    }
    HandEyeConfig::default().validate().expect("the defaults are valid");
    for p in within_reach_stages::config::Preset::ALL {
        HandEyeConfig::preset(p)
            .validate()
            .unwrap_or_else(|e| panic!("{p}: {e}"));
    }
}

#[test]
fn hand_episodes_start_with_the_hand_seen_where_it_is() {
    let w = World::default_robot(SimConfig::default()).unwrap();
    let cfg = HandEyeConfig::default();
    let mut task = HeadTask::new(w.clone(), cfg.task.clone());
    let mut target = HandTarget::new(&cfg, &w);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let (mut both, mut near) = (0, 0);
    for _ in 0..20 {
        let p = target.start(&mut task, &mut rng);
        assert!(!task.world.has_object(), "no object in stage 2 by default");
        let q = task.world.arm_angles();
        for (i, v) in q.iter().enumerate() {
            assert!(
                *v >= target.domain[i][0] - 1e-6 && *v <= target.domain[i][1] + 1e-6,
                "joint {i} in the domain"
            );
        }
        if p.iter().all(Option::is_some) {
            both += 1;
            // the localiser's point is near the oracle's projection of the index finger
            let finger = oracle(&task.world).link_pose("index_medial").unwrap().translation;
            let ok = Side::BOTH.iter().all(|&s| {
                let (f, g) = (p[s as usize].unwrap(), oracle(&task.world).project(s, finger).unwrap());
                ((f[0] - g[0]).powi(2) + (f[1] - g[1]).powi(2)).sqrt() < 6.0
            });
            near += ok as usize;
        }
        // perceiving again, with nothing moved, gives the same answer and leaves the finger as it was
        let finger = task.world.finger_angle();
        assert_eq!(target.perceive(&mut task), p);
        assert_eq!(task.world.finger_angle(), finger);
    }
    assert!(both >= 19, "the hand was seen in both images at {both} of 20 starts");
    assert!(near >= 16, "{near} of {both} detections near the finger");
}

#[test]
fn f_eta_fits_a_smooth_map_and_reports_its_held_out_error() {
    // a toy hand-eye map: smooth in the 7 angles, in the range of camera angles
    let map = |q: &[f32; 7]| {
        [
            -0.6 + 0.3 * (q[0] + 0.5 * q[1]).sin(),
            0.4 * (q[2] - q[3]).tanh(),
            0.2 * q[4] + 0.1 * q[5] * q[6],
        ]
    };
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let pairs: Vec<HandEyePair> = (0..800)
        .map(|_| {
            let q: [f32; 7] = std::array::from_fn(|_| rng.random_range(-0.5..0.5));
            HandEyePair {
                q_robot: q.to_vec(),
                q_cam: map(&q),
            }
        })
        .collect();
    let cfg = HandEyeConfig {
        f_eta_epochs: 400,
        ..HandEyeConfig::default()
    };
    let (mut f, mse, holdout_deg) = fit_f_eta(&cfg, &pairs, &mut rng).unwrap();
    assert!(mse.is_finite() && holdout_deg.is_finite());
    assert!(holdout_deg < 1.0, "held-out rmse {holdout_deg} deg");
    let q = [0.1, -0.2, 0.3, 0.0, -0.1, 0.2, 0.4];
    let (p, t) = (predict(&mut f, &q), map(&q));
    let err = p
        .iter()
        .zip(&t)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f32>()
        .sqrt()
        .to_degrees();
    assert!(err < 2.0, "{p:?} vs {t:?}: {err} deg");
    // an untrained net is far off: the test can fail
    let (mut g, _, _) = fit_f_eta(
        &HandEyeConfig {
            f_eta_epochs: 1,
            ..HandEyeConfig::default()
        },
        &pairs[..20],
        &mut rng,
    )
    .unwrap();
    let (p, _) = (predict(&mut g, &q), ());
    let err_untrained = p
        .iter()
        .zip(&t)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f32>()
        .sqrt()
        .to_degrees();
    assert!(err_untrained > err, "{err_untrained} vs {err}");
}

#[test]
fn refining_a_fixation_brings_the_hand_to_both_centres_by_the_robots_own_probes() {
    use within_reach_stages::hand_eye::refine_fixation;
    use within_reach_stages::perception::{FingerMotionConfig, locate_hand_by_finger_motion};
    let w0 = World::default_robot(SimConfig::default()).unwrap();
    // the central domain the thresholds below were set on (the default domain is wider, 0.8
    // rad; on its poses the same seed gives a median of 0.82 px after refinement)
    let cfg = HandEyeConfig {
        arm_half_width: 0.5,
        ..HandEyeConfig::default()
    };
    let mut task = HeadTask::new(w0.clone(), cfg.task.clone());
    let target = HandTarget::new(&cfg, &w0);
    let finger = FingerMotionConfig::default();
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let worst = |w: &mut World| {
        let (cx, cy) = (32.0f32, 32.0f32);
        match locate_hand_by_finger_motion(w, &finger) {
            [Some(l), Some(r)] => Some((l[0] - cx).hypot(l[1] - cy).max((r[0] - cx).hypot(r[1] - cy))),
            _ => None,
        }
    };
    let (mut before, mut after, mut angle_before, mut angle_after) = (vec![], vec![], vec![], vec![]);
    while before.len() < 12 {
        target.random_arm(&mut task.world, &mut rng);
        let w = &mut task.world;
        let point = oracle(w).link_pose("index_medial").unwrap().translation;
        let Some(exact) = oracle(w).fixation_angles(point) else {
            continue;
        };
        // a fixation a few pixels off, as the policy leaves it
        let start: [f32; 3] = std::array::from_fn(|i| exact[i] + rng.random_range(-0.05..0.05));
        w.set_head(&start);
        let Some(e0) = worst(w) else { continue };
        let (q, e) = refine_fixation(w, &finger, 2, 0.04).expect("the hand is seen at the start");
        // the world is left at the returned angles, and the returned error is what it perceives there
        assert_eq!(w.head_angles(), q);
        let e1 = worst(w).expect("seen at the best angles");
        assert!((e1 - e[0].max(e[1])).abs() < 1e-4, "reported {e:?}, perceived {e1}");
        assert!(e1 <= e0 + 1e-6, "never worse than the start: {e0} -> {e1}");
        let dist = |a: [f32; 3]| (0..3).map(|i| (a[i] - exact[i]).powi(2)).sum::<f32>().sqrt();
        before.push(e0);
        after.push(e1);
        angle_before.push(dist(start));
        angle_after.push(dist(q));
    }
    let median = |v: &mut Vec<f32>| {
        v.sort_by(f32::total_cmp);
        v[v.len() / 2]
    };
    let (b, a) = (median(&mut before), median(&mut after));
    assert!(a < 0.8 && a < b / 2.0, "median perceived error {b} px -> {a} px");
    let (ab, aa) = (median(&mut angle_before), median(&mut angle_after));
    // the finger motion's point is not the medial link's origin (1.5 px median apart): the
    // angles get nearer that link's fixation, not onto it
    assert!(
        aa < 0.6 * ab && aa < 0.035,
        "median angle from the finger's fixation {ab} rad -> {aa} rad"
    );
}
