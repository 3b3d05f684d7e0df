"""``python -m benchmarks.randomize [--draws K] [--json]``: what domain randomisation costs a reset of BHAReach-v0.

A randomised episode's twin is a new model (bha.twin.uncertain.draw: the section, walls, wrist and
folds change the MJCF and its home equilibrium), so its reset compiles one. Timed on the twin, wall
time, median of ``draws`` seeded resets:

* reset_nominal_s: ``reset()`` without randomisation (the plant back home);
* reset_randomize_s: ``reset(options={"randomize": True})``;
* reset_runtime_s: ``reset(options={"randomize": "runtime"})`` (the 12 parameters that need no model);
* of it compile_s: the new model alone (bha.twin.uncertain.variant_model: build_spec, the home and
  relaxed equilibria, mj_compile), and
  plant_s: the TwinPlant around it (sensors, controller, chambers, first reset);
* episode_s: the 100 steps of one episode (random length actions), for scale;
* vector_reset_randomize_s: a 4-env vector env's ``reset(options={"randomize": True})`` (4 draws).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from typing import Any

import numpy as np


def _median(fn: Any, k: int) -> float:  # noqa: ANN401 - a callable of the draw index
    times = []
    for i in range(k):
        t0 = time.perf_counter()
        fn(i)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def bench_randomize(draws: int = 5) -> dict[str, Any]:
    from bha.gym.env import BHAReachEnv
    from bha.gym.vector_env import BHAReachVectorEnv
    from bha.twin.twin import TwinPlant
    from bha.twin.uncertain import factors, perturbed, variant_model

    env = BHAReachEnv()
    env.reset(seed=0)
    out: dict[str, Any] = {"draws": draws}
    out["reset_nominal_s"] = _median(lambda i: env.reset(seed=i), draws)
    out["reset_randomize_s"] = _median(lambda i: env.reset(seed=i, options={"randomize": True}), draws)
    out["reset_runtime_s"] = _median(lambda i: env.reset(seed=i, options={"randomize": "runtime"}), draws)
    names, base = factors(), env.nominal_plant
    variants = [perturbed(np.random.default_rng(i).uniform(0, 1, len(names)), names) for i in range(draws)]
    models: list[Any] = []
    out["compile_s"] = _median(lambda i: models.append(variant_model(variants[i][0], base.geometry)), draws)
    out["plant_s"] = _median(lambda i: TwinPlant(config=variants[i][0], controller=variants[i][1], noise=variants[i][2],
                                                 model=models[i]), draws)
    actions = np.random.default_rng(0).uniform(-1, 1, (100, 9)).astype(np.float32)

    def episode(i: int) -> None:
        env.reset(seed=i)
        for a in actions:
            env.step(a)

    out["episode_s"] = _median(episode, max(1, draws // 2))
    vec = BHAReachVectorEnv(num_envs=4)
    out["vector_reset_randomize_s"] = _median(lambda i: vec.reset(seed=4 * i, options={"randomize": True}), max(1, draws // 2))
    out["reset_randomize_to_episode"] = out["reset_randomize_s"] / out["episode_s"]
    out["timing"] = "wall time, median of the draws, on whatever else the machine runs"
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--draws", type=int, default=5, help="seeded resets per timing (default 5)")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    args = parser.parse_args()
    if args.draws < 1:
        parser.error(f"--draws: need an integer >= 1, got {args.draws}")
    res = bench_randomize(args.draws)
    print(json.dumps(res, indent=1) if args.json else "\n".join(f"{k}: {v:.4g}" if isinstance(v, float) else f"{k}: {v}" for k, v in res.items()))


if __name__ == "__main__":
    main()
