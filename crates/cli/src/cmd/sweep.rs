//! `within-reach sweep`: seeds times a grid of settings as a manifest of idempotent runs, run on
//! this machine, as a Slurm job array, or under any scheduler; its status.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use within_reach_run::sweep::{self, Axis, LocalEvent, RunState, SlurmOptions, Sweep};

use crate::common::parse_preset;
use within_reach_stages::config::Preset;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// A sweep directory (written by `sweep --out`), to run (`--local`, `--slurm`) or look at
    /// (`--status`).
    #[arg(conflicts_with = "out")]
    dir: Option<PathBuf>,
    /// Write a new sweep here: sweep.toml and manifest.txt (one `within-reach run --if-needed`
    /// per seed and grid point, into DIR/<group>/seed-N).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Preset of every run.
    #[arg(long, default_value = "quick", value_parser = parse_preset, requires = "out")]
    preset: Preset,
    /// Config file over the preset (as `run --config`), copied into the sweep.
    #[arg(long, requires = "out")]
    config: Option<PathBuf>,
    /// Seeds, both ends included: `1..5`, or one seed.
    #[arg(long, default_value = "1..5", requires = "out")]
    seeds: String,
    /// One axis of the grid: `key=v1,v2,...` (repeat for more axes; every combination is a group).
    #[arg(long, value_name = "KEY=V1,V2", requires = "out")]
    grid: Vec<String>,
    /// An override common to every run (as `run --set`).
    #[arg(long = "set", value_name = "KEY=VALUE", requires = "out")]
    sets: Vec<String>,
    /// Run the manifest on this machine, --workers lines at a time.
    #[arg(long, requires = "dir", conflicts_with_all = ["slurm", "status"])]
    local: bool,
    /// Lines run at once with --local.
    #[arg(long, default_value_t = 1, requires = "local")]
    workers: usize,
    /// Threads of each run's pool with --local (default: the cores shared among the workers).
    #[arg(long, requires = "local")]
    threads: Option<usize>,
    /// Write DIR/slurm.sbatch, a job array of the manifest (and submit it with --submit).
    #[arg(long, requires = "dir", conflicts_with = "status")]
    slurm: bool,
    #[arg(long, requires = "slurm")]
    partition: Option<String>,
    /// Time limit of each task (Slurm's --time, e.g. 01:00:00).
    #[arg(long, requires = "slurm")]
    time: Option<String>,
    #[arg(long, default_value_t = 2, requires = "slurm")]
    cpus_per_task: usize,
    /// At most this many tasks at once.
    #[arg(long, requires = "slurm")]
    max_running: Option<usize>,
    /// Submit the script with sbatch.
    #[arg(long, requires = "slurm")]
    submit: bool,
    /// Done, running, unfinished, failed and missing runs, per group.
    #[arg(long, requires = "dir")]
    status: bool,
}

fn parse_seeds(s: &str) -> Result<[u64; 2]> {
    let bad = || format!("--seeds `{s}`: expected A..B (both included) or one seed, e.g. 1..5");
    let (a, b) = s.split_once("..").unwrap_or((s, s));
    let a: u64 = a.trim().parse().with_context(bad)?;
    let b: u64 = b.trim().parse().with_context(bad)?;
    if a > b {
        bail!("{}", bad());
    }
    Ok([a, b])
}

