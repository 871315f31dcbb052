//! Perception from pixels: localising things in the robot's own images, with no oracle.
//!
//! - End-effector localisation through a pre-defined finger motion (the paper's ref. \[6\]): the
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

/// All the pixels of `map` above `threshold` as one blob, with its value-weighted centroid.
pub fn weighted_centroid(map: &[f32], width: usize, threshold: f32) -> Option<Blob> {
    let (mut n, mut mass, mut su, mut sv) = (0usize, 0.0f32, 0.0f32, 0.0f32);
    for (k, &v) in map.iter().enumerate() {
        if v > threshold {
            n += 1;
            mass += v;
            su += v * ((k % width) as f32 + 0.5);
            sv += v * ((k / width) as f32 + 0.5);
        }
    }
    (n > 0).then(|| Blob {
        centroid: [su / mass, sv / mass],
        pixels: n,
        mass,
    })
}

/// Settings of the finger-motion localiser.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FingerMotionConfig {
    /// Finger positions visited in turn, radians (metres for a sliding finger) (default: the
    /// robot's `arm.finger_motion`, in its roles file; the built-in robot's curls, opens and
    /// curls the index, the pre-defined motion).
    pub angles: Option<Vec<f32>>,
    /// Grey levels (0-255) a pixel must change by to count as moving (default 12: above the
    /// renderer's quantisation, below the contrast of a finger on the table).
    pub threshold: f32,
    /// Fewest changed pixels for a detection (default 3).
    pub min_pixels: usize,
    /// Keep only the largest blob of changed pixels (default false: the weighted centroid of all
    /// of them. Nothing else moves during the motion, and with the finger 1-2 px wide its sweep
    /// often splits into blobs; picking one made the answer jump by pixels between neighbouring
    /// head angles).
    pub largest_blob_only: bool,
}

impl FingerMotionConfig {
    /// The finger positions of the motion on `world`'s robot: `angles`, else its roles file's.
    pub fn positions(&self, world: &World) -> Vec<f32> {
        self.angles
            .clone()
            .unwrap_or_else(|| world.roles().posture.finger_motion.clone())
    }
}

impl Default for FingerMotionConfig {
    fn default() -> Self {
        FingerMotionConfig {
            angles: None,
            threshold: 12.0,
            min_pixels: 3,
            largest_blob_only: false,
        }
    }
}

/// Where the hand is in each camera, from a pre-defined finger motion: (left, right), each the
/// centroid of the largest blob of changed pixels, `None` where the finger is not seen to move.
/// The finger ends where it started; the arm and head do not move.
pub fn locate_hand_by_finger_motion(world: &mut World, cfg: &FingerMotionConfig) -> [Option<[f32; 2]>; 2] {
    let start = world.finger_angle();
    let (w, h) = (world.config().image_width, world.config().image_height);
    let positions = cfg.positions(world);
    let mut frames: Vec<[GreyImage; 2]> = Vec::with_capacity(positions.len() + 1);
    let grab = |world: &World| {
        let (mut l, mut r) = (GreyImage::default(), GreyImage::default());
        world.render_stereo(&mut l, &mut r);
        [l, r]
    };
    frames.push(grab(world));
    for &a in &positions {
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
        let blob = if cfg.largest_blob_only {
            largest_blob(&map, w, h, cfg.threshold)
        } else {
            weighted_centroid(&map, w, cfg.threshold)
        };
        out[s] = blob.filter(|b| b.pixels >= cfg.min_pixels).map(|b| b.centroid);
    }
    out
}

// ------------------------------------------------------------------------------------------
// Object localisation by anomaly detection (ref. [11])
// ------------------------------------------------------------------------------------------

use std::path::Path;

use rand::Rng;
use within_reach_learn::burn_nets::{AutoencoderConfig, ConvAutoencoder, DeviceKind};

/// Finds the object in both camera images: `[left, right]` pixel positions, `None` where it is
/// not seen. The stage's reward comes from one of these.
pub trait ObjectLocaliser {
    /// Locates the object in `left` and `right`, the current views of `world`. The anomaly
    /// localiser looks at the pixels only; `world` is there for the oracle baseline of the
    /// evaluation crate, which stage code never constructs itself.
    fn locate(&mut self, world: &World, left: &GreyImage, right: &GreyImage) -> [Option<[f32; 2]>; 2];
}

