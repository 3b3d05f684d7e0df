"""BHAReach-v0 (bha.gym): registration, gymnasium's env checker, seeded resets, actions, episode ends,
rendering, the baseline policy and the env benchmark."""

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium", reason="the gym extra is not installed")

import bha.gym as bha_gym  # noqa: E402,F401 - registers BHAReach-v0 in this process
from bha.gym.actions import ActionBox, pressure_box  # noqa: E402
from bha.gym.env import BHAReachEnv  # noqa: E402
from bha.twin.ranges import ActuationRanges  # noqa: E402

CONTRACT = "import gymnasium as gym; from gymnasium.utils.env_checker import check_env; e = gym.make('bha.gym:BHAReach-v0'{kw}); check_env(e.unwrapped)"
NO_GL = "no offscreen OpenGL backend works"


def _fresh_python(code: str, tmp_path, timeout: int = 300) -> subprocess.CompletedProcess:
    """A new interpreter outside the repository (nothing imported, no GL backend chosen): as a user's."""
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    return subprocess.run([sys.executable, "-W", "error::UserWarning", "-c", code], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("kw", [", plant='cc'", ""], ids=["cc", "twin"])
def test_contract_check_env_without_importing_the_package(kw, tmp_path):
    """gymnasium.make("bha.gym:BHAReach-v0") imports the package and finds the env, and check_env passes (on the twin it also renders rgb_array, which needs EGL or OSMesa). Gymnasium's
    own warnings are errors here, so a warning of the checker fails the test."""
    out = _fresh_python(CONTRACT.format(kw=kw) + "; print('passed')", tmp_path)
    if out.returncode != 0 and NO_GL in out.stderr:
        pytest.skip(f"no OpenGL backend for the twin's rgb_array check: {out.stderr.strip().splitlines()[-1]}")
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.strip().endswith("passed")


def test_the_registry_owns_the_time_limit():
    bha_gym.register_envs()  # idempotent: registering again changes nothing
    gymnasium.register_envs(bha_gym)
    spec = gymnasium.spec("BHAReach-v0")
    assert spec.entry_point == "bha.gym.env:BHAReachEnv" and spec.max_episode_steps == 100
    env = gymnasium.make("BHAReach-v0", plant="cc", max_episode_steps=300)
    assert env.spec.max_episode_steps == 300
    env.reset(seed=0, options={"target": [0.0, 0.0, 1.4]})  # beyond the 1.01 m reach: never terminated
    ends = [env.step(env.action_space.sample())[2:4] for _ in range(300)]
    assert ends[:-1] == [(False, False)] * 299 and ends[-1] == (False, True)


def test_check_env_pressure_actions():
    from gymnasium.utils.env_checker import check_env

    check_env(gymnasium.make("BHAReach-v0", action="pressure").unwrapped, skip_render_check=True)


def _episode(env, seed, actions):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        out.append((obs, reward, terminated, truncated, info["distance"]))
    return out


def _same(a, b) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (tuple, list)):
        return len(a) == len(b) and all(_same(u, v) for u, v in zip(a, b))
    return bool(np.array_equal(a, b))


@pytest.mark.parametrize("plant,kw", [("twin", {}), ("twin", {"action": "pressure"}), ("cc", {"plant_kwargs": {"q_noise_std": 5e-4, "x_noise_std": 2e-4}})])
def test_seeded_reset_gives_the_same_episode(plant, kw):
    actions = np.random.default_rng(1).uniform(-1, 1, (8, 9)).astype(np.float32)
    env = BHAReachEnv(plant=plant, **kw)
    first = _episode(env, 7, actions)
    other = _episode(env, 8, actions)  # another episode in between: nothing carries over
    again = _episode(env, 7, actions)
    fresh = _episode(BHAReachEnv(plant=plant, **kw), 7, actions)
    assert _same(first, again) and _same(first, fresh)
    assert not _same(first, other)  # another seed: another target and other noise
    assert all(o[0] in env.observation_space for o in (first[1:] + other[1:]))
    # without a seed, resets continue the generator: reproducible from the first seed on
    env.reset(seed=3)
    a = [env.reset()[0] for _ in range(3)]
    env.reset(seed=3)
    b = [env.reset()[0] for _ in range(3)]
    assert _same(a, b)


@pytest.mark.parametrize("kw", [{}, {"action": "pressure"}], ids=["length", "pressure"])
def test_observations_stay_in_the_space_under_bang_bang_actions(kw):
    """Random corners of the action box, held 1-5 steps each: the most violent commands an agent can send."""
    env = BHAReachEnv(plant="twin", **kw)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(80):
        a = rng.choice([-1.0, 1.0], 9).astype(np.float32)
        for _ in range(int(rng.integers(1, 6))):
            obs = env.step(a)[0]
            assert obs in env.observation_space, {k: (v.min(), v.max()) for k, v in obs.items()}


