//! What a hostile but fair user meets: one process per run directory, a stop by signal that
//! resumes exactly, corrupted or torn files refused by name, sizes beyond the machine refused
//! before anything is created.
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_within-reach"))
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("the binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// Every file under `dir`, relative, sorted.
fn files_of(dir: &Path) -> Vec<PathBuf> {
    fn walk(root: &Path, d: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                out.push(p.strip_prefix(root).unwrap().to_path_buf());
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out.sort();
    out
}

/// A file's content with what the clock measured left out: the wall-time column of a
/// metrics.csv (named `wall_s`), and the keys of a summary.json naming a wall time or a speed.
fn without_clock(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    let name = path.file_name().unwrap().to_string_lossy();
    if name == "metrics.csv" {
        let wall = text.lines().next().unwrap().split(',').position(|c| c == "wall_s");
        return text
            .lines()
            .map(|l| {
                l.split(',')
                    .enumerate()
                    .filter(|(i, _)| Some(*i) != wall)
                    .map(|(_, c)| c)
                    .collect::<Vec<_>>()
                    .join(",")
            })
            .collect::<Vec<_>>()
            .join("\n");
    }
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v.as_object_mut()
        .unwrap()
        .retain(|k, _| !k.contains("wall") && !k.ends_with("per_s"));
    v.to_string()
}

fn wait_for(what: &str, mut ok: impl FnMut() -> bool) {
    let start = Instant::now();
    while !ok() {
        assert!(start.elapsed() < Duration::from_secs(120), "waited too long for {what}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

const RUN: [&str; 6] = [
    "--preset",
    "tiny",
    "--set",
    "fixation.episodes=200",
    "--set",
    "reach.episodes=8",
];

#[test]
fn one_process_per_run_directory_and_a_signal_stops_a_run_that_resumes_exactly() {
    let tmp = tempfile::tempdir().unwrap();
    let (dir, straight) = (tmp.path().join("run"), tmp.path().join("straight"));
    let child = bin()
        .args(["run", "--quiet", "--out", s(&dir)])
        .args(RUN)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id().to_string();
    // in stage 1's episodes
    let metrics = dir.join("fixation/metrics.csv");
    wait_for("stage 1's episodes", || {
        std::fs::read_to_string(&metrics).is_ok_and(|t| t.lines().count() > 5)
    });
    // a second process on the same directory is refused, naming the holder; nothing changes
    for args in [
        vec!["run", "--preset", "tiny", "--out", s(&dir)],
        vec!["run", "--resume", s(&dir)],
        vec!["eval", s(&dir)],
    ] {
        let o = run(&args);
        assert!(!o.status.success(), "{args:?} went ahead");
        let e = stderr(&o);
        assert!(
            e.contains("already holds a run") || e.contains(&format!("process {pid}")),
            "{args:?}: {e}"
        );
    }
    let fix = dir.join("fixation");
    let o = run(&["train", "fixation", "--resume", s(&fix)]);
    assert!(
        !o.status.success() && stderr(&o).contains(&format!("process {pid}")),
        "{}",
        stderr(&o)
    );
    // SIGINT: the run stops at an episode boundary, says how to resume, exits 128 + 2
    assert!(Command::new("kill").args(["-INT", &pid]).status().unwrap().success());
    let out = child.wait_with_output().unwrap();
    let e = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{e}");
    assert!(
        e.contains("SIGINT") && e.contains(&format!("within-reach run --resume {}", dir.display())),
        "{e}"
    );
    assert!(!dir.join("lock").exists(), "the lock is released");
    assert!(!dir.join("summary.json").exists());
    // a lock left by a process that is gone (kill -9) is taken over
    let gone = Command::new("true").spawn().unwrap();
    let gone_pid = gone.id();
    drop(gone.wait_with_output());
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap_or_default();
    std::fs::write(
        dir.join("lock"),
        format!(
            "{{\"pid\": {gone_pid}, \"host\": \"{}\", \"command\": \"killed\", \"since_unix_s\": 0}}",
            host.trim()
        ),
    )
    .unwrap();
    let o = run(&["run", "--resume", s(&dir), "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!dir.join("lock").exists());
    // the same files as the run never stopped, the clock apart
    let o = bin()
        .args(["run", "--quiet", "--out", s(&straight)])
        .args(RUN)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let (a, b) = (files_of(&straight), files_of(&dir));
    assert_eq!(a, b, "the same files");
    for f in &a {
        let (x, y) = (straight.join(f), dir.join(f));
        let n = f.to_string_lossy();
        if n.ends_with("metrics.csv") || n.ends_with("summary.json") {
            assert_eq!(without_clock(&x), without_clock(&y), "{n}");
        } else {
            assert!(std::fs::read(&x).unwrap() == std::fs::read(&y).unwrap(), "{n} differs");
        }
    }
    // a finished run is not resumed
    let o = run(&["run", "--resume", s(&dir)]);
    assert!(!o.status.success() && stderr(&o).contains("finished"), "{}", stderr(&o));

    // f_eta evaluated on a domain wider than the joint limits ends (no pose outside it)
    let o = run(&[
        "eval",
        "hand-eye",
        s(&dir.join("hand_eye")),
        "--half-width",
        "10",
        "--episodes",
        "2",
        "--poses",
        "5",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // a report is not written into a run's own directory
    let o = run(&["report", s(&dir), "--out", s(&dir)]);
    assert!(
        !o.status.success() && stderr(&o).contains("another --out"),
        "{}",
        stderr(&o)
    );
    // render --episode: flags it would ignore are refused, a bad input before --out exists
    let gif = tmp.path().join("gif");
    let o = run(&["render", "--episode", s(&dir), "--out", s(&gif), "--size", "32x32"]);
    assert!(!o.status.success() && stderr(&o).contains("--size"), "{}", stderr(&o));
    let o = run(&["render", "--episode", s(&tmp.path().join("nowhere")), "--out", s(&gif)]);
    assert!(!o.status.success() && !gif.exists(), "{}", stderr(&o));
    // a torn last row of a metrics file is refused, naming the file and the line
    let m = dir.join("reach/metrics.csv");
    let text = std::fs::read_to_string(&m).unwrap();
    std::fs::write(&m, &text[..text.len() - 3]).unwrap();
    let o = run(&["report", s(&dir), "--out", s(&tmp.path().join("rep"))]);
    let e = stderr(&o);
    assert!(
        !o.status.success() && e.contains("metrics.csv") && e.contains("torn"),
        "{e}"
    );
    // flipped bits in the weights are refused, naming the file
    let policy = dir.join("fixation/policy.safetensors");
    let mut bytes = std::fs::read(&policy).unwrap();
    for at in (200..bytes.len()).step_by(4096) {
        bytes[at] ^= 0x04;
    }
    std::fs::write(&policy, &bytes).unwrap();
    let o = run(&["eval", "fixation", s(&dir.join("fixation")), "--episodes", "2"]);
    let e = stderr(&o);
    assert!(
        !o.status.success() && e.contains("policy.safetensors") && e.contains("corrupt"),
        "{e}"
    );
}

#[test]
fn sizes_beyond_the_machine_and_rates_out_of_range_are_refused_before_anything_exists() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    for (set, key) in [
        (
            "fixation.ddpg.replay_capacity=1000000000000",
            "fixation.ddpg.replay_capacity",
        ),
        ("reach.n_d=1000000000000", "reach.n_d"),
        ("reach.ddpg.batch_size=100000000", "reach.ddpg.batch_size"),
        ("fixation.noise.sigma=[nan, 0.1, 0.1]", "fixation.noise.sigma[0]"),
        ("hand_eye.noise.sigma=[0.1, -1, 0.1]", "hand_eye.noise.sigma[1]"),
        ("fixation.reward=bogus", "fixation.reward"),
        ("reach.episodes=-1", "reach.episodes"),
    ] {
        let o = run(&["run", "--preset", "tiny", "--set", set, "--out", s(&out)]);
        let e = stderr(&o);
        assert!(!o.status.success(), "{set} accepted");
        assert!(e.contains(&format!("`{key}`")), "{set}: {e}");
        assert!(!e.contains("panicked") && !out.exists(), "{set}: {e}");
    }
    // a --config file of one stage's table is that stage's, for `run`; another stage's table
    // is refused by `train`
    let f = tmp.path().join("reach.toml");
    std::fs::write(&f, "[reach]\nepisodse = 3\n").unwrap();
    let o = run(&["run", "--preset", "tiny", "--config", s(&f), "--out", s(&out)]);
    assert!(stderr(&o).contains("`reach.episodse`"), "{}", stderr(&o));
    std::fs::write(&f, "[reach]\nepisodes = 3\n").unwrap();
    let o = run(&[
        "train",
        "fixation",
        "--preset",
        "tiny",
        "--config",
        s(&f),
        "--out",
        s(&out),
    ]);
    assert!(!o.status.success() && stderr(&o).contains("[reach]"), "{}", stderr(&o));
    assert!(!out.exists());
}
