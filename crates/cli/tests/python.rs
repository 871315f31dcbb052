//! The Python package's tests (`python/tests`, pytest), run by `cargo test` so that the README's
//! one test command runs every test. The package is built from `./python` into a virtual
//! environment under `target/python-venv` (maturin, numpy, gymnasium and pytest from PyPI on the
//! first run), in a build directory of its own (`target/python-build`: this `cargo test` holds
//! the workspace's) at opt-level 1, and its tests train their tiny run with this crate's binary.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn run(what: &str, cmd: &mut Command) {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("{what}: cannot start it: {e} (the Python tests need python3 with venv and pip)"));
    assert!(
        out.status.success(),
        "{what} failed ({}):\n{}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn the_python_package_passes_its_tests() {
    let root = root();
    let venv = root.join("target/python-venv");
    let python = venv.join("bin/python");
    if !python.exists() {
        run(
            "python3 -m venv",
            Command::new("python3").arg("-m").arg("venv").arg(&venv),
        );
    }
    run(
        "pip install ./python[test]",
        Command::new(&python)
            .args([
                "-m",
                "pip",
                "install",
                "--quiet",
                "--disable-pip-version-check",
                "./python[test]",
            ])
            .env("CARGO_TARGET_DIR", root.join("target/python-build"))
            // the tests step tiny environments, so the extension is compiled at opt-level 1 to
            // shorten this build (the same numbers: Rust does no fast-math at any level)
            .env("CARGO_PROFILE_RELEASE_OPT_LEVEL", "1")
            .env("CARGO_PROFILE_RELEASE_DEBUG", "false")
            .current_dir(&root),
    );
    run(
        "pytest python/tests",
        Command::new(&python)
            .args(["-m", "pytest", "-q", "python/tests"])
            .env("WITHIN_REACH_BIN", env!("CARGO_BIN_EXE_within-reach"))
            .current_dir(&root),
    );
}
