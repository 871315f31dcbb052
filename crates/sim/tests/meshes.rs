//! Meshes: a box written as STL, OBJ and COLLADA gives the contacts and the images of the
//! primitive box it replaces; mesh paths resolve (`package://`, relative) with their `scale`; a
//! bad mesh is an error naming the file and the link; a robot folder's copy keeps its meshes.
mod common;

use rand::{Rng, SeedableRng};
use within_reach_sim::body::RobotFiles;
use within_reach_sim::oracle::oracle;
use within_reach_sim::{GreyImage, SimConfig, World};

const URDF: &str = within_reach_sim::assets::URDF;
const ROLES: &str = within_reach_sim::assets::ROLES;
/// The hand's collision box in the built-in URDF.
const HAND_BOX: &str = r#"<collision><origin xyz="0 0.055 0.0" rpy="0 0 0"/><geometry><box size="0.075 0.09 0.026"/></geometry></collision>"#;
/// The hand's visual box in the built-in URDF.
const HAND_VISUAL: &str = r#"<visual><origin xyz="0 0.055 0.0" rpy="0 0 0"/><geometry><box size="0.075 0.09 0.026"/></geometry><material name="skin"/></visual>"#;
const HALF: [f32; 3] = [0.0375, 0.045, 0.013];

/// The 8 corners and 12 outward-facing triangles of a box of half extents `h` (times `k`).
fn box_mesh(h: [f32; 3], k: f32) -> (Vec<[f32; 3]>, Vec<[usize; 3]>) {
    let v: Vec<[f32; 3]> = (0..8)
        .map(|i| {
            let s = |b: usize| if i & b != 0 { 1.0 } else { -1.0 };
            [s(1) * h[0] * k, s(2) * h[1] * k, s(4) * h[2] * k]
        })
        .collect();
    // faces as quads of corner indices, counter-clockwise seen from outside
    let quads = [
        [0, 2, 6, 4], // -x
        [1, 5, 7, 3], // +x
        [0, 4, 5, 1], // -y
        [2, 3, 7, 6], // +y
        [0, 1, 3, 2], // -z
        [4, 6, 7, 5], // +z
    ];
    let t = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    (v, t)
}

fn stl(v: &[[f32; 3]], t: &[[usize; 3]]) -> String {
    let mut s = String::from("solid box\n");
    for f in t {
        s += "facet normal 0 0 0\nouter loop\n";
        for &i in f {
            s += &format!("vertex {} {} {}\n", v[i][0], v[i][1], v[i][2]);
        }
        s += "endloop\nendfacet\n";
    }
    s + "endsolid box\n"
}

fn obj(v: &[[f32; 3]], t: &[[usize; 3]]) -> String {
    let mut s = String::new();
    for p in v {
        s += &format!("v {} {} {}\n", p[0], p[1], p[2]);
    }
    for f in t {
        s += &format!("f {} {} {}\n", f[0] + 1, f[1] + 1, f[2] + 1);
    }
    s
}

fn dae(v: &[[f32; 3]], t: &[[usize; 3]]) -> String {
    let pos: Vec<String> = v.iter().map(|p| format!("{} {} {}", p[0], p[1], p[2])).collect();
    let idx: Vec<String> = t.iter().map(|f| format!("{} {} {}", f[0], f[1], f[2])).collect();
    format!(
        r##"<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit meter="1" name="meter"/><up_axis>Z_UP</up_axis></asset>
  <library_geometries>
    <geometry id="box" name="box"><mesh>
      <source id="box-pos"><float_array id="box-pos-array" count="{n}">{pos}</float_array>
        <technique_common><accessor source="#box-pos-array" count="{nv}" stride="3">
          <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
        </accessor></technique_common></source>
      <vertices id="box-vtx"><input semantic="POSITION" source="#box-pos"/></vertices>
      <triangles count="{nt}"><input semantic="VERTEX" source="#box-vtx" offset="0"/><p>{idx}</p></triangles>
    </mesh></geometry>
  </library_geometries>
  <library_visual_scenes><visual_scene id="scene">
    <node id="box-node"><instance_geometry url="#box"/></node>
  </visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#scene"/></scene>
</COLLADA>
"##,
        n = v.len() * 3,
        nv = v.len(),
        nt = t.len(),
        pos = pos.join(" "),
        idx = idx.join(" ")
    )
}

