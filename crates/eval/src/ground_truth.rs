//! Ground-truth reachability: is there an arm configuration within the joint limits, free of
//! penetrations, whose palm touches an object at a given place?
//!
//! The paper fitted two circular arcs to the robot's known structure. Here the simulator answers
//! from its own kinematics and contact model, the very ones the reaching stage is judged by:
//!
//! 1. a library of collision-free arm configurations sampled uniformly within the limits, binned
//!    by where they put the palm over the table;
//! 2. for a query, the library configurations whose palm is nearest the object are refined by
//!    damped least squares on the palm centre (numerical Jacobian), moving the palm toward the
//!    object's surface in contact-checked steps, with random perturbations to slip past blocked
//!    moves. A configuration where the palm touches the object without penetration is a witness.
//!
//! A search is randomised (its library and its perturbations) and can miss a witness near the
//! border, so the answer is the union of several independent searches (`searches`, default 5):
//! reachable when any of them finds a witness, since a witness is a proof (the palm touches,
//! nothing penetrates, every joint is within its limits). It is still a lower bound;
//! `tests/ground_truth.rs` checks that two independent answers agree on at least 99% of a 2 cm
//! grid and that the union holds every cell its first search reaches. EXPERIMENTS.md, "Fig. 5: how
//! decisive the ground truth is", measured one search against several.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use within_reach_sim::World;
use within_reach_sim::math::Vec3;
use within_reach_sim::oracle::oracle;
use within_reach_sim::scene::{Object, ObjectKind, TABLE_TOP_Z, TABLE_X, TABLE_Y};

/// Settings of the ground-truth search. Defaults are tuned so that two seeds agree on >= 99% of a
/// 2 cm grid (see the tests) in a few seconds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GroundTruthConfig {
    /// Independent searches (each with its own library) whose union is the answer (default 5).
    pub searches: usize,
    /// Arm configurations drawn for each search's library (default 400 000; about 1 s).
    pub library_samples: usize,
    /// Library entries keep configurations whose palm centre is at most this high above the
    /// table top, metres (default 0.30).
    pub max_palm_height: f32,
    /// Library configurations refined per query, nearest palm first (default 12).
    pub candidates: usize,
    /// Only configurations whose palm is within this horizontal distance of the object are
    /// candidates, metres (default 0.20).
    pub candidate_radius: f32,
    /// Refinement steps per candidate (default 40).
    pub refine_steps: usize,
    /// Largest palm displacement asked of one refinement step, metres (default 0.03).
    pub max_palm_step: f32,
}

