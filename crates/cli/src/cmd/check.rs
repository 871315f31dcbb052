//! `within-reach check`: validate a robot (URDF + roles) and simulator settings, then look at the
//! postures and ranges its roles file chose (with the simulator's geometry: the person's tool).

use anyhow::{Result, bail};
use within_reach_eval::robot_check::{Verdict, check_robot};

use crate::common::{RobotArgs, load_world};

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    robot: RobotArgs,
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
    let problems = findings.iter().filter(|f| f.verdict == Verdict::Problem).count();
    if problems > 0 {
        bail!(
            "{problems} problem(s) in the roles file's postures and ranges (above); the stages would not learn on it"
        );
    }
    Ok(())
}
