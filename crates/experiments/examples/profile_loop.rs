//! A fixed amount of simulator work for instruction-count profiling: 200 stereo pairs at random
//! head angles (`render`) or 20 000 random arm steps of up to 0.05 rad per joint from
//! `bench::REACH_POSE`, reset every 100 steps (`arm`), an object on the table (seed 1). Backs
//! BENCHMARKS.md's "instructions per stereo pair / per arm step" (callgrind):
//!
//! `cargo build --release -p within-reach-experiments --example profile_loop`, then
//! `RAYON_NUM_THREADS=1 valgrind --tool=callgrind target/release/examples/profile_loop [render|arm]`;
//! without valgrind: `cargo run --release -p within-reach-experiments --example profile_loop -- [render|arm]`.
//!
//! - `render|arm` (default `render`): the work.
//!
//! Run time on 2 cores: 0.1 s natively (measured); a minute or two under callgrind (estimate).
use rand::{Rng, SeedableRng};
use within_reach_experiments::Args;
use within_reach_sim::bench::REACH_POSE;
use within_reach_sim::{GreyImage, ObjectSet, SimConfig, World};

fn main() {
    let args = Args::parse("usage: profile_loop [render|arm]", &[]);
    let what: String = args.positional_or(0, "render|arm", "render".to_string());
    args.finish();
    if !matches!(what.as_str(), "render" | "arm") {
        args.fail(format!("{what}: expected render or arm"));
    }
    let mut w = World::default_robot(SimConfig::default()).expect("the shipped robot loads");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    w.place_random_object(ObjectSet::Seen, &mut rng);
    if what == "render" {
        let (mut l, mut r) = (GreyImage::default(), GreyImage::default());
        let mut sum = 0u64;
        for _ in 0..200 {
            w.set_head(&[
                rng.random_range(-0.9..-0.3),
                rng.random_range(-0.6..0.6),
                rng.random_range(-0.6..0.6),
            ]);
            w.render_stereo(&mut l, &mut r);
            sum += l.pixels[100] as u64 + r.pixels[2000] as u64;
        }
        println!("200 stereo pairs, checksum {sum}");
    } else {
        w.reset_arm(&REACH_POSE);
        let mut blocked = 0;
        for k in 0..20000 {
            if k % 100 == 0 {
                w.reset_arm(&REACH_POSE);
            }
            let d: [f32; 7] = std::array::from_fn(|_| rng.random_range(-0.05..0.05));
            blocked += w.step_arm(&d).blocked as u32;
        }
        println!("20000 arm steps, {blocked} blocked");
    }
}
