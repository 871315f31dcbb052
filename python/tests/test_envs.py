"""The Gymnasium contract of the three environments and their vector versions."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import within_reach
from within_reach.envs import FixationEnv, HandEyeEnv, ReachEnv, ReachVectorEnv

IDS = ["WithinReach/Fixation-v0", "WithinReach/HandEye-v0", "WithinReach/Reach-v0"]


def kwargs_for(env_id, run, **extra):
    """Fast construction: the tiny run's localiser and stages 1-2; no ground truth unless asked."""
    if env_id.endswith("Fixation-v0"):
        return {"run": run, **extra}
    if env_id.endswith("Reach-v0"):
        return {"run": run, "ground_truth": False, **extra}
    return extra


def equal(a, b):
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(equal(a[k], b[k]) for k in a)
    return np.array_equal(a, b)


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize("reward", ["robot", "oracle"])
def test_check_env_passes_without_warnings(env_id, reward, tiny_run):
    env = gym.make(env_id, render_mode="rgb_array", **kwargs_for(env_id, tiny_run, reward=reward))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
        # the passive checker of gymnasium.make sees the first reset and steps too
        env.reset(seed=0)
        for _ in range(5):
            env.step(env.action_space.sample())
    assert [str(w.message) for w in caught] == []


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_same_trajectory(env_id, tiny_run):
    def trajectory(seed):
        env = gym.make(env_id, **kwargs_for(env_id, tiny_run))
        env.action_space.seed(7)
        out = [env.reset(seed=seed)[0]]
        for _ in range(40):
            obs, r, term, trunc, _ = env.step(env.action_space.sample())
            out.append((obs, r, term, trunc))
            if term or trunc:
                out.append(env.reset()[0])
        return out

    def flat(traj):
        out = []
        for item in traj:
            for part in item if isinstance(item, tuple) else (item,):
                out.extend(part.values() if isinstance(part, dict) else [np.asarray(part)])
        return out

    a, b, c = flat(trajectory(11)), flat(trajectory(11)), flat(trajectory(12))
    assert len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b))
    assert len(a) != len(c) or not all(np.array_equal(x, y) for x, y in zip(a, c))


@pytest.mark.parametrize("env_id", IDS)
def test_observations_are_fresh_and_in_space(env_id, tiny_run):
    env = gym.make(env_id, **kwargs_for(env_id, tiny_run)).unwrapped
    obs, _ = env.reset(seed=3)
    assert env.observation_space.contains(obs)
    keep = {k: v.copy() for k, v in obs.items()} if isinstance(obs, dict) else obs.copy()
    nxt, *_ = env.step(np.zeros(env.action_space.shape, np.float32))
    assert env.observation_space.contains(nxt)
    # writing into a returned observation changes nothing the environment returns later
    for arr in obs.values() if isinstance(obs, dict) else [obs]:
        arr[...] = 0
    again, _ = env.reset(seed=3)
    assert equal(again, keep)


@pytest.mark.parametrize("env_id", IDS)
def test_step_before_reset_and_render(env_id, tiny_run):
    env = gym.make(env_id, render_mode="rgb_array", **kwargs_for(env_id, tiny_run)).unwrapped
    with pytest.raises(gym.error.ResetNeeded):
        env.step(env.action_space.sample())
    env.reset(seed=0)
    img = env.render()
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3
    assert env.metadata["render_modes"] == ["rgb_array"]
    quiet = gym.make(env_id, **kwargs_for(env_id, tiny_run)).unwrapped
    quiet.reset(seed=0)
    assert quiet.render() is None


def test_reach_truncates_at_n_max_and_counts_backward_actions(tiny_run):
    env = ReachEnv(tiny_run, ground_truth=False, config={"max_steps": 6})
    assert env.config["max_steps"] == 6
    for seed in range(5):
        env.reset(seed=seed)
        t = 0
        while True:
            obs, r, term, trunc, info = env.step(np.full(7, -0.1, np.float32))
            t = info["t"]
            assert term == info["is_success"]
            if term or trunc:
                break
        assert term or t >= 6
        assert trunc == (not term)


