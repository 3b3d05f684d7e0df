"""`bha bench learner --json`: learner throughput and the wall time of a full CC trial.

* updates_per_s: predict + update pairs per second of the local-linear map (Sec. III-D) with a
  realistic number of prototypes (~the size after a 90 000-sample CC trial), inputs spread over the
  workspace, no insertions during the timing. Target (issue 10) >= 40 000 /s.
* cc_trial_s: one complete 90 000-sample goal-babbling trial on the CC plant with Table II
  parameters, the packaged target set (models/targets.json; its survey is not part of a trial),
  11 grid evaluations, 500 points of each held-out set and the feedback protocol on the grid and on
  both held-out sets (``experiments.babble.run_trial``), after the modules are imported.
  Target (issue 10) <= 5 s on one core.
* cc_trial_plant_s: the part of cc_trial_s spent inside the plant's step/settle calls (the rest
  is the learner, exploration and bookkeeping); cc_plant_step_us: mean time per plant.step.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from learning.llm import LocalLinearMap


def _workspace_map(n_prototypes: int = 115, seed: int = 0) -> tuple[LocalLinearMap, np.ndarray]:
    """A map with ~n d-separated prototypes over a psi box like the CC workspace, plus test inputs."""
    rng = np.random.default_rng(seed)
    lo, hi = np.array([0.80, 1.0, 1.0]), np.array([0.87, 2.14, 2.14])
    m = LocalLinearMap((lo + hi) / 2, np.full(9, 0.225), radius=0.1)
    tries = 0
    while m.size < n_prototypes and tries < 100_000:
        p = rng.uniform(lo, hi)
        if m.min_distance(p) >= m.radius:
            m.insert(p)
        tries += 1
    st = m.state_dict()
    st["blocks"] = st["blocks"] + rng.normal(scale=0.01, size=st["blocks"].shape)  # non-trivial local maps
    m.load_state_dict(st)
    inputs = rng.uniform(lo, hi, size=(20_000, 3))
    keep = np.array([m.min_distance(p) < m.radius for p in inputs])  # no insertion while timing
    return m, inputs[keep]


def bench_updates(repeats: int = 3) -> tuple[float, int]:
    """Best-of-``repeats`` predict+update pairs per second, and the number of prototypes."""
    m, inputs = _workspace_map()
    targets = 0.225 + 0.01 * np.random.default_rng(1).normal(size=(len(inputs), 9))
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        for i in range(len(inputs) - 1):
            m.predict_unchecked(inputs[i])
            m.update_unchecked(inputs[i + 1], targets[i], 1.0, 0.05)
        best = min(best, time.perf_counter() - t0)
    return (len(inputs) - 1) / best, m.size


class _TimedPlant:
    """Wraps a plant and accumulates the wall time spent in it (structurally a Plant)."""

    def __init__(self, plant: Any) -> None:
        self._p = plant
        self.sample_period = plant.sample_period
        self.q_home = plant.q_home
        self.ranges = getattr(plant, "ranges", None)
        self.seconds = 0.0
        self.steps = 0
        self.step_seconds = 0.0

    def _timed(self, fn, *a, **k):
        t0 = time.perf_counter()
        out = fn(*a, **k)
        self.seconds += time.perf_counter() - t0
        return out

    def reset(self):
        return self._timed(self._p.reset)

    def step(self, q_star):
        t0 = time.perf_counter()
        out = self._p.step(q_star)
        dt = time.perf_counter() - t0
        self.seconds += dt
        self.step_seconds += dt
        self.steps += 1
        return out

    def settle(self, q_star, seconds: float = 20.0):
        return self._timed(self._p.settle, q_star, seconds=seconds)

    def settle_many(self, q_star, seconds: float = 20.0):
        return self._timed(self._p.settle_many, q_star, seconds)


def bench_cc_trial(samples: int = 90_000) -> dict[str, float]:
    """Wall time of one full CC trial (see module docstring)."""
    from experiments.babble import TrialConfig, run_trial
    from experiments.plants import make_plant

    timed: list[_TimedPlant] = []

    def factory(seed: int) -> _TimedPlant:
        timed.append(_TimedPlant(make_plant("cc", seed=seed)))
        return timed[-1]

    cfg = TrialConfig(plant="cc", samples=samples, trials=1, heldout=500)
    make_plant("cc")  # imports (scipy, the range data) are paid once per process, not per trial
    t0 = time.perf_counter()
    res = run_trial(cfg, factory, 0)
    wall = time.perf_counter() - t0
    p = timed[-1]
    return {
        "cc_trial_s": wall,
        "cc_trial_plant_s": p.seconds,
        "cc_plant_step_us": 1e6 * p.step_seconds / max(1, p.steps),
        "cc_trial_final_mean_m": res.mean[-1],
    }


def bench_learner() -> dict[str, float]:
    """{"updates_per_s", "cc_trial_s", ...}; see the module docstring."""
    ups, k = bench_updates()
    out: dict[str, float] = {"updates_per_s": ups, "prototypes": float(k)}
    out.update(bench_cc_trial())
    return out
