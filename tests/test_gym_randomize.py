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
    with pytest.raises(ValueError, match="^randomize: need True"):
        BHAReachEnv(randomize="yes")
    with pytest.raises(ValueError, match="^randomize: not with plant_kwargs"):
        BHAReachEnv(randomize=True, plant_kwargs={"model": None})
    from bha.gym.vector_env import BHAReachVectorEnv

    with pytest.raises(ValueError, match="^randomize"):
        BHAReachVectorEnv(num_envs=2, plant="cc", randomize=True)


@pytest.mark.parametrize("randomize", [True, "runtime"])
def test_vector_env_randomises_each_env_as_a_single_env_seeded_the_same(randomize):
    """Seeded 0..2 with a time limit of 4 steps: the first episodes randomised by the option, the
    autoreset ones by the constructor's default; every observation, reward and flag and every env's
    parameters equal Gymnasium's SyncVectorEnv of single envs, to the bit."""
    args = dict(max_episode_steps=4, randomize=randomize)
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


def test_a_draw_without_a_static_equilibrium_is_drawn_again():
    """Seed 1004's first draw has no relaxed equilibrium within the builder's tolerance (solve_relaxed
    stops at a residual of 1.1e-6 against 1e-6); the reset draws again from the same generator: still
    seeded, still in range."""
    from gymnasium.utils import seeding

    from bha.twin.uncertain import perturbed, variant_model

    env = BHAReachEnv(randomize=True)
    rng, _ = seeding.np_random(1004)
    rng.integers(len(env.targets)), rng.integers(2**63)  # the target and the noise seed come first
    first = rng.uniform(0.0, 1.0, len(factors()))
    with pytest.raises(RuntimeError, match="no static equilibrium"):
        variant_model(perturbed(first, factors())[0], env.plant.geometry)
    env.reset(seed=1004)
    p = dict(env.parameters)
    i = [f.name for f in factors()].index("controller.tau_cl")
    assert p["controller.tau_cl"] != factors()[i].value(first[i])  # not the first draw
    env.reset(seed=1004)
    assert env.parameters == p


def test_runtime_scope_draws_only_what_needs_no_new_model():
    """randomize="runtime": the valves', controller's and marker noise's 12 parameters, on a copy of the
    nominal model (no compile); the model builder indeed reads none of them (all at their highs: the
    same compiled model, every array equal)."""
    from dataclasses import replace

    from bha.twin.uncertain import nominal, perturbed, runtime, variant_model

    env = BHAReachEnv(randomize="runtime")
    env.reset(seed=1)
    fast = [f.name for f in factors() if runtime(f)]
    assert len(fast) == 12 and env.randomize == "runtime"
    base = env.nominal_plant
    shipped = nominal(base, factors())
    changed = {k for k in env.parameters if env.parameters[k] != shipped[k]}
    assert changed == set(fast)
    np.testing.assert_array_equal(env.plant.model.key_qpos, base.model.key_qpos)
    names = [f for f in factors() if runtime(f) and f.name.startswith("params.")]
    config = perturbed(np.ones(len(names)), names)[0]
    assert config.params.pneumatics != base.config.params.pneumatics
    # both compiled alike (variant_model: BLAS on one thread, whose count moves the home equilibrium's last bits)
    a, b = variant_model(config, base.geometry), variant_model(replace(config, params=base.config.params), base.geometry)
    fields = [n for n in dir(a) if not n.startswith("_") and isinstance(getattr(a, n), np.ndarray)]
    assert len(fields) > 100 and all(np.array_equal(getattr(a, n), getattr(b, n)) for n in fields)


def test_check_env_passes_with_randomisation():
    """Gymnasium's checker (its seeded-reset determinism checks included) on a randomised twin env."""
    from gymnasium.utils.env_checker import check_env

    check_env(gymnasium.make("BHAReach-v0", randomize=True).unwrapped, skip_render_check=True)
