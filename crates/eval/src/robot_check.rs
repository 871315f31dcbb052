//! `within-reach check`'s look at a robot's postures and ranges: whether each choice of its roles
//! file does what it is for, measured with the simulator's geometry (the person's tool, never the
//! learner's), and what a reasonable value would be where it can tell.
//!
//! | key | what is checked |
//! |---|---|
//! | `arm.q0` | the arm touches nothing there; the head can fixate the palm within its ranges, and then sees palm pixels and the finger motion in both images; the arm there penetrates at most 1% of 5000 random placements of the training objects |
//! | `arm.rest` | the arm touches nothing; over the head's start ranges it covers few of the cameras' pixels |
//! | `head.start_tilt`, `head.start_pan` | in the middle of the ranges the table fills a fair share of both images |
//! | `collision` | which collision meshes are open surfaces (they collide on their hull; `collision.decompose` takes only closed ones) |
//! | stage 2's domain | the share of its random arm poses that touch nothing and show the palm and the finger motion to a head within its ranges; the share of the table's reachable cells it puts the palm over |

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use within_reach_sim::oracle::oracle;
use within_reach_sim::render::PixelLabel;
use within_reach_sim::scene::{TABLE_TOP_Z, TABLE_X, TABLE_Y};
use within_reach_sim::{ObjectSet, Side, World};
use within_reach_stages::hand_eye::HandEyeConfig;
use within_reach_stages::perception::{FingerMotionConfig, locate_hand_by_finger_motion};

/// How a finding reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// The choice does what it is for.
    Ok,
    /// It works, but a person may want another value.
    Warning,
    /// It cannot work: the stages would fail or learn from nonsense.
    Problem,
}

/// One line of the check.
#[derive(Debug, Clone)]
pub struct Finding {
    pub verdict: Verdict,
    /// The roles file's key (or stage) it is about.
    pub key: &'static str,
    pub message: String,
}

/// Most of the pixels the arm at rest may cover in any view of the head's start ranges before the
/// check warns: stage 1's memory of the empty scene is recorded with the arm there.
const REST_PIXELS_WARN: f64 = 0.02;
/// Least share of the pixels the table should fill at the middle of the head's start ranges.
const TABLE_PIXELS_WARN: f64 = 0.25;
/// Stage-2 poses drawn for the domain's figures.
const DOMAIN_POSES: usize = 200;
/// Arm poses drawn for the domain's coverage of the table (no rendering: cheap).
const COVERAGE_POSES: usize = 20_000;
/// The coverage's cells, metres, and how high over the table a palm counts as over a cell.
const COVERAGE_CELL: f32 = 0.1;
const COVERAGE_HEIGHT: f32 = 0.3;
/// Least share of the cells the palm can reach that stage 2's domain should put the palm over.
const COVERAGE_WARN: f64 = 0.5;
/// Random placements of the training objects checked against the arm at q0.
const Q0_PLACEMENTS: usize = 5_000;
/// Most of those placements the arm at q0 may penetrate before the check warns.
const Q0_OBJECTS_WARN: f64 = 0.01;
/// Random placements of the training objects a suggested q0 must penetrate none of.
pub const SUGGEST_Q0_PLACEMENTS: usize = 1_000;

/// The largest share of an image the arm links `arm_links` cover with the arm where it is, over
/// nine views of the head's start ranges (corners, edges' middles, centre), and that view.
fn rest_coverage(w: &mut World, arm_links: &[usize]) -> (f64, [f32; 3]) {
    let p = w.roles().posture.clone();
    let mut worst = (0.0f64, [0.0f32; 3]);
    for tilt in [
        p.start_tilt[0],
        0.5 * (p.start_tilt[0] + p.start_tilt[1]),
        p.start_tilt[1],
    ] {
        for pan in [p.start_pan[0], 0.5 * (p.start_pan[0] + p.start_pan[1]), p.start_pan[1]] {
            let h = [tilt, pan, pan];
            w.set_head(&h);
            let o = oracle(w);
            for s in Side::BOTH {
                let labels = o.labels(s);
                let covered = labels
                    .iter()
                    .filter(|l| matches!(l, PixelLabel::Robot(k) if arm_links.contains(k)))
                    .count() as f64
                    / labels.len().max(1) as f64;
                if covered > worst.0 {
                    worst = (covered, h);
                }
            }
        }
    }
    worst
}

