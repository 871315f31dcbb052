//! Sweeps (`within-reach sweep`): many seeds times the points of a grid of settings, one
//! `within-reach run` per seed and point, written as a manifest that runs anywhere: on this
//! machine (`--local`), as a Slurm job array (`--slurm`), or under any scheduler that runs one
//! line of a file per task.
//!
//! A sweep directory:
//!
//! | path | what |
//! |---|---|
//! | `sweep.toml` | what was asked ([`Sweep`]) |
//! | `config.toml` | a copy of the `--config` file, if one was given (the manifest reads it) |
//! | `manifest.txt` | one shell command per run, in order: `within-reach run --if-needed ... --out DIR/<group>/seed-N` |
//! | `<group>/seed-N/` | a run directory (`within-reach run`'s layout); `<group>` names the grid point |
//! | `logs/` | each task's output (`--local`: `<line>.log`; `--slurm`: `slurm-<job>_<task>.out`) |
//! | `slurm.sbatch` | with `--slurm`: the job array script |
//!
//! Each line is idempotent (`run --if-needed`): a finished run is left as it is and reported as
//! done, an unfinished one is resumed exactly, a missing one is started; the run directory's lock
//! makes two processes on one line safe (the second is refused and changes nothing).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use within_reach_stages::config::Preset;
use within_reach_stages::run_dir::{STAGE_DONE, files};

use crate::RunError;
use crate::lock::{Holder, live_holder};
use crate::pipeline::{RunRequest, prepare};

/// The file a sweep directory is recognised by.
pub const SWEEP_FILE: &str = "sweep.toml";
/// The manifest: one command per line.
pub const MANIFEST: &str = "manifest.txt";
/// A failed run's last error (written by `run --if-needed`, removed when it runs again).
pub const FAILED_FILE: &str = "failed.txt";

/// One axis of the grid: a key and its values (`--grid reach.n_upd=16,32`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Axis {
    pub key: String,
    pub values: Vec<String>,
}

impl Axis {
    /// `key=v1,v2,...`; a value may be a TOML array (`[1, 2]`): commas inside brackets or
    /// quotes do not split.
    pub fn parse(arg: &str) -> Result<Axis, RunError> {
        let what = || format!("--grid {arg}");
        let (key, values) = arg
            .split_once('=')
            .ok_or_else(|| RunError::refused(what(), "expected key=v1,v2,... (e.g. reach.n_upd=16,32)"))?;
        let (mut out, mut cur, mut depth, mut quoted) = (Vec::new(), String::new(), 0i32, false);
        for c in values.chars() {
            match c {
                '"' => quoted = !quoted,
                '[' if !quoted => depth += 1,
                ']' if !quoted => depth -= 1,
                ',' if !quoted && depth == 0 => {
                    out.push(std::mem::take(&mut cur).trim().to_string());
                    continue;
                }
                _ => {}
            }
            cur.push(c);
        }
        out.push(cur.trim().to_string());
        let key = key.trim().to_string();
        if key.is_empty() || out.iter().any(String::is_empty) {
            return Err(RunError::refused(
                what(),
                "a key and at least one non-empty value are needed",
            ));
        }
        let mut seen = std::collections::HashSet::new();
        if let Some(d) = out.iter().find(|v| !seen.insert(v.as_str())) {
            return Err(RunError::refused(what(), format!("value `{d}` is given twice")));
        }
        Ok(Axis { key, values: out })
    }
}

/// What a sweep asks for (`sweep.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sweep {
    pub preset: Preset,
    /// Whether the sweep directory holds a copy of a `--config` file (`config.toml`).
    pub config: bool,
    /// Seeds, both ends included.
    pub seeds: [u64; 2],
    pub grid: Vec<Axis>,
    /// `--set` overrides common to every run, before the grid's.
    pub sets: Vec<String>,
    /// The binary the manifest's lines call.
    pub binary: String,
}

/// One run of a sweep: its group (grid point), seed, directory and command line.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepRun {
    pub group: String,
    pub seed: u64,
    pub dir: PathBuf,
    /// The arguments after the binary.
    pub args: Vec<String>,
}

