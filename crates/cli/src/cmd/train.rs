//! `within-reach train fixation|hand-eye|reach`: one stage into its directory, or `--resume`.

use std::path::{Path, PathBuf};

use anyhow::Result;
use within_reach_run::stage::{self, TrainRequest};

use crate::common::{Bars, BodyArgs, ConfigArgs};

#[derive(Debug, clap::Subcommand)]
pub enum Stage {
    /// Stage 1: fixating objects from stereo pixels, reward from anomaly detection.
    Fixation {
        #[command(flatten)]
        args: Args,
    },
    /// Stage 2: fixating the own hand (finger-motion reward) and the hand-eye map f_eta.
    HandEye {
        /// The stage-1 directory to start from (`within-reach train fixation --out ...`).
        #[arg(long, required_unless_present = "resume", conflicts_with = "resume")]
        from: Option<PathBuf>,
        #[command(flatten)]
        args: Args,
    },
    /// Stage 3: touching objects and predicting reachability (Algorithm 1).
    Reach {
        /// The stage-2 directory to start from (`within-reach train hand-eye --out ...`).
        #[arg(long, required_unless_present = "resume", conflicts_with = "resume")]
        from: Option<PathBuf>,
        #[command(flatten)]
        args: Args,
    },
}

/// Options shared by every `train` command.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    cfg: ConfigArgs,
    /// Seed of the run's random stream.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Run directory to create (refused if it already holds a run).
    #[arg(long, required_unless_present = "resume")]
    out: Option<PathBuf>,
    /// Continue a killed run of this command in this directory, exactly from its last checkpoint
    /// (every `checkpoint_every` episodes; `metrics.csv` is cut back to it). Refused for a
    /// finished run and for one killed before its first checkpoint: nothing there is changed.
    #[arg(long, conflicts_with_all = ["out", "config", "sets", "preset", "seed"])]
    resume: Option<PathBuf>,
    /// No progress bar (plain lines every 10% instead).
    #[arg(long)]
    quiet: bool,
    #[command(flatten)]
    body: BodyArgs,
}

impl Args {
    /// The directory trained into: `--out`, or `--resume`'s.
    fn dir(&self) -> &Path {
        match (&self.resume, &self.out) {
            (Some(d), _) | (None, Some(d)) => d,
            (None, None) => unreachable!("clap requires --out without --resume"),
        }
    }
}

pub fn run(which: Stage) -> Result<()> {
    let (stage, from, args) = match &which {
        Stage::Fixation { args } => (stage::Stage::Fixation, None, args),
        Stage::HandEye { from, args } => (stage::Stage::HandEye, from.as_deref(), args),
        Stage::Reach { from, args } => (stage::Stage::Reach, from.as_deref(), args),
    };
    let dir = args.dir();
    let resume = args.resume.is_some();
    // every refusal before any work or announcement: nothing is created then
    let run = if resume {
        stage::resumable(stage, dir)?
    } else {
        stage::prepare(&TrainRequest {
            stage,
            preset: args.cfg.preset,
            config: args.cfg.config.as_deref(),
            sets: &args.cfg.sets,
            seed: args.seed,
            from,
        })?
    };
    // a new stage 1 trains on the robot asked for; a stage from another, or resumed, on that
    // directory's own robot (refused if --robot names another)
    let world = match (resume, from) {
        (true, _) => args.body.world_of(dir)?,
        (false, Some(from)) => args.body.world_of(from)?,
        (false, None) => args.body.new_world()?,
    };
    println!(
        "{} {} {} {} {}",
        if resume { "resuming" } else { "training" },
        stage.title(),
        if resume { "in" } else { "into" },
        dir.display(),
        run.describe()
    );
    let mut bars = Bars::new(args.quiet);
    bars.start(stage.title(), run.episodes());
    crate::common::stop_on_signals();
    let done = stage::train(dir, &run, resume, &world, &mut |p| bars.on(p)).map_err(|e| {
        crate::common::stopped_or(e, || {
            format!(
                "within-reach train {} --resume {}",
                match stage {
                    stage::Stage::Fixation => "fixation",
                    stage::Stage::HandEye => "hand-eye",
                    stage::Stage::Reach => "reach",
                },
                dir.display()
            )
        })
    })?;
    bars.finish();
    println!("{}", done.summary);
    if let Some(next) = done.next {
        println!("next: {next}");
    }
    Ok(())
}
