//! Pictures of the robot for people (`within-reach render`): the scene with the cameras aimed at
//! an object (the oracle aims them: a picture, never the learner's input), and an animated GIF of
//! one reaching episode from the overview camera, the robot's two camera views beside it.

use std::path::Path;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use within_reach_sim::oracle::oracle;
use within_reach_sim::scene::Object;
use within_reach_sim::{GreyImage, ObjectSet, RgbImage, World};
use within_reach_stages::reach::{Fixator, run_greedy_episode};
use within_reach_stages::run_dir::{ReachArtifacts, load_reach};

use crate::fixation::EvalError;

/// What [`render_scene`] drew.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The robot cameras' size and whether they gave colour.
    pub camera_size: (usize, usize),
    pub colour: bool,
    pub overview_size: (usize, usize),
    /// The object placed.
    pub object: Object,
}

/// Places a random seen object (from the stream of `seed`), fixates it with the oracle's
/// angles, and writes `left.png`, `right.png` (the robot's cameras) and `overview.png` into the
/// existing directory `out`.
pub fn render_scene(world: &World, seed: u64, out: &Path) -> Result<Scene, EvalError> {
    let mut world = world.clone();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    world.place_random_object(ObjectSet::Seen, &mut rng);
    let o = oracle(&world);
    let object = o.object().cloned().expect("an object was just placed");
    let target = o.object_centre().expect("an object was just placed");
    if let Some(angles) = o.fixation_angles(target) {
        world.set_head(&angles);
    }
    let (mut left, mut right) = (GreyImage::default(), GreyImage::default());
    world.render_stereo(&mut left, &mut right);
    left.save_png(&out.join("left.png"))?;
    right.save_png(&out.join("right.png"))?;
    let mut overview = RgbImage::default();
    oracle(&world).render_overview(&mut overview);
    overview.save_png(&out.join("overview.png"))?;
    Ok(Scene {
        camera_size: (left.width, left.height),
        colour: left.has_colour(),
        overview_size: (overview.width, overview.height),
        object,
    })
}

/// What a rendered episode did.
#[derive(Debug, Clone, Copy)]
pub struct EpisodeGif {
    pub success: bool,
    pub steps: usize,
    pub frames: usize,
    pub width: usize,
    pub height: usize,
}

/// Composes one frame: the overview, and on its right the left and right camera views scaled
/// to fill its height (stacked), in colour when the cameras give it.
fn compose(overview: &RgbImage, left: &GreyImage, right: &GreyImage) -> (usize, usize, Vec<u8>) {
    let h = overview.height;
    let side = h / 2;
    let w = overview.width + side;
    let mut px = vec![0u8; 3 * w * h];
    for y in 0..h {
        let row = &overview.pixels[3 * y * overview.width..3 * (y + 1) * overview.width];
        px[3 * y * w..3 * y * w + row.len()].copy_from_slice(row);
    }
    for (k, img) in [left, right].into_iter().enumerate() {
        for y in 0..side {
            for x in 0..side {
                let v = img.get_rgb(x * img.width / side, y * img.height / side);
                let o = 3 * ((k * side + y) * w + overview.width + x);
                px[o..o + 3].copy_from_slice(&v);
            }
        }
    }
    (w, h, px)
}

/// Renders one episode (placement and fixation from the stream of `seed`) of the reaching policy
/// of the stage-3 directory `dir` into the GIF `out`.
pub fn render_episode(dir: &Path, world: &World, seed: u64, out: &Path) -> Result<EpisodeGif, EvalError> {
    let ReachArtifacts {
        run,
        mut stage1,
        mut agent,
        ..
    } = load_reach(dir, world)?;
    let mut task = stage1.run.fixation.head_task(world);
    let mut fixator = Fixator {
        config: &stage1.run.fixation,
        policy: &mut stage1.policy,
        localiser: &mut stage1.localiser,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut frames: Vec<(usize, usize, Vec<u8>)> = Vec::new();
    let (mut overview, mut left, mut right) = (RgbImage::default(), GreyImage::default(), GreyImage::default());
    let object = Object::random(run.reach.object_set, &mut rng);
    let (success, steps) = run_greedy_episode(&run.reach, &mut task, &mut fixator, &mut agent, object, &mut rng, |w| {
        oracle(w).render_overview(&mut overview);
        w.render_stereo(&mut left, &mut right);
        frames.push(compose(&overview, &left, &right));
    })
    .map_err(|e| EvalError::RunDir(e.into()))?;
    let (w, h) = (frames[0].0, frames[0].1);
    let data_err = |e: String| EvalError::Data {
        path: out.display().to_string(),
        message: e,
    };
    let mut bytes = Vec::new();
    {
        let mut enc = gif::Encoder::new(&mut bytes, w as u16, h as u16, &[]).map_err(|e| data_err(e.to_string()))?;
        enc.set_repeat(gif::Repeat::Infinite)
            .map_err(|e| data_err(e.to_string()))?;
        let n = frames.len();
        for (i, (_, _, px)) in frames.iter().enumerate() {
            let mut f = gif::Frame::from_rgb_speed(w as u16, h as u16, px, 10);
            // 10 frames per second, the last one held for a second
            f.delay = if i + 1 == n { 100 } else { 10 };
            enc.write_frame(&f).map_err(|e| data_err(e.to_string()))?;
        }
    }
    within_reach_learn::checkpoint::atomic_write(out, &bytes).map_err(|e| data_err(e.to_string()))?;
    Ok(EpisodeGif {
        success,
        steps,
        frames: frames.len(),
        width: w,
        height: h,
    })
}
