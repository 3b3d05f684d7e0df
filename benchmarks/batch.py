"""`bha bench batch --json`: the batched plants (bha.twin.twin_batch, cc_batch) against N single plants.

For N = 1, 4, 16 and each plant: ``samples`` sample periods (default 20, 0.2 s each) of seeded random
length commands (+-3 cm about home), stepped two ways in the same run on the same commands:

* batch_steps_per_s: one TwinBatch / CCBatch of N plants, ``step`` on (N, 9) (N plant steps per call);
* single_steps_per_s: N TwinPlant / CCPlant, stepped one after the other;
* ratio = batch / single (> 1: the batch is faster).

Plant steps are the env steps the vector env makes (one env step = one plant step; the env's own
bookkeeping is not timed). Wall time, the fastest of 3 repeats (the batch runs its physics on several
threads, so process CPU time would not show its gain); ``threads`` is the batch's thread count.
"""

from __future__ import annotations

import time
from typing import Any, Callable

import numpy as np

SIZES = (1, 4, 16)


def _wall(fn: Callable[[], None], repeats: int = 3) -> float:
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def bench_batch(samples: int = 20) -> dict[str, Any]:
    from bha.twin.plants import make_plant

    out: dict[str, Any] = {"samples": samples, "sizes": list(SIZES)}
    for name in ("twin", "cc"):
        rows: dict[str, Any] = {}
        for n in SIZES:
            batch = make_plant(name, seed=0, n=n)
            singles = [make_plant(name, seed=k) for k in range(n)]
            rng = np.random.default_rng(0)
            cmds = batch.q_home + rng.uniform(-0.03, 0.03, (samples, n, 9))

            def run_batch() -> None:
                batch.reset()
                for q in cmds:
                    batch.step(q)

            def run_singles() -> None:
                for k, p in enumerate(singles):
                    p.reset()
                    for q in cmds:
                        p.step(q[k])

            tb, ts = _wall(run_batch), _wall(run_singles)
            rows[str(n)] = {"batch_steps_per_s": n * samples / tb, "single_steps_per_s": n * samples / ts, "ratio": ts / tb}
        out[name] = rows
        if name == "twin":
            out["threads"] = batch.threads
    return out