/// What predicts the empty scene for the anomaly map.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BackgroundModel {
    /// A convolutional autoencoder trained on views without the object (ref. \[11\]): the view is
    /// reconstructed, the object should not be.
    Autoencoder,
    /// A memory of the empty scene indexed by the robot's own head angles: each eye's view
    /// depends only on the common tilt and its own pan, so the robot looks around once without
    /// an object on a grid of angles and later interpolates what it should see (background
    /// subtraction; no kinematic model, the head angles are proprioception).
    Memory,
}

/// The empty views of each eye on a grid of (tilt, pan) (see [`BackgroundModel::Memory`]).
#[derive(Debug, Clone)]
pub struct BackgroundMemory {
    tilt0: f32,
    pan0: f32,
    step: f32,
    nt: usize,
    np: usize,
    px: usize,
    /// 1 (grey) or 3 (colour: R, G, B per pixel, [`AnomalyConfig::colour`]).
    channels: usize,
    /// `[eye][tilt][pan][pixel][channel]`, bytes.
    views: Vec<u8>,
}

impl BackgroundMemory {
    /// Looks around `world` (object removed, arm at rest) on the grid of `config`, in colour
    /// when `config.colour`.
    pub fn record(world: &World, config: &AnomalyConfig) -> Self {
        let mut scene = world.clone();
        scene.place_object(None);
        scene.reset_arm(&world.roles().posture.rest);
        scene.set_colour_cameras(config.colour);
        let step = config.memory_step;
        let count = |r: [f32; 2]| ((r[1] - r[0]) / step).ceil() as usize + 1;
        let (tilt, pan) = config.view_ranges(world);
        let (nt, np) = (count(tilt), count(pan));
        let px = world.config().image_width * world.config().image_height;
        let channels = config.channels();
        let n = px * channels;
        let mut views = vec![0u8; 2 * nt * np * n];
        let (mut l, mut r) = (GreyImage::default(), GreyImage::default());
        fn bytes(img: &GreyImage, colour: bool) -> &[u8] {
            if colour { &img.rgb } else { &img.pixels }
        }
        for ti in 0..nt {
            for pj in 0..np {
                let (t, p) = (tilt[0] + ti as f32 * step, pan[0] + pj as f32 * step);
                scene.set_head(&[t, p, p]); // one render gives both eyes at (t, p)
                scene.render_stereo(&mut l, &mut r);
                let k = ti * np + pj;
                views[k * n..(k + 1) * n].copy_from_slice(bytes(&l, config.colour));
                let k = nt * np + k;
                views[k * n..(k + 1) * n].copy_from_slice(bytes(&r, config.colour));
            }
        }
        BackgroundMemory {
            tilt0: tilt[0],
            pan0: pan[0],
            step,
            nt,
            np,
            px,
            channels,
            views,
        }
    }

    /// The 4 remembered views around (`tilt`, `pan`) of eye `side` and the bilinear weights of
    /// each, divided by 255: (t0, p0), (t0, p1), (t1, p0), (t1, p1); angles outside the grid are
    /// clamped.
    fn around(&self, side: Side, tilt: f32, pan: f32) -> ([&[u8]; 4], [f32; 4]) {
        let ft = ((tilt - self.tilt0) / self.step).clamp(0.0, (self.nt - 1) as f32);
        let fp = ((pan - self.pan0) / self.step).clamp(0.0, (self.np - 1) as f32);
        let (t0, p0) = (ft.floor() as usize, fp.floor() as usize);
        let (t1, p1) = ((t0 + 1).min(self.nt - 1), (p0 + 1).min(self.np - 1));
        let (a, b) = (ft - t0 as f32, fp - p0 as f32);
        let eye = side as usize * self.nt * self.np;
        let n = self.px * self.channels;
        let view = |t: usize, p: usize| {
            let k = eye + t * self.np + p;
            &self.views[k * n..(k + 1) * n]
        };
        let w = [(1.0 - a) * (1.0 - b), (1.0 - a) * b, a * (1.0 - b), a * b].map(|w| w / 255.0);
        ([view(t0, p0), view(t0, p1), view(t1, p0), view(t1, p1)], w)
    }

