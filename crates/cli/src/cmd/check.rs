//! `within-reach check`: validate a robot (URDF + roles) and simulator settings, then look at the
//! postures and ranges its roles file chose (with the simulator's geometry: the person's tool).

use anyhow::{Result, bail};
use within_reach_eval::robot_check::{SUGGEST_Q0_PLACEMENTS, Verdict, check_robot, suggest_postures};

use crate::common::{RobotArgs, load_world};

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    robot: RobotArgs,
    /// Also look for values of `arm.q0` and `arm.rest` among this many random arm poses (e.g.
    /// 100000) and print them as roles-file lines: a start for a new body's roles file
    #[arg(long, value_name = "POSES")]
    suggest: Option<usize>,
    /// Seed of the poses `--suggest` draws
    #[arg(long, default_value_t = 7, requires = "suggest")]
    seed: u64,
}

pub fn run(args: Args) -> Result<()> {
    let world = load_world(&args.robot, None)?;
    let [w, h] = [world.config().image_width, world.config().image_height];
    println!(
        "ok: {}: robot and roles are consistent; cameras {w}x{h}",
        world.robot_files().origin
    );
    let findings = check_robot(&world);
    for f in &findings {
        let tag = match f.verdict {
            Verdict::Ok => "ok",
            Verdict::Warning => "warning",
            Verdict::Problem => "problem",
        };
        println!("{tag}: {}: {}", f.key, f.message);
    }
    if let Some(poses) = args.suggest {
        if poses == 0 {
            bail!("--suggest 0 draws no pose: give the number of random arm poses to look among, e.g. 100000");
        }
        let s = suggest_postures(&world, poses, args.seed);
        let list = |q: &[f32]| q.iter().map(|v| format!("{v:.3}")).collect::<Vec<_>>().join(", ");
        println!(
            "# suggested for the roles file's [arm] table ({poses} random poses, seed {}):",
            args.seed
        );
        match &s.q0 {
            Some((q, p)) => println!(
                "q0 = [{}]  # the palm at ({:.2}, {:.2}, {:.2}) m, seen by both cameras, above {SUGGEST_Q0_PLACEMENTS} random objects",
                list(q),
                p[0],
                p[1],
                p[2]
            ),
            None => println!(
                "# q0: none of the poses touches nothing, shows the palm to both cameras and clears {SUGGEST_Q0_PLACEMENTS} random objects; draw more"
            ),
        }
        match &s.rest {
            Some((q, share)) => println!(
                "rest = [{}]  # covers at most {:.1}% of an image over the head's start ranges",
                list(q),
                100.0 * share
            ),
            None => println!("# rest: none of the poses touches nothing; draw more"),
        }
    }
    let problems = findings.iter().filter(|f| f.verdict == Verdict::Problem).count();
    if problems > 0 {
        bail!(
            "{problems} problem(s) in the roles file's postures and ranges (above); the stages would not learn on it"
        );
    }
    Ok(())
}
