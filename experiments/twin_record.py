"""``bha twin record``: a log (bha.twin.twin_log) of a twin, optionally with altered parameters.

What the fit is tested on, and what a good log looks like. The twin starts vented and relaxed (as a log
must) and is driven for ``seconds`` at the valves' 25 Hz tick, one log row per tick, by one of:

* ``steps``: random valve set-points, each bellow uniform over its pressure range (II-C), held for a
  random 1-4 s (settling and the valves' speed);
* ``sweeps``: every bellow's set-point a slow triangle over its range (period ``sweep_s``), phases
  spread over the nine, so each is swept up and down (the folds' hysteresis both ways);
* ``babble``: the learner's own online goal babbling (bha.learning) through the twin's length
  controller at 5 Hz; ``length_setpoint`` is then logged too.

Readings carry the twin's sensor noise (bha.twin.twin.NoiseParams); the palm drops out (NaN rows) with
probability ``dropout`` per row.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bha.learning.plant import Observation
from bha.twin.twin import NoiseParams, TwinPlant
from bha.twin.twin_log import TwinLog
from bha.twin.twin_params import ModelConfig

EXCITATIONS = ("steps", "sweeps", "babble")
TICK_S = 0.04  # one valve / controller tick of the twin (25 Hz, bha.twin.length_controller)


@dataclass(frozen=True)
class RecordConfig:
    seconds: float = 60.0  # log length [s]
    seed: int = 0  # excitation, sensor noise and dropouts
    excitation: str = "steps"
    settings: tuple[tuple[str, Any], ...] = ()  # (ModelConfig path, value): what --set twin.NAME=V gives
    sweep_s: float = 20.0  # period of a sweep [s]
    dropout: float = 0.02  # probability that a palm row is missing
    chamber_pressure: bool = False  # log the chambers' pressures too (a robot with pressure sensors)
    noise: bool = True  # the twin's sensor noise (off: the replay of a log is exact, tests/test_twin_log.py)

    def __post_init__(self) -> None:
        if self.excitation not in EXCITATIONS:
            raise ValueError(f"excitation: {self.excitation!r}; choose one of {', '.join(EXCITATIONS)}")
        if not (np.isfinite(self.seconds) and self.seconds >= 2 * TICK_S):
            raise ValueError(f"seconds: need a log of at least {2 * TICK_S} s, got {self.seconds}")
        if not 0.0 <= self.dropout < 1.0:
            raise ValueError(f"dropout: need a probability in [0, 1), got {self.dropout}")

    def model(self) -> ModelConfig:
        return ModelConfig().with_settings(self.settings)


class _Rows:
    """The rows of a log as the twin produces them (row 0: the relaxed start)."""

    def __init__(self) -> None:
        self.t: list[float] = []
        self.q: list[NDArray[np.float64]] = []
        self.x: list[NDArray[np.float64]] = []
        self.p: list[NDArray[np.float64]] = []
        self.u: list[NDArray[np.float64]] = []  # u[i]: the command held from row i to row i + 1
        self.q_star: list[NDArray[np.float64]] = []

    def add(self, obs: Observation, q_star: NDArray[np.float64] | None = None) -> None:
        self.t.append(obs.t)
        self.q.append(obs.q)
        self.x.append(obs.x)
        self.p.append(obs.extra["pressure"])
        self.q_star.append(obs.extra["q_star"] if q_star is None else q_star)

    def __len__(self) -> int:
        return len(self.t)


class _LoggedPlant:
    """A 5 Hz plant for the learner over a twin ticking at 25 Hz, logging every tick (babble)."""

    def __init__(self, twin: TwinPlant, rows: _Rows, n: int) -> None:
        self.twin, self.rows, self.n = twin, rows, n
        self.sample_period = 0.2
        self.q_home = twin.q_home
        # The valve command a tick applied is what update() returned; controller.setpoint() recomputes it
        # from the already-integrated state (a different number for a moving bellow), so keep the returned one.
        update = twin.controller.update
        self.u = np.zeros(9)

        def logged(q_star, q_meas, state=None):  # noqa: ANN001, ANN202 - LengthController.update's own signature
            self.u = update(q_star, q_meas, state).copy()
            return self.u

        twin.controller.update = logged  # type: ignore[method-assign]

    def reset(self) -> Observation:
        obs = self.twin.relax()  # a log starts vented and at rest (bha.twin.twin_log)
        if not len(self.rows):
            self.rows.add(obs)
        return obs

    def _ticks(self, q_star: ArrayLike, ticks: int) -> Observation:
        obs = None
        for _ in range(ticks):
            obs = self.twin.step(q_star)
            if len(self.rows) < self.n:
                self.rows.u.append(self.u)
                self.rows.add(obs)
        assert obs is not None
        return obs

    def step(self, q_star: ArrayLike) -> Observation:
        return self._ticks(q_star, int(round(self.sample_period / TICK_S)))

    def settle(self, q_star: ArrayLike, seconds: float = 20.0) -> Observation:
        return self._ticks(q_star, max(1, int(round(seconds / TICK_S))))


def _open_loop(twin: TwinPlant, rows: _Rows, setpoints: NDArray[np.float64]) -> None:
    rows.add(twin.relax())
    for u in setpoints[:-1]:
        rows.u.append(u)
        rows.add(twin.hold_pressure(u, seconds=TICK_S))


def excitation(config: RecordConfig, n: int, pmax: NDArray[np.float64], rng: np.random.Generator) -> NDArray[np.float64]:
    """(n, 9) valve set-points [bar] of the open-loop excitations."""
    if config.excitation == "steps":
        out = np.empty((n, pmax.size))
        i = 0
        while i < n:
            hold = int(round(rng.uniform(1.0, 4.0) / TICK_S))
            out[i : i + hold] = rng.uniform(0.0, 1.0, pmax.size) * pmax
            i += hold
        return out
    t = np.arange(n)[:, None] * TICK_S / config.sweep_s + np.arange(pmax.size)[None, :] / pmax.size + rng.uniform()
    return pmax * (1.0 - np.abs(2.0 * (t % 1.0) - 1.0))  # a triangle 0 -> pmax -> 0 per period


def record(config: RecordConfig) -> TwinLog:
    """The log of a twin (``config.settings`` applied) driven by ``config.excitation``."""
    n = int(round(config.seconds / TICK_S)) + 1
    rng = np.random.default_rng([config.seed, 1])  # the excitation's own stream; the twin's noise uses seed
    twin = TwinPlant(seed=config.seed, sample_period=TICK_S, config=config.model(), noise=NoiseParams() if config.noise else NoiseParams(0.0, 0.0))
    rows = _Rows()
    if config.excitation == "babble":
        from bha.learning.goal_babbling import GoalBabbler
        from bha.learning.targets import load_targets
        from bha.learning.workspace import psi

        plant = _LoggedPlant(twin, rows, n)
        babbler = GoalBabbler(plant, psi(load_targets().targets), seed=config.seed)  # type: ignore[arg-type]
        while len(rows) < n:
            babbler.step()
    else:
        u = excitation(config, n, twin.geometry.pressure_max_per_bellow, rng)
        _open_loop(twin, rows, u)
    rows.u.append(rows.u[-1])  # the last row's command is never used (nothing follows it)
    palm = np.array(rows.x[:n])
    palm[rng.uniform(size=n) < config.dropout] = np.nan
    palm[0] = rows.x[0]  # keep the start visible: a dropout there would only hide the common state
    return TwinLog(
        t=np.arange(n) * TICK_S, sample_period=TICK_S, pressure_setpoint=np.array(rows.u[:n]), lengths=np.array(rows.q[:n]),
        palm=palm, chamber_pressure=np.array(rows.p[:n]) if config.chamber_pressure else None,
        length_setpoint=np.array(rows.q_star[:n]) if config.excitation == "babble" else None,
    )
