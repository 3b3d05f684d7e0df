"""`bha bench learner --json`: learner throughput and the time of a full CC trial, on one core.

Every figure is the process CPU time of a single-threaded loop, the fastest of a few repeats: what one dedicated core achieves; the machine is
shared, and both the CPU time and the wall time of a run swing by up to ~2x with the load of other
jobs (measured). The wall times are reported alongside. The measurement runs in a fresh child process
with OPENBLAS_NUM_THREADS=1 (set before numpy loads), so that CPU time is one core's work and not a
spinning BLAS thread pool.

* updates_per_s: learner samples per CPU second of the local-linear map (Sec. III-D) as goal
  babbling runs it: an update on one sample and the prediction of the next command, one
  ``update_predict`` call, with a realistic number of prototypes (155, the size after a 90 000-sample
  CC trial), inputs spread over the workspace, no insertions during the timing; fastest of 3.
  Target (issue 10) >= 40 000 /s. ``updates_per_s_separate``: the same pairs as two calls
  (``update_unchecked`` then ``predict_unchecked``). ``updates_per_s_averaged``: the fused call plus
  the parameter average of ``--average`` (bha.learning.averaging) after each update.
* cc_trial_s: CPU seconds of one complete 90 000-sample goal-babbling trial on the CC plant with
  Table II parameters, the packaged target set (models/targets.json; its survey is not part of a
  trial), 11 grid evaluations, 500 points of each held-out set and the feedback protocol on the grid
  and on both held-out sets (``bha.experiments.babble.babble_trial``), after the modules are imported;
  fastest of ``repeats`` (3). Target (issue 10) <= 5 s on one core. ``cc_trial_cpu_s`` and
  ``cc_trial_wall_s`` list every repeat.
* cc_trial_range_aware_s: the same trial with range-aware commands (``--range-aware``,
  bha.learning.range_aware), fastest of 3; target (issue 23) <= 10 s, at most twice ``cc_trial_s``.
* reference_s: CPU seconds of a fixed Python + small-numpy workload (:func:`reference_s`), measured
  first: how fast the shared machine was during this benchmark.
* cc_trial_plant_s: CPU seconds spent inside the plant's step/settle calls in one further,
  instrumented trial (the rest is the learner, exploration and bookkeeping); cc_plant_step_us: CPU
  time per plant.step there.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from typing import Any

import numpy as np

from bha.learning.averaging import ParameterAverage
from bha.learning.llm import LocalLinearMap


def _workspace_map(n_prototypes: int = 155, seed: int = 0) -> tuple[LocalLinearMap, np.ndarray]:
    """A map with n d-separated prototypes over the psi box of a 90 000-sample CC trial's prototypes on
    the packaged X* (measured: 143-166 prototypes in r 0.75-0.93, angles 0.81-2.35), plus test inputs."""
    rng = np.random.default_rng(seed)
    lo, hi = np.array([0.76, 0.85, 0.85]), np.array([0.92, 2.3, 2.3])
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


def _best(fn, repeats: int) -> tuple[float, list[float], list[float]]:
    """(fastest CPU s, every CPU s, every wall s) of ``repeats`` calls of ``fn()``."""
    cpu, wall = [], []
    for _ in range(repeats):
        c0, w0 = time.process_time(), time.perf_counter()
        fn()
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
    return min(cpu), cpu, wall


def bench_updates(repeats: int = 3) -> dict[str, float]:
    """Learner samples (update + next prediction) per CPU second, fastest of ``repeats``; see the module docstring."""
    m, inputs = _workspace_map()
    targets = 0.225 + 0.01 * np.random.default_rng(1).normal(size=(len(inputs), 9))
    n = len(inputs) - 1
    state = m.state_dict()

    def fused() -> None:
        for i in range(n):
            m.update_predict(inputs[i], targets[i], 1.0, 0.05, inputs[i + 1])

    def separate() -> None:
        for i in range(n):
            m.update_unchecked(inputs[i], targets[i], 1.0, 0.05)
            m.predict_unchecked(inputs[i + 1])

    def averaged() -> None:
        average = ParameterAverage(0.1)
        for i in range(n):
            m.update_predict(inputs[i], targets[i], 1.0, 0.05, inputs[i + 1])
            average.update(m)

    out: dict[str, float] = {"prototypes": float(m.size)}
    for key, fn in (("updates_per_s", fused), ("updates_per_s_separate", separate), ("updates_per_s_averaged", averaged)):
        m.load_state_dict(state)  # both from the same map
        best, _, wall = _best(fn, repeats)
        out[key], out[f"{key}_wall"] = n / best, n / min(wall)
    return out


class _TimedPlant:
    """Wraps a plant and accumulates the CPU time spent in it (structurally a Plant)."""

    def __init__(self, plant: Any) -> None:
        self._p = plant
        self.sample_period = plant.sample_period
        self.q_home = plant.q_home
        self.ranges = getattr(plant, "ranges", None)
        self.seconds = 0.0
        self.steps = 0
        self.step_seconds = 0.0

    def _timed(self, fn, *a, **k):
        t0 = time.process_time()
        out = fn(*a, **k)
        self.seconds += time.process_time() - t0
        return out

    def reset(self):
        return self._timed(self._p.reset)

    def step(self, q_star):
        t0 = time.process_time()
        out = self._p.step(q_star)
        dt = time.process_time() - t0
        self.seconds += dt
        self.step_seconds += dt
        self.steps += 1
        return out

    def settle(self, q_star, seconds: float = 20.0):
        return self._timed(self._p.settle, q_star, seconds=seconds)

    def settle_many(self, q_star, seconds: float = 20.0):
        return self._timed(self._p.settle_many, q_star, seconds)


def bench_cc_trial(samples: int = 90_000, repeats: int = 3, range_aware: bool = False, heldout: int = 500) -> dict[str, Any]:
    """CPU time of one full CC trial, fastest of ``repeats`` (see module docstring), and the plant's share;
    ``range_aware``: the same trial deploying range-aware commands (keys ``cc_trial_range_aware_*``);
    ``heldout``: points per held-out set (the benchmark's 500; fewer for a quick check)."""
    from bha.experiments.babble import TrialConfig, babble_trial
    from bha.learning.goal_babbling import BabblingConfig
    from bha.twin.plants import make_plant

    cfg = TrialConfig(plant="cc", samples=samples, trials=1, heldout=heldout, babbling=BabblingConfig(range_aware=range_aware))
    make_plant("cc")  # imports (scipy, the range data) are paid once per process, not per trial
    results = []
    best, cpu, wall = _best(lambda: results.append(babble_trial(cfg, lambda seed: make_plant("cc", seed=seed), 0)), repeats)
    timed: list[_TimedPlant] = []

    def factory(seed: int) -> _TimedPlant:
        timed.append(_TimedPlant(make_plant("cc", seed=seed)))
        return timed[-1]

    if range_aware:
        return {"cc_trial_range_aware_s": best, "cc_trial_range_aware_cpu_s": cpu, "cc_trial_range_aware_wall_s": wall,
                "cc_trial_range_aware_final_mean_m": results[-1].mean[-1]}
    babble_trial(cfg, factory, 0)
    p = timed[-1]
    return {
        "cc_trial_s": best,
        "cc_trial_cpu_s": cpu,
        "cc_trial_wall_s": wall,
        "cc_trial_plant_s": p.seconds,
        "cc_plant_step_us": 1e6 * p.step_seconds / max(1, p.steps),
        "cc_trial_final_mean_m": results[-1].mean[-1],
    }


def reference_s(repeats: int = 3) -> float:
    """CPU seconds of a fixed workload of the kind the learner's loop is made of (a Python loop and
    small numpy calls), fastest of ``repeats``: the speed of the machine at the time of the benchmark,
    to compare benchmarks taken at different times on a shared machine."""
    a = np.zeros(100)

    def work() -> None:
        s = 0
        for i in range(3_000_000):
            s += i * i
        for _ in range(300_000):
            np.multiply(a, 0.5, out=a)

    return _best(work, repeats)[0]


def _measure() -> dict[str, Any]:
    out: dict[str, Any] = {"reference_s": reference_s()}
    out.update(bench_updates())
    out.update(bench_cc_trial())
    out.update(bench_cc_trial(range_aware=True))
    out["timing"] = ("process CPU time of the single-threaded loop (OPENBLAS_NUM_THREADS=1), fastest of 3 repeats "
                     "(= wall time on a dedicated core); *_wall and cc_trial_wall_s are wall times, longer when other jobs share the cores")
    out["meets_target"] = bool(out["cc_trial_s"] <= 5.0 and out["updates_per_s"] >= 40_000 and out["cc_trial_range_aware_s"] <= 10.0)
    return out


def bench_learner() -> dict[str, Any]:
    """{"updates_per_s", "cc_trial_s", ...}, measured in a child process with one BLAS thread; see the module docstring."""
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    r = subprocess.run([sys.executable, "-m", "benchmarks.learner"], env=env, capture_output=True, text=True, check=False)
    if r.returncode != 0:
        raise RuntimeError(f"bench learner: the measuring process failed: {r.stderr.strip().splitlines()[-1] if r.stderr.strip() else r.returncode}")
    return json.loads(r.stdout)


if __name__ == "__main__":
    print(json.dumps(_measure()))
