"""Length controller of the twin: posture command q* (9 lengths) -> chamber pressure set-points [bar].

The real BHA has a length controller that was learned beforehand ([paper] Sec. II-A, ref. [27]) and
drives the chambers' valves; here a decentralised PI controller per bellow, which is what a learned
static inverse plus integral correction amounts to near equilibrium. Its output is the set-point of
each chamber's pressure-regulating valve (bha.twin.pneumatics)::

    q_f += (q_meas - q_f) dt / (tau + dt)           (..., 9) [m], q_meas = noisy potentiometer lengths;
                                                    tau = tau_filter, or tau_hold while in position
    e   = q* - q_f
    u   = clip(I + kp * e, 0, p_max)                (..., 9) [bar]
    I  += ki * e * dt   unless u is saturated in the direction of e  (conditional integration = anti-windup)
                        or the bellow is "in position" (latch: set when |e| < deadband, cleared when |e| > release)
    u   = I             while in position: the set-point is latched (I := u at the tick the latch sets), so
                        noise on the lengths does not reach the valve; a bellow that stands still is
                        averaged longer (tau_hold), so noise alone does not cross ``release`` either

It runs at ``rate_hz`` between batches of physics steps; no Python runs inside the physics step. Gains are
per segment, scaled by the approximate static gain of a bellow (length change per bar, Table I: ~6.5 cm
over the full pressure range), so every segment has the same closed-loop time constant ``tau_cl``. The
integral action is slow against the chambers and the creep, so an approach does not overshoot: the
in-position latch then stops a bellow on the side it came from, and the folds' hysteresis keeps it there
(approached from above, a bellow ends longer). Arrays may carry leading batch dimensions (..., 9).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from bha.twin.geometry import BHAGeometry
from bha.twin.param_meta import param


@dataclass(frozen=True)
class ControllerParams:
    """Length-controller settings ([paper] II-A: the robot's controller was learned beforehand, ref. [27],
    and is not published; these are the constants of a PI controller that behaves like one). Their share
    of the settling time and of D is measured by ``bha validate uncertainty``."""

    rate_hz: float = param(25.0, "Hz", "model", "5x the learner's 5 Hz sampling ([paper] IV-A), fast against the chambers and "
                           "the trunk; bounds the plant's Python per physics step")
    stroke: float = param(0.065, "m", "paper", "a bellow's static length change over its pressure range, Table I: "
                          "0.2513 - 0.1825 ~ 0.065 m (the gains' scale)")
    tau_cl: float = param(2.0, "s", "assume", "closed-loop time constant of the integral action; a slow integrator against the "
                          "chambers and the creep, so an approach does not overshoot; 1-4 s", 1.0, 4.0)
    kp_rel: float = param(0.3, "1", "assume", "proportional gain relative to 1 / static gain: moderate, little noise "
                          "amplification; 0.15-0.6", 0.15, 0.6)
    tau_filter: float = param(0.2, "s", "assume", "low-pass on the measured lengths (sensor noise ca. 1 mm, [paper] II-B); "
                              "0.1-0.4 s", 0.1, 0.4)
    deadband: float = param(0.6e-3, "m", "assume", "error below which a bellow is in position and its valve holds a latched "
                            "set-point: of the order of the filtered sensor noise; 0.3-1.0 mm", 0.3e-3, 1.0e-3)
    tau_hold: float = param(2.0, "s", "assume", "low-pass on the lengths of a bellow in position: it stands still, so a long "
                            "average costs no lag; keeps the filtered noise (0.24 mm at tau_filter) far below the "
                            "release margin; 1-5 s", 1.0, 5.0)
    release: float = param(1.5e-3, "m", "assume", "error at which a latched bellow resumes control; keeps the integrator from "
                           "hunting against the folds' hysteresis; 1.0-2.5 mm", 1.0e-3, 2.5e-3)
    saturation_tol: float = param(1.0e-3, "m", "model", "|e| above which a bellow pinned at a pressure limit counts as "
                                  "saturated (an execution failure)")


@dataclass
class ControllerState:
    """The controller's memory (..., 9): integrator [bar], filtered lengths [m], latch, last error and push."""

    integral: NDArray[np.float64]
    q_filt: NDArray[np.float64]
    holding: NDArray[np.bool_]
    last_e: NDArray[np.float64]
    last_push: NDArray[np.bool_]

    def copy(self) -> "ControllerState":
        return ControllerState(self.integral.copy(), self.q_filt.copy(), self.holding.copy(), self.last_e.copy(), self.last_push.copy())