/// Whether stage 2's hand localiser (the finger motion, default settings) finds the hand in the
/// left and right image, the arm and head where they are.
fn finger_motion_seen(w: &mut World) -> [bool; 2] {
    locate_hand_by_finger_motion(w, &FingerMotionConfig::default()).map(|s| s.is_some())
}

/// What [`suggest_postures`] found: values for the roles file's `arm.q0` and `arm.rest`.
#[derive(Debug, Clone)]
pub struct Suggestion {
    /// A pose with the palm nearest the point 0.15 m above the table's middle among those that
    /// touch nothing, show the palm and the finger motion to both cameras with the head
    /// fixating the palm within its ranges, and penetrate none of `SUGGEST_Q0_PLACEMENTS` random
    /// placements of the training objects (stage 3 starts every episode there), and where its
    /// palm is; `None` when no drawn pose qualifies.
    pub q0: Option<(Vec<f32>, [f32; 3])>,
    /// The pose, of those that touch nothing, whose arm covers the least of any image over the
    /// head's start ranges, and that share.
    pub rest: Option<(Vec<f32>, f64)>,
}

/// Looks for `arm.q0` and `arm.rest` values among `poses` random arm poses within the joints'
/// limits (drawn from `seed`), by the criteria [`check_robot`] applies: the person's tool for a
/// new body, which may then refine them by hand.
pub fn suggest_postures(world: &World, poses: usize, seed: u64) -> Suggestion {
    let mut w = world.clone();
    w.place_object(None);
    let p = w.roles().posture.clone();
    let arm_links = {
        let o = oracle(&w);
        let (robot, roles) = (o.robot(), o.roles());
        robot.subtree(robot.joints[roles.arm_first_joint].child)
    };
    let palm_links = w.roles().palm_links.clone();
    let goal = within_reach_sim::math::Vec3::new(
        0.5 * (TABLE_X[0] + TABLE_X[1]),
        0.5 * (TABLE_Y[0] + TABLE_Y[1]),
        TABLE_TOP_Z + 0.15,
    );
    let limits = w.arm_limits();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut free = Vec::new();
    for _ in 0..poses {
        let q: Vec<f32> = limits.iter().map(|&[lo, hi]| rng.random_range(lo..=hi)).collect();
        let out = w.reset_arm(&q);
        if out.blocked || out.touch.any() || out.palm_table {
            continue;
        }
        let d = oracle(&w).palm_centre().distance(goal);
        free.push((d, q));
    }
    free.sort_by(|a, b| a.0.total_cmp(&b.0));
    let lim = w.head_limits();
    let mut q0 = None;
    for (_, q) in free.iter().take(2000) {
        w.reset_arm(q);
        let palm = oracle(&w).palm_centre();
        let Some(h) = oracle(&w).fixation_angles(palm) else {
            continue;
        };
        if h[0] < p.tilt_range[0] || h[0] > p.tilt_range[1] || (1..3).any(|i| h[i] < lim[i][0] || h[i] > lim[i][1]) {
            continue;
        }
        w.set_head(&h);
        let o = oracle(&w);
        let seen = Side::BOTH.map(|s| {
            o.labels(s)
                .iter()
                .filter(|l| matches!(l, PixelLabel::Robot(k) if palm_links.contains(k)))
                .count()
        });
        if seen.iter().all(|&n| n > 0)
            && finger_motion_seen(&mut w).iter().all(|&m| m)
            && penetrated_placements(&w, q, SUGGEST_Q0_PLACEMENTS, 17).is_empty()
        {
            q0 = Some((q.clone(), palm.to_array()));
            break;
        }
    }
    // rest: screened on the top corners of the start ranges (where a folded arm shows first),
    // the best kept ones over all nine views
    let views = [p.start_pan[0], p.start_pan[1]].map(|pan| [p.start_tilt[1], pan, pan]);
    let mut screened: Vec<(usize, usize)> = Vec::new();
    for (k, (_, q)) in free.iter().enumerate().rev().take(3000) {
        w.reset_arm(q);
        let mut n = 0;
        for h in &views {
            w.set_head(h);
            let o = oracle(&w);
            for s in Side::BOTH {
                n += o
                    .labels(s)
                    .iter()
                    .filter(|l| matches!(l, PixelLabel::Robot(i) if arm_links.contains(i)))
                    .count();
            }
        }
        screened.push((n, k));
    }
    screened.sort();
    let mut rest: Option<(Vec<f32>, f64)> = None;
    for &(_, k) in screened.iter().take(60) {
        let q = &free[k].1;
        w.reset_arm(q);
        let (share, _) = rest_coverage(&mut w, &arm_links);
        if rest.as_ref().is_none_or(|r| share < r.1) {
            rest = Some((q.clone(), share));
        }
    }
    Suggestion { q0, rest }
}

