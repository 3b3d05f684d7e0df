"""`bha evaluate LEARNER.npz --plant cc --targets FILE.npy --json [--feedback]`.

Evaluates a saved learner (written by `bha babble`) on any Cartesian targets (N x 3, metres):
feedforward q* = g(psi(x*)) held 20 s (Sec. IV-A), or the Cartesian feedback protocol of
Sec. IV-C with ``--feedback`` (5 s feedforward + 15 s feedback at the plant's rate, gain --alpha).
Without ``--targets`` the learner's own grid (stored in the npz) is used.

Targets farther from the base than the trunk's greatest reach (bha.twin.reach, 1.01 m) cannot be
reached by any posture: they are evaluated like the others, counted as ``unreachable_targets`` in the
result and announced by a warning on stderr. ``--out DIR`` makes DIR a run folder of its own
(bha.experiments.run_summary): config.json naming the learner and targets files with their SHA-256, the
result in evaluation.json, the errors' histogram beside the targets and reached positions in 3-D
(errors.png), and report.md / report.html with the key numbers against the paper's Table III.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from bha.learning.evaluation import evaluate
from bha.learning.feedback import FeedbackConfig, run_feedback
from bha.learning.llm import LocalLinearMap
from bha.learning.metrics import failure_correlation
from bha.learning.workspace import GridSpec, target_grid


@dataclass(frozen=True)
class EvaluateConfig:
    """What `bha evaluate` does: the learner file on a plant, on the targets of a file ("" = the learner's grid)."""

    learner: str
    plant: str = "cc"
    targets: str = ""
    feedback: bool = False
    alpha: float = FeedbackConfig().alpha
    seed: int = 0
    twin_params: str = ""


def evaluate_learner(
    learner_path: Path,
    plant_name: str = "cc",
    targets: np.ndarray | None = None,
    feedback: bool = False,
    alpha: float = FeedbackConfig().alpha,
    seed: int = 0,
    twin_params: Path | None = None,
) -> dict[str, Any]:
    """Evaluate the learner at ``learner_path`` on a fresh plant (the twin with the parameter file
    ``twin_params``, named with its SHA-256 in the summary); JSON-ready summary."""
    return _evaluate(learner_path, plant_name, targets, feedback, alpha, seed, twin_params)[0]


def _evaluate(learner_path: Path, plant_name: str, targets: np.ndarray | None, feedback: bool, alpha: float, seed: int,
              twin_params: Path | None) -> tuple[dict[str, Any], Any]:
    """(the summary of :func:`evaluate_learner`, the Reached it comes from)."""
    from bha.twin.plants import make_plant

    from bha.learning.range_aware import load_deployed

    learner = load_deployed(learner_path)  # a range-aware learner file deploys its corrected commands
    if targets is None:
        meta = LocalLinearMap.load_meta(learner_path)
        if "grid_radii" not in meta:
            raise ValueError(f"--targets: required, {learner_path} stores no grid")
        targets = target_grid(GridSpec(tuple(meta["grid_radii"]), tuple(meta["grid_polar"])))  # type: ignore[arg-type]
    plant = make_plant(plant_name, seed=seed, **({"params": twin_params} if twin_params is not None else {}))
    plant.reset()
    if feedback:
        fb = run_feedback(learner, plant, targets, replace(FeedbackConfig(), alpha=alpha), batch=(plant_name == "cc"))
        r = fb.reached
        extra: dict[str, Any] = {"diverged": int(fb.diverged.sum()), "alpha": alpha, "steps": fb.steps}
    else:
        r = evaluate(learner, plant, targets)
        extra = {}
    from bha.experiments.engine.run_folder import input_record
    from bha.twin.reach import beyond_reach, max_reach

    e = np.linalg.norm(r.x - r.x_star, axis=1)
    c = failure_correlation(r.x_star, r.x, r.q_star, r.q)
    reach = max_reach()
    return {
        "mean_m": float(e.mean()),
        "median_m": float(np.median(e)),
        "max_m": float(e.max()),
        "failure_corr": None if not np.isfinite(c) else c,
        **extra,
        "n": int(len(targets)),
        "unreachable_targets": int(beyond_reach(targets, reach).sum()),
        "max_reach_m": reach,
        "errors_m": [float(v) for v in e],
        **({"inputs": input_record({"twin_params": twin_params})} if twin_params is not None else {}),
    }, r


def run_evaluation(config: EvaluateConfig, targets: np.ndarray | None = None, out: Path | None = None) -> dict[str, Any]:
    """:func:`evaluate_learner` of ``config`` on ``targets`` (None: the learner's grid; else the array read from
    ``config.targets``); with ``out``, into that run folder (see the module docstring)."""
    twin_params = Path(config.twin_params) if config.twin_params else None
    run = lambda: _evaluate(Path(config.learner), config.plant, targets, config.feedback, config.alpha, config.seed, twin_params)  # noqa: E731
    if out is None:
        return run()[0]
    from bha.experiments.evaluate_report import write_outputs
    from bha.experiments.run_summary import one_run

    inputs = {"learner": config.learner, "targets": config.targets or None, "twin_params": twin_params}
    with one_run(out, asdict(config), "evaluate", inputs):
        result, reached = run()
        write_outputs(out, config, result, reached)
    return result


