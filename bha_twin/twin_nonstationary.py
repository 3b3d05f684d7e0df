"""The nonstationary changes of Sec. V-B/V-C and II-C realised on the MuJoCo twin, through its physics.

:class:`NonstationaryTwin` wraps a :class:`bha.twin.twin.TwinPlant` (it satisfies the same
``bha.learning.plant.Plant`` protocol) and adds ``set_condition(condition)`` like the CC plant's. Nothing
clips the twin's outputs; every change acts on the model or on the sensors:

Shrinking ranges (Sec. V-B, ``condition.range_scale``)
    The twin's length range of a bellow is set by its pressure limit against the elastic structure and
    the soft end stops (tendon spring with a dead band ``[stop_min, stop_max]``, model_builder). A
    narrowed bellow gets its dead band narrowed at run time (``model.tendon_lengthspring``): the
    compression stop moves up (the folds "set" and do not close any more) and the extension stop
    moves down. Because the stops are soft, a stop shift moves the reachable min/max by less than the
    shift (measured: ~0.73 at the min, ~0.91 at the max of seg3_b2); the shifts that narrow the range
    by ``calib_fraction`` (30 %, [paper] V-B) about its centre are *calibrated* on the twin itself
    (Table I protocol of the bellow's segment, secant iteration, cached per model variant), and are
    scaled linearly in (1 - range_scale) for intermediate progress.

Sensor drift (Sec. V-C, ``condition.drift_gain/drift_offset``)
    The potentiometer readings drift: reading = d^-1(true length). The length controller servos the
    *measured* length to the command q*, so at equilibrium true = d(q*) -- the twin's c'(q*) =
    d^-1(c(d(q*))), exactly the paper's CC construction, but now with the physics' c. Implementation:
    the inner twin is commanded d(q*) and its readings are mapped through d^-1 (the closed loop is the
    same up to a loop-gain factor 1/(1 + beta s) of ~5 %, and the controller dead band scales by the
    same factor).

Growth (Sec. V-C, ``condition.gamma``)
    gamma is quantised to ``GrowthParams.step`` (default 0.005, i.e. 100 steps from 0.5 to 1); at each
    step a scaled model ``compiled_model(ModelConfig(scale=s0*gamma))`` is built (all lengths x gamma,
    masses x gamma^3, stiffnesses such that pressures are scale-invariant, model_builder) and the state is
    carried over: hinge angles and chamber pressures unchanged, slide-joint positions/velocities (and
    the solver warm start) x (gamma_new/gamma_old), the controller's integrator (pressure) unchanged and
    its filtered lengths x ratio, the noise generator continued. A 0.5 % jump is far below what the
    length controller corrects in one sample; the MuJoCo warning counters are checked after every
    step (TwinInstabilityError otherwise), see tests/test_nonstationary_twin.py.

Viscoelastic drift (Sec. II-C, Table I "after"; :class:`CreepParams`, off by default)
    Every bellow accumulates its use, the exposure E_i = integral of p_i / p_max_i dt [s]. The polyamide
    takes a permanent set s_i = A_i (1 - exp(-E_i / tau_E)) with seeded per-bellow amplitudes A_i: the
    extension stop moves out by s_i and the rest length by ``rest_share`` s_i (the spring
    lengths of the bellow's walls). Table I measured on the inner twin then moves by 2.5-7 mm in several
    entries after a 90 000-sample run (``bha.experiments.nonstationary.table1_drift``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from bha.twin.geometry import BELLOWS_PER_SEGMENT, N_BELLOWS, BHAGeometry
from bha.twin.potentiometers import BELLOW_NAMES
from bha.twin.nonstationary import IDENTITY, PlantCondition
from bha.twin.twin import NoiseParams, TwinPlant, TwinState
from bha.twin.twin_params import ModelConfig
from bha.learning.plant import Observation

_INTEGRATION = mujoco.mjtState.mjSTATE_INTEGRATION


@dataclass(frozen=True)
class ShrinkParams:
    """How a narrowed range is realised by the end stops."""

    # Narrowing (of the full range, about its centre) at which the stop shifts are calibrated [1];
    # 30 % as in [paper] V-B. Smaller narrowings use the calibrated shifts x (1 - scale) / fraction.
    calib_fraction: float = 0.30
    # Secant steps of the calibration (each one Table I measurement of one segment) [1].
    iterations: int = 3
    # Hold time of the calibration's Table I protocol [s], [paper] II-C (20 s).
    hold_s: float = 20.0

    def __post_init__(self) -> None:
        if not 0.0 < self.calib_fraction < 1.0:
            raise ValueError(f"calib_fraction: need 0 < fraction < 1, got {self.calib_fraction}")
        if self.iterations < 1:
            raise ValueError(f"iterations: need >= 1, got {self.iterations}")
        if not (np.isfinite(self.hold_s) and self.hold_s > 0):
            raise ValueError(f"hold_s: need > 0 s, got {self.hold_s}")


@dataclass(frozen=True)
class GrowthParams:
    """Growth by rebuilding a scaled model at discrete gamma steps."""

    # Quantisation of gamma [1]: 0.005 -> 100 rebuilds from 0.5 to 1 (a rebuild costs ~5 ms).
    step: float = 0.005

    def __post_init__(self) -> None:
        if not (np.isfinite(self.step) and 0 < self.step <= 0.1):
            raise ValueError(f"step: need 0 < step <= 0.1, got {self.step}")

    def quantise(self, gamma: float) -> float:
        return round(round(gamma / self.step) * self.step, 10)


@dataclass(frozen=True)
class CreepParams:
    """Use-driven viscoelastic drift of the bellows (Table I "after", [paper] II-C). Off by default."""

    enabled: bool = False
    # Seed of the per-bellow amplitudes A_i.
    seed: int = 0
    # A_i ~ U(set_min, set_max) [m]: the saturated permanent set of a bellow. [assume] chosen so that the
    # Table I entries move by 2.5-7 mm after a 5-hour (90 000-sample) run like [paper] Table I.
    set_min: float = 0.003
    set_max: float = 0.011
    # Exposure constant tau_E [s at full pressure] of the set's saturation. [assume] below the exposure
    # of a bellow during a 90 000-sample goal-babbling run (measured 5000-8700 s, seed 0), so the set
    # is 70-90 % saturated after 5 hours (the polyamide's memory of its recent form, [paper] II-C).
    exposure_tau: float = 4000.0
    # Share of the set that lengthens the rest length (the rest moves the 0-bar rows) [1]. [assume]
    rest_share: float = 0.3
    # Exposure multiplier (accelerated ageing, for short measurements: 90 000 / samples) [1].
    time_scale: float = 1.0

    def __post_init__(self) -> None:
        if not (0 <= self.set_min <= self.set_max < 0.05):
            raise ValueError(f"set_min/set_max: need 0 <= set_min <= set_max < 0.05 m, got {self.set_min}, {self.set_max}")
        for name in ("exposure_tau", "time_scale"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name}: need a finite value > 0, got {v}")
        if not 0 <= self.rest_share <= 1:
            raise ValueError(f"rest_share: need 0 <= share <= 1, got {self.rest_share}")

    def amplitudes(self) -> NDArray[np.float64]:
        """(9,) A_i [m], seeded."""
        return np.random.default_rng(self.seed).uniform(self.set_min, self.set_max, N_BELLOWS)

    def set_of(self, exposure: NDArray[np.float64]) -> NDArray[np.float64]:
        """(9,) permanent set [m] for exposures (9,) [s]."""
        if not self.enabled:
            return np.zeros(N_BELLOWS)
        return self.amplitudes() * (1.0 - np.exp(-np.asarray(exposure) / self.exposure_tau))


@dataclass(frozen=True)
class NonstationaryTwinState:
    """Snapshot of a NonstationaryTwin (the condition is the experiment's)."""

    twin: TwinState
    scale: float  # gamma of the inner model [1]
    exposure: NDArray[np.float64]  # (9,) creep exposure [s]


# (config, geometry, bellow, fraction, hold_s, iterations) -> (lo shift, hi shift) at config.scale [m]
_SHRINK_CACHE: dict[tuple, tuple[float, float]] = {}


def _segment_lengths(config: ModelConfig, geometry: BHAGeometry, segment: int, lengthspring: NDArray | None, hold_s: float) -> NDArray:
    """(8, 3) Table I lengths of one segment of a noise-free twin with the given stop dead bands."""
    from bha.twin.twin_ranges import measure_segment  # local: twin_ranges imports twin (cheap) but keep the graph thin

    plant = TwinPlant(seed=0, noise=NoiseParams(0.0, 0.0), config=config, geometry=geometry)
    if lengthspring is not None:
        plant.model.tendon_lengthspring[:] = lengthspring
    _, lengths = measure_segment(plant, segment, hold_s=hold_s)
    return lengths


def calibrate_shrink(config: ModelConfig, geometry: BHAGeometry, bellow: int, params: ShrinkParams = ShrinkParams()) -> tuple[float, float]:
    """Stop shifts (up at the min, down at the max) [m] that narrow ``bellow``'s range by ``calib_fraction``.

    The range is the bellow's min..max over its segment's eight Table I combinations; the target is
    min' = c - (1 - f)(c - min), max' = c + (1 - f)(max - c) with c the centre. Cached per variant.
    """
    if not 0 <= bellow < N_BELLOWS:
        raise ValueError(f"bellow: need 0..8, got {bellow}")
    key = (config, geometry, bellow, params)
    if key in _SHRINK_CACHE:
        return _SHRINK_CACHE[key]
    seg, i = divmod(bellow, BELLOWS_PER_SEGMENT)
    base_model = TwinPlant(seed=0, noise=NoiseParams(0.0, 0.0), config=config, geometry=geometry).model
    tid = base_model.tendon(f"{BELLOW_NAMES[bellow]}_wall").id  # the chamber's wall line carries its end stops
    base_ls = base_model.tendon_lengthspring.copy()
    l0 = _segment_lengths(config, geometry, seg, None, params.hold_s)[:, i]
    lo, hi = float(l0.min()), float(l0.max())
    c = 0.5 * (lo + hi)
    want_lo, want_hi = params.calib_fraction * (c - lo), params.calib_fraction * (hi - c)  # needed moves [m]
    want = np.array([want_lo, want_hi])

    def narrowing(shift: NDArray) -> NDArray:
        ls = base_ls.copy()
        ls[tid, 0] += shift[0]
        ls[tid, 1] -= shift[1]
        l1 = _segment_lengths(config, geometry, seg, ls, params.hold_s)[:, i]
        got = np.array([l1.min() - lo, hi - l1.max()])
        if np.any(got <= 0):
            raise RuntimeError(f"calibrate_shrink: stop shifts {shift} did not narrow bellow {bellow} ({got})")
        return got

    # The response has a dead zone (a stop acts only once it is moved past where the fold sits), so the
    # first step is a secant through the origin and the later ones use the last two measurements.
    s0 = np.array([want_lo / 0.75, want_hi / 0.9])  # first guess from the measured stop sensitivities
    g0 = narrowing(s0)
    s1 = s0 * want / g0
    for _ in range(params.iterations - 1):
        g1 = narrowing(s1)
        slope = np.where(np.abs(g1 - g0) > 1e-9, (g1 - g0) / np.where(s1 != s0, s1 - s0, 1.0), g1 / s1)
        s0, g0, s1 = s1, g1, np.maximum(s1 + (want - g1) / slope, 0.5 * s1)
    result = (float(s1[0]), float(s1[1]))
    _SHRINK_CACHE[key] = result
    return result


class NonstationaryTwin:
    """A TwinPlant whose condition (Sec. V-B, V-C) and viscoelastic ageing (II-C) act through its physics.

    Args:
        plant: the twin to wrap (its seed, noise, config, geometry and controller are reused when a
            scaled model is built for growth). Default: ``TwinPlant(seed)``.
        seed: seed of the default plant (ignored when ``plant`` is given).
        shrink, growth, creep: how the changes are realised (see the module docstring).
    """

    def __init__(
        self,
        plant: TwinPlant | None = None,
        seed: int = 0,
        shrink: ShrinkParams = ShrinkParams(),
        growth: GrowthParams = GrowthParams(),
        creep: CreepParams = CreepParams(),
    ) -> None:
        if plant is not None and not isinstance(plant, TwinPlant):
            raise ValueError(f"plant: need a TwinPlant, got {type(plant).__name__}")
        self.plant = plant if plant is not None else TwinPlant(seed=seed)
        self.shrink, self.growth, self.creep = shrink, growth, creep
        p = self.plant
        self.base_config: ModelConfig = p.config
        self.geometry: BHAGeometry = p.geometry
        self._ctrl_params = replace(p.controller.params, stroke=p.controller.params.stroke / p.config.scale)
        self.sample_period = p.sample_period
        self.scale = 1.0  # gamma of the inner model relative to base_config.scale
        self.exposure = np.zeros(N_BELLOWS)
        self._creep_amp = creep.amplitudes()
        self._shifts: dict[int, tuple[float, float]] = {}
        self._remember_base()
        self.condition: PlantCondition = IDENTITY
        self._key: tuple | None = None
        self.set_condition(IDENTITY)

    # ---- the model fields this wrapper owns ------------------------------------------------------------
    def _remember_base(self) -> None:
        m = self.plant.model
        self._base_ls = m.tendon_lengthspring.copy()
        self._tid = np.array([m.tendon(f"{n}_wall").id for n in BELLOW_NAMES])  # the end stops
        # the walls of each bellow, link by link: their spring lengths carry its rest length (model_builder)
        n = self.plant.config.n_discs
        self._walls = np.array([[m.tendon(f"{b}_wall{j + 1}").id for j in range(n)] for b in BELLOW_NAMES])  # (9, n)

    def _apply_fields(self) -> None:
        """Write stop dead bands and the walls' rest lengths from the condition and the creep state."""
        m, g, cond = self.plant.model, self.base_config.scale * self.scale, self.condition
        ls = self._base_ls.copy()
        for b, (dlo, dhi) in self._shifts.items():
            k = (1.0 - cond.range_scale[b]) / self.shrink.calib_fraction
            ls[self._tid[b], 0] += g / self.base_config.scale * k * dlo
            ls[self._tid[b], 1] -= g / self.base_config.scale * k * dhi
        if self.creep.enabled:
            set_ = g * self._creep_amp * (1.0 - np.exp(-self.exposure / self.creep.exposure_tau))
            ls[self._tid, 1] += set_
            # a share of the set lengthens the rest length, spread evenly over the bellow's links
            ls[self._walls] += (self.creep.rest_share * set_ / self._walls.shape[1])[:, None, None]
        if np.any(ls[self._tid, 0] >= ls[self._tid, 1]):
            raise ValueError("condition: the narrowed end stops cross (range_scale too small)")
        m.tendon_lengthspring[:] = ls

    @property
    def permanent_set(self) -> NDArray[np.float64]:
        """(9,) current viscoelastic set of each bellow [m] (zeros with creep off)."""
        return self.base_config.scale * self.scale * self.creep.set_of(self.exposure)

    # ---- condition ---------------------------------------------------------------------------------------
    def set_condition(self, condition: PlantCondition) -> None:
        """Apply a condition: end stops (narrowing), sensor map (drift), scaled model (growth)."""
        if not isinstance(condition, PlantCondition):
            raise ValueError(f"condition: need a PlantCondition, got {type(condition).__name__}")
        if condition.key() == self._key:
            return
        for b in np.flatnonzero(condition.range_scale < 1.0):
            if int(b) not in self._shifts:
                self._shifts[int(b)] = calibrate_shrink(self.base_config, self.geometry, int(b), self.shrink)
        self.condition = condition
        self._key = condition.key()
        gq = self.growth.quantise(condition.gamma)
        if gq != self.scale:
            self._rebuild(gq)
        self._apply_fields()

    def _rebuild(self, scale: float) -> None:
        """Swap in the model scaled by ``scale`` and carry the state over (see the module docstring)."""
        old = self.plant
        ratio = scale / self.scale
        new = TwinPlant(
            seed=old.seed, sample_period=old.sample_period, noise=old.noise,
            config=replace(self.base_config, scale=self.base_config.scale * scale), geometry=self.geometry,
            controller=self._ctrl_params,
        )
        mo, do, mn, dn = old.model, old.data, new.model, new.data
        if mo.nq != mn.nq or mo.nv != mn.nv or mo.nplastic != mn.nplastic:
            raise RuntimeError("growth: the scaled model has a different structure")
        slide = mn.jnt_type == mujoco.mjtJoint.mjJNT_SLIDE
        qadr, dadr = mn.jnt_qposadr[slide], mn.jnt_dofadr[slide]
        dn.qpos[:] = do.qpos
        dn.qpos[qadr] *= ratio
        dn.qvel[:] = do.qvel
        dn.qvel[dadr] *= ratio
        dn.qacc_warmstart[:] = do.qacc_warmstart
        dn.qacc_warmstart[dadr] *= ratio
        dn.plastic[:] = do.plastic * ratio  # the folds' spring references are lengths
        dn.ctrl[:] = do.ctrl
        dn.time = do.time
        mujoco.mj_forward(mn, dn)
        st = old.get_state()
        phys = np.empty(mujoco.mj_stateSize(mn, _INTEGRATION))
        mujoco.mj_getState(mn, dn, phys, _INTEGRATION)
        volume = new.pneumatics.volume(dn.sensordata[new._len_slice] + new._line_zero)
        new.set_state(replace(
            st, physics=phys, q_filt=st.q_filt * ratio, last_e=st.last_e * ratio, chamber_volume=volume,
            q_star=st.q_star * ratio, sensordata=dn.sensordata.copy(),
        ))
        self.plant = new
        self.scale = scale
        self._remember_base()

    # ---- Plant protocol ----------------------------------------------------------------------------------
    @property
    def q_home(self) -> NDArray[np.float64]:
        """Home posture as the (drifted) sensors read it (9,) [m]."""
        return self.condition.drift(self.plant.q_home)

    @property
    def model(self) -> mujoco.MjModel:
        return self.plant.model

    @property
    def data(self) -> mujoco.MjData:
        return self.plant.data

    @property
    def time(self) -> float:
        return self.plant.time

    def _use(self, obs: Observation, seconds: float) -> None:
        if not self.creep.enabled or seconds <= 0:
            return
        frac = np.asarray(obs.extra["pressure"]) / self.geometry.pressure_max_per_bellow
        self.exposure += np.clip(frac, 0.0, 1.0) * seconds * self.creep.time_scale
        self._apply_fields()

    def _map(self, obs: Observation, q_star: NDArray[np.float64] | None) -> Observation:
        cond = self.condition
        extra: dict[str, Any] = dict(obs.extra)
        extra["q_cmd_true"] = obs.extra.get("q_star")
        if q_star is not None:
            extra["q_star"] = q_star
        return Observation(q=cond.drift(obs.q), x=obs.x, t=obs.t, saturated=obs.saturated, extra=extra)

    def _cmd(self, q_star: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        q = np.asarray(q_star, dtype=np.float64)
        if q.shape != (N_BELLOWS,) or not np.all(np.isfinite(q)):
            raise ValueError(f"q_star: expected a finite (9,) posture, got shape {q.shape}")
        return q, self.condition.undrift(q)

    def reset(self) -> Observation:
        obs = self.plant.reset()
        return self._map(obs, None)

    def step(self, q_star: ArrayLike) -> Observation:
        q, cmd = self._cmd(q_star)
        obs = self.plant.step(cmd)
        self._use(obs, self.sample_period)
        return self._map(obs, q)

    def settle(self, q_star: ArrayLike, seconds: float = 20.0) -> Observation:
        q, cmd = self._cmd(q_star)
        obs = self.plant.settle(cmd, seconds=seconds)
        self._use(obs, float(seconds))
        return self._map(obs, q)

    @property
    def true_lengths(self) -> NDArray[np.float64]:
        return self.plant.true_lengths

    @property
    def measured_lengths(self) -> NDArray[np.float64]:
        """Noise-free drifted reading d^-1(true) (9,) [m]."""
        return self.condition.drift(self.plant.true_lengths)

    def get_state(self) -> NonstationaryTwinState:
        return NonstationaryTwinState(self.plant.get_state(), self.scale, self.exposure.copy())

    def set_state(self, state: NonstationaryTwinState) -> None:
        if state.scale != self.scale:
            self._rebuild(state.scale)
        self.plant.set_state(state.twin)
        self.exposure = np.array(state.exposure, dtype=np.float64)
        self._apply_fields()


__all__ = [
    "CreepParams",
    "GrowthParams",
    "NonstationaryTwin",
    "NonstationaryTwinState",
    "ShrinkParams",
    "calibrate_shrink",
]

