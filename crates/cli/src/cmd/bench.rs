//! `within-reach bench`: the speed figures of BENCHMARKS.md.

use anyhow::{Result, bail};
use within_reach_stages::config::Preset;

use crate::common::{RobotArgs, load_world, parse_preset};

#[derive(Debug, clap::Subcommand)]
pub enum What {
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
        #[arg(long, default_value = "paper", value_parser = parse_preset)]
        preset: Preset,
        /// Episodes timed.
        #[arg(long, default_value_t = 100)]
        episodes: usize,
        /// Threads of the DDPG update (`reach.ddpg.threads`: 2 splits the batch in halves;
        /// default: the preset's, 2 for paper, 1 for quick).
        #[arg(long)]
        threads: Option<usize>,
        #[command(flatten)]
        robot: RobotArgs,
    },
}

pub fn run(what: What) -> Result<()> {
    match what {
        What::Sim { json, seconds, robot } => bench_sim(json, seconds, &robot),
        What::Learn { json, iters, fast_only } => bench_learn(json, iters, fast_only),
        What::Reach {
            json,
            preset,
            episodes,
            threads,
            robot,
        } => bench_reach(json, preset, episodes, threads, &robot),
    }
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

fn bench_reach(json: bool, preset: Preset, episodes: usize, threads: Option<usize>, robot: &RobotArgs) -> Result<()> {
    if episodes == 0 {
        bail!("--episodes 0: expected at least one episode");
    }
    if let Some(t) = threads
        && !(1..=64).contains(&t)
    {
        bail!("--threads {t}: expected 1 to 64");
    }
    let world = load_world(robot, None)?;
    let r = within_reach_run::bench::bench_reach(&world, preset, episodes, threads, 1)?;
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