impl Default for GroundTruthConfig {
    fn default() -> Self {
        GroundTruthConfig {
            searches: 5,
            library_samples: 400_000,
            max_palm_height: 0.30,
            candidates: 32,
            candidate_radius: 0.20,
            refine_steps: 40,
            max_palm_step: 0.03,
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct Entry {
    palm: Vec3,
}

/// Size of the library's bins over the table, metres.
const BIN: f32 = 0.05;
const MARGIN: f32 = 0.25;

/// The ground truth: `searches` independent libraries of collision-free configurations; an
/// object is reachable when the search from any of them finds a witness.
#[derive(Debug, Clone)]
pub struct GroundTruth {
    libraries: Vec<Library>,
}

/// One search's library of collision-free configurations, binned by palm position.
#[derive(Debug, Clone)]
struct Library {
    config: GroundTruthConfig,
    entries: Vec<Entry>,
    /// The entries' arm angles, `arm_dof` per entry, in the entries' order.
    qs: Vec<f32>,
    arm_dof: usize,
    nbx: usize,
    nby: usize,
    bins: Vec<Vec<u32>>,
}

fn bin_of(x: f32, y: f32, nbx: usize, nby: usize) -> Option<(usize, usize)> {
    let bx = ((x - TABLE_X[0] + MARGIN) / BIN).floor();
    let by = ((y - TABLE_Y[0] + MARGIN) / BIN).floor();
    if bx < 0.0 || by < 0.0 || bx as usize >= nbx || by as usize >= nby {
        return None;
    }
    Some((bx as usize, by as usize))
}

impl GroundTruth {
    /// Samples the `searches` libraries for `world`'s robot (no object on the table), in
    /// parallel; each library draws from its own generator, seeded by a draw of `rng`, so the
    /// result does not depend on the thread count. Panics if `config.searches` is 0 (a caller's
    /// mistake: `gt_grid --searches 0` is refused before it gets here).
    pub fn build(world: &World, config: &GroundTruthConfig, rng: &mut impl Rng) -> Self {
        assert!(config.searches >= 1, "a ground truth needs at least one search");
        let seeds: Vec<u64> = (0..config.searches).map(|_| rng.random()).collect();
        let libraries = seeds
            .into_par_iter()
            .map(|seed| Library::build(world, config, &mut ChaCha8Rng::seed_from_u64(seed)))
            .collect();
        GroundTruth { libraries }
    }

    /// Number of library configurations, over all searches.
    pub fn library_size(&self) -> usize {
        self.libraries.iter().map(|l| l.entries.len()).sum()
    }

    /// Independent searches whose union is the answer.
    pub fn searches(&self) -> usize {
        self.libraries.len()
    }

    /// Whether the palm can touch `object` (placed in a copy of `world`): the first witness
    /// configuration the searches find, in order, or `None` if none of them found one.
    pub fn witness(&self, world: &World, object: &Object, rng: &mut impl Rng) -> Option<Vec<f32>> {
        let mut w = world.clone();
        w.place_object(Some(object.clone()));
        self.libraries.iter().find_map(|l| l.witness(&mut w, object, rng))
    }
}

impl Library {
    fn build(world: &World, config: &GroundTruthConfig, rng: &mut impl Rng) -> Self {
        let nbx = ((TABLE_X[1] - TABLE_X[0] + 2.0 * MARGIN) / BIN).ceil() as usize;
        let nby = ((TABLE_Y[1] - TABLE_Y[0] + 2.0 * MARGIN) / BIN).ceil() as usize;
        let mut bins = vec![Vec::new(); nbx * nby];
        let mut entries = Vec::new();
        let mut qs = Vec::new();
        let mut w = world.clone();
        w.place_object(None);
        let limits = w.arm_limits();
        let mut q = vec![0.0f32; limits.len()];
        for _ in 0..config.library_samples {
            for (qi, &[lo, hi]) in q.iter_mut().zip(&limits) {
                *qi = rng.random_range(lo..=hi);
            }
            if w.reset_arm(&q).blocked {
                continue;
            }
            let palm = oracle(&w).palm_centre();
            if palm.z < TABLE_TOP_Z || palm.z > TABLE_TOP_Z + config.max_palm_height {
                continue;
            }
            if let Some((bx, by)) = bin_of(palm.x, palm.y, nbx, nby) {
                bins[by * nbx + bx].push(entries.len() as u32);
                entries.push(Entry { palm });
                qs.extend_from_slice(&q);
            }
        }
        Library {
            config: config.clone(),
            entries,
            qs,
            arm_dof: limits.len(),
            nbx,
            nby,
            bins,
        }
    }

    /// This library's search for a witness touching `object`, already placed in `w` (whose arm
    /// it moves).
    fn witness(&self, w: &mut World, object: &Object, rng: &mut impl Rng) -> Option<Vec<f32>> {
        let cfg = &self.config;
        let centre = Vec3::from_array(object.position);
        // candidates: library palms near the object, nearest first
        let r_bins = (cfg.candidate_radius / BIN).ceil() as isize;
        let (cbx, cby) = bin_of(centre.x, centre.y, self.nbx, self.nby)?;
        let mut cands: Vec<(f32, u32)> = Vec::new();
        for dy in -r_bins..=r_bins {
            for dx in -r_bins..=r_bins {
                let (bx, by) = (cbx as isize + dx, cby as isize + dy);
                if bx < 0 || by < 0 || bx as usize >= self.nbx || by as usize >= self.nby {
                    continue;
                }
                for &e in &self.bins[by as usize * self.nbx + bx as usize] {
                    let p = self.entries[e as usize].palm;
                    let horizontal = ((p.x - centre.x).powi(2) + (p.y - centre.y).powi(2)).sqrt();
                    if horizontal <= cfg.candidate_radius {
                        cands.push((p.distance(centre), e));
                    }
                }
            }
        }
        if cands.is_empty() {
            return None;
        }
        cands.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let shape = object.shape();
        let object_pose = shape.pose_in_link * shape.parry_offset;
        let mut probe = oracle(w).palm_probe();
        let limits = w.arm_limits();
        // the nearest library palms often sit inside the object: those do not count as tries
        let mut tried = 0;
        for &(_, e) in cands.iter().take(cfg.candidates * 20) {
            if tried == cfg.candidates {
                break;
            }
            let n = self.arm_dof;
            let mut q = self.qs[e as usize * n..(e as usize + 1) * n].to_vec();
            let out = w.reset_arm(&q);
            if out.blocked {
                continue;
            }
            tried += 1;
            if out.palm_object {
                return Some(q);
            }
            let mut failures = 0;
            for _ in 0..cfg.refine_steps {
                let (p, jac) = probe.palm_jacobian(&q);
                let target = shape.parry.project_point(&object_pose, p, false).point;
                let mut dp = target - p;
                let d = dp.length();
                if d > cfg.max_palm_step {
                    dp *= cfg.max_palm_step / d;
                }
                let dq = damped_least_squares(&jac, dp, 0.05);
                let scale = if failures == 0 { 1.0 } else { 0.5 };
                let noise = if failures == 0 { 0.0 } else { 0.15 };
                let next: Vec<f32> = (0..n)
                    .map(|i| {
                        let v = q[i] + scale * dq[i] + noise * rng.random_range(-1.0f32..1.0);
                        v.clamp(limits[i][0], limits[i][1])
                    })
                    .collect();
                let out = w.move_arm_to(&next);
                if out.blocked {
                    failures += 1;
                    if failures > 4 {
                        break;
                    }
                    continue;
                }
                failures = 0;
                q = w.arm_angles();
                if out.palm_object {
                    return Some(q);
                }
            }
        }
        None
    }
}

/// `J^T (J J^T + lambda^2 Id)^-1 dp` for a 3 x n Jacobian given as its n columns.
fn damped_least_squares(jac: &[Vec3], dp: Vec3, lambda: f32) -> Vec<f32> {
    let mut a = [[0.0f64; 3]; 3];
    for c in jac {
        let c = [c.x as f64, c.y as f64, c.z as f64];
        for i in 0..3 {
            for j in 0..3 {
                a[i][j] += c[i] * c[j];
            }
        }
    }
    for (i, row) in a.iter_mut().enumerate() {
        row[i] += (lambda * lambda) as f64;
    }
    let b = [dp.x as f64, dp.y as f64, dp.z as f64];
    let y = within_reach_sim::math::solve3(a, b).unwrap_or([0.0; 3]);
    jac.iter()
        .map(|c| (c.x as f64 * y[0] + c.y as f64 * y[1] + c.z as f64 * y[2]) as f32)
        .collect()
}

/// Ground truth over a regular grid of object positions on the table, for one object template.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReachabilityGrid {
    /// Cell width, metres; cell (ix, iy) is centred at
    /// (`TABLE_X[0]` + (ix + 0.5) cell, `TABLE_Y[0]` + (iy + 0.5) cell).
    pub cell: f32,
    pub nx: usize,
    pub ny: usize,
    /// The object placed at each cell centre.
    pub kind: ObjectKind,
    pub size: [f32; 3],
    /// `reachable[iy * nx + ix]`.
    pub reachable: Vec<bool>,
}

impl ReachabilityGrid {
    /// Queries every cell centre (in parallel; each cell draws from its own generator seeded
    /// from `seed` and the cell index, so the result does not depend on the thread count).
    pub fn compute(gt: &GroundTruth, world: &World, kind: ObjectKind, size: [f32; 3], cell: f32, seed: u64) -> Self {
        let nx = ((TABLE_X[1] - TABLE_X[0]) / cell).round() as usize;
        let ny = ((TABLE_Y[1] - TABLE_Y[0]) / cell).round() as usize;
        let reachable = (0..nx * ny)
            .into_par_iter()
            .map(|k| {
                let (ix, iy) = (k % nx, k / nx);
                let (x, y) = Self::centre_of(cell, ix, iy);
                let object = Object::on_table(kind, size, x, y, 0.0);
                let mut rng = ChaCha8Rng::seed_from_u64(seed ^ (k as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
                gt.witness(world, &object, &mut rng).is_some()
            })
            .collect();
        ReachabilityGrid {
            cell,
            nx,
            ny,
            kind,
            size,
            reachable,
        }
    }

    /// For every cell of a `cell`-metre grid, the share of `k` random seen objects (kind, size and
    /// yaw drawn from the cell's own generator, seeded from `seed` and the cell index) standing at
    /// its centre that the ground truth finds reachable: what a predictor that sees only where an
    /// object is, not its size, can learn there (in parallel; independent of the thread count).
    pub fn seen_objects_share(gt: &GroundTruth, world: &World, cell: f32, k: usize, seed: u64) -> Vec<f32> {
        let nx = ((TABLE_X[1] - TABLE_X[0]) / cell).round() as usize;
        let ny = ((TABLE_Y[1] - TABLE_Y[0]) / cell).round() as usize;
        let kinds = within_reach_sim::ObjectSet::Seen.kinds();
        (0..nx * ny)
            .into_par_iter()
            .map(|c| {
                let (x, y) = Self::centre_of(cell, c % nx, c / nx);
                let mut rng = ChaCha8Rng::seed_from_u64(seed ^ (c as u64).wrapping_mul(0xD1B5_4A32_D192_ED03));
                let mut hits = 0usize;
                for _ in 0..k {
                    let kind = kinds[rng.random_range(0..kinds.len())];
                    let size = Object::random_size(kind.shape, &mut rng);
                    let yaw = rng.random_range(-std::f32::consts::PI..std::f32::consts::PI);
                    let object = Object::on_table(kind, size, x, y, yaw);
                    hits += gt.witness(world, &object, &mut rng).is_some() as usize;
                }
                hits as f32 / k.max(1) as f32
            })
            .collect()
    }

    fn centre_of(cell: f32, ix: usize, iy: usize) -> (f32, f32) {
        (
            TABLE_X[0] + (ix as f32 + 0.5) * cell,
            TABLE_Y[0] + (iy as f32 + 0.5) * cell,
        )
    }

    /// The centre of cell (ix, iy).
    pub fn centre(&self, ix: usize, iy: usize) -> (f32, f32) {
        Self::centre_of(self.cell, ix, iy)
    }

    /// The value of the cell containing (x, y), or `None` off the table.
    pub fn at(&self, x: f32, y: f32) -> Option<bool> {
        let ix = ((x - TABLE_X[0]) / self.cell).floor();
        let iy = ((y - TABLE_Y[0]) / self.cell).floor();
        if ix < 0.0 || iy < 0.0 || ix as usize >= self.nx || iy as usize >= self.ny {
            return None;
        }
        Some(self.reachable[iy as usize * self.nx + ix as usize])
    }

    /// Share of reachable cells.
    pub fn fraction(&self) -> f64 {
        self.reachable.iter().filter(|&&r| r).count() as f64 / self.reachable.len() as f64
    }

    /// Share of cells on which two grids agree.
    pub fn agreement(&self, other: &ReachabilityGrid) -> f64 {
        assert_eq!(self.reachable.len(), other.reachable.len(), "grids of the same shape");
        let same = self
            .reachable
            .iter()
            .zip(&other.reachable)
            .filter(|(a, b)| a == b)
            .count();
        same as f64 / self.reachable.len() as f64
    }

    /// A text picture, far row first: `#` reachable, `.` not.
    pub fn ascii(&self) -> String {
        let mut s = String::new();
        for iy in (0..self.ny).rev() {
            for ix in 0..self.nx {
                s.push(if self.reachable[iy * self.nx + ix] { '#' } else { '.' });
            }
            s.push('\n');
        }
        s
    }
}
