"""TwinPlant: the MuJoCo twin of the BHA behind the learner's plant interface (learning.plant.Plant).

One ``step(q_star)`` = one sample period (default 0.2 s, 5 Hz, [paper] IV-A): the length controller
(bha_twin.length_controller, 50 Hz) turns q* into pressure commands, and between two controller ticks
MuJoCo advances with ``mj_step(model, data, nstep=k)`` -- no Python inside the physics step.

Sensors ([paper] II-A/B):
  q  (9,) [m]  per-bellow lengths from cable potentiometers base->top of segment k along each bellow
               line, differenced (length k-(k-1) = pot_k - pot_{k-1} - rigid hop between the two bellow
               radii on the plate), each potentiometer with seeded Gaussian noise ``length_noise`` [m]
               (default 0.5 mm std, i.e. ca. +-1 mm amplitude, "ca. 1-mm amplitude" II-B);
  x  (3,) [m]  palm marker (motion tracking) with seeded Gaussian noise ``marker_noise`` (default 0.2 mm);
  pressures (9,) [bar] chamber pressures (actuator activations), in ``Observation.extra``.

MuJoCo computes sensors at the start of each physics step, so readings are at most one timestep
(20 ms) old -- far below the 0.2 s sample period.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, replace
from typing import Any

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from bha_twin._checks import as_array
from bha_twin.geometry import N_BELLOWS, BHAGeometry
from bha_twin.length_controller import ControllerParams, LengthController
from bha_twin.model_builder import BELLOW_NAMES, build_spec
from bha_twin.twin_params import ModelConfig
from learning.plant import Observation

_STATE_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION  # full physics + ctrl + solver warm start


class TwinInstabilityError(RuntimeError):
    """The simulation went unstable (NaN/inf state or a MuJoCo warning counter increased)."""


@dataclass(frozen=True)
class TwinState:
    """Snapshot of a TwinPlant (physics, controller, noise generator, command)."""

    physics: NDArray[np.float64]  # mj_getState(..., mjSTATE_INTEGRATION): bit-exact resume
    integral: NDArray[np.float64]  # (9,) controller integrator [bar]
    q_filt: NDArray[np.float64]  # (9,) controller's filtered lengths [m]
    rng_state: dict[str, Any]  # numpy bit-generator state
    q_star: NDArray[np.float64]  # (9,) last posture command [m]
    sensordata: NDArray[np.float64]  # MuJoCo sensors as last computed (they lag the state by one step)
    holding: NDArray[np.bool_] | None = None  # (9,) controller in-position latch; None = not holding


@dataclass(frozen=True)
class NoiseParams:
    """Sensor noise (Gaussian std); 0 disables."""

    # Per cable potentiometer [m]; "ca. 1-mm amplitude" [paper] II-B read as +-2 sigma.
    length_noise: float = 0.5e-3
    # Motion-tracking marker per axis [m]; VICON sub-millimetre [paper] II-A ref. [28]. [assume]
    marker_noise: float = 0.2e-3


_CACHE: dict[tuple[ModelConfig, BHAGeometry, bool], mujoco.MjModel] = {}


def compiled_model(
    config: ModelConfig = ModelConfig(), geometry: BHAGeometry = BHAGeometry(), potentiometers: bool = False
) -> mujoco.MjModel:
    """Compile (and cache) the model of a variant. The returned model is shared: copy before mutating.

    ``potentiometers=False`` (what TwinPlant uses) leaves out the cable tendons, whose readings are
    computed exactly from the bellow tendons instead (see :meth:`TwinPlant.potentiometers`).
    """
    key = (config, geometry, potentiometers)
    if key not in _CACHE:
        _CACHE[key] = build_spec(config, geometry, potentiometers=potentiometers).compile()
    return _CACHE[key]


class TwinPlant:
    """MuJoCo twin of the BHA satisfying :class:`learning.plant.Plant`.

    Args:
        seed: seed of the sensor-noise generator (np.random.Generator).
        sample_period: time per ``step`` [s] (default 0.2 s = 5 Hz).
        noise: sensor noise settings.
        config: model variant (disc count, scale, stiffness, gravity, timestep, physical parameters).
        geometry: robot geometry (also used for the pressure limits).
        controller: length-controller settings.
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
        self._len_adr = np.array([m.sensor(f"{n}_length").adr[0] for n in BELLOW_NAMES])
        if not np.array_equal(self._len_adr, self._len_adr[0] + np.arange(N_BELLOWS)):
            raise ValueError("model: the nine bellow length sensors must be contiguous")
        self._len_slice = slice(int(self._len_adr[0]), int(self._len_adr[0]) + N_BELLOWS)
        self._palm_adr = m.sensor("palm_pos").adr[0]
        self._act_adr = np.array([m.actuator(n).actadr[0] for n in BELLOW_NAMES])
        self._key = m.key("home").id
        self._rng = np.random.default_rng(seed)
        self._q_star = self.q_home.copy()
        # Rigid radial hop of a potentiometer cable from one bellow radius to the next on a plate [m].
        radii = np.asarray(geometry.scaled(config.scale).bellow_radius)
        self._hops = np.concatenate([[0.0], np.abs(np.diff(radii))])
        self.reset()

    # ---- interface ----------------------------------------------------------------------------------
    def reset(self) -> Observation:
        """Back to the ``home`` keyframe (pressures holding q_home at equilibrium), time 0, observe."""
        m, d = self.model, self.data
        mujoco.mj_resetDataKeyframe(m, d, self._key)
        mujoco.mj_forward(m, d)
        self.controller.reset(d.act[self._act_adr], self._measure_lengths())
        self._q_star = self.q_home.copy()
        return self._observe()

    def step(self, q_star: ArrayLike) -> Observation:
        """Command posture q_star (9,) [m] and advance one sample period; observe."""
        self._q_star = self._check_q(q_star)
        self._run(self._ticks)
        return self._observe()

    def settle(self, q_star: ArrayLike, seconds: float = 20.0) -> Observation:
        """Command q_star and hold it for ``seconds`` (rounded to controller ticks); observe."""
        self._q_star = self._check_q(q_star)
        if not np.isfinite(seconds) or seconds < 0:
            raise ValueError(f"seconds: must be finite and >= 0, got {seconds}")
        self._run(int(round(seconds * self.controller.params.rate_hz)))
        return self._observe()

    def hold_pressure(self, pressure: ArrayLike, seconds: float = 20.0) -> Observation:
        """Open loop: apply chamber-pressure commands (9,) [bar] for ``seconds`` (Table I protocol).

        The pressure is clipped to [0, p_max] by the actuators' ctrlrange, like the valves. The length
        controller is re-initialised bumplessly from the resulting pressures afterwards.
        """
        p = as_array(pressure, "pressure", N_BELLOWS)
        if p.shape != (N_BELLOWS,):
            raise ValueError(f"pressure: expected shape (9,), got {p.shape}")
        if not np.isfinite(seconds) or seconds < 0:
            raise ValueError(f"seconds: must be finite and >= 0, got {seconds}")
        m, d = self.model, self.data
        d.ctrl[:] = np.clip(p, self.geometry.pressure_min, self.geometry.pressure_max_per_bellow)
        n = int(round(seconds / m.opt.timestep))
        if n:
            mujoco.mj_step(m, d, nstep=n)
        self._check_stable()
        self.controller.reset(d.ctrl.copy(), self._measure_lengths())
        self._q_star = self.true_lengths
        return self._observe()

    # ---- state ----------------------------------------------------------------------------------------
    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return float(self.data.time)

    @property
    def true_lengths(self) -> NDArray[np.float64]:
        """Noise-free bellow lengths (9,) [m] (the bellow tendons)."""
        return self.data.sensordata[self._len_adr].copy()

    @property
    def pressures(self) -> NDArray[np.float64]:
        """Chamber pressures (9,) [bar]."""
        return self.data.act[self._act_adr].copy()

    @property
    def pressure_commands(self) -> NDArray[np.float64]:
        """Commanded pressures (9,) [bar]."""
        return self.data.ctrl.copy()

    @property
    def effector(self) -> NDArray[np.float64]:
        """Noise-free palm position (3,) [m]."""
        return self.data.sensordata[self._palm_adr : self._palm_adr + 3].copy()

    def get_state(self) -> TwinState:
        """Snapshot everything that determines the future (physics, controller, rng, command)."""
        m, d = self.model, self.data
        phys = np.empty(mujoco.mj_stateSize(m, _STATE_SPEC))
        mujoco.mj_getState(m, d, phys, _STATE_SPEC)
        return TwinState(
            phys, self.controller.integral.copy(), self.controller.q_filt.copy(),
            copy.deepcopy(self._rng.bit_generator.state), self._q_star.copy(), d.sensordata.copy(),
            self.controller.holding.copy(),
        )

    def set_state(self, state: TwinState) -> None:
        """Restore a snapshot taken with :meth:`get_state` (same model)."""
        m, d = self.model, self.data
        if state.physics.shape != (mujoco.mj_stateSize(m, _STATE_SPEC),):
            raise ValueError("state: physics vector does not match this model")
        mujoco.mj_setState(m, d, state.physics, _STATE_SPEC)
        mujoco.mj_forward(m, d)
        d.sensordata[:] = state.sensordata  # exactly as at the snapshot (bit-exact resume)
        self.controller.integral = state.integral.copy()
        self.controller.q_filt = state.q_filt.copy()
        self.controller.holding = np.zeros(N_BELLOWS, dtype=bool) if state.holding is None else state.holding.copy()
        self._rng.bit_generator.state = copy.deepcopy(state.rng_state)
        self._q_star = state.q_star.copy()

    def clone(self, seed: int | None = None) -> "TwinPlant":
        """An independent plant in the same state, with a copy of this plant's (possibly modified) model."""
        other = TwinPlant(
            seed=self.seed if seed is None else seed, sample_period=self.sample_period, noise=self.noise,
            config=self.config, geometry=self.geometry, controller=self._controller_params, model=self.model,
        )
        other.set_state(self.get_state())
        if seed is not None:
            other._rng = np.random.default_rng(seed)
        return other

    # ---- internals ------------------------------------------------------------------------------------
    def _check_q(self, q_star: ArrayLike) -> NDArray[np.float64]:
        q = as_array(q_star, "q_star", N_BELLOWS)
        if q.shape != (N_BELLOWS,):
            raise ValueError(f"q_star: expected shape (9,), got {q.shape}")
        return q

    def _cable_noise(self, n: int) -> NDArray[np.float64]:
        """(n, 9) noise of the differenced lengths: each potentiometer gets its own Gaussian noise,
        length k-(k-1) = pot_k - pot_{k-1} carries noise_k - noise_{k-1} [m]."""
        sigma = self.noise.length_noise
        if sigma <= 0:
            return np.zeros((n, N_BELLOWS))
        cable = self._rng.normal(0.0, sigma, (n, N_BELLOWS))
        cable[:, 3:] -= cable[:, :-3].copy()
        return cable

    @property
    def potentiometers(self) -> NDArray[np.float64]:
        """Noise-free cable readings base -> top of segment k along bellow line i, (9,) [m], k-major.

        The cable passes the same plate sites as the bellows, so its length is the running sum of the
        bellow tendon lengths plus the radial hops between two segments' bellow radii (exactly what
        the ``pot{k}_b{i}`` tendons of models/bha.xml measure; checked in tests/test_twin_plant.py).
        """
        lens = self.data.sensordata[self._len_slice].reshape(3, 3)
        return (np.cumsum(lens, axis=0) + np.cumsum(self._hops)[:, None]).reshape(N_BELLOWS)

    def _measure_lengths(self) -> NDArray[np.float64]:
        """Per-bellow lengths from the noisy potentiometers, differenced (9,) [m]."""
        pots = self.potentiometers
        if self.noise.length_noise > 0:
            pots = pots + self._rng.normal(0.0, self.noise.length_noise, N_BELLOWS)
        p = pots.reshape(3, 3)
        q = p.copy()
        q[1:] -= p[:-1] + self._hops[1:, None]
        return q.reshape(N_BELLOWS)

    def _run(self, ticks: int) -> None:
        m, d, ctrl, nstep = self.model, self.data, self.controller, self._nstep
        q_star, sl, sd, ctrl_arr = self._q_star, self._len_slice, d.sensordata, d.ctrl
        noise = self._cable_noise(ticks)
        for k in range(ticks):
            # = potentiometer readings with noise, differenced (the constant hops cancel)
            ctrl_arr[:] = ctrl.update(q_star, sd[sl] + noise[k])
            mujoco.mj_step(m, d, nstep=nstep)
        self._check_stable()

    def _check_stable(self) -> None:
        d = self.data
        if d.warning.number.any():
            bad = [mujoco.mjtWarning(i).name for i in range(int(mujoco.mjtWarning.mjNWARNING)) if d.warning[i].number > 0]
            raise TwinInstabilityError(f"MuJoCo simulation unstable at t={d.time:.3f} s: warnings {bad}")
        if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
            raise TwinInstabilityError(f"MuJoCo simulation unstable at t={d.time:.3f} s: NaN/inf in the state")

    def _observe(self) -> Observation:
        q = self._measure_lengths()
        x = self.effector
        if self.noise.marker_noise > 0:
            x = x + self._rng.normal(0.0, self.noise.marker_noise, 3)
        return Observation(
            q=q,
            x=x,
            t=self.time,
            saturated=bool(self.controller.saturated.any()),
            extra={
                "q_true": self.true_lengths,
                "x_true": self.effector,
                "pressure": self.pressures,
                "pressure_cmd": self.pressure_commands,
                "q_star": self._q_star.copy(),
                "saturated_bellows": self.controller.saturated.copy(),
            },
        )
