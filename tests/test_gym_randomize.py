"""BHAReach-v0's domain randomisation (bha.gym.env ``randomize``, bha.twin.uncertain): seeded draws of the
twin's uncertain parameters within their declared ranges, physics that changes with them, the CC plant
refused, and the vector env equal to single envs seeded the same."""

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium", reason="the gym extra is not installed")

import bha.gym  # noqa: E402,F401 - registers BHAReach-v0
from bha.gym.env import BHAReachEnv  # noqa: E402
from bha.twin.uncertain import factors  # noqa: E402
from tests.promises import assert_same_bits  # noqa: E402


def _flat(obs: dict) -> np.ndarray:
    return np.concatenate([obs[k].ravel() for k in sorted(obs)])


def test_draws_are_seeded_and_stay_in_their_declared_ranges():
    env = BHAReachEnv(randomize=True)
    obs5, info5 = env.reset(seed=5)
    p5 = dict(env.parameters)
    assert info5["parameters"] == p5 and env.plant is not env.nominal_plant
    names = {f.name: f for f in factors()}
    assert set(p5) == set(names) and len(p5) == 31  # every assumed parameter of the declarations, nothing else
    env.reset(seed=6)
    p6 = dict(env.parameters)
    for name, f in names.items():
        for p in (p5, p6):
            assert np.all(np.asarray(f.low) <= np.asarray(p[name])) and np.all(np.asarray(p[name]) <= np.asarray(f.high)), name
        assert p5[name] != p6[name], name  # every parameter moves from episode to episode
    again, _ = env.reset(seed=5)
    assert env.parameters == p5
    assert_same_bits(_flat(again), _flat(obs5))
    nominal, info = env.reset(seed=5, options={"randomize": False})  # the option overrides the default
    assert "parameters" not in info and env.plant is env.nominal_plant
    assert env.parameters["controller.tau_cl"] == 2.0  # the shipped value (ControllerParams)


def test_a_randomised_twin_moves_differently_from_the_nominal_one():
    """Same seed, so the same target and sensor noise: only the parameters differ, and so does a settle."""
    env = BHAReachEnv()
    action = np.full(9, 0.5, dtype=np.float32)
    runs = []
    for randomize in (False, True):
        obs, _ = env.reset(seed=2, options={"randomize": randomize})
        for _ in range(25):  # 5 s
            obs = env.step(action)[0]
        runs.append(obs)
    assert_same_bits(runs[0]["desired_goal"], runs[1]["desired_goal"])
    assert np.abs(runs[0]["observation"] - runs[1]["observation"]).max() > 1e-3  # lengths [m] and pressures [bar]


def test_the_cc_plant_refuses_randomisation_naming_the_argument():
    with pytest.raises(ValueError, match="^randomize: domain randomisation needs plant='twin'"):
        BHAReachEnv(plant="cc", randomize=True)
    env = BHAReachEnv(plant="cc")
    with pytest.raises(ValueError, match=r"^options\['randomize'\]: domain randomisation needs plant='twin'"):
        env.reset(options={"randomize": True})
    with pytest.raises(ValueError, match="^randomize: need True or False"):
        BHAReachEnv(randomize="yes")
    with pytest.raises(ValueError, match="^randomize: not with plant_kwargs"):
        BHAReachEnv(randomize=True, plant_kwargs={"model": None})
    from bha.gym.vector_env import BHAReachVectorEnv

    with pytest.raises(ValueError, match="^randomize"):
        BHAReachVectorEnv(num_envs=2, plant="cc", randomize=True)


def test_vector_env_randomises_each_env_as_a_single_env_seeded_the_same():
    """Seeded 0..2 with a time limit of 4 steps: the first episodes randomised by the option, the
    autoreset ones by the constructor's default; every observation, reward and flag and every env's
    parameters equal Gymnasium's SyncVectorEnv of single envs, to the bit."""
    args = dict(max_episode_steps=4, randomize=True)
    vec = gymnasium.make_vec("BHAReach-v0", num_envs=3, vectorization_mode="vector_entry_point", **args)
    sync = gymnasium.make_vec("BHAReach-v0", num_envs=3, vectorization_mode="sync", **args)
    out = []
    for env in (vec, sync):
        rng = np.random.default_rng(3)
        obs, _ = env.reset(seed=[0, 1, 2])
        rows, params = [_flat(obs)], []
        for _ in range(9):  # through two autoresets: new twins mid-run
            obs, r, term, trunc, _ = env.step(rng.uniform(-1, 1, (3, 9)).astype(np.float32))
            rows.append(np.concatenate([_flat(obs), r, term, trunc]))
        params = vec.unwrapped.parameters if env is vec else [e.unwrapped.parameters for e in sync.envs]
        out.append((np.concatenate(rows), params))
    assert_same_bits(out[0][0], out[1][0])
    assert out[0][1] == out[1][1] and out[0][1][0] != out[0][1][1]
    assert len({id(m) for m in vec.unwrapped.plant.members}) == 3  # each env on its own variant
    vec.close(), sync.close()