/// Checks `world`'s postures and ranges (the arm and head are moved on a copy).
pub fn check_robot(world: &World) -> Vec<Finding> {
    let mut w = world.clone();
    w.place_object(None);
    let p = w.roles().posture.clone();
    let mut out = Vec::new();
    let arm_links = {
        let o = oracle(&w);
        let (robot, roles) = (o.robot(), o.roles());
        robot.subtree(robot.joints[roles.arm_first_joint].child)
    };
    let palm_links = w.roles().palm_links.clone();
    let pan_range = p.start_pan;
    let in_ranges = |h: &[f32; 3], w: &World| {
        let lim = w.head_limits();
        h[0] >= p.tilt_range[0] - 1e-4
            && h[0] <= p.tilt_range[1] + 1e-4
            && (1..3).all(|i| h[i] >= lim[i][0] && h[i] <= lim[i][1])
    };
    let share = |w: &World, what: &dyn Fn(&PixelLabel) -> bool| -> [f64; 2] {
        let o = oracle(w);
        Side::BOTH.map(|s| {
            let labels = o.labels(s);
            labels.iter().filter(|l| what(l)).count() as f64 / labels.len().max(1) as f64
        })
    };

    // q0: no contact, the palm fixatable and seen
    let at_q0 = w.reset_arm(&p.q0);
    if at_q0.blocked {
        out.push(Finding {
            verdict: Verdict::Problem,
            key: "arm.q0",
            message: format!(
                "the arm at q0 {:?} touches the body or the table; every reaching episode starts there",
                p.q0
            ),
        });
    } else {
        let palm = oracle(&w).palm_centre();
        match oracle(&w).fixation_angles(palm) {
            Some(h) if in_ranges(&h, &w) => {
                w.set_head(&h);
                let seen = share(&w, &|l| matches!(l, PixelLabel::Robot(k) if palm_links.contains(k)));
                let motion = finger_motion_seen(&mut w);
                let verdict = if seen.iter().all(|&s| s > 0.0) && motion.iter().all(|&m| m) {
                    Verdict::Ok
                } else {
                    Verdict::Problem
                };
                out.push(Finding {
                    verdict,
                    key: "arm.q0",
                    message: format!(
                        "the palm at q0 is at ({:.2}, {:.2}, {:.2}) m; the head fixates it at tilt {:.2}, pans {:.2} / {:.2} \
                         rad, where it covers {:.1}% / {:.1}% of the left / right image{}",
                        palm.x,
                        palm.y,
                        palm.z,
                        h[0],
                        h[1],
                        h[2],
                        100.0 * seen[0],
                        100.0 * seen[1],
                        if verdict == Verdict::Ok {
                            "; the finger motion is seen in both"
                        } else if seen.contains(&0.0) {
                            ": hidden in one image (stage 2 finds the hand by its finger's motion, which it must see)"
                        } else {
                            ": but the finger motion (arm.finger, arm.finger_motion) changes too few pixels of one image \
                             for stage 2, which finds the hand by it; choose a q0 with the finger toward the cameras \
                             (`--suggest`), or a larger motion"
                        }
                    ),
                });
            }
            Some(h) => out.push(Finding {
                verdict: Verdict::Problem,
                key: "arm.q0",
                message: format!(
                    "the head fixates the palm at q0 only at tilt {:.2}, pans {:.2} / {:.2} rad, outside head.tilt_range \
                     {:?} or the pans' limits: choose a q0 with the hand in front of the head, above the table",
                    h[0], h[1], h[2], p.tilt_range
                ),
            }),
            None => out.push(Finding {
                verdict: Verdict::Problem,
                key: "arm.q0",
                message: "no head angles within the joints' limits fixate the palm at q0: choose a q0 with the hand in \
                          front of the head, above the table"
                    .into(),
            }),
        }
    }

    // q0 against the objects stage 3 places
    if !at_q0.blocked {
        out.push(q0_objects(&w));
    }

    // rest: no contact, out of view over the start ranges
    let at_rest = w.reset_arm(&p.rest);
    if at_rest.blocked {
        out.push(Finding {
            verdict: Verdict::Problem,
            key: "arm.rest",
            message: format!("the arm at rest {:?} touches the body or the table", p.rest),
        });
    } else {
        let worst = rest_coverage(&mut w, &arm_links);
        out.push(Finding {
            verdict: if worst.0 <= REST_PIXELS_WARN {
                Verdict::Ok
            } else {
                Verdict::Warning
            },
            key: "arm.rest",
            message: if worst.0 == 0.0 {
                "the arm at rest is out of both cameras' view over the head's start ranges".into()
            } else {
                format!(
                    "the arm at rest covers up to {:.1}% of an image over the head's start ranges (at tilt {:.2}, pans \
                     {:.2}){}",
                    100.0 * worst.0,
                    worst.1[0],
                    worst.1[1],
                    if worst.0 <= REST_PIXELS_WARN {
                        ""
                    } else {
                        "; stage 1 looks for objects with the arm there, and an arm in view is a false object: fold it \
                         away from the table"
                    }
                )
            },
        });
    }

    // the head's start ranges: the table in view
    let mid = [
        0.5 * (p.start_tilt[0] + p.start_tilt[1]),
        0.5 * (pan_range[0] + pan_range[1]),
        0.5 * (pan_range[0] + pan_range[1]),
    ];
    w.set_head(&mid);
    let table = share(&w, &|l| matches!(l, PixelLabel::Table));
    let t = table[0].min(table[1]);
    out.push(Finding {
        verdict: if t >= TABLE_PIXELS_WARN {
            Verdict::Ok
        } else {
            Verdict::Warning
        },
        key: "head.start_tilt",
        message: format!(
            "in the middle of the start ranges (tilt {:.2}, pans {:.2}) the table fills {:.0}% / {:.0}% of the left / \
             right image{}",
            mid[0],
            mid[1],
            100.0 * table[0],
            100.0 * table[1],
            if t >= TABLE_PIXELS_WARN {
                ""
            } else {
                "; the fixation stages start there and look for objects on the table: aim the ranges at it"
            }
        ),
    });

    // stage 2's arm domain
    let domain = HandEyeConfig::default().domain(&w);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let (mut free, mut seen) = (0usize, 0usize);
    for _ in 0..DOMAIN_POSES {
        let q: Vec<f32> = domain.iter().map(|&[lo, hi]| rng.random_range(lo..=hi)).collect();
        if w.reset_arm(&q).blocked {
            continue;
        }
        free += 1;
        let palm = oracle(&w).palm_centre();
        if let Some(h) = oracle(&w).fixation_angles(palm).filter(|h| in_ranges(h, &w)) {
            w.set_head(&h);
            if finger_motion_seen(&mut w).iter().all(|&m| m) {
                seen += 1;
            }
        }
    }
    let n = DOMAIN_POSES as f64;
    out.push(Finding {
        verdict: if seen as f64 >= 0.2 * n {
            Verdict::Ok
        } else {
            Verdict::Warning
        },
        key: "arm.domain",
        message: format!(
            "of {DOMAIN_POSES} random poses of stage 2's arm domain, {:.0}% touch nothing and {:.0}% put the palm where \
             the head can fixate it within its ranges and then see the finger motion in both images{}",
            100.0 * free as f64 / n,
            100.0 * seen as f64 / n,
            if seen as f64 >= 0.2 * n {
                ""
            } else {
                ": stage 2 learns f_eta from those; centre the domain (arm.q0 or arm.domain) on poses with the hand in \
                 front of the head"
            }
        ),
    });
    out.push(domain_coverage(&w, &domain, &in_ranges));
    out.extend(mesh_surfaces(&w));
    out
}

