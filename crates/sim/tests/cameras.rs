//! Cameras: the oracle's fixation angles, projection against rendered pixels, determinism, and
//! the renderer's analytic ray casts against parry's.
mod common;

use common::*;
use rand::Rng;
use within_reach_sim::math::{Pose, Rot3, Vec3};
use within_reach_sim::oracle::{Label, oracle};
use within_reach_sim::scene::{Object, TABLE_X, TABLE_Y};
use within_reach_sim::shape::Primitive;
use within_reach_sim::{GreyImage, ObjectSet, Side};

#[test]
fn fixation_angles_put_a_point_at_the_centre_of_both_images() {
    let mut w = world();
    let mut r = rng(11);
    let (cx, cy) = (
        w.config().image_width as f32 / 2.0,
        w.config().image_height as f32 / 2.0,
    );
    let mut solved = 0;
    for _ in 0..200 {
        let p = Vec3::new(
            r.random_range(TABLE_X[0]..TABLE_X[1]),
            r.random_range(TABLE_Y[0]..TABLE_Y[1]),
            r.random_range(0.0..0.15),
        );
        // from a random head pose
        let lim = w.head_limits();
        w.set_head(&std::array::from_fn(|i| r.random_range(lim[i][0]..lim[i][1])));
        let Some(angles) = oracle(&w).fixation_angles(p) else {
            continue;
        };
        w.set_head(&angles);
        assert_eq!(w.head_angles(), angles, "the fixation angles are within the limits");
        for side in Side::BOTH {
            let [u, v] = oracle(&w).project(side, p).expect("a fixated point is in front");
            assert!((u - cx).abs() < 0.05 && (v - cy).abs() < 0.05, "{side:?}: ({u}, {v})");
        }
        solved += 1;
    }
    // every point of the table can be fixated with these head limits
    assert_eq!(solved, 200);
}

#[test]
fn rendered_object_pixels_lie_where_the_oracle_projects_it() {
    let mut w = world();
    let mut r = rng(12);
    for trial in 0..30 {
        w.place_random_object(ObjectSet::Seen, &mut r);
        let o = oracle(&w);
        let c = o.object_centre().expect("placed");
        let mut angles = o.fixation_angles(c).expect("table points can be fixated");
        // not always centred: offset the gaze so that the object lands elsewhere in the image
        if trial % 2 == 1 {
            angles[0] += r.random_range(-0.1..0.1);
            angles[1] += r.random_range(-0.15..0.15);
            angles[2] += r.random_range(-0.15..0.15);
        }
        w.set_head(&angles);
        let (mut with, mut with_r) = (GreyImage::default(), GreyImage::default());
        w.render_stereo(&mut with, &mut with_r);
        let mut empty = w.clone();
        empty.place_object(None);
        let (mut without, mut without_r) = (GreyImage::default(), GreyImage::default());
        empty.render_stereo(&mut without, &mut without_r);
        for (side, img, bare) in [(Side::Left, &with, &without), (Side::Right, &with_r, &without_r)] {
            let labels = oracle(&w).labels(side);
            let Some([u, v]) = oracle(&w).project(side, c) else {
                continue;
            };
            if u < 2.0 || v < 2.0 || u > img.width as f32 - 2.0 || v > img.height as f32 - 2.0 {
                continue;
            }
            // the pixel under the projected centre shows the object (unless the arm hides it)
            let centre_label = labels[v as usize * img.width + u as usize];
            assert!(
                matches!(centre_label, Label::Object | Label::Robot(_)),
                "{side:?} centre pixel is {centre_label:?}"
            );
            // pixels that change when the object is removed are object pixels, and their
            // centroid is near the projection of the object's centre
            let (mut n, mut su, mut sv) = (0usize, 0.0f32, 0.0f32);
            for j in 0..img.height {
                for i in 0..img.width {
                    let k = j * img.width + i;
                    if img.pixels[k] != bare.pixels[k] {
                        assert_eq!(
                            labels[k],
                            Label::Object,
                            "pixel ({i}, {j}) changed but is not the object"
                        );
                        n += 1;
                        su += i as f32 + 0.5;
                        sv += j as f32 + 0.5;
                    }
                }
            }
            assert!(n >= 4, "the object covers {n} pixels");
            let (mu, mv) = (su / n as f32, sv / n as f32);
            // a 3-D centre does not project to the 2-D centroid exactly: allow a fraction of the size
            let tol = 0.35 * (n as f32).sqrt() + 0.5;
            assert!(
                (mu - u).abs() < tol && (mv - v).abs() < tol,
                "{side:?}: centroid ({mu}, {mv}) vs projection ({u}, {v}), {n} px"
            );
        }
    }
}

