//! `within-reach check`: validate a robot (URDF + roles) and simulator settings.

use anyhow::Result;

use crate::common::{RobotArgs, load_world};

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    robot: RobotArgs,
}

pub fn run(args: Args) -> Result<()> {
    let world = load_world(&args.robot, None)?;
    let [w, h] = [world.config().image_width, world.config().image_height];
    println!("ok: robot and roles are consistent; cameras {w}x{h}");
    Ok(())
}