/// The collision meshes whose surface is open (`EdgeDefects`): fine for the convex hull they
/// collide on, not for `collision.decompose`. None when the robot has no collision mesh.
fn mesh_surfaces(world: &World) -> Option<Finding> {
    use within_reach_sim::shape::Primitive;
    let o = oracle(world);
    let mut meshes = 0;
    let mut open = Vec::new();
    for link in &o.robot().links {
        for s in &link.shapes {
            if let Primitive::Mesh(m) = &s.primitive {
                meshes += 1;
                if !m.defects.closed() {
                    open.push(format!("`{}` ({} open edges)", link.name, m.defects.open));
                }
            }
        }
    }
    (meshes > 0).then(|| Finding {
        verdict: Verdict::Ok,
        key: "collision",
        message: if open.is_empty() {
            format!("the {meshes} collision meshes are closed surfaces: each collides on its convex hull and could be decomposed")
        } else {
            format!(
                "{} of the {meshes} collision meshes {} open: {}; each collides on its convex hull, which needs no \
                 closed surface, but cannot be named in `collision.decompose`",
                open.len(),
                if open.len() == 1 { "is" } else { "are" },
                open.join(", ")
            )
        },
    })
}

/// Where the training objects stand (x, y) in those of `placements` random placements (drawn
/// from `seed`) that the arm at pose `q` penetrates (`World::reset_arm` refuses the pose).
pub fn penetrated_placements(world: &World, q: &[f32], placements: usize, seed: u64) -> Vec<[f32; 2]> {
    let mut w = world.clone();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut hits = Vec::new();
    for _ in 0..placements {
        w.place_random_object(ObjectSet::Seen, &mut rng);
        if w.reset_arm(q).blocked {
            let o = oracle(&w).object().map_or([0.0; 3], |o| o.position);
            hits.push([o[0], o[1]]);
        }
    }
    hits
}

