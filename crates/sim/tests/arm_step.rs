#![allow(clippy::needless_range_loop)]
//! Arm steps: limits, refusal of penetrating moves, touch bits, over seeded random configurations.
mod common;

use common::*;
use rand::Rng;
use within_reach_sim::bench::REACH_POSE;
use within_reach_sim::oracle::oracle;
use within_reach_sim::scene::Object;
use within_reach_sim::{ObjectSet, World};

/// Random walks of arm steps from random collision-free starts near the table, with an object.
fn walk(
    seed: u64,
    episodes: usize,
    steps: usize,
    mut visit: impl FnMut(&mut World, Vec<f32>, [f32; 7], &within_reach_sim::ArmOutcome),
) {
    let mut w = world();
    let mut r = rng(seed);
    for _ in 0..episodes {
        w.place_random_object(ObjectSet::Seen, &mut r);
        // start either anywhere or near the table, where the contacts are
        if r.random_bool(0.5) {
            free_arm(&mut w, &mut r);
        } else {
            w.reset_arm(&REACH_POSE);
        }
        for _ in 0..steps {
            let before = w.arm_angles();
            let scale = if r.random_bool(0.2) { 1.0 } else { 0.08 };
            let d: [f32; 7] = std::array::from_fn(|_| r.random_range(-scale..scale));
            let out = w.step_arm(&d);
            visit(&mut w, before, d, &out);
        }
    }
}

#[test]
fn joint_limits_always_hold() {
    let lim = world().arm_limits();
    let mut n = 0;
    walk(1, 40, 100, |w, _, _, _| {
        for (q, l) in w.arm_angles().iter().zip(&lim) {
            assert!(*q >= l[0] && *q <= l[1], "{q} outside {l:?}");
        }
        n += 1;
    });
    assert_eq!(n, 4000);
    // requests far outside the limits are clamped too, also on reset
    let mut w = world();
    w.reset_arm(&[100.0; 7]);
    for (q, l) in w.arm_angles().iter().zip(&lim) {
        assert_eq!(*q, l[1]);
    }
}

#[test]
fn steps_are_bounded_by_max_arm_delta() {
    let m = world().config().max_arm_delta;
    walk(2, 20, 100, |w, before, _, out| {
        if !out.blocked {
            for (a, b) in w.arm_angles().iter().zip(&before) {
                assert!((a - b).abs() <= m + 1e-6);
            }
        }
    });
}

#[test]
fn no_accepted_step_leaves_a_penetration_beyond_the_tolerance() {
    let tol = world().config().contact_tolerance;
    let (mut accepted, mut blocked) = (0, 0);
    walk(3, 30, 80, |w, _, _, out| {
        if out.blocked {
            blocked += 1;
        } else {
            accepted += 1;
            let (d, pair) = deepest_penetration(w);
            assert!(d >= -tol - 1e-5, "accepted step penetrates {d} m: {pair}");
        }
    });
    // the walk must exercise both outcomes, or the test proves nothing
    assert!(
        blocked > 20 && accepted > 1000,
        "blocked {blocked}, accepted {accepted}"
    );
}

#[test]
fn blocked_steps_are_penetrations_and_leave_the_state_unchanged() {
    let tol = world().config().contact_tolerance;
    let mut n = 0;
    walk(4, 30, 80, |w, before, d, out| {
        if out.blocked {
            n += 1;
            assert_eq!(w.arm_angles(), before, "a blocked step moved the arm");
            // the refused target really penetrates: apply it with a reset and check by brute force
            let mut probe = w.clone();
            let m = w.config().max_arm_delta;
            let lim = w.arm_limits();
            let target: [f32; 7] = std::array::from_fn(|i| (before[i] + d[i].clamp(-m, m)).clamp(lim[i][0], lim[i][1]));
            let reset = probe.reset_arm(&target);
            assert!(reset.blocked);
            let (depth, pair) = deepest_penetration(&probe);
            assert!(
                depth < -tol + 1e-5,
                "blocked although the deepest contact is {depth} ({pair})"
            );
        }
    });
    assert!(n > 20, "only {n} blocked steps");
}

#[test]
fn touch_bits_agree_with_direct_contact_queries() {
    let margin = world().config().touch_margin;
    let (mut touches, mut palm_hits) = (0, 0);
    // near the threshold the two distance algorithms may differ by a hair: skip those cases
    let clear = |d: f32| (d - margin).abs() > 2e-4;
    walk(5, 40, 80, |w, _, _, out| {
        if out.blocked {
            return;
        }
        let (areas, palm) = touch_distances(w);
        for k in 0..8 {
            let (dt, dobj) = areas[k];
            let d = dt.min(dobj);
            if clear(d) {
                assert_eq!(out.touch[k], d < margin, "area {k}: distance {d}");
            }
            touches += out.touch[k] as usize;
        }
        if clear(palm.1) {
            assert_eq!(out.palm_object, palm.1 < margin, "palm to object {}", palm.1);
        }
        if clear(palm.0) {
            assert_eq!(out.palm_table, palm.0 < margin, "palm to table {}", palm.0);
        }
        let finger_table = areas.iter().map(|a| a.0).fold(f32::INFINITY, f32::min);
        if clear(finger_table) {
            assert_eq!(out.finger_table, finger_table < margin);
        }
        palm_hits += (out.palm_object || out.palm_table) as usize;
        // the touch report of the world agrees with the last step's
        assert_eq!(w.touch().touch, out.touch);
    });
    assert!(
        touches > 50 && palm_hits > 10,
        "touches {touches}, palm contacts {palm_hits}"
    );
}

