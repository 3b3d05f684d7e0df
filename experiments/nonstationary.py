"""Nonstationary goal babbling, Figs. 10a, 10b and 11 (Sec. V-B, V-C), and the Table I drift (II-C).

One trial (:func:`nonstationary_trial`, hooks of bha.experiments.engine.runner): a fresh plant (CC or twin) gets
``plant.set_condition(ns.condition_at(t))`` every ``condition_every`` samples of a schedule ramping
from T_s = ``onset`` to T = ``samples``; goal babbling with Table II parameters runs on it with
learning on. At T_s the whole babbler (learner,
exploration, random streams and plant) is deep-copied and the copy continues with ``learning = False``
("learning is stopped at the onset of nonstationary behaviour", Sec. V-B): it keeps exploring with a
frozen g, so both branches see the same plant history and the same random numbers. Both branches are
evaluated on the K = 120 grid targets every ``eval_every`` samples (20 s hold each, Sec. IV-A).

Growth (Fig. 11): the targets grow with the robot, X*(t) = gamma(t) X* (the psi radius x gamma), for
the evaluation and for the exploration (its targets, psi_home and q_home are re-derived from the
current body whenever gamma changes); errors are normalised, (1/gamma) E^X (Sec. V-C).

Results folder per experiment and plant: config.json, grid.json, curves.npz (samples x trials x
{on, off} for mean/median/max and the per-target errors), metrics.json, <name>.png (mean, median, max
over the targets, on vs off) and report.md (the paper's claims, met/missed; bha.experiments.nonstationary_report).
Running them: bha.experiments.nonstationary_run; the Table I drift: bha.experiments.table1_drift.
"""

from __future__ import annotations

import copy
import time
from dataclasses import asdict, dataclass, field
from functools import partial
from pathlib import Path
from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

from bha.experiments.engine.runner import Trial, one_blas_thread
from bha.learning.evaluation import evaluate
from bha.learning.goal_babbling import BabblingConfig, GoalBabbler
from bha.learning.metrics import performance
from bha.learning.workspace import GridSpec, grid_layer, psi, target_grid
from bha.twin.nonstationary import Growth, Nonstationarity, Ramp, SensorDrift, ShrinkingRanges

EXPERIMENTS = ("fig10a", "fig10b", "fig11")
TITLES = {
    "fig10a": "Fig. 10a: shrinking ranges (seg 2 bellow 1, seg 3 bellow 2 narrowed by 30 %)",
    "fig10b": "Fig. 10b: sensor drift d(q) = (1 + beta diag(s)) q + beta o, s, o ~ N(0, 0.05^2)",
    "fig11": "Fig. 11: morphological growth from half to full size, errors (1/gamma) E^X",
}
PLANTS = ("cc", "twin")


