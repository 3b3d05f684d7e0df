"""The native vector env against N single envs: the ``vector`` part of `bha bench env --json`.

Per plant (twin, CC) and N = 1, 2, 8, 32: ``steps`` vector steps (default 40 on the twin, 250 on CC) of
seeded uniform random actions, from a reset seeded 0, timed two ways on the same actions:

* vector[plant][N]: env steps per second of ``gymnasium.make_vec("BHAReach-v0", num_envs=N,
  vectorization_mode="vector_entry_point")`` (one vector step = N env steps; its autoreset handles the
  episodes' ends);
* vector_single[plant][N]: env steps per second of N ``gymnasium.make("BHAReach-v0")`` envs stepped one
  after the other in this process (each reset as its episode ends), what a ``SyncVectorEnv`` does;
* vector_ratio[plant][N] = vector / single (> 1: the vector env is faster).

``vector_ratio_8_twin`` is vector_ratio["twin"]["8"]: N = 8 twin envs in one vector env against the single
env's steps per second, target >= 1.8 on 2 cores (issue 22; ``vector_meets_target``). Wall time, not
process CPU time: the vector env steps its twins' physics on several threads, whose CPU time would hide
the gain. The fastest of 3 repeats, the two loops interleaved so that a change of load hits both alike;
resets and construction are not timed. Needs the ``gym`` extra.
"""

from __future__ import annotations

import time
from typing import Any, Callable

import numpy as np

SIZES = (1, 2, 8, 32)
STEPS = {"twin": 40, "cc": 250}  # the CC plant is ~50x faster: as many steps as keep its timing above noise
TARGET_RATIO_8_TWIN = 1.8


def _singles_loop(envs: list[Any], actions: np.ndarray) -> Callable[[], float]:
    def run() -> float:
        for k, e in enumerate(envs):
            e.reset(seed=k)
        t0 = time.perf_counter()
        for k, e in enumerate(envs):
            for a in actions[:, k]:
                _, _, terminated, truncated, _ = e.step(a)
                if terminated or truncated:
                    e.reset()
        return time.perf_counter() - t0

    return run


def _vector_loop(vec: Any, actions: np.ndarray) -> Callable[[], float]:
    def run() -> float:
        vec.reset(seed=0)
        t0 = time.perf_counter()
        for a in actions:
            vec.step(a)
        return time.perf_counter() - t0

    return run


def _row(plant: str, n: int, steps: int, seed: int) -> tuple[float, float]:
    """(vector env steps/s, single env steps/s) for N = n."""
    import gymnasium

    vec = gymnasium.make_vec("BHAReach-v0", num_envs=n, vectorization_mode="vector_entry_point", plant=plant)
    envs = [gymnasium.make("BHAReach-v0", plant=plant) for _ in range(n)]
    actions = np.random.default_rng(seed).uniform(-1.0, 1.0, (steps, n, 9)).astype(np.float32)
    loops = {"vector": _vector_loop(vec, actions), "single": _singles_loop(envs, actions)}
    best = {k: np.inf for k in loops}
    for _ in range(3):
        for k, run in loops.items():
            best[k] = min(best[k], run())
    vec.close()
    for e in envs:
        e.close()
    return n * steps / best["vector"], n * steps / best["single"]


def bench_vector(steps: dict[str, int] | None = None, seed: int = 0) -> dict[str, Any]:
    """The module docstring's rates; ``steps``: vector steps per plant (default STEPS)."""
    import bha.gym  # noqa: F401 - registers BHAReach-v0 (and says how to install gymnasium if it is missing)

    steps = {**STEPS, **(steps or {})}
    out: dict[str, Any] = {"vector": {}, "vector_single": {}, "vector_ratio": {}}
    for plant in ("twin", "cc"):
        rows = {str(n): _row(plant, n, steps[plant], seed) for n in SIZES}
        out["vector"][plant] = {n: v for n, (v, _) in rows.items()}
        out["vector_single"][plant] = {n: s for n, (_, s) in rows.items()}
        out["vector_ratio"][plant] = {n: v / s for n, (v, s) in rows.items()}
    out["vector_ratio_8_twin"] = out["vector_ratio"]["twin"]["8"]
    out["vector_target_ratio_8_twin"] = TARGET_RATIO_8_TWIN
    out["vector_meets_target"] = bool(out["vector_ratio_8_twin"] >= TARGET_RATIO_8_TWIN)
    out["vector_steps"] = steps
    out["vector_timing"] = "wall time (the vector env's physics runs on threads), fastest of 3 interleaved repeats; resets untimed"
    return out
