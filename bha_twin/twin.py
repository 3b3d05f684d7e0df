"""TwinPlant: the MuJoCo twin of the BHA behind the learner's plant interface (bha.learning.plant.Plant).

One ``step(q_star)`` = one sample period (default 0.2 s, 5 Hz, [paper] IV-A; any multiple of the 40 ms
controller tick). Every controller tick (25 Hz) the plant reads the potentiometers, the length controller (bha.twin.length_controller) turns q*
into chamber pressure set-points, the valves and chambers (bha.twin.pneumatics) turn those into chamber
pressures given the bellows' current volumes, and MuJoCo advances with ``mj_step(model, data, nstep)``
-- no Python inside the physics step. The walls, fold hysteresis, end stops, shear and creep are in the MJCF.

:meth:`TwinPlant.settle_many` runs many independent settles from the current state on all cores
(``mujoco.batch``, the same tick code on (N, 9) arrays): the same numbers as settling each from a
snapshot (to 1e-16: only the summation order of the readings differs), for any number of threads.

Sensors ([paper] II-A/B):
  q  (9,) [m]  per-bellow lengths from the Bowden-cable potentiometers base -> top of segment k along each
               bellow line, differenced (length k-(k-1) = pot_k - pot_{k-1} - the constant radial hop);
               each cable runs at its own radius and path (model_builder), each potentiometer with
               seeded Gaussian noise ``length_noise`` [m] (default 0.5 mm std, "ca. 1-mm amplitude" II-B);
  x  (3,) [m]  palm marker (motion tracking) with seeded Gaussian noise ``marker_noise`` (default 0.2 mm);
  chamber pressures (9,) [bar] and the bellows' own lengths in ``Observation.extra``.

MuJoCo computes sensors at the start of each physics step, so readings are at most one timestep old --
far below the 0.2 s sample period.
"""

from __future__ import annotations

import copy
import functools
import math
import os
from dataclasses import dataclass, replace
from typing import Any, Callable

import mujoco
import numpy as np
from mujoco import batch as mj_batch
from numpy.typing import ArrayLike, NDArray

from bha.twin._checks import as_array
from bha.twin.geometry import BELLOWS_PER_SEGMENT, N_BELLOWS, N_SEGMENTS, BHAGeometry
from bha.twin.length_controller import ControllerParams, ControllerState, LengthController
from bha.twin.param_meta import param
from bha.twin.model_builder import build_spec
from bha.twin.potentiometers import BELLOW_NAMES, DIFFERENCE, Potentiometers
from bha.twin.segment_layout import layout, line_length
from bha.twin.pneumatics import ChamberState, Pneumatics
from bha.twin.twin_params import PA_PER_BAR, ModelConfig
from bha.learning.plant import Observation

_STATE_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION  # full physics (incl. the folds' plastic state) + ctrl + warm start


class TwinInstabilityError(RuntimeError):
    """The simulation went unstable (NaN/inf state or a MuJoCo warning counter increased)."""


@dataclass(frozen=True)
class TwinState:
    """Snapshot of a TwinPlant: physics, controller, chambers, noise generator, command (flat, for checkpoints)."""

    physics: NDArray[np.float64]  # mj_getState(..., mjSTATE_INTEGRATION): bit-exact resume
    integral: NDArray[np.float64]  # (9,) controller integrator [bar]
    q_filt: NDArray[np.float64]  # (9,) controller's filtered lengths [m]
    holding: NDArray[np.bool_]  # (9,) controller in-position latch
    last_e: NDArray[np.float64]  # (9,) controller error of the last tick [m]
    last_push: NDArray[np.bool_]  # (9,) set-point saturated against the error at the last tick
    chamber_pressure: NDArray[np.float64]  # (9,) chamber absolute pressures [Pa]
    chamber_volume: NDArray[np.float64]  # (9,) chamber volumes at the last tick [m^3]
    rng_state: dict[str, Any]  # numpy bit-generator state
    q_star: NDArray[np.float64]  # (9,) last posture command [m]
    sensordata: NDArray[np.float64]  # MuJoCo sensors as last computed (they lag the state by one step)


@dataclass(frozen=True)
class NoiseParams:
    """Sensor noise (Gaussian std); 0 disables."""

    length_noise: float = param(0.5e-3, "m", "paper", "per cable potentiometer: II-B 'ca. 1-mm amplitude' read as +-2 sigma")
    marker_noise: float = param(0.2e-3, "m", "assume", "motion-tracking marker per axis: VICON, sub-millimetre ([paper] II-A, "
                                "ref. [28]); 0.1-0.5 mm", 0.1e-3, 0.5e-3)