def test_targets_come_from_the_chosen_set():
    from bha.experiments.targets import targets_path
    from bha.learning.targets import load_targets

    sets = load_targets(targets_path())
    for name, points in (("grid", sets.targets), ("inside", sets.inside)):
        env = BHAReachEnv(plant="cc", target_set=name)
        for s in range(5):
            goal = env.reset(seed=s)[0]["desired_goal"]
            assert np.min(np.linalg.norm(points - goal, axis=1)) == 0.0


def test_actions_map_minus_one_and_one_to_the_range_box():
    ranges = ActuationRanges.load()
    lo, hi = ranges.bounds()
    env = BHAReachEnv(plant="cc")
    np.testing.assert_array_equal(env.box.to_command(-np.ones(9)), lo)
    np.testing.assert_array_equal(env.box.to_command(np.ones(9)), hi)
    np.testing.assert_allclose(env.box.to_command(np.zeros(9)), (lo + hi) / 2, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(env.box.to_command(np.full(9, 3.0)), hi)  # clipped to [-1, 1] first
    np.testing.assert_allclose(env.box.to_command(env.box.to_action(0.7 * lo + 0.3 * hi)), 0.7 * lo + 0.3 * hi, atol=1e-7)
    env.reset(seed=0)
    mixed = np.array([1, -1, 1, -1, 1, -1, 1, -1, 1], dtype=np.float32)
    env.step(mixed)
    np.testing.assert_array_equal(env._last.extra["q_star"], np.where(mixed > 0, hi, lo))  # what the plant was sent
    box = pressure_box(BHAReachEnv(plant="twin", action="pressure").plant.geometry.pressure_max_per_bellow)
    np.testing.assert_array_equal(box.to_command(-np.ones(9)), np.zeros(9))
    np.testing.assert_array_equal(box.to_command(np.ones(9)), [0.9] * 3 + [1.0] * 3 + [1.2] * 3)
    with pytest.raises(ValueError, match="high"):
        ActionBox(hi, lo)


def test_terminates_within_the_tolerance_and_truncates_after_max_episode_steps():
    """terminate_on_success=True: the behaviour before issue 22."""
    env = gymnasium.make("BHAReach-v0", plant="cc", max_episode_steps=3, tolerance=0.01, terminate_on_success=True)
    a = np.full(9, 0.2, dtype=np.float32)
    env.reset(seed=0)
    palm = env.step(a)[0]["achieved_goal"]  # the noise-free CC plant reaches the same palm for the same command
    for offset, tol, ends in ((0.0, 0.01, True), (0.02, 0.01, False), (0.02, 0.03, True)):
        env = gymnasium.make("BHAReach-v0", plant="cc", max_episode_steps=3, tolerance=tol, terminate_on_success=True)
        env.reset(seed=0, options={"target": palm + [offset, 0.0, 0.0]})
        obs, reward, terminated, truncated, info = env.step(a)
        assert terminated is ends and info["is_success"] is ends and truncated is False
        assert reward == pytest.approx(-offset, abs=1e-12) and info["distance"] == pytest.approx(offset, abs=1e-12)
        assert env.unwrapped.compute_reward(obs["achieved_goal"], obs["desired_goal"], info) == reward
    flags = [env.step(a)[2:4] for _ in range(2)]  # steps 2 and 3 of the last episode
    assert flags == [(True, False), (True, True)]
    env.reset(seed=0, options={"target": palm + [0.1, 0.0, 0.0]})
    flags = [env.step(a)[2:4] for _ in range(3)]
    assert flags == [(False, False), (False, False), (False, True)]
    goals = np.zeros((4, 3))
    np.testing.assert_allclose(env.unwrapped.compute_reward(goals + [0.0, 0.03, 0.04], goals, [{}] * 4), np.full(4, -0.05))
    near = goals + [[0.0, 0.0, 0.005], [0.0, 0.0, 0.05], [0.0, 0.0, 0.0], [0.02, 0.0, 0.0]]
    assert env.unwrapped.compute_terminated(near, goals, [{}] * 4).tolist() == [True, False, True, True]  # tolerance 3 cm
    assert env.unwrapped.compute_truncated(near, goals, [{}] * 4).tolist() == [False] * 4


def test_success_does_not_end_the_episode_by_default():
    """A continuing task (gymnasium-robotics' goal envs): HER's stored dones stay valid for relabelled goals."""
    env = gymnasium.make("BHAReach-v0", plant="cc", max_episode_steps=3)
    a = np.full(9, 0.2, dtype=np.float32)
    env.reset(seed=0)
    palm = env.step(a)[0]["achieved_goal"]
    env.reset(seed=0, options={"target": palm})
    out = [env.step(a) for _ in range(3)]
    assert [o[4]["is_success"] for o in out] == [True] * 3
    assert [o[2:4] for o in out] == [(False, False), (False, False), (False, True)]
    assert env.unwrapped.compute_terminated(palm, palm) is False
    with pytest.raises(ValueError, match="^terminate_on_success"):
        BHAReachEnv(plant="cc", terminate_on_success="yes")


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"plant": "real"}, "plant: choose one of twin, cc"),
        ({"plant": "cc", "action": "pressure"}, "action: 'pressure' needs plant='twin'"),
        ({"plant": "cc", "action": "torque"}, "action: choose one of"),
        ({"plant": "cc", "target_set": "all"}, "target_set: choose one of"),
        ({"plant": "cc", "tolerance": 0.0}, "tolerance: need a finite distance > 0 m"),
        ({"plant": "cc", "render_mode": "human"}, "render_mode: choose None or one of"),
        ({"plant": "cc", "sample_period": -1.0}, "sample_period"),
        ({"plant": "cc", "plant_kwargs": {"seed": 3}}, "plant_kwargs: need a dict"),
    ],
)
def test_bad_arguments_raise_a_value_error_naming_them(kwargs, match):
    with pytest.raises(ValueError, match=match):
        BHAReachEnv(**kwargs)


