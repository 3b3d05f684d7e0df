"""TwinPlant behind the plant interface: conformance, determinism, limits, snapshots, batch settles."""

from __future__ import annotations

import numpy as np
import pytest

from bha.twin.geometry import BHAGeometry
from bha.twin.twin import NoiseParams, TwinInstabilityError, TwinPlant
from bha.twin.twin_params import ModelConfig
from bha.learning.plant import Observation, Plant


@pytest.fixture(scope="module")
def plant() -> TwinPlant:
    return TwinPlant(seed=3)


def test_plant_interface_conformance(plant: TwinPlant) -> None:
    assert isinstance(plant, Plant)
    obs = plant.reset()
    assert isinstance(obs, Observation)
    assert obs.q.shape == (9,) and obs.x.shape == (3,) and obs.t == 0.0
    assert plant.sample_period == 0.2
    np.testing.assert_allclose(obs.extra["q_true"], plant.q_home, atol=1e-9)
    obs = plant.step(plant.q_home)
    assert abs(obs.t - 0.2) < 1e-9
    for key in ("q_true", "pressure", "pressure_cmd", "x_true"):
        assert key in obs.extra


def test_same_seed_same_trajectory() -> None:
    rng = np.random.default_rng(0)
    cmds = 0.225 + rng.normal(0, 0.01, (15, 9))
    runs = []
    for _ in range(2):
        p = TwinPlant(seed=11)
        p.reset()
        runs.append(np.array([np.concatenate([o.q, o.x, o.extra["pressure"]]) for o in map(p.step, cmds)]))
    np.testing.assert_array_equal(runs[0], runs[1])
    p = TwinPlant(seed=12)
    p.reset()
    other = np.array([np.concatenate([o.q, o.x, o.extra["pressure"]]) for o in map(p.step, cmds)])
    assert not np.array_equal(runs[0], other)  # the noise is seeded


def test_noise_is_configurable() -> None:
    p = TwinPlant(seed=0, noise=NoiseParams(0.0, 0.0))
    obs = p.reset()
    np.testing.assert_allclose(obs.q, obs.extra["q_true"], atol=1e-12)
    np.testing.assert_array_equal(obs.x, obs.extra["x_true"])
    p = TwinPlant(seed=0)
    qs = np.array([p.reset().q for _ in range(200)])
    assert 0.3e-3 < qs[:, 0].std() < 1.0e-3  # segment 1: one potentiometer, 0.5 mm std


def test_pressure_limits_never_exceeded_and_no_instability() -> None:
    """Long random sequence incl. extreme and unreachable commands: limits hold, no MuJoCo warning."""
    p = TwinPlant(seed=5)
    p.reset()
    rng = np.random.default_rng(5)
    pmax = BHAGeometry().pressure_max_per_bellow
    saturated = 0
    for k in range(300):
        kind = k % 3
        q = rng.uniform(0.10, 0.35, 9) if kind == 0 else (0.225 + rng.normal(0, 0.01, 9) if kind == 1 else rng.choice([0.05, 0.5], 9))
        obs = p.step(q)
        # set-points within the valves' limits; chambers at most a little above the supply (compressed
        # by the trunk faster than the valve vents them)
        assert np.all(obs.extra["pressure_cmd"] >= 0.0) and np.all(obs.extra["pressure_cmd"] <= pmax + 1e-12)
        assert np.all(obs.extra["pressure"] >= -1e-9) and np.all(obs.extra["pressure"] <= 1.05 * pmax)
        saturated += obs.saturated
    assert saturated > 50  # unreachable commands saturate (execution failures)
    assert all(w.number == 0 for w in p.data.warning)


def test_unreachable_command_saturates(plant: TwinPlant) -> None:
    plant.reset()
    q_star = np.full(9, 0.30)  # beyond every bellow's stop
    obs = plant.settle(q_star, 10.0)
    assert obs.saturated
    assert np.all(obs.extra["q_true"] < 0.29)
    np.testing.assert_allclose(obs.extra["pressure_cmd"], BHAGeometry().pressure_max_per_bellow)
    np.testing.assert_allclose(obs.extra["pressure"], BHAGeometry().pressure_max_per_bellow, atol=5e-3)  # at the supply


