"""Fold hysteresis: the elasto-plastic element under a reversal (closed form), its rate independence, and
its physical sign on the twin (approached from above, a bellow ends longer)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from bha.twin.twin import NoiseParams, TwinPlant
from bha.twin.twin_params import ModelConfig

K, Y = 2000.0, 0.002  # element stiffness [N/m] and yield displacement [m]: yield force 4 N

_ELEMENT = f"""
<mujoco>
  <option timestep="0.001" gravity="0 0 0"/>
  <worldbody>
    <body>
      <joint name="x" type="slide" axis="1 0 0"/>
      <geom type="sphere" size="0.01" mass="1e9"/>
    </body>
  </worldbody>
  <tendon>
    <fixed name="fold" stiffness="{K}" springlength="0 0" springyield="{Y}">
      <joint joint="x" coef="1"/>
    </fixed>
  </tendon>
</mujoco>
"""


def element_force(path: np.ndarray) -> np.ndarray:
    """Force of the fold element (N) along a prescribed displacement path (m), one step per sample."""
    m = mujoco.MjModel.from_xml_string(_ELEMENT)
    d = mujoco.MjData(m)
    out = []
    for x in path:
        d.qpos[0], d.qvel[0] = x, 0.0  # a massive body: the prescribed path is not disturbed by the force
        mujoco.mj_step(m, d)  # the return mapping updates the plastic reference
        d.qpos[0] = x
        mujoco.mj_forward(m, d)
        out.append(d.qfrc_spring[0])
    return np.array(out)


def triangle(amplitude: float, n: int) -> np.ndarray:
    up = np.linspace(0.0, amplitude, n)
    return np.concatenate([up, up[::-1][1:], -up[1:], -up[::-1][1:]])


def test_elastoplastic_element_under_reversal() -> None:
    x = triangle(5 * Y, 500)
    f = element_force(x)
    fy = K * Y
    assert np.abs(f).max() <= fy * (1 + 1e-9)  # never above the yield force
    top = int(np.argmax(x))
    assert f[top] == pytest.approx(-fy, rel=1e-6)  # sliding while pushed: force opposes the motion
    # after the reversal the element is elastic again: the force changes by K dx until it reaches +fy
    back = slice(top, top + 150)
    np.testing.assert_allclose(np.diff(f[back]), -K * np.diff(x[back]), rtol=1e-6)
    assert f[top + 400] == pytest.approx(fy, rel=1e-6)  # 2 Y later it yields the other way
    # a closed loop of width 2 fy: at x = 0 the force depends on the direction of travel
    zero = np.flatnonzero(np.abs(x) < 1e-12)
    assert np.ptp(f[zero[1:]]) == pytest.approx(2 * fy, rel=1e-6)


def test_element_is_rate_independent() -> None:
    """The same path at 40 x the speed gives the same force at the same points (the slow path passes
    through every point of the fast one)."""
    fast = triangle(5 * Y, 51)
    slow = triangle(5 * Y, 40 * 50 + 1)
    np.testing.assert_allclose(slow[::40], fast, atol=1e-15)
    np.testing.assert_allclose(element_force(slow)[::40], element_force(fast), atol=1e-9 * K * Y)


@pytest.mark.parametrize("hysteresis", [True, False])
def test_twin_from_above_ends_longer(hysteresis: bool) -> None:
    """Open loop: the same pressures reached from above leave the bellows longer than from below
    (the physical sign of fold friction); without the folds' hysteresis and the walls' creep (the other
    memory: a bellow just held long stays longer a while) the difference vanishes."""
    cfg = ModelConfig() if hysteresis else ModelConfig().without("hysteresis", "creep")
    p = TwinPlant(seed=0, noise=NoiseParams(0.0, 0.0), config=cfg)
    pmax = p.geometry.pressure_max_per_bellow
    p.hold_pressure(np.zeros(9), 20.0)
    from_below = p.hold_pressure(0.5 * pmax, 30.0).extra["bellow_length"]
    p.hold_pressure(pmax, 20.0)
    from_above = p.hold_pressure(0.5 * pmax, 30.0).extra["bellow_length"]
    diff = from_above - from_below
    if hysteresis:
        assert np.all(diff > 0.2e-3), diff * 1e3
    else:
        assert np.abs(diff).max() < 0.1e-3, diff * 1e3