@functools.lru_cache(maxsize=64)  # calibrations and growth build hundreds of variants: bounded
def compiled_model(config: ModelConfig = ModelConfig(), geometry: BHAGeometry = BHAGeometry()) -> mujoco.MjModel:
    """Compile (and cache) the plant's model of a variant (without the bellows' visual shapes). Shared:
    copy before mutating."""
    return build_spec(config, geometry, visual=False).compile()


class _Ticks:
    """The tick loop over views of one MjData or of a mujoco.batch.Batch; arrays (9,) or (N, 9).

    Args:
        plant: the plant whose sensors, controller and chambers are used.
        sensordata, ctrl: views of the simulation(s)' sensor and control arrays.
        advance: advances the simulation(s) by one tick (nstep physics steps).
        cstate, chambers: controller and chamber states (arrays of the same leading shape).
    """

    def __init__(self, plant: "TwinPlant", sensordata: Callable[[], NDArray[np.float64]], ctrl: NDArray[np.float64],
                 advance: Callable[[], None], cstate: ControllerState, chambers: ChamberState) -> None:
        self.plant, self.sensordata, self.ctrl, self.advance = plant, sensordata, ctrl, advance
        self.cstate, self.chambers = cstate, chambers

    def run(self, ticks: int, q_star: NDArray[np.float64] | None, noise: NDArray[np.float64], setpoint: NDArray[np.float64] | None = None) -> None:
        """``ticks`` controller ticks on q_star (closed loop) or on a fixed pressure ``setpoint`` (open loop).

        noise: (ticks, ..., 9) measurement noise of the differenced lengths [m].
        """
        p = self.plant
        ctrl, pneu, dt, pots, bel, zero = p.controller, p.pneumatics, p.controller.dt, p.pots, p._len_slice, p._line_zero
        atm, scale = pneu.params.p_atm, 1.0 / PA_PER_BAR
        for k in range(ticks):
            sd = self.sensordata()
            if setpoint is None:
                u = ctrl.update(q_star, pots.measured(sd) + noise[k], self.cstate)
            else:
                u = setpoint
            self.chambers = pneu.step(self.chambers, u, sd[..., bel] + zero, dt)
            np.multiply(np.subtract(self.chambers.p_abs, atm, out=self.ctrl), scale, out=self.ctrl)
            self.advance()