#[test]
fn the_same_seed_gives_identical_images() {
    let render = |seed: u64| {
        let mut w = world();
        let mut r = rng(seed);
        w.place_random_object(ObjectSet::Seen, &mut r);
        free_arm(&mut w, &mut r);
        let lim = w.head_limits();
        w.set_head(&std::array::from_fn(|i| r.random_range(lim[i][0]..lim[i][1])));
        let (mut a, mut b) = (GreyImage::default(), GreyImage::default());
        w.render_stereo(&mut a, &mut b);
        (a, b)
    };
    assert_eq!(render(5), render(5));
    assert_ne!(render(5), render(6));
    // and one thread or two give the same pixels
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("pool");
    assert_eq!(pool.install(|| render(5)), render(5));
}

#[test]
fn colour_cameras_give_the_same_grey_and_the_colour_it_is_the_luma_of() {
    let mut r = rng(21);
    let mut coloured = 0;
    for _ in 0..20 {
        let mut w = world();
        w.place_random_object(ObjectSet::Unseen, &mut r);
        free_arm(&mut w, &mut r);
        let lim = w.head_limits();
        w.set_head(&std::array::from_fn(|i| r.random_range(lim[i][0]..lim[i][1])));
        let (mut g, mut c) = (GreyImage::default(), GreyImage::default());
        w.render_camera(Side::Left, &mut g);
        assert!(g.rgb.is_empty() && !g.has_colour(), "grey cameras carry no colour");
        w.set_colour_cameras(true);
        w.render_camera(Side::Left, &mut c);
        assert!(c.has_colour());
        assert_eq!(c.pixels, g.pixels, "the grey is the same to the bit");
        let mut rgb = within_reach_sim::RgbImage::default();
        w.render_camera_rgb(Side::Left, &mut rgb);
        assert_eq!(c.rgb, rgb.pixels, "the colour is the colour camera's");
        for (k, &grey) in c.pixels.iter().enumerate() {
            let p = &c.rgb[3 * k..3 * k + 3];
            let luma = 0.299 * p[0] as f32 + 0.587 * p[1] as f32 + 0.114 * p[2] as f32;
            assert!((luma - grey as f32).abs() <= 1.0, "pixel {k}: luma {luma}, grey {grey}");
            coloured += usize::from(p[0] != p[1] || p[1] != p[2]);
        }
        // back to grey: the colour is dropped
        w.set_colour_cameras(false);
        w.render_camera(Side::Left, &mut c);
        assert!(!c.has_colour());
    }
    assert!(coloured > 1000, "the scene has colour: {coloured} coloured pixels");
}