def test_bad_actions_and_options_raise_a_value_error_naming_them():
    env = BHAReachEnv(plant="cc")
    with pytest.raises(gymnasium.error.ResetNeeded):
        env.step(np.zeros(9))
    with pytest.raises(ValueError, match="options: unknown key"):
        env.reset(options={"goal": [0, 0, 0.9]})
    for bad in ([0.0, 0.9], [0.0, np.nan, 0.9], [0.0, 0.0, 2.0], "x"):
        with pytest.raises(ValueError, match=r"options\['target'\]"):
            env.reset(options={"target": bad})
    env.reset(seed=0)
    for bad in (np.zeros(8), np.array([np.nan] * 9)):
        with pytest.raises(ValueError, match="action: need 9 finite values"):
            env.step(bad)


def test_render_cc_returns_an_rgb_frame_without_opengl():
    env = BHAReachEnv(plant="cc", render_mode="rgb_array", width=200, height=150)
    env.reset(seed=0)
    img = env.render()
    assert img.shape == (150, 400, 3) and img.dtype == np.uint8
    from bha.twin.rendering import TARGET_RGBA

    target = np.all(np.abs(img.astype(int) - np.round(255 * np.array(TARGET_RGBA[:3]))) < 40, axis=-1).sum()  # its marker
    assert target > 20 and img.std() > 5
    assert BHAReachEnv(plant="cc").render() is None  # no render_mode: nothing to render
    env.close()


def test_render_twin_returns_an_rgb_frame(tmp_path):
    code = textwrap.dedent(
        """
        import json, gymnasium, numpy as np
        e = gymnasium.make("bha.gym:BHAReach-v0", render_mode="rgb_array", width=160, height=120)
        e.reset(seed=0)
        a = e.render()
        e.step(np.ones(9, dtype=np.float32))
        b = e.render()
        print(json.dumps({"shape": list(a.shape), "dtype": str(a.dtype), "std": float(a.std()), "moved": float(np.abs(a.astype(int) - b).mean())}))
        """
    )
    out = _fresh_python(code, tmp_path)
    if out.returncode != 0 and NO_GL in out.stderr:
        pytest.skip(f"no OpenGL backend: {out.stderr.strip().splitlines()[-1]}")
    assert out.returncode == 0, out.stderr[-3000:]
    r = json.loads(out.stdout.strip().splitlines()[-1])
    assert r["shape"] == [120, 320, 3] and r["dtype"] == "uint8"
    assert r["std"] > 5 and r["moved"] > 0  # not blank, and it shows the trunk moving


