"""`bha bench batch --json`: the batched plants (bha.twin.twin_batch, cc_batch) against N single plants
and, on the twin, against raw MuJoCo stepping of the same motion.

For N = 1, 4, 16, 32 and each plant: ``samples`` sample periods (default 20, 0.2 s each) of seeded random
length commands (+-3 cm about home), stepped from a reset in the same run on the same commands:

* batch_steps_per_s: one TwinBatch / CCBatch of N plants, ``step`` on (N, 9) (N plant steps per call);
* single_steps_per_s: N TwinPlant / CCPlant, stepped one after the other;
* ratio = batch / single (> 1: the batch is faster).

On the twin, each row also has:

* raw_steps_per_s and ratio_to_raw = batch / raw: the raw rate is ``mujoco.batch.Batch.rollout`` (one call,
  the batch's thread count) from the batch's state after its reset, on the controls the batch's own loop
  applied at every physics step (recorded in an untimed pass): the same motion to the bit, with none of
  the controller, chambers or sensors. The top-level ``ratio_to_raw`` lists it by N; its target is >= 0.8
  at N = 32 (issue 22).
* python_us_per_tick_per_twin: the Python cost per controller tick (40 ms) and per twin, = (wall time of
  the ``step`` calls - wall time inside the physics calls of the same ticks) / (ticks x N), the physics
  timed around each plant's ``_physics`` call (one per tick: ``mj_step`` of one twin, or the batch's
  ``step`` of all N). single_python_us_per_tick is the same for the N single plants of the row, so
  ``python_tick_ratio_32`` = batch / single at N = 32 is the share of today's per-twin Python cost that
  is left (target <= 0.25, issue 22).

Plant steps are the env steps the vector env makes (one env step = one plant step; the env's own
bookkeeping is not timed here, ``bha bench env`` times it). Wall time, the fastest of 3 repeats, the
three (or two) loops of a row interleaved so that a change of load hits them alike (the batch runs its
physics on several threads, so process CPU time would not show its gain); ``threads`` is the batch's
thread count. Resets are not timed.
"""

from __future__ import annotations

import time
from typing import Any, Callable

import numpy as np

SIZES = (1, 4, 16, 32)
REPEATS = 3


class _PhysicsClock:
    """Stands in for a twin's ``_physics``: the wall time spent inside it, and optionally the controls of
    every tick (what the raw replay applies)."""

    def __init__(self, plant: Any, record: Callable[[], np.ndarray] | None = None) -> None:
        self.inner, self.record, self.seconds, self.controls = plant._physics, record, 0.0, []
        plant._physics = self

    def __call__(self) -> None:
        if self.record is not None:
            self.controls.append(self.record())
        t0 = time.perf_counter()
        self.inner()
        self.seconds += time.perf_counter() - t0


def _interleaved(loops: dict[str, Callable[[], tuple[float, float]]], repeats: int = REPEATS) -> dict[str, tuple[float, float]]:
    """Each loop returns (wall seconds, physics seconds) of its timed part; per loop the fastest wall time
    and the least wall - physics time over ``repeats`` interleaved rounds."""
    best = {k: (np.inf, np.inf) for k in loops}
    for _ in range(repeats):
        for k, run in loops.items():
            wall, physics = run()
            best[k] = (min(best[k][0], wall), min(best[k][1], wall - physics))
    return best


def _timed(body: Callable[[], None], clocks: list[_PhysicsClock]) -> tuple[float, float]:
    """(wall seconds of ``body``, physics seconds the clocks counted in it)."""
    for c in clocks:
        c.seconds = 0.0
    t0 = time.perf_counter()
    body()
    return time.perf_counter() - t0, sum(c.seconds for c in clocks)