    /// Values per pixel of the remembered views: 1 (grey) or 3 (colour).
    pub fn channels(&self) -> usize {
        self.channels
    }

    /// What eye `side` should see at `tilt`, `pan` without the object, in [0, 1]
    /// (`channels()` values per pixel): bilinear interpolation of the 4 nearest remembered views
    /// (angles outside the grid are clamped).
    pub fn expected(&self, side: Side, tilt: f32, pan: f32, out: &mut [f32]) {
        let ([v00, v01, v10, v11], w) = self.around(side, tilt, pan);
        for (i, o) in out.iter_mut().enumerate().take(self.px * self.channels) {
            *o = w[0] * v00[i] as f32 + w[1] * v01[i] as f32 + w[2] * v10[i] as f32 + w[3] * v11[i] as f32;
        }
    }

    /// The squared error of `image` (in [0, 1], `channels()` values per pixel) against the
    /// memory at `tilt`, `pan`: per pixel, the smallest over the 4 nearest remembered views and
    /// their interpolation, of the squared difference (in colour, its mean over R, G, B). An
    /// edge that lies between two remembered positions matches one of them on either side, where
    /// a blend alone would leave a ghost edge; an object matches none. `out` has one value per
    /// pixel.
    pub fn error_map(&self, side: Side, tilt: f32, pan: f32, image: &[f32], out: &mut [f32]) {
        let (vs, w) = self.around(side, tilt, pan);
        let c = self.channels;
        let norm = 1.0 / c as f32;
        for (i, o) in out.iter_mut().enumerate().take(self.px) {
            let x = &image[c * i..c * (i + 1)];
            let mut blend = 0.0f32;
            let mut each = [0.0f32; 4];
            for (ch, &x) in x.iter().enumerate() {
                let j = c * i + ch;
                let b =
                    w[0] * vs[0][j] as f32 + w[1] * vs[1][j] as f32 + w[2] * vs[2][j] as f32 + w[3] * vs[3][j] as f32;
                blend += (x - b).powi(2);
                for (e, v) in each.iter_mut().zip(&vs) {
                    *e += (x - v[j] as f32 / 255.0).powi(2);
                }
            }
            *o = each.iter().fold(blend, |m, &e| m.min(e)) * norm;
        }
    }

    /// Remembered views (both eyes).
    pub fn len(&self) -> usize {
        2 * self.nt * self.np
    }

    /// Whether nothing is remembered.
    pub fn is_empty(&self) -> bool {
        self.views.is_empty()
    }
}

/// Floor of the normalisation of [`Foreground`] maps, in intensities of [0, 1] (in colour, the
/// root of the mean squared difference over R, G, B): a view whose
/// largest difference from the memory is below it (nothing new in sight, only the memory's
/// interpolation noise) is not stretched to full scale.
pub const FOREGROUND_FLOOR: f32 = 0.05;

/// What a fixation actor sees with `actor_input = "anomaly"`: each eye's difference from the
/// robot's own memory of the empty scene at its current head angles, `|x - background|` (the
/// square root of [`BackgroundMemory::error_map`]), divided by its largest value (or
/// [`FOREGROUND_FLOOR`]): an image of what is new in the view, at full scale whether the object
/// contrasts strongly with the table or barely. No geometry: the memory is indexed by the head's
/// own joint angles, as for the localiser.
#[derive(Debug, Clone)]
pub struct Foreground {
    memory: BackgroundMemory,
    pixels: usize,
}

impl Foreground {
    /// The foreground of a localiser's memory (`None` for an autoencoder localiser).
    pub fn of(localiser: &AnomalyLocaliser) -> Option<Self> {
        match &localiser.background {
            Background::Memory(m) => Some(Foreground {
                memory: m.clone(),
                pixels: m.px,
            }),
            Background::Autoencoder(_) => None,
        }
    }

    /// Whether it reads the cameras' colour ([`AnomalyConfig::colour`]).
    pub fn colour(&self) -> bool {
        self.memory.channels == 3
    }

