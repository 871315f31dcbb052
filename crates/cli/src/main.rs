//! `within-reach`: argument parsing and dispatch only. Each command is one module of [`cmd`];
//! every rule and every computation lives in a library (`within-reach-run`, `-eval`, `-stages`).

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cmd;
mod common;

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

#[derive(Debug, Subcommand)]
enum Command {
    /// The whole pipeline: stage 1 -> 2 -> 3 into one run directory, then the evaluation
    /// (summary.json, Fig. 4, Fig. 5). With no options but --out: the quick preset.
    Run(cmd::run::Args),
    /// Seeds x a grid of settings: `--out DIR` writes a manifest of idempotent runs; `DIR
    /// --local` runs it here, `DIR --slurm` as a Slurm job array, `DIR --status` says where it is.
    Sweep(cmd::sweep::Args),
    /// Train one stage into a run directory.
    Train {
        #[command(subcommand)]
        stage: cmd::train::Stage,
    },
    /// Evaluate: `eval DIR` recomputes a pipeline run's summary and figures without retraining;
    /// `eval <stage> DIR` evaluates one stage's directory.
    #[command(args_conflicts_with_subcommands = true)]
    Eval(cmd::eval::Args),
    /// Merge several runs' stage-3 metrics into one Fig. 4 with 95% intervals.
    Report(cmd::report::Args),
    /// Render the scene: left.png and right.png (the robot's cameras) and overview.png; with
    /// --episode, an animated GIF of one reaching episode of a trained run.
    Render(cmd::render::Args),
    /// Speed figures.
    Bench {
        #[command(subcommand)]
        what: cmd::bench::What,
    },
    /// Validate a robot (URDF + roles) and simulator settings.
    Check(cmd::check::Args),
}

fn main() -> ExitCode {
    // a closed pipe (`within-reach check | head`) ends the process quietly, as it does other
    // Unix tools, instead of a panic on the next print
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of one signal before any thread is started
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(args) => cmd::run::run(args),
        Command::Sweep(args) => cmd::sweep::run(args),
        Command::Train { stage } => cmd::train::run(stage),
        Command::Eval(args) => cmd::eval::run(args),
        Command::Report(args) => cmd::report::run(args),
        Command::Render(args) => cmd::render::run(args),
        Command::Bench { what } => cmd::bench::run(what),
        Command::Check(args) => cmd::check::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let mut said = e.to_string();
            eprintln!("error: {said}");
            // the libraries' messages often quote their source already: say each cause once
            for cause in e.chain().skip(1) {
                let cause = cause.to_string();
                if !said.contains(&cause) {
                    eprintln!("  caused by: {cause}");
                    said.push_str(&cause);
                }
            }
            match e.downcast_ref::<common::Stopped>() {
                Some(s) => ExitCode::from(u8::try_from(128 + s.signal).unwrap_or(1)),
                None => ExitCode::FAILURE,
            }
        }
    }
}
