//! Design-time check of stage 3's start: places `N` random training objects on the table
//! (seed 11), puts the arm at q0 as an episode does (`World::reset_arm`) and counts the
//! placements where q0 itself penetrates the object or the table beyond the contact tolerance.
//! There, an episode that started at q0 itself had every step refused, the backward action
//! returning the arm to q0, and could not succeed; stage 3 now drives the arm towards q0 and
//! stops it before the contact (`World::drive_arm_to`). Prints the share and where those objects
//! stand. Backs EXPERIMENTS.md,
//! "World: the Panda's held-out seeds 101-103, and where its misses are" (the stalls at q0):
//!
//! `cargo run --release -p within-reach-experiments --example q0_blocked -- [N] [--robot DIR]`
//!
//! - `N` (default 20000): placements.
//! - `--robot DIR`: a robot folder (default: the built-in robot).
//!
//! Run time on 2 cores: under 1 s for 20 000 placements on the Panda, 4 s for 1 000 000 on the
//! built-in robot (measured).
use rand::SeedableRng;
use within_reach_experiments::Args;
use within_reach_sim::ObjectSet;
use within_reach_sim::oracle::oracle;

fn main() {
    let args = Args::parse("usage: q0_blocked [N] [--robot DIR]", &[]);
    let n: usize = args.positional_or(0, "N", 20_000);
    let mut world = args.world();
    args.finish();
    let q0 = world.roles().posture.q0.clone();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let mut blocked = Vec::new();
    let mut touching = 0;
    for _ in 0..n {
        world.place_random_object(ObjectSet::Seen, &mut rng);
        let out = world.reset_arm(&q0);
        if out.blocked {
            let o = oracle(&world).object().expect("an object was placed").clone();
            blocked.push((o.position[0], o.position[1], out.palm_object, out.finger_object));
        } else if out.finger_object || out.palm_object {
            touching += 1;
        }
    }
    let palm = oracle(&world).palm_centre();
    println!(
        "q0's palm at ({:.2}, {:.2}, {:.2}); {} of {n} placements ({:.2}%) leave q0 penetrating, {touching} more touching without penetrating",
        palm.x,
        palm.y,
        palm.z,
        blocked.len(),
        100.0 * blocked.len() as f64 / n as f64
    );
    if !blocked.is_empty() {
        let (xs, ys): (Vec<f32>, Vec<f32>) = blocked.iter().map(|b| (b.0, b.1)).unzip();
        let range = |v: &[f32]| {
            (
                v.iter().copied().fold(f32::MAX, f32::min),
                v.iter().copied().fold(f32::MIN, f32::max),
            )
        };
        let (x, y) = (range(&xs), range(&ys));
        let palm_n = blocked.iter().filter(|b| b.2).count();
        let finger_n = blocked.iter().filter(|b| b.3).count();
        println!(
            "the objects stand at x {:.2}..{:.2}, y {:.2}..{:.2}; the palm touches {palm_n} of them, a finger {finger_n} (the rest: another link)",
            x.0, x.1, y.0, y.1
        );
    }
}
