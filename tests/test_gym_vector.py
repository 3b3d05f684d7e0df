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
                                           ({"render_mode": "human"}, "^render_mode"), ({"action": "pressure"}, "^action"),
                                           ({"plant": "real"}, "^plant"), ({"render_envs": 0}, "^render_envs"),
                                           ({"num_envs": 2, "render_envs": 3}, "^render_envs")])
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


def test_pressure_actions_equal_n_single_envs_seeded_the_same():
    """action="pressure" on the batch (TwinBatch.hold_pressure): SyncVectorEnv's single envs to the bit,
    across an autoreset."""
    args = dict(action="pressure", max_episode_steps=4)
    vec = gymnasium.make_vec("BHAReach-v0", num_envs=2, vectorization_mode="vector_entry_point", **args)
    sync = gymnasium.make_vec("BHAReach-v0", num_envs=2, vectorization_mode="sync", **args)
    assert vec.unwrapped.spec_env.box.unit == "bar"
    (first, got), (first_sync, want) = _run(vec, 7, [4, 5]), _run(sync, 7, [4, 5])
    assert_same_bits(first, first_sync)
    assert_same_bits(got, want)
    vec.close(), sync.close()


def test_render_cc_grid_of_the_first_envs():
    """render_envs=3 of 4 envs: a 2 x 2 grid of (height, 2 width) frames, env i in tile (i // 2, i % 2),
    the unused tile white; render_envs=1 gives env 0's frame alone."""
    vec = BHAReachVectorEnv(num_envs=4, plant="cc", render_mode="rgb_array", render_envs=3, width=40, height=30)
    with pytest.raises(gymnasium.error.ResetNeeded):
        vec.render()
    vec.reset(seed=0)
    img = vec.render()
    assert img.shape == (60, 160, 3) and img.dtype == np.uint8
    assert (img[30:, 80:] == 255).all() and img[:30, :80].std() > 5 and img[30:, :80].std() > 5
    assert not np.array_equal(img[:30, :80], img[:30, 80:])  # other targets, other frames
    one = BHAReachVectorEnv(num_envs=2, plant="cc", render_mode="rgb_array", width=40, height=30)
    one.reset(seed=0)
    np.testing.assert_array_equal(one.render(), img[:30, :80])  # env 0 seeded 0 in both
    assert BHAReachVectorEnv(num_envs=2, plant="cc").render() is None
    vec.close(), one.close()


def test_render_twin_grid(tmp_path):
    """The twin's scene per env, offscreen (EGL or OSMesa, as the single env), in a fresh interpreter:
    two envs side by side (a grid of ceil(sqrt(2)) = 2 columns, one row)."""
    import json

    from tests.test_gym_env import NO_GL, _fresh_python

    code = (
        "import json, gymnasium, numpy as np, bha.gym\n"
        "v = gymnasium.make_vec('BHAReach-v0', num_envs=3, vectorization_mode='vector_entry_point', render_mode='rgb_array', render_envs=2, width=120, height=90)\n"
        "v.reset(seed=0)\n"
        "img = v.render()\n"
        "print(json.dumps({'shape': list(img.shape), 'std': float(img.std()), 'tiles_differ': int((img[:, :240] != img[:, 240:]).any(axis=-1).sum())}))\n"
    )
    out = _fresh_python(code, tmp_path)
    if out.returncode != 0 and NO_GL in out.stderr:
        pytest.skip(f"no OpenGL backend: {out.stderr.strip().splitlines()[-1]}")
    assert out.returncode == 0, out.stderr[-3000:]
    r = json.loads(out.stdout.strip().splitlines()[-1])
    assert r["shape"] == [90, 480, 3] and r["std"] > 5 and r["tiles_differ"] > 20  # env 1's target is elsewhere