    /// Appends both eyes' maps (`[2, h, w]`, row-major, in [0, 1]) for the views `left`, `right`
    /// taken with the head at `head`.
    pub fn maps(&self, head: [f32; 3], left: &GreyImage, right: &GreyImage, out: &mut Vec<f32>) {
        let px = self.pixels;
        let colour = self.memory.channels == 3;
        let (mut unit, mut err) = (vec![0.0f32; px * self.memory.channels], vec![0.0f32; px]);
        for (side, img, pan) in [(Side::Left, left, head[1]), (Side::Right, right, head[2])] {
            assert_eq!(img.pixels.len(), px, "foreground: the image is not the memory's size");
            unit_view(img, colour, &mut unit);
            self.memory.error_map(side, head[0], pan, &unit, &mut err);
            let peak = err.iter().fold(0.0f32, |m, &e| m.max(e)).sqrt().max(FOREGROUND_FLOOR);
            out.extend(err.iter().map(|&e| e.sqrt() / peak));
        }
    }
}

/// Settings of the anomaly localiser.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AnomalyConfig {
    /// Views of the scene without the object the autoencoder is trained on (default 3000).
    pub background_views: usize,
    /// Training epochs over them (default 6).
    pub epochs: usize,
    /// Range of the head's tilt over the training views, radians (default: the robot's
    /// `head.tilt_range` widened by [`VIEW_TILT_MARGIN`] on each side, within the joint's limits;
    /// the built-in robot's [-1.15, -0.15]; steeper, the cameras see the robot's own torso, whose
    /// sharp shading edges the autoencoder reconstructs worst).
    pub tilt: Option<[f32; 2]>,
    /// Range of the pans over the training views, radians (default: the pan joints' limits,
    /// [-1.2, 1.2] on the built-in robot; outside the memory's grid the views no longer match).
    pub pan: Option<[f32; 2]>,
    /// A pixel is anomalous when its (smoothed) error exceeds the image's mean error by this many
    /// standard deviations (default 0: the memory's errors on the empty scene are so small that
    /// the absolute `min_error` alone separates the object; a relative threshold kept only the
    /// object's highest-contrast part and biased the centroid; about 4 suits the autoencoder).
    pub threshold_sigmas: f32,
    /// And by at least this much absolute squared error (default 0.0003: about 4.4 grey levels,
    /// for the memory, whose errors on the empty scene are nearly nil; the autoencoder's are
    /// larger and want about 0.002; EXPERIMENTS.md, "Stage 1: the localiser (memory of the empty scene or the paper's autoencoder)").
    pub min_error: f32,
    /// The detection is the plain centroid of the blob's pixels (default true), not weighted by
    /// their error: the weighting pulled it towards an object's highest-contrast side.
    pub uniform_centroid: bool,
    /// Fewest anomalous pixels for a detection (default 2).
    pub min_pixels: usize,
    /// Pixels at the image border ignored (default 3): a convolutional autoencoder reconstructs
    /// its borders worst, and they would pass for objects.
    pub border: usize,
    /// The model of the empty scene whose prediction error is the anomaly map (default
    /// `memory`; `autoencoder` is the paper's, ref. \[11\]).
    pub model: BackgroundModel,
    /// `memory`: spacing of the grid of head angles it remembers, radians (default 0.02, about
    /// 1.6 px of a 64 px, 45 degree image; views in between are interpolated).
    pub memory_step: f32,
    /// `autoencoder`: the network (defaults of the learning core, sized to the camera images at
    /// training).
    pub autoencoder: AutoencoderConfig,
    /// Erode the error map with a `erode x erode` minimum filter before smoothing (0 or 1: no;
    /// default 2). The background's residual errors are thin lines along sharp edges and aliased
    /// texture, an object's error is an area, and erosion removes the first. 3x3 was too much: a
    /// shaded object whose grey crosses the table's has, in almost every 3x3 window, a pixel that
    /// matches the background, and whole objects vanished (EXPERIMENTS.md, "Stage 1: the localiser (memory of the empty scene or the paper's autoencoder)").
    pub erode: usize,
    /// The memory and the anomaly maps read the cameras' colour (`AnomalyConfig::default()`:
    /// false, the simulator's default grey cameras; stage 1's preset sets it). Needs `model = "memory"`;
    /// every task whose images the localiser or its [`Foreground`] reads makes the robot's
    /// cameras colour ones (`World::set_colour_cameras`). Under grey cameras the orange and cyan
    /// boxes' faces are within a few grey levels of the table and the localiser is biased on
    /// them (EXPERIMENTS.md, "Stage 1: colour or grey cameras"); the per-pixel error is the mean over R, G, B, so
    /// `min_error` keeps its meaning.
    pub colour: bool,
    /// Extra empty views rendered after training to calibrate a detection floor for the
    /// autoencoder (default 0: off). A floor removes its false detections but misses most of the
    /// objects too: its worst reconstructions (shading edges of the torso and the table's far
    /// edge) are as strong as the objects, so the floor is a trade-off, not a fix
    /// (EXPERIMENTS.md, "Stage 1: the localiser (memory of the empty scene or the paper's autoencoder)").
    pub calibration_views: usize,
    /// The floor is this quantile of the largest smoothed error of each empty calibration view
    /// (default 0.995): without it, the relative threshold alone turns the autoencoder's own
    /// imperfections into detections whenever the object is out of view (false blobs that a
    /// policy then learned to fixate).
    pub calibration_quantile: f32,
    /// The calibrated floor, written by training (leave unset in configs).
    pub calibrated_floor: Option<f32>,
}

