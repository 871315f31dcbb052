//! `within-reach render`: the scene and both camera views as PNG, or one episode as a GIF.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

use crate::common::{RobotArgs, load_world};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Output directory (created if missing).
    #[arg(long)]
    out: PathBuf,
    /// A run directory (`within-reach run`) or stage-3 directory: write DIR/episode.gif of
    /// one episode of its reaching policy (overview, both camera views beside it).
    #[arg(long)]
    episode: Option<PathBuf>,
    /// Seed of the object's placement and the head's random angles.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Robot camera size, WxH (default 64x64).
    #[arg(long)]
    size: Option<String>,
    /// Save the camera views in grey (the simulator's own default) instead of the colour
    /// that stage 1's preset cameras give (colour otherwise, whatever `--sim-config` says).
    /// Not with --episode, whose views are the run's own.
    #[arg(long, conflicts_with = "episode")]
    grey: bool,
    #[command(flatten)]
    robot: RobotArgs,
}

pub fn run(args: Args) -> Result<()> {
    match &args.episode {
        Some(run_dir) => {
            // the episode is the run's own: its robot and cameras
            let given = [
                ("--size", args.size.is_some()),
                ("--robot", args.robot.body.robot.is_some()),
                ("--sim-config", args.robot.sim_config.is_some()),
            ];
            if let Some((flag, _)) = given.iter().find(|(_, g)| *g) {
                bail!(
                    "{flag} does not apply to --episode, which renders the run's own robot and cameras; \
                     nothing was written"
                );
            }
            render_episode(run_dir, &args.out, args.seed)
        }
        None => render(&args.out, args.seed, args.size.as_deref(), !args.grey, &args.robot),
    }
}

fn parse_size(s: &str) -> Result<(usize, usize)> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .with_context(|| format!("--size `{s}`: expected WxH, e.g. 64x64"))?;
    let w: usize = w
        .trim()
        .parse()
        .with_context(|| format!("--size `{s}`: width `{w}` is not a whole number"))?;
    let h: usize = h
        .trim()
        .parse()
        .with_context(|| format!("--size `{s}`: height `{h}` is not a whole number"))?;
    Ok((w, h))
}

fn render(out: &Path, seed: u64, size: Option<&str>, colour: bool, args: &RobotArgs) -> Result<()> {
    let size = size.map(parse_size).transpose()?;
    let mut world = load_world(args, size)?;
    world.set_colour_cameras(colour);
    if out.exists() && !out.is_dir() {
        bail!("--out {}: exists and is not a directory", out.display());
    }
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let scene = within_reach_eval::render::render_scene(&world, seed, out)?;
    let (obj, (w, h), (ow, oh)) = (&scene.object, scene.camera_size, scene.overview_size);
    println!(
        "wrote left.png, right.png ({w}x{h}, {}) and overview.png ({ow}x{oh}) to {}; object: {:?} {:?} at ({:.2}, {:.2})",
        if scene.colour { "colour" } else { "grey" },
        out.display(),
        obj.kind.colour,
        obj.kind.shape,
        obj.position[0],
        obj.position[1]
    );
    Ok(())
}

fn render_episode(run_dir: &Path, out: &Path, seed: u64) -> Result<()> {
    let d3 = within_reach_stages::run_dir::reach_dir_of(run_dir);
    // the input checked before --out is created
    let done = within_reach_stages::run_dir::files::SUMMARY;
    if !d3.join(done).exists() {
        bail!(
            "--episode {}: not a finished run or stage-3 directory ({} has no {done}); nothing was written",
            run_dir.display(),
            d3.display()
        );
    }
    if out.exists() && !out.is_dir() {
        bail!("--out {}: exists and is not a directory", out.display());
    }
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let world = within_reach_stages::run_robot::world_of(&d3, None)?;
    let gif = out.join("episode.gif");
    let r = within_reach_eval::render::render_episode(&d3, &world, seed, &gif)?;
    println!(
        "wrote {} ({} frames, {}x{}): the palm {} the object after {} steps",
        gif.display(),
        r.frames,
        r.width,
        r.height,
        if r.success { "touched" } else { "did not touch" },
        r.steps
    );
    Ok(())
}