/// How often the arm at q0 penetrates one of the training objects placed at random on the table:
/// there stage 3's arm cannot start at q0 and stops short of it, on the line from the rest
/// posture (`World::drive_arm_to`). The built-in robot's q0 meets none of them.
pub fn q0_objects(world: &World) -> Finding {
    let q0 = world.roles().posture.q0.clone();
    let hits = penetrated_placements(world, &q0, Q0_PLACEMENTS, 13);
    let share = hits.len() as f64 / Q0_PLACEMENTS as f64;
    let range = |i: usize| {
        hits.iter()
            .fold([f32::MAX, f32::MIN], |[lo, hi], h| [lo.min(h[i]), hi.max(h[i])])
    };
    let (x, y) = (range(0), range(1));
    Finding {
        verdict: if share <= Q0_OBJECTS_WARN {
            Verdict::Ok
        } else {
            Verdict::Warning
        },
        key: "arm.q0",
        message: if hits.is_empty() {
            format!("the arm at q0 penetrates none of {Q0_PLACEMENTS} random placements of the training objects")
        } else {
            format!(
                "the arm at q0 penetrates {:.2}% of {Q0_PLACEMENTS} random placements of the training objects (standing \
                 at x {:.2}..{:.2}, y {:.2}..{:.2} m); a reaching episode there starts short of q0, stopped before the \
                 object on the way from the rest posture{}",
                100.0 * share,
                x[0],
                x[1],
                y[0],
                y[1],
                if share <= Q0_OBJECTS_WARN {
                    ""
                } else {
                    ": raise the hand at q0 above the tallest object"
                }
            )
        },
    }
}