class LengthController:
    """Decentralised PI length controller with anti-windup; arrays (..., 9), segment-major."""

    def __init__(self, params: ControllerParams = ControllerParams(), geometry: BHAGeometry = BHAGeometry()) -> None:
        if params.rate_hz <= 0 or params.tau_cl <= 0:
            raise ValueError("ControllerParams: rate_hz and tau_cl must be > 0")
        self.params = params
        self.p_max = geometry.pressure_max_per_bellow
        self.p_min = np.full(9, geometry.pressure_min)
        gain = params.stroke / self.p_max  # [m/bar] static length change per bar
        self.dt = 1.0 / params.rate_hz
        self.kp = params.kp_rel / gain  # [bar/m]
        self.ki_dt = self.dt / (gain * params.tau_cl)  # [bar/m] per update
        self.alpha = self.dt / (params.tau_filter + self.dt)
        # the latch compares with "<" on both sides; release is inclusive in the definition, hence nextafter
        # (9,) arrays: numpy combines two arrays faster than an array and a Python float (per-tick cost)
        self._release = np.full(9, np.nextafter(params.release, np.inf))
        self._deadband = np.full(9, params.deadband)
        self._alpha = np.full(9, self.alpha)
        self._alpha_hold = np.full(9, self.dt / (params.tau_hold + self.dt))
        self._zero = np.zeros(9)
        self.state = self.initial_state(np.zeros(9), np.zeros(9))

    def initial_state(self, pressure: NDArray[np.float64], q_meas: NDArray[np.float64]) -> ControllerState:
        """Bumpless start from chamber pressures (..., 9) [bar] and measured lengths (..., 9) [m]."""
        q = np.array(q_meas, dtype=np.float64)
        return ControllerState(
            integral=np.clip(np.asarray(pressure, dtype=np.float64), self.p_min, self.p_max),
            q_filt=q,
            holding=np.zeros(q.shape, dtype=bool),
            last_e=np.zeros(q.shape),
            last_push=np.zeros(q.shape, dtype=bool),
        )

    def reset(self, pressure: NDArray[np.float64], q_meas: NDArray[np.float64]) -> None:
        """Bumpless restart of this controller's own state (see :meth:`initial_state`)."""
        self.state = self.initial_state(pressure, q_meas)

    def update(self, q_star: NDArray[np.float64], q_meas: NDArray[np.float64], state: ControllerState | None = None) -> NDArray[np.float64]:
        """One tick on ``state`` (default: the controller's own), in place; returns the set-points [bar]."""
        st = self.state if state is None else state
        qf = st.q_filt
        qf += np.where(st.holding, self._alpha_hold, self._alpha) * (q_meas - qf)
        e = q_star - qf
        u_raw = st.integral + self.kp * e
        u = np.minimum(np.maximum(u_raw, self.p_min), self.p_max)
        push = (u_raw - u) * e > self._zero  # saturated and the error asks for more in that direction
        ae = np.abs(e)
        # latch: a holding bellow keeps holding up to `release`, a moving one starts below `deadband`
        was = st.holding
        st.holding = ae < np.where(was, self._release, self._deadband)
        # a latched bellow's valve holds its set-point: frozen at the output of the tick it latched (the
        # integrator absorbs the proportional term, bumpless), so sensor noise cannot re-open the valve
        latched = st.holding & ~was
        np.copyto(st.integral, u, where=latched)
        u = np.where(st.holding, st.integral, u)
        st.integral += (self.ki_dt * e) * ~(st.holding | push)
        np.minimum(np.maximum(st.integral, self.p_min, out=st.integral), self.p_max, out=st.integral)
        st.last_e = e
        st.last_push = push
        return u

    def setpoint(self, state: ControllerState | None = None) -> NDArray[np.float64]:
        """(..., 9) the set-points [bar] of the last tick (as :meth:`update` returned them)."""
        st = self.state if state is None else state
        return np.where(st.holding, st.integral, np.clip(st.integral + self.kp * st.last_e, self.p_min, self.p_max))

    def saturated(self, state: ControllerState | None = None) -> NDArray[np.bool_]:
        """(..., 9) bellows pinned at a pressure limit with |error| > saturation_tol after the last tick."""
        st = self.state if state is None else state
        return st.last_push & (np.abs(st.last_e) > self.params.saturation_tol)
