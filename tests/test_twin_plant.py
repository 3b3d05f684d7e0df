"""TwinPlant behind the plant interface (issue #3 items 3, 4, 5, 8, 10)."""

from __future__ import annotations

import numpy as np
import pytest

from bha_twin.geometry import BHAGeometry
from bha_twin.twin import NoiseParams, TwinInstabilityError, TwinPlant
from learning.plant import Observation, Plant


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
        assert np.all(obs.extra["pressure"] >= 0.0) and np.all(obs.extra["pressure"] <= pmax + 1e-12)
        assert np.all(obs.extra["pressure_cmd"] >= 0.0) and np.all(obs.extra["pressure_cmd"] <= pmax + 1e-12)
        saturated += obs.saturated
    assert saturated > 50  # unreachable commands saturate (execution failures)
    assert all(w.number == 0 for w in p.data.warning)


def test_unreachable_command_saturates(plant: TwinPlant) -> None:
    plant.reset()
    q_star = np.full(9, 0.30)  # beyond every bellow's stop
    obs = plant.settle(q_star, 10.0)
    assert obs.saturated
    assert np.all(obs.extra["q_true"] < 0.29)
    np.testing.assert_allclose(obs.extra["pressure"], BHAGeometry().pressure_max_per_bellow, atol=1e-3)


def test_state_snapshot_roundtrip_and_clone() -> None:
    p = TwinPlant(seed=2)
    p.reset()
    q = 0.225 + np.random.default_rng(1).normal(0, 0.005, 9)
    p.settle(q, 10.0)  # in position: the controller latch is engaged for some bellows
    assert p.controller.holding.any()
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


def test_potentiometer_identity_against_cable_tendons() -> None:
    """The plant's computed cable readings equal the pot{k}_b{i} tendons of the full model (bha.xml)."""
    import mujoco

    from bha_twin.model_builder import POT_NAMES
    from bha_twin.twin import compiled_model

    full = compiled_model(potentiometers=True)
    p = TwinPlant(seed=0, model=full)
    p.reset()
    rng = np.random.default_rng(0)
    for _ in range(5):
        p.data.qpos[:] = p.model.key("home").qpos + rng.normal(0.0, 0.05, p.model.nq)
        mujoco.mj_forward(p.model, p.data)
        pots = np.array([p.data.sensor(n).data[0] for n in POT_NAMES])
        np.testing.assert_allclose(p.potentiometers, pots, atol=1e-12)


def test_open_loop_history_dependence_and_creep() -> None:
    """Dry friction: the same pressures reached from below and from above leave different lengths;
    creep: after a pressure step the lengths still move by more than 1 mm between 2 s and 20 s."""
    p = TwinPlant(seed=0, noise=NoiseParams(0.0, 0.0))
    p.reset()
    pmax = BHAGeometry().pressure_max_per_bellow
    mid = 0.5 * pmax
    p.hold_pressure(np.zeros(9), 20.0)
    from_below = p.hold_pressure(mid, 20.0).extra["q_true"]
    p.hold_pressure(pmax, 20.0)
    from_above = p.hold_pressure(mid, 20.0).extra["q_true"]
    assert np.abs(from_above - from_below).max() > 0.5e-3, (from_above - from_below) * 1e3
    p.hold_pressure(np.zeros(9), 20.0)
    at2 = p.hold_pressure(mid, 2.0).extra["q_true"]
    at20 = p.hold_pressure(mid, 18.0).extra["q_true"]
    assert np.abs(at20 - at2).max() > 1e-3
