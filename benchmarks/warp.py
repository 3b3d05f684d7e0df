"""`bha bench warp --json`: TwinBatch on MuJoCo Warp (backend="warp", the warp extra) against the default
backend (mujoco.batch on CPU threads), on the device Warp picks (CUDA if present, else its CPU device).

For N = 4 and 32: ``samples`` sample periods (default 10, 0.2 s = 5 controller ticks each) of seeded random
length commands (+-3 cm about home), each backend stepped from a reset in the same run on the same commands:

* ``{backend}_ticks_per_s``: controller ticks of the whole batch per wall second (each tick advances all N
  twins 40 ms), and ``warp_ratio`` = warp / mujoco (> 1: warp is faster);
* ``{backend}_physics_share``: the share of that wall time inside the tick's physics call (on warp with
  its two copies; the rest is the Python tick code, the same for both backends);
* on warp, ``warp_us_per_tick``: the tick's parts, ``upload`` (ctrl host -> device), ``physics`` (the
  nstep mujoco_warp steps) and ``download`` (sensordata device -> host), each timed apart.

Wall time, the fastest of 3 interleaved repeats (bench batch's clock); resets untimed. The first run
compiles Warp's kernels (minutes on 2 cores; cached in ~/.cache/warp after): one untimed step per backend
comes first.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from benchmarks.batch import _interleaved, _PhysicsClock, _timed

SIZES = (4, 32)


def _row(n: int, samples: int) -> dict[str, Any]:
    from bha.twin.plants import make_plant

    batches = {b: make_plant("twin", seed=0, n=n, backend=b) for b in ("mujoco", "warp")}
    cmds = batches["mujoco"].q_home + np.random.default_rng(0).uniform(-0.03, 0.03, (samples, n, 9))
    for b in batches.values():  # untimed: the kernels' first load
        b.reset(), b.step(cmds[0])
    clocks = {k: _PhysicsClock(b) for k, b in batches.items()}

    def loop(k: str):
        def run() -> tuple[float, float]:
            batches[k].reset()
            return _timed(lambda: [batches[k].step(q) for q in cmds], [clocks[k]])
        return run

    t = _interleaved({k: loop(k) for k in batches})
    ticks = samples * batches["mujoco"].template._ticks
    w = batches["warp"]._warp
    parts = {}
    for name in ("upload", "physics", "download"):
        part, t0 = getattr(w, name), time.perf_counter()
        for _ in range(ticks):
            part()
        parts[name] = 1e6 * (time.perf_counter() - t0) / ticks
    out: dict[str, Any] = {}
    for k, (wall, python) in t.items():
        out[f"{k}_ticks_per_s"] = ticks / wall
        out[f"{k}_physics_share"] = 1.0 - python / wall
    out["warp_ratio"] = out["warp_ticks_per_s"] / out["mujoco_ticks_per_s"]
    out["warp_us_per_tick"] = parts
    return out


def bench_warp(samples: int = 10, sizes: tuple[int, ...] = SIZES) -> dict[str, Any]:
    """Both backends at every size; see the module docstring."""
    import warp

    from bha.twin.twin_batch import TwinBatch

    warp.config.log_level = warp.LOG_WARNING  # Warp prints a line per kernel module to stdout: keep --json clean
    device = str(TwinBatch(1, backend="warp")._warp.device)
    rows = {str(n): _row(n, samples) for n in sizes}
    return {"samples": samples, "sizes": list(sizes), "device": device, "rows": rows,
            "timing": "wall time, fastest of 3 interleaved repeats; resets untimed"}