impl Default for AnomalyConfig {
    fn default() -> Self {
        AnomalyConfig {
            background_views: 3000,
            epochs: 6,
            tilt: None,
            pan: None,
            threshold_sigmas: 0.0,
            min_error: 0.0003,
            min_pixels: 2,
            border: 3,
            model: BackgroundModel::Memory,
            memory_step: 0.02,
            autoencoder: AutoencoderConfig::default(),
            erode: 2,
            uniform_centroid: true,
            colour: false,
            calibration_views: 0,
            calibration_quantile: 0.995,
            calibrated_floor: None,
        }
    }
}

impl AnomalyConfig {
    /// Values per pixel the localiser reads: 3 with `colour`, else 1.
    pub fn channels(&self) -> usize {
        if self.colour { 3 } else { 1 }
    }

    /// The tilt and pan ranges of the training views on `world`'s robot: `tilt` and `pan`, else
    /// the robot's tilt range with a margin and its pans' limits.
    pub fn view_ranges(&self, world: &World) -> ([f32; 2], [f32; 2]) {
        let head = world.head_limits();
        let tilt = self.tilt.unwrap_or_else(|| {
            // in f64, so that the built-in robot's [-1.1, -0.2] gives exactly [-1.15, -0.15]
            let [lo, hi] = world.roles().posture.tilt_range;
            [
                ((lo as f64 - VIEW_TILT_MARGIN) as f32).max(head[0][0]),
                ((hi as f64 + VIEW_TILT_MARGIN) as f32).min(head[0][1]),
            ]
        });
        let pan = self
            .pan
            .unwrap_or([head[1][0].max(head[2][0]), head[1][1].min(head[2][1])]);
        (tilt, pan)
    }

    /// Random head angles within the training ranges on `world` (tilt, pan_left, pan_right).
    pub fn random_head(&self, world: &World, rng: &mut impl Rng) -> [f32; 3] {
        let (tilt, pan) = self.view_ranges(world);
        [
            rng.random_range(tilt[0]..=tilt[1]),
            rng.random_range(pan[0]..=pan[1]),
            rng.random_range(pan[0]..=pan[1]),
        ]
    }
}

/// How much wider than the robot's `head.tilt_range` the localiser's training views reach on each
/// side, radians: the fixation task clamps the tilt to that range, and its views near the ends
/// interpolate between the memory's grid points.
pub const VIEW_TILT_MARGIN: f64 = 0.05;

/// Object localisation by anomaly detection: a convolutional autoencoder trained on views
/// without the object; the per-pixel reconstruction error is the anomaly map and the object's
/// position is the error-weighted centroid of its largest above-threshold blob.
pub struct AnomalyLocaliser {
    pub config: AnomalyConfig,
    /// The model of the empty scene.
    pub background: Background,
    input: Vec<f32>,
    map: Vec<f32>,
}

