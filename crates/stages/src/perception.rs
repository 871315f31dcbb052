//! Perception from pixels: localising things in the robot's own images, with no oracle.
//!
//! - End-effector localisation through a pre-defined finger motion (the paper's ref. [6]): the
//!   driven finger joint moves back and forth while the arm and head stay still; the pixels that
//!   change are the finger's, and their centroid is the hand's pixel position in each camera.
//!   Nothing else moves in the scene (objects are static), so the object does not disturb it.

use within_reach_sim::{GreyImage, Side, World};

/// A blob of pixels: its centroid (continuous pixel coordinates, pixel (i, j) centred at
/// (i + 0.5, j + 0.5)) and size.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Blob {
    pub centroid: [f32; 2],
    pub pixels: usize,
    /// Sum of the map's values over the blob.
    pub mass: f32,
}

/// The largest 4-connected blob (by mass) of the pixels of `map` above `threshold`, with its
/// value-weighted centroid. `None` if no pixel passes.
pub fn largest_blob(map: &[f32], width: usize, height: usize, threshold: f32) -> Option<Blob> {
    assert_eq!(map.len(), width * height, "map of width x height values");
    let mut label = vec![u32::MAX; map.len()];
    let mut best: Option<Blob> = None;
    let mut stack = Vec::new();
    let mut next = 0u32;
    for start in 0..map.len() {
        if map[start] <= threshold || label[start] != u32::MAX {
            continue;
        }
        let (mut n, mut mass, mut su, mut sv) = (0usize, 0.0f32, 0.0f32, 0.0f32);
        label[start] = next;
        stack.push(start);
        while let Some(k) = stack.pop() {
            let (i, j) = (k % width, k / width);
            let v = map[k];
            n += 1;
            mass += v;
            su += v * (i as f32 + 0.5);
            sv += v * (j as f32 + 0.5);
            let mut visit = |kk: usize| {
                if map[kk] > threshold && label[kk] == u32::MAX {
                    label[kk] = next;
                    stack.push(kk);
                }
            };
            if i > 0 {
                visit(k - 1);
            }
            if i + 1 < width {
                visit(k + 1);
            }
            if j > 0 {
                visit(k - width);
            }
            if j + 1 < height {
                visit(k + width);
            }
        }
        next += 1;
        if best.is_none_or(|b| mass > b.mass) {
            best = Some(Blob {
                centroid: [su / mass, sv / mass],
                pixels: n,
                mass,
            });
        }
    }
    best
}

/// Settings of the finger-motion localiser.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FingerMotionConfig {
    /// Finger angles visited in turn, radians (default: curled, open, curled: a back-and-forth
    /// flexion of the index, the pre-defined motion).
    pub angles: Vec<f32>,
    /// Grey levels (0-255) a pixel must change by to count as moving (default 12: above the
    /// renderer's quantisation, below the contrast of a finger on the table).
    pub threshold: f32,
    /// Fewest changed pixels for a detection (default 3).
    pub min_pixels: usize,
}

impl Default for FingerMotionConfig {
    fn default() -> Self {
        FingerMotionConfig {
            angles: vec![-1.1, 0.3, -1.1],
            threshold: 12.0,
            min_pixels: 3,
        }
    }
}

/// Where the hand is in each camera, from a pre-defined finger motion: (left, right), each the
/// centroid of the largest blob of changed pixels, `None` where the finger is not seen to move.
/// The finger ends where it started; the arm and head do not move.
pub fn locate_hand_by_finger_motion(world: &mut World, cfg: &FingerMotionConfig) -> [Option<[f32; 2]>; 2] {
    let start = world.finger_angle();
    let (w, h) = (world.config().image_width, world.config().image_height);
    let mut frames: Vec<[GreyImage; 2]> = Vec::with_capacity(cfg.angles.len() + 1);
    let grab = |world: &World| {
        let (mut l, mut r) = (GreyImage::default(), GreyImage::default());
        world.render_stereo(&mut l, &mut r);
        [l, r]
    };
    frames.push(grab(world));
    for &a in &cfg.angles {
        // a refused finger move (it would push into something) simply shows no motion
        world.set_finger(a);
        frames.push(grab(world));
    }
    world.set_finger(start);
    let mut out = [None, None];
    for side in Side::BOTH {
        let s = side as usize;
        let mut map = vec![0.0f32; w * h];
        for pair in frames.windows(2) {
            let (a, b) = (&pair[0][s].pixels, &pair[1][s].pixels);
            for k in 0..map.len() {
                map[k] = map[k].max((a[k] as f32 - b[k] as f32).abs());
            }
        }
        out[s] = largest_blob(&map, w, h, cfg.threshold)
            .filter(|b| b.pixels >= cfg.min_pixels)
            .map(|b| b.centroid);
    }
    out
}
