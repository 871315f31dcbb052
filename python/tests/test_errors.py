"""Bad arguments are Python exceptions that say what is wrong, never a crash."""

import gymnasium as gym
import numpy as np
import pytest

import within_reach
from within_reach.envs import FixationEnv, HandEyeEnv, ReachEnv, ReachVectorEnv


@pytest.fixture(scope="module")
def reach(tiny_run):
    env = ReachEnv(tiny_run, ground_truth=False)
    env.reset(seed=0)
    return env


@pytest.mark.parametrize(
    "action, error, words",
    [
        (np.zeros(6, np.float32), ValueError, "shape (7,)"),
        (np.zeros((7, 1), np.float32), ValueError, "shape (7,)"),
        ([0.0] * 8, ValueError, "expected 7 numbers"),
        (np.array([np.nan] + [0.0] * 6, np.float32), ValueError, "finite"),
        (np.array(["a"] * 7), TypeError, "real numbers"),
        (np.zeros(7, bool), TypeError, "real numbers"),
        ("forward", TypeError, "numbers"),
        (None, TypeError, "sequence"),
    ],
)
def test_bad_actions(reach, action, error, words):
    with pytest.raises(error, match="action") as e:
        reach.step(action)
    assert words in str(e.value)


def test_actions_of_other_dtypes_are_converted(reach):
    a = reach.step(np.zeros(7, np.float64))
    b = reach.step([0] * 7)
    assert a[0].dtype == np.float32 and b[0].dtype == np.float32


def test_run_directories(tiny_run, tmp_path):
    with pytest.raises(within_reach.Error, match="not a directory"):
        ReachEnv(tmp_path / "missing")
    with pytest.raises(within_reach.Error, match="config.toml"):
        ReachEnv(tmp_path)  # an empty directory is not a stage 2
    with pytest.raises(within_reach.Error, match="stage-2"):
        ReachEnv(tiny_run / "fixation")  # a stage 1 is not a stage 2
    with pytest.raises(TypeError, match="run"):
        ReachEnv(42)
    with pytest.raises(ValueError, match="run"):
        ReachVectorEnv(num_envs=2)


@pytest.mark.parametrize(
    "kwargs, error, words",
    [
        ({"reward": "teacher"}, ValueError, "reward"),
        ({"objects": "all"}, ValueError, "objects"),
        ({"preset": "fast"}, ValueError, "preset"),
        ({"config": {"nope": 1}}, within_reach.Error, "nope"),
        ({"config": {"max_steps": 0}}, within_reach.Error, "max_steps"),
        ({"config": {"max_steps": "many"}}, within_reach.Error, "max_steps"),
        ({"render_mode": "human"}, ValueError, "render_mode"),
        ({"colour": True}, TypeError, "colour"),
    ],
)
def test_bad_options(tiny_run, kwargs, error, words):
    with pytest.raises(error, match=words):
        ReachEnv(tiny_run, ground_truth=False, **kwargs)


def test_bad_reset_arguments(reach):
    with pytest.raises(ValueError, match="seed"):
        reach.reset(seed=-1)
    with pytest.raises(TypeError, match="seed"):
        reach.reset(seed=1.5)
    with pytest.raises(ValueError, match="options"):
        reach.reset(options={"object": "red box"})


def test_bad_worlds(tmp_path):
    with pytest.raises(ValueError, match="roles needs urdf"):
        within_reach.World(roles=tmp_path / "roles.toml")
    with pytest.raises(within_reach.Error, match="cannot read"):
        within_reach.World(urdf=tmp_path / "robot.urdf")
    with pytest.raises(within_reach.Error, match="no .urdf file"):
        within_reach.World(urdf=tmp_path)
    with pytest.raises(within_reach.Error):
        within_reach.World(urdf=tmp_path / "robot.urdf", roles=tmp_path / "roles.toml")
    bad = tmp_path / "sim.toml"
    bad.write_text("image_width = -3\n")
    with pytest.raises(within_reach.Error, match="image_width"):
        within_reach.World(sim_config=bad)
    with pytest.raises(ValueError, match="only Reach"):
        HandEyeEnv(config={"max_steps": 3})
    with pytest.raises(TypeError, match="num_envs"):
        ReachVectorEnv(num_envs="8", run=tmp_path)


def test_bad_world_calls():
    w = within_reach.World()
    with pytest.raises(ValueError, match="delta"):
        w.step_arm([0.0] * 3)
    with pytest.raises(ValueError, match="shape"):
        w.place_object("cone", "red", [0.03] * 3, 0.0, 0.8)
    with pytest.raises(ValueError, match="colour"):
        w.place_object("box", "mauve", [0.03] * 3, 0.0, 0.8)
    with pytest.raises(ValueError, match="size"):
        w.place_object("box", "red", [0.03, 0.0, 0.03], 0.0, 0.8)
    with pytest.raises(ValueError, match="side"):
        within_reach.oracle.project(w, "middle", [0, 0.8, 0])
    with pytest.raises(ValueError, match="objects"):
        w.place_random_object(1, objects="everything")


def test_a_run_is_stepped_on_its_own_robot(tiny_run, tmp_path):
    # the run keeps the robot it trained on; an environment on it refuses another robot
    assert (tiny_run / "robot" / "roles.toml").is_file()
    other = tmp_path / "variant"
    other.mkdir()
    (other / "robot.urdf").write_text((tiny_run / "robot" / "robot.urdf").read_text())
    roles = (tiny_run / "robot" / "roles.toml").read_text()
    (other / "roles.toml").write_text(roles.replace("q0 = [-0.2,", "q0 = [-0.25,"))
    with pytest.raises(within_reach.Error, match="trained on another robot"):
        gym.make("WithinReach/Reach-v0", run=tiny_run, urdf=other)
    env = gym.make("WithinReach/Reach-v0", run=tiny_run, urdf=tiny_run / "robot")
    env.reset(seed=0)
    env.close()