@dataclass(frozen=True)
class NonstationaryConfig:
    """One nonstationary experiment on one plant (all trials share it)."""

    experiment: str = "fig10a"  # fig10a | fig10b | fig11
    plant: str = "cc"  # cc | twin
    samples: int = 90_000  # T [samples], [paper] V-B
    onset: int = 45_000  # T_s [samples], [paper] V-B; the change ramps linearly from T_s to T
    eval_every: int = 9_000  # evaluation interval [samples], [paper] IV-A
    trials: int = 3  # independent trials, [paper] V-B
    seed: int = 0  # master seed; trial seeds by bha.experiments.engine.parallel.trial_seeds
    seeds: int = 1  # master seeds seed, seed + 1, ..., each with ``trials`` trials (trial_seed_list); the summary pools them all
    condition_every: int = 1  # apply the condition every n samples (CC hull rebuild ~100 us)
    settle_s: float = 20.0  # evaluation hold [s], [paper] IV-A
    growth_step: float = 0.005  # gamma quantisation of the twin's scaled models [1]
    targets: str = ""  # targets file of X* (bha.learning.targets; "" = the packaged models/targets.json, named in config.json)
    drift_units: str = "cm"  # reading of eq. (11)'s q, o: "cm" (s a gain on the whole length, o in cm), "range" (fractions of each bellow's range) or "m" (bha.twin.nonstationary.SensorDrift)
    workers: int | None = None  # processes (None = all cores)
    twin_params: str = ""  # the twin's parameter file (bha-twin-params-v1, `--twin-params`; "" = the packaged one; hashed in config.json)
    babbling: BabblingConfig = field(default_factory=BabblingConfig)

    def __post_init__(self) -> None:
        if self.experiment not in EXPERIMENTS:
            raise ValueError(f"experiment: choose one of {', '.join(EXPERIMENTS)}, got {self.experiment!r}")
        if self.plant not in PLANTS:
            raise ValueError(f"plant: choose one of {', '.join(PLANTS)}, got {self.plant!r}")
        from bha.experiments.engine.limits import COUNT_MAX, EVALUATIONS_MAX, HOLD_MAX_S, RUNS_MAX, check_int, check_real

        for name in ("samples", "onset", "eval_every", "trials", "seeds", "condition_every"):
            check_int(name, getattr(self, name), 1, RUNS_MAX if name in ("trials", "seeds") else COUNT_MAX)
        if self.samples // self.eval_every > EVALUATIONS_MAX:
            raise ValueError(f"eval_every: {self.eval_every} gives more than {EVALUATIONS_MAX} evaluations of {self.samples} samples")
        check_real("settle_s", self.settle_s, 0.0, HOLD_MAX_S, unit="s")
        if not self.onset < self.samples:
            raise ValueError(f"onset: need onset < samples, got {self.onset} >= {self.samples}")
        if self.onset % self.eval_every:
            raise ValueError(f"eval_every: must divide onset ({self.onset}) so that T_s is evaluated, got {self.eval_every}")
        from bha.twin.nonstationary import DRIFT_UNITS

        if self.drift_units not in DRIFT_UNITS:
            raise ValueError(f"drift_units: choose one of {', '.join(DRIFT_UNITS)}, got {self.drift_units!r}")
        if self.twin_params and self.plant != "twin":
            raise ValueError("twin_params: a parameter file only with plant 'twin'")
        if not (np.isfinite(self.settle_s) and self.settle_s >= 0):
            raise ValueError(f"settle_s: need a finite value >= 0 s, got {self.settle_s}")

    def schedule(self, trial_seed: int) -> Nonstationarity:
        """The change of this experiment, ramping from ``onset`` to ``samples``."""
        ramp = Ramp(start=self.onset, end=self.samples)
        if self.experiment == "fig10a":
            return Nonstationarity(shrinking=ShrinkingRanges(ramp=ramp))
        if self.experiment == "fig10b":
            return Nonstationarity(drift=SensorDrift.from_seed(_drift_seed(trial_seed), ramp=ramp, units=self.drift_units))
        return Nonstationarity(growth=Growth(ramp=ramp))

    def trial_seed_list(self) -> list[int]:
        """The seeds of every trial: ``trials`` per master seed seed, ..., seed + seeds - 1 (the first ``trials``
        are those of a single-seed run)."""
        from bha.experiments.engine.parallel import trial_seeds

        return [s for m in range(self.seed, self.seed + self.seeds) for s in trial_seeds(m, self.trials)]

    @property
    def n_trials(self) -> int:
        """Trials over all master seeds."""
        return self.trials * self.seeds

    def eval_points(self) -> list[int]:
        pts = list(range(0, self.samples, self.eval_every))
        return pts + [self.samples]

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def paper(cls, experiment: str, plant: str = "cc", **overrides: Any) -> "NonstationaryConfig":
        """The paper's run: T = 90 000, T_s = 45 000, evaluations every 9000, 3 trials (Sec. V-B)."""
        return cls(experiment=experiment, plant=plant, **overrides)

    @classmethod
    def quick(cls, experiment: str, plant: str = "cc", **overrides: Any) -> "NonstationaryConfig":
        """A short run with the same structure (tests): 2000 samples, T_s = 1000, 1 trial."""
        return cls(**{**dict(experiment=experiment, plant=plant, samples=2000, onset=1000, eval_every=500, trials=1), **overrides})

    @classmethod
    def scaled(cls, experiment: str, plant: str, samples: int, **overrides: Any) -> "NonstationaryConfig":
        """The paper's schedule compressed to ``samples``: T_s = T/2, evaluations every T/10."""
        if samples < 20 or samples % 20:
            raise ValueError(f"samples: need a multiple of 20 (T_s = T/2, eval every T/10), got {samples}")
        return cls(**{**dict(experiment=experiment, plant=plant, samples=samples, onset=samples // 2, eval_every=samples // 10), **overrides})


def nonstationary_plant(config: NonstationaryConfig, seed: int):
    """A fresh plant with ``set_condition``: CCPlant or NonstationaryTwin(TwinPlant)."""
    if config.plant == "cc":
        from bha.twin.cc_plant import CCPlant

        return CCPlant(seed=seed)
    from bha.twin.plants import make_plant
    from bha.twin.twin_nonstationary import GrowthParams, NonstationaryTwin

    twin = make_plant("twin", seed=seed, **({"params": config.twin_params} if config.twin_params else {}))
    return NonstationaryTwin(twin, growth=GrowthParams(step=config.growth_step))


def default_grid(config: NonstationaryConfig) -> GridSpec:
    """The grid of the targets file (bha.experiments.babble.default_grid)."""
    from bha.experiments.babble import TrialConfig, default_grid as babble_grid

    return babble_grid(TrialConfig(targets=config.targets))


def learning_off_branch(babbler: GoalBabbler) -> GoalBabbler:
    """The learning-off comparison at T_s: an exact copy (learner, exploration, random streams, plant)
    that keeps exploring with g frozen (``learning = False``: no prototype insertion, no update)."""
    off = copy.deepcopy(babbler)
    off.learning = False
    return off


class NonstationaryTrial(Trial):
    """The runner's hooks of one trial: the condition schedule on every branch, growth of the targets
    and home (learner.retarget), both branches evaluated (errors x 1/gamma), the learning-off copy at T_s."""

    def __init__(self, config: NonstationaryConfig, index: int, seed: int, X: NDArray[np.float64], central: NDArray[np.bool_],
                 say: Callable[[str], None] | None) -> None:
        self.config, self.index, self.seed, self.X, self.central, self.say = config, index, seed, X, central, say
        self.ns = config.schedule(seed)
        self.samples, self.points, self.resume_s = config.samples, set(config.eval_points()), config.settle_s
        self.curves: dict[str, dict[str, list]] = {b: {k: [] for k in ("samples", "mean", "median", "max", "errors", "failure_corr")} for b in ("on", "off")}
        self.gammas: list[float] = []
        self.off_other_reading: dict[str, Any] | None = None  # fig10b on the CC plant: learning off at T under the other reading

    def learner(self) -> GoalBabbler:
        plant = nonstationary_plant(self.config, self.seed)
        cond0 = self.ns.condition_at(0)
        plant.set_condition(cond0)
        self.gamma0 = self.gamma_applied = cond0.gamma
        b = GoalBabbler(plant, psi(self.gamma0 * self.X), self.config.babbling, seed=self.seed)
        self.psi_home0, self.q_home0 = b.psi_home.copy(), b.q_home.copy()
        return b

    def condition(self, t: int, branches: dict[str, GoalBabbler]) -> None:
        if t % self.config.condition_every and t not in self.points:
            return
        cond = self.ns.condition_at(t)
        for b in branches.values():
            b.plant.set_condition(cond)
        if self.config.experiment == "fig11" and cond.gamma != self.gamma_applied:  # X*, home follow the body
            ratio = cond.gamma / self.gamma0
            for b in branches.values():
                ph = self.psi_home0.copy()
                ph[0] *= ratio
                b.retarget(psi(cond.gamma * self.X), ph, self.q_home0 * ratio)
            self.gamma_applied = cond.gamma

    def evaluate(self, t: int, branches: dict[str, GoalBabbler]) -> None:
        g = self.ns.condition_at(t).gamma
        self.gammas.append(g)
        for name, b in branches.items():
            r = evaluate(b.estimate, b.plant, g * self.X, seconds=self.config.settle_s)
            e = np.linalg.norm(r.x - r.x_star, axis=1) / g
            pf = performance(r.x_star, r.x, r.q_star, r.q, self.central)
            c = self.curves[name]
            for k, v in (("samples", t), ("mean", float(e.mean())), ("median", float(np.median(e))), ("max", float(e.max())), ("errors", e),
                         ("failure_corr", float(pf.failure_corr) if np.isfinite(pf.failure_corr) else float("nan"))):
                c[k].append(v)
            if name == "off" and t == self.config.samples and self.config.experiment == "fig10b" and self.config.plant == "cc":
                self.off_other_reading = other_reading_error(self.config, self.seed, b, self.X)
            if self.say is not None:
                self.say(f"{self.config.experiment} {self.config.plant} trial {self.index} seed {self.seed} {name} t={t}: mean {e.mean() * 100:.2f} cm, "
                         f"median {np.median(e) * 100:.2f} cm, max {e.max() * 100:.2f} cm (gamma {g:.3f})")

    def fork(self, t: int, branches: dict[str, GoalBabbler]) -> None:
        if t == self.config.onset:
            branches["off"] = learning_off_branch(branches["on"])
            self.curves["off"] = copy.deepcopy(self.curves["on"])


@one_blas_thread
def nonstationary_trial(config: NonstationaryConfig, index: int, seed: int, grid: dict[str, Any],
                        progress: bool | Callable[[str], None] = False) -> dict[str, Any]:
    """One trial through bha.experiments.engine.runner (module-level for bha.experiments.engine.parallel): curves of both
    branches, JSON-ready.

    ``progress``: True prints a line per evaluation of each branch, a callable receives those lines.

    Returns a dict with ``samples`` (E,), ``gamma`` (E,), and per branch ``on``/``off``: ``mean``,
    ``median``, ``max`` (E,) [m, normalised by 1/gamma] and ``errors`` (E, K) (``off`` before T_s is
    the ``on`` branch: they are the same run).
    """
    from bha.experiments.engine.runner import run_trial

    t0 = time.perf_counter()
    spec = GridSpec.from_dict(grid)
    say = (progress if callable(progress) else partial(print, flush=True)) if progress else None
    trial = NonstationaryTrial(config, index, seed, target_grid(spec), grid_layer(spec) == 1, say)
    run_trial(trial)
    curves = trial.curves
    out: dict[str, Any] = {"index": index, "seed": seed, "samples": curves["on"]["samples"], "gamma": trial.gammas, "wall_s": time.perf_counter() - t0}
    for name in ("on", "off"):
        out[name] = {k: (np.array(v).tolist() if k == "errors" else v) for k, v in curves[name].items()}
    if config.experiment == "fig10b":
        out["drift"] = {"gain": trial.ns.drift.gain.tolist(), "offset_m": trial.ns.drift.offset.tolist()}
        if trial.off_other_reading is not None:
            out["off_other_reading"] = trial.off_other_reading
    return out


def other_reading_error(config: NonstationaryConfig, seed: int, off: GoalBabbler, X: NDArray[np.float64]) -> dict[str, Any]:
    """Fig. 10b on the stateless CC plant: the learning-off map at T evaluated under the same trial's drift
    draw read in the other units ("range" beside the default "cm", else "cm"), at full strength; a fresh
    plant, so the run itself is untouched. learning/README.md, "Drift at the paper's strength"."""
    units = "range" if config.drift_units != "range" else "cm"
    drift = Nonstationarity(drift=SensorDrift.from_seed(_drift_seed(seed), ramp=Ramp(config.onset, config.samples), units=units))
    plant = nonstationary_plant(config, seed)
    plant.set_condition(drift.condition_at(config.samples))
    r = evaluate(off.estimate, plant, X, seconds=config.settle_s)
    return {"units": units, "mean_m": float(np.linalg.norm(r.x - r.x_star, axis=1).mean())}


def _drift_seed(trial_seed: int) -> int:
    """The seed of a fig10b trial's drift draw s, o."""
    return int(np.random.SeedSequence([trial_seed, 10_2]).generate_state(1)[0])


def run_inputs(config: NonstationaryConfig) -> dict[str, Path]:
    """The files a nonstationary run reads (recorded with their SHA-256 in config.json)."""
    from bha.experiments.babble import TrialConfig, run_inputs as babble_inputs

    return babble_inputs(TrialConfig(plant=config.plant, targets=config.targets, twin_params=config.twin_params))
