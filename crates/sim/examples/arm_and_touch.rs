//! The simulated world as a learner sees it: the built-in robot, an object on the table, a few
//! bounded arm steps with what each one reports (the joint angles, the `blocked` flag, the 8 touch
//! bits and the palm's contact with the object), and the stereo cameras' images before and after,
//! written as PNGs. Only the learner's interface of [`World`] is used (no `oracle`: no link poses,
//! no projections).
//!
//! `cargo run --release -p within-reach-sim --example arm_and_touch -- [--out DIR] [--step RAD] [--colour]`
//!
//! - `--out DIR` (default `arm_and_touch`, in the current directory): where `before_left.png`,
//!   `before_right.png`, `after_left.png` and `after_right.png` go (created if missing).
//! - `--step RAD` (default 0.03): how far each of the six downward steps turns the shoulder's
//!   pitch joint. The simulator bounds every step to `max_arm_delta` (0.1 rad) per joint.
//! - `--colour`: colour cameras instead of the default grey ones.
//!
//! The arm starts a little above `bench::REACH_POSE` (the hand over the table's left half, beside
//! a small red box) and lowers the hand in six steps: a finger meets the box first (a touch bit;
//! touching does not stop the arm), then the palm (`palm-object`, stage 3's success), and the
//! next step down is refused (`blocked`: it would push a link into the box beyond the contact
//! tolerance; the arm stays where it was). Then two requests of 0.5 rad up, which the simulator
//! shortens to 0.1 rad each. Runs in well under a second after the build.

use std::path::PathBuf;

use within_reach_sim::bench::REACH_POSE;
use within_reach_sim::scene::Object;
use within_reach_sim::{ArmOutcome, Colour, GreyImage, ObjectKind, ObjectShape, Side, SimConfig, World};

/// Head angles (tilt, pan left, pan right) that put the hand near `REACH_POSE` in both views:
/// fixed numbers, as a person would point the robot's eyes (the learner computes no fixation).
const HEAD: [f32; 3] = [-0.75, 0.35, 0.45];

struct Options {
    out: PathBuf,
    step: f32,
    colour: bool,
}

fn options() -> Options {
    const USAGE: &str = "usage: arm_and_touch [--out DIR] [--step RAD] [--colour]";
    let mut o = Options {
        out: PathBuf::from("arm_and_touch"),
        step: 0.03,
        colour: false,
    };
    let mut args = std::env::args().skip(1);
    let fail = |m: String| -> ! {
        eprintln!("{m}\n{USAGE}");
        std::process::exit(2)
    };
    while let Some(key) = args.next() {
        match key.as_str() {
            "--help" | "-h" => {
                println!("{USAGE}");
                std::process::exit(0)
            }
            "--colour" => o.colour = true,
            "--out" => {
                o.out = args
                    .next()
                    .unwrap_or_else(|| fail("--out: expected a directory".into()))
                    .into()
            }
            "--step" => {
                let v = args.next().unwrap_or_else(|| fail("--step: expected radians".into()));
                o.step = v.parse().unwrap_or_else(|e| fail(format!("--step {v}: {e}")));
                if !(o.step.is_finite() && o.step >= 0.0) {
                    fail(format!("--step {v}: expected a non-negative angle"));
                }
            }
            other => fail(format!("{other}: no such option")),
        }
    }
    o
}

fn bits(t: &within_reach_sim::Touch) -> String {
    t.iter().map(|b| if b { '1' } else { '0' }).collect()
}

fn report(label: &str, w: &World, out: &ArmOutcome) {
    let q = w
        .arm_angles()
        .iter()
        .map(|v| format!("{v:+.3}"))
        .collect::<Vec<_>>()
        .join(" ");
    println!(
        "{label:>8}  [{q}]  blocked {:5}  touch {}  finger-object {:5}  palm-object {:5}",
        out.blocked,
        bits(&out.touch),
        out.finger_object,
        out.palm_object
    );
}

fn render(w: &World, dir: &std::path::Path, stem: &str) {
    let (mut l, mut r) = (GreyImage::default(), GreyImage::default());
    w.render_stereo(&mut l, &mut r);
    for (side, img) in [(Side::Left, &l), (Side::Right, &r)] {
        let name = format!("{stem}_{}.png", if side == Side::Left { "left" } else { "right" });
        let path = dir.join(name);
        img.save_png(&path)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        println!("wrote {}", path.display());
    }
}

fn main() {
    let opts = options();
    std::fs::create_dir_all(&opts.out).unwrap_or_else(|e| panic!("{}: {e}", opts.out.display()));

    let mut world = World::default_robot(SimConfig::default()).expect("the built-in robot loads");
    world.set_colour_cameras(opts.colour);
    let limits = world.arm_limits();
    let max_delta = world.config().max_arm_delta;
    // a red box, 6 cm square and 2 cm tall, on the table at (x, y) = (-0.30, 0.57) m
    let red = ObjectKind {
        shape: ObjectShape::Box,
        colour: Colour::Red,
    };
    world.place_object(Some(Object::on_table(red, [0.03, 0.03, 0.01], -0.30, 0.57, 0.0)));
    world.set_head(&HEAD);

    let mut start = REACH_POSE;
    start[1] += 0.1; // the shoulder's pitch: the hand a few cm higher
    let out = world.reset_arm(&start);
    println!("joint limits (rad): {limits:?}; each step is bounded to {max_delta} rad per joint");
    println!("{:>8}  [arm angles, rad]", "");
    report("reset", &world, &out);
    render(&world, &opts.out, "before");

    // six steps down, then two requests far beyond the bound, up
    let n = world.arm_dof();
    let mut deltas = vec![vec![0.0f32; n]; 6];
    for d in &mut deltas {
        d[1] = -opts.step;
    }
    for _ in 0..2 {
        let mut d = vec![0.0f32; n];
        d[1] = 0.5;
        deltas.push(d);
    }
    let (mut blocked, mut touched) = (0, 0);
    for (k, d) in deltas.iter().enumerate() {
        let before = world.arm_angles();
        let out = world.step_arm(d);
        report(&format!("step {}", k + 1), &world, &out);
        let after = world.arm_angles();
        for (i, (q, l)) in after.iter().zip(&limits).enumerate() {
            assert!(
                l[0] <= *q && *q <= l[1],
                "joint {i} at {q} rad is outside its limits {l:?}"
            );
            assert!(
                (q - before[i]).abs() <= max_delta + 1e-6,
                "joint {i} moved by {} rad, more than the step bound",
                q - before[i]
            );
        }
        if out.blocked {
            assert_eq!(after, before, "a refused step leaves the arm where it was");
        }
        blocked += out.blocked as usize;
        touched += (out.palm_object || out.touch.any()) as usize;
    }
    render(&world, &opts.out, "after");
    println!(
        "{} steps: {blocked} refused, {touched} with a contact; every joint stayed within its limits",
        deltas.len()
    );
}