/// A group's name: its grid values (`reach.n_upd=16+reach.n_d=3000`), or `default` without a
/// grid. Characters that a file name or a shell would misread become `_`.
fn group_name(point: &[(String, String)]) -> String {
    if point.is_empty() {
        return "default".into();
    }
    point
        .iter()
        .map(|(k, v)| format!("{k}={v}"))
        .collect::<Vec<_>>()
        .join("+")
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "._=+-".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

impl Sweep {
    /// The grid's points, in order (the last axis varies fastest), each a list of `(key, value)`.
    pub fn points(&self) -> Vec<Vec<(String, String)>> {
        let mut points = vec![Vec::new()];
        for axis in &self.grid {
            points = points
                .into_iter()
                .flat_map(|p| {
                    axis.values.iter().map(move |v| {
                        let mut q = p.clone();
                        q.push((axis.key.clone(), v.clone()));
                        q
                    })
                })
                .collect();
        }
        points
    }

    /// Every run, group by group, seed by seed: the manifest's lines in order.
    pub fn runs(&self, dir: &Path) -> Vec<SweepRun> {
        let mut runs = Vec::new();
        for point in self.points() {
            let group = group_name(&point);
            for seed in self.seeds[0]..=self.seeds[1] {
                let out = dir.join(&group).join(format!("seed-{seed}"));
                let mut args = vec![
                    "run".to_string(),
                    "--if-needed".into(),
                    "--quiet".into(),
                    "--preset".into(),
                    self.preset.to_string(),
                ];
                if self.config {
                    args.extend(["--config".into(), dir.join(files::CONFIG).display().to_string()]);
                }
                for set in self
                    .sets
                    .iter()
                    .cloned()
                    .chain(point.iter().map(|(k, v)| format!("{k}={v}")))
                {
                    args.extend(["--set".into(), set]);
                }
                args.extend([
                    "--seed".into(),
                    seed.to_string(),
                    "--out".into(),
                    out.display().to_string(),
                ]);
                runs.push(SweepRun {
                    group: group.clone(),
                    seed,
                    dir: out,
                    args,
                });
            }
        }
        runs
    }

    /// The groups and their run directories, in order.
    pub fn groups(&self, dir: &Path) -> Vec<(String, Vec<PathBuf>)> {
        let mut groups: Vec<(String, Vec<PathBuf>)> = Vec::new();
        for r in self.runs(dir) {
            match groups.last_mut() {
                Some((g, dirs)) if *g == r.group => dirs.push(r.dir),
                _ => groups.push((r.group, vec![r.dir])),
            }
        }
        groups
    }
}

/// `arg` quoted for a POSIX shell where it needs it.
pub fn shell_quote(arg: &str) -> String {
    if !arg.is_empty()
        && arg
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "/._=+-,:@%".contains(c))
    {
        arg.to_string()
    } else {
        format!("'{}'", arg.replace('\'', r"'\''"))
    }
}

fn io(path: &Path, context: &str) -> impl FnOnce(std::io::Error) -> RunError {
    let (path, context) = (path.to_path_buf(), context.to_string());
    move |source| RunError::Io { path, context, source }
}

