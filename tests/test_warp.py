"""The twin's physics on MuJoCo Warp (optional: pip install '.[warp]'): models/bha.xml loads with
mujoco_warp.put_model, and N worlds stepped on Warp's CPU device give CPU MuJoCo's qpos.

Tolerance 1e-5 (m or rad) after 50 steps (1 s): Warp computes in float32 (relative epsilon 1.2e-7 on
qpos up to ~0.13, accumulated over the steps); measured 1.2e-6 for 4 worlds. The first run compiles
Warp's kernels (minutes on 2 cores; cached in ~/.cache/warp after)."""

import numpy as np
import pytest

mjw = pytest.importorskip("mujoco_warp", reason="the warp extra is not installed (pip install '.[warp]')")

import mujoco  # noqa: E402
import warp as wp  # noqa: E402

from bha import models  # noqa: E402

STEPS, WORLDS, TOL = 50, 3, 1e-5


def test_warp_worlds_match_cpu_mujoco():
    m = mujoco.MjModel.from_xml_path(str(models.path("bha.xml")))
    lo, hi = m.actuator_ctrlrange.T  # chamber gauge pressures [bar], one actuator per bellow
    ctrl = np.random.default_rng(0).uniform(lo, hi, (WORLDS, m.nu))  # each world its own pressures
    wp.config.quiet = True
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
