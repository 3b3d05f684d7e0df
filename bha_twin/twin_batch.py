"""TwinBatch: N independent MuJoCo twins stepped together, each bit-identical to a single TwinPlant.

One MjModel, one MjData per twin (a persistent ``mujoco.batch.Batch``), and per controller tick one call
that advances the physics of all N twins on a persistent thread pool with the GIL released. The
potentiometers, the 25 Hz length controller (bha.twin.length_controller) and the chambers
(bha.twin.pneumatics) run once per tick on (N, 9) arrays: the same tick code as TwinPlant's
(twin._Ticks), so the Python cost per tick is shared by the N twins.

Why ``mujoco.batch`` and not ``mujoco.rollout``: rollout is computationally stateless (the installed
docs, python.rst "rollout": "For simulations that persist between calls, see batch"). It takes the
mjSTATE_FULLPHYSICS state and a warm start in, but gives back neither the final warm start nor any
other state, so a tick after one in which an end stop (a tendon limit) engaged would start its solver
from another guess than TwinPlant's ``mj_step`` does. A persistent Batch keeps each twin's whole
mjSTATE_INTEGRATION row (warm start included) between calls, and the installed docs promise results
bit-identical to a loop over one MjData per simulation at any thread count.

Variants: ``set_plants({k: plant})`` runs twin k on another TwinPlant's parameters (its own MjModel and
tick constants, bha.twin.twin_variants), still bit-identical to that single plant; BHAReach-v0's vector
env uses it for domain randomisation.

Backends: ``backend="mujoco"`` (default) steps the Batch on CPU threads, bit-identical to TwinPlant;
``backend="warp"`` (or ``"warp:cpu"``, ``"warp:cuda:0"``) steps the same physics with MuJoCo Warp
(bha.twin.warp_physics; the ``warp`` extra), float32, so within a tolerance of the default instead.

Seeds: twin k draws its sensor noise from ``np.random.default_rng(seeds[k])``, by default
``seeds = [seed, seed + 1, ..., seed + n - 1]``: twin k is ``TwinPlant(seed=seeds[k])`` to the bit.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import mujoco
import numpy as np
from mujoco import batch as mj_batch
from numpy.typing import ArrayLike, NDArray

from bha.twin._checks import as_array
from bha.twin.geometry import N_BELLOWS, BHAGeometry
from bha.twin.length_controller import ControllerParams, ControllerState
from bha.twin.pneumatics import ChamberState
from bha.twin.twin import NoiseParams, TwinInstabilityError, TwinPlant, _Ticks
from bha.twin.twin_params import ModelConfig
from bha.twin.twin_variants import StackedPlant, check_member


@dataclass(frozen=True)
class BatchObservation:
    """What N plants measured after a step; row k is twin k's :class:`bha.learning.plant.Observation`."""

    q: NDArray[np.float64]  # (N, 9) measured lengths [m]
    x: NDArray[np.float64]  # (N, 3) measured palm positions [m]
    t: NDArray[np.float64]  # (N,) plant times [s]
    saturated: NDArray[np.bool_]  # (N,) some bellow pinned at a pressure limit
    q_true: NDArray[np.float64]  # (N, 9) noise-free lengths [m]
    x_true: NDArray[np.float64] | None = None  # (N, 3) noise-free palm positions [m] (twin only)
    pressure: NDArray[np.float64] | None = None  # (N, 9) chamber gauge pressures [bar] (twin only)


