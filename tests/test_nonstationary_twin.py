"""The four nonstationary effects on the MuJoCo twin (issue #6): through the physics, at start/middle/end."""

from __future__ import annotations

import numpy as np
import pytest

from bha.twin.nonstationary import IDENTITY, Growth, Nonstationarity, PlantCondition, SensorDrift
from bha.twin.twin import NoiseParams, TwinPlant
from bha.twin.twin_nonstationary import CreepParams, GrowthParams, NonstationaryTwin, ShrinkParams
from bha.twin.twin_ranges import measure_segment
from bha.learning.plant import Plant
from promises import assert_same_bits  # same machine, same bits (tests/promises.py)

FAST_SHRINK = ShrinkParams(iterations=2)


def quiet(seed: int = 0) -> TwinPlant:
    return TwinPlant(seed=seed, noise=NoiseParams(0.0, 0.0))


def bellow_range(twin: NonstationaryTwin, bellow: int) -> tuple[float, float]:
    """Min and max of a bellow over its segment's Table I combinations (the physics' reach)."""
    _, lengths = measure_segment(twin.plant, bellow // 3)
    col = lengths[:, bellow % 3]
    return float(col.min()), float(col.max())


@pytest.fixture(scope="module")
def shrink_twin() -> NonstationaryTwin:
    return NonstationaryTwin(quiet(), shrink=FAST_SHRINK)


def test_protocol(shrink_twin: NonstationaryTwin) -> None:
    assert isinstance(shrink_twin, Plant)
    obs = shrink_twin.reset()
    assert obs.q.shape == (9,) and shrink_twin.q_home.shape == (9,)


@pytest.mark.parametrize("scale, tol", [(1.0, 0.005), (0.85, 0.04), (0.7, 0.04)])
def test_shrinking_moves_the_end_stops(shrink_twin: NonstationaryTwin, scale: float, tol: float) -> None:
    """Segment 2 bellow 1 (index 3) at the schedule's start (1.0), middle (0.85), end (0.7)."""
    shrink_twin.set_condition(IDENTITY)
    lo0, hi0 = bellow_range(shrink_twin, 3)
    rs = np.ones(9)
    rs[3] = scale
    shrink_twin.set_condition(PlantCondition(range_scale=rs))
    lo, hi = bellow_range(shrink_twin, 3)
    assert (hi - lo) / (hi0 - lo0) == pytest.approx(scale, abs=tol)
    if scale < 1:
        assert hi < hi0 - 0.004 and lo > lo0 + 0.003  # both ends narrow, about the centre
        assert 0.5 * (lo + hi) == pytest.approx(0.5 * (lo0 + hi0), abs=0.004)
        tid = shrink_twin.model.tendon("seg2_b1_wall").id
        assert shrink_twin.model.tendon_lengthspring[tid, 1] < shrink_twin._base_ls[tid, 1]
    shrink_twin.set_condition(IDENTITY)


@pytest.mark.parametrize("t", [45_000, 67_500, 90_000])
def test_drift_readings_follow_d_inverse(t: int) -> None:
    ns = Nonstationarity(drift=SensorDrift.from_seed(3))
    cond = ns.condition_at(t)
    twin = NonstationaryTwin(quiet(1))
    twin.set_condition(cond)
    q_star = twin.q_home + np.array([0.01, -0.005, 0.0, 0.0, 0.008, -0.004, 0.006, 0.0, -0.003])
    obs = twin.settle(q_star, seconds=20.0)
    np.testing.assert_allclose(obs.q, cond.drift(obs.extra["q_true"]), atol=1e-12)
    # the controller servos the *measured* length: reading -> q*, true -> d(q*)
    np.testing.assert_allclose(obs.q, q_star, atol=1.5e-3)
    np.testing.assert_allclose(obs.extra["q_true"], cond.undrift(q_star), atol=1.5e-3)
    if t == 45_000:
        np.testing.assert_allclose(obs.q, obs.extra["q_true"], atol=1e-12)
    else:
        assert np.abs(obs.q - obs.extra["q_true"]).max() > 2e-3


def test_growth_half_size_model_is_half_size_and_stable() -> None:
    full = NonstationaryTwin(quiet(2))
    x_full = full.reset().x
    twin = NonstationaryTwin(quiet(2), growth=GrowthParams(step=0.005))
    g = Growth()
    twin.set_condition(Nonstationarity(growth=g).condition_at(0))
    assert twin.scale == 0.5
    obs = twin.reset()
    assert obs.x[2] == pytest.approx(0.5 * x_full[2], rel=0.02)
    np.testing.assert_allclose(twin.q_home, 0.5 * full.q_home)
    # middle and end of the schedule: rebuilds carry the state over, no MuJoCo warning
    # (TwinPlant raises TwinInstabilityError on any warning counter)
    ns = Nonstationarity(growth=g)
    for t in range(45_000, 90_001, 1500):
        twin.set_condition(ns.condition_at(t))
        before = twin.true_lengths
        obs = twin.step(twin.q_home + 0.004)
        assert np.abs(obs.extra["q_true"] - before).max() < 0.02
        if t == 67_500:
            assert twin.scale == pytest.approx(0.75)
    assert twin.scale == 1.0
    assert int(twin.data.warning.number.sum()) == 0
    obs = twin.settle(twin.q_home, 10.0)
    np.testing.assert_allclose(obs.extra["q_true"], full.q_home, atol=2e-3)


def test_viscoelastic_creep_is_seeded_switchable_and_moves_the_stops() -> None:
    off = NonstationaryTwin(quiet(4))
    on = NonstationaryTwin(quiet(4), creep=CreepParams(enabled=True, seed=7, time_scale=2000.0))
    assert_same_bits(CreepParams(seed=7).amplitudes(), CreepParams(seed=7).amplitudes())
    assert not np.array_equal(CreepParams(seed=7).amplitudes(), CreepParams(seed=8).amplitudes())
    q = on.q_home + 0.02
    for _ in range(30):
        on.step(q)
        off.step(q)
    np.testing.assert_array_equal(off.permanent_set, np.zeros(9))
    assert np.all(on.permanent_set > 0) and np.all(on.permanent_set <= CreepParams().set_max)
    tid = on.model.tendon("seg3_b2_wall").id
    assert on.model.tendon_lengthspring[tid, 1] > off.model.tendon_lengthspring[tid, 1]  # the extension stop
    wall = on.model.tendon("seg3_b2_wall1").id
    assert on.model.tendon_lengthspring[wall, 0] > off.model.tendon_lengthspring[wall, 0]  # and the rest length


def test_bad_condition_is_rejected() -> None:
    twin = NonstationaryTwin(quiet())
    with pytest.raises(ValueError, match="condition"):
        twin.set_condition("shrink")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="q_star"):
        twin.step(np.zeros(8))
    with pytest.raises(ValueError, match="step"):
        GrowthParams(step=0.0)
