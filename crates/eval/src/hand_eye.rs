//! Stage 2 measured with the simulator's geometry: f_eta against the camera angles that really
//! fixate the hand, inside and outside the arm domain it was trained on, and the hand-fixation
//! policy's success; the hand positions behind Fig. 5's convex hull.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use within_reach_sim::math::Vec3;
use within_reach_sim::oracle::oracle;
use within_reach_sim::{Side, World};
use within_reach_stages::fixation::run_target_episode;
use within_reach_stages::hand_eye::{HandEyePair, HandTarget, predict};
use within_reach_stages::perception::FingerMotionConfig;
use within_reach_stages::run_dir::HandEyeArtifacts;

use crate::fixation::{MISS_PX, quantile};

/// The points of the hand the finger motion moves, each a link and whether its point is the
/// link's origin or its visual centre. The driven finger joint (`arm.finger`) and each joint that
/// follows it (a URDF mimic: the Panda's second finger) contribute:
///
/// - the links it carries beyond its own, at their origins, which are joints moving with the
///   finger (on the built-in robot the index's medial and distal links: 0.99 px median from the
///   localiser's centroid, against 1.58 px for the medial link's origin alone and 5.97 px for
///   the palm centre: `cargo run --release -p within-reach-experiments --example finger_loc --
///   --point sweep`);
/// - or, for a one-link finger, that link at its visual centre (its origin is its own joint: on
///   an axis that does not move, for a revolute finger; at the finger's base, for the Panda's
///   sliding ones, 3.15 px median from the localiser's centroid, against 1.11 px at the visual
///   centre: `finger_loc -- --point eval --robot assets/robots/panda`, EXPERIMENTS.md, "World:
///   the Franka Panda beside the head").
pub fn hand_point_links(world: &World) -> Vec<HandPointLink> {
    let robot = oracle(world).robot();
    let finger_q = world.roles().finger_q;
    let mut out = Vec::new();
    let moved = robot
        .joints
        .iter()
        .filter(|j| j.q_index == Some(finger_q) || j.mimic.is_some_and(|m| m.source == finger_q));
    for j in moved {
        let carried = robot.subtree(j.child);
        let (links, centre) = if carried.len() > 1 {
            (&carried[1..], false)
        } else {
            (&carried[..], true)
        };
        out.extend(links.iter().map(|&l| HandPointLink {
            name: robot.links[l].name.clone(),
            centre,
        }));
    }
    out
}

/// One of [`hand_point_links`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct HandPointLink {
    pub name: String,
    /// The link's visual centre (`Oracle::link_visual_centre`) instead of its origin.
    pub centre: bool,
}

/// The hand's point the finger motion localises, in world coordinates: the mean of the points of
/// [`hand_point_links`] at the finger's current angle and at each angle of `motion`, i.e. the
/// middle of what moves (the palm centre for a robot without such links).
pub fn hand_point(world: &World, motion: &FingerMotionConfig) -> Vec3 {
    let links = hand_point_links(world);
    let mut w = world.clone();
    let start = w.finger_angle();
    let (mut acc, mut n) = (Vec3::ZERO, 0.0f32);
    for a in std::iter::once(start).chain(motion.positions(world)) {
        w.set_finger(a);
        for link in &links {
            let point = if link.centre {
                oracle(&w).link_visual_centre(&link.name)
            } else {
                oracle(&w).link_pose(&link.name).map(|p| p.translation)
            };
            if let Some(p) = point {
                acc += p;
                n += 1.0;
            }
        }
    }
    if n == 0.0 {
        return oracle(world).palm_centre();
    }
    acc / n
}

/// Errors of f_eta over a set of arm poses, degrees (norm of the 3-angle error).
#[derive(Debug, Clone, Serialize)]
pub struct MapEval {
    pub poses: usize,
    /// Against the angles that fixate the hand's point (what stage 2 learns to fixate).
    pub median_deg: f64,
    pub p90_deg: f64,
    /// Against the angles that fixate the palm centre (what stage 3 must touch with).
    pub palm_median_deg: f64,
    pub palm_p90_deg: f64,
}

/// `within-reach eval hand-eye` (JSON keys as printed).
#[derive(Debug, Clone, Serialize)]
pub struct HandEyeEval {
    pub f_eta_median_deg: f64,
    pub f_eta_p90_deg: f64,
    pub f_eta_palm_median_deg: f64,
    pub f_eta_outside_median_deg: f64,
    pub f_eta_outside_p90_deg: f64,
    /// Share of held-out episodes ending with the hand's point within 2 px of both centres.
    pub fixation_success: f64,
    pub fixation_median_px: f64,
    pub fixation_p90_px: f64,
    pub inside: MapEval,
    pub outside: MapEval,
    pub episodes: usize,
    pub pairs: usize,
}

/// A held-out arm pose: the arm touches nothing and both the hand's point and the palm can be
/// fixated within the head's limits; with their fixation angles.
pub fn labelled_pose(world: &mut World, q: &[f32], motion: &FingerMotionConfig) -> Option<([f32; 3], [f32; 3])> {
    let out = world.reset_arm(q);
    if out.blocked || out.palm_table || out.palm_object || out.touch.any() {
        return None;
    }
    let o = oracle(world);
    Some((
        o.fixation_angles(hand_point(world, motion))?,
        o.fixation_angles(o.palm_centre())?,
    ))
}

/// The norm of the difference of two camera-angle triples, degrees.
pub fn angle_error_deg(a: &[f32; 3], b: &[f32; 3]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f32>()
        .sqrt()
        .to_degrees()
}

