"""The three stages' tasks as Gymnasium environments, stepped in Rust.

Each task is the paper's (the stage files of the Rust crate ``within-reach-stages`` document
them); the rewards are the robot's own weak supervision unless ``reward="oracle"`` asks for the
simulator's geometry in its place.

``WithinReach/Fixation-v0`` (stage 1)
    The arm at rest, a random object on the table, the head at random until the robot's
    localiser sees the object in both images. Observation: ``{"left", "right"}`` camera images
    (uint8, (64, 64, 3) with the quick preset's colour cameras) and ``"head"`` (tilt, pan_left,
    pan_right, radians). Action: a head step (3,). Reward: stage 1's, on where the anomaly
    localiser finds the object (``reward="robot"``; the localiser of a stage-1 run with
    ``run=DIR``, else recorded at construction from the empty scene) or on the object's projected
    centre (``reward="oracle"``). Terminated when both eyes centre it; truncated after 16 steps.
``WithinReach/HandEye-v0`` (stage 2)
    The arm at a random pose of stage 2's domain, the head at random until the finger motion
    shows the hand in both images; grey images (64, 64). The same actions and reward rule on
    where the finger motion finds the hand (``"robot"``) or the palm centre's projection
    (``"oracle"``).
``WithinReach/Reach-v0`` (stage 3, Algorithm 1)
    ``run=DIR``: a trained run (``within-reach run``) or a stage-2 directory. Each episode
    places a random object, fixates it with the run's pi_fix (the gaze ``q_cam_fix``) and puts
    the arm at q0. Observation: ``q_cam_fix`` (3), the arm angles (one per arm joint) and the
    touch bits (one per touch area): the paper's 18 values on the built-in robot (7 joints, 8
    areas). Action: ``delta q``, one per arm joint, within the preset's bounds. Reward: eq. (10) with the
    run's f_eta (``"robot"``), or with the palm's true fixation angles (``"oracle"``).
    Terminated when the palm touches the object; truncated after N_max steps. A refused step is
    followed by the backward action (one step of the budget) and the observation is the state
    after it. ``info["reachable"]`` is the ground truth (``ground_truth=True``).

Every environment has a vector version (``gymnasium.make_vec(id, num_envs=N)``) that steps its
environments in parallel in Rust with the GIL released; finished environments reset at their
next step (``AutoresetMode.NEXT_STEP``).
"""

from __future__ import annotations

import os
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ._within_reach import EnvCore, VecEnvCore

__all__ = [
    "FixationEnv",
    "HandEyeEnv",
    "ReachEnv",
    "FixationVectorEnv",
    "HandEyeVectorEnv",
    "ReachVectorEnv",
]

_RENDER_MODES = ["rgb_array"]


def _spaces(desc: dict) -> tuple[spaces.Space, spaces.Box]:
    vector = spaces.Box(desc["vector_low"], desc["vector_high"], dtype=np.float32)
    action = spaces.Box(desc["action_low"], desc["action_high"], dtype=np.float32)
    shape = tuple(desc["image_shape"])
    if not shape:
        return vector, action
    image = spaces.Box(0, 255, shape=shape, dtype=np.uint8)
    return spaces.Dict({"left": image, "right": image, "head": vector}), action


def _check_render_mode(render_mode: str | None) -> None:
    if render_mode is not None and render_mode not in _RENDER_MODES:
        raise ValueError(f"render_mode: {render_mode!r}; expected None or one of {_RENDER_MODES}")


def _check_options(options: dict | None) -> None:
    if options:
        raise ValueError(f"options: {sorted(options)} not understood; reset takes no options")


def _path(run: str | os.PathLike | None) -> str | None:
    if run is None:
        return None
    if not isinstance(run, (str, os.PathLike)):
        raise TypeError(f"run: expected a path, got {type(run).__name__}")
    return os.fspath(run)


def _seed(seed: Any) -> int | None:
    if seed is None:
        return None
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"seed: expected an int, got {type(seed).__name__}")
    if seed < 0:
        raise ValueError(f"seed: {seed}; expected an int >= 0")
    return int(seed)


class _TaskEnv(gym.Env):
    metadata = {"render_modes": _RENDER_MODES, "render_fps": 10}
    _task = ""

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        _check_render_mode(render_mode)
        if "run" in kwargs:
            kwargs["run"] = _path(kwargs["run"])
        self._core = EnvCore(self._task, **kwargs)
        self.render_mode = render_mode
        self.observation_space, self.action_space = _spaces(self._core.spaces())
        self._reset_once = False

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        seed = _seed(seed)
        _check_options(options)
        super().reset(seed=seed)
        if seed is None and not self._reset_once:
            # a first reset without a seed draws one from Gymnasium's generator
            seed = int(self.np_random.integers(0, 2**63 - 1))
        self._reset_once = True
        return self._core.reset(seed)

    def step(self, action):
        if not self._reset_once:
            raise gym.error.ResetNeeded("call reset() before step()")
        return self._core.step(action)

    def render(self):
        if self.render_mode == "rgb_array":
            return self._core.render()
        return None

    @property
    def world(self):
        """A copy of the simulator as it is now (a :class:`within_reach.World`)."""
        return self._core.world()