#[test]
fn analytic_ray_casts_agree_with_parry() {
    use parry3d::query::Ray;
    let mut r = rng(13);
    let mut hits = 0;
    for _ in 0..4000 {
        let prim = match r.random_range(0..4) {
            0 => Primitive::Cuboid {
                half: Vec3::new(
                    r.random_range(0.02..0.3),
                    r.random_range(0.02..0.3),
                    r.random_range(0.02..0.3),
                ),
            },
            1 => Primitive::Sphere {
                radius: r.random_range(0.02..0.3),
            },
            2 => Primitive::Capsule {
                half_length: r.random_range(0.01..0.3),
                radius: r.random_range(0.02..0.2),
            },
            _ => Primitive::Cylinder {
                half_length: r.random_range(0.01..0.3),
                radius: r.random_range(0.02..0.2),
            },
        };
        let pose = Pose::from_parts(
            Vec3::new(
                r.random_range(-0.5..0.5),
                r.random_range(-0.5..0.5),
                r.random_range(-0.5..0.5),
            ),
            Rot3::from_euler(
                parry3d::glamx::EulerRot::ZYX,
                r.random_range(-3.0..3.0),
                r.random_range(-1.5..1.5),
                r.random_range(-3.0..3.0),
            ),
        );
        // an origin outside the shape, a direction toward its neighbourhood
        let origin = Vec3::new(r.random_range(-2.0..2.0), r.random_range(-2.0..2.0), 1.2);
        let aim = pose.translation
            + Vec3::new(
                r.random_range(-0.3..0.3),
                r.random_range(-0.3..0.3),
                r.random_range(-0.3..0.3),
            );
        let dir = (aim - origin).normalize();
        let (shape, offset) = prim.to_parry();
        let parry_pose = pose * offset;
        if shape.contains_point(&parry_pose, origin) {
            continue;
        }
        let local_o = pose.inverse_transform_point(origin);
        let local_d = pose.rotation.inverse() * dir;
        let ours = prim.ray_local(local_o, local_d);
        let theirs = shape.cast_ray_and_get_normal(&parry_pose, &Ray::new(origin, dir), 100.0, true);
        // exact reference: march along the ray with parry's (analytic) point containment
        let inside = |t: f32| shape.contains_point(&parry_pose, origin + dir * t);
        let first_inside = (1..=2500).map(|k| k as f32 * 2e-3).find(|&t| inside(t));
        match ours {
            Some((t, n)) => {
                hits += 1;
                let n_world = pose.rotation * n;
                assert!((n_world.length() - 1.0).abs() < 1e-3, "{prim:?}: normal not unit");
                // just before the hit: outside; everything before it: outside
                assert!(!inside(t - 1e-3), "{prim:?}: inside before the hit at {t}");
                if let Some(f) = first_inside {
                    assert!(f >= t - 2e-3, "{prim:?}: the ray enters at {f} before the hit at {t}");
                }
                // just after a non-grazing hit: inside, and the normal faces the ray
                // (or, at an edge, it leaves again at once: then it stays within a hair of the shape)
                if n_world.dot(dir) < -0.05 {
                    let after = origin + dir * (t + 1e-3);
                    let d = shape.distance_to_point(&parry_pose, after, true);
                    assert!(
                        inside(t + 1e-3) || d < 1.5e-3,
                        "{prim:?}: not inside after the hit at {t} (distance {d})"
                    );
                }
                assert!(n_world.dot(dir) <= 1e-3, "{prim:?}: the normal faces away from the ray");
                // parry's cast agrees where it is exact (boxes, spheres, capsules)
                if !matches!(prim, Primitive::Cylinder { .. }) {
                    let h = theirs.expect("parry finds the hit too");
                    assert!(
                        (t - h.time_of_impact).abs() < 1e-3,
                        "{prim:?}: t {t} vs {}",
                        h.time_of_impact
                    );
                    assert!(
                        n_world.dot(h.normal) > 0.99,
                        "{prim:?}: normal {n_world:?} vs {:?}",
                        h.normal
                    );
                }
            }
            None => {
                // a miss: marching finds no inside point, except for a grazing chord
                if let Some(f) = first_inside {
                    let d = shape.distance_to_point(&parry_pose, origin + dir * f, true);
                    let depth = -shape
                        .project_point(&parry_pose, origin + dir * f, false)
                        .point
                        .distance(origin + dir * f);
                    assert!(d <= 0.0 && depth > -2e-3, "{prim:?}: missed a ray that enters at {f}");
                }
            }
        }
    }
    assert!(hits > 1000, "only {hits} hits");
}

#[test]
fn the_object_sets_are_disjoint_and_cover_every_kind() {
    let seen = ObjectSet::Seen.kinds();
    let unseen = ObjectSet::Unseen.kinds();
    assert!(!unseen.is_empty() && seen.len() > unseen.len());
    assert!(seen.iter().all(|k| !unseen.contains(k)));
    assert_eq!(seen.len() + unseen.len(), 3 * 8);
    // random objects of a set are of that set, on the table, resting on it
    let mut r = rng(14);
    for _ in 0..500 {
        let o = Object::random(ObjectSet::Unseen, &mut r);
        assert!(unseen.contains(&o.kind));
        assert!(o.position[0] > TABLE_X[0] && o.position[0] < TABLE_X[1]);
        assert!(o.position[1] > TABLE_Y[0] && o.position[1] < TABLE_Y[1]);
        assert!((o.position[2] - o.size[2]).abs() < 1e-6);
    }
}