def recorded_motion(batch: Any, cmds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """An untimed pass of a TwinBatch from its reset over ``cmds`` (steps, N, 9): the integration state
    after the reset (N, nstate) and the controls of every physics step (N, steps x ticks x nstep, nu),
    which replayed from that state by ``Batch.rollout`` give the batch's motion to the bit (tested)."""
    batch.reset()
    start = batch._batch.state.copy()
    recorder = _PhysicsClock(batch, record=lambda: batch._ctrl.copy())
    try:
        for q in cmds:
            batch.step(q)
    finally:
        batch._physics = recorder.inner
    return start, np.repeat(np.stack(recorder.controls, axis=1), batch.template._nstep, axis=1)


def _twin_row(n: int, samples: int) -> dict[str, Any]:
    from mujoco import batch as mj_batch

    from bha.twin.plants import make_plant

    batch = make_plant("twin", seed=0, n=n)
    singles = [make_plant("twin", seed=k) for k in range(n)]
    cmds = batch.q_home + np.random.default_rng(0).uniform(-0.03, 0.03, (samples, n, 9))
    start, controls = recorded_motion(batch, cmds)
    raw = mj_batch.Batch(batch.model, nsim=n, nthread=batch._batch.nthread, persistent=True)
    clock, clocks = _PhysicsClock(batch), [_PhysicsClock(p) for p in singles]

    def run_batch() -> tuple[float, float]:
        batch.reset()
        return _timed(lambda: [batch.step(q) for q in cmds], [clock])

    def run_singles() -> tuple[float, float]:
        for p in singles:
            p.reset()
        return _timed(lambda: [p.step(q[k]) for k, p in enumerate(singles) for q in cmds], clocks)

    def run_raw() -> tuple[float, float]:
        raw.state[:] = start
        t0 = time.perf_counter()
        raw.rollout(nstep=controls.shape[1], control=controls, record=())
        wall = time.perf_counter() - t0
        return wall, wall

    t = _interleaved({"batch": run_batch, "single": run_singles, "raw": run_raw})
    steps = n * samples
    ticks = steps * batch.template._ticks
    return {
        "batch_steps_per_s": steps / t["batch"][0], "single_steps_per_s": steps / t["single"][0],
        "ratio": t["single"][0] / t["batch"][0],
        "raw_steps_per_s": steps / t["raw"][0], "ratio_to_raw": t["raw"][0] / t["batch"][0],
        "python_us_per_tick_per_twin": 1e6 * t["batch"][1] / ticks,
        "single_python_us_per_tick": 1e6 * t["single"][1] / ticks,
    }


def _cc_row(n: int, samples: int) -> dict[str, Any]:
    from bha.twin.plants import make_plant

    batch = make_plant("cc", seed=0, n=n)
    singles = [make_plant("cc", seed=k) for k in range(n)]
    cmds = batch.q_home + np.random.default_rng(0).uniform(-0.03, 0.03, (samples, n, 9))

    def run_batch() -> tuple[float, float]:
        batch.reset()
        return _timed(lambda: [batch.step(q) for q in cmds], [])

    def run_singles() -> tuple[float, float]:
        for p in singles:
            p.reset()
        return _timed(lambda: [p.step(q[k]) for k, p in enumerate(singles) for q in cmds], [])

    t = _interleaved({"batch": run_batch, "single": run_singles})
    steps = n * samples
    return {"batch_steps_per_s": steps / t["batch"][0], "single_steps_per_s": steps / t["single"][0], "ratio": t["single"][0] / t["batch"][0]}


def bench_batch(samples: int = 20) -> dict[str, Any]:
    """Both plants at every size; see the module docstring."""
    import os

    out: dict[str, Any] = {"samples": samples, "sizes": list(SIZES)}
    out["twin"] = {str(n): _twin_row(n, samples) for n in SIZES}
    out["cc"] = {str(n): _cc_row(n, samples * 10) for n in SIZES}  # CC steps take microseconds: more of them
    out["threads"] = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    big = out["twin"][str(SIZES[-1])]
    out["ratio_to_raw"] = {n: row["ratio_to_raw"] for n, row in out["twin"].items()}
    out["python_tick_ratio_32"] = big["python_us_per_tick_per_twin"] / big["single_python_us_per_tick"]
    out["targets"] = {"ratio_to_raw_32": 0.8, "python_tick_ratio_32": 0.25}
    out["meets_targets"] = {"ratio_to_raw_32": bool(big["ratio_to_raw"] >= 0.8), "python_tick_ratio_32": bool(out["python_tick_ratio_32"] <= 0.25)}
    out["timing"] = "wall time, fastest of 3 interleaved repeats; resets untimed"
    return out
