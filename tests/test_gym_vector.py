"""BHAReach-v0's native vector env (bha.gym.vector_env): gymnasium.make_vec with the vector entry point,
each env equal to a single env seeded the same (against Gymnasium's own SyncVectorEnv, autoresets and
the registry's time limit included), bad input named."""

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium", reason="the gym extra is not installed")

import bha.gym  # noqa: E402,F401 - registers BHAReach-v0
from bha.gym.vector_env import BHAReachVectorEnv  # noqa: E402
from tests.promises import assert_same_bits  # noqa: E402


def _run(env, steps: int, seeds: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """The reset's observations, and the observations, rewards and flags of ``steps`` steps of random
    actions (one row per step)."""
    rng = np.random.default_rng(3)
    obs, _ = env.reset(seed=seeds)
    first, out = np.concatenate([obs[k].ravel() for k in sorted(obs)]), []
    for _ in range(steps):
        a = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
        obs, r, term, trunc, info = env.step(a)
        out.append(np.concatenate([*(obs[k].ravel() for k in sorted(obs)), r, term, trunc, info["is_success"], info["time"]]))
    return first, np.stack(out)


@pytest.mark.parametrize("plant, n, steps, kw", [("cc", 4, 50, {"tolerance": 0.2, "terminate_on_success": True}),
                                                 ("twin", 3, 12, {})], ids=["cc", "twin"])
def test_make_vec_equals_n_single_envs_seeded_the_same(plant, n, steps, kw):
    """Seeded 0..n-1: every observation, reward and flag equals Gymnasium's SyncVectorEnv of n single
    envs, to the bit, across autoresets (time limit 5 steps; on CC a wide tolerance ends episodes early)."""
    args = dict(plant=plant, max_episode_steps=5, **kw)
    if plant == "cc":
        args["plant_kwargs"] = {"q_noise_std": 1e-3, "x_noise_std": 1e-3}
    vec = gymnasium.make_vec("BHAReach-v0", num_envs=n, vectorization_mode="vector_entry_point", **args)
    assert isinstance(vec.unwrapped, BHAReachVectorEnv)
    sync = gymnasium.make_vec("BHAReach-v0", num_envs=n, vectorization_mode="sync", **args)
    seeds = list(range(n))
    (first, got), (first_sync, want) = _run(vec, steps, seeds), _run(sync, steps, seeds)
    assert_same_bits(first, first_sync)
    assert_same_bits(got, want)
    assert got[:, -3 * n : -2 * n].any()  # truncated: the time limit ended episodes, and the autoreset followed
    if kw.get("terminate_on_success"):
        assert got[:, -4 * n : -3 * n].any()  # and success ended some (terminated)
    vec.close(), sync.close()


def test_time_limit_comes_from_the_registry_and_success_continues_by_default():
    vec = gymnasium.make_vec("BHAReach-v0", num_envs=2, vectorization_mode="vector_entry_point", plant="cc")
    assert vec.unwrapped.max_episode_steps == 100 and vec.unwrapped.terminate_on_success is False
    obs, _ = vec.reset(seed=0)
    assert vec.unwrapped.compute_terminated(obs["achieved_goal"], obs["achieved_goal"]).tolist() == [False, False]
    np.testing.assert_array_equal(vec.unwrapped.compute_reward(obs["achieved_goal"], obs["achieved_goal"]), [0.0, 0.0])


@pytest.mark.parametrize("kwargs, match", [({"num_envs": 0}, "^num_envs"), ({"max_episode_steps": 0}, "^max_episode_steps"),
                                           ({"render_mode": "rgb_array"}, "^render_mode"), ({"action": "pressure"}, "^action"),
                                           ({"plant": "real"}, "^plant")])
def test_bad_arguments_name_them(kwargs, match):
    with pytest.raises(ValueError, match=match):
        BHAReachVectorEnv(**{"plant": "cc", **kwargs})


def test_bad_actions_seeds_and_options_name_them():
    vec = BHAReachVectorEnv(num_envs=2, plant="cc")
    with pytest.raises(ValueError, match="^seed"):
        vec.reset(seed=[1, 2, 3])
    with pytest.raises(ValueError, match="^options"):
        vec.reset(options={"goal": 1})
    vec.reset(seed=0)
    with pytest.raises(ValueError, match="^actions"):
        vec.step(np.zeros((3, 9)))
