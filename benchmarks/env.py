"""`bha bench env --json`: BHAReach-v0 steps per second on both plants, against the bare plant.

Per plant, ``samples`` steps of seeded uniform random actions (length commands), episodes reset as
they end (every 100 steps: random actions practically never come within 1 cm), timed three ways on
the same actions:

* env_steps_per_s: the unwrapped environment (bha.gym.env.BHAReachEnv), resets included;
* made_env_steps_per_s: ``gymnasium.make("BHAReach-v0")``, i.e. with gymnasium's passive checker and
  order enforcing;
* plant_steps_per_s: ``plant.step`` on the same commands (reset every 100 steps), no environment;
* ratio_env_to_plant = env / plant steps per second (1 = the environment costs nothing), and on the
  twin real_time_factor = env steps/s x the 0.2 s sample period.

Rates are process CPU time (the loops are single-threaded), the fastest of 3 repeats (bench_twin's
convention: the least disturbed by other jobs); ``*_wall`` gives the wall-time rate of the fastest
repeat. Needs the ``gym`` extra.

``vector``, ``vector_single``, ``vector_ratio``, ``vector_ratio_8_twin``, ``vector_meets_target``: the
native vector env (``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``) against N single
envs for N = 1, 2, 8, 32, in wall time (benchmarks/vector.py says how).
"""

from __future__ import annotations

import time
from typing import Any, Callable

import numpy as np

PLANTS = ("twin", "cc")


def _rate(fn: Callable[[], None], items: int, repeats: int = 3) -> tuple[float, float]:
    """(items per CPU second, items per wall second) of the fastest of ``repeats`` runs."""
    cpu, wall = np.inf, np.inf
    for _ in range(repeats):
        c0, w0 = time.process_time(), time.perf_counter()
        fn()
        cpu, wall = min(cpu, time.process_time() - c0), min(wall, time.perf_counter() - w0)
    return items / max(cpu, 1e-9), items / wall


def _env_loop(env: Any, actions: np.ndarray, episode: int) -> Callable[[], None]:
    """Episodes of at most ``episode`` steps (the registry's limit; the unwrapped env never truncates)."""

    def run() -> None:
        env.reset(seed=0)
        steps = 0
        for a in actions:
            _, _, terminated, truncated, _ = env.step(a)
            steps += 1
            if terminated or truncated or steps == episode:
                env.reset()
                steps = 0

    return run


def _plant_loop(plant: Any, commands: np.ndarray, episode: int) -> Callable[[], None]:
    def run() -> None:
        for k, q in enumerate(commands):
            if k % episode == 0:
                plant.reset()
            plant.step(q)

    return run


def bench_plant(plant: str, samples: int, seed: int = 0) -> dict[str, Any]:
    """The three rates of the module docstring for one plant."""
    from bha.gym import MAX_EPISODE_STEPS  # first: without gymnasium it says how to install it; registers BHAReach-v0
    import gymnasium
    from bha.gym.env import BHAReachEnv
    from bha.twin.plants import make_plant

    env = BHAReachEnv(plant=plant)
    actions = np.random.default_rng(seed).uniform(-1.0, 1.0, (samples, 9)).astype(np.float32)
    env_rate, env_wall = _rate(_env_loop(env, actions, MAX_EPISODE_STEPS), samples)
    made = gymnasium.make("BHAReach-v0", plant=plant)
    made_rate, made_wall = _rate(_env_loop(made, actions, MAX_EPISODE_STEPS), samples)
    bare = make_plant(plant, seed=seed)
    plant_rate, plant_wall = _rate(_plant_loop(bare, np.array([env.box.to_command(a) for a in actions]), MAX_EPISODE_STEPS), samples)
    out = {
        "env_steps_per_s": env_rate, "env_steps_per_s_wall": env_wall,
        "made_env_steps_per_s": made_rate, "made_env_steps_per_s_wall": made_wall,
        "plant_steps_per_s": plant_rate, "plant_steps_per_s_wall": plant_wall,
        "ratio_env_to_plant": env_rate / plant_rate,
        "ratio_made_to_env": made_rate / env_rate,
    }
    if plant == "twin":
        out["real_time_factor"] = env_rate * env.plant.sample_period
    env.close()
    made.close()
    return out


def bench_env(samples: int = 2000, seed: int = 0, vector_steps: dict[str, int] | None = None) -> dict[str, Any]:
    """Both plants, then the native vector env (benchmarks/vector.py, ``vector_steps`` per plant); see
    the module docstrings."""
    from benchmarks.vector import bench_vector

    res: dict[str, Any] = {p: bench_plant(p, samples, seed) for p in PLANTS}
    res["cc_to_twin_env_steps"] = res["cc"]["env_steps_per_s"] / res["twin"]["env_steps_per_s"]
    res["samples"] = samples
    res["timing"] = "process CPU time of single-threaded loops, fastest of 3 (= wall time on a dedicated core); *_wall: wall time"
    res.update(bench_vector(vector_steps, seed))
    return res
