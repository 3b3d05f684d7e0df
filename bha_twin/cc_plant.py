"""The constant-curvature plant of Sec. V-A: q = c(q*), x = f_cc(q). Instant, no dynamics.

This is the paper's own simulation and the reference the MuJoCo twin is validated against. It
satisfies :class:`bha.learning.plant.Plant` structurally.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bha.twin._checks import as_array
from bha.twin.geometry import N_BELLOWS, BHAGeometry
from bha.twin.kinematics import _forward_one, forward, forward_one
from bha.twin.nonstationary import IDENTITY, PlantCondition
from bha.twin.ranges import ActuationRanges
from bha.learning.plant import Observation

_sum = np.add.reduce  # ndarray.sum without its Python wrapper (the per-sample hot path)


def check_seconds(seconds: float) -> float:
    """A hold time [s] as a float, or a ValueError naming ``seconds``."""
    if not np.isfinite(seconds) or seconds < 0:
        raise ValueError(f"seconds: must be finite and >= 0, got {seconds}")
    return float(seconds)


@dataclass(frozen=True)
class CCState:
    """Snapshot of a CCPlant: all that determines its future (the condition is the experiment's)."""

    t: float  # plant time [s]
    q_true: NDArray[np.float64]  # (9,) last executed posture [m]
    rng_state: dict[str, Any]  # numpy bit-generator state of the sensor noise


class CCPlant:
    """Kinematic BHA: commands are projected onto the actuation ranges, the effector is f_cc(q).

    Args:
        geometry: kinematic parameters (default: the calibrated BHA).
        ranges: actuation ranges Q (default: the packaged ``models/ranges.json``).
        q_noise_std: std of Gaussian noise on the measured lengths [m] (0 = exact).
        x_noise_std: std of Gaussian noise on the measured effector position [m].
        seed: seed of the noise generator.
        sample_period: nominal time per sample [s] (5 Hz on the robot, Sec. IV-A).
    """

    def __init__(
        self,
        geometry: BHAGeometry | None = None,
        ranges: ActuationRanges | None = None,
        q_noise_std: float = 0.0,
        x_noise_std: float = 0.0,
        seed: int = 0,
        sample_period: float = 0.2,
    ) -> None:
        for name, value in (("q_noise_std", q_noise_std), ("x_noise_std", x_noise_std)):
            if not np.isfinite(value) or value < 0:
                raise ValueError(f"{name}: must be finite and >= 0, got {value}")
        if not np.isfinite(sample_period) or sample_period <= 0:
            raise ValueError(f"sample_period: must be > 0 s, got {sample_period}")
        self.base_geometry = geometry or BHAGeometry()
        self.base_ranges = ranges or ActuationRanges.load()
        self.q_noise_std = float(q_noise_std)
        self.x_noise_std = float(x_noise_std)
        self.sample_period = float(sample_period)
        self._rng = np.random.default_rng(seed)
        self.set_condition(IDENTITY)
        self.t = 0.0
        self.q_true = self.q_home.copy()

    def set_condition(self, condition: PlantCondition) -> None:
        """Apply a nonstationary condition (Sec. V-B, V-C) to the kinematics, ranges and sensors.

        Growth scales the geometry and the range data by gamma; narrowing scales each bellow's
        range about its centre (an affine map of the hull's vertices, so the hull of the mapped
        vertices is the mapped hull); drift maps commands and readings through d and d^-1.
        """
        if getattr(self, "_condition_key", None) == condition.key():
            return
        self.condition = condition
        self._condition_key = condition.key()
        self.geometry = self.base_geometry.scaled(condition.gamma) if condition.gamma != 1.0 else self.base_geometry
        if condition.gamma == 1.0 and np.all(condition.range_scale == 1.0):
            self.ranges = self.base_ranges
        else:
            lengths = condition.gamma * self.base_ranges.lengths
            lo, hi = lengths.min(axis=1, keepdims=True), lengths.max(axis=1, keepdims=True)
            centre = 0.5 * (lo + hi)
            lengths = centre + condition.range_scale.reshape(3, 1, 3) * (lengths - centre)
            self.ranges = ActuationRanges(self.base_ranges.pressures, lengths, self.base_ranges.source)
        # The home command: the stretched home posture of the current body, inside its ranges.
        self.q_home: NDArray[np.float64] = condition.drift(self.ranges.project(self.geometry.q_home))
        self._drifting = bool(np.any(condition.drift_gain != 0.0) or np.any(condition.drift_offset != 0.0))

    def reseed(self, seed: int) -> None:
        """Restart the sensor-noise generator from ``seed`` (an environment's episode: plant state untouched)."""
        self._rng = np.random.default_rng(seed)

    def get_state(self) -> CCState:
        return CCState(self.t, self.q_true.copy(), copy.deepcopy(self._rng.bit_generator.state))

    def set_state(self, state: CCState) -> None:
        self.t = float(state.t)
        self.q_true = np.array(state.q_true, dtype=np.float64)
        self._rng.bit_generator.state = copy.deepcopy(state.rng_state)

    def _observe(self, q_star: NDArray[np.float64]) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """Execute validated (9,) or (N, 9) commands: (q_measured, x_measured, q_true, saturated)."""
        cond = self.condition
        drifting = self._drifting
        q_cmd = cond.undrift(q_star) if drifting else q_star  # the true lengths the command asks for
        if q_cmd.ndim == 1:  # one posture per sample in a learning loop: the unbatched fast paths
            q = self.ranges.project_one(q_cmd)
            saturated = q is not q_cmd  # outside some hull by more than its 1e-12 m tolerance
            if not saturated:
                q = q_cmd.copy()
            x = forward_one(q, self.geometry)
        else:
            q = self.ranges.project(q_cmd)
            x = forward(q, self.geometry)
            saturated = np.any(np.abs(q - q_cmd) > 1e-12, axis=-1)
        q_meas, x_meas = (cond.drift(q) if drifting else q), x
        if self.q_noise_std > 0:
            q_meas = q_meas + self._rng.normal(0.0, self.q_noise_std, q.shape)
        if self.x_noise_std > 0:
            x_meas = x + self._rng.normal(0.0, self.x_noise_std, x.shape)
        return q_meas, x_meas, q, saturated

    def _single(self, q_star: ArrayLike, dt: float) -> Observation:
        if not (type(q_star) is np.ndarray and q_star.dtype == np.float64):
            q_star = as_array(q_star, "q_star", N_BELLOWS)
        if q_star.shape != (N_BELLOWS,):
            raise ValueError(f"q_star: expected shape ({N_BELLOWS},), got {q_star.shape}")
        if not math.isfinite(_sum(q_star)):  # one cheap test per sample; as_array names the entry
            as_array(q_star, "q_star", N_BELLOWS)
        q, x, q_true, sat = self._execute(q_star, dt)
        return Observation(q=q, x=x, t=self.t, saturated=sat, extra={"q_true": q_true, "q_star": q_star})

    def _execute(self, q_star: NDArray[np.float64], dt: float) -> tuple[NDArray, NDArray, NDArray, bool]:
        """Run a checked (9,) float64 command for ``dt``: (q_measured, x_measured, q_true, saturated).

        The step without its Observation, so that CCBatch can write N plants' rows into its arrays.
        """
        if self._drifting or self.q_noise_std > 0 or self.x_noise_std > 0:
            q, x, q_true, sat = self._observe(q_star)
        else:  # the stationary, noise-free plant of a learning loop: _observe's 1-D path, inlined, in floats
            qf = self.ranges.project_one_floats(q_star)  # None: inside Q
            sat = qf is not None  # outside some hull by more than its 1e-12 m tolerance
            if sat:
                q_true = np.array(qf)
            else:
                q_true, qf = q_star.copy(), q_star.tolist()
            g = self.geometry
            q, x = q_true, np.array(_forward_one(qf, g.bellow_radius, g.effector_offset))
        self.t += dt
        self.q_true = q_true
        return q, x, q_true, sat

    def reset(self) -> Observation:
        """Back to the home posture at t = 0."""
        self.t = 0.0
        return self._single(self.q_home, 0.0)

    def step(self, q_star: ArrayLike) -> Observation:
        """Command q* (9,) [m] for one sample period."""
        return self._single(q_star, self.sample_period)

    def settle(self, q_star: ArrayLike, seconds: float = 20.0) -> Observation:
        """Hold q* for ``seconds``; the CC plant is instant, so this is :meth:`step` with more time."""
        return self._single(q_star, check_seconds(seconds))

    def settle_many(self, q_star: ArrayLike, seconds: float = 20.0) -> tuple[NDArray, NDArray, NDArray]:
        """Batch :meth:`settle` for independent postures, as an evaluation does.

        Args:
            q_star: (N, 9) commands [m].
        Returns:
            q (N, 9) measured lengths, x (N, 3) measured effector, saturated (N,) bool. The plant
            state is left as after the last posture.
        """
        q_star = as_array(q_star, "q_star", N_BELLOWS)
        if q_star.ndim != 2:
            raise ValueError(f"q_star: expected shape (N, {N_BELLOWS}), got {q_star.shape}")
        q, x, q_true, sat = self._observe(q_star)
        if len(q_star):
            self.q_true = q_true[-1]
        self.t += float(seconds) * len(q_star)
        return q, x, sat
