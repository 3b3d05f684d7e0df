"""TwinBatch: N twins in one batch, each bit-identical to a single TwinPlant with its seed (same machine),
for any N and any thread count; partial resets, reseeding, open-loop holds; bad input named."""

from __future__ import annotations

import numpy as np
import pytest

from bha.twin.twin import TwinPlant
from bha.twin.twin_batch import TwinBatch, seeds_of
from tests.promises import assert_same_bits


def _row(o, k: int | None = None) -> np.ndarray:
    """One observation as a flat vector: what the learner and the env see (q, x, t, pressures, saturation)."""
    if k is None:  # a single plant's Observation
        return np.concatenate([o.q, o.x, [o.t], o.extra["pressure"], [float(o.saturated)]])
    return np.concatenate([o.q[k], o.x[k], [o.t[k]], o.pressure[k], [float(o.saturated[k])]])


def _commands(steps: int, n: int, q_home: np.ndarray) -> np.ndarray:
    """Random commands, a third of them unreachable (the controller saturates, the latch and anti-windup act)."""
    rng = np.random.default_rng(7)
    q = q_home + rng.uniform(-0.03, 0.03, (steps, n, 9))
    q[::3, :, ::2] += 0.1
    return q


@pytest.mark.parametrize("n, threads", [(1, 1), (3, 1), (3, 2), (5, 4)])
def test_each_twin_equals_a_single_plant_with_its_seed(n: int, threads: int) -> None:
    """The batch's promise: twin k of TwinBatch(n, seed=s) is TwinPlant(seed=s + k), to the bit."""
    batch = TwinBatch(n, seed=20, threads=threads)
    singles = [TwinPlant(seed=20 + k) for k in range(n)]
    cmds = _commands(8, n, batch.q_home)
    o = batch.reset()
    got = [np.stack([_row(o, k) for k in range(n)])]
    want = [np.stack([_row(s.reset()) for s in singles])]
    for q in cmds:
        o = batch.step(q)
        got.append(np.stack([_row(o, k) for k in range(n)]))
        want.append(np.stack([_row(s.step(q[k])) for k, s in enumerate(singles)]))
    assert_same_bits(np.stack(got), np.stack(want))
    g = np.stack(got)
    np.testing.assert_allclose(g[-1, :, 12], 1.6, atol=1e-9)  # 8 steps of 0.2 s
    assert np.linalg.norm(g[-1, :, 9:12] - g[0, :, 9:12], axis=1).min() > 5e-3  # every palm moved
    assert np.any(g[:, :, -1])  # and some command saturated


def test_partial_reset_reseed_settle_and_hold_match_single_plants() -> None:
    """A vector env's autoreset: twin 1 is reseeded and reset mid-run while twin 0 keeps going; then a
    settle and an open-loop pressure hold for both."""
    batch = TwinBatch(2, seeds=[4, 9], threads=2)
    a, b = TwinPlant(seed=4), TwinPlant(seed=9)
    cmds = _commands(4, 2, batch.q_home)
    batch.reset(), a.reset(), b.reset()
    got, want = [], []
    for i, q in enumerate(cmds):
        o = batch.step(q)
        got += [_row(o, 0), _row(o, 1)]
        want += [_row(a.step(q[0])), _row(b.step(q[1]))]
        if i == 1:
            batch.reseed(1, 123)
            b.reseed(123)
            r = batch.reset([1])
            assert r.q.shape == (1, 9)
            got.append(_row(r, 0))
            want.append(_row(b.reset()))
    o = batch.settle(cmds[0], 1.0)
    got += [_row(o, 0), _row(o, 1)]
    want += [_row(a.settle(cmds[0][0], 1.0)), _row(b.settle(cmds[0][1], 1.0))]
    p = np.array([[0.2] * 9, [0.5] * 9])
    o = batch.hold_pressure(p, 0.4)
    got += [_row(o, 0), _row(o, 1)]
    want += [_row(a.hold_pressure(p[0], 0.4)), _row(b.hold_pressure(p[1], 0.4))]
    o = batch.step(cmds[1])  # the controller restarted bumplessly after the hold, as in the single plant
    got += [_row(o, 0), _row(o, 1)]
    want += [_row(a.step(cmds[1][0])), _row(b.step(cmds[1][1]))]
    assert_same_bits(np.stack(got), np.stack(want))
    assert not np.array_equal(got[0], got[1])  # two seeds, two noise sequences


def test_default_seeds_count_up_and_explicit_seeds_are_checked() -> None:
    assert seeds_of(3, seed=10) == [10, 11, 12]
    assert seeds_of(2, seeds=[5, 1]) == [5, 1]
    with pytest.raises(ValueError, match="seeds"):
        seeds_of(2, seeds=[1, 2, 3])
    with pytest.raises(ValueError, match="^n:"):
        seeds_of(0)