class TwinPlant:
    """MuJoCo twin of the BHA satisfying :class:`bha.learning.plant.Plant`.

    Args:
        seed: seed of the sensor-noise generator (np.random.Generator).
        sample_period: time per ``step`` [s] (default 0.2 s = 5 Hz).
        noise: sensor noise settings.
        config: model variant (disc count, scale, stiffness, gravity, timestep, mechanisms, parameters).
        geometry: robot geometry (also used for the pressure limits).
        controller: length-controller settings.
        model: a compiled model to copy instead of ``compiled_model(config, geometry)``.
        threads: worker threads of :meth:`settle_many` (default: the cores this process may use).
    """

    def __init__(
        self,
        seed: int = 0,
        sample_period: float = 0.2,
        noise: NoiseParams = NoiseParams(),
        config: ModelConfig = ModelConfig(),
        geometry: BHAGeometry = BHAGeometry(),
        controller: ControllerParams = ControllerParams(),
        model: mujoco.MjModel | None = None,
        threads: int | None = None,
    ) -> None:
        if not np.isfinite(sample_period) or sample_period <= 0:
            raise ValueError(f"sample_period: must be finite and > 0 s, got {sample_period}")
        if noise.length_noise < 0 or noise.marker_noise < 0:
            raise ValueError(f"noise: standard deviations must be >= 0, got {noise}")
        self.seed = seed
        self.sample_period = float(sample_period)
        self.noise = noise
        self.config = config
        self.geometry = geometry
        self.threads = threads if threads is not None else len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
        # Own copy of the model: experiments may change parameters at run time (nonstationarity).
        self.model = copy.copy(model if model is not None else compiled_model(config, geometry))
        self.data = mujoco.MjData(self.model)
        # The controller's static gain scales with the robot's size (stroke ~ gamma).
        self.controller = LengthController(replace(controller, stroke=controller.stroke * config.scale), geometry)
        self._controller_params = controller
        ticks = self.sample_period * controller.rate_hz
        self._ticks = int(round(ticks))
        nstep = 1.0 / (controller.rate_hz * self.model.opt.timestep)
        self._nstep = int(round(nstep))
        if self._ticks < 1 or abs(ticks - self._ticks) > 1e-9 or self._nstep < 1 or abs(nstep - self._nstep) > 1e-9:
            raise ValueError(
                f"sample_period: {sample_period} s must be a multiple of the controller period "
                f"1/{controller.rate_hz} s, itself a multiple of the timestep {self.model.opt.timestep} s"
            )
        self.q_home = geometry.scaled(config.scale).q_home
        m = self.model
        self._len_slice = self._contiguous([f"{n}_length" for n in BELLOW_NAMES])
        self._palm_adr = m.sensor("palm_pos").adr[0]
        self.pots = Potentiometers(m)
        # the bellow tendons measure from the line of force at q = 0: add it back for the chambers' volumes
        self._line_zero = np.repeat([line_length(layout(config, geometry, s)) for s in range(N_SEGMENTS)], BELLOWS_PER_SEGMENT)
        area = np.array([m.actuator(n).gainprm[0] for n in BELLOW_NAMES]) / PA_PER_BAR
        self.pneumatics = Pneumatics(config.params.pneumatics, area, geometry.pressure_max_per_bellow, config.has("pneumatics"))
        self._key = m.key("home").id
        self._rng = np.random.default_rng(seed)
        self._q_star = self.q_home.copy()
        self._chambers = self.pneumatics.state(np.zeros(N_BELLOWS), self.q_home)
        self.last_batch_qpos: NDArray[np.float64] | None = None
        self.reset()

    def _contiguous(self, names: list[str]) -> slice:
        adr = np.array([self.model.sensor(n).adr[0] for n in names])
        if not np.array_equal(adr, adr[0] + np.arange(len(names))):
            raise ValueError(f"model: sensors {names[0]}.. must be contiguous")
        return slice(int(adr[0]), int(adr[0]) + len(names))

    # ---- interface ----------------------------------------------------------------------------------
    def reset(self) -> Observation:
        """Back to the ``home`` keyframe (pressures holding q_home at equilibrium), time 0, observe."""
        m, d = self.model, self.data
        mujoco.mj_resetDataKeyframe(m, d, self._key)
        mujoco.mj_forward(m, d)
        self._chambers = self.pneumatics.state(d.ctrl, self.bellow_lengths)
        self.controller.reset(d.ctrl, self._measure_lengths())
        self._q_star = self.q_home.copy()
        return self._observe()

    def relax(self) -> Observation:
        """Vented and relaxed for long (the ``relaxed`` keyframe: zero pressure, every viscoelastic branch
        unloaded, as before a Table I measurement), time 0, observe."""
        m, d = self.model, self.data
        mujoco.mj_resetDataKeyframe(m, d, m.key("relaxed").id)
        mujoco.mj_forward(m, d)
        self._chambers = self.pneumatics.state(d.ctrl, self.bellow_lengths)
        self.controller.reset(d.ctrl, self._measure_lengths())
        self._q_star = self._measure_lengths()
        return self._observe()

    def step(self, q_star: ArrayLike) -> Observation:
        """Command posture q_star (9,) [m] and advance one sample period; observe."""
        self._q_star = self._check_q(q_star)
        self._run(self._ticks)
        return self._observe()

    def settle(self, q_star: ArrayLike, seconds: float = 20.0) -> Observation:
        """Command q_star and hold it for ``seconds`` (rounded to controller ticks); observe."""
        self._q_star = self._check_q(q_star)
        self._run(self._ticks_of(seconds))
        return self._observe()

    def hold_pressure(self, pressure: ArrayLike, seconds: float = 20.0) -> Observation:
        """Open loop: hold chamber-pressure set-points (9,) [bar] for ``seconds`` (Table I protocol).

        The set-points are clipped to [0, supply] like the valves. The length controller is re-initialised
        bumplessly from the resulting pressures afterwards.
        """
        p = as_array(pressure, "pressure", N_BELLOWS)
        if p.shape != (N_BELLOWS,):
            raise ValueError(f"pressure: expected shape (9,), got {p.shape}")
        setpoint = np.clip(p, self.geometry.pressure_min, self.geometry.pressure_max_per_bellow)
        self._advance(self._ticks_of(seconds), None, setpoint)
        self.controller.reset(self.pressures, self._measure_lengths())
        self._q_star = self.true_lengths
        return self._observe()

    def settle_many(self, q_star: ArrayLike, seconds: float = 20.0) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
        """Settle N independent commands from the current state on ``threads`` cores; the plant is unchanged.

        Each command k runs exactly as ``set_state(s); settle(q_star[k], seconds)`` from the current state s
        would, with its own noise generator seeded from one draw of this plant's generator and k (so the
        numbers do not depend on the thread count).

        Args:
            q_star: (N, 9) posture commands [m].
        Returns:
            q (N, 9) measured lengths [m], x (N, 3) measured palm positions [m], saturated (N,).
        """
        q = as_array(q_star, "q_star", N_BELLOWS)
        if q.ndim != 2 or q.shape[1] != N_BELLOWS or len(q) < 1:
            raise ValueError(f"q_star: expected shape (N >= 1, 9), got {q.shape}")
        ticks = self._ticks_of(seconds)
        root = int(self._rng.integers(2**63))
        rngs = [np.random.default_rng([root, k]) for k in range(len(q))]
        noise = np.stack([self._tick_noise(ticks, r) for r in rngs], axis=1)  # (ticks, N, 9)
        lengths, palm, _, cstate = self._batch(len(q), ticks, q, noise, None)
        q_meas = np.empty_like(lengths)
        x_meas = np.empty_like(palm)
        for k, r in enumerate(rngs):  # the final observation's noise, drawn after the run's as in settle
            q_meas[k] = lengths[k] + self._tick_noise(1, r)[0]
            x_meas[k] = palm[k] + (r.normal(0.0, self.noise.marker_noise, 3) if self.noise.marker_noise > 0 else 0.0)
        return q_meas, x_meas, self.controller.saturated(cstate).any(axis=1)

    def hold_many(self, pressure: ArrayLike, seconds: float = 20.0) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Open loop: hold N pressure set-point vectors (N, 9) [bar] from the current state, in parallel.

        The batch form of :meth:`hold_pressure` (noise-free readings; the plant is unchanged).

        Returns:
            lengths (N, 9) noise-free differenced cable lengths [m], palm (N, 3) [m], chamber pressures (N, 9) [bar].
        """
        p = as_array(pressure, "pressure", N_BELLOWS)
        if p.ndim != 2 or p.shape[1] != N_BELLOWS or len(p) < 1:
            raise ValueError(f"pressure: expected shape (N >= 1, 9), got {p.shape}")
        setpoint = np.clip(p, self.geometry.pressure_min, self.geometry.pressure_max_per_bellow)
        lengths, palm, chambers, _ = self._batch(len(p), self._ticks_of(seconds), None, None, setpoint)
        return lengths, palm, self.pneumatics.gauge(chambers)

    def _batch(self, n: int, ticks: int, q_star: NDArray[np.float64] | None, noise: NDArray[np.float64] | None,
               setpoint: NDArray[np.float64] | None) -> tuple[NDArray[np.float64], NDArray[np.float64], ChamberState, ControllerState]:
        """``ticks`` ticks of n copies of the current state (closed loop on q_star (n, 9) or open loop on
        setpoint (n, 9)) in a mujoco.batch.Batch; returns the noise-free readings (n, 9), palm (n, 3) and
        the final chamber and controller states."""
        b = mj_batch.Batch(self.model, nsim=n, nthread=max(1, min(self.threads, n)))
        state = np.empty(mujoco.mj_stateSize(self.model, _STATE_SPEC))
        mujoco.mj_getState(self.model, self.data, state, _STATE_SPEC)
        b.state[:] = state
        sd, ctrl = b.bind("sensordata"), b.bind("ctrl")
        ctrl[:] = self.data.ctrl
        stepped = [False]  # before the first batch step: the plant's own (lagged) sensors

        def sensors() -> NDArray[np.float64]:
            return sd if stepped[0] else self.data.sensordata

        def advance() -> None:
            b.step(nstep=self._nstep)
            stepped[0] = True

        st = self.controller.state
        cstate = ControllerState(*(np.broadcast_to(a, (n, N_BELLOWS)).copy() for a in (st.integral, st.q_filt, st.holding, st.last_e, st.last_push)))
        chambers = ChamberState(*(np.broadcast_to(a, (n, N_BELLOWS)).copy() for a in (self._chambers.p_abs, self._chambers.volume)))
        loop = _Ticks(self, sensors, ctrl, advance, cstate, chambers)
        loop.run(ticks, q_star, noise if noise is not None else np.zeros((0, N_BELLOWS)), setpoint)
        if np.any(b.warning[:, :, 1] > 0):
            raise TwinInstabilityError("batch: MuJoCo warnings in the batch (simulation unstable)")
        # where each simulation ended (nsim, nq): for viewers that film a batch (bha.experiments.render)
        self.last_batch_qpos = b.bind("qpos").copy() if ticks else np.broadcast_to(self.data.qpos, (n, self.model.nq)).copy()
        lengths = np.broadcast_to(self.pots.measured(sensors()), (n, N_BELLOWS)).copy()
        palm = np.broadcast_to(sensors()[..., self._palm_adr : self._palm_adr + 3], (n, 3)).copy()
        if not (np.all(np.isfinite(lengths)) and np.all(np.isfinite(palm))):
            raise TwinInstabilityError("batch: NaN/inf in a settled state (simulation unstable)")
        return lengths, palm, loop.chambers, cstate

    def reseed(self, seed: int) -> None:
        """Restart the sensor-noise generator from ``seed`` (an environment's episode: plant state untouched)."""
        self.seed = seed
        self._rng = np.random.default_rng(seed)

    # ---- state ----------------------------------------------------------------------------------------
    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return float(self.data.time)

    @property
    def true_lengths(self) -> NDArray[np.float64]:
        """Noise-free differenced potentiometer lengths (9,) [m]: what q measures, without its noise."""
        return self.pots.measured(self.data.sensordata)

    @property
    def bellow_lengths(self) -> NDArray[np.float64]:
        """The bellows' own lengths along their lines of force, linearised per link (9,) [m] (chamber volumes)."""
        return self.data.sensordata[self._len_slice] + self._line_zero

    @property
    def potentiometers(self) -> NDArray[np.float64]:
        """Noise-free cable readings base -> top of segment k along bellow line i, (9,) [m], k-major."""
        return self.pots.readings(self.data.sensordata)

    @property
    def pressures(self) -> NDArray[np.float64]:
        """Chamber gauge pressures (9,) [bar]."""
        return self.pneumatics.gauge(self._chambers)

    @property
    def pressure_commands(self) -> NDArray[np.float64]:
        """Chamber pressure set-points of the last tick (9,) [bar] (the controller's output)."""
        return self.controller.setpoint()

    @property
    def effector(self) -> NDArray[np.float64]:
        """Noise-free palm position (3,) [m]."""
        return self.data.sensordata[self._palm_adr : self._palm_adr + 3].copy()

    def get_state(self) -> TwinState:
        """Snapshot everything that determines the future (physics, controller, chambers, rng, command)."""
        m, d = self.model, self.data
        phys = np.empty(mujoco.mj_stateSize(m, _STATE_SPEC))
        mujoco.mj_getState(m, d, phys, _STATE_SPEC)
        c = self.controller.state.copy()
        return TwinState(
            phys, c.integral, c.q_filt, c.holding, c.last_e, c.last_push, self._chambers.p_abs.copy(), self._chambers.volume.copy(),
            copy.deepcopy(self._rng.bit_generator.state), self._q_star.copy(), d.sensordata.copy(),
        )

    def set_state(self, state: TwinState) -> None:
        """Restore a snapshot taken with :meth:`get_state` (same model)."""
        m, d = self.model, self.data
        if state.physics.shape != (mujoco.mj_stateSize(m, _STATE_SPEC),):
            raise ValueError("state: physics vector does not match this model")
        mujoco.mj_setState(m, d, state.physics, _STATE_SPEC)
        mujoco.mj_forward(m, d)
        d.sensordata[:] = state.sensordata  # exactly as at the snapshot (bit-exact resume)
        self.controller.state = ControllerState(
            np.array(state.integral, dtype=np.float64), np.array(state.q_filt, dtype=np.float64), np.array(state.holding, dtype=bool),
            np.array(state.last_e, dtype=np.float64), np.array(state.last_push, dtype=bool),
        )
        self._chambers = ChamberState(np.array(state.chamber_pressure, dtype=np.float64), np.array(state.chamber_volume, dtype=np.float64))
        self._rng.bit_generator.state = copy.deepcopy(state.rng_state)
        self._q_star = np.array(state.q_star, dtype=np.float64)

    def clone(self, seed: int | None = None) -> "TwinPlant":
        """An independent plant in the same state, with a copy of this plant's (possibly modified) model."""
        other = TwinPlant(
            seed=self.seed if seed is None else seed, sample_period=self.sample_period, noise=self.noise,
            config=self.config, geometry=self.geometry, controller=self._controller_params, model=self.model, threads=self.threads,
        )
        other.set_state(self.get_state())
        if seed is not None:
            other._rng = np.random.default_rng(seed)
        return other

    # ---- internals ------------------------------------------------------------------------------------
    def _ticks_of(self, seconds: float) -> int:
        if not np.isfinite(seconds) or seconds < 0:
            raise ValueError(f"seconds: must be finite and >= 0, got {seconds}")
        return int(round(seconds * self.controller.params.rate_hz))

    def _check_q(self, q_star: ArrayLike) -> NDArray[np.float64]:
        q = as_array(q_star, "q_star", N_BELLOWS)
        if q.shape != (N_BELLOWS,):
            raise ValueError(f"q_star: expected shape (9,), got {q.shape}")
        return q

    def _tick_noise(self, n: int, rng: np.random.Generator) -> NDArray[np.float64]:
        """(n, 9) noise of the differenced lengths: each potentiometer gets its own Gaussian noise,
        length k-(k-1) = pot_k - pot_{k-1} carries noise_k - noise_{k-1} [m]."""
        sigma = self.noise.length_noise
        if sigma <= 0:
            return np.zeros((n, N_BELLOWS))
        return rng.normal(0.0, sigma, (n, N_BELLOWS)) @ DIFFERENCE.T

    def _measure_lengths(self, q_true: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        """Per-bellow lengths from the noisy potentiometers, differenced (9,) [m] (``q_true``: the
        noise-free ones, if already read)."""
        return (self.true_lengths if q_true is None else q_true) + self._tick_noise(1, self._rng)[0]

    def _advance(self, ticks: int, q_star: NDArray[np.float64] | None, setpoint: NDArray[np.float64] | None = None) -> None:
        """``ticks`` ticks of this plant's own simulation (closed loop on q_star, or open loop on setpoint)."""
        d = self.data
        loop = _Ticks(self, lambda: d.sensordata, d.ctrl, self._physics, self.controller.state, self._chambers)
        noise = self._tick_noise(ticks, self._rng) if setpoint is None else np.zeros((0, N_BELLOWS))
        try:
            loop.run(ticks, q_star, noise, setpoint)
        finally:
            self._chambers = loop.chambers
        self._check_stable()

    def _physics(self) -> None:
        """One controller tick of physics. A method rather than a lambda so that a benchmark can time the
        physics apart from the Python around it (benchmarks/batch.py, per-tick Python cost)."""
        mujoco.mj_step(self.model, self.data, nstep=self._nstep)

    def _run(self, ticks: int) -> None:
        self._advance(ticks, self._q_star)

    def _check_stable(self) -> None:
        d = self.data
        if d.warning.number.any():
            bad = [mujoco.mjtWarning(i).name for i in range(int(mujoco.mjtWarning.mjNWARNING)) if d.warning[i].number > 0]
            raise TwinInstabilityError(f"MuJoCo simulation unstable at t={d.time:.3f} s: warnings {bad}")
        if not math.isfinite(d.qpos.sum() + d.qvel.sum()):  # a NaN or inf anywhere makes the sum non-finite
            raise TwinInstabilityError(f"MuJoCo simulation unstable at t={d.time:.3f} s: NaN/inf in the state")

    def _observe(self) -> Observation:
        q_true, x_true = self.true_lengths, self.effector
        q = self._measure_lengths(q_true)
        x = x_true + self._rng.normal(0.0, self.noise.marker_noise, 3) if self.noise.marker_noise > 0 else x_true.copy()
        saturated = self.controller.saturated()
        return Observation(
            q=q,
            x=x,
            t=self.time,
            saturated=bool(saturated.any()),
            extra={
                "q_true": q_true,
                "x_true": x_true,
                "bellow_length": self.bellow_lengths,
                "pressure": self.pressures,
                "pressure_cmd": self.pressure_commands,
                "q_star": self._q_star.copy(),
                "saturated_bellows": saturated.copy(),
            },
        )