def test_reach_observation_is_the_robots_senses_only(tiny_run):
    """The 18 values are the gaze, the arm angles and the touch bits: nothing from the oracle."""
    env = ReachEnv(tiny_run, ground_truth=True)
    for seed in range(4):
        obs, info = env.reset(seed=seed)
        for _ in range(15):
            world = env.world
            senses = np.concatenate([obs[:3], world.arm_angles, world.touch()["touch"].astype(np.float32)])
            assert np.array_equal(obs, senses)
            assert "reachable" in info and isinstance(info["reachable"], bool)
            obs, r, term, trunc, info = env.step(env.action_space.sample())
            if term or trunc:
                break
    # the gaze is the fixation's: the head angles the world was left at by pi_fix
    obs, _ = env.reset(seed=9)
    assert np.array_equal(obs[:3], env.world.head_angles)


def test_fixation_observation_is_the_cameras(tiny_run):
    env = FixationEnv(run=tiny_run)
    obs, _ = env.reset(seed=2)
    left, right = env.world.cameras()
    assert np.array_equal(obs["left"], left) and np.array_equal(obs["right"], right)
    assert np.array_equal(obs["head"], env.world.head_angles)


@pytest.mark.parametrize("env_id", IDS)
def test_vector_env_equals_single_envs(env_id, tiny_run):
    n = 3
    kw = kwargs_for(env_id, tiny_run)
    if env_id.endswith("Reach-v0"):
        kw["config"] = {"max_steps": 5}
    vec = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kw)
    assert type(vec).__module__ == "within_reach.envs"
    singles = [gym.make(env_id, **kw).unwrapped for _ in range(n)]
    rng = np.random.default_rng(0)
    obs, _ = vec.reset(seed=100)
    single_obs = [e.reset(seed=100 + i)[0] for i, e in enumerate(singles)]
    done = [False] * n
    for _ in range(25):
        for i in range(n):
            o = {k: v[i] for k, v in obs.items()} if isinstance(obs, dict) else obs[i]
            assert equal(o, single_obs[i])
        actions = rng.uniform(vec.single_action_space.low, vec.single_action_space.high, (n,) + vec.single_action_space.shape).astype(np.float32)
        obs, rew, term, trunc, infos = vec.step(actions)
        for i, e in enumerate(singles):
            if done[i]:  # next-step autoreset: the vector resets it now, reward 0
                single_obs[i], _ = e.reset()
                assert rew[i] == 0 and not term[i] and not trunc[i]
                done[i] = False
            else:
                single_obs[i], r, te, tr, _ = e.step(actions[i])
                assert (rew[i], term[i], trunc[i]) == (np.float32(r), te, tr)
                done[i] = te or tr
    assert vec.observation_space.contains(obs)


def test_vector_env_seeds_and_infos(tiny_run):
    vec = ReachVectorEnv(num_envs=2, run=tiny_run, ground_truth=True)
    obs, infos = vec.reset(seed=[5, 6])
    assert obs.shape == (2, 18) and obs.dtype == np.float32
    assert infos["reachable"].shape == (2,) and infos["_reachable"].all()
    same, _ = vec.reset(seed=[5, 6])
    assert np.array_equal(obs, same)
    with pytest.raises(ValueError, match="actions"):
        vec.step(np.zeros((3, 7), np.float32))
    with pytest.raises(ValueError, match="seed"):
        vec.reset(seed=[1, 2, 3])


def test_registered():
    for env_id in IDS:
        assert env_id in gym.registry
    within_reach.register_envs()  # again: no error


def test_reach_takes_the_runs_own_settings_unless_a_preset_is_named(tiny_run):
    own = ReachEnv(tiny_run, ground_truth=False).config
    quick = ReachEnv(tiny_run, ground_truth=False, preset="quick").config
    alone = ReachEnv(tiny_run / "hand_eye", ground_truth=False).config
    assert own["max_steps"] == 5  # the tiny preset's N_max, as the run was trained
    assert quick["max_steps"] == 100 and alone == quick
    assert ReachEnv(tiny_run, ground_truth=False, config={"max_steps": 7}).config["max_steps"] == 7
