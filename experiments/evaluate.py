"""`bha evaluate LEARNER.npz --plant cc --targets FILE.npy --json [--feedback]`.

Evaluates a saved learner (written by `bha babble`) on any Cartesian targets (N x 3, metres):
feedforward q* = g(psi(x*)) held 20 s (Sec. IV-A), or the Cartesian feedback protocol of
Sec. IV-C with ``--feedback`` (5 s feedforward + 15 s feedback at the plant's rate, gain --alpha).
Without ``--targets`` the learner's own grid (stored in the npz) is used.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from learning.evaluation import evaluate
from learning.feedback import FeedbackConfig, run_feedback
from learning.llm import LocalLinearMap
from learning.metrics import failure_correlation
from learning.workspace import GridSpec, target_grid


def load_targets(path: Path) -> np.ndarray:
    """(N, 3) Cartesian targets [m] from a .npy file (no pickle)."""
    try:
        x = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise ValueError(f"--targets: cannot read {path} as .npy ({exc})") from None
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != 3 or x.shape[0] < 1 or not np.all(np.isfinite(x)):
        raise ValueError(f"--targets: need a finite (N, 3) array in metres, got shape {x.shape}")
    return x


def evaluate_learner(
    learner_path: Path,
    plant_name: str = "cc",
    targets: np.ndarray | None = None,
    feedback: bool = False,
    alpha: float = FeedbackConfig().alpha,
    seed: int = 0,
) -> dict[str, Any]:
    """Evaluate the learner at ``learner_path`` on a fresh plant; JSON-ready summary."""
    from experiments.plants import make_plant

    learner = LocalLinearMap.load(learner_path)
    if targets is None:
        meta = LocalLinearMap.load_meta(learner_path)
        if "grid_radii" not in meta:
            raise ValueError(f"--targets: required, {learner_path} stores no grid")
        targets = target_grid(GridSpec(tuple(meta["grid_radii"]), tuple(meta["grid_polar"])))  # type: ignore[arg-type]
    plant = make_plant(plant_name, seed=seed)
    plant.reset()
    if feedback:
        fb = run_feedback(learner, plant, targets, replace(FeedbackConfig(), alpha=alpha), batch=(plant_name == "cc"))
        r = fb.reached
        extra: dict[str, Any] = {"diverged": int(fb.diverged.sum()), "alpha": alpha, "steps": fb.steps}
    else:
        r = evaluate(learner, plant, targets)
        extra = {}
    e = np.linalg.norm(r.x - r.x_star, axis=1)
    c = failure_correlation(r.x_star, r.x, r.q_star, r.q)
    return {
        "mean_m": float(e.mean()),
        "median_m": float(np.median(e)),
        "max_m": float(e.max()),
        "failure_corr": None if not np.isfinite(c) else c,
        **extra,
        "errors_m": [float(v) for v in e],
    }


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("learner", type=Path, help="learner npz written by `bha babble`")
    parser.add_argument("--plant", default="cc", choices=("cc", "twin"), help="plant to evaluate on")
    parser.add_argument("--targets", type=Path, default=None, help=".npy file with (N, 3) targets [m] (default: the learner's grid)")
    parser.add_argument("--feedback", action="store_true", help="use the Sec. IV-C feedback protocol")
    parser.add_argument("--alpha", type=float, default=FeedbackConfig().alpha, help="feedback gain (paper 0.02)")
    parser.add_argument("--seed", type=int, default=0, help="plant seed (noise)")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")


def run(args: argparse.Namespace) -> int:
    targets = load_targets(args.targets) if args.targets is not None else None
    res = evaluate_learner(args.learner, args.plant, targets, args.feedback, args.alpha, args.seed)
    if args.json:
        print(json.dumps(res))
    else:
        for k in ("mean_m", "median_m", "max_m", "failure_corr", "diverged"):
            if k in res:
                print(f"{k:>14}: {res[k]}")
    return 0