pub fn run(args: Args) -> Result<()> {
    if let Some(out) = &args.out {
        let sweep = Sweep {
            preset: args.preset,
            config: args.config.is_some(),
            seeds: parse_seeds(&args.seeds)?,
            grid: args
                .grid
                .iter()
                .map(|g| Axis::parse(g).map_err(anyhow::Error::from))
                .collect::<Result<_>>()?,
            sets: args.sets.clone(),
            binary: std::env::current_exe()
                .context("cannot find this program's path for the manifest")?
                .display()
                .to_string(),
        };
        let runs = sweep::create(out, &sweep, args.config.as_deref())?;
        let groups = sweep.groups(out);
        println!(
            "wrote {} runs ({} groups x {} seeds) into {}: {}, {}",
            runs.len(),
            groups.len(),
            sweep.seeds[1] - sweep.seeds[0] + 1,
            out.display(),
            sweep::SWEEP_FILE,
            sweep::MANIFEST
        );
        println!(
            "next: `within-reach sweep {0} --local --workers K`, or `within-reach sweep {0} --slurm --submit`",
            out.display()
        );
        return Ok(());
    }
    let Some(dir) = &args.dir else {
        bail!("expected `sweep --out DIR ...` (a new sweep) or `sweep DIR --local|--slurm|--status`");
    };
    if args.local {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let threads = args.threads.unwrap_or((cores / args.workers.max(1)).max(1));
        if args.workers * threads > cores && args.threads.is_none() {
            eprintln!(
                "warning: {} workers on {cores} cores: each has 1 thread and they share the cores",
                args.workers
            );
        }
        crate::common::stop_on_signals();
        let (_, runs) = sweep::load(dir)?;
        println!(
            "{} runs, {} at a time, {threads} thread(s) each; logs in {}",
            runs.len(),
            args.workers,
            dir.join("logs").display()
        );
        let n = runs.len();
        let codes = sweep::run_local(
            dir,
            &std::env::current_exe()?,
            args.workers,
            threads,
            &mut |e| match e {
                LocalEvent::Started { line, run } => println!("[{}/{n}] start {}", line + 1, run.dir.display()),
                LocalEvent::Ended { line, run, code } => println!(
                    "[{}/{n}] {} {}",
                    line + 1,
                    match code {
                        Some(0) => "done".to_string(),
                        Some(c) => format!("exit {c}"),
                        None => "ended by a signal".into(),
                    },
                    run.dir.display()
                ),
            },
        )?;
        let failed = codes.iter().filter(|c| !matches!(c, Some(0))).count();
        if failed > 0 {
            bail!(
                "{failed} of {n} runs did not finish; `within-reach sweep {} --status` says which and why",
                dir.display()
            );
        }
        return Ok(());
    }
    if args.slurm {
        let script = sweep::write_slurm(
            dir,
            &SlurmOptions {
                partition: args.partition.clone(),
                time: args.time.clone(),
                cpus_per_task: args.cpus_per_task,
                max_running: args.max_running,
            },
        )?;
        println!("wrote {}", script.display());
        if args.submit {
            let o = std::process::Command::new("sbatch")
                .arg(&script)
                .output()
                .context("cannot run sbatch (is Slurm's client installed and SLURM_CONF set?)")?;
            print!("{}", String::from_utf8_lossy(&o.stdout));
            if !o.status.success() {
                bail!(
                    "sbatch refused the script: {}",
                    String::from_utf8_lossy(&o.stderr).trim()
                );
            }
        } else {
            println!("submit it with `sbatch {}`", script.display());
        }
        return Ok(());
    }
    if args.status {
        return status(dir);
    }
    bail!(
        "`sweep {}`: say what to do: --local, --slurm or --status",
        dir.display()
    )
}

fn status(dir: &std::path::Path) -> Result<()> {
    let (sweep, _) = sweep::load(dir)?;
    let names = ["done", "running", "unfinished", "failed", "missing"];
    println!(
        "{:<40} {:>6} {:>8} {:>11} {:>7} {:>8}",
        "group", names[0], names[1], names[2], names[3], names[4]
    );
    let mut total = [0usize; 5];
    let mut notes = Vec::new();
    for (group, dirs) in sweep.groups(dir) {
        let mut count = [0usize; 5];
        for d in &dirs {
            let st = sweep::state(d);
            let k = names.iter().position(|n| *n == st.name()).expect("a state name");
            count[k] += 1;
            match st {
                RunState::Failed(last) => notes.push(format!("failed  {}: {last}", d.display())),
                RunState::Running(h) => notes.push(format!("running {}: {}", d.display(), h.describe())),
                _ => {}
            }
        }
        for (t, c) in total.iter_mut().zip(count) {
            *t += c;
        }
        println!(
            "{:<40} {:>6} {:>8} {:>11} {:>7} {:>8}",
            group, count[0], count[1], count[2], count[3], count[4]
        );
    }
    println!(
        "{:<40} {:>6} {:>8} {:>11} {:>7} {:>8}",
        "all", total[0], total[1], total[2], total[3], total[4]
    );
    for n in notes {
        println!("{n}");
    }
    Ok(())
}
