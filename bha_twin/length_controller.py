"""Length controller of the twin: posture command q* (9 lengths) -> pressure commands [bar].

The real BHA has a length controller that was learned beforehand ([paper] Sec. II-A, ref. [27]); we
use a decentralised PI controller per bellow, which is what a learned static inverse plus integral
correction amounts to near equilibrium:

    q_f += (q_meas - q_f) dt / (tau_filter + dt)    (9,) [m], q_meas = noisy potentiometer lengths
    e   = q* - q_f
    u   = clip(I + kp * e, 0, p_max)                (9,) [bar]
    I  += ki * e * dt   unless u is saturated in the direction of e  (conditional integration = anti-windup)
                        or the bellow is "in position" (latch: set when |e| < deadband, cleared when |e| > release)

It runs at ``rate_hz`` (default 50 Hz, 10x the learner's 5 Hz, [paper] IV-A) between batches of physics
steps; no Python runs inside the physics step. Gains are per segment, scaled by the approximate static
gain of a bellow (length change per bar, Table I: ~6.5 cm over the full pressure range), so every
segment has the same closed-loop time constant ``tau_cl``.

The in-position latch is what valve controllers do to stop hunting: once a bellow is within
``deadband`` its integrator holds until the error exceeds ``release``. Stick-slip of the bellows' dry friction against the integrator, creep and
sensor noise leave a history-dependent residual error of a fraction of a millimetre to a millimetre:
the source of the positioning repeatability D ([paper] II-B).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from bha_twin.geometry import BHAGeometry


@dataclass(frozen=True)
class ControllerParams:
    """Length-controller settings."""

    # Controller update rate [Hz]; well above the 5 Hz sampling of the learner [paper] IV-A.
    rate_hz: float = 50.0
    # Approximate static gain of a bellow over its pressure range [m]: Table I, (0.2513-0.1825) ~ 0.065 m.
    stroke: float = 0.065
    # Closed-loop time constant of the integral action [s]. [assume] gives 2-20 s settling [paper] II-A.
    tau_cl: float = 1.5
    # Proportional gain relative to 1/static gain [1]. [assume] moderate, avoids noise amplification.
    kp_rel: float = 0.3
    # Low-pass time constant on the measured lengths (sensor noise ca. 1 mm, [paper] II-B) [s]. [assume]
    tau_filter: float = 0.2
    # Error below which a bellow counts as in position and its integrator holds [m]. [assume]; with
    # ``release`` and the bellows' dry friction tuned so D ~ 4.7 mm [paper] II-B (models/README.md).
    deadband: float = 0.6e-3
    # Error magnitude at which a bellow that reached its target (|e| < deadband) resumes integrating [m].
    # The in-position latch keeps the integrator from hunting against the bellows' stick-slip. [assume]
    release: float = 1.5e-3
    # |e| above which a bellow pinned at a pressure limit counts as saturated (execution failure) [m].
    saturation_tol: float = 1.0e-3


class LengthController:
    """Decentralised PI length controller with anti-windup; all arrays (9,), segment-major."""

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
        self.integral = np.zeros(9)  # [bar]
        self.alpha = self.dt / (params.tau_filter + self.dt)
        self.q_filt = np.zeros(9)  # [m] filtered measured lengths
        self.holding = np.zeros(9, dtype=bool)  # in-position latch per bellow
        self._last_e = np.zeros(9)
        self._last_push = np.zeros(9, dtype=bool)

    def reset(self, pressure: NDArray[np.float64], q_meas: NDArray[np.float64]) -> None:
        """Bumpless start from the current chamber pressures (9,) [bar] and measured lengths (9,) [m]."""
        self.q_filt = np.asarray(q_meas, dtype=np.float64).copy()
        self.holding = np.zeros(9, dtype=bool)
        self.integral = np.clip(np.asarray(pressure, dtype=np.float64), self.p_min, self.p_max).copy()
        self._last_e = np.zeros(9)
        self._last_push = np.zeros(9, dtype=bool)

    def update(self, q_star: NDArray[np.float64], q_meas: NDArray[np.float64]) -> NDArray[np.float64]:
        """One controller tick: returns the pressure command (9,) [bar] within [0, p_max]."""
        qf = self.q_filt
        qf += self.alpha * (q_meas - qf)
        e = q_star - qf
        u_raw = self.integral + self.kp * e
        u = np.minimum(np.maximum(u_raw, self.p_min), self.p_max)
        push = (u_raw - u) * e > 0.0  # saturated and the error asks for more in that direction
        ae = np.abs(e)
        self.holding = np.where(self.holding, ae <= self.params.release, ae < self.params.deadband)
        self.integral += np.where(self.holding | push, 0.0, self.ki_dt * e)
        np.minimum(np.maximum(self.integral, self.p_min, out=self.integral), self.p_max, out=self.integral)
        self._last_e = e
        self._last_push = push
        return u

    @property
    def saturated(self) -> NDArray[np.bool_]:
        """(9,) bellows pinned at a pressure limit with |error| > saturation_tol after the last tick."""
        return self._last_push & (np.abs(self._last_e) > self.params.saturation_tol)
