//! The binary as a user meets it: outputs on success, a clear message and a non-zero exit on
//! bad input.
use std::path::Path;
use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_within-reach"))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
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
    let roles = assets().join("roles.toml");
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
    let roles_text = std::fs::read_to_string(assets().join("roles.toml")).expect("shipped roles");
    let roles = dir.path().join("bad_roles.toml");
    std::fs::write(&roles, roles_text.replace("\"wrist_yaw\"", "\"wrist_twist\"")).expect("write");
    let urdf = assets().join("within_reach.urdf");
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
    let good = assets().join("roles.toml");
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
