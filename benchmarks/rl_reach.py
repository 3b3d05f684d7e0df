"""An RL baseline on BHAReach-v0 beside goal babbling: Stable-Baselines3 SAC + HER (or PPO), then the final
distance on the packaged targets.

    python -m benchmarks.rl_reach --algo sac-her --steps 30000 --plant cc --json [--out FILE.json]
    python -m benchmarks.rl_reach --quick          # a few hundred steps, tiny networks: a smoke run

Needs the ``rl`` extra (stable-baselines3; install CPU torch first, ``pip install torch==2.13.0`` here,
or pip may take a CUDA build of several GB).

Training: ``--steps`` env steps (= robot samples, 0.2 s each at 5 Hz: ``robot_time_s`` in the result) on
``gymnasium.make("BHAReach-v0", plant=...)`` (the continuing task, ``terminate_on_success=False``, so HER's
stored dones hold for relabelled goals; the registry's 100-step limit). SB3 takes its own VecEnv, not a
``gymnasium.vector.VectorEnv``, so training runs ``--envs`` single envs in SB3's DummyVecEnv (SB3 finds
``compute_reward`` through the wrappers with ``get_wrapper_attr``).

Evaluation, where the native vector env serves: one BHAReachVectorEnv of K envs, env k aimed at target k
of X* (K = 120, models/targets.json) and, as a second set, of the 1000 held-out ``inside`` targets, the
deterministic policy for the episode's 100 steps; the final palm-target distance per target. The same
X* and held-out set as the goal-babbling learner's evaluations (docs/RESULTS.md).
Result: ``final_mean_m``, ``final_median_m``, ``success_rate`` (final distance < 1 cm on X*),
``heldout_inside_mean_m``, ``wall_s`` (training + evaluation), ``train_s``, and the settings. SB3's own
``check_env`` runs on the env first (on ``env.unwrapped``: on the made env it calls ``compute_reward`` on
the outer TimeLimit, which Gymnasium >= 1.0 wrappers do not forward; see docs/USAGE.md).
"""

from __future__ import annotations

import sys
import time
from typing import Any

import numpy as np

from bha.experiments.cli import checks as c
from bha.experiments.cli.output import print_result

ALGOS = ("sac-her", "ppo")
PLANTS = ("cc", "twin")
QUICK = {"steps": 300, "eval_targets": 8, "heldout_targets": 8, "episode_steps": 25}


def _settings(args: Any) -> dict[str, Any]:
    s = {"algo": args.algo, "plant": args.plant, "steps": args.steps, "envs": args.envs, "seed": args.seed,
         "episode_steps": args.episode_steps, "eval_targets": None, "heldout_targets": None, "quick": args.quick}
    if args.quick:
        s.update(QUICK)
    return s


def _model(algo: str, env: Any, seed: int, quick: bool) -> Any:
    """SAC + HER with the rl-zoo's goal-env settings (gamma 0.95, tau 0.05, lr 1e-3, 'future' goals), or
    PPO with SB3's defaults; tiny networks and batches in quick mode (a smoke run, not a result)."""
    from stable_baselines3 import PPO, SAC, HerReplayBuffer

    net = [16, 16] if quick else [256, 256]
    if algo == "sac-her":
        return SAC("MultiInputPolicy", env, seed=seed, learning_rate=1e-3, gamma=0.95, tau=0.05,
                   batch_size=32 if quick else 256, buffer_size=1_000_000, learning_starts=50 if quick else 1000,
                   replay_buffer_class=HerReplayBuffer,
                   replay_buffer_kwargs={"n_sampled_goal": 4, "goal_selection_strategy": "future"},
                   policy_kwargs={"net_arch": net}, device="cpu", verbose=0)
    n_steps = 64 if quick else 2048 // env.num_envs
    return PPO("MultiInputPolicy", env, seed=seed, n_steps=n_steps, batch_size=64, policy_kwargs={"net_arch": net},
               device="cpu", verbose=0)


def evaluate(model: Any, plant: str, targets: np.ndarray, episode_steps: int) -> np.ndarray:
    """Final distance [m] per target: the deterministic policy on a native vector env of len(targets) envs."""
    from bha.gym.vector_env import BHAReachVectorEnv

    env = BHAReachVectorEnv(num_envs=len(targets), plant=plant)  # no time limit: exactly episode_steps steps
    obs, info = env.reset(seed=0, options={"target": targets})
    for _ in range(episode_steps):
        action, _ = model.predict(obs, deterministic=True)
        obs, _, _, _, info = env.step(action)
    env.close()
    return np.asarray(info["distance"], dtype=np.float64)