/// How much of the table the palm can reach stage 2's domain puts it over: f_eta is learnt
/// there, and stage 3's shaping reward relies on its extrapolation elsewhere. Both sets are
/// `COVERAGE_CELL` cells under a palm at most `COVERAGE_HEIGHT` above the table in a free pose;
/// the domain's poses must also let the head fixate the palm within its ranges.
fn domain_coverage(world: &World, domain: &[[f32; 2]], in_ranges: &dyn Fn(&[f32; 3], &World) -> bool) -> Finding {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let reach = oracle(world).palm_reach_map(COVERAGE_POSES, COVERAGE_HEIGHT, COVERAGE_CELL, &mut rng);
    let mut w = world.clone();
    w.place_object(None);
    let mut covered = vec![false; reach.cells.len()];
    for _ in 0..COVERAGE_POSES {
        let q: Vec<f32> = domain.iter().map(|&[lo, hi]| rng.random_range(lo..=hi)).collect();
        if w.reset_arm(&q).blocked {
            continue;
        }
        let p = oracle(&w).palm_centre();
        if p.z < TABLE_TOP_Z || p.z > TABLE_TOP_Z + COVERAGE_HEIGHT {
            continue;
        }
        let fixated = oracle(&w).fixation_angles(p).is_some_and(|h| in_ranges(&h, &w));
        let (ix, iy) = ((p.x - TABLE_X[0]) / COVERAGE_CELL, (p.y - TABLE_Y[0]) / COVERAGE_CELL);
        if fixated && ix >= 0.0 && iy >= 0.0 && (ix as usize) < reach.nx && (iy as usize) < reach.ny {
            covered[iy as usize * reach.nx + ix as usize] = true;
        }
    }
    let reachable: Vec<usize> = (0..reach.cells.len()).filter(|&k| reach.cells[k]).collect();
    let hit = reachable.iter().filter(|&&k| covered[k]).count();
    let share = hit as f64 / reachable.len().max(1) as f64;
    // where the uncovered reachable cells are, by their mean
    let missed: Vec<(f32, f32)> = reachable
        .iter()
        .filter(|&&k| !covered[k])
        .map(|&k| {
            let (ix, iy) = (k % reach.nx, k / reach.nx);
            (
                TABLE_X[0] + (ix as f32 + 0.5) * COVERAGE_CELL,
                TABLE_Y[0] + (iy as f32 + 0.5) * COVERAGE_CELL,
            )
        })
        .collect();
    let centre = missed.iter().fold((0.0, 0.0), |a, p| {
        (a.0 + p.0 / missed.len() as f32, a.1 + p.1 / missed.len() as f32)
    });
    Finding {
        verdict: if share >= COVERAGE_WARN {
            Verdict::Ok
        } else {
            Verdict::Warning
        },
        key: "arm.domain",
        message: format!(
            "stage 2's domain puts the palm (fixatable, at most {COVERAGE_HEIGHT} m above the table) over {hit} of the \
             {} {:.0} cm cells of the table the palm can reach ({:.0}%){}",
            reachable.len(),
            100.0 * COVERAGE_CELL,
            100.0 * share,
            if missed.is_empty() {
                String::new()
            } else if share >= COVERAGE_WARN {
                format!("; the others are centred on ({:.2}, {:.2}) m", centre.0, centre.1)
            } else {
                format!(
                    "; f_eta is learnt only over those, and stage 3 touches elsewhere on its extrapolation: widen \
                     arm.domain towards the others (centred on ({:.2}, {:.2}) m)",
                    centre.0, centre.1
                )
            }
        ),
    }
}