/// Writes a new sweep into `dir`: checks every run's config first (nothing is written when one is
/// refused), copies `config` in, writes `sweep.toml` and `manifest.txt`. Refused if `dir` already
/// holds a sweep or a run.
pub fn create(dir: &Path, sweep: &Sweep, config: Option<&Path>) -> Result<Vec<SweepRun>, RunError> {
    let what = format!("sweep --out {}", dir.display());
    if dir.join(SWEEP_FILE).exists() || dir.join(files::CONFIG).exists() {
        return Err(RunError::refused(
            what,
            format!(
                "already holds a sweep or a run; `within-reach sweep {} --local` (or --slurm) runs it, \
                 nothing was changed",
                dir.display()
            ),
        ));
    }
    if sweep.seeds[0] > sweep.seeds[1] {
        return Err(RunError::refused(
            format!("--seeds {}..{}", sweep.seeds[0], sweep.seeds[1]),
            "the first seed must not be above the last",
        ));
    }
    if let Some(axis) = sweep
        .grid
        .iter()
        .enumerate()
        .find_map(|(i, a)| sweep.grid[..i].iter().any(|b| b.key == a.key).then_some(a))
    {
        return Err(RunError::refused(
            format!("--grid {}", axis.key),
            "the key has two axes",
        ));
    }
    // every point's config resolves and validates before anything is written
    for point in sweep.points() {
        let sets: Vec<String> = sweep
            .sets
            .iter()
            .cloned()
            .chain(point.iter().map(|(k, v)| format!("{k}={v}")))
            .collect();
        prepare(&RunRequest {
            preset: sweep.preset,
            config,
            sets: &sets,
            seed: sweep.seeds[0],
            runs: 1,
        })
        .map_err(|e| RunError::refused(format!("grid point {}", group_name(&point)), e.to_string()))?;
    }
    std::fs::create_dir_all(dir).map_err(io(dir, "cannot create the sweep directory"))?;
    // the manifest's paths are absolute: its lines run from any directory, on any node
    let dir = &std::fs::canonicalize(dir).map_err(io(dir, "cannot resolve the sweep directory"))?;
    if let Some(c) = config {
        let to = dir.join(files::CONFIG);
        std::fs::copy(c, &to).map_err(io(c, "cannot copy the --config file into the sweep"))?;
    }
    let text = toml::to_string_pretty(sweep).expect("a sweep serialises");
    within_reach_learn::checkpoint::atomic_write(&dir.join(SWEEP_FILE), text.as_bytes())?;
    let runs = sweep.runs(dir);
    let mut manifest = String::new();
    for r in &runs {
        let line: Vec<String> = std::iter::once(&sweep.binary)
            .chain(&r.args)
            .map(|a| shell_quote(a))
            .collect();
        manifest.push_str(&line.join(" "));
        manifest.push('\n');
    }
    within_reach_learn::checkpoint::atomic_write(&dir.join(MANIFEST), manifest.as_bytes())?;
    Ok(runs)
}

/// The sweep in `dir` and its runs.
pub fn load(dir: &Path) -> Result<(Sweep, Vec<SweepRun>), RunError> {
    let path = dir.join(SWEEP_FILE);
    if !path.exists() {
        return Err(RunError::refused(
            dir.display().to_string(),
            format!("no {SWEEP_FILE} there, not a sweep directory (`within-reach sweep --out DIR ...` writes one)"),
        ));
    }
    let text = std::fs::read_to_string(&path).map_err(io(&path, "cannot read"))?;
    let sweep: Sweep =
        toml::from_str(&text).map_err(|e| RunError::refused(path.display().to_string(), e.to_string()))?;
    let runs = sweep.runs(dir);
    Ok((sweep, runs))
}

/// Where a run of a sweep stands.
#[derive(Debug, Clone, PartialEq)]
pub enum RunState {
    /// Its `summary.json` is there and its stages are finished.
    Done,
    /// A live process holds its lock.
    Running(Holder),
    /// It failed: the last line of its error.
    Failed(String),
    /// Started, not finished, nothing working in it (killed, stopped, preempted).
    Unfinished,
    /// Not started.
    Missing,
}

impl RunState {
    pub fn name(&self) -> &'static str {
        match self {
            RunState::Done => "done",
            RunState::Running(_) => "running",
            RunState::Failed(_) => "failed",
            RunState::Unfinished => "unfinished",
            RunState::Missing => "missing",
        }
    }
}

/// Whether the run in `dir` is finished (its summary and its three stages).
pub fn finished(dir: &Path) -> bool {
    dir.join(files::SUMMARY).exists() && STAGE_DONE.iter().all(|(s, done)| dir.join(s).join(done).exists())
}

/// The state of the run in `dir`.
pub fn state(dir: &Path) -> RunState {
    if finished(dir) {
        return RunState::Done;
    }
    if let Some(h) = live_holder(dir) {
        return RunState::Running(h);
    }
    if let Ok(text) = std::fs::read_to_string(dir.join(FAILED_FILE)) {
        let last = text.lines().rev().find(|l| !l.trim().is_empty()).unwrap_or("").trim();
        return RunState::Failed(last.to_string());
    }
    if dir.join(files::CONFIG).exists() || dir.exists() {
        return RunState::Unfinished;
    }
    RunState::Missing
}

/// What [`run_local`] reports as it goes.
pub enum LocalEvent<'a> {
    Started {
        line: usize,
        run: &'a SweepRun,
    },
    Ended {
        line: usize,
        run: &'a SweepRun,
        code: Option<i32>,
    },
}