/// The trained model of the empty scene.
pub enum Background {
    Autoencoder(Box<ConvAutoencoder>),
    Memory(BackgroundMemory),
}

/// Colour is read by the memory only: the error names `anomaly.colour` (stage 1's validation
/// and the localiser's training and loading all ask this).
pub fn check_colour(config: &AnomalyConfig) -> within_reach_learn::Result<()> {
    if config.colour && config.model != BackgroundModel::Memory {
        return Err(within_reach_learn::LearnError::InvalidConfig {
            field: "anomaly.colour".into(),
            reason: "colour is read by the memory of the empty scene only: set anomaly.model = \"memory\" \
                     or anomaly.colour = false"
                .into(),
        });
    }
    Ok(())
}

/// Grey bytes to [0, 1] floats.
pub fn to_unit(img: &GreyImage, out: &mut [f32]) {
    for (o, &p) in out.iter_mut().zip(&img.pixels) {
        *o = p as f32 / 255.0;
    }
}

/// The grey (or, with `colour`, the R G B) bytes of a camera image as [0, 1] floats.
///
/// # Panics
/// With `colour`, when the image carries none: the world's cameras were not made colour ones
/// (`World::set_colour_cameras`), a wiring error.
pub fn unit_view(img: &GreyImage, colour: bool, out: &mut [f32]) {
    if !colour {
        return to_unit(img, out);
    }
    assert!(
        img.has_colour(),
        "a colour localiser got a grey image: the world's cameras must be colour ones (World::set_colour_cameras)"
    );
    for (o, &p) in out.iter_mut().zip(&img.rgb) {
        *o = p as f32 / 255.0;
    }
}

impl AnomalyLocaliser {
    /// Trains the autoencoder on `background_views` views of `world` without its object (the
    /// world is left as it was). Returns the localiser and the last epoch's mean error.
    pub fn train(world: &World, config: &AnomalyConfig, rng: &mut impl Rng) -> within_reach_learn::Result<(Self, f32)> {
        let (w, h) = (world.config().image_width, world.config().image_height);
        let mut ae_config = config.autoencoder.clone();
        ae_config.height = h;
        ae_config.width = w;
        ae_config.channels = 1;
        check_colour(config)?;
        if config.model == BackgroundModel::Memory {
            let mut cfg = config.clone();
            cfg.autoencoder = ae_config;
            let memory = BackgroundMemory::record(world, &cfg);
            return Ok((Self::with_background(cfg, Background::Memory(memory)), 0.0));
        }
        let mut scene = world.clone();
        scene.place_object(None);
        scene.reset_arm(&world.roles().posture.rest);
        let n = config.background_views;
        let mut data = vec![0.0f32; 2 * n.div_ceil(2) * w * h];
        let (mut l, mut r) = (GreyImage::default(), GreyImage::default());
        for k in 0..n.div_ceil(2) {
            let head = config.random_head(&scene, rng);
            scene.set_head(&head);
            scene.render_stereo(&mut l, &mut r);
            to_unit(&l, &mut data[(2 * k) * w * h..(2 * k + 1) * w * h]);
            to_unit(&r, &mut data[(2 * k + 1) * w * h..(2 * k + 2) * w * h]);
        }
        let views = 2 * n.div_ceil(2);
        let mut autoencoder = ConvAutoencoder::new(&ae_config, DeviceKind::Flex, rng)?;
        let mse = autoencoder.fit(&data, views, config.epochs, rng)?;
        let mut cfg = config.clone();
        cfg.autoencoder = ae_config;
        cfg.calibrated_floor = None;
        let mut loc = Self::with_background(cfg, Background::Autoencoder(Box::new(autoencoder)));
        // --- calibration: the largest error an empty view produces ---
        let mut peaks = Vec::with_capacity(2 * config.calibration_views.div_ceil(2));
        for _ in 0..config.calibration_views.div_ceil(2) {
            let head = config.random_head(&scene, rng);
            scene.set_head(&head);
            scene.render_stereo(&mut l, &mut r);
            loc.compute_maps(head, &l, &r);
            let (left, right) = loc.map.split_at(w * h);
            peaks.push(left.iter().copied().fold(0.0f32, f32::max));
            peaks.push(right.iter().copied().fold(0.0f32, f32::max));
        }
        if !peaks.is_empty() {
            peaks.sort_by(f32::total_cmp);
            let q = config.calibration_quantile.clamp(0.0, 1.0);
            let i = ((peaks.len() - 1) as f32 * q).round() as usize;
            loc.config.calibrated_floor = Some(peaks[i]);
        }
        Ok((loc, mse))
    }

