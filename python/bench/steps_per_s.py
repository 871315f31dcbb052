"""Steps per second of Reach-v0 from Python, single and vectorised, against Gymnasium-Robotics'
FetchReach-v4 in the same process (rounds interleaved, so that both see the same machine).

    python python/bench/steps_per_s.py RUN_DIR [--seconds S] [--rounds R] [--envs N]

RUN_DIR is a trained run (``within-reach run``) or a stage-2 directory. Random actions from the
action space; an environment resets when it ends (the vector env by itself, next-step). Both
go through ``gymnasium.make`` with its default wrappers. FetchReach-v4 is measured when
``gymnasium_robotics`` imports (``pip install gymnasium-robotics "mujoco<3.4"``). Prints one
line per environment: the median over rounds, steps/s, and its ratio to FetchReach-v4.
"""

import argparse
import os
import platform
import statistics
import time
import warnings

import gymnasium as gym
import numpy as np

import within_reach  # noqa: F401  (registers the environments)


def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def single(env, seconds: float) -> float:
    env.reset(seed=0)
    n, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        for _ in range(100):
            _, _, term, trunc, _ = env.step(env.action_space.sample())
            n += 1
            if term or trunc:
                env.reset()
    return n / (time.perf_counter() - start)


def vector(env, seconds: float) -> float:
    env.reset(seed=0)
    n, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        for _ in range(20):
            env.step(env.action_space.sample())
            n += env.num_envs
    return n / (time.perf_counter() - start)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("run")
    p.add_argument("--seconds", type=float, default=5.0, help="per environment and round (default 5)")
    p.add_argument("--rounds", type=int, default=3, help="rounds, the median is reported (default 3)")
    p.add_argument("--envs", type=int, default=8, help="environments of the vector env (default 8)")
    a = p.parse_args()
    cases = {
        "WithinReach/Reach-v0": (single, gym.make("WithinReach/Reach-v0", run=a.run)),
        f"WithinReach/Reach-v0 x{a.envs} (vector)": (
            vector,
            gym.make_vec("WithinReach/Reach-v0", num_envs=a.envs, run=a.run),
        ),
    }
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            import gymnasium_robotics

            gym.register_envs(gymnasium_robotics)
            cases["FetchReach-v4"] = (single, gym.make("FetchReach-v4"))
    except ImportError:
        print("gymnasium_robotics is not installed: FetchReach-v4 not measured")
    rates = {k: [] for k in cases}
    for _ in range(a.rounds):
        for name, (measure, env) in cases.items():
            rates[name].append(measure(env, a.seconds))
    print(f"{cpu_model()}, {os.cpu_count()} CPUs; median of {a.rounds} rounds of {a.seconds:g} s")
    fetch = statistics.median(rates["FetchReach-v4"]) if "FetchReach-v4" in rates else None
    for name, r in rates.items():
        m = statistics.median(r)
        ratio = f"  {m / fetch:5.1f}x FetchReach-v4" if fetch else ""
        print(f"{name:40s} {m:10.0f} steps/s{ratio}   (rounds: {', '.join(f'{v:.0f}' for v in r)})")


if __name__ == "__main__":
    main()
