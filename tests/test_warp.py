"""The twin's physics on MuJoCo Warp (optional: pip install '.[warp]'): models/bha.xml loads with
mujoco_warp.put_model, N worlds on Warp's CPU device give CPU MuJoCo's qpos, and TwinBatch(backend="warp")
tracks the default backend. Skipped without mujoco_warp, except the test of the message that names the extra.

Tolerances. Warp computes in float32 (relative epsilon 1.2e-7), the default backend in float64.
- Raw physics, qpos after 50 steps (1 s) without a controller: 1e-5 (m or rad); measured 1.2e-6 for 3 worlds.
- TwinBatch: 1e-5 m on the noise-free lengths and palm after 10 controller ticks (2 steps) and after a
  4 s open-loop hold at the supply pressures, which pushes twin 0's bellows onto their cubic end-stop
  springs; measured 1.2e-7, 2.1e-7, 1.4e-7 m (and at most 2.6e-7 m in a one-off 125-tick run): a few
  float32 steps of the palm's coordinates, since the closed loop and the chambers damp the round-off
  instead of accumulating it. 1e-5 m leaves room for
  other CPUs and summation orders and is still 100 times below the twin's 1 mm sensor noise, which is
  what a learner sees. Times are kept in float64 on the host: equal to the bit.
The first run compiles Warp's kernels (minutes on 2 cores; cached in ~/.cache/warp after)."""

import importlib.util
import sys

import numpy as np
import pytest

import mujoco
from bha import models
from bha.twin.twin_batch import TwinBatch
from tests.promises import assert_same_bits

needs_warp = pytest.mark.skipif(importlib.util.find_spec("mujoco_warp") is None,
                                reason="the warp extra is not installed (pip install '.[warp]')")
STEPS, WORLDS, TOL = 50, 3, 1e-5


@pytest.fixture(scope="module")
def wp():
    import warp

    warp.config.log_level = warp.LOG_WARNING  # not a line per kernel module loaded
    return warp


@needs_warp
def test_warp_worlds_match_cpu_mujoco(wp):
    import mujoco_warp as mjw

    m = mujoco.MjModel.from_xml_path(str(models.path("bha.xml")))
    lo, hi = m.actuator_ctrlrange.T  # chamber gauge pressures [bar], one actuator per bellow
    ctrl = np.random.default_rng(0).uniform(lo, hi, (WORLDS, m.nu))  # each world its own pressures
    with wp.ScopedDevice("cpu"):
        mm = mjw.put_model(m)
        dd = mjw.put_data(m, mujoco.MjData(m), nworld=WORLDS)
        wp.copy(dd.ctrl, wp.array(ctrl.astype(np.float32), dtype=float))
        for _ in range(STEPS):
            mjw.step(mm, dd)
        got = dd.qpos.numpy()
    want = []
    for k in range(WORLDS):
        d = mujoco.MjData(m)
        d.ctrl[:] = ctrl[k]
        mujoco.mj_step(m, d, nstep=STEPS)
        want.append(d.qpos.copy())
    want = np.array(want)
    assert got.shape == (WORLDS, m.nq)
    assert np.abs(want - want[0]).max() > 100 * TOL  # the worlds really differ: a mix-up would show
    print(f"max |qpos warp - cpu| = {np.abs(got - want).max():.2e} over {WORLDS} worlds x {STEPS} steps")  # shown by pytest -s
    assert np.abs(got - want).max() < TOL


def _end_stops_engaged(batch: TwinBatch, k: int) -> int:
    """How many of twin k's end-stop tendons (cubic springs past their dead band) are past it."""
    m, d = batch.model, batch.get_data(k)
    stops = np.flatnonzero(m.tendon_stiffnesspoly.any(axis=1))
    lo, hi = m.tendon_lengthspring[stops].T
    return int(((d.ten_length[stops] > hi) | (d.ten_length[stops] < lo)).sum())


@needs_warp
def test_warp_twin_batch_tracks_the_cpu_batch(wp):
    """Same seeds, same commands: the warp batch's lengths and palms within TOL of the default backend's."""
    warp_b, cpu_b = TwinBatch(WORLDS, seed=20, backend="warp:cpu"), TwinBatch(WORLDS, seed=20)
    assert warp_b.backend == "warp:cpu" and cpu_b.backend == "mujoco"
    ow, oc = warp_b.reset(), cpu_b.reset()
    assert_same_bits(ow.q, oc.q)  # the reset runs on the host batch in float64: the same start
    x0 = oc.x_true
    rng = np.random.default_rng(7)
    diffs = []
    for q in cpu_b.q_home + rng.uniform(-0.03, 0.03, (2, WORLDS, 9)):  # 2 steps = 10 controller ticks
        ow, oc = warp_b.step(q), cpu_b.step(q)
        assert_same_bits(ow.t, oc.t)
        diffs.append(max(np.abs(ow.q_true - oc.q_true).max(), np.abs(ow.x_true - oc.x_true).max()))
    assert np.abs(oc.x_true - x0).max() > 100 * TOL  # the palms really moved
    g = cpu_b.geometry  # open loop: twin 0 at the supply pressures, twin 1 vented, twin 2 one bellow per segment
    supply = np.broadcast_to(g.pressure_max_per_bellow, (9,))
    p = np.stack([supply, np.zeros(9), np.where(np.arange(9) % 3 == 0, supply, 0.0)])
    ow, oc = warp_b.hold_pressure(p, 4.0), cpu_b.hold_pressure(p, 4.0)
    assert _end_stops_engaged(cpu_b, 0) > 0 and _end_stops_engaged(warp_b, 0) > 0  # the cubic end stops act
    diffs.append(max(np.abs(ow.q_true - oc.q_true).max(), np.abs(ow.x_true - oc.x_true).max()))
    assert np.abs(warp_b.qpos - cpu_b.qpos).max() < TOL  # the device state reached the host rows
    print(f"max |warp - cpu| on lengths and palm [m]: after 5, 10 ticks and the 4 s hold: {np.array(diffs)}")
    assert max(diffs) < TOL


@needs_warp
def test_warp_backend_refuses_parameter_variants(wp):
    batch = TwinBatch(1, backend="warp:cpu")
    with pytest.raises(ValueError, match="backend='mujoco'"):
        batch.set_plants({0: batch.template.clone()})


def test_backend_names_are_checked_and_a_missing_extra_is_named(monkeypatch):
    with pytest.raises(ValueError, match="backend"):
        TwinBatch(1, backend="cuda")
    monkeypatch.setitem(sys.modules, "mujoco_warp", None)  # as if the extra were absent: its import fails
    with pytest.raises(ImportError, match=r"pip install 'bha-twin\[warp\]'"):
        TwinBatch(1, backend="warp")


@needs_warp
def test_bench_warp_reports_both_backends(wp):
    from benchmarks import BENCHES
    from benchmarks.warp import bench_warp

    assert BENCHES["warp"] == "benchmarks.warp:bench_warp"
    r = bench_warp(samples=1, sizes=(2,))
    row = r["rows"]["2"]
    assert r["device"].startswith(("cpu", "cuda")) and row["warp_ratio"] == row["warp_ticks_per_s"] / row["mujoco_ticks_per_s"]
    assert all(0 < row[f"{b}_physics_share"] <= 1 for b in ("mujoco", "warp"))
    assert set(row["warp_us_per_tick"]) == {"upload", "physics", "download"} and min(row["warp_us_per_tick"].values()) > 0