def test_twin_env_pickles_after_render(tmp_path):
    """The made env pickles after a frame (the renderer is dropped and rebuilt), and the copy goes on
    exactly as the original: same observation after the same action, same next frame."""
    code = textwrap.dedent(
        """
        import json, pickle, gymnasium, numpy as np
        e = gymnasium.make("bha.gym:BHAReach-v0", render_mode="rgb_array", width=64, height=48)
        e.reset(seed=3)
        e.render()
        c = pickle.loads(pickle.dumps(e))
        a = np.linspace(-1, 1, 9, dtype=np.float32)
        o1, o2 = e.step(a)[0], c.step(a)[0]
        same = all(np.array_equal(o1[k], o2[k]) for k in o1)
        f1, f2 = e.render(), c.render()
        print(json.dumps({"same_obs": same, "same_frame": bool(np.array_equal(f1, f2)), "std": float(f2.std())}))
        """
    )
    out = _fresh_python(code, tmp_path)
    if out.returncode != 0 and NO_GL in out.stderr:
        pytest.skip(f"no OpenGL backend: {out.stderr.strip().splitlines()[-1]}")
    assert out.returncode == 0, out.stderr[-3000:]
    r = json.loads(out.stdout.strip().splitlines()[-1])
    assert r == {"same_obs": True, "same_frame": True, "std": r["std"]} and r["std"] > 5


def test_baseline_policy_reaches_on_the_cc_plant():
    from bha.gym.baseline import FeedbackPolicy, baseline_learner

    env = gymnasium.make("BHAReach-v0", plant="cc")
    policy = FeedbackPolicy(baseline_learner("cc"), env)
    for seed in range(3):
        obs, info = env.reset(seed=seed)
        start = info["distance"]
        policy.reset(obs)
        actions, done = [], False
        while not done:
            actions.append(policy(obs))
            obs, _, terminated, truncated, info = env.step(actions[-1])
            done = terminated or truncated
        assert all(a in env.action_space for a in actions)
        assert all(np.array_equal(a, actions[0]) for a in actions[: min(len(actions), policy.feedforward_steps)])  # feedforward hold
        assert info["distance"] < 0.1 * start  # from ~30 cm at home to a few cm or less
    with pytest.raises(ValueError, match="env: the baseline commands lengths"):
        FeedbackPolicy(baseline_learner("cc"), BHAReachEnv(plant="twin", action="pressure"))


def test_env_baseline_command(capsys):
    from studies import env_baseline

    assert env_baseline.main(["--episodes", "2", "--plant", "cc", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["cc"]["episodes"] == 2 and 0.0 <= r["cc"]["success_rate"] <= 1.0
    assert r["cc"]["final_distance_median_m"] <= r["cc"]["final_distance_max_m"]
    with pytest.raises(SystemExit) as exc:
        env_baseline.main(["--episodes", "0"])
    assert exc.value.code == 2
    assert capsys.readouterr().err.strip().splitlines()[-1].endswith("--episodes: need an integer in 1..10^9, got '0'")


def test_bench_env_measures_both_plants():
    from benchmarks.env import bench_env

    r = bench_env(samples=40, vector_steps={"twin": 1, "cc": 2})
    for plant in ("twin", "cc"):
        assert r[plant]["env_steps_per_s"] > 0 and r[plant]["plant_steps_per_s"] > 0
        assert r[plant]["ratio_env_to_plant"] == pytest.approx(r[plant]["env_steps_per_s"] / r[plant]["plant_steps_per_s"])
        # the native vector env against N single envs (benchmarks/vector.py): the issue-22 contract's keys
        for n in ("1", "2", "8", "32"):
            v, s = r["vector"][plant][n], r["vector_single"][plant][n]
            assert all(isinstance(x, float) and np.isfinite(x) and x > 0 for x in (v, s))
            assert r["vector_ratio"][plant][n] == pytest.approx(v / s)
    assert r["twin"]["real_time_factor"] == pytest.approx(0.2 * r["twin"]["env_steps_per_s"])
    assert r["vector_ratio_8_twin"] == r["vector_ratio"]["twin"]["8"] and r["vector_target_ratio_8_twin"] == 1.8
    assert r["vector_meets_target"] == (r["vector_ratio_8_twin"] >= 1.8)


def test_shipped_baseline_learners_are_the_documented_runs():
    """models/README.md: 90 000 samples of `bha babble`, seed 0, on each plant."""
    from bha.gym.baseline import baseline_learner, baseline_learner_path
    from bha.learning.llm import LocalLinearMap

    for plant in ("twin", "cc"):
        meta = LocalLinearMap.load_meta(baseline_learner_path(plant))
        assert int(meta["samples"]) == 90_000 and int(meta["seed"]) == 0
        assert baseline_learner(plant).size > 100
    with pytest.raises(ValueError, match="plant: choose one of"):
        baseline_learner_path("real")