    /// Wraps a trained model of the empty scene.
    pub fn with_background(config: AnomalyConfig, background: Background) -> Self {
        let px = config.autoencoder.height * config.autoencoder.width;
        AnomalyLocaliser {
            input: vec![0.0; 2 * px * config.channels()],
            map: vec![0.0; 2 * px],
            config,
            background,
        }
    }

    /// Saves the autoencoder (safetensors) at `path`; a memory is not saved (it is recorded
    /// again, identically, by [`AnomalyLocaliser::load`]).
    pub fn save(&self, path: &Path) -> within_reach_learn::Result<()> {
        match &self.background {
            Background::Autoencoder(ae) => ae.save(path),
            Background::Memory(_) => Ok(()),
        }
    }

    /// Loads what [`AnomalyLocaliser::save`] wrote, for `config` (as resolved at training); a
    /// memory is recorded again from `world`.
    pub fn load(path: &Path, config: &AnomalyConfig, world: &World) -> within_reach_learn::Result<Self> {
        check_colour(config)?;
        let background = match config.model {
            BackgroundModel::Autoencoder => Background::Autoencoder(Box::new(ConvAutoencoder::load(
                path,
                &config.autoencoder,
                DeviceKind::Flex,
            )?)),
            BackgroundModel::Memory => Background::Memory(BackgroundMemory::record(world, config)),
        };
        Ok(Self::with_background(config.clone(), background))
    }

    /// The anomaly maps of both images (`[2, h, w]`, smoothed) with the head at `head`, for
    /// figures and tests.
    pub fn anomaly_maps(&mut self, head: [f32; 3], left: &GreyImage, right: &GreyImage) -> Vec<f32> {
        self.compute_maps(head, left, right);
        self.map.clone()
    }

    fn compute_maps(&mut self, head: [f32; 3], left: &GreyImage, right: &GreyImage) {
        let (w, h) = (self.config.autoencoder.width, self.config.autoencoder.height);
        let (colour, n) = (self.config.colour, w * h * self.config.channels());
        unit_view(left, colour, &mut self.input[..n]);
        unit_view(right, colour, &mut self.input[n..]);
        let mut raw = vec![0.0f32; 2 * w * h];
        match &mut self.background {
            Background::Autoencoder(ae) => ae
                .error_map(&self.input, 2, &mut raw)
                .expect("the localiser's buffers match its autoencoder"),
            Background::Memory(m) => {
                for (side, pan) in [(Side::Left, head[1]), (Side::Right, head[2])] {
                    let s = side as usize;
                    let out = &mut raw[s * w * h..(s + 1) * w * h];
                    m.error_map(side, head[0], pan, &self.input[s * n..(s + 1) * n], out);
                }
            }
        }
        let mut map = std::mem::take(&mut self.map);
        for s in 0..2 {
            self.filter(&raw[s * w * h..(s + 1) * w * h], &mut map[s * w * h..(s + 1) * w * h]);
        }
        self.map = map;
    }

    /// One eye's raw error map (`h x w`) eroded, smoothed and its border cleared: the map
    /// [`Self::locate_in`] reads.
    fn filter(&self, raw: &[f32], map: &mut [f32]) {
        let (w, h) = (self.config.autoencoder.width, self.config.autoencoder.height);
        let b = self.config.border;
        let mut eroded = vec![0.0f32; w * h];
        match self.config.erode {
            0 | 1 => box_blur3(raw, map, w, h),
            2 => {
                min_filter2(raw, &mut eroded, w, h);
                box_blur3(&eroded, map, w, h);
            }
            _ => {
                min_filter3(raw, &mut eroded, w, h);
                box_blur3(&eroded, map, w, h);
            }
        }
        for j in 0..h {
            for i in 0..w {
                if i < b || j < b || i + b >= w || j + b >= h {
                    map[j * w + i] = 0.0;
                }
            }
        }
    }