/// f_eta's errors on `poses` held-out arm poses drawn by `draw` (tried up to 50 times as many).
fn map_eval(
    world: &World,
    art: &mut HandEyeArtifacts,
    poses: usize,
    rng: &mut ChaCha8Rng,
    mut draw: impl FnMut(&mut ChaCha8Rng) -> Option<Vec<f32>>,
) -> MapEval {
    let mut w = world.clone();
    w.place_object(None);
    let (mut e, mut e_palm) = (Vec::new(), Vec::new());
    for _ in 0..poses * 50 {
        if e.len() == poses {
            break;
        }
        let Some(q) = draw(rng) else {
            break;
        };
        let Some((hand, palm)) = labelled_pose(&mut w, &q, &art.run.hand_eye.finger) else {
            continue;
        };
        let virt = predict(&mut art.f_eta, &q);
        e.push(angle_error_deg(&virt, &hand));
        e_palm.push(angle_error_deg(&virt, &palm));
    }
    e.sort_by(f32::total_cmp);
    e_palm.sort_by(f32::total_cmp);
    MapEval {
        poses: e.len(),
        median_deg: quantile(&e, 0.5),
        p90_deg: quantile(&e, 0.9),
        palm_median_deg: quantile(&e_palm, 0.5),
        palm_p90_deg: quantile(&e_palm, 0.9),
    }
}

/// Distance of the hand's projected point from the image centre, worse eye (`MISS_PX` outside).
pub fn hand_fixation_error(world: &World, motion: &FingerMotionConfig) -> f32 {
    let o = oracle(world);
    let cfg = world.config();
    let (w, h) = (cfg.image_width as f32, cfg.image_height as f32);
    let p = hand_point(world, motion);
    Side::BOTH
        .iter()
        .map(|&side| match o.project(side, p) {
            Some([u, v]) if (0.0..w).contains(&u) && (0.0..h).contains(&v) => {
                ((u - w / 2.0).powi(2) + (v - h / 2.0).powi(2)).sqrt().min(MISS_PX)
            }
            _ => MISS_PX,
        })
        .fold(0.0, f32::max)
}

/// Draws of the joint limits for one pose outside the arm domain before the evaluation gives up
/// on the poses outside (a domain that leaves almost no room; the figures are then of fewer poses,
/// `MapEval::poses` says how many).
pub const OUTSIDE_DRAWS: usize = 100_000;

/// Evaluates a stage-2 run: f_eta on `poses` held-out poses inside the arm domain and as many
/// outside it (within the joint limits), and the hand-fixation policy on `episodes` held-out
/// episodes (the robot's own start and termination rule). Streams of `seed`.
pub fn evaluate_hand_eye(
    world: &World,
    art: &mut HandEyeArtifacts,
    episodes: usize,
    poses: usize,
    seed: u64,
) -> HandEyeEval {
    let cfg = art.run.hand_eye.clone();
    let limits = world.arm_limits();
    let domain = cfg.domain(world);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let inside = map_eval(world, art, poses, &mut rng, |rng| {
        Some(domain.iter().map(|&[lo, hi]| rng.random_range(lo..=hi)).collect())
    });
    // poses within the limits but outside the domain, by rejection: none when the domain covers
    // the limits (a half-width of pi or more), and at most OUTSIDE_DRAWS draws per pose
    let room = domain.iter().zip(&limits).any(|([lo, hi], [a, b])| lo > a || hi < b);
    let outside = map_eval(world, art, if room { poses } else { 0 }, &mut rng, |rng| {
        (0..OUTSIDE_DRAWS).find_map(|_| {
            let q: Vec<f32> = limits.iter().map(|&[lo, hi]| rng.random_range(lo..=hi)).collect();
            q.iter().zip(&domain).any(|(v, [lo, hi])| v < lo || v > hi).then_some(q)
        })
    });
    let mut task = cfg.head_task(world, art.policy.foreground.as_ref());
    let mut target = HandTarget::new(&cfg, world);
    let rule = cfg.reward_rule();
    let mut err = Vec::with_capacity(episodes.min(1 << 20));
    for _ in 0..episodes {
        run_target_episode(&rule, &mut task, &mut art.policy, &mut target, &mut rng);
        err.push(hand_fixation_error(&task.world, &cfg.finger));
    }
    err.sort_by(f32::total_cmp);
    HandEyeEval {
        f_eta_median_deg: inside.median_deg,
        f_eta_p90_deg: inside.p90_deg,
        f_eta_palm_median_deg: inside.palm_median_deg,
        f_eta_outside_median_deg: outside.median_deg,
        f_eta_outside_p90_deg: outside.p90_deg,
        fixation_success: err.iter().filter(|&&e| e <= 2.0).count() as f64 / err.len().max(1) as f64,
        fixation_median_px: quantile(&err, 0.5),
        fixation_p90_px: quantile(&err, 0.9),
        inside,
        outside,
        episodes,
        pairs: art.pairs.len(),
    }
}

/// The world positions of the hand's point at the arm poses of `pairs` (Fig. 5's convex hull of
/// the hand positions seen while learning hand-eye coordination).
pub fn hand_positions(world: &World, pairs: &[HandEyePair], motion: &FingerMotionConfig) -> Vec<Vec3> {
    let mut w = world.clone();
    pairs
        .iter()
        .map(|p| {
            w.reset_arm(&p.q_robot);
            hand_point(&w, motion)
        })
        .collect()
}

/// Makes `art` evaluate on the domain of half-width `w` (radians) around the run's arm centre,
/// clamped to the limits, instead of the run's own domain (`eval hand-eye --half-width`).
pub fn evaluate_on_half_width(art: &mut HandEyeArtifacts, w: f32) {
    art.run.hand_eye.arm_half_width = w;
    art.run.hand_eye.arm_domain = None;
}