def seeds_of(n: int, seed: int = 0, seeds: ArrayLike | None = None) -> list[int]:
    """The per-plant seeds of a batch: ``seeds`` (n integers) if given, else seed, seed + 1, ..."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n: need an integer >= 1, got {n!r}")
    if seeds is None:
        return [int(seed) + k for k in range(int(n))]
    out = [int(s) for s in np.asarray(seeds).reshape(-1)]
    if len(out) != n or any(s < 0 for s in out):
        raise ValueError(f"seeds: need {n} non-negative integers, got {len(out)}")
    return out


def batch_ids(ids: ArrayLike | None, n: int) -> NDArray[np.intp]:
    """Sorted unique plant indices of a batch of n (None: all)."""
    if ids is None:
        return np.arange(n)
    out = np.unique(np.asarray(ids, dtype=np.intp).reshape(-1))
    if out.size and (out[0] < 0 or out[-1] >= n):
        raise ValueError(f"ids: need plant indices in 0..{n - 1}, got {out.tolist()}")
    return out


def batch_array(value: ArrayLike, name: str, n: int) -> NDArray[np.float64]:
    """An (n, 9) finite command array, or a ValueError naming ``name``."""
    if (type(value) is np.ndarray and value.dtype == np.float64 and value.shape == (n, N_BELLOWS)
            and math.isfinite(np.add.reduce(value, axis=None))):
        return value  # a loop's float64 commands: all finite iff their sum is (else the full check names the entry)
    a = as_array(value, name, N_BELLOWS)
    if a.shape != (n, N_BELLOWS):
        raise ValueError(f"{name}: expected shape ({n}, 9), got {a.shape}")
    return a


class TwinBatch:
    """N MuJoCo twins of the BHA; twin k behaves as ``TwinPlant(seed=seeds[k], ...)`` to the bit.

    Args:
        n: number of twins (>= 1).
        seed: twin k's seed is ``seed + k`` unless ``seeds`` is given.
        seeds: (n,) explicit per-twin seeds.
        threads: threads of the physics (default: the cores this process may use); results do not
            depend on it.
        backend: "mujoco" (CPU, bit-identical) or "warp" / "warp:DEVICE" (MuJoCo Warp on CUDA if present,
            else Warp's CPU device, or on DEVICE; one model for all twins: no ``set_plants``).
        sample_period, noise, config, geometry, controller, model: as :class:`TwinPlant`'s.
    """

    def __init__(
        self,
        n: int,
        seed: int = 0,
        seeds: ArrayLike | None = None,
        sample_period: float = 0.2,
        noise: NoiseParams = NoiseParams(),
        config: ModelConfig = ModelConfig(),
        geometry: BHAGeometry = BHAGeometry(),
        controller: ControllerParams = ControllerParams(),
        model: mujoco.MjModel | None = None,
        threads: int | None = None,
        backend: str = "mujoco",
    ) -> None:
        if not isinstance(backend, str) or backend.split(":", 1)[0] not in ("mujoco", "warp") or backend.startswith("mujoco:"):
            raise ValueError(f"backend: need 'mujoco', 'warp' or 'warp:DEVICE', got {backend!r}")
        self.seeds = seeds_of(n, seed, seeds)
        self.n = len(self.seeds)
        if threads is not None and (isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1):
            raise ValueError(f"threads: need an integer >= 1, got {threads!r}")
        # One TwinPlant holds the model and the tick code's parts (controller, chambers, sensors):
        # the batch reuses them, so nothing about a twin is defined twice.
        self.template = TwinPlant(seed=self.seeds[0], sample_period=sample_period, noise=noise, config=config,
                                  geometry=geometry, controller=controller, model=model, threads=1)
        p = self.template
        self.model, self.noise, self.geometry, self.sample_period = p.model, noise, geometry, p.sample_period
        self.controller, self.pneumatics, self.q_home = p.controller, p.pneumatics, p.q_home
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
        self.threads = int(threads) if threads is not None else cores
        self._batch = mj_batch.Batch(self.model, nsim=self.n, nthread=max(1, min(self.threads, self.n)), persistent=True)
        self._sd = self._batch.bind("sensordata")  # one substep behind the state after a step, as with mj_step
        self._ctrl = self._batch.bind("ctrl")
        self._time = self._batch.bind("time")
        self.backend, self._warp = backend, None
        if backend.startswith("warp"):
            from bha.twin.warp_physics import WarpPhysics  # lazily: mujoco_warp is an optional extra

            self._warp = WarpPhysics(self._batch, self.model, p._nstep, backend.partition(":")[2] or None)
            self._sd = self._warp.sensordata  # the tick code reads the device's sensors, copied each tick
        self._rngs = [np.random.default_rng(s) for s in self.seeds]
        zeros = np.zeros((self.n, N_BELLOWS))
        self._cstate = ControllerState(zeros.copy(), zeros.copy(), zeros.astype(bool), zeros.copy(), zeros.astype(bool))
        self._chambers = ChamberState(zeros.copy(), zeros.copy())
        self._q_star = np.broadcast_to(self.q_home, (self.n, N_BELLOWS)).copy()
        self.members: list[TwinPlant] = [p] * self.n  # the plant whose parameters twin k runs on
        self._ticking: TwinPlant | StackedPlant = p  # what the tick loop reads: the template while all share it
        self.reset()

    # ---- interface ----------------------------------------------------------------------------------
    def reseed(self, k: int, seed: int) -> None:
        """Restart twin k's sensor-noise generator from ``seed`` (its plant state untouched)."""
        self.seeds[k] = int(seed)
        self._rngs[k] = np.random.default_rng(seed)

    def set_plants(self, plants: dict[int, TwinPlant | None]) -> None:
        """Run twin k on ``plants[k]``'s parameters (a TwinPlant like the template but for its parameters;
        None: back to the template's). Its state is stale until it is reset: reset those twins next."""
        for k, plant in plants.items():
            k = int(self._ids([k])[0])
            if plant is not None:
                check_member(self.template, plant)
                if self._warp is not None:  # per-world model fields are not uploaded (one put_model)
                    raise ValueError("set_plants: twins on other parameters need backend='mujoco'")
            self.members[k] = self.template if plant is None else plant
        if all(m is self.template for m in self.members):
            self._batch.set_models(None)
            self._ticking = self.template
        else:
            self._batch.set_models([m.model for m in self.members])
            self._ticking = StackedPlant(self.members)

    def reset(self, ids: ArrayLike | None = None) -> BatchObservation:
        """Twins ``ids`` (default all) back to the ``home`` keyframe at time 0, as TwinPlant.reset; observe them.

        Returns the observations of the reset twins only (rows in the order of the sorted ``ids``): the
        others draw no noise, so each twin's sequence stays that of a single plant.
        """
        ids = self._ids(ids)
        p = self.template
        self._batch.reset(ids, keyframe=p._key)  # mj_resetDataKeyframe + mj_forward, per twin
        if self._warp is not None:
            self._warp.load(ids)
        sd, ctrl = self._sd[ids], self._ctrl[ids]
        for i, k in enumerate(ids):  # row by row: the single plant's shapes, so its numbers to the bit
            m = self.members[k]
            ch = m.pneumatics.state(ctrl[i], sd[i, p._len_slice] + m._line_zero)
            self._chambers.p_abs[k], self._chambers.volume[k] = ch.p_abs, ch.volume
            st = self.controller.initial_state(ctrl[i], m.pots.measured(sd[i]) + m._tick_noise(1, self._rngs[k])[0])
            for name in ("integral", "q_filt", "holding", "last_e", "last_push"):
                getattr(self._cstate, name)[k] = getattr(st, name)
            self._q_star[k] = self.q_home
        return self._observe(ids)

    def step(self, q_star: ArrayLike) -> BatchObservation:
        """Command postures q_star (N, 9) [m] and advance every twin one sample period; observe."""
        self._q_star = self._check(q_star, "q_star")
        self._advance(self.template._ticks, self._q_star, None)
        return self._observe(None)

    def settle(self, q_star: ArrayLike, seconds: float = 20.0) -> BatchObservation:
        """Command q_star (N, 9) and hold it for ``seconds`` (rounded to controller ticks); observe."""
        self._q_star = self._check(q_star, "q_star")
        self._advance(self.template._ticks_of(seconds), self._q_star, None)
        return self._observe(None)

    def hold_pressure(self, pressure: ArrayLike, seconds: float = 20.0) -> BatchObservation:
        """Open loop: hold set-points (N, 9) [bar] for ``seconds``, as TwinPlant.hold_pressure per twin."""
        p = self._check(pressure, "pressure")
        setpoint = np.clip(p, self.geometry.pressure_min, self.geometry.pressure_max_per_bellow)
        self._advance(self.template._ticks_of(seconds), None, setpoint)
        pressures, q_true = self.pneumatics.gauge(self._chambers), self.true_lengths
        for k, r in enumerate(self._rngs):  # the controller's bumpless restart draws one noise row, as the single plant
            st = self.controller.initial_state(pressures[k], q_true[k] + self.members[k]._tick_noise(1, r)[0])
            for name in ("integral", "q_filt", "holding", "last_e", "last_push"):
                getattr(self._cstate, name)[k] = getattr(st, name)
        self._q_star = q_true
        return self._observe(None)

    # ---- state ----------------------------------------------------------------------------------------
    @property
    def time(self) -> NDArray[np.float64]:
        """(N,) simulated times [s]."""
        return self._time.copy()

    @property
    def true_lengths(self) -> NDArray[np.float64]:
        """(N, 9) noise-free differenced potentiometer lengths [m]."""
        return self._ticking.pots.measured(self._sd)

    @property
    def effector(self) -> NDArray[np.float64]:
        """(N, 3) noise-free palm positions [m]."""
        a = self.template._palm_adr
        return self._sd[:, a : a + 3].copy()

    @property
    def pressures(self) -> NDArray[np.float64]:
        """(N, 9) chamber gauge pressures [bar]."""
        return self.pneumatics.gauge(self._chambers)

    @property
    def qpos(self) -> NDArray[np.float64]:
        """(N, nq) the twins' joint positions (for viewers that film a batch)."""
        return self._batch.bind("qpos").copy()

    def get_data(self, k: int) -> mujoco.MjData:
        """Twin k's whole MjData (a copy: to render it or pass it to any MuJoCo function)."""
        d = self._batch.get_data(int(k))
        if self._warp is not None:  # the host rows hold the state only: derive the rest from it
            mujoco.mj_forward(self.members[int(k)].model, d)
        return d

    # ---- internals ------------------------------------------------------------------------------------
    def _ids(self, ids: ArrayLike | None) -> NDArray[np.intp]:
        return batch_ids(ids, self.n)

    def _check(self, value: ArrayLike, name: str) -> NDArray[np.float64]:
        return batch_array(value, name, self.n)

    def _advance(self, ticks: int, q_star: NDArray[np.float64] | None, setpoint: NDArray[np.float64] | None) -> None:
        """``ticks`` ticks of every twin: one physics call per tick for all N."""
        b = self._batch
        if setpoint is None:  # each twin's noise from its own generator, in the single plant's shapes
            noise = np.stack([m._tick_noise(ticks, r) for m, r in zip(self.members, self._rngs)], axis=1)  # (ticks, N, 9)
        else:
            noise = np.zeros((0, N_BELLOWS))
        loop = _Ticks(self._ticking, lambda: self._sd, self._ctrl, self._physics, self._cstate, self._chambers)
        try:
            loop.run(ticks, q_star, noise, setpoint)
        finally:
            self._chambers = loop.chambers
        overflow = self._warp.store() if self._warp is not None else False  # the device state into b's rows
        bad = np.flatnonzero(b.warning[:, :, 1].any(axis=1) | overflow | ~np.isfinite(b.bind("qpos")).all(axis=1))
        if bad.size:
            raise TwinInstabilityError(f"twins {bad.tolist()}: MuJoCo simulation unstable (warnings or NaN/inf in the state)")

    def _physics(self) -> None:
        """One controller tick of physics for all N (a method: benchmarks/batch.py times it, as TwinPlant's)."""
        if self._warp is not None:
            self._warp.step()
        else:
            self._batch.step(nstep=self.template._nstep)

    def _observe(self, ids: NDArray[np.intp] | None) -> BatchObservation:
        """Read twins ``ids`` (default all), each drawing its observation noise as TwinPlant._observe does."""
        ids = np.arange(self.n) if ids is None else ids
        q_true, x_true = self.true_lengths[ids], self.effector[ids]
        q, x = q_true.copy(), x_true.copy()
        for i, k in enumerate(ids):
            r, m = self._rngs[k], self.members[k]
            q[i] = q_true[i] + m._tick_noise(1, r)[0]
            if m.noise.marker_noise > 0:
                x[i] = x_true[i] + r.normal(0.0, m.noise.marker_noise, 3)
        sat = self.controller.saturated(self._cstate).any(axis=1)[ids]
        return BatchObservation(q=q, x=x, t=self._time[ids].copy(), saturated=sat, q_true=q_true, x_true=x_true,
                                pressure=self.pressures[ids])
