"""The number to beat on BHAReach-v0: the goal-babbling baseline (bha.gym.baseline) over seeded episodes.

    python -m studies.env_baseline --episodes 100 --json

Episode i of a plant is ``env.reset(seed=SEED + i)`` on ``gymnasium.make("BHAReach-v0", plant=..., terminate_on_success=True)``
(success ends the episode, as when these numbers were measured) with default settings (target drawn from X*, 1 cm tolerance, 100 steps), run until it terminates or
is truncated. Per plant: the success rate (terminated within the tolerance), the final palm-target
distance (mean, median, max; at termination or truncation), the mean steps of the successful
episodes, how many succeeded already within the feedforward hold (the first 5 s), the mean return and
how many feedback loops diverged. Needs the ``gym`` extra.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from bha.experiments.cli import checks as c
from bha.experiments.cli.output import print_result

PLANTS = ("twin", "cc")


def run_episodes(plant: str, episodes: int, seed: int = 0, learner: Path | None = None) -> dict[str, Any]:
    """The baseline on ``episodes`` seeded episodes of ``plant``; see the module docstring."""
    import bha.gym as bha_gym  # noqa: F401 - registers BHAReach-v0 where no installed hook did
    import gymnasium
    from bha.gym.baseline import FeedbackPolicy, baseline_learner_path
    from bha.learning.llm import LocalLinearMap

    path = learner if learner is not None else baseline_learner_path(plant)
    env = gymnasium.make("BHAReach-v0", plant=plant, terminate_on_success=True)
    policy = FeedbackPolicy(LocalLinearMap.load(path), env)
    success, final, steps, returns, diverged = [], [], [], [], 0
    t0 = time.perf_counter()
    for i in range(episodes):
        obs, info = env.reset(seed=seed + i)
        policy.reset(obs)
        total, n, done = 0.0, 0, False
        while not done:
            obs, reward, terminated, truncated, info = env.step(policy(obs))
            total += float(reward)
            n += 1
            done = terminated or truncated
        success.append(bool(terminated))
        final.append(info["distance"])
        steps.append(n)
        returns.append(total)
        diverged += policy.diverged
    env.close()
    final_m, steps_a = np.array(final), np.array(steps)
    ok = np.array(success)
    return {
        "episodes": episodes,
        "success_rate": float(ok.mean()),
        "final_distance_mean_m": float(final_m.mean()),
        "final_distance_median_m": float(np.median(final_m)),
        "final_distance_max_m": float(final_m.max()),
        "steps_to_success_mean": float(steps_a[ok].mean()) if ok.any() else None,
        "success_in_feedforward": int(np.sum(ok & (steps_a <= policy.feedforward_steps))),
        "return_mean": float(np.mean(returns)),
        "diverged": int(diverged),
        "learner": str(path),
        "wall_s": time.perf_counter() - t0,
    }


def main(argv: list[str] | None = None) -> int:
    parser = c.Parser(prog="python -m studies.env_baseline", description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=c.positive_int, default=100, help="seeded episodes per plant")
    parser.add_argument("--seed", type=c.seed, default=0, help="seed of the first episode (episode i uses seed + i)")
    parser.add_argument("--plant", choices=PLANTS, nargs="+", default=list(PLANTS), help="plants to run")
    parser.add_argument("--learner", type=c.learner_file, default=None, metavar="LEARNER.npz",
                        help="learner npz instead of the shipped baseline of each plant (models/baseline_PLANT.npz)")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    args = parser.parse_args(argv)
    try:
        import gymnasium  # noqa: F401
    except ImportError:
        print(f"{parser.prog}: error: needs gymnasium: pip install '.[gym]'", file=sys.stderr)
        return 2
    result: dict[str, Any] = {"seed": args.seed, "command": " ".join(["python -m studies.env_baseline", *(argv if argv is not None else sys.argv[1:])])}
    for plant in args.plant:
        result[plant] = run_episodes(plant, args.episodes, args.seed, args.learner)
    print_result(result, args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
