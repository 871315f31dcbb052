//! What several commands share: the robot's arguments, presets, progress bars.

use std::path::PathBuf;

use anyhow::{Context, Result};
use within_reach_run::Progress;
use within_reach_sim::{RobotFiles, SimConfig, World};
use within_reach_stages::config::Preset;

/// Which robot: a folder (its URDF, `roles.toml`, its meshes) or a URDF file; the built-in one by
/// default.
#[derive(Debug, clap::Args)]
pub struct BodyArgs {
    /// Robot: a folder holding one URDF and its roles.toml (e.g. assets/robots/within-reach), or
    /// a URDF file (its roles: --roles, else roles.toml beside it). Default: the built-in robot
    /// (assets/robots/within-reach, compiled in). A run keeps a copy in DIR/robot, which later
    /// commands on it use.
    #[arg(long, global = true)]
    pub robot: Option<PathBuf>,
    /// Roles file (TOML) naming the URDF's head, arm, cameras, palm and touch areas and the
    /// postures chosen for the robot, when it is not the robot folder's roles.toml.
    #[arg(long, requires = "robot", global = true)]
    pub roles: Option<PathBuf>,
}

impl BodyArgs {
    /// The robot asked for, read (not yet checked), or `None` for the default.
    pub fn asked(&self) -> Result<Option<RobotFiles>> {
        self.robot
            .as_deref()
            .map(|p| RobotFiles::load(p, self.roles.as_deref()))
            .transpose()
            .map_err(Into::into)
    }

    /// The world a new run or stage trains in: the robot asked for, or the built-in one, with
    /// the default simulator settings.
    pub fn new_world(&self) -> Result<World> {
        let files = self.asked()?.unwrap_or_else(RobotFiles::builtin);
        Ok(World::from_robot(files, SimConfig::default())?)
    }

    /// The world to continue or evaluate the run or stage `dir` in: its own robot (refused if
    /// `--robot` names another).
    pub fn world_of(&self, dir: &std::path::Path) -> Result<World> {
        Ok(within_reach_stages::run_robot::world_of(dir, self.asked()?.as_ref())?)
    }
}

/// Where the robot comes from, and the simulator's settings: for the commands that look at a
/// robot rather than train it (`render`, `bench sim`, `check`).
#[derive(Debug, clap::Args)]
pub struct RobotArgs {
    #[command(flatten)]
    pub body: BodyArgs,
    /// Simulator settings (TOML; see `SimConfig`).
    #[arg(long)]
    pub sim_config: Option<PathBuf>,
}

/// The world of `args`, its cameras `size` (width, height) if given.
pub fn load_world(args: &RobotArgs, size: Option<(usize, usize)>) -> Result<World> {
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
    let files = args.body.asked()?.unwrap_or_else(RobotFiles::builtin);
    Ok(World::from_robot(files, config)?)
}

/// What a run or a stage is trained with: a preset, a file over it, `--set` over both.
#[derive(Debug, clap::Args)]
pub struct ConfigArgs {
    /// Preset: quick (default), paper (Tables I-III for stage 3, longer stages 1-2), tiny
    /// (seconds, for tests).
    #[arg(long, default_value = "quick", value_parser = parse_preset)]
    pub preset: Preset,
    /// Config file (TOML) over the preset: for `run`, any of the tables `[fixation]`,
    /// `[hand_eye]`, `[reach]`; for `train`, the stage's keys at the top level or in the stage's
    /// table (`[fixation]`, ...). A run or stage directory's config.toml is read as it is (its
    /// seed is ignored: use --seed).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Override one key, e.g. `--set reach.episodes=2000` (`run`), `--set episodes=2000 --set
    /// reward=oracle` (`train fixation`).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
}

/// `--preset NAME`.
pub fn parse_preset(s: &str) -> Result<Preset, String> {
    s.parse()
        .map_err(|e: within_reach_stages::config::ConfigError| e.to_string())
}

/// A progress bar over `n` episodes (hidden when quiet: plain lines then).
fn progress_bar(n: usize, quiet: bool) -> indicatif::ProgressBar {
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

/// The progress of a run on the terminal: one bar per stage, or, when quiet, a plain line every
/// 10% of a stage's episodes.
pub struct Bars {
    quiet: bool,
    bar: Option<indicatif::ProgressBar>,
    total: usize,
    name: String,
}

impl Bars {
    pub fn new(quiet: bool) -> Self {
        Bars {
            quiet,
            bar: None,
            total: 0,
            name: String::new(),
        }
    }

    /// Starts a stage of `episodes` episodes named `name`, without announcing it.
    pub fn start(&mut self, name: &str, episodes: usize) {
        if let Some(b) = self.bar.take() {
            b.finish_and_clear();
        }
        self.bar = Some(progress_bar(episodes, self.quiet));
        self.total = episodes;
        self.name = name.to_string();
    }

    /// Clears the bar of the stage that ran.
    pub fn finish(&mut self) {
        if let Some(b) = self.bar.take() {
            b.finish_and_clear();
        }
    }

    pub fn on(&mut self, p: Progress<'_>) {
        match p {
            Progress::Stage { name, episodes } => {
                self.finish();
                println!("{name}: {episodes} episodes");
                self.start(name, episodes);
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
                self.finish();
                println!(
                    "evaluating (held-out episodes, f_eta against the true fixation angles, the reachability map)"
                );
            }
        }
    }
}

/// A training command stopped by SIGINT or SIGTERM at an episode boundary, its checkpoint
/// written: the process exits with 128 + the signal's number.
#[derive(Debug)]
pub struct Stopped {
    pub signal: i32,
    pub resume: String,
}

impl std::fmt::Display for Stopped {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "stopped by {} at an episode boundary; the checkpoint is written: `{}` continues exactly",
            within_reach_learn::stop::signal_name(self.signal),
            self.resume
        )
    }
}

impl std::error::Error for Stopped {}

/// For the training commands: SIGINT and SIGTERM (what a cluster sends before it kills) ask the
/// training loops to stop at the next episode boundary, after writing a checkpoint; a second
/// signal ends the process at once (what is on disk stays whole: every write is atomic).
pub fn stop_on_signals() {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) else {
        eprintln!("warning: cannot handle SIGINT/SIGTERM; Ctrl-C stops at once (the run still resumes)");
        return;
    };
    std::thread::spawn(move || {
        for sig in signals.forever() {
            let name = within_reach_learn::stop::signal_name(sig);
            if within_reach_learn::stop::requested().is_some() {
                eprintln!("\n{name} again: stopping now");
                std::process::exit(128 + sig);
            }
            within_reach_learn::stop::request(sig);
            eprintln!(
                "\n{name}: stopping after this episode, once its checkpoint is written ({name} again stops at once)"
            );
        }
    });
}

/// `e` as a [`Stopped`] (with the command that resumes) when a training loop stopped on a
/// signal; otherwise `e` as it is.
pub fn stopped_or(e: within_reach_run::RunError, resume: impl FnOnce() -> String) -> anyhow::Error {
    match within_reach_learn::stop::requested() {
        Some(signal) if e.is_stop() => Stopped {
            signal,
            resume: resume(),
        }
        .into(),
        _ => e.into(),
    }
}