def test_bad_input_names_the_argument() -> None:
    batch = TwinBatch(2, threads=1)
    with pytest.raises(ValueError, match="q_star"):
        batch.step(np.zeros((3, 9)))
    with pytest.raises(ValueError, match="q_star"):
        batch.step(np.full((2, 9), np.nan))
    with pytest.raises(ValueError, match="ids"):
        batch.reset([2])
    with pytest.raises(ValueError, match="threads"):
        TwinBatch(2, threads=0)


@pytest.mark.parametrize("noise", [1e-3, 0.0], ids=["noisy", "noise-free"])
def test_make_plant_gives_the_batch_forms_and_cc_rows_equal_single_cc_plants(noise: float) -> None:
    """Both CCPlant paths (noisy, and the noise-free fast path of a learning loop): steps, a partial
    reset and a settle, every row to the bit."""
    from bha.twin.cc_batch import CCBatch
    from bha.twin.cc_plant import CCPlant
    from bha.twin.plants import make_plant

    assert isinstance(make_plant("twin", seed=3, n=2, threads=1), TwinBatch)
    cc = make_plant("cc", seed=3, n=3, q_noise_std=noise, x_noise_std=noise)
    assert isinstance(cc, CCBatch) and cc.seeds == [3, 4, 5]
    singles = [CCPlant(seed=3 + k, q_noise_std=noise, x_noise_std=noise) for k in range(3)]
    cmds = _commands(6, 3, cc.q_home)  # a third outside the hulls: projected, saturated
    o = cc.reset()
    got, want = [np.stack([_cc_row(o, k) for k in range(3)])], [np.stack([_cc_row(s.reset()) for s in singles])]
    for j, q in enumerate(cmds):
        o = cc.settle(q, 2.0) if j == 4 else cc.step(q)
        got.append(np.stack([_cc_row(o, k) for k in range(3)]))
        want.append(np.stack([_cc_row(s.settle(q[k], 2.0) if j == 4 else s.step(q[k])) for k, s in enumerate(singles)]))
        if j == 2:
            o = cc.reset([2, 0])
            got.append(np.stack([_cc_row(o, k) for k in range(2)]))
            want.append(np.stack([_cc_row(singles[k].reset()) for k in (0, 2)]))
    assert_same_bits(np.concatenate(got), np.concatenate(want))
    assert np.concatenate(got)[:, -1].any()
    with pytest.raises(ValueError, match="^seconds:"):
        cc.settle(cmds[0], -1.0)
    with pytest.raises(ValueError, match="^n:"):
        make_plant("cc", n=0)
    with pytest.raises(ValueError, match="^plant:"):
        make_plant("nope", n=2)


def _cc_row(o, k: int | None = None) -> np.ndarray:
    if k is None:
        return np.concatenate([o.q, o.x, [o.t], o.extra["q_true"], [float(o.saturated)]])
    return np.concatenate([o.q[k], o.x[k], [o.t[k]], o.q_true[k], [float(o.saturated[k])]])


def test_twins_on_their_own_parameter_variants_equal_those_single_plants() -> None:
    """set_plants: twin 1 on a drawn variant (bha.twin.uncertain.draw), twin 0 on the template; each
    equals its single plant to the bit through steps and a hold, and set_plants({1: None}) goes back."""
    from bha.twin.uncertain import draw

    batch = TwinBatch(2, seed=3)
    variant, _ = draw(np.random.default_rng(0), batch.template)
    batch.set_plants({1: variant})
    single = [TwinPlant(seed=3), variant]
    single[1].reseed(4), batch.reseed(1, 4)  # both from a fresh generator (the constructors drew a reset each)
    o = batch.reset()
    got, want = [np.stack([_row(o, k) for k in range(2)])], [np.stack([_row(s.reset()) for s in single])]
    for q in _commands(4, 2, batch.q_home):
        o = batch.step(q)
        got.append(np.stack([_row(o, k) for k in range(2)]))
        want.append(np.stack([_row(s.step(q[k])) for k, s in enumerate(single)]))
    p = np.full((2, 9), 0.4)
    o = batch.hold_pressure(p, 0.4)
    got.append(np.stack([_row(o, k) for k in range(2)]))
    want.append(np.stack([_row(s.hold_pressure(p[k], 0.4)) for k, s in enumerate(single)]))
    assert_same_bits(np.stack(got), np.stack(want))
    assert np.abs(got[-1][0] - got[-1][1]).max() > 1e-3  # the variant moves differently
    batch.set_plants({1: None})
    assert batch.members[1] is batch.template and batch._batch.models is None
    with pytest.raises(ValueError, match="^plant: need a TwinPlant"):
        batch.set_plants({0: "twin"})
    with pytest.raises(ValueError, match="^plant: differs from the batch's twins in sample_period"):
        batch.set_plants({0: TwinPlant(sample_period=0.4)})
