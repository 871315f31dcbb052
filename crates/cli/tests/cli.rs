//! The binary as a user meets it: outputs on success, a clear message and a non-zero exit on
//! bad input.
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use within_reach_sim::ObjectSet;
use within_reach_sim::scene::Object;

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_within-reach"))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// `within-reach run --preset tiny --quiet --robot BODY --out OUT`.
fn run_tiny_on(body: &Path, out: &Path) -> Output {
    run(&[
        "run",
        "--preset",
        "tiny",
        "--quiet",
        "--robot",
        body.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ])
}

fn assets() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets")
}

#[test]
fn render_writes_three_pngs_of_the_requested_size() {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let out = dir.path().join("views");
    let o = run(&[
        "render",
        "--out",
        out.to_str().expect("utf-8 path"),
        "--seed",
        "4",
        "--size",
        "48x32",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    for name in ["left.png", "right.png", "overview.png"] {
        let bytes = std::fs::read(out.join(name)).expect("written");
        assert_eq!(&bytes[1..4], b"PNG", "{name} is a PNG");
        if name != "overview.png" {
            // IHDR: width and height, big-endian, at bytes 16..24
            let w = u32::from_be_bytes(bytes[16..20].try_into().expect("4 bytes"));
            let h = u32::from_be_bytes(bytes[20..24].try_into().expect("4 bytes"));
            assert_eq!((w, h), (48, 32));
            // IHDR's colour type (byte 25): 2 = RGB, the colour cameras of stage 1's preset
            assert_eq!(bytes[25], 2, "{name} is in colour");
        }
    }
    // the same seed writes the same images
    let again = dir.path().join("again");
    let o = run(&[
        "render",
        "--out",
        again.to_str().expect("utf-8 path"),
        "--seed",
        "4",
        "--size",
        "48x32",
    ]);
    assert!(o.status.success());
    assert_eq!(
        std::fs::read(out.join("left.png")).expect("read"),
        std::fs::read(again.join("left.png")).expect("read")
    );
    // --grey: the simulator's grey cameras (colour type 0)
    let grey = dir.path().join("grey");
    let o = run(&[
        "render",
        "--out",
        grey.to_str().expect("utf-8 path"),
        "--seed",
        "4",
        "--size",
        "48x32",
        "--grey",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    for name in ["left.png", "right.png"] {
        let bytes = std::fs::read(grey.join(name)).expect("written");
        assert_eq!(bytes[25], 0, "{name} is grey");
    }
}

#[test]
fn bench_sim_json_has_the_keys() {
    let o = run(&["bench", "sim", "--json", "--seconds", "0.05"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    for key in ["arm_steps_per_s", "stereo_pairs_per_s"] {
        assert!(v[key].as_f64().expect("a number") > 0.0, "{key}");
    }
}

#[test]
fn a_malformed_urdf_is_an_error_naming_the_file() {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let urdf = dir.path().join("broken.urdf");
    std::fs::write(&urdf, "<robot name='x'><link name='a'>").expect("write");
    let roles = assets().join("robots/within-reach/roles.toml");
    let o = run(&[
        "check",
        "--robot",
        urdf.to_str().expect("utf-8"),
        "--roles",
        roles.to_str().expect("utf-8"),
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("broken.urdf"), "{}", stderr(&o));
    assert!(!stderr(&o).contains("panicked"));
}

#[test]
fn roles_naming_a_missing_joint_is_an_error_naming_file_and_joint() {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let roles_text = std::fs::read_to_string(assets().join("robots/within-reach/roles.toml")).expect("shipped roles");
    let roles = dir.path().join("bad_roles.toml");
    std::fs::write(&roles, roles_text.replace("\"wrist_yaw\"", "\"wrist_twist\"")).expect("write");
    let urdf = assets().join("robots/within-reach/robot.urdf");
    let o = run(&[
        "check",
        "--robot",
        urdf.to_str().expect("utf-8"),
        "--roles",
        roles.to_str().expect("utf-8"),
    ]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("bad_roles.toml") && e.contains("wrist_twist"), "{e}");
    // and the shipped pair is fine
    let good = assets().join("robots/within-reach/roles.toml");
    let o = run(&[
        "check",
        "--robot",
        urdf.to_str().expect("utf-8"),
        "--roles",
        good.to_str().expect("utf-8"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn out_of_range_settings_are_errors_naming_the_key() {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let cfg = dir.path().join("sim.toml");
    std::fs::write(&cfg, "contact_tolerance = 2.0\n").expect("write");
    let o = run(&["check", "--sim-config", cfg.to_str().expect("utf-8")]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("contact_tolerance") && stderr(&o).contains("sim.toml"),
        "{}",
        stderr(&o)
    );
    let out = dir.path().join("o");
    let o = run(&["render", "--out", out.to_str().expect("utf-8"), "--size", "2x64"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("image_width"), "{}", stderr(&o));
    let o = run(&["render", "--out", out.to_str().expect("utf-8"), "--size", "sixty"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--size"), "{}", stderr(&o));
    // nothing was written by the refused commands
    assert!(!out.exists());
}

#[test]
fn render_refuses_a_file_as_output_directory() {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let file = dir.path().join("a_file");
    std::fs::write(&file, "keep me").expect("write");
    let o = run(&["render", "--out", file.to_str().expect("utf-8")]);
    assert!(!o.status.success());
    assert_eq!(std::fs::read_to_string(&file).expect("still there"), "keep me");
}

#[test]
fn train_and_eval_fixation_write_and_read_a_run_directory() {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let out = dir.path().join("stage1");
    let out_s = out.to_str().expect("utf-8 path");
    let o = run(&[
        "train", "fixation", "--preset", "tiny", "--seed", "3", "--quiet", "--out", out_s,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in [
        "config.toml",
        "metrics.csv",
        "localiser.json",
        "policy.safetensors",
        "learning_curve.png",
        "learning_curve.svg",
    ] {
        assert!(out.join(f).exists(), "{f} written");
    }
    let config = std::fs::read_to_string(out.join("config.toml")).unwrap();
    assert!(
        config.contains("seed = 3") && config.contains("episodes = 3"),
        "{config}"
    );
    let csv = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 3, "a header and one row per episode:\n{csv}");
    assert!(csv.starts_with("episode,steps,return,perceived_success"), "{csv}");

    let o = run(&["eval", "fixation", out_s, "--episodes", "2", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON");
    for k in [
        "success_seen",
        "success_unseen",
        "median_px_unseen",
        "p90_px_unseen",
        "median_steps_seen",
    ] {
        let x = v[k].as_f64().unwrap_or_else(|| panic!("{k} in {v}"));
        assert!(x.is_finite() && x >= 0.0, "{k} = {x}");
    }
    assert!(v["success_seen"].as_f64().unwrap() <= 1.0);

    // the paper's autoencoder localiser: its weights are saved and read back
    let ae = dir.path().join("stage1-ae");
    let ae_s = ae.to_str().unwrap();
    let o = run(&[
        "train",
        "fixation",
        "--preset",
        "tiny",
        "--quiet",
        "--out",
        ae_s,
        "--set",
        "anomaly.model=autoencoder",
        "--set",
        "anomaly.colour=false",
        "--set",
        "actor_input=pixels",
        "--set",
        "anomaly.background_views=8",
        "--set",
        "anomaly.epochs=1",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(ae.join("localiser.safetensors").exists());
    let o = run(&["eval", "fixation", ae_s, "--episodes", "1", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::remove_file(ae.join("localiser.safetensors")).unwrap();
    let o = run(&["eval", "fixation", ae_s, "--episodes", "1"]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("localiser.safetensors is missing"),
        "{}",
        stderr(&o)
    );

    // a truncated policy is a clear error naming the file
    let broken = dir.path().join("broken");
    std::fs::create_dir_all(&broken).unwrap();
    for f in ["config.toml", "localiser.json", "metrics.csv"] {
        std::fs::copy(out.join(f), broken.join(f)).unwrap();
    }
    let policy = std::fs::read(out.join("policy.safetensors")).unwrap();
    std::fs::write(broken.join("policy.safetensors"), &policy[..policy.len() / 2]).unwrap();
    let o = run(&["eval", "fixation", broken.to_str().unwrap(), "--episodes", "1"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("policy.safetensors"), "{}", stderr(&o));
    assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));

    // a second run into the same directory is refused and changes nothing
    let before = std::fs::read(out.join("policy.safetensors")).unwrap();
    let o = run(&["train", "fixation", "--preset", "tiny", "--quiet", "--out", out_s]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("already holds a run"), "{}", stderr(&o));
    assert_eq!(before, std::fs::read(out.join("policy.safetensors")).unwrap());
    assert_eq!(config, std::fs::read_to_string(out.join("config.toml")).unwrap());
}

#[test]
fn train_fixation_rejects_bad_configs_before_any_work() {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let out = dir.path().join("never");
    let out_s = out.to_str().expect("utf-8 path");
    for (args, needle) in [
        (vec!["--set", "episods=3"], "did you mean `episodes`"),
        (vec!["--set", "ddpg.gamma=2"], "`ddpg.gamma`"),
        (vec!["--set", "episodes=lots"], "`episodes`"),
        (vec!["--preset", "huge"], "--preset `huge`"),
        (vec!["--config", "/nonexistent/c.toml"], "/nonexistent/c.toml"),
    ] {
        let mut a = vec!["train", "fixation", "--quiet", "--out", out_s];
        a.extend(args.iter().copied());
        let o = run(&a);
        assert!(!o.status.success(), "{args:?} must fail");
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
        assert!(!out.exists(), "{args:?}: nothing created");
    }
}

#[test]
fn train_hand_eye_and_reach_refuse_an_unfinished_from_before_announcing_work() {
    let dir = tempfile::tempdir().expect("a temporary directory");
    // a stage-1 directory with a valid config but no localiser or policy
    let s1 = dir.path().join("s1");
    std::fs::create_dir(&s1).unwrap();
    std::fs::write(s1.join("config.toml"), "seed = 1\n[fixation]\n").unwrap();
    // a stage-2 directory whose files are all there, started from that stage 1
    let s2 = dir.path().join("s2");
    std::fs::create_dir(&s2).unwrap();
    let from = s1.to_str().expect("utf-8 path");
    std::fs::write(
        s2.join("config.toml"),
        format!("seed = 1\nfrom = {from:?}\n[hand_eye]\n"),
    )
    .unwrap();
    for f in ["f_eta.safetensors", "policy.safetensors", "pairs.csv"] {
        std::fs::write(s2.join(f), "").unwrap();
    }
    let out = dir.path().join("never");
    let out_s = out.to_str().expect("utf-8 path");
    for stage in ["hand-eye", "reach"] {
        let src = if stage == "hand-eye" { &s1 } else { &s2 };
        let o = run(&[
            "train",
            stage,
            "--quiet",
            "--from",
            src.to_str().unwrap(),
            "--out",
            out_s,
        ]);
        assert!(!o.status.success(), "{stage} must fail");
        assert!(
            stderr(&o).contains("localiser.json is missing"),
            "{stage}: {}",
            stderr(&o)
        );
        assert!(
            o.stdout.is_empty(),
            "{stage}: nothing announced: {}",
            String::from_utf8_lossy(&o.stdout)
        );
        assert!(!out.exists(), "{stage}: nothing created");
    }
}

#[test]
fn eval_fixation_of_a_missing_or_broken_directory_is_a_clear_error() {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let d = dir.path().to_str().unwrap();
    let o = run(&["eval", "fixation", d]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("config.toml is missing"), "{}", stderr(&o));
    std::fs::write(dir.path().join("config.toml"), "seed = \"x\"\n").unwrap();
    let o = run(&["eval", "fixation", d]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("config.toml"), "{}", stderr(&o));
}

#[test]
fn train_and_eval_hand_eye_from_a_stage1_directory() {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let s1 = dir.path().join("fixation");
    let s1_s = s1.to_str().unwrap();
    let o = run(&["train", "fixation", "--preset", "tiny", "--quiet", "--out", s1_s]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s2 = dir.path().join("hand_eye");
    let s2_s = s2.to_str().unwrap();

    // bad input first: nothing is created
    for (args, needle) in [
        (vec!["--from", "/nonexistent/stage1"], "/nonexistent/stage1"),
        (vec!["--from", s1_s, "--set", "f_eta.sizes=[7, 5, 2]"], "f_eta.sizes"),
        (vec!["--from", s1_s, "--set", "arm_domain=[[0.0, 1.0]]"], "arm_domain"),
        (
            vec!["--from", s1_s, "--set", "arm_half_widht=0.3"],
            "did you mean `arm_half_width`",
        ),
    ] {
        let mut a = vec!["train", "hand-eye", "--preset", "tiny", "--quiet", "--out", s2_s];
        a.extend(args.iter().copied());
        let o = run(&a);
        assert!(!o.status.success(), "{args:?} must fail");
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
        assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
        assert!(!s2.exists(), "{args:?}: nothing created");
    }

    let o = run(&[
        "train", "hand-eye", "--from", s1_s, "--preset", "tiny", "--seed", "4", "--quiet", "--out", s2_s,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in [
        "config.toml",
        "metrics.csv",
        "policy.safetensors",
        "f_eta.safetensors",
        "pairs.csv",
        "summary.json",
        "learning_curve.png",
    ] {
        assert!(s2.join(f).exists(), "{f} written");
    }
    let csv = std::fs::read_to_string(s2.join("metrics.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 4, "a header and one row per episode:\n{csv}");
    assert!(csv.lines().next().unwrap().ends_with(",pairs"), "{csv}");
    let config = std::fs::read_to_string(s2.join("config.toml")).unwrap();
    assert!(config.contains("seed = 4") && config.contains("from = "), "{config}");

    let o = run(&["eval", "hand-eye", s2_s, "--episodes", "2", "--poses", "20", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON");
    for k in [
        "f_eta_median_deg",
        "f_eta_p90_deg",
        "f_eta_outside_median_deg",
        "fixation_success",
    ] {
        let x = v[k].as_f64().unwrap_or_else(|| panic!("{k} in {v}"));
        assert!(x.is_finite() && x >= 0.0, "{k} = {x}");
    }
    // --half-width: the run's own width gives the same figures on the same poses; another
    // width other poses (and says so); a non-positive one is refused
    let own = within_reach_stages::hand_eye::HandEyeConfig::default()
        .arm_half_width
        .to_string();
    let eval_at = |w: &str| {
        let o = run(&[
            "eval",
            "hand-eye",
            s2_s,
            "--episodes",
            "2",
            "--poses",
            "20",
            "--json",
            "--half-width",
            w,
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        serde_json::from_slice::<serde_json::Value>(&o.stdout).expect("JSON")
    };
    let same = eval_at(&own);
    assert_eq!(same["f_eta_median_deg"], v["f_eta_median_deg"], "{same} against {v}");
    let w = same["evaluated_half_width"].as_f64().expect("evaluated_half_width");
    assert!((w - own.parse::<f64>().unwrap()).abs() < 1e-6, "{w}");
    let narrow = eval_at("0.2");
    assert_ne!(narrow["f_eta_median_deg"], v["f_eta_median_deg"], "{narrow}");
    let o = run(&["eval", "hand-eye", s2_s, "--half-width=0"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--half-width"), "{}", stderr(&o));

    // a truncated f_eta is a clear error naming the file; a second run is refused
    let f_eta = std::fs::read(s2.join("f_eta.safetensors")).unwrap();
    std::fs::write(s2.join("f_eta.safetensors"), &f_eta[..f_eta.len() / 2]).unwrap();
    let o = run(&["eval", "hand-eye", s2_s, "--episodes", "1", "--poses", "1"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("f_eta.safetensors"), "{}", stderr(&o));
    assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
    let o = run(&[
        "train", "hand-eye", "--from", s1_s, "--preset", "tiny", "--quiet", "--out", s2_s,
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("already holds a run"), "{}", stderr(&o));
    assert_eq!(config, std::fs::read_to_string(s2.join("config.toml")).unwrap());
}

#[test]
fn the_whole_pipeline_runs_end_to_end_and_is_evaluated_reported_and_resumed() {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let out = dir.path().join("run");
    let out_s = out.to_str().unwrap();

    // config errors are caught before any work, naming the stage's key
    for (args, needle) in [
        (vec!["--set", "reach.episods=3"], "did you mean `reach.episodes`"),
        (vec!["--set", "reach.n_upd=0"], "reach.n_upd"),
        (vec!["--set", "hand_eye.f_eta.sizes=[7, 10, 2]"], "f_eta.sizes"),
        (vec!["--set", "fixation.ddpg.gamma=2"], "fixation.ddpg.gamma"),
        (vec!["--set", "reach.max_steps=many"], "reach.max_steps"),
        (vec!["--preset", "huge"], "--preset `huge`"),
    ] {
        let mut a = vec!["run", "--quiet", "--out", out_s];
        if args[0] != "--preset" {
            a.extend(["--preset", "tiny"]);
        }
        a.extend(args.iter().copied());
        let o = run(&a);
        assert!(!o.status.success(), "{args:?} must fail");
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
        assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
        assert!(!out.exists(), "{args:?}: nothing created");
    }

    let o = run(&["run", "--preset", "tiny", "--quiet", "--out", out_s]);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in [
        "config.toml",
        "summary.json",
        "fig4.png",
        "fig4.svg",
        "fig4.csv",
        "fig5.png",
        "fig5.svg",
        "fig5.csv",
        "fixation/policy.safetensors",
        "fixation/metrics.csv",
        "hand_eye/f_eta.safetensors",
        "hand_eye/pairs.csv",
        "reach/metrics.csv",
        "reach/re_alpha.safetensors",
        "reach/policy.safetensors",
        "reach/database.csv",
    ] {
        assert!(out.join(f).exists(), "{f} written");
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for k in [
        "fixation_success_unseen",
        "f_eta_median_deg",
        "reaching_performance",
        "reachability_prediction_error",
        "reachability_map_iou",
        "episodes",
        "wall_s",
    ] {
        let x = summary[k].as_f64().unwrap_or_else(|| panic!("{k} in {summary}"));
        assert!(x.is_finite() && x >= 0.0, "{k} = {x}");
    }
    assert_eq!(summary["episodes"].as_u64(), Some(6), "the tiny preset's N_tot");
    // the tiny stage 2 keeps next to no pairs: the researcher is told, during the run and after
    let pairs = summary["hand_eye_pairs"].as_u64().unwrap();
    assert!(pairs < 50, "tiny stage 2 pairs: {pairs}");
    assert!(
        stderr(&o).contains("warning: stage 2 kept") && stderr(&o).contains("warning: f_eta was fitted on"),
        "{}",
        stderr(&o)
    );
    let metrics = std::fs::read_to_string(out.join("reach/metrics.csv")).unwrap();
    assert_eq!(metrics.lines().count(), 1 + 6, "{metrics}");
    assert!(
        metrics.starts_with("episode,steps,success,reachable,predicted"),
        "{metrics}"
    );
    let fig5 = std::fs::read_to_string(out.join("fig5.csv")).unwrap();
    assert!(
        fig5.starts_with("x,y,probability,reachable") && fig5.lines().count() > 4,
        "{fig5}"
    );
    // the run's stage 2 as `--from .`: its stage 1 (`from = "fixation"`) is found beside it
    let again3 = dir.path().join("reach-again");
    let o = Command::new(env!("CARGO_BIN_EXE_within-reach"))
        .current_dir(out.join("hand_eye"))
        .args(["train", "reach", "--preset", "tiny", "--quiet", "--from", "."])
        .args(["--out", again3.to_str().expect("utf-8 path")])
        .output()
        .expect("the binary runs");
    assert!(o.status.success(), "--from .: {}", stderr(&o));
    assert!(again3.join("policy.safetensors").exists());

    // a second run into it is refused and changes nothing
    let config = std::fs::read_to_string(out.join("config.toml")).unwrap();
    let o = run(&["run", "--preset", "tiny", "--quiet", "--out", out_s]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("already holds a run"), "{}", stderr(&o));
    assert_eq!(config, std::fs::read_to_string(out.join("config.toml")).unwrap());

    // an animated GIF of one reaching episode
    let gif_dir = dir.path().join("gif");
    let o = run(&["render", "--episode", out_s, "--out", gif_dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let gif = std::fs::read(gif_dir.join("episode.gif")).unwrap();
    assert!(
        gif.starts_with(b"GIF89a") && gif.len() > 1000,
        "a GIF of {} bytes",
        gif.len()
    );

    // eval recomputes the summary from the saved run
    std::fs::remove_file(out.join("summary.json")).unwrap();
    let o = run(&["eval", out_s, "--fast"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.join("summary.json").exists());

    // report merges runs into one Fig. 4
    let rep = dir.path().join("report");
    let reach_s = out.join("reach");
    let o = run(&[
        "report",
        out_s,
        reach_s.to_str().unwrap(),
        "--out",
        rep.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let fig4 = std::fs::read_to_string(rep.join("fig4.csv")).unwrap();
    assert!(
        fig4.lines().nth(1).is_some_and(|l| l.ends_with(",2")),
        "two runs: {fig4}"
    );
    // the run's evaluation is listed; the stage directory has none of its own
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    let rows: Vec<_> = text
        .lines()
        .skip_while(|l| !l.starts_with("evaluation (summary.json)"))
        .skip(1)
        .take_while(|l| !l.starts_with('('))
        .collect();
    assert!(rows.len() == 1 && rows[0].starts_with(out_s), "{text}");
    // two evaluations get a mean line; the same run twice: its own figures, no interval
    let o = run(&["report", out_s, out_s, "--out", rep.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let twice = String::from_utf8_lossy(&o.stdout).to_string();
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let pct = |k: &str| format!("{:.1} +- 0.0%", 100.0 * summary[k].as_f64().unwrap());
    let mean = twice
        .lines()
        .find(|l| l.starts_with("mean and 95% interval (2 runs): fixation"))
        .unwrap_or_else(|| panic!("no mean line: {twice}"));
    assert!(
        mean.contains(&format!("reaching {}", pct("reaching_performance")))
            && mean.contains(&format!("fixation {}", pct("fixation_success_unseen"))),
        "{mean}"
    );
    // the episodes that touched what the truth calls out of reach, as metrics.csv counts them
    let metrics = std::fs::read_to_string(out.join("reach/metrics.csv")).unwrap();
    let (mut touched, mut out_of_reach) = (0, 0);
    for l in metrics.lines().skip(1) {
        let c: Vec<&str> = l.split(',').collect();
        if c[3] == "0" {
            out_of_reach += 1;
            touched += usize::from(c[2] == "1");
        }
    }
    let counts = format!("{touched} of {out_of_reach}, {touched} of {out_of_reach}");
    assert!(
        out_of_reach > 0
            && text
                .lines()
                .any(|l| l.starts_with("touched though") && l.ends_with(&counts)),
        "{counts}: {text}"
    );

    // the policy without noise: every placement labelled and counted once, the same numbers
    // again for the same seed, the objects those of the placements' own stream
    let greedy = |seed: &str| {
        let o = run(&[
            "eval",
            "reach",
            reach_s.to_str().unwrap(),
            "--episodes",
            "6",
            "--seed",
            seed,
            "--json",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        serde_json::from_slice::<serde_json::Value>(&o.stdout).expect("JSON")
    };
    let g = greedy("5");
    let eps = g["per_episode"].as_array().expect("per_episode");
    assert_eq!(eps.len(), 6, "{g}");
    let count = |f: &dyn Fn(&serde_json::Value) -> bool| eps.iter().filter(|e| f(e)).count() as u64;
    assert_eq!(g["reachable"].as_u64(), Some(count(&|e| e["reachable"] == true)), "{g}");
    assert_eq!(
        g["touched_reachable"].as_u64(),
        Some(count(&|e| e["reachable"] == true && e["touched"] == true)),
        "{g}"
    );
    assert_eq!(
        g["touched_unreachable"].as_u64(),
        Some(count(&|e| e["reachable"] == false && e["touched"] == true)),
        "{g}"
    );
    for e in eps {
        let steps = e["steps"].as_u64().unwrap();
        assert!(steps >= 1 && e["stalled_steps"].as_u64().unwrap() <= steps, "{e}");
        assert!(e["finger_object_steps"].as_u64().unwrap() <= steps, "{e}");
        let (end, least) = (
            e["palm_distance_m"].as_f64().unwrap(),
            e["min_palm_distance_m"].as_f64().unwrap(),
        );
        assert!(least <= end && least >= 0.0, "{e}");
    }
    let mut objects = ChaCha8Rng::seed_from_u64(5);
    for e in eps {
        let o = Object::random(ObjectSet::Seen, &mut objects);
        let p: Vec<f32> = (0..3).map(|k| e["position"][k].as_f64().unwrap() as f32).collect();
        assert_eq!(p, o.position, "{e}");
    }
    assert_eq!(g, greedy("5"), "same seed, same numbers");
    assert_ne!(
        g["per_episode"][0]["position"],
        greedy("6")["per_episode"][0]["position"]
    );
    // the run's own evaluation of it (greedy.json, summary.json): `eval reach` with the run's
    // evaluation's placements (the tiny evaluation's 10, the default seed)
    let recorded: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("greedy.json")).expect("greedy.json")).unwrap();
    let o = run(&["eval", "reach", reach_s.to_str().unwrap(), "--episodes", "10", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        recorded,
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap(),
        "greedy.json is `eval reach`'s"
    );
    assert_eq!(summary["reachable_without_noise"], recorded["reachable"], "{summary}");
    if recorded["reachable"].as_u64() > Some(0) {
        assert_eq!(summary["reaching_without_noise"], recorded["success"], "{summary}");
    } else {
        assert!(summary["reaching_without_noise"].is_null(), "{summary}");
    }
    let o = run(&[
        "eval",
        "reach",
        reach_s.to_str().unwrap(),
        "--episodes",
        "2",
        "--misses",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(
        text.contains("reachable placements touched:") && text.contains("misses:"),
        "{text}"
    );
    let o = run(&["eval", "reach", reach_s.to_str().unwrap(), "--episodes", "0"]);
    assert!(
        !o.status.success() && stderr(&o).contains("--episodes 0"),
        "{}",
        stderr(&o)
    );
    let o = run(&["eval", "reach", out.join("fixation").to_str().unwrap()]);
    assert!(
        !o.status.success() && !stderr(&o).contains("panicked"),
        "{}",
        stderr(&o)
    );

    // resume: an unfinished stage 3 (its completion file gone) is moved aside and trained again,
    // the finished stages are kept as they were
    let stage1_policy = std::fs::read(out.join("fixation/policy.safetensors")).unwrap();
    let reach_metrics = std::fs::read_to_string(out.join("reach/metrics.csv")).unwrap();
    std::fs::remove_file(out.join("reach/summary.json")).unwrap();
    // on another robot it is refused, and nothing is moved
    let other = variant_robot(dir.path());
    let o = run(&["run", "--resume", out_s, "--quiet", "--robot", other.to_str().unwrap()]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("trained on another robot") && e.contains("q0"), "{e}");
    assert!(!out.join("reach.interrupted-1").exists(), "nothing moved: {e}");
    let o = run(&["run", "--resume", out_s, "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        out.join("reach.interrupted-1/metrics.csv").exists(),
        "the partial stage is kept aside"
    );
    assert_eq!(
        stage1_policy,
        std::fs::read(out.join("fixation/policy.safetensors")).unwrap()
    );
    assert_eq!(
        reach_metrics
            .lines()
            .map(|l| l.rsplit_once(',').unwrap().0.to_string())
            .collect::<Vec<_>>(),
        std::fs::read_to_string(out.join("reach/metrics.csv"))
            .unwrap()
            .lines()
            .map(|l| l.rsplit_once(',').unwrap().0.to_string())
            .collect::<Vec<_>>(),
        "the retrained stage 3 gives the same metrics (but the wall time)"
    );

    // the run keeps the robot it trained on; evaluating it on another is refused
    assert_eq!(
        std::fs::read_to_string(out.join("robot/roles.toml")).unwrap(),
        within_reach_sim::assets::ROLES
    );
    assert_eq!(
        std::fs::read_to_string(out.join("robot/robot.urdf")).unwrap(),
        within_reach_sim::assets::URDF
    );
    let other = variant_robot(dir.path());
    let o = run(&["eval", out_s, "--fast", "--robot", other.to_str().unwrap()]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("trained on another robot") && e.contains("roles.toml line"),
        "{e}"
    );
    let o = run(&[
        "eval",
        out_s,
        "--fast",
        "--robot",
        assets().join("robots/within-reach").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "the same robot from its folder: {}", stderr(&o));

    // a run directory with a broken stage is a clear error
    let f_eta = out.join("hand_eye/f_eta.safetensors");
    let bytes = std::fs::read(&f_eta).unwrap();
    std::fs::write(&f_eta, &bytes[..bytes.len() / 3]).unwrap();
    let o = run(&["eval", out_s, "--fast"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("f_eta.safetensors"), "{}", stderr(&o));
    assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
}

/// The built-in robot's folder copied into `parent/variant` with another q0: another robot.
fn variant_robot(parent: &Path) -> std::path::PathBuf {
    let d = parent.join("variant");
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("robot.urdf"), within_reach_sim::assets::URDF).unwrap();
    let roles = within_reach_sim::assets::ROLES.replace("q0 = [-0.2, 0.05,", "q0 = [-0.25, 0.05,");
    assert_ne!(roles, within_reach_sim::assets::ROLES);
    std::fs::write(d.join("roles.toml"), roles).unwrap();
    d
}

/// `--robot FOLDER` on `train`: the stage keeps a copy of its robot, the next stage trains on that
/// copy, and asking it for another robot is refused before anything is written. A folder that is
/// not a robot's is a clear error.
#[test]
fn a_stage_trains_on_the_robot_asked_for_keeps_it_and_refuses_another() {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let variant = variant_robot(dir.path());
    let (s1, s2) = (dir.path().join("s1"), dir.path().join("s2"));
    let o = run(&[
        "train",
        "fixation",
        "--preset",
        "tiny",
        "--quiet",
        "--robot",
        variant.to_str().unwrap(),
        "--out",
        s1.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let kept = std::fs::read_to_string(s1.join("robot/roles.toml")).unwrap();
    assert_eq!(kept, std::fs::read_to_string(variant.join("roles.toml")).unwrap());

    let built_in = assets().join("robots/within-reach");
    let o = run(&[
        "train",
        "hand-eye",
        "--preset",
        "tiny",
        "--quiet",
        "--from",
        s1.to_str().unwrap(),
        "--robot",
        built_in.to_str().unwrap(),
        "--out",
        s2.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("trained on another robot") && e.contains("roles.toml line") && e.contains("q0"),
        "{e}"
    );
    assert!(!e.contains("panicked"), "{e}");
    assert!(!s2.exists(), "nothing written");

    let o = run(&[
        "train",
        "hand-eye",
        "--preset",
        "tiny",
        "--quiet",
        "--from",
        s1.to_str().unwrap(),
        "--out",
        s2.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(s2.join("robot/roles.toml")).unwrap(), kept);

    for (path, needle) in [
        (dir.path().join("missing"), "cannot read"),
        (s1.clone(), "holds no .urdf file"),
    ] {
        let o = run(&[
            "train",
            "fixation",
            "--preset",
            "tiny",
            "--quiet",
            "--robot",
            path.to_str().unwrap(),
            "--out",
            dir.path().join("never").to_str().unwrap(),
        ]);
        assert!(!o.status.success());
        let e = stderr(&o);
        assert!(e.contains(needle) && e.contains(path.to_str().unwrap()), "{e}");
        assert!(!dir.path().join("never").exists());
    }
}

/// `train reach --resume` and `train hand-eye --resume`: a run stopped after a checkpoint (here
/// killed inside the library's loop, as a killed process leaves it) continues from it and ends as
/// the uninterrupted run of the same command; finished runs, runs without a checkpoint and other
/// stages' directories are refused and left as they were.
#[test]
fn train_resume_continues_a_killed_stage_exactly_and_refuses_what_it_cannot() {
    use std::panic::{AssertUnwindSafe, catch_unwind};
    use within_reach_sim::{SimConfig, World};
    use within_reach_stages::run_dir::{HandEyeRun, ReachRun, stage_config};
    fn without_wall_time(csv: &str) -> Vec<Vec<String>> {
        let wall = csv
            .lines()
            .next()
            .unwrap()
            .split(',')
            .position(|c| c == "wall_s")
            .unwrap();
        let cells = |l: &str| {
            l.split(',')
                .enumerate()
                .filter(|&(i, _)| i != wall)
                .map(|(_, c)| c.into())
                .collect()
        };
        csv.lines().map(cells).collect()
    }
    let read = |p: &Path| std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let world = World::default_robot(SimConfig::default()).unwrap();
    let dir = tempfile::tempdir().expect("a temporary directory");
    let path = |name: &str| dir.path().join(name);
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let (s1, s2, straight) = (path("fixation"), path("hand_eye"), path("straight"));
    let o = run(&["train", "fixation", "--preset", "tiny", "--quiet", "--out", &s(&s1)]);
    assert!(o.status.success(), "{}", stderr(&o));

    // stage 2: straight through, then killed after its checkpoint at episode 2 and resumed
    let o = run(&[
        "train",
        "hand-eye",
        "--preset",
        "tiny",
        "--quiet",
        "--from",
        &s(&s1),
        "--seed",
        "4",
        "--out",
        &s(&s2),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let he_run: HandEyeRun = stage_config(&s2, "stage-2", "hand_eye").unwrap();
    assert_eq!(
        he_run.hand_eye.checkpoint_every, 2,
        "the tiny preset checkpoints every 2"
    );
    let killed2 = path("hand_eye_killed");
    let r = catch_unwind(AssertUnwindSafe(|| {
        within_reach_stages::run_dir::train_hand_eye(&killed2, &he_run, &world, |e| {
            assert!(e.policy.episode < 3, "killed at episode 3");
        })
    }));
    assert!(r.is_err(), "the first stage-2 run was killed");
    let o = run(&["train", "hand-eye", "--quiet", "--resume", &s(&killed2)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        without_wall_time(&read(&s2.join("metrics.csv"))),
        without_wall_time(&read(&killed2.join("metrics.csv")))
    );
    assert_eq!(read(&s2.join("pairs.csv")), read(&killed2.join("pairs.csv")));
    assert_eq!(
        std::fs::read(s2.join("f_eta.safetensors")).unwrap(),
        std::fs::read(killed2.join("f_eta.safetensors")).unwrap(),
        "the same f_eta"
    );

    // stage 3: 8 episodes, a checkpoint every 3, straight through with the command
    let o = run(&[
        "train",
        "reach",
        "--preset",
        "tiny",
        "--quiet",
        "--from",
        &s(&s2),
        "--seed",
        "5",
        "--set",
        "episodes=8",
        "--set",
        "checkpoint_every=3",
        "--out",
        &s(&straight),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let reach_run: ReachRun = stage_config(&straight, "stage-3", "reach").unwrap();
    let kill = |dir: &Path, at: usize| {
        // labelled in this thread, where the CLI's run labels on a thread of its own
        let mut labeller = within_reach_eval::reach::Labeller::for_run(&world, reach_run.seed);
        let mut label = within_reach_stages::reach::LabelNow::new(|w: &World| labeller.label(w));
        let r = catch_unwind(AssertUnwindSafe(|| {
            within_reach_stages::run_dir::train_reach(dir, &reach_run, &world, Some(&mut label), |m| {
                assert!(m.episode < at, "killed at episode {at}");
            })
        }));
        assert!(r.is_err(), "the run was killed");
    };
    // killed at episode 4, one past the checkpoint at 3: resumed, it is the straight run
    let killed3 = path("reach_killed");
    kill(&killed3, 4);
    let o = run(&["train", "reach", "--quiet", "--resume", &s(&killed3)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("resuming stage 3"));
    assert_eq!(
        without_wall_time(&read(&straight.join("metrics.csv"))),
        without_wall_time(&read(&killed3.join("metrics.csv"))),
        "the same episodes, ground-truth labels included"
    );
    for f in ["policy.safetensors", "re_alpha.safetensors", "database.csv"] {
        assert_eq!(
            std::fs::read(straight.join(f)).unwrap(),
            std::fs::read(killed3.join(f)).unwrap(),
            "{f}"
        );
    }

    // refused, and nothing changed: a finished run, a run stopped before its first checkpoint,
    // another stage's directory, a directory that is no run, --resume with --out, --set or --from
    let early = path("reach_early");
    kill(&early, 1);
    let early_metrics = read(&early.join("metrics.csv"));
    let straight_metrics = read(&straight.join("metrics.csv"));
    let nothing = path("nothing");
    std::fs::create_dir(&nothing).unwrap();
    let (s1_s, s2_s, straight_s, early_s, nothing_s) = (s(&s1), s(&s2), s(&straight), s(&early), s(&nothing));
    for (args, needle) in [
        (vec!["reach", "--resume", &straight_s], "finished"),
        (vec!["hand-eye", "--resume", &s2_s], "finished"),
        (vec!["fixation", "--resume", &s1_s], "finished"),
        (vec!["reach", "--resume", &early_s], "no checkpoint"),
        (vec!["reach", "--resume", &s2_s], "stage-2 (hand-eye) run"),
        (vec!["fixation", "--resume", &straight_s], "stage-3 (reach) run"),
        (vec!["reach", "--resume", &nothing_s], "config.toml"),
        (vec!["reach", "--resume", &early_s, "--out", &nothing_s], "--out"),
        (vec!["reach", "--resume", &early_s, "--set", "episodes=9"], "--set"),
        (vec!["reach", "--resume", &early_s, "--from", &s2_s], "--from"),
    ] {
        let mut a = vec!["train"];
        a.extend(args.iter().copied());
        a.push("--quiet");
        let o = run(&a);
        assert!(!o.status.success(), "{args:?} must fail");
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
        assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
    }
    assert_eq!(early_metrics, read(&early.join("metrics.csv")), "left as it was");
    assert_eq!(straight_metrics, read(&straight.join("metrics.csv")), "left as it was");
    assert_eq!(std::fs::read_dir(&nothing).unwrap().count(), 0);
}

/// `check` measures what each posture of the roles file does: the built-in robot's pass; a q0
/// whose hand no head angle can fixate is a problem (non-zero exit), a rest posture in the
/// cameras' view a warning.
#[test]
fn check_reports_what_each_posture_does() {
    let o = run(&[
        "check",
        "--robot",
        assets().join("robots/within-reach").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    for key in [
        "ok: arm.q0:",
        "ok: arm.rest:",
        "ok: head.start_tilt:",
        "ok: arm.domain:",
        "ok: arm.domain: stage 2's domain puts the palm",
    ] {
        assert!(text.contains(key), "{key} in {text}");
    }
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("robot.urdf"), within_reach_sim::assets::URDF).unwrap();
    // a domain of a few centimetres leaves most of the table to f_eta's extrapolation
    let q0 = "q0 = [-0.2, 0.05, -1.15, -0.95, 1.2, 0.2, 0.25]";
    let narrow =
        "domain = [[-0.25, -0.15], [0.0, 0.1], [-1.2, -1.1], [-1.0, -0.9], [1.15, 1.25], [0.15, 0.25], [0.2, 0.3]]";
    let roles = within_reach_sim::assets::ROLES.replace(q0, &format!("{narrow}\n{q0}"));
    assert_ne!(roles, within_reach_sim::assets::ROLES);
    std::fs::write(dir.path().join("roles.toml"), roles).unwrap();
    let o = run(&["check", "--robot", dir.path().to_str().unwrap()]);
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(
        text.contains("warning: arm.domain: stage 2's domain puts the palm") && text.contains("widen arm.domain"),
        "{text}"
    );
    let roles = within_reach_sim::assets::ROLES
        .replace(
            "q0 = [-0.2, 0.05, -1.15, -0.95, 1.2, 0.2, 0.25]",
            "q0 = [1.4, 0.6, 0.0, 0.0, 0.0, 0.0, 0.0]",
        )
        .replace(
            "rest = [1.4, -0.54, 1.39, -0.61, 0.25, -0.67, 0.26]",
            "rest = [-0.2, 0.05, -1.15, -0.95, 1.2, 0.2, 0.25]",
        );
    std::fs::write(dir.path().join("roles.toml"), roles).unwrap();
    let o = run(&["check", "--robot", dir.path().to_str().unwrap()]);
    assert!(!o.status.success());
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(text.contains("problem: arm.q0: no head angles"), "{text}");
    assert!(
        text.contains("warning: arm.rest:") && text.contains("fold it away"),
        "{text}"
    );
    assert!(stderr(&o).contains("1 problem(s)"), "{}", stderr(&o));
    // --suggest finds values that pass the check
    let o = run(&["check", "--robot", dir.path().to_str().unwrap(), "--suggest", "20000"]);
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    let line = |key: &str| {
        text.lines()
            .find(|l| l.starts_with(key))
            .unwrap_or_else(|| panic!("{key} in {text}"))
            .split('#')
            .next()
            .unwrap()
            .trim()
            .to_string()
    };
    let (q0, rest) = (line("q0 = ["), line("rest = ["));
    let roles = within_reach_sim::assets::ROLES
        .replace("q0 = [-0.2, 0.05, -1.15, -0.95, 1.2, 0.2, 0.25]", &q0)
        .replace("rest = [1.4, -0.54, 1.39, -0.61, 0.25, -0.67, 0.26]", &rest);
    std::fs::write(dir.path().join("roles.toml"), roles).unwrap();
    let o = run(&["check", "--robot", dir.path().to_str().unwrap()]);
    assert!(o.status.success(), "the suggested {q0} / {rest}: {}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(text.contains("ok: arm.q0:") && text.contains("ok: arm.rest:"), "{text}");
    let o = run(&["check", "--robot", dir.path().to_str().unwrap(), "--suggest", "0"]);
    assert!(
        !o.status.success() && stderr(&o).contains("--suggest 0"),
        "{}",
        stderr(&o)
    );
}

/// The tiny preset end to end on the Panda of `assets/robots/panda`: a third-party arm with
/// meshes (visual ones for the cameras), prismatic fingers and 2 touch areas, mounted beside the
/// built-in robot's head. The run's copy is one URDF that `eval` reads.
#[test]
fn the_tiny_pipeline_runs_on_the_panda_mounted_beside_the_head() {
    let body = assets().join("robots/panda");
    let o = run(&["check", "--robot", body.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let dir = tempfile::tempdir().expect("a temporary directory");
    let out = dir.path().join("run");
    let o = run_tiny_on(&body, &out);
    assert!(o.status.success(), "{}", stderr(&o));
    let urdf = std::fs::read_to_string(out.join("robot/body.urdf")).unwrap();
    assert!(
        !urdf.contains("<mount") && urdf.contains("panda_joint7"),
        "the mount is resolved in the copy"
    );
    assert!(out.join("robot/franka_panda/meshes/visual/hand.obj").is_file());
    assert!(out.join("robot/franka_panda/meshes/collision/hand.obj").is_file());
    let pairs = std::fs::read_to_string(out.join("hand_eye/pairs.csv")).unwrap();
    assert_eq!(
        pairs.lines().next(),
        Some("q0,q1,q2,q3,q4,q5,q6,tilt,pan_left,pan_right")
    );
    let o = run(&["eval", out.to_str().unwrap(), "--fast"]);
    assert!(o.status.success(), "eval on the run's own copy: {}", stderr(&o));
}

/// The tiny preset end to end on a body with meshes: the built-in robot with every box of its
/// collision shapes written as an STL mesh (in millimetres, with the URDF's scale, under a ROS
/// package path). The run keeps the meshes in its copy, and `eval` reads the copy.
#[test]
fn the_tiny_pipeline_runs_on_a_body_with_meshes() {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let body = dir.path().join("mesh-body");
    let (urdf, n) =
        within_reach_sim::mesh::write_boxes_as_meshes(within_reach_sim::assets::URDF, &body, "body_description")
            .unwrap();
    assert!(n >= 4, "the built-in robot has boxes: {n}");
    std::fs::write(body.join("robot.urdf"), &urdf).unwrap();
    std::fs::write(body.join("roles.toml"), within_reach_sim::assets::ROLES).unwrap();
    let o = run(&["check", "--robot", body.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));

    let out = dir.path().join("run");
    let o = run_tiny_on(&body, &out);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.join("summary.json").exists());
    // box0 is the torso's visual (what the cameras draw), box1 its collision
    for n in [0, 1] {
        assert!(
            out.join(format!("robot/body_description/meshes/box{n}.stl")).is_file(),
            "the copy keeps its meshes"
        );
    }
    let o = run(&["eval", out.to_str().unwrap(), "--fast"]);
    assert!(o.status.success(), "eval on the run's own copy: {}", stderr(&o));
}

/// The built-in robot with a 6-joint arm (its wrist yaw fixed) and 6 touch areas (the proximal
/// areas of the index and middle fingers no longer sensed), in `dir/six`.
fn six_joint_body(dir: &Path) -> PathBuf {
    let body = dir.join("six");
    std::fs::create_dir_all(&body).unwrap();
    let (urdf, roles) = within_reach_sim::assets::six_joint_variant();
    std::fs::write(body.join("robot.urdf"), urdf).unwrap();
    std::fs::write(body.join("roles.toml"), roles).unwrap();
    body
}

/// The tiny preset end to end on a body of 6 arm joints and 6 touch areas, the presets unchanged:
/// stage 2's pairs have one column per joint, stage 3's networks take the 15-value state and
/// give a 6-value action, `eval` reads the run's copy, and the run refuses the 7-joint robot.
#[test]
fn the_tiny_pipeline_runs_on_an_arm_of_six_joints() {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let body = six_joint_body(dir.path());
    let world = within_reach_sim::World::from_robot(
        within_reach_sim::RobotFiles::load(&body, None).unwrap(),
        within_reach_sim::SimConfig::default(),
    )
    .unwrap();
    assert_eq!((world.arm_dof(), world.touch_areas()), (6, 6));
    let out = dir.path().join("run");
    let o = run_tiny_on(&body, &out);
    assert!(o.status.success(), "{}", stderr(&o));
    let pairs = std::fs::read_to_string(out.join("hand_eye/pairs.csv")).unwrap();
    assert_eq!(pairs.lines().next(), Some("q0,q1,q2,q3,q4,q5,tilt,pan_left,pan_right"));
    // the reaching policy's first layer reads 3 + 6 + 6 values, its last gives 6
    let cfg = within_reach_stages::reach::ReachConfig::preset(within_reach_stages::config::Preset::Tiny);
    let bound = cfg.for_body(&world).unwrap();
    assert_eq!((bound.ddpg.obs_dim, bound.ddpg.action_dim), (15, 6));
    assert_eq!(bound.noise.sigma, vec![0.01, 0.01, 0.01, 0.04, 0.04, 0.04]);
    // per-joint values of another length are refused against the body, naming the key
    let mut wrong = cfg.clone();
    wrong.q0 = Some(vec![0.0; 7]);
    let e = wrong.for_body(&world).unwrap_err().to_string();
    assert!(e.contains("q0") && e.contains("6 joints"), "{e}");
    let mut wrong = cfg.clone();
    wrong.noise.sigma = vec![0.1; 5];
    let e = wrong.for_body(&world).unwrap_err().to_string();
    assert!(e.contains("noise.sigma"), "{e}");
    within_reach_learn::Ddpg::load(&out.join("reach/policy.safetensors"), &bound.ddpg)
        .expect("the saved policy has the 6-joint widths");
    let o = run(&["eval", out.to_str().unwrap(), "--fast"]);
    assert!(o.status.success(), "eval on the run's own copy: {}", stderr(&o));
    // a stage's evaluation takes the robot after the subcommand too
    let stage2 = out.join("hand_eye");
    let o = run(&[
        "eval",
        "hand-eye",
        stage2.to_str().unwrap(),
        "--episodes",
        "2",
        "--poses",
        "5",
        "--robot",
        body.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "eval hand-eye DIR --robot: {}", stderr(&o));
    // an unfinished run (its completion file gone) resumed on the 7-joint robot is refused
    std::fs::remove_file(out.join("summary.json")).unwrap();
    let builtin = assets().join("robots/within-reach");
    let o = run(&[
        "run",
        "--resume",
        out.to_str().unwrap(),
        "--quiet",
        "--robot",
        builtin.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("trained on another robot"), "{}", stderr(&o));
}
