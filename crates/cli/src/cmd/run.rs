//! `within-reach run`: the whole pipeline into one run directory, then its evaluation.

use std::path::PathBuf;

use anyhow::Result;
use within_reach_run::pipeline::{self, RunRequest};

use crate::common::{Bars, BodyArgs, ConfigArgs, stopped_or};

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    cfg: ConfigArgs,
    /// Seed of the (first) run.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Independent runs (seeds seed, seed+1, ...) in DIR/run-1 ... DIR/run-K, merged into one
    /// Fig. 4 with 95% intervals in DIR.
    #[arg(long, default_value_t = 1)]
    runs: usize,
    /// Run directory to create (refused if it already holds a run).
    #[arg(long, required_unless_present = "resume")]
    out: Option<PathBuf>,
    /// Continue a killed run in this directory (finished stages are kept).
    #[arg(long, conflicts_with_all = ["out", "config", "sets", "preset", "runs", "seed"])]
    resume: Option<PathBuf>,
    /// Whatever state --out is in: a finished run is left as it is, an unfinished one resumed,
    /// a missing one started (what a sweep's manifest lines do); another run there is refused.
    #[arg(long, requires = "out", conflicts_with = "runs")]
    if_needed: bool,
    /// No progress bars (plain lines every 10% instead).
    #[arg(long)]
    quiet: bool,
    #[command(flatten)]
    body: BodyArgs,
}

pub fn run(args: Args) -> Result<()> {
    let mut bars = Bars::new(args.quiet);
    if let Some(dir) = &args.resume {
        pipeline::resumable(dir)?;
        let world = args.body.world_of(dir)?;
        println!("resuming {}", dir.display());
        crate::common::stop_on_signals();
        let s = pipeline::resume_pipeline(dir, &world, &mut |p| bars.on(p))
            .map_err(|e| stopped_or(e, || format!("within-reach run --resume {}", dir.display())))?;
        super::eval::print_summary(dir, &s);
        return Ok(());
    }
    let out = args.out.expect("clap requires --out without --resume");
    let req = RunRequest {
        preset: args.cfg.preset,
        config: args.cfg.config.as_deref(),
        sets: &args.cfg.sets,
        seed: args.seed,
        runs: args.runs,
    };
    // every refusal before the world is built: nothing is created then
    pipeline::prepare(&req)?;
    let world = if args.if_needed && out.join(within_reach_stages::run_dir::files::CONFIG).exists() {
        args.body.world_of(&out)?
    } else {
        args.body.new_world()?
    };
    if args.if_needed {
        crate::common::stop_on_signals();
        let done = pipeline::run_if_needed(&out, &req, &world, &mut |p| bars.on(p))
            .map_err(|e| stopped_or(e, || format!("within-reach run --resume {}", out.display())))?;
        match done {
            pipeline::IfNeeded::Done => println!("{}: finished already, left as it is", out.display()),
            pipeline::IfNeeded::Ran { resumed, summary } => {
                if resumed {
                    println!("resumed {}", out.display());
                }
                super::eval::print_summary(&out, &summary);
            }
        }
        return Ok(());
    }
    let (preset, runs) = (args.cfg.preset, args.runs);
    let mut k = 0;
    let mut current = out.clone();
    crate::common::stop_on_signals();
    let dirs = pipeline::run(
        &out,
        &req,
        &world,
        &mut |p| bars.on(p),
        &mut |dir, seed| {
            k += 1;
            current = dir.to_path_buf();
            if runs == 1 {
                println!("within-reach run: preset {preset}, seed {seed}, into {}", dir.display());
            } else {
                println!(
                    "within-reach run {k}/{runs}: preset {preset}, seed {seed}, into {}",
                    dir.display()
                );
            }
        },
        &mut |dir, s| super::eval::print_summary(dir, s),
    )
    .map_err(|e| stopped_or(e, || format!("within-reach run --resume {}", current.display())))?;
    if dirs.len() > 1 {
        super::report::report(&dirs, &out, None)?;
    }
    Ok(())
}
