//! `within-reach`: argument parsing and dispatch only. Every command's logic lives in a library.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use within_reach_sim::oracle::oracle;
use within_reach_sim::{ObjectSet, SimConfig, World};

#[derive(Debug, Parser)]
#[command(
    name = "within-reach",
    version,
    about = "Learning to touch objects without prior models (de La Bourdonnaye et al. 2019), in Rust."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// Where the robot comes from: the shipped one by default.
#[derive(Debug, clap::Args)]
struct RobotArgs {
    /// Robot URDF (default: the robot shipped in assets/, compiled in).
    #[arg(long, requires = "roles")]
    robot: Option<PathBuf>,
    /// Roles file (TOML) naming the URDF's head, arm, cameras, palm and touch areas.
    #[arg(long, requires = "robot")]
    roles: Option<PathBuf>,
    /// Simulator settings (TOML; see `SimConfig`).
    #[arg(long)]
    sim_config: Option<PathBuf>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Render the scene: left.png and right.png (the robot's cameras) and overview.png; with
    /// --episode, an animated GIF of one reaching episode of a trained run.
    Render {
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
    },
    /// Speed figures.
    Bench {
        #[command(subcommand)]
        what: BenchWhat,
    },
    /// Train one stage into a run directory.
    Train {
        #[command(subcommand)]
        stage: TrainStage,
    },
    /// The whole pipeline: stage 1 -> 2 -> 3 into one run directory, then the evaluation
    /// (summary.json, Fig. 4, Fig. 5). With no options but --out: the quick preset.
    Run {
        /// Preset: quick (default), paper (Tables I-III for stage 3), tiny (seconds, for tests).
        #[arg(long, default_value = "quick")]
        preset: String,
        /// Config file (TOML) over the preset: tables `[fixation]`, `[hand_eye]`, `[reach]`.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Override one key, e.g. `--set reach.episodes=2000 --set fixation.episodes=1500`.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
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
        /// No progress bars (plain lines every 10% instead).
        #[arg(long)]
        quiet: bool,
    },
    /// Evaluate: `eval DIR` recomputes a pipeline run's summary and figures without retraining;
    /// `eval <stage> DIR` evaluates one stage's directory.
    #[command(args_conflicts_with_subcommands = true)]
    Eval {
        /// A directory written by `within-reach run`.
        dir: Option<PathBuf>,
        /// Fewer evaluation episodes (seconds; for tiny runs).
        #[arg(long)]
        fast: bool,
        #[command(subcommand)]
        stage: Option<EvalStage>,
    },
    /// Merge several runs' stage-3 metrics into one Fig. 4 with 95% intervals.
    Report {
        /// Run directories (`within-reach run --out ...`) or stage-3 directories.
        #[arg(required = true)]
        runs: Vec<PathBuf>,
        /// Where to write fig4.png/.svg/.csv (created if missing).
        #[arg(long)]
        out: PathBuf,
        /// Also the figures over each run's episodes from this one on (0-based): many more
        /// placements than the last 10%, for comparing settings once learning has levelled off.
        #[arg(long)]
        from_episode: Option<usize>,
    },
    /// Validate a robot (URDF + roles) and simulator settings.
    Check {
        #[command(flatten)]
        robot: RobotArgs,
    },
}

/// Options shared by every `train` command.
#[derive(Debug, clap::Args)]
struct TrainArgs {
    /// Preset: quick (default), paper, tiny (seconds, for tests).
    #[arg(long, default_value = "quick")]
    preset: String,
    /// Config file (TOML) applied over the preset: the keys of FixationConfig, or a run directory's config.toml as it is (its seed is ignored: use --seed).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Override one key, e.g. `--set episodes=2000 --set reward=oracle --set ddpg.gamma=0.95`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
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
}

impl TrainArgs {
    /// The directory trained into: `--out`, or `--resume`'s.
    fn dir(&self) -> &Path {
        match (&self.resume, &self.out) {
            (Some(d), _) | (None, Some(d)) => d,
            (None, None) => unreachable!("clap requires --out without --resume"),
        }
    }
}

#[derive(Debug, Subcommand)]
enum TrainStage {
    /// Stage 1: fixating objects from stereo pixels, reward from anomaly detection.
    Fixation {
        #[command(flatten)]
        args: TrainArgs,
    },
    /// Stage 2: fixating the own hand (finger-motion reward) and the hand-eye map f_eta.
    HandEye {
        /// The stage-1 directory to start from (`within-reach train fixation --out ...`).
        #[arg(long, required_unless_present = "resume", conflicts_with = "resume")]
        from: Option<PathBuf>,
        #[command(flatten)]
        args: TrainArgs,
    },
    /// Stage 3: touching objects and predicting reachability (Algorithm 1).
    Reach {
        /// The stage-2 directory to start from (`within-reach train hand-eye --out ...`).
        #[arg(long, required_unless_present = "resume", conflicts_with = "resume")]
        from: Option<PathBuf>,
        #[command(flatten)]
        args: TrainArgs,
    },
}

#[derive(Debug, Subcommand)]
enum EvalStage {
    /// Stage 1: success and pixel error on held-out placements, seen and unseen objects.
    Fixation {
        /// A directory written by `within-reach train fixation`.
        dir: PathBuf,
        /// Episodes per object set.
        #[arg(long, default_value_t = 200)]
        episodes: usize,
        /// Seed of the held-out placements.
        #[arg(long, default_value_t = 1_000_003)]
        seed: u64,
        /// Print one JSON object instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Stage 2: f_eta's error against the true fixation angles of the hand, fixation success.
    HandEye {
        /// A directory written by `within-reach train hand-eye`.
        dir: PathBuf,
        /// Held-out hand-fixation episodes.
        #[arg(long, default_value_t = 200)]
        episodes: usize,
        /// Held-out arm poses for f_eta, inside the domain and as many outside.
        #[arg(long, default_value_t = 1000)]
        poses: usize,
        /// Seed of the held-out poses and episodes.
        #[arg(long, default_value_t = 1_000_003)]
        seed: u64,
        /// Half-width (radians) of the domain to evaluate on, around the run's arm centre,
        /// instead of the run's own domain (poses and episodes are drawn from it), e.g. 0.5 to
        /// compare runs trained on different domains on the same poses.
        #[arg(long)]
        half_width: Option<f32>,
        /// Print one JSON object instead of a table.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Debug, Subcommand)]
enum BenchWhat {
    /// Arm steps per second (one thread) and stereo renders per second (1 and 2 threads).
    Sim {
        /// Print one JSON object instead of a table.
        #[arg(long)]
        json: bool,
        /// Seconds per measurement.
        #[arg(long, default_value_t = 2.0)]
        seconds: f64,
        #[command(flatten)]
        robot: RobotArgs,
    },
    /// DDPG update time at the paper's sizes (1 and 2 threads), conv step time, updates per second.
    Learn {
        /// Print one JSON object instead of a table.
        #[arg(long)]
        json: bool,
        /// Timed DDPG updates per measurement.
        #[arg(long, default_value_t = 300)]
        iters: usize,
        /// Skip the (slow) burn and conv measurements.
        #[arg(long)]
        fast_only: bool,
    },
    /// Stage 3's whole loop (Algorithm 1, one update per step): steps and episodes per second at
    /// a preset's sizes, and where the time goes.
    Reach {
        /// Print one JSON object instead of a table.
        #[arg(long)]
        json: bool,
        /// Preset whose networks, batch and episode length are used (paper: Tables I-III).
        #[arg(long, default_value = "paper")]
        preset: String,
        /// Episodes timed.
        #[arg(long, default_value_t = 100)]
        episodes: usize,
        /// Threads of the DDPG update (`reach.ddpg.threads`: 2 splits the batch in halves;
        /// default: the preset's, 2 for paper, 1 for quick).
        #[arg(long)]
        threads: Option<usize>,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            for cause in e.chain().skip(1) {
                eprintln!("  caused by: {cause}");
            }
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Render {
            out,
            episode: Some(run_dir),
            seed,
            ..
        } => render_episode(&run_dir, &out, seed),
        Command::Render {
            out,
            seed,
            size,
            grey,
            robot,
            ..
        } => render(&out, seed, size.as_deref(), !grey, &robot),
        Command::Bench { what } => match what {
            BenchWhat::Sim { json, seconds, robot } => bench_sim(json, seconds, &robot),
            BenchWhat::Learn { json, iters, fast_only } => bench_learn(json, iters, fast_only),
            BenchWhat::Reach {
                json,
                preset,
                episodes,
                threads,
            } => bench_reach(json, &preset, episodes, threads),
        },
        Command::Train { stage } => match stage {
            TrainStage::Fixation { args } => train_fixation(&args),
            TrainStage::HandEye { from, args } => train_hand_eye(from.as_deref(), &args),
            TrainStage::Reach { from, args } => train_reach(from.as_deref(), &args),
        },
        Command::Run {
            preset,
            config,
            sets,
            seed,
            runs,
            out,
            resume,
            quiet,
        } => match resume {
            Some(dir) => resume_run(&dir, quiet),
            None => run_pipeline(
                &preset,
                config.as_deref(),
                &sets,
                seed,
                runs,
                &out.expect("clap requires --out without --resume"),
                quiet,
            ),
        },
        Command::Report {
            runs,
            out,
            from_episode,
        } => report(&runs, &out, from_episode),
        Command::Eval { dir, fast, stage } => match stage {
            None => eval_run(
                &dir.context(
                    "expected a run directory (`within-reach eval DIR`) or a stage (`within-reach eval fixation DIR`)",
                )?,
                fast,
            ),
            Some(EvalStage::Fixation {
                dir,
                episodes,
                seed,
                json,
            }) => eval_fixation(&dir, episodes, seed, json),
            Some(EvalStage::HandEye {
                dir,
                episodes,
                poses,
                seed,
                half_width,
                json,
            }) => eval_hand_eye(&dir, episodes, poses, seed, half_width, json),
        },
        Command::Check { robot } => {
            let world = load_world(&robot, None)?;
            let [w, h] = [world.config().image_width, world.config().image_height];
            println!("ok: robot and roles are consistent; cameras {w}x{h}");
            Ok(())
        }
    }
}

fn load_world(args: &RobotArgs, size: Option<(usize, usize)>) -> Result<World> {
    let mut config = match &args.sim_config {
        Some(p) => {
            let text = std::fs::read_to_string(p).with_context(|| format!("cannot read {}", p.display()))?;
            SimConfig::from_toml_str(&text, &p.display().to_string())?
        }
        None => SimConfig::default(),
    };
    if let Some((w, h)) = size {
        config.image_width = w;
        config.image_height = h;
        config.validate("--size")?;
    }
    let world = match (&args.robot, &args.roles) {
        (Some(urdf), Some(roles)) => World::from_files(urdf, roles, config)?,
        _ => World::default_robot(config)?,
    };
    Ok(world)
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
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    world.place_random_object(ObjectSet::Seen, &mut rng);
    // look at the object (from the oracle: this is a picture for people, not for the learner)
    let o = oracle(&world);
    let target = o.object_centre().expect("an object was just placed");
    if let Some(angles) = o.fixation_angles(target) {
        world.set_head(&angles);
    }
    let (mut left, mut right) = (Default::default(), Default::default());
    world.render_stereo(&mut left, &mut right);
    left.save_png(&out.join("left.png"))?;
    right.save_png(&out.join("right.png"))?;
    let mut overview = within_reach_sim::RgbImage::default();
    oracle(&world).render_overview(&mut overview);
    overview.save_png(&out.join("overview.png"))?;
    let obj = oracle(&world).object().cloned().expect("an object was just placed");
    println!(
        "wrote left.png, right.png ({}x{}, {}) and overview.png ({}x{}) to {}; object: {:?} {:?} at ({:.2}, {:.2})",
        left.width,
        left.height,
        if colour { "colour" } else { "grey" },
        overview.width,
        overview.height,
        out.display(),
        obj.kind.colour,
        obj.kind.shape,
        obj.position[0],
        obj.position[1]
    );
    Ok(())
}

fn bench_sim(json: bool, seconds: f64, args: &RobotArgs) -> Result<()> {
    if !(seconds > 0.0 && seconds <= 600.0) {
        bail!("--seconds {seconds}: expected a duration in (0, 600]");
    }
    let world = load_world(args, None)?;
    let opts = within_reach_sim::bench::SimBenchOptions { seconds, seed: 1 };
    let r = within_reach_sim::bench::run(&world, &opts);
    if json {
        println!("{}", serde_json::to_string(&r)?);
    } else {
        println!("arm steps per second (1 thread):        {:>10.0}", r.arm_steps_per_s);
        println!(
            "  blocked share / touch share:           {:.3} / {:.3}",
            r.arm_blocked_share, r.arm_touch_share
        );
        println!(
            "stereo {}x{} pairs per second, 1 thread: {:>8.0}",
            r.image_size[0], r.image_size[1], r.stereo_pairs_per_s_1thread
        );
        println!(
            "stereo {}x{} pairs per second, 2 threads:{:>8.0}",
            r.image_size[0], r.image_size[1], r.stereo_pairs_per_s_2threads
        );
    }
    Ok(())
}

fn bench_learn(json: bool, iters: usize, fast_only: bool) -> Result<()> {
    if iters == 0 {
        bail!("--iters 0: expected at least one timed update");
    }
    let opts = within_reach_learn::bench::BenchOptions {
        ddpg_iters: iters,
        burn_ddpg: !fast_only,
        conv: !fast_only,
        ..Default::default()
    };
    let r = within_reach_learn::bench::run(&opts)?;
    if json {
        println!("{}", serde_json::to_string(&r)?);
        return Ok(());
    }
    let opt = |v: Option<f64>| v.map_or_else(|| "-".to_string(), |v| format!("{v:.2} ms"));
    println!(
        "DDPG update, paper sizes, 1 thread:   {:.2} ms ({:.0} updates/s)",
        r.ddpg_update_ms_1_thread,
        1000.0 / r.ddpg_update_ms_1_thread
    );
    println!(
        "DDPG update, paper sizes, 2 threads:  {}",
        opt(r.ddpg_update_ms_2_threads)
    );
    println!("DDPG update on burn (reference):      {}", opt(r.burn_ddpg_update_ms));
    println!("conv step (batch 32, 2x48x48):        {}", opt(r.conv_step_ms));
    println!("conv DDPG update (batch 32, 2x64x64): {}", opt(r.conv_ddpg_update_ms));
    println!(
        "fixation DDPG update (stage 1's network, batch 32, 2x32x32): fast conv path {}, burn {}",
        opt(r.fixation_ddpg_update_ms_fast),
        opt(r.fixation_ddpg_update_ms_burn)
    );
    Ok(())
}

/// A progress bar over `n` episodes (or plain lines when quiet or not a terminal).
fn progress(n: usize, quiet: bool) -> indicatif::ProgressBar {
    if quiet {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(n as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} episodes, {msg} (eta {eta})")
            .expect("a valid template")
            .progress_chars("=> "),
    );
    bar
}

fn train_fixation(args: &TrainArgs) -> Result<()> {
    use within_reach_stages::fixation::{FixationConfig, PRESETS, RewardSource};
    use within_reach_stages::pipeline::{FixationRun, files};
    let out = args.dir();
    let run: FixationRun = if args.resume.is_some() {
        resumable_run(out, "stage-1 (fixation)", "fixation")?
    } else {
        let base = FixationConfig::preset(&args.preset).with_context(|| {
            format!(
                "--preset `{}`: unknown, expected one of {}",
                args.preset,
                PRESETS.join(", ")
            )
        })?;
        let fixation = within_reach_stages::config::resolve(&base, args.config.as_deref(), &args.sets)?;
        fixation.validate()?;
        FixationRun {
            seed: args.seed,
            fixation,
        }
    };
    let world = World::default_robot(SimConfig::default())?;
    let n = run.fixation.episodes;
    let bar = progress(n, args.quiet);
    let mut recent = std::collections::VecDeque::new();
    let mut oracle_loc = within_reach_eval::fixation::OracleLocaliser;
    let oracle_reward: Option<&mut dyn within_reach_stages::perception::ObjectLocaliser> =
        (run.fixation.reward == RewardSource::Oracle).then_some(&mut oracle_loc as _);
    println!(
        "{} stage 1 (fixation) {} {} ({} episodes, reward {:?})",
        if args.resume.is_some() { "resuming" } else { "training" },
        if args.resume.is_some() { "in" } else { "into" },
        out.display(),
        n,
        run.fixation.reward
    );
    let on_episode = |m: &within_reach_stages::fixation::EpisodeMetrics| {
        recent.push_back(m.perceived_success);
        if recent.len() > 100 {
            recent.pop_front();
        }
        let rate = recent.iter().filter(|&&s| s).count() as f64 / recent.len() as f64;
        bar.set_position(m.episode as u64 + 1);
        bar.set_message(format!("perceived success {:.0}% (last 100)", 100.0 * rate));
        if bar.is_hidden() && (m.episode + 1).is_multiple_of((n / 10).max(1)) {
            println!(
                "episode {}/{n}: perceived success {:.0}% (last 100), {:.0} s",
                m.episode + 1,
                100.0 * rate,
                m.wall_s
            );
        }
    };
    let outcome = if args.resume.is_some() {
        within_reach_stages::pipeline::resume_fixation(out, &world, oracle_reward, on_episode)?
    } else {
        within_reach_stages::pipeline::train_fixation(out, &run, &world, oracle_reward, on_episode)?
    };
    bar.finish_and_clear();
    let curve = within_reach_eval::fixation::write_fixation_curves(out)?;
    println!(
        "done in {:.0} s: perceived success {:.1}% over the last 10% of episodes; wrote {}, {}, {}, {}",
        outcome.wall_s,
        100.0 * outcome.perceived_success_last10,
        files::CONFIG,
        files::METRICS,
        files::POLICY,
        curve
            .file_name()
            .map(|f| f.to_string_lossy().to_string())
            .unwrap_or_default()
    );
    println!("next: within-reach eval fixation {}", out.display());
    Ok(())
}

fn eval_fixation(dir: &Path, episodes: usize, seed: u64, json: bool) -> Result<()> {
    if episodes == 0 {
        bail!("--episodes 0: expected at least one episode per object set");
    }
    let world = World::default_robot(SimConfig::default())?;
    let mut art = within_reach_stages::pipeline::load_fixation(dir, &world)?;
    let r = within_reach_eval::fixation::evaluate_fixation(&world, &mut art, episodes, seed);
    if json {
        println!("{}", serde_json::to_string(&r)?);
        return Ok(());
    }
    println!(
        "stage 1 (fixation) in {}: {} episodes per object set",
        dir.display(),
        episodes
    );
    println!("                 success  median px  p90 px  median steps  success (visible centroid)");
    for (name, s) in [("seen objects", &r.seen), ("unseen objects", &r.unseen)] {
        println!(
            "{name:<16} {:>6.1}%  {:>9.2}  {:>6.2}  {:>12.0}  {:>6.1}%",
            100.0 * s.success,
            s.median_px,
            s.p90_px,
            s.median_steps,
            100.0 * s.success_centroid
        );
    }
    Ok(())
}

fn train_hand_eye(from: Option<&Path>, args: &TrainArgs) -> Result<()> {
    use within_reach_stages::hand_eye::{HandEyeConfig, PRESETS};
    use within_reach_stages::pipeline::{HandEyeRun, files, hand_eye_files};
    let out = args.dir();
    let run: HandEyeRun = if args.resume.is_some() {
        resumable_run(out, "stage-2 (hand-eye)", "hand_eye")?
    } else {
        let from = from.expect("clap requires --from without --resume");
        let base = HandEyeConfig::preset(&args.preset).with_context(|| {
            format!(
                "--preset `{}`: unknown, expected one of {}",
                args.preset,
                PRESETS.join(", ")
            )
        })?;
        let hand_eye = within_reach_stages::config::resolve(&base, args.config.as_deref(), &args.sets)?;
        hand_eye.validate()?;
        if !from.join(files::CONFIG).exists() {
            bail!(
                "--from {}: not a stage-1 directory (no {}); train one with `within-reach train fixation --out DIR`",
                from.display(),
                files::CONFIG
            );
        }
        let from_abs = std::fs::canonicalize(from).with_context(|| format!("--from {}", from.display()))?;
        within_reach_stages::pipeline::check_fixation_dir(&from_abs)?;
        HandEyeRun {
            seed: args.seed,
            from: from_abs.display().to_string(),
            hand_eye,
        }
    };
    let world = World::default_robot(SimConfig::default())?;
    let n = run.hand_eye.episodes;
    let bar = progress(n, args.quiet);
    let mut recent = std::collections::VecDeque::new();
    println!(
        "{} stage 2 (hand-eye) {} {} from {} ({} episodes, policy from {:?})",
        if args.resume.is_some() { "resuming" } else { "training" },
        if args.resume.is_some() { "in" } else { "into" },
        out.display(),
        run.from,
        n,
        run.hand_eye.init
    );
    let on_episode = |e: &within_reach_stages::hand_eye::HandEyeEpisode| {
        let m = &e.policy;
        recent.push_back(m.perceived_success);
        if recent.len() > 100 {
            recent.pop_front();
        }
        let rate = recent.iter().filter(|&&s| s).count() as f64 / recent.len() as f64;
        bar.set_position(m.episode as u64 + 1);
        bar.set_message(format!(
            "perceived success {:.0}% (last 100), {} pairs",
            100.0 * rate,
            e.pairs
        ));
        if bar.is_hidden() && (m.episode + 1).is_multiple_of((n / 10).max(1)) {
            println!(
                "episode {}/{n}: perceived success {:.0}% (last 100), {} pairs, {:.0} s",
                m.episode + 1,
                100.0 * rate,
                e.pairs,
                m.wall_s
            );
        }
    };
    let outcome = if args.resume.is_some() {
        within_reach_stages::pipeline::resume_hand_eye(out, &world, on_episode)?
    } else {
        within_reach_stages::pipeline::train_hand_eye(out, &run, &world, on_episode)?
    };
    bar.finish_and_clear();
    let curve = within_reach_eval::fixation::write_policy_curves(
        out,
        "Stage 2: hand fixation while learning (the robot's own perception)",
    )?;
    println!(
        "done in {:.0} s: perceived success {:.1}% over the last 10% of episodes, {} pairs, f_eta held-out rmse {:.2} deg (own pairs); wrote {}, {}, {}, {}, {}, {}",
        outcome.wall_s,
        100.0 * outcome.perceived_success_last10,
        outcome.pairs,
        outcome.f_eta_holdout_rmse_deg,
        files::CONFIG,
        files::METRICS,
        files::POLICY,
        hand_eye_files::F_ETA,
        hand_eye_files::PAIRS,
        curve
            .file_name()
            .map(|f| f.to_string_lossy().to_string())
            .unwrap_or_default()
    );
    if outcome.pairs < 50 {
        eprintln!(
            "warning: f_eta was fitted on {} pairs only (the hand-fixation policy rarely reached {}% perceived success); more episodes or `--set collect_from_success=...` give more",
            outcome.pairs,
            (100.0 * run.hand_eye.collect_from_success).round()
        );
    }
    println!("next: within-reach eval hand-eye {}", out.display());
    Ok(())
}

fn eval_hand_eye(
    dir: &Path,
    episodes: usize,
    poses: usize,
    seed: u64,
    half_width: Option<f32>,
    json: bool,
) -> Result<()> {
    if episodes == 0 || poses == 0 {
        bail!("--episodes and --poses must be at least 1");
    }
    if let Some(w) = half_width
        && !(w > 0.0 && w.is_finite())
    {
        bail!("--half-width {w}: must be a positive number of radians");
    }
    let world = World::default_robot(SimConfig::default())?;
    let mut art = within_reach_stages::pipeline::load_hand_eye(dir, &world)?;
    let trained = art.run.hand_eye.domain(&world.arm_limits());
    if let Some(w) = half_width {
        art.run.hand_eye.arm_half_width = w;
        art.run.hand_eye.arm_domain = None;
    }
    let r = within_reach_eval::hand_eye::evaluate_hand_eye(&world, &mut art, episodes, poses, seed);
    if json {
        let mut v = serde_json::to_value(&r)?;
        if let (Some(w), Some(m)) = (half_width, v.as_object_mut()) {
            m.insert("evaluated_half_width".into(), serde_json::json!(w));
        }
        println!("{v}");
        return Ok(());
    }
    println!("stage 2 (hand-eye) in {}: {} pairs", dir.display(), r.pairs);
    if let Some(w) = half_width {
        let ranges: Vec<String> = trained.iter().map(|[lo, hi]| format!("[{lo:.2}, {hi:.2}]")).collect();
        println!(
            "evaluated on the domain of half-width {w} rad around the run's arm centre, clamped to the limits (trained on {} rad)",
            ranges.join(" ")
        );
    }
    println!("f_eta, degrees            poses  median    p90  (palm centre: median, p90)");
    for (name, m) in [("inside the arm domain", &r.inside), ("outside it", &r.outside)] {
        println!(
            "{name:<24} {:>6} {:>7.2} {:>6.2}  ({:.2}, {:.2})",
            m.poses, m.median_deg, m.p90_deg, m.palm_median_deg, m.palm_p90_deg
        );
    }
    println!(
        "hand fixation: {:.1}% within 2 px of both centres over {} episodes, median {:.2} px, p90 {:.2} px",
        100.0 * r.fixation_success,
        r.episodes,
        r.fixation_median_px,
        r.fixation_p90_px
    );
    Ok(())
}

fn train_reach(from: Option<&Path>, args: &TrainArgs) -> Result<()> {
    use within_reach_stages::pipeline::{ReachRun, files, reach_files};
    use within_reach_stages::reach::{PRESETS, ReachConfig};
    let out = args.dir();
    let run: ReachRun = if args.resume.is_some() {
        resumable_run(out, "stage-3 (reach)", "reach")?
    } else {
        let from = from.expect("clap requires --from without --resume");
        let base = ReachConfig::preset(&args.preset).with_context(|| {
            format!(
                "--preset `{}`: unknown, expected one of {}",
                args.preset,
                PRESETS.join(", ")
            )
        })?;
        let reach = within_reach_stages::config::resolve(&base, args.config.as_deref(), &args.sets)?;
        reach.validate()?;
        if !from.join(within_reach_stages::pipeline::hand_eye_files::F_ETA).exists() {
            bail!(
                "--from {}: not a finished stage-2 directory (no {}); train one with `within-reach train hand-eye --from STAGE1 --out DIR`",
                from.display(),
                within_reach_stages::pipeline::hand_eye_files::F_ETA
            );
        }
        let from_abs = std::fs::canonicalize(from).with_context(|| format!("--from {}", from.display()))?;
        // the canonical path, as the loader gets it: stage 1 is found beside it (`resolve_from`)
        within_reach_stages::pipeline::check_hand_eye_dir(&from_abs)?;
        ReachRun {
            seed: args.seed,
            from: from_abs.display().to_string(),
            reach,
        }
    };
    let world = World::default_robot(SimConfig::default())?;
    let n = run.reach.episodes;
    println!(
        "{} stage 3 (reach) {} {} from {} ({} episodes of at most {} steps)",
        if args.resume.is_some() { "resuming" } else { "training" },
        if args.resume.is_some() { "in" } else { "into" },
        out.display(),
        run.from,
        n,
        run.reach.max_steps
    );
    // the ground truth goes into metrics.csv beside the robot's own figures; it never reaches the
    // learner (its seed is the run's, so a resumed run labels as the uninterrupted one)
    let mut labeller = within_reach_eval::reach::Labeller::for_run(&world, run.seed);
    let mut label = |w: &World| labeller.label(w);
    let bar = progress(n, args.quiet);
    let mut log = within_reach_eval::reach::ReachLog::default();
    // (resumed: the "last 200" figures count from the checkpoint's episode)
    let on_episode = |m: &within_reach_stages::reach::ReachEpisode| {
        log.push(m);
        let k = log.success.len();
        let f = log.figures(k.saturating_sub(200)..k);
        let (perf, err) = (100.0 * f.reaching_performance, 100.0 * f.prediction_error);
        bar.set_position(m.episode as u64 + 1);
        bar.set_message(format!(
            "reaching {perf:.0}%, prediction error {err:.0}% (last 200), |D| {}",
            m.d_size
        ));
        if bar.is_hidden() && (m.episode + 1).is_multiple_of((n / 10).max(1)) {
            println!(
                "episode {}/{n}: reaching performance {perf:.1}%, prediction error {err:.1}% (last 200), |D| {}, {:.0} s",
                m.episode + 1,
                m.d_size,
                m.wall_s
            );
        }
    };
    let outcome = if args.resume.is_some() {
        within_reach_stages::pipeline::resume_reach(out, &world, Some(&mut label), on_episode)?
    } else {
        within_reach_stages::pipeline::train_reach(out, &run, &world, Some(&mut label), on_episode)?
    };
    bar.finish_and_clear();
    let fig = within_reach_eval::reach::write_reach_curves(out)?;
    let log = within_reach_eval::reach::read_reach_log(out)?;
    let f = log.last10();
    println!(
        "done in {:.0} s ({} steps, {:.0} steps/s): over the last 10% of episodes, reaching performance {:.1}% ({} reachable), prediction error {:.1}%",
        outcome.wall_s,
        outcome.steps,
        outcome.steps_per_s,
        100.0 * f.reaching_performance,
        f.reachable,
        100.0 * f.prediction_error
    );
    println!(
        "wrote {}, {}, {}, {}, {}, {}",
        files::CONFIG,
        files::METRICS,
        files::POLICY,
        reach_files::RE_ALPHA,
        reach_files::DATABASE,
        fig.file_name()
            .map(|f| f.to_string_lossy().to_string())
            .unwrap_or_default()
    );
    Ok(())
}

/// The config of `train ... --resume DIR`, a `stage` directory whose config table is `table`;
/// refused unless DIR holds an unfinished run with a checkpoint (nothing is changed then).
fn resumable_run<T: serde::de::DeserializeOwned>(dir: &Path, stage: &str, table: &str) -> Result<T> {
    use within_reach_stages::pipeline::files;
    let run = within_reach_stages::pipeline::stage_config(dir, stage, table)?;
    if dir.join(files::SUMMARY).exists() {
        bail!(
            "--resume {}: this run is finished ({} is there); nothing to resume, nothing was changed",
            dir.display(),
            files::SUMMARY
        );
    }
    if within_reach_learn::checkpoint::latest_checkpoint(&dir.join(files::CHECKPOINTS))?.is_none() {
        bail!(
            "--resume {}: no checkpoint there (the run was stopped before its first, which comes every \
             `checkpoint_every` episodes); nothing was changed: train it again into a new directory \
             (the same seed gives the same run)",
            dir.display()
        );
    }
    Ok(run)
}

/// Progress of a pipeline run: one bar per stage (or plain lines when quiet).
struct PipelineBars {
    quiet: bool,
    bar: Option<indicatif::ProgressBar>,
    total: usize,
    name: String,
}

impl PipelineBars {
    fn on(&mut self, p: within_reach_eval::run::Progress<'_>) {
        use within_reach_eval::run::Progress;
        match p {
            Progress::Stage { name, episodes } => {
                if let Some(b) = self.bar.take() {
                    b.finish_and_clear();
                }
                println!("{name}: {episodes} episodes");
                self.bar = Some(progress(episodes, self.quiet));
                self.total = episodes;
                self.name = name.to_string();
            }
            Progress::Episode { done, message } => {
                if let Some(b) = &self.bar {
                    b.set_position(done as u64);
                    b.set_message(message.clone());
                    if b.is_hidden() && done % (self.total / 10).max(1) == 0 {
                        println!("{}: episode {done}/{}: {message}", self.name, self.total);
                    }
                }
            }
            Progress::Warning(message) => match &self.bar {
                Some(b) if !b.is_hidden() => b.suspend(|| eprintln!("warning: {message}")),
                _ => eprintln!("warning: {message}"),
            },
            Progress::Evaluating => {
                if let Some(b) = self.bar.take() {
                    b.finish_and_clear();
                }
                println!(
                    "evaluating (held-out episodes, f_eta against the true fixation angles, the reachability map)"
                );
            }
        }
    }
}

fn print_summary(dir: &Path, s: &within_reach_eval::run::Summary) {
    println!("run {}:", dir.display());
    println!("  figure                                   this run    paper");
    println!(
        "  stage 1: fixation success, unseen objects {:>7.1}%    (ref. [11]: similar to seen)",
        100.0 * s.fixation_success_unseen
    );
    println!(
        "  stage 2: f_eta median error               {:>7.2} deg",
        s.f_eta_median_deg
    );
    println!(
        "  stage 3: reaching performance (last 10%)  {:>7.1}%    ~95%",
        100.0 * s.reaching_performance
    );
    println!(
        "  stage 3: reachability prediction error    {:>7.1}%    <10%",
        100.0 * s.reachability_prediction_error
    );
    println!(
        "  Fig. 5: IoU predicted / true reachable    {:>7.2}",
        s.reachability_map_iou
    );
    println!(
        "  episodes (stages 1/2/3): {}/{}/{}; wall time {:.0} s (training {:.0} + {:.0} + {:.0}, evaluation {:.0})",
        s.episodes_per_stage[0],
        s.episodes_per_stage[1],
        s.episodes_per_stage[2],
        s.wall_s,
        s.train_wall_s[0],
        s.train_wall_s[1],
        s.train_wall_s[2],
        s.eval_wall_s
    );
    println!(
        "  wrote summary.json, fig4.png/.svg/.csv, fig5.png/.svg/.csv in {}",
        dir.display()
    );
    if s.hand_eye_pairs < within_reach_eval::run::FEW_PAIRS {
        eprintln!(
            "warning: f_eta was fitted on {} stage-2 pairs only (fewer than {}): stage 3's figures rest on it",
            s.hand_eye_pairs,
            within_reach_eval::run::FEW_PAIRS
        );
    }
}

fn eval_options(preset: &str) -> within_reach_eval::run::EvalOptions {
    if preset == "tiny" {
        within_reach_eval::run::EvalOptions::tiny()
    } else {
        within_reach_eval::run::EvalOptions::default()
    }
}

fn run_pipeline(
    preset: &str,
    config: Option<&Path>,
    sets: &[String],
    seed: u64,
    runs: usize,
    out: &Path,
    quiet: bool,
) -> Result<()> {
    use within_reach_stages::pipeline::{PIPELINE_PRESETS, PipelineConfig, PipelineRun};
    if runs == 0 {
        bail!("--runs 0: expected at least one run");
    }
    let base = PipelineConfig::preset(preset).with_context(|| {
        format!(
            "--preset `{preset}`: unknown, expected one of {}",
            PIPELINE_PRESETS.join(", ")
        )
    })?;
    let pipeline = within_reach_stages::config::resolve(&base, config, sets)?;
    pipeline.validate()?;
    if out.join("config.toml").exists() || out.join("run-1").exists() {
        bail!(
            "--out {}: already holds a run; choose another directory (or `--resume {}` to continue it), nothing was changed",
            out.display(),
            out.display()
        );
    }
    let world = World::default_robot(SimConfig::default())?;
    let eval = eval_options(preset);
    let mut bars = PipelineBars {
        quiet,
        bar: None,
        total: 0,
        name: String::new(),
    };
    if runs == 1 {
        let run = PipelineRun { seed, pipeline };
        println!("within-reach run: preset {preset}, seed {seed}, into {}", out.display());
        let s = within_reach_eval::run::run_pipeline(out, &run, &world, &eval, &mut |p| bars.on(p))?;
        print_summary(out, &s);
        return Ok(());
    }
    let mut dirs = Vec::new();
    for k in 0..runs {
        let dir = out.join(format!("run-{}", k + 1));
        let run = PipelineRun {
            seed: seed + k as u64,
            pipeline: pipeline.clone(),
        };
        println!(
            "within-reach run {}/{runs}: preset {preset}, seed {}, into {}",
            k + 1,
            run.seed,
            dir.display()
        );
        let s = within_reach_eval::run::run_pipeline(&dir, &run, &world, &eval, &mut |p| bars.on(p))?;
        print_summary(&dir, &s);
        dirs.push(dir);
    }
    report(&dirs, out, None)
}

fn resume_run(dir: &Path, quiet: bool) -> Result<()> {
    let world = World::default_robot(SimConfig::default())?;
    if !dir.join("config.toml").exists() {
        bail!(
            "--resume {}: no config.toml there, not a run directory of `within-reach run`",
            dir.display()
        );
    }
    let mut bars = PipelineBars {
        quiet,
        bar: None,
        total: 0,
        name: String::new(),
    };
    println!("resuming {}", dir.display());
    let s = within_reach_eval::run::resume_pipeline(
        dir,
        &world,
        &within_reach_eval::run::EvalOptions::default(),
        &mut |p| bars.on(p),
    )?;
    print_summary(dir, &s);
    Ok(())
}

fn eval_run(dir: &Path, fast: bool) -> Result<()> {
    let world = World::default_robot(SimConfig::default())?;
    let opt = if fast {
        within_reach_eval::run::EvalOptions::tiny()
    } else {
        within_reach_eval::run::EvalOptions::default()
    };
    let s = within_reach_eval::run::evaluate_run(dir, &world, &opt)?;
    print_summary(dir, &s);
    Ok(())
}

fn report(runs: &[PathBuf], out: &Path, from_episode: Option<usize>) -> Result<()> {
    let figures = within_reach_eval::run::report(runs, out, from_episode)?;
    let pct = |v: f64| 100.0 * v;
    let mut header = format!(
        "{:<40} {:>20} {:>17}",
        "run", "reaching performance", "prediction error"
    );
    if let Some(k) = from_episode {
        header += &format!("   from episode {k}: {:>9} {:>10}", "reaching", "pred. err");
    }
    println!("{header}   (first two: last 10% of episodes)");
    for f in &figures {
        let mut line = format!(
            "{:<40} {:>19.1}% {:>16.1}%",
            f.dir.display(),
            pct(f.last10.reaching_performance),
            pct(f.last10.prediction_error)
        );
        if let Some(g) = &f.from {
            line += &format!(
                "   {:>16}{:>9.1}% {:>9.1}%",
                "",
                pct(g.reaching_performance),
                pct(g.prediction_error)
            );
        }
        println!("{line}");
    }
    let ci = |v: Vec<f64>| within_reach_eval::plot::mean_ci95(&v);
    let (pm, ph) = ci(figures.iter().map(|f| pct(f.last10.reaching_performance)).collect());
    let (em, eh) = ci(figures.iter().map(|f| pct(f.last10.prediction_error)).collect());
    let mut line = format!(
        "{:<40} {pm:>12.1} +- {ph:.1}% {em:>9.1} +- {eh:.1}%",
        format!("mean and 95% interval ({} runs)", figures.len())
    );
    if from_episode.is_some() {
        let from: Vec<_> = figures.iter().filter_map(|f| f.from).collect();
        let (qm, qh) = ci(from.iter().map(|g| pct(g.reaching_performance)).collect());
        let (rm, rh) = ci(from.iter().map(|g| pct(g.prediction_error)).collect());
        line += &format!("   {:>9}{qm:>7.1} +- {qh:.1}% {rm:>5.1} +- {rh:.1}%", "");
    }
    println!("{line}");
    println!("wrote fig4.png/.svg/.csv in {}", out.display());
    Ok(())
}

fn bench_reach(json: bool, preset: &str, episodes: usize, threads: Option<usize>) -> Result<()> {
    if episodes == 0 {
        bail!("--episodes 0: expected at least one episode");
    }
    if let Some(t) = threads
        && !(1..=64).contains(&t)
    {
        bail!("--threads {t}: expected 1 to 64");
    }
    let world = World::default_robot(SimConfig::default())?;
    let r = within_reach_eval::reach::bench_reach(&world, preset, episodes, threads, 1)?;
    if json {
        println!("{}", serde_json::to_string(&r)?);
        return Ok(());
    }
    let per_step_ms = 1e3 / r.steps_per_s;
    println!(
        "stage 3 loop, preset {}, {} update thread(s): {} episodes, {} steps in {:.1} s: {:.0} steps/s, {:.2} episodes/s",
        r.preset, r.threads, r.episodes, r.steps, r.wall_s, r.steps_per_s, r.episodes_per_s
    );
    println!(
        "  {:.0}% of the steps were backward actions (no transition, no update): {:.0} DDPG updates/s",
        100.0 * r.backward_share,
        r.updates_per_s
    );
    println!("  per step {per_step_ms:.3} ms; the parts alone:");
    // backward actions have no update: the update's share of the loop is its time at the
    // loop's update rate, not its time over a step's
    println!(
        "  DDPG update            {:>8.3} ms  ({:.0}% of the loop at {:.0} updates/s)",
        r.update_ms,
        100.0 * r.update_ms * r.updates_per_s / 1e3,
        r.updates_per_s
    );
    println!(
        "  arm step + contacts    {:>8.3} ms  ({:.0}%)",
        r.arm_step_us / 1e3,
        100.0 * r.arm_step_us / 1e3 / per_step_ms
    );
    println!(
        "  f_eta forward          {:>8.3} ms  ({:.0}%)",
        r.f_eta_us / 1e3,
        100.0 * r.f_eta_us / 1e3 / per_step_ms
    );
    let steps_per_episode = r.steps as f64 / r.episodes as f64;
    println!(
        "  fixation with pi_fix   {:>8.3} ms per episode ({:.0}% of an episode of {:.0} steps)",
        r.fixation_ms,
        100.0 * r.fixation_ms / (per_step_ms * steps_per_episode),
        steps_per_episode
    );
    Ok(())
}

fn render_episode(run_dir: &Path, out: &Path, seed: u64) -> Result<()> {
    let d3 = if run_dir.join("reach").join("config.toml").exists() {
        run_dir.join("reach")
    } else {
        run_dir.to_path_buf()
    };
    if out.exists() && !out.is_dir() {
        bail!("--out {}: exists and is not a directory", out.display());
    }
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let world = World::default_robot(SimConfig::default())?;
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
