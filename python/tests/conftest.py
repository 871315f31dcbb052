"""Shared fixtures: a tiny trained run (seconds) made by the repository's binary."""

import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


def binary() -> pathlib.Path:
    """The `within-reach` binary: $WITHIN_REACH_BIN, or the workspace's release build."""
    path = pathlib.Path(os.environ.get("WITHIN_REACH_BIN", ROOT / "target" / "release" / "within-reach"))
    if not path.exists():
        pytest.fail(f"{path} not found: build it with `cargo build --release` (or set WITHIN_REACH_BIN)")
    return path


_RUNS: dict = {}


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory) -> pathlib.Path:
    """A whole run of the tiny preset (nothing is learned; its artifacts have the real shapes),
    trained once per pytest process."""
    if "tiny" not in _RUNS:
        out = tmp_path_factory.mktemp("runs") / "tiny"
        subprocess.run(
            [str(binary()), "run", "--preset", "tiny", "--seed", "1", "--quiet", "--out", str(out)],
            check=True,
            capture_output=True,
        )
        _RUNS["tiny"] = out
    return _RUNS["tiny"]