/// A robot folder in `dir` whose hand collides and is drawn as the mesh `filename` (holding
/// `contents`, at `rel` under the folder), with `extra` attributes on the mesh element.
fn mesh_robot(dir: &std::path::Path, filename: &str, rel: &str, contents: &str, extra: &str) -> std::path::PathBuf {
    let geometry = format!(r#"<geometry><mesh filename="{filename}"{extra}/></geometry>"#);
    let collision = format!(r#"<collision><origin xyz="0 0.055 0.0" rpy="0 0 0"/>{geometry}</collision>"#);
    let visual =
        format!(r#"<visual><origin xyz="0 0.055 0.0" rpy="0 0 0"/>{geometry}<material name="skin"/></visual>"#);
    hand_robot(dir, rel, contents, &visual, &collision)
}

/// A robot folder in `dir` whose hand's visual and collision elements are `visual` and
/// `collision`, with the file `contents` at `rel` under the folder.
fn hand_robot(dir: &std::path::Path, rel: &str, contents: &str, visual: &str, collision: &str) -> std::path::PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let path = dir.join(rel);
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(&path, contents).unwrap();
    assert!(URDF.contains(HAND_BOX) && URDF.contains(HAND_VISUAL));
    std::fs::write(
        dir.join("robot.urdf"),
        URDF.replace(HAND_BOX, collision).replace(HAND_VISUAL, visual),
    )
    .unwrap();
    std::fs::write(dir.join("roles.toml"), ROLES).unwrap();
    dir.to_path_buf()
}

fn world_of(dir: &std::path::Path) -> World {
    World::from_robot(
        RobotFiles::load(dir, None).expect("the folder reads"),
        SimConfig::default(),
    )
    .expect("it builds")
}

/// Both camera images with the head fixating the palm at arm pose `q`.
fn images(w: &mut World, q: &[f32]) -> (GreyImage, GreyImage) {
    w.reset_arm(q);
    let palm = oracle(w).palm_centre();
    let head = oracle(w).fixation_angles(palm).expect("the palm can be fixated");
    w.set_head(&head);
    let (mut l, mut r) = (GreyImage::default(), GreyImage::default());
    w.render_stereo(&mut l, &mut r);
    (l, r)
}

/// Pixels whose grey differs by more than 8 levels.
fn differing(a: &GreyImage, b: &GreyImage) -> usize {
    a.pixels
        .iter()
        .zip(&b.pixels)
        .filter(|(x, y)| x.abs_diff(**y) > 8)
        .count()
}

#[test]
fn a_box_as_stl_obj_or_collada_collides_and_looks_like_the_primitive_box() {
    let tmp = tempfile::tempdir().unwrap();
    let (v, t) = box_mesh(HALF, 1.0);
    let (vmm, _) = box_mesh(HALF, 1000.0);
    let folders = [
        (
            "stl",
            mesh_robot(
                &tmp.path().join("stl"),
                "meshes/hand.stl",
                "meshes/hand.stl",
                &stl(&v, &t),
                "",
            ),
        ),
        (
            "obj",
            mesh_robot(&tmp.path().join("obj"), "hand.obj", "hand.obj", &obj(&v, &t), ""),
        ),
        (
            "dae",
            mesh_robot(
                &tmp.path().join("dae"),
                "meshes/hand.dae",
                "meshes/hand.dae",
                &dae(&v, &t),
                "",
            ),
        ),
        // millimetres with the URDF's scale, found as a ROS package among the folder's children
        (
            "package, scale",
            mesh_robot(
                &tmp.path().join("pkg-robot"),
                "package://hand_description/meshes/hand.stl",
                "hand_description/meshes/hand.stl",
                &stl(&vmm, &t),
                r#" scale="0.001 0.001 0.001""#,
            ),
        ),
    ];
    let mut reference = World::default_robot(SimConfig::default()).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let limits = reference.arm_limits();
    let poses: Vec<[f32; 7]> = (0..300)
        .map(|_| std::array::from_fn(|i| rng.random_range(limits[i][0]..=limits[i][1])))
        .collect();
    let q0 = reference.roles().posture.q0.clone();
    let (rl, rr) = images(&mut reference, &q0);
    for (name, dir) in &folders {
        let mut w = world_of(dir);
        let (l, r) = images(&mut w, &q0);
        let px = l.pixels.len();
        let (dl, dr) = (differing(&rl, &l), differing(&rr, &r));
        assert!(
            dl <= px / 200 && dr <= px / 200,
            "{name}: {dl} / {dr} of {px} pixels differ"
        );
        let mut agree = 0;
        for q in &poses {
            let (a, b) = (reference.reset_arm(q), w.reset_arm(q));
            if a.blocked == b.blocked && a.touch == b.touch && a.palm_table == b.palm_table {
                agree += 1;
            }
        }
        assert!(agree >= 297, "{name}: {agree} of 300 arm poses have the same contacts");
    }
    // the folder's copy keeps its mesh where the URDF finds it
    let copy = tmp.path().join("copy");
    let files = RobotFiles::load(&folders[3].1, None).unwrap();
    files.save(&copy).unwrap();
    assert!(copy.join("hand_description/meshes/hand.stl").is_file());
    let back = RobotFiles::load(&copy, None).unwrap();
    assert_eq!(back.difference(&files), None);
    World::from_robot(back, SimConfig::default()).expect("the copy builds");
    let mut changed = files.clone();
    changed.meshes.values_mut().next().unwrap().bytes.push(b'\n');
    assert!(files.difference(&changed).unwrap().contains("other contents"));
}

/// Pixels of an RGB image that are clearly blue.
fn blue(img: &within_reach_sim::RgbImage) -> usize {
    img.pixels
        .chunks(3)
        .filter(|p| p[2] as u32 > 2 * (p[0] as u32 + p[1] as u32) + 20)
        .count()
}

#[test]
fn the_cameras_draw_the_visual_mesh_in_its_colour_and_contacts_use_the_collision_shape() {
    let tmp = tempfile::tempdir().unwrap();
    let (v, t) = box_mesh(HALF, 1.0);
    // drawn: a blue box 1.5 times the hand's, as OBJ; colliding: the hand's primitive box
    let visual = r#"<visual><origin xyz="0 0.055 0.0" rpy="0 0 0"/><geometry><mesh filename="meshes/big_hand.obj" scale="1.5 1.5 1.5"/></geometry><material name="blue_probe"><color rgba="0.05 0.1 0.95 1"/></material></visual>"#;
    let dir = hand_robot(
        &tmp.path().join("visual"),
        "meshes/big_hand.obj",
        &obj(&v, &t),
        visual,
        HAND_BOX,
    );
    let mut w = world_of(&dir);
    let mut reference = World::default_robot(SimConfig::default()).unwrap();
    let q0 = reference.roles().posture.q0.clone();
    let (rl, rr) = images(&mut reference, &q0);
    let (l, r) = images(&mut w, &q0);
    let px = l.pixels.len();
    let (dl, dr) = (differing(&rl, &l), differing(&rr, &r));
    assert!(
        dl > px / 400 && dr > px / 400,
        "the larger visual box changes the images: {dl} / {dr} of {px}"
    );
    let mut rgb = within_reach_sim::RgbImage::default();
    let mut ref_rgb = within_reach_sim::RgbImage::default();
    for side in [within_reach_sim::Side::Left, within_reach_sim::Side::Right] {
        w.render_camera_rgb(side, &mut rgb);
        reference.render_camera_rgb(side, &mut ref_rgb);
        assert!(blue(&rgb) > px / 200, "{side:?}: {} blue pixels of {px}", blue(&rgb));
        assert_eq!(blue(&ref_rgb), 0, "{side:?}: the built-in robot has no blue");
    }
    // contacts are the collision box's: exactly the built-in robot's
    common::assert_same_contacts(&mut reference, &mut w, 200, 9, |_, _, _, _| {});
    // a flat visual mesh is drawn; a flat collision mesh is refused
    let flat: Vec<[f32; 3]> = v.iter().map(|p| [p[0], p[1], 0.0]).collect();
    let flat_visual = r#"<visual><geometry><mesh filename="flat.stl"/></geometry></visual>"#;
    let dir = hand_robot(
        &tmp.path().join("flat"),
        "flat.stl",
        &stl(&flat, &t),
        flat_visual,
        HAND_BOX,
    );
    world_of(&dir);
    // the same flat file drawn and colliding: the visual use does not let the collision through
    let flat_collision = r#"<collision><geometry><mesh filename="flat.stl"/></geometry></collision>"#;
    let dir = hand_robot(
        &tmp.path().join("flat-both"),
        "flat.stl",
        &stl(&flat, &t),
        flat_visual,
        flat_collision,
    );
    let e = RobotFiles::load(&dir, None)
        .and_then(|f| World::from_robot(f, SimConfig::default()))
        .expect_err("a flat collision mesh")
        .to_string();
    assert!(e.contains("flat or degenerate"), "{e}");
}

#[test]
fn a_bad_mesh_is_an_error_naming_the_file_and_the_link() {
    let tmp = tempfile::tempdir().unwrap();
    let (v, t) = box_mesh(HALF, 1.0);
    let good = stl(&v, &t);
    let flat: Vec<[f32; 3]> = v.iter().map(|p| [p[0], p[1], 0.0]).collect();
    let cases: Vec<(&str, String, &str, Vec<&str>)> = vec![
        (
            "truncated.stl",
            good[..good.len() / 2].to_string(),
            "",
            vec!["truncated.stl", "hand"],
        ),
        (
            "empty.obj",
            "# nothing\n".into(),
            "",
            vec!["empty.obj", "hand", "no triangles"],
        ),
        (
            "huge.stl",
            good.clone(),
            r#" scale="1000 1000 1000""#,
            vec!["huge.stl", "hand", "absurd size"],
        ),
        (
            "flat.stl",
            stl(&flat, &t),
            "",
            vec!["flat.stl", "hand", "flat or degenerate"],
        ),
        (
            "shape.ply",
            good.clone(),
            "",
            vec!["shape.ply", "hand", "not a mesh format"],
        ),
        (
            "negative.stl",
            good.clone(),
            r#" scale="-1 1 1""#,
            vec!["negative.stl", "hand", "scale"],
        ),
    ];
    for (file, contents, extra, needles) in cases {
        let dir = mesh_robot(&tmp.path().join(file), file, file, &contents, extra);
        let e = match RobotFiles::load(&dir, None).and_then(|f| World::from_robot(f, SimConfig::default())) {
            Ok(_) => panic!("{file}: must be refused"),
            Err(e) => e.to_string(),
        };
        for n in needles {
            assert!(e.contains(n), "{file}: `{n}` missing from: {e}");
        }
    }
    // a file that is not there, and a package nobody has
    for filename in ["meshes/missing.stl", "package://nobody/meshes/hand.stl"] {
        let dir = tmp.path().join("missing");
        mesh_robot(&dir, filename, "unused.stl", &good, "");
        let e = RobotFiles::load(&dir, None).expect_err(filename).to_string();
        assert!(e.contains(filename) && e.contains("hand"), "{e}");
    }
    // meshes need the URDF's folder: from text alone they are refused, naming the mesh
    let dir = mesh_robot(&tmp.path().join("text"), "hand.stl", "hand.stl", &good, "");
    let text = std::fs::read_to_string(dir.join("robot.urdf")).unwrap();
    let e = within_reach_sim::Robot::from_urdf_str(&text, "robot.urdf")
        .unwrap_err()
        .to_string();
    assert!(e.contains("hand.stl") && e.contains("--robot FOLDER"), "{e}");
}

/// A U of three boxes (a bar and two prongs along +y), as OBJ text: its hull closes the gap
/// between the prongs, around the point (0, 0.06, 0).
fn u_mesh() -> String {
    let boxes = [
        ([-0.04, 0.0, -0.013], [0.04, 0.02, 0.013]),
        ([-0.04, 0.02, -0.013], [-0.025, 0.09, 0.013]),
        ([0.025, 0.02, -0.013], [0.04, 0.09, 0.013]),
    ];
    let (mut v, mut t) = (Vec::new(), Vec::new());
    for (lo, hi) in boxes {
        let (bv, bt) = box_mesh([0.5; 3], 1.0);
        let base = v.len();
        v.extend(
            bv.iter()
                .map(|p| std::array::from_fn(|i| if p[i] < 0.0 { lo[i] } else { hi[i] })),
        );
        t.extend(bt.iter().map(|f| f.map(|i| i + base)));
    }
    obj(&v, &t)
}

#[test]
fn collision_decompose_opens_what_the_convex_hull_closes() {
    let tmp = tempfile::tempdir().unwrap();
    let collision = r#"<collision><geometry><mesh filename="u.obj"/></geometry></collision>"#;
    let notch = within_reach_sim::math::Vec3::new(0.0, 0.06, 0.0);
    let distance = |roles_extra: &str, name: &str| {
        let dir = hand_robot(&tmp.path().join(name), "u.obj", &u_mesh(), HAND_VISUAL, collision);
        let roles = ROLES.replace(
            "ignore = [[\"upper_arm\", \"arm_mount\"]]",
            &format!("ignore = [[\"upper_arm\", \"arm_mount\"]]\n{roles_extra}"),
        );
        std::fs::write(dir.join("roles.toml"), roles).unwrap();
        let w = world_of(&dir);
        let o = oracle(&w);
        let hand = o.robot().links.iter().find(|l| l.name == "hand").unwrap();
        let s = &hand.shapes[0];
        let pose = s.pose_in_link * s.parry_offset;
        // the contact query the arm's steps make answers for the compound too
        let probe = parry3d::shape::Cuboid::new(within_reach_sim::math::Vec3::splat(0.004));
        let at_notch = within_reach_sim::math::Pose::from_translation(notch);
        let c = parry3d::query::contact(&pose, &*s.parry, &at_notch, &probe, 0.0).expect("a supported query");
        assert_eq!(
            c.is_some(),
            name == "hull",
            "{name}: a box in the notch touches only the hull"
        );
        s.parry.distance_to_point(&pose, notch, true)
    };
    let hull = distance("", "hull");
    let parts = distance("decompose = [\"hand\"]", "parts");
    assert!(hull < 1e-6, "the hull holds the notch: {hull}");
    assert!(parts > 0.01, "the decomposition leaves the notch open: {parts}");
    // only a link with a collision mesh can be decomposed
    let dir = hand_robot(&tmp.path().join("bad"), "u.obj", &u_mesh(), HAND_VISUAL, collision);
    let roles = ROLES.replace(
        "ignore = [[\"upper_arm\", \"arm_mount\"]]",
        "ignore = [[\"upper_arm\", \"arm_mount\"]]\ndecompose = [\"palm\"]",
    );
    std::fs::write(dir.join("roles.toml"), roles).unwrap();
    let e = RobotFiles::load(&dir, None)
        .and_then(|f| World::from_robot(f, SimConfig::default()))
        .expect_err("refused")
        .to_string();
    assert!(
        e.contains("collision.decompose[0]") && e.contains("palm") && e.contains("no collision mesh"),
        "{e}"
    );
}

#[test]
fn an_open_mesh_collides_on_its_hull_and_only_a_closed_one_is_decomposed() {
    let tmp = tempfile::tempdir().unwrap();
    let (v, t) = box_mesh(HALF, 1.0);
    // the box without its +z face (4 rim edges), and the box with one face twice (3 edges of
    // three triangles): real meshes have such defects, the Panda's among them
    let open: Vec<[usize; 3]> = t[..10].to_vec();
    let mut doubled = t.clone();
    doubled.push(t[0]);
    let cases = [
        ("closed.stl", stl(&v, &t), None),
        (
            "open.stl",
            stl(&v, &open),
            Some("(4 edges of an odd number of triangles"),
        ),
        (
            "doubled.obj",
            obj(&v, &doubled),
            Some("(3 edges of an odd number of triangles"),
        ),
    ];
    // the hull of each is the box's: the same distances from random points
    let mut rng = rand::rngs::StdRng::seed_from_u64(23);
    let points: Vec<within_reach_sim::math::Vec3> = (0..200)
        .map(|_| {
            within_reach_sim::math::Vec3::from_array(std::array::from_fn(|i| rng.random_range(-2.0..2.0) * HALF[i]))
        })
        .collect();
    let hand_distances = |w: &World| {
        let o = oracle(w);
        let hand = o.robot().links.iter().find(|l| l.name == "hand").unwrap();
        let s = &hand.shapes[0];
        let pose = s.pose_in_link * s.parry_offset;
        let centre = within_reach_sim::math::Vec3::new(0.0, 0.055, 0.0);
        points
            .iter()
            .map(|&p| s.parry.distance_to_point(&pose, centre + p, true))
            .collect::<Vec<f32>>()
    };
    let reference = hand_distances(&world_of(&mesh_robot(
        &tmp.path().join("ref"),
        "closed.stl",
        "closed.stl",
        &stl(&v, &t),
        "",
    )));
    for (file, contents, refused) in cases {
        let dir = mesh_robot(&tmp.path().join(file), file, file, &contents, "");
        let d = hand_distances(&world_of(&dir));
        for (a, b) in d.iter().zip(&reference) {
            assert!(
                (a - b).abs() < 1e-5,
                "{file}: the hull differs from the box's: {a} against {b}"
            );
        }
        // decomposed, the closed box collides; an open or doubled one is refused, naming the
        // file, the link and the defect
        let roles = ROLES.replace(
            "ignore = [[\"upper_arm\", \"arm_mount\"]]",
            "ignore = [[\"upper_arm\", \"arm_mount\"]]\ndecompose = [\"hand\"]",
        );
        std::fs::write(dir.join("roles.toml"), roles).unwrap();
        let built = RobotFiles::load(&dir, None).and_then(|f| World::from_robot(f, SimConfig::default()));
        match (refused, built) {
            (None, Ok(_)) => {}
            (Some(needle), Err(e)) => {
                let e = e.to_string();
                for n in ["collision.decompose[0]", "hand", file, "not a closed surface", needle] {
                    assert!(e.contains(n), "{file}: `{n}` missing from: {e}");
                }
            }
            (None, Err(e)) => panic!("{file}: a closed box decomposes: {e}"),
            (Some(_), Ok(_)) => panic!("{file}: an open mesh must not be decomposed"),
        }
    }
}

#[test]
fn a_mesh_centre_is_its_bounding_box_centre_wherever_its_origin_is() {
    // the hand's box written with its vertices around (0, 0.055, 0) and no origin element: its
    // shape's centre is where the primitive box's origin puts it, on random poses
    let tmp = tempfile::tempdir().unwrap();
    let (v, t) = box_mesh(HALF, 1.0);
    let shifted: Vec<[f32; 3]> = v.iter().map(|p| [p[0], p[1] + 0.055, p[2]]).collect();
    let geometry = r#"<geometry><mesh filename="hand.stl"/></geometry>"#;
    let dir = hand_robot(
        &tmp.path().join("shifted"),
        "hand.stl",
        &stl(&shifted, &t),
        &format!(r#"<visual>{geometry}<material name="skin"/></visual>"#),
        &format!("<collision>{geometry}</collision>"),
    );
    let mut w = world_of(&dir);
    let mut reference = World::default_robot(SimConfig::default()).unwrap();
    let lim = reference.arm_limits();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(17);
    for _ in 0..50 {
        let q: Vec<f32> = lim.iter().map(|l| rng.random_range(l[0]..l[1])).collect();
        w.reset_arm(&q);
        reference.reset_arm(&q);
        let origin = oracle(&w).link_pose("hand").unwrap().translation;
        let centre = oracle(&w).link_visual_centre("hand").unwrap();
        let expected = oracle(&reference).link_visual_centre("hand").unwrap();
        assert!((centre - expected).length() < 1e-5, "{centre:?} against {expected:?}");
        assert!(
            ((centre - origin).length() - 0.055).abs() < 1e-5,
            "0.055 m from the link's origin"
        );
    }
}