def run(algo: str, plant: str, steps: int, envs: int = 1, seed: int = 0, episode_steps: int = 100,
        eval_targets: int | None = None, heldout_targets: int | None = None, quick: bool = False) -> dict[str, Any]:
    """Train and evaluate (see the module docstring); ``eval_targets`` / ``heldout_targets``: the first so
    many of each set (None: all)."""
    import bha.gym as bha_gym  # noqa: F401 - registers BHAReach-v0
    import gymnasium
    import torch
    from bha.learning.targets import load_targets
    from stable_baselines3.common.env_checker import check_env
    from stable_baselines3.common.env_util import make_vec_env

    torch.set_num_threads(1)  # one core per run: the shared 2-core machine, and the same numbers on any
    check_env(gymnasium.make("BHAReach-v0", plant=plant).unwrapped)
    t0 = time.perf_counter()
    vec = make_vec_env("BHAReach-v0", n_envs=envs, seed=seed, env_kwargs={"plant": plant, "max_episode_steps": episode_steps})
    model = _model(algo, vec, seed, quick)
    model.learn(total_timesteps=steps)
    train_s = time.perf_counter() - t0
    sets = load_targets()
    grid = evaluate(model, plant, sets.targets[:eval_targets], episode_steps)
    inside = evaluate(model, plant, sets.inside[:heldout_targets], episode_steps)
    vec.close()
    sample_period = 0.2
    return {
        "algo": algo, "plant": plant, "steps": steps, "envs": envs, "seed": seed, "episode_steps": episode_steps,
        "robot_time_s": steps * sample_period,
        "final_mean_m": float(grid.mean()), "final_median_m": float(np.median(grid)),
        "success_rate": float(np.mean(grid < 0.01)), "targets": len(grid),
        "heldout_inside_mean_m": float(inside.mean()), "heldout_targets": len(inside),
        "train_s": train_s, "wall_s": time.perf_counter() - t0,
        "versions": {"stable_baselines3": _version("stable_baselines3"), "torch": torch.__version__},
    }


def _version(name: str) -> str:
    from importlib.metadata import version

    return version(name.replace("_", "-"))


def main(argv: list[str] | None = None) -> int:
    parser = c.Parser(prog="python -m benchmarks.rl_reach", description=__doc__.splitlines()[0])
    parser.add_argument("--algo", choices=ALGOS, default="sac-her", help="SB3 algorithm")
    parser.add_argument("--plant", choices=PLANTS, default="cc", help="plant behind BHAReach-v0")
    parser.add_argument("--steps", type=c.positive_int, default=30_000, help="training env steps (= robot samples)")
    parser.add_argument("--envs", type=c.positive_int, default=1, help="training envs in SB3's DummyVecEnv")
    parser.add_argument("--episode-steps", type=c.positive_int, default=100, help="steps per episode (training and evaluation)")
    parser.add_argument("--seed", type=c.seed, default=0, help="seed of SB3 and of the training envs")
    parser.add_argument("--quick", action="store_true", help=f"smoke run: {QUICK}, tiny networks (overrides those options)")
    parser.add_argument("--out", type=c.output_file, default=None, metavar="FILE.json", help="also write the result there")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    args = parser.parse_args(argv)
    if args.envs > 1 and args.algo == "sac-her":
        parser.error("--envs: SAC + HER here trains on one env (its replay ratio is per env step); use --algo ppo for more")
    try:
        import gymnasium  # noqa: F401
        import stable_baselines3  # noqa: F401
    except ImportError as exc:
        print(f"{parser.prog}: error: needs the rl extra ({exc.name} is missing): pip install '.[rl]'", file=sys.stderr)
        return 2
    s = _settings(args)
    result = run(s["algo"], s["plant"], s["steps"], s["envs"], s["seed"], s["episode_steps"], s["eval_targets"],
                 s["heldout_targets"], s["quick"])
    result["command"] = " ".join(["python -m benchmarks.rl_reach", *(argv if argv is not None else sys.argv[1:])])
    result["quick"] = bool(args.quick)
    if args.out is not None:
        from bha.io import atomic_write_json

        atomic_write_json(args.out, result)
    print_result(result, args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
