"""Train a Stable-Baselines3 agent on Reach-v0 from a run's stage 2, then measure its reaching
performance against the ground truth.

    pip install "./python[sb3]"
    python python/examples/sb3_reach.py RUN_DIR [--algo td3|sac|ddpg] [--steps N] [--envs K]
                                        [--episodes E] [--seed S] [--save FILE]

RUN_DIR is a trained run (``within-reach run``) or a stage-2 directory: its pi_fix fixates each
object (the gaze ``q_cam_fix``) and its f_eta gives eq. (10)'s shaping. The agent learns on
``--envs`` environments (Stable-Baselines3's own vector env of ``gymnasium.make`` environments),
then plays ``--episodes`` fresh placements with its deterministic policy. The reaching
performance is the paper's: the share of the reachable placements (by the simulator's ground
truth, ``info["reachable"]``, which the agent never observes) whose episode ends with the palm
on the object. The paper's own DDPG is ``within-reach train reach --from RUN_DIR/hand_eye``.
"""

import argparse

import gymnasium as gym
import numpy as np

import within_reach  # noqa: F401  (registers WithinReach/Reach-v0)


def evaluate(model, run: str, episodes: int, seed: int) -> dict:
    """The deterministic policy on `episodes` fresh placements, labelled by the ground truth."""
    env = gym.make("WithinReach/Reach-v0", run=run, objects="seen")
    touched = {True: 0, False: 0}
    total = {True: 0, False: 0}
    steps = []
    obs, info = env.reset(seed=seed)
    for _ in range(episodes):
        reachable = info["reachable"]
        while True:
            action, _ = model.predict(obs, deterministic=True)
            obs, _, term, trunc, step_info = env.step(action)
            if term or trunc:
                break
        total[reachable] += 1
        touched[reachable] += int(term)
        if term:
            steps.append(step_info["t"])
        obs, info = env.reset()
    return {
        "reaching_performance": touched[True] / max(total[True], 1),
        "reachable": total[True],
        "unreachable_touched": touched[False],
        "median_steps": float(np.median(steps)) if steps else float("nan"),
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("run", help="a whole run or a stage-2 directory")
    p.add_argument("--algo", choices=["td3", "sac", "ddpg"], default="td3")
    p.add_argument("--steps", type=int, default=300_000, help="training steps over all envs (default 300 000)")
    p.add_argument("--envs", type=int, default=4, help="training environments (default 4)")
    p.add_argument("--episodes", type=int, default=500, help="evaluation episodes (default 500)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--save", help="where to save the trained model (a .zip)")
    a = p.parse_args()

    from stable_baselines3 import DDPG, SAC, TD3
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.noise import NormalActionNoise

    env = make_vec_env(
        "WithinReach/Reach-v0",
        n_envs=a.envs,
        seed=a.seed,
        env_kwargs={"run": a.run, "ground_truth": False},
    )
    n_actions = env.action_space.shape[0]
    # Stable-Baselines3 adds the noise in its [-1, 1] action space: 0.4 is 40% of the bound
    sigma = 0.4
    common = {"learning_starts": 2000, "gamma": 0.95, "seed": a.seed, "verbose": 1, "train_freq": 1, "gradient_steps": 1}
    if a.algo == "sac":
        model = SAC("MlpPolicy", env, **common)
    else:
        noise = NormalActionNoise(np.zeros(n_actions), sigma * np.ones(n_actions))
        cls = TD3 if a.algo == "td3" else DDPG
        model = cls("MlpPolicy", env, action_noise=noise, **common)
    model.learn(total_timesteps=a.steps, log_interval=50)
    if a.save:
        model.save(a.save)
    result = evaluate(model, a.run, a.episodes, seed=10_000 + a.seed)
    print(
        f"{a.algo.upper()} after {a.steps} steps: reaching performance {100 * result['reaching_performance']:.1f}% "
        f"of {result['reachable']} reachable placements (deterministic policy), "
        f"{result['unreachable_touched']} unreachable touched, median {result['median_steps']:.0f} steps to touch"
    )


if __name__ == "__main__":
    main()