    /// The object's position from one eye's raw per-pixel error map (`h x w`, squared error of
    /// unit intensities), filtered and thresholded as the localiser's own maps are: for
    /// design-time comparisons of other models of the empty scene (the `anomaly_loc` example).
    pub fn locate_in_error_map(&self, raw: &[f32]) -> Option<[f32; 2]> {
        let (w, h) = (self.config.autoencoder.width, self.config.autoencoder.height);
        assert_eq!(raw.len(), w * h, "one eye's map");
        let mut map = vec![0.0f32; w * h];
        self.filter(raw, &mut map);
        self.locate_in(&map, w, h)
    }

    /// The object's position in one smoothed anomaly map.
    fn locate_in(&self, map: &[f32], w: usize, h: usize) -> Option<[f32; 2]> {
        let n = map.len() as f32;
        let mean = map.iter().sum::<f32>() / n;
        let var = map.iter().map(|v| (v - mean).powi(2)).sum::<f32>() / n;
        let floor = self.config.calibrated_floor.unwrap_or(0.0);
        let threshold = (mean + self.config.threshold_sigmas * var.sqrt())
            .max(mean + self.config.min_error)
            .max(floor);
        let shifted: Vec<f32> = if self.config.uniform_centroid {
            map.iter().map(|&v| if v > threshold { 1.0 } else { 0.0 }).collect()
        } else {
            map.iter().map(|v| (v - threshold).max(0.0)).collect()
        };
        // the 2x2 minimum filter assigns each window to its top-left pixel: half a pixel back
        let shift = if self.config.erode == 2 { 0.5 } else { 0.0 };
        largest_blob(&shifted, w, h, 0.0)
            .filter(|b| b.pixels >= self.config.min_pixels)
            .map(|b| [b.centroid[0] + shift, b.centroid[1] + shift])
    }
}

impl ObjectLocaliser for AnomalyLocaliser {
    fn locate(&mut self, world: &World, left: &GreyImage, right: &GreyImage) -> [Option<[f32; 2]>; 2] {
        self.compute_maps(world.head_angles(), left, right);
        let (w, h) = (self.config.autoencoder.width, self.config.autoencoder.height);
        [
            self.locate_in(&self.map[..w * h], w, h),
            self.locate_in(&self.map[w * h..], w, h),
        ]
    }
}

/// 2x2 minimum filter (the pixel, its right, lower and lower-right neighbours), clamped borders.
fn min_filter2(src: &[f32], dst: &mut [f32], w: usize, h: usize) {
    for j in 0..h {
        for i in 0..w {
            let (i1, j1) = ((i + 1).min(w - 1), (j + 1).min(h - 1));
            dst[j * w + i] = src[j * w + i]
                .min(src[j * w + i1])
                .min(src[j1 * w + i])
                .min(src[j1 * w + i1]);
        }
    }
}

/// 3x3 minimum filter (grey erosion) with clamped borders.
fn min_filter3(src: &[f32], dst: &mut [f32], w: usize, h: usize) {
    for j in 0..h {
        for i in 0..w {
            let mut m = f32::INFINITY;
            for y in j.saturating_sub(1)..(j + 2).min(h) {
                for x in i.saturating_sub(1)..(i + 2).min(w) {
                    m = m.min(src[y * w + x]);
                }
            }
            dst[j * w + i] = m;
        }
    }
}

/// 3x3 box filter with clamped borders.
fn box_blur3(src: &[f32], dst: &mut [f32], w: usize, h: usize) {
    for j in 0..h {
        for i in 0..w {
            let mut s = 0.0;
            let mut n = 0.0;
            for dj in -1i32..=1 {
                for di in -1i32..=1 {
                    let (x, y) = (i as i32 + di, j as i32 + dj);
                    if x >= 0 && y >= 0 && (x as usize) < w && (y as usize) < h {
                        s += src[y as usize * w + x as usize];
                        n += 1.0;
                    }
                }
            }
            dst[j * w + i] = s / n;
        }
    }
}
