//! A fixed amount of simulator work for instruction-count profiling:
//! `RAYON_NUM_THREADS=1 valgrind --tool=callgrind target/release/examples/profile_loop [render|arm]`
use rand::{Rng, SeedableRng};
use within_reach_sim::bench::REACH_POSE;
use within_reach_sim::{GreyImage, ObjectSet, SimConfig, World};

fn main() {
    let what = std::env::args().nth(1).unwrap_or_else(|| "render".into());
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
