//! `within-reach sweep`: a manifest of idempotent runs, run locally, stopped and run again, its
//! status and its report.
use std::path::Path;
use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_within-reach"))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn ok(o: &Output) -> String {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// The `all` row of `sweep --status`: done, running, unfinished, failed, missing.
fn totals(status: &str) -> Vec<usize> {
    let all = status.lines().find(|l| l.starts_with("all ")).expect("an `all` row");
    all.split_whitespace().skip(1).map(|c| c.parse().unwrap()).collect()
}

#[test]
fn a_sweep_runs_each_line_once_resumes_what_stopped_and_reports_its_groups() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("sweep");
    // a bad point of the grid is refused before anything is written
    let o = run(&[
        "sweep",
        "--out",
        s(&dir),
        "--preset",
        "tiny",
        "--seeds",
        "1..2",
        "--grid",
        "reach.episodes=4,-1",
    ]);
    assert!(
        !o.status.success() && !dir.exists(),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    ok(&run(&[
        "sweep",
        "--out",
        s(&dir),
        "--preset",
        "tiny",
        "--seeds",
        "1..2",
        "--grid",
        "reach.episodes=4,6",
    ]));
    let manifest = std::fs::read_to_string(dir.join("manifest.txt")).unwrap();
    assert_eq!(manifest.lines().count(), 4);
    assert!(manifest.lines().all(|l| l.contains(" run --if-needed ")), "{manifest}");
    // a second sweep into the same directory is refused
    assert!(!run(&["sweep", "--out", s(&dir), "--preset", "tiny"]).status.success());
    assert_eq!(totals(&ok(&run(&["sweep", s(&dir), "--status"]))), [0, 0, 0, 0, 4]);

    // one line by hand, as a scheduler runs it; then the same line again changes nothing
    let first = manifest.lines().next().unwrap();
    let sh = |line: &str| Command::new("bash").args(["-c", line]).output().unwrap();
    ok(&sh(first));
    let run1 = dir.join("reach.episodes=4/seed-1");
    let summary = std::fs::read(run1.join("summary.json")).unwrap();
    assert!(ok(&sh(first)).contains("finished already"));
    assert_eq!(std::fs::read(run1.join("summary.json")).unwrap(), summary);
    // another line's run, killed before its end (its summary gone, stage 3 unfinished): unfinished
    let third = manifest.lines().nth(2).unwrap();
    ok(&sh(third));
    let run3 = dir.join("reach.episodes=6/seed-1");
    let straight = std::fs::read_to_string(run3.join("reach/metrics.csv")).unwrap();
    std::fs::remove_file(run3.join("summary.json")).unwrap();
    std::fs::remove_file(run3.join("reach/summary.json")).unwrap();
    let st = ok(&run(&["sweep", s(&dir), "--status"]));
    assert_eq!(totals(&st), [1, 0, 1, 0, 2], "{st}");

    // the whole manifest, two at a time: the done run is left, the unfinished resumed, the rest started
    let out = ok(&run(&["sweep", s(&dir), "--local", "--workers", "2"]));
    assert_eq!(out.matches(" done ").count(), 4, "{out}");
    assert_eq!(totals(&ok(&run(&["sweep", s(&dir), "--status"]))), [4, 0, 0, 0, 0]);
    assert_eq!(std::fs::read(run1.join("summary.json")).unwrap(), summary);
    let wall = |t: &str| -> Vec<String> { t.lines().map(|l| l.rsplit_once(',').unwrap().0.to_string()).collect() };
    assert_eq!(
        wall(&std::fs::read_to_string(run3.join("reach/metrics.csv")).unwrap()),
        wall(&straight),
        "the resumed stage 3 is the straight one, wall times apart"
    );

    // a failed run is named with its error
    let bad = dir.join("reach.episodes=6/seed-2");
    std::fs::write(bad.join("fixation/policy.safetensors"), b"not weights").unwrap();
    std::fs::remove_file(bad.join("summary.json")).unwrap();
    std::fs::remove_file(bad.join("hand_eye/summary.json")).unwrap();
    let o = run(&["sweep", s(&dir), "--local"]);
    assert!(!o.status.success());
    let st = ok(&run(&["sweep", s(&dir), "--status"]));
    assert_eq!(totals(&st), [3, 0, 0, 1, 0], "{st}");
    assert!(st.contains("failed") && st.contains("policy.safetensors"), "{st}");

    // the report: one row per group with its runs, Fig. 4 per group and the groups side by side
    let rep = ok(&run(&["report", s(&dir)]));
    assert!(
        rep.contains("reach.episodes=4") && rep.contains("2/2") && rep.contains("1/2"),
        "{rep}"
    );
    let csv = std::fs::read_to_string(dir.join("report.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3, "{csv}");
    for f in [
        "fig4-groups.png",
        "reach.episodes=4/fig4.csv",
        "reach.episodes=6/fig4.csv",
    ] {
        assert!(dir.join(f).exists(), "{f}");
    }
    // the Slurm script: one task per line, requeued, SIGTERM before the limit
    ok(&run(&[
        "sweep",
        s(&dir),
        "--slurm",
        "--cpus-per-task",
        "1",
        "--max-running",
        "2",
        "--time",
        "00:10:00",
    ]));
    let script = std::fs::read_to_string(dir.join("slurm.sbatch")).unwrap();
    for want in [
        "--array=0-3%2",
        "--requeue",
        "--signal=B:TERM@120",
        "--time=00:10:00",
        "manifest.txt",
    ] {
        assert!(script.contains(want), "{want}: {script}");
    }
}
