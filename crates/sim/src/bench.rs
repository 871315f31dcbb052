//! The simulator's speed figures, for `within-reach bench sim` and the criterion benches.

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::image::GreyImage;
use crate::scene::ObjectSet;
use crate::world::World;

/// Results of [`run`].
#[derive(Debug, Clone, Serialize)]
pub struct SimBenchReport {
    /// Arm steps per second (step + contacts + touch, no rendering), one thread.
    pub arm_steps_per_s: f64,
    /// Share of the measured arm steps that were blocked (how much contact work the mix had).
    pub arm_blocked_share: f64,
    /// Share of the measured arm steps with any touch.
    pub arm_touch_share: f64,
    /// Stereo pairs per second at the configured size, on the best thread count.
    pub stereo_pairs_per_s: f64,
    /// Stereo pairs per second, one thread.
    pub stereo_pairs_per_s_1thread: f64,
    /// Stereo pairs per second, two threads.
    pub stereo_pairs_per_s_2threads: f64,
    /// Image size of the stereo figures.
    pub image_size: [usize; 2],
}

/// Options of [`run`].
#[derive(Debug, Clone)]
pub struct SimBenchOptions {
    /// Seconds to spend on each measurement (at least).
    pub seconds: f64,
    /// Seed of the random steps and placements.
    pub seed: u64,
}

impl Default for SimBenchOptions {
    fn default() -> Self {
        SimBenchOptions { seconds: 2.0, seed: 1 }
    }
}

/// A configuration of a 7-joint arm near the table: the built-in robot reaching forward and
/// down, where contacts happen. An arm of another joint count starts at its roles file's q0.
pub const REACH_POSE: [f32; 7] = [0.5, -0.2, -0.9, -1.5, 1.5, 0.8, -0.1];

/// Random arm steps near the table (so that the contact code is exercised), then stereo renders.
pub fn run(world: &World, opts: &SimBenchOptions) -> SimBenchReport {
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let mut w = world.clone();
    w.place_random_object(ObjectSet::Seen, &mut rng);
    // pre-drawn deltas so that random number generation is not measured
    let n = w.arm_dof();
    let deltas: Vec<Vec<f32>> = (0..4096)
        .map(|_| (0..n).map(|_| rng.random_range(-0.05..0.05)).collect())
        .collect();
    let start_pose = if n == REACH_POSE.len() {
        REACH_POSE.to_vec()
    } else {
        w.roles().posture.q0.clone()
    };
    w.reset_arm(&start_pose);
    let (mut steps, mut blocked, mut touched) = (0u64, 0u64, 0u64);
    let start = Instant::now();
    while start.elapsed().as_secs_f64() < opts.seconds {
        for k in 0..4096 {
            if k % 100 == 0 {
                w.reset_arm(&start_pose);
            }
            let out = w.step_arm(&deltas[k]);
            blocked += out.blocked as u64;
            touched += (out.touch.any() || out.palm_object || out.palm_table) as u64;
        }
        steps += 4096;
    }
    let arm_steps_per_s = steps as f64 / start.elapsed().as_secs_f64();

    let stereo = |threads: usize| -> f64 {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("a rayon pool of 1 or 2 threads can be built");
        let mut w = world.clone();
        let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
        w.place_random_object(ObjectSet::Seen, &mut rng);
        let (mut left, mut right) = (GreyImage::default(), GreyImage::default());
        let heads: Vec<[f32; 3]> = (0..64)
            .map(|_| {
                [
                    rng.random_range(-0.9..-0.3),
                    rng.random_range(-0.6..0.6),
                    rng.random_range(-0.6..0.6),
                ]
            })
            .collect();
        pool.install(|| {
            let mut n = 0u64;
            let start = Instant::now();
            while start.elapsed().as_secs_f64() < opts.seconds {
                for h in &heads {
                    w.set_head(h);
                    w.render_stereo(&mut left, &mut right);
                }
                n += heads.len() as u64;
            }
            n as f64 / start.elapsed().as_secs_f64()
        })
    };
    let one = stereo(1);
    let two = stereo(2);
    SimBenchReport {
        arm_steps_per_s,
        arm_blocked_share: blocked as f64 / steps as f64,
        arm_touch_share: touched as f64 / steps as f64,
        stereo_pairs_per_s: one.max(two),
        stereo_pairs_per_s_1thread: one,
        stereo_pairs_per_s_2threads: two,
        image_size: [world.config().image_width, world.config().image_height],
    }
}