/// Runs the manifest of the sweep in `dir` on this machine, `workers` lines at a time, each line
/// a child process of `exe` (`within-reach`) with `RAYON_NUM_THREADS = threads` (the pool its
/// update threads share; a run's numbers do not depend on it) and its output appended to
/// `logs/<line>.log`. A stop request ([`within_reach_learn::stop`], SIGINT or SIGTERM) starts no
/// new line and passes SIGTERM to the running ones, which stop at an episode boundary with a
/// checkpoint (`sweep --local` again resumes them). Returns each line's exit code in order
/// (`None`: not started, or ended by a signal).
pub fn run_local(
    dir: &Path,
    exe: &Path,
    workers: usize,
    threads: usize,
    on_event: &mut dyn FnMut(LocalEvent<'_>),
) -> Result<Vec<Option<i32>>, RunError> {
    let (_, runs) = load(dir)?;
    if workers == 0 || threads == 0 {
        return Err(RunError::refused("--workers/--threads", "must be at least 1"));
    }
    let logs = dir.join("logs");
    std::fs::create_dir_all(&logs).map_err(io(&logs, "cannot create the logs directory"))?;
    let mut codes = vec![None; runs.len()];
    let mut running: Vec<(usize, std::process::Child)> = Vec::new();
    let mut next = 0;
    let mut forwarded = false;
    loop {
        let stop = within_reach_learn::stop::requested().is_some();
        if stop && !forwarded {
            for (_, c) in &running {
                let _ = std::process::Command::new("kill")
                    .args(["-TERM", &c.id().to_string()])
                    .status();
            }
            forwarded = true;
        }
        while !stop && running.len() < workers && next < runs.len() {
            let log_path = logs.join(format!("{next}.log"));
            let log = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(&log_path)
                .map_err(io(&log_path, "cannot open the log"))?;
            let err = log.try_clone().map_err(io(&log_path, "cannot open the log"))?;
            let child = std::process::Command::new(exe)
                .args(&runs[next].args)
                .env("RAYON_NUM_THREADS", threads.to_string())
                .stdin(std::process::Stdio::null())
                .stdout(log)
                .stderr(err)
                .spawn()
                .map_err(io(exe, "cannot start"))?;
            on_event(LocalEvent::Started {
                line: next,
                run: &runs[next],
            });
            running.push((next, child));
            next += 1;
        }
        if running.is_empty() {
            break;
        }
        let mut k = 0;
        while k < running.len() {
            match running[k].1.try_wait() {
                Ok(Some(status)) => {
                    let (line, _) = running.swap_remove(k);
                    codes[line] = status.code();
                    on_event(LocalEvent::Ended {
                        line,
                        run: &runs[line],
                        code: status.code(),
                    });
                }
                Ok(None) => k += 1,
                Err(e) => return Err(io(dir, "cannot wait for a run")(e)),
            }
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    Ok(codes)
}

/// What `sweep --slurm` asks of the cluster.
#[derive(Debug, Clone, Default)]
pub struct SlurmOptions {
    pub partition: Option<String>,
    /// `--time` (e.g. `02:00:00`).
    pub time: Option<String>,
    pub cpus_per_task: usize,
    /// At most this many tasks at once (`--array=...%M`).
    pub max_running: Option<usize>,
}

/// The `sbatch` script of the sweep in `dir` (`dir/slurm.sbatch`): a job array with one task
/// per manifest line, requeued on preemption or node failure, each task's output in
/// `logs/slurm-<job>_<task>.out`. Slurm sends SIGTERM 120 s before the time limit (and before a
/// preemption kills): the run stops at an episode boundary with its checkpoint, and the requeued
/// task resumes it.
pub fn write_slurm(dir: &Path, opts: &SlurmOptions) -> Result<PathBuf, RunError> {
    let (_, runs) = load(dir)?;
    if opts.cpus_per_task == 0 {
        return Err(RunError::refused("--cpus-per-task", "must be at least 1"));
    }
    let dir = std::fs::canonicalize(dir).map_err(io(dir, "cannot resolve the sweep directory"))?;
    let logs = dir.join("logs");
    std::fs::create_dir_all(&logs).map_err(io(&logs, "cannot create the logs directory"))?;
    let name = dir
        .file_name()
        .map_or("sweep".into(), |n| n.to_string_lossy().to_string());
    let mut s = String::from("#!/bin/bash\n");
    s.push_str(&format!(
        "#SBATCH --job-name={}\n",
        shell_quote(&format!("within-reach-{name}"))
    ));
    let array = match opts.max_running {
        Some(m) => format!("0-{}%{m}", runs.len().saturating_sub(1)),
        None => format!("0-{}", runs.len().saturating_sub(1)),
    };
    s.push_str(&format!("#SBATCH --array={array}\n"));
    s.push_str(&format!("#SBATCH --cpus-per-task={}\n", opts.cpus_per_task));
    if let Some(p) = &opts.partition {
        s.push_str(&format!("#SBATCH --partition={}\n", shell_quote(p)));
    }
    if let Some(t) = &opts.time {
        s.push_str(&format!("#SBATCH --time={}\n", shell_quote(t)));
    }
    s.push_str("#SBATCH --requeue\n#SBATCH --open-mode=append\n#SBATCH --signal=B:TERM@120\n");
    s.push_str(&format!(
        "#SBATCH --output={}\n",
        shell_quote(&logs.join("slurm-%A_%a.out").display().to_string())
    ));
    s.push_str(&format!(
        "# One line of the manifest per task: each is idempotent (`run --if-needed`), so a requeued\n\
         # or repeated task resumes or leaves its run as it is.\n\
         set -u\n\
         export RAYON_NUM_THREADS=\"${{SLURM_CPUS_PER_TASK:-1}}\"\n\
         line=$(sed -n \"$((SLURM_ARRAY_TASK_ID + 1))p\" {})\n\
         echo \"task $SLURM_ARRAY_TASK_ID on $(hostname) (restart ${{SLURM_RESTART_COUNT:-0}}): $line\"\n\
         eval \"exec $line\"\n",
        shell_quote(&dir.join(MANIFEST).display().to_string())
    ));
    let path = dir.join("slurm.sbatch");
    within_reach_learn::checkpoint::atomic_write(&path, s.as_bytes())?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_values_split_on_top_level_commas_only() {
        let a = Axis::parse("reach.n_upd=16, 32").unwrap();
        assert_eq!(a.values, ["16", "32"]);
        let a = Axis::parse("fixation.noise.sigma=[0.1, 0.1, 0.1],[0.2,0.2,0.2]").unwrap();
        assert_eq!(a.values, ["[0.1, 0.1, 0.1]", "[0.2,0.2,0.2]"]);
        let a = Axis::parse("reach.name=\"a,b\",c").unwrap();
        assert_eq!(a.values, ["\"a,b\"", "c"]);
        assert!(Axis::parse("reach.n_upd").is_err());
        assert!(Axis::parse("reach.n_upd=1,,2").is_err());
        assert!(Axis::parse("reach.n_upd=1,1").is_err());
    }

    #[test]
    fn a_grid_is_every_point_and_each_seed_of_it_once() {
        let s = Sweep {
            preset: Preset::Tiny,
            config: false,
            seeds: [3, 4],
            grid: vec![Axis::parse("a.x=1,2").unwrap(), Axis::parse("a.y=u,v,w").unwrap()],
            sets: vec!["b=1".into()],
            binary: "within-reach".into(),
        };
        let runs = s.runs(Path::new("d"));
        assert_eq!(runs.len(), 2 * 3 * 2);
        let dirs: std::collections::HashSet<_> = runs.iter().map(|r| r.dir.clone()).collect();
        assert_eq!(dirs.len(), runs.len(), "one directory per run");
        assert_eq!(runs[0].dir, Path::new("d/a.x=1+a.y=u/seed-3"));
        let r = &runs[3];
        assert_eq!(r.group, "a.x=1+a.y=v");
        assert_eq!(r.seed, 4);
        let args = r.args.join(" ");
        assert!(args.contains("--set b=1 --set a.x=1 --set a.y=v --seed 4"), "{args}");
        assert_eq!(s.groups(Path::new("d")).len(), 6);
        assert_eq!(shell_quote("a b'c"), "'a b'\\''c'");
        assert_eq!(shell_quote("reach.n_d=3"), "reach.n_d=3");
        assert_eq!(shell_quote("[1, 2]"), "'[1, 2]'");
    }
}
