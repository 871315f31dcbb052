//! Ground-truth reachability: hand-checked positions, two independent answers agree, and the
//! union of searches holds what its first search finds.
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use within_reach_eval::{GroundTruth, GroundTruthConfig, ReachabilityGrid};
use within_reach_sim::scene::{Colour, Object, ObjectKind, ObjectShape};
use within_reach_sim::{SimConfig, World};

const KIND: ObjectKind = ObjectKind {
    shape: ObjectShape::Box,
    colour: Colour::Red,
};
const SIZE: [f32; 3] = [0.04, 0.04, 0.04];

fn world() -> World {
    World::default_robot(SimConfig::default()).expect("the shipped robot")
}

#[test]
fn hand_checked_positions_come_out_right() {
    let w = world();
    let gt = GroundTruth::build(&w, &GroundTruthConfig::default(), &mut ChaCha8Rng::seed_from_u64(3));
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    // clearly inside: in front of the shoulder, a forearm away
    for (x, y) in [(-0.45, 0.6), (-0.6, 0.7), (-0.3, 0.5)] {
        let object = Object::on_table(KIND, SIZE, x, y, 0.0);
        let q = gt
            .witness(&w, &object, &mut rng)
            .unwrap_or_else(|| panic!("({x}, {y}) should be reachable"));
        assert_real_witness(&w, object, &q);
    }
    // clearly outside: the far right, the far corners, beyond the arm's length
    for (x, y) in [(0.6, 1.1), (0.5, 0.5), (-0.75, 1.15), (0.0, 1.15), (0.3, 0.8)] {
        let object = Object::on_table(KIND, SIZE, x, y, 0.0);
        assert!(
            gt.witness(&w, &object, &mut rng).is_none(),
            "({x}, {y}) should be out of reach"
        );
    }
}

#[test]
fn two_independent_searches_agree_on_a_2cm_grid() {
    let w = world();
    let cfg = GroundTruthConfig::default();
    let a = GroundTruth::build(&w, &cfg, &mut ChaCha8Rng::seed_from_u64(1));
    let b = GroundTruth::build(&w, &cfg, &mut ChaCha8Rng::seed_from_u64(2));
    let ga = ReachabilityGrid::compute(&a, &w, KIND, SIZE, 0.02, 1);
    let gb = ReachabilityGrid::compute(&b, &w, KIND, SIZE, 0.02, 2);
    assert_eq!((ga.nx, ga.ny), (80, 40));
    let agreement = ga.agreement(&gb);
    assert!(
        agreement >= 0.99,
        "agreement {agreement}\n{}\n{}",
        ga.ascii(),
        gb.ascii()
    );
    // a curved region of a quarter to a half of the table, nearly all of it on the robot's left
    let f = ga.fraction();
    assert!((0.25..=0.45).contains(&f), "reachable fraction {f}");
    let mut left = 0;
    let mut all = 0;
    for iy in 0..ga.ny {
        for ix in 0..ga.nx {
            if ga.reachable[iy * ga.nx + ix] {
                all += 1;
                left += (ga.centre(ix, iy).0 < 0.0) as usize;
            }
        }
    }
    assert!(
        left as f64 / all as f64 > 0.95,
        "left share {}",
        left as f64 / all as f64
    );
    // same seed, same grid
    let again = ReachabilityGrid::compute(&a, &w, KIND, SIZE, 0.02, 1);
    assert_eq!(again, ga);
}

#[test]
fn the_union_of_searches_holds_every_cell_its_first_search_reaches() {
    let w = world();
    let one = GroundTruthConfig {
        searches: 1,
        ..GroundTruthConfig::default()
    };
    let three = GroundTruthConfig {
        searches: 3,
        ..GroundTruthConfig::default()
    };
    // the same seed: the union's first library is the single search's, and so is its first query
    let first = GroundTruth::build(&w, &one, &mut ChaCha8Rng::seed_from_u64(7));
    let union = GroundTruth::build(&w, &three, &mut ChaCha8Rng::seed_from_u64(7));
    assert_eq!((first.searches(), union.searches()), (1, 3));
    assert!(union.library_size() > 2 * first.library_size());
    let g1 = ReachabilityGrid::compute(&first, &w, KIND, SIZE, 0.05, 5);
    let g3 = ReachabilityGrid::compute(&union, &w, KIND, SIZE, 0.05, 5);
    for (k, (&a, &b)) in g1.reachable.iter().zip(&g3.reachable).enumerate() {
        assert!(!a || b, "cell {k}: reached by the first search, not by the union");
    }
    // and every witness the union finds is a real one
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    for (k, _) in g3.reachable.iter().enumerate().filter(|(_, r)| **r).step_by(7) {
        let (x, y) = g3.centre(k % g3.nx, k / g3.nx);
        let object = Object::on_table(KIND, SIZE, x, y, 0.0);
        let Some(q) = union.witness(&w, &object, &mut rng) else {
            continue;
        };
        assert_real_witness(&w, object, &q);
    }
}

/// The witness `q` really touches `object` with the palm and penetrates nothing.
fn assert_real_witness(w: &World, object: Object, q: &[f32]) {
    let [x, y, _] = object.position;
    let mut check = w.clone();
    check.place_object(Some(object));
    let out = check.reset_arm(q);
    assert!(
        out.palm_object && !out.blocked,
        "({x}, {y}): witness {q:?} gives {out:?}"
    );
}