class FixationEnv(_TaskEnv):
    """Stage 1: fixate an object (see the module's documentation).

    Arguments: ``run`` (a stage-1 directory or a whole run: its localiser gives the reward),
    ``reward`` ("robot" or "oracle"), ``objects`` ("seen" or "unseen"), ``urdf``/``roles``
    (another robot: a robot folder, or a URDF and its roles file; with ``run``, the run's own
    robot is used and another one is refused), ``sim_config`` (the simulator's settings, TOML), ``render_mode``.
    """

    _task = "fixation"

    def __init__(self, run=None, reward="robot", objects="seen", render_mode=None, **kwargs):
        super().__init__(render_mode, run=run, reward=reward, objects=objects, **kwargs)


class HandEyeEnv(_TaskEnv):
    """Stage 2: fixate the own hand (see the module's documentation).

    Arguments: ``reward`` ("robot" or "oracle"), ``urdf``/``roles``, ``sim_config``,
    ``render_mode``.
    """

    _task = "hand_eye"

    def __init__(self, reward="robot", render_mode=None, **kwargs):
        super().__init__(render_mode, reward=reward, **kwargs)


class ReachEnv(_TaskEnv):
    """Stage 3: touch the object with the palm (see the module's documentation).

    Arguments: ``run`` (required: a whole run or a stage-2 directory), ``reward`` ("robot" or
    "oracle"), ``objects`` ("seen" or "unseen"), ``preset`` ("quick", "paper" or "tiny": stage
    3's settings; by default those the run was trained with, or the quick preset's for a
    stage-2 directory alone), ``config`` (a dict of stage 3's keys over the preset, e.g.
    ``{"max_steps": 50}``), ``ground_truth`` (``info["reachable"]``; building it takes a few
    seconds), ``urdf``/``roles``, ``sim_config``, ``render_mode``.
    """

    _task = "reach"

    def __init__(self, run, reward="robot", objects="seen", preset=None, render_mode=None, **kwargs):
        super().__init__(render_mode, run=run, reward=reward, objects=objects, preset=preset, **kwargs)

    @property
    def config(self) -> dict:
        """Stage 3's settings in use (N_max, q0, the action bounds, eq. (10)'s scale, ...)."""
        return self._core.reach_config()


class _TaskVectorEnv(VectorEnv):
    metadata = {"render_modes": _RENDER_MODES, "render_fps": 10, "autoreset_mode": AutoresetMode.NEXT_STEP}
    _task = ""

    def __init__(self, num_envs: int = 1, render_mode: str | None = None, **kwargs: Any) -> None:
        _check_render_mode(render_mode)
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)):
            raise TypeError(f"num_envs: expected an int, got {type(num_envs).__name__}")
        if "run" in kwargs:
            kwargs["run"] = _path(kwargs["run"])
        self._core = VecEnvCore(self._task, int(num_envs), **kwargs)
        self.num_envs = int(num_envs)
        self.render_mode = render_mode
        self.single_observation_space, self.single_action_space = _spaces(self._core.spaces())
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._reset_once = False

    def reset(self, *, seed: int | list | None = None, options: dict | None = None):
        _check_options(options)
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, (list, tuple)):
            if len(seed) != self.num_envs:
                raise ValueError(f"seed: {len(seed)} seeds for {self.num_envs} environments")
            seeds = [_seed(s) for s in seed]
        else:
            first = _seed(seed)
            seeds = [first + i for i in range(self.num_envs)]
        super().reset(seed=seeds[0] if seed is not None else None)
        if seed is None and not self._reset_once:
            seeds = [int(s) for s in self.np_random.integers(0, 2**63 - 1, size=self.num_envs)]
        self._reset_once = True
        return self._core.reset(seeds)

    def step(self, actions):
        if not self._reset_once:
            raise gym.error.ResetNeeded("call reset() before step()")
        return self._core.step(actions)

    def render(self):
        if self.render_mode == "rgb_array":
            return self._core.render(0)
        return None


class FixationVectorEnv(_TaskVectorEnv):
    """``num_envs`` :class:`FixationEnv` stepped together in Rust (same arguments)."""

    _task = "fixation"

    def __init__(self, num_envs=1, run=None, reward="robot", objects="seen", render_mode=None, **kwargs):
        super().__init__(num_envs, render_mode, run=run, reward=reward, objects=objects, **kwargs)


class HandEyeVectorEnv(_TaskVectorEnv):
    """``num_envs`` :class:`HandEyeEnv` stepped together in Rust (same arguments)."""

    _task = "hand_eye"

    def __init__(self, num_envs=1, reward="robot", render_mode=None, **kwargs):
        super().__init__(num_envs, render_mode, reward=reward, **kwargs)


class ReachVectorEnv(_TaskVectorEnv):
    """``num_envs`` :class:`ReachEnv` stepped together in Rust (same arguments)."""

    _task = "reach"

    def __init__(self, num_envs=1, run=None, reward="robot", objects="seen", preset=None, render_mode=None, **kwargs):
        if run is None:
            raise ValueError("run: Reach needs a trained run directory (a whole run, or a stage-2 directory)")
        super().__init__(num_envs, render_mode, run=run, reward=reward, objects=objects, preset=preset, **kwargs)
