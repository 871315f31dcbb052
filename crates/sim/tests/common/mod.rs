#![allow(dead_code)]
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use within_reach_sim::oracle::{ShapeOwner, oracle};
use within_reach_sim::{SimConfig, World};

pub fn world() -> World {
    World::default_robot(SimConfig::default()).expect("the shipped robot loads")
}

pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

pub fn random_arm(world: &World, rng: &mut impl Rng) -> [f32; 7] {
    let lim = world.arm_limits();
    std::array::from_fn(|i| rng.random_range(lim[i][0]..=lim[i][1]))
}

/// A collision-free random arm configuration.
pub fn free_arm(world: &mut World, rng: &mut impl Rng) -> [f32; 7] {
    loop {
        let q = random_arm(world, rng);
        if !world.reset_arm(&q).blocked {
            return q;
        }
    }
}

/// Brute force, no culling: the deepest penetration (most negative distance) between an arm
/// shape and any shape it is checked against (body, table, object), with the pair's names.
pub fn deepest_penetration(world: &World) -> (f32, String) {
    let o = oracle(world);
    let shapes = o.world_shapes();
    let roles = o.roles();
    let robot = o.robot();
    let mut worst = (f32::INFINITY, String::new());
    for a in &shapes {
        let ShapeOwner::Link {
            index: la, arm: true, ..
        } = a.owner
        else {
            continue;
        };
        for b in &shapes {
            let lb = match &b.owner {
                ShapeOwner::Link { arm: true, .. } => continue,
                ShapeOwner::Link { index, .. } => Some(*index),
                _ => None,
            };
            if let Some(lb) = lb
                && roles
                    .ignore_pairs
                    .iter()
                    .any(|&(x, y)| (x == la && y == lb) || (x == lb && y == la))
            {
                continue;
            }
            // pairs further apart than the 1 m prediction cannot be the deepest
            let Some(c) = parry3d::query::contact(&a.parry_pose, &*a.parry, &b.parry_pose, &*b.parry, 1.0)
                .expect("primitive pairs are supported")
            else {
                continue;
            };
            if c.dist < worst.0 {
                worst = (c.dist, format!("{} / {:?}", robot.links[la].name, b.owner));
            }
        }
    }
    worst
}

/// Brute force: minimum distance of each touch area (and the palm) to the table and the object.
/// Returns ([area -> (to table, to object)], palm (to table, to object)).
pub fn touch_distances(world: &World) -> ([(f32, f32); 8], (f32, f32)) {
    let o = oracle(world);
    let shapes = o.world_shapes();
    let roles = o.roles();
    let dist = |link: usize, target: &ShapeOwner| -> f32 {
        let mut best = f32::INFINITY;
        for a in shapes
            .iter()
            .filter(|s| matches!(s.owner, ShapeOwner::Link { index, .. } if index == link))
        {
            for b in shapes.iter().filter(|s| &s.owner == target) {
                let d = parry3d::query::distance(&a.parry_pose, &*a.parry, &b.parry_pose, &*b.parry)
                    .expect("primitive pairs are supported")
                    .distance;
                best = best.min(d);
            }
        }
        best
    };
    let areas = std::array::from_fn(|k| {
        let l = roles.touch_links[k];
        (dist(l, &ShapeOwner::Table), dist(l, &ShapeOwner::Object))
    });
    let palm = roles.palm_links.iter().fold((f32::INFINITY, f32::INFINITY), |acc, &l| {
        (
            acc.0.min(dist(l, &ShapeOwner::Table)),
            acc.1.min(dist(l, &ShapeOwner::Object)),
        )
    });
    (areas, palm)
}

/// Resets both worlds' arms to `n` random poses within `a`'s limits (seed `seed`) and asserts the
/// same contact report at each; calls `also(a, b, k, q)` after each pose for further checks.
pub fn assert_same_contacts(
    a: &mut World,
    b: &mut World,
    n: usize,
    seed: u64,
    mut also: impl FnMut(&mut World, &mut World, usize, &[f32]),
) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let limits = a.arm_limits();
    for k in 0..n {
        let q: Vec<f32> = limits.iter().map(|l| rng.random_range(l[0]..=l[1])).collect();
        let (x, y) = (a.reset_arm(&q), b.reset_arm(&q));
        assert_eq!(
            (x.blocked, x.touch, x.palm_table),
            (y.blocked, y.touch, y.palm_table),
            "at {q:?}"
        );
        also(a, b, k, &q);
    }
}