#[test]
fn the_palm_touching_an_object_is_success() {
    // put an object right under the palm of a collision-free pose, then lower the arm onto it
    let mut w = world();
    let mut r = rng(6);
    let mut successes = 0;
    for _ in 0..200 {
        w.place_object(None);
        let q = free_arm(&mut w, &mut r);
        let p = oracle(&w).palm_centre();
        if p.z < 0.1 || p.z > 0.4 {
            continue;
        }
        let kind = ObjectSet::Seen.kinds()[0];
        let size = [0.04, 0.04, 0.04];
        let object = Object::on_table(kind, size, p.x, p.y, 0.0);
        // only if the object touches nothing else than possibly the palm region
        w.place_object(Some(object.clone()));
        let out = w.reset_arm(&q);
        if out.blocked || out.palm_object {
            continue;
        }
        // the palm is above; a step is a success exactly when the brute-force distance says so
        for _ in 0..40 {
            let d: [f32; 7] = std::array::from_fn(|_| r.random_range(-0.02..0.02));
            let out = w.step_arm(&d);
            if out.palm_object {
                let (_, palm) = touch_distances(&w);
                assert!(palm.1 < w.config().touch_margin + 1e-4);
                successes += 1;
                break;
            }
        }
    }
    assert!(
        successes > 0,
        "random motion above objects never touched one with the palm"
    );
}

#[test]
fn finger_joint_moves_within_limits() {
    let mut w = world();
    let [lo, hi] = w.finger_limits();
    w.reset_arm(&[0.0; 7]);
    assert!(!w.set_finger(hi + 1.0).blocked);
    assert_eq!(w.finger_angle(), hi);
    assert!(!w.set_finger(lo - 1.0).blocked);
    assert_eq!(w.finger_angle(), lo);
    let before = oracle(&w)
        .link_pose("index_distal")
        .expect("the index has a distal segment")
        .translation;
    w.set_finger((lo + hi) / 2.0);
    let after = oracle(&w)
        .link_pose("index_distal")
        .expect("the index has a distal segment")
        .translation;
    assert!(
        before.distance(after) > 0.01,
        "the driven finger joint moves the finger"
    );
}

#[test]
fn world_state_round_trips() {
    let mut w = world();
    let mut r = rng(7);
    w.place_random_object(ObjectSet::Seen, &mut r);
    free_arm(&mut w, &mut r);
    w.set_head(&[-0.5, 0.2, 0.1]);
    let s = w.state();
    let mut other = world();
    other.restore(&s).expect("same robot");
    assert_eq!(other.state(), s);
    assert_eq!(other.touch(), w.touch());
    let (mut a, mut b) = (Default::default(), Default::default());
    let (mut c, mut d) = (Default::default(), Default::default());
    w.render_stereo(&mut a, &mut b);
    other.render_stereo(&mut c, &mut d);
    assert_eq!((a, b), (c, d));
    let bad = within_reach_sim::WorldState {
        q: vec![0.0; 3],
        object: None,
    };
    assert!(other.restore(&bad).is_err());
}

#[test]
fn driving_the_arm_into_an_object_stops_before_it() {
    // over seeded random free poses q: driven to q from the rest posture, the arm ends exactly at
    // q; with an object stood under the palm, tall enough to reach into the hand, q penetrates,
    // and the arm stops on the line from the rest posture to q, short of q, touching nothing
    let mut w = world();
    let mut r = rng(12);
    let rest = w.roles().posture.rest.clone();
    let mut tried = 0;
    for _ in 0..200 {
        w.place_object(None);
        let q = free_arm(&mut w, &mut r);
        let p = oracle(&w).palm_centre();
        if p.z < 0.1 || p.z > 0.4 {
            continue;
        }
        w.reset_arm(&rest);
        assert!(!w.drive_arm_to(&q, 20).blocked);
        assert_eq!(w.arm_angles(), q.to_vec(), "a free pose is reached exactly");
        let kind = ObjectSet::Seen.kinds()[0];
        let half = (p.z - within_reach_sim::scene::TABLE_TOP_Z) / 2.0 + 0.03;
        w.place_object(Some(Object::on_table(kind, [0.04, 0.04, half], p.x, p.y, 0.0)));
        if w.reset_arm(&rest).blocked || !w.clone().reset_arm(&q).blocked {
            continue;
        }
        tried += 1;
        let out = w.drive_arm_to(&q, 20);
        let got = w.arm_angles();
        assert!(!out.blocked, "the rest posture is free, so a free stop exists");
        assert!(!w.clone().reset_arm(&got).blocked);
        let lambda: Vec<f32> = (0..7)
            .filter(|&i| (q[i] - rest[i]).abs() > 1e-2)
            .map(|i| (got[i] - rest[i]) / (q[i] - rest[i]))
            .collect();
        let l0 = lambda[0];
        assert!(lambda.iter().all(|l| (l - l0).abs() < 1e-3), "off the line: {lambda:?}");
        assert!((0.0..0.951).contains(&l0), "lambda {l0}: at most the 19th of 20 points");
    }
    assert!(tried >= 10, "only {tried} poses had the object in the hand");
}