def test_state_snapshot_roundtrip_and_clone() -> None:
    p = TwinPlant(seed=2)
    p.reset()
    q = 0.225 + np.random.default_rng(1).normal(0, 0.005, 9)
    p.settle(q, 10.0)  # in position: the controller latch is engaged for some bellows
    assert p.controller.state.holding.any()
    s = p.get_state()
    a = [p.step(q + 0.0005 * (k % 2)).q for k in range(20)]
    twin = p.clone()
    p.set_state(s)
    b = [p.step(q + 0.0005 * (k % 2)).q for k in range(20)]
    np.testing.assert_array_equal(np.array(a), np.array(b))
    # the clone started from the later state and evolves independently of the original
    t_clone = twin.time
    twin.step(q)
    assert abs(twin.time - t_clone - 0.2) < 1e-9
    assert abs(p.time - (s.physics[0] + 4.0)) < 1e-9


@pytest.mark.parametrize(
    "bad, match",
    [(np.full(9, np.nan), "q_star"), (np.ones(8) * 0.2, "q_star"), (np.ones((2, 9)) * 0.2, "q_star"), ("abc", "q_star")],
)
def test_bad_input_raises_value_error(plant: TwinPlant, bad, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        plant.step(bad)


def test_bad_settle_and_pressure_inputs(plant: TwinPlant) -> None:
    with pytest.raises(ValueError, match="seconds"):
        plant.settle(plant.q_home, seconds=float("nan"))
    with pytest.raises(ValueError, match="pressure"):
        plant.hold_pressure(np.full(9, np.inf))
    with pytest.raises(ValueError, match="sample_period"):
        TwinPlant(sample_period=0.013)


def test_instability_is_reported() -> None:
    p = TwinPlant(seed=0)
    p.reset()
    p.data.qvel[0] = np.nan
    with pytest.raises(TwinInstabilityError, match="unstable"):
        p.step(p.q_home)
    assert issubclass(TwinInstabilityError, RuntimeError)


def test_settle_many_equals_independent_settles() -> None:
    """The batch of evaluation settles (mujoco.batch, all cores) is each settle from the same snapshot."""
    p = TwinPlant(seed=3)
    p.step(p.q_home + 0.01)
    q = p.q_home + np.random.default_rng(1).normal(0.0, 0.01, (3, 9))
    s = p.get_state()
    qb, xb, satb = p.settle_many(q, 4.0)
    after = p.get_state()
    np.testing.assert_array_equal(after.physics, s.physics)  # the plant itself did not move
    p.set_state(s)
    root = int(p._rng.integers(2**63))  # settle_many's one draw: the root of the per-settle generators
    for k in range(3):
        p.set_state(s)
        p._rng = np.random.default_rng([root, k])
        o = p.settle(q[k], 4.0)
        np.testing.assert_allclose(o.q, qb[k], atol=1e-12)
        np.testing.assert_allclose(o.x, xb[k], atol=1e-12)
        assert o.saturated == satb[k]
    one = TwinPlant(seed=3, threads=1)
    one.step(one.q_home + 0.01)
    np.testing.assert_array_equal(one.settle_many(q, 4.0)[0], qb)  # the same numbers on one thread


def test_hold_many_equals_hold_pressure() -> None:
    p = TwinPlant(seed=0, noise=NoiseParams(0.0, 0.0))
    pressures = np.random.default_rng(2).uniform(0, 1, (2, 9)) * p.geometry.pressure_max_per_bellow
    s = p.get_state()
    lengths, palm, chamber = p.hold_many(pressures, 3.0)
    for k in range(2):
        p.set_state(s)
        o = p.hold_pressure(pressures[k], 3.0)
        np.testing.assert_allclose(p.true_lengths, lengths[k], atol=1e-12)
        np.testing.assert_allclose(o.extra["x_true"], palm[k], atol=1e-12)
        np.testing.assert_allclose(o.extra["pressure"], chamber[k], atol=1e-12)


def test_creep_keeps_moving_after_a_pressure_step() -> None:
    """The viscoelastic chain: after a pressure step the lengths still move by more than 0.1 mm between
    5 s and 20 s (the trunk takes seconds to its equilibrium, [paper] II-A), and not without it, once the
    folds' damping (0.5 s) has let the step through (ideal chambers in both, so the valves' lag does not
    enter)."""
    for cfg, moves in ((ModelConfig().without("pneumatics"), True), (ModelConfig().without("pneumatics", "creep"), False)):
        p = TwinPlant(seed=0, noise=NoiseParams(0.0, 0.0), config=cfg)
        p.hold_pressure(np.zeros(9), 20.0)
        mid = 0.5 * BHAGeometry().pressure_max_per_bellow
        at5 = p.hold_pressure(mid, 5.0).extra["q_true"]
        at20 = p.hold_pressure(mid, 15.0).extra["q_true"]
        assert (np.abs(at20 - at5).max() > 0.1e-3) == moves, np.abs(at20 - at5).max()