"""A babble trial's result: the curves and final numbers (TrialResult), their exact state round trip,
the held-out and feedback summaries, and the summary and table over trials."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bha.learning.evaluation import Reached
from bha.learning.feedback import FeedbackConfig, run_feedback
from bha.learning.metrics import performance
from bha.learning.plant import Plant


@dataclass
class TrialResult:
    """Curves and final numbers of one trial (all distances in metres)."""

    seed: int
    samples: list[int]
    mean: list[float]
    median: list[float]
    max: list[float]
    angular: list[float]
    radial: list[float]
    failure_corr: list[float]
    prototypes: list[int]
    errors: list[NDArray[np.float64]]  # per-target errors at each evaluation
    heldout: dict[str, float | None] = field(default_factory=dict)  # "inside_mean_m", ... (feedforward, final g)
    feedback: dict[str, Any] | None = None
    feedback_by_alpha: dict[str, dict[str, Any]] = field(default_factory=dict)
    learner_path: str | None = None
    wall_s: float = 0.0
    saturated_fraction: float = 0.0
    history_x: NDArray[np.float64] | None = None
    range_aware: dict[str, int] | None = None  # the deployed map's counters over the held-out sets and feedback (bha.learning.range_aware)

    def to_json(self) -> dict[str, Any]:
        def f(v: float | None) -> float | None:
            return None if v is None or not np.isfinite(v) else float(v)

        last3 = lambda a: f(float(np.mean(a[-3:]))) if a else None  # noqa: E731
        return {
            "seed": self.seed,
            "samples": self.samples,
            "mean_m": [f(v) for v in self.mean],
            "median_m": [f(v) for v in self.median],
            "max_m": [f(v) for v in self.max],
            "angular_m": [f(v) for v in self.angular],
            "radial_m": [f(v) for v in self.radial],
            "feedback": self.feedback,
            "feedback_by_alpha": self.feedback_by_alpha,
            "failure_corr": f(self.failure_corr[-1]) if self.failure_corr else None,
            "failure_corr_curve": [f(v) for v in self.failure_corr],
            **{f"heldout_{k}": f(v) for k, v in self.heldout.items()},
            "heldout_mean_m": f(self.heldout.get("inside_mean_m")),  # = heldout_inside_mean_m (older reports read it)
            "last3_mean_m": last3(self.mean),
            "last3_median_m": last3(self.median),
            "prototypes": self.prototypes,
            "saturated_fraction": self.saturated_fraction,
            **({"range_aware": self.range_aware} if self.range_aware is not None else {}),
            "learner": self.learner_path,
            "wall_s": self.wall_s,
        }


def heldout_errors(r: Reached) -> NDArray[np.float64]:
    """(N,) Cartesian errors ||x - x*|| [m] of an evaluation."""
    return np.linalg.norm(r.x - r.x_star, axis=1)


def error_stats(name: str, e: NDArray[np.float64]) -> dict[str, float]:
    """{name_mean_m, name_median_m, name_max_m} of errors e (N,) [m]."""
    return {f"{name}_mean_m": float(e.mean()), f"{name}_median_m": float(np.median(e)), f"{name}_max_m": float(e.max())}


def feedback_summary(learner, plant: Plant, targets: NDArray[np.float64], central: NDArray[np.bool_], config: FeedbackConfig, batch: bool | None,
                     heldout: dict[str, NDArray[np.float64]] | None = None) -> dict[str, Any]:
    """Run the Sec. IV-C protocol on the targets (and on each held-out set) and summarise it (JSON-ready)."""
    fb = run_feedback(learner, plant, targets, config, batch=batch)
    pf = performance(fb.reached.x_star, fb.reached.x, fb.reached.q_star, fb.reached.q, central)
    ff = performance(fb.feedforward.x_star, fb.feedforward.x, fb.feedforward.q_star, fb.feedforward.q, central)
    d = pf.to_dict()
    held: dict[str, Any] = {}
    for name, xs in (heldout or {}).items():
        r = run_feedback(learner, plant, xs, config, batch=batch)
        held.update(error_stats(f"heldout_{name}", heldout_errors(r.reached)))
        held[f"heldout_{name}_diverged"] = int(r.diverged.sum())
    return {
        "mean_m": d["mean_m"],
        "median_m": d["median_m"],
        "max_m": d["max_m"],
        "failure_corr": d["failure_corr"],
        "diverged": int(fb.diverged.sum()),
        "alpha": config.alpha,
        "steps": fb.steps,
        "feedforward_mean_m": ff.mean,
        **held,
        "errors_m": d["errors_m"],
    }


_RESULT_ARRAYS = ("samples", "mean", "median", "max", "angular", "radial", "failure_corr", "prototypes")


_RESULT_FORMAT = "bha-trial-result-v1"


def result_state(res: TrialResult) -> dict[str, Any]:
    """A TrialResult as a state dict (arrays + JSON scalars, bha.learning.state): exact round trip."""
    from bha.experiments.engine.results import to_jsonable

    k = len(res.errors[0]) if res.errors else 0
    return {
        "format": _RESULT_FORMAT,
        "seed": int(res.seed),
        **{name: np.array(getattr(res, name), dtype=np.int64 if name in ("samples", "prototypes") else np.float64) for name in _RESULT_ARRAYS},
        "errors": np.array(res.errors, dtype=np.float64).reshape(len(res.errors), k),
        "heldout": to_jsonable(res.heldout),
        "feedback": to_jsonable(res.feedback),
        "feedback_by_alpha": to_jsonable(res.feedback_by_alpha),
        "learner_path": res.learner_path,
        "wall_s": float(res.wall_s),
        "saturated_fraction": float(res.saturated_fraction),
        "history_x": None if res.history_x is None else np.asarray(res.history_x, dtype=np.float64),
        "range_aware": res.range_aware,
    }


def result_from_state(st: dict[str, Any]) -> TrialResult:
    """Inverse of :func:`result_state`."""
    from bha.learning.state import require

    require(st, ("format", "seed", "errors", *_RESULT_ARRAYS), "TrialResult")
    if st["format"] != _RESULT_FORMAT:
        raise ValueError(f"resume: not a {_RESULT_FORMAT} result (format {st['format']!r})")
    lists = {name: [v.item() for v in np.asarray(st[name])] for name in _RESULT_ARRAYS}
    res = TrialResult(int(st["seed"]), errors=[row.copy() for row in np.asarray(st["errors"], dtype=np.float64)], **lists)
    res.heldout = dict(st.get("heldout") or {})
    res.feedback = st.get("feedback")
    res.feedback_by_alpha = dict(st.get("feedback_by_alpha") or {})
    res.learner_path = st.get("learner_path")
    res.wall_s = float(st.get("wall_s", 0.0))
    res.saturated_fraction = float(st.get("saturated_fraction", 0.0))
    h = st.get("history_x")
    res.history_x = None if h is None else np.asarray(h, dtype=np.float64)
    ra = st.get("range_aware")
    res.range_aware = None if ra is None else {k: int(v) for k, v in ra.items()}
    return res


def summarise(results: list[TrialResult]) -> dict[str, Any]:
    """Mean and spread over trials of the final numbers and of the mean over the last 3 evaluations."""

    def stats(vals: list[float | None]) -> dict[str, float | None]:
        v = np.array([x for x in vals if x is not None and np.isfinite(x)], dtype=float)
        if v.size == 0:
            return {"mean": None, "min": None, "max": None, "std": None}
        return {"mean": float(v.mean()), "min": float(v.min()), "max": float(v.max()), "std": float(v.std())}

    j = [r.to_json() for r in results]
    return {
        "final_mean_m": stats([t["mean_m"][-1] for t in j]),
        "final_median_m": stats([t["median_m"][-1] for t in j]),
        "final_max_m": stats([t["max_m"][-1] for t in j]),
        "last3_mean_m": stats([t["last3_mean_m"] for t in j]),
        "last3_median_m": stats([t["last3_median_m"] for t in j]),
        "initial_mean_m": stats([t["mean_m"][0] for t in j]),
        "angular_first_eval_m": stats([t["angular_m"][1] if len(t["angular_m"]) > 1 else None for t in j]),
        "angular_final_m": stats([t["angular_m"][-1] for t in j]),
        "radial_final_m": stats([t["radial_m"][-1] for t in j]),
        "failure_corr": stats([t["failure_corr"] for t in j]),
        "heldout_mean_m": stats([t["heldout_mean_m"] for t in j]),
        **{f"heldout_{h}_{k}_m": stats([t.get(f"heldout_{h}_{k}_m") for t in j]) for h in ("inside", "outside") for k in ("mean", "median", "max")},
        **{f"feedback_heldout_{h}_{k}_m": stats([(t["feedback"] or {}).get(f"heldout_{h}_{k}_m") for t in j]) for h in ("inside", "outside") for k in ("mean", "median", "max")},
        "feedback_mean_m": stats([t["feedback"]["mean_m"] if t["feedback"] else None for t in j]),
        "feedback_median_m": stats([t["feedback"]["median_m"] if t["feedback"] else None for t in j]),
        "feedback_failure_corr": stats([t["feedback"]["failure_corr"] if t["feedback"] else None for t in j]),
        "feedback_diverged": stats([t["feedback"]["diverged"] if t["feedback"] else None for t in j]),
        **{f"feedback_heldout_{h}_diverged": stats([(t["feedback"] or {}).get(f"heldout_{h}_diverged") for t in j]) for h in ("inside", "outside")},
        **{
            f"feedback_alpha_{a}_{k}": stats([t["feedback_by_alpha"][a][k] for t in j])
            for a in (j[0]["feedback_by_alpha"] if j else {})
            for k in ("mean_m", "median_m", "failure_corr")
        },
    }


def table(results: list[TrialResult]) -> str:
    """Human-readable table (Table III layout plus curves' last-3 means)."""
    lines = [
        "trial seed |  init  | final mean median  max | last3 mean median | angular@1st final | radial final |  C    | held-out in  out | fb mean median  C     div | fb held-out in  out",
    ]
    for i, r in enumerate(results):
        j = r.to_json()
        fb = j["feedback"] or {}

        def c(v: float | None) -> str:
            return "   -  " if v is None else f"{v * 100:6.2f}"

        def n(v: float | None) -> str:
            return "  -  " if v is None else f"{v:5.2f}"

        lines.append(
            f"{i:5d} {r.seed:4d} | {c(j['mean_m'][0])} | {c(j['mean_m'][-1])} {c(j['median_m'][-1])} {c(j['max_m'][-1])} |"
            f" {c(j['last3_mean_m'])} {c(j['last3_median_m'])} | {c(j['angular_m'][1] if len(j['angular_m']) > 1 else None)} {c(j['angular_m'][-1])} |"
            f" {c(j['radial_m'][-1])} | {n(j['failure_corr'])} | {c(j.get('heldout_inside_mean_m'))} {c(j.get('heldout_outside_mean_m'))} |"
            f" {c(fb.get('mean_m'))} {c(fb.get('median_m'))} {n(fb.get('failure_corr'))} {fb.get('diverged', '-')} |"
            f" {c(fb.get('heldout_inside_mean_m'))} {c(fb.get('heldout_outside_mean_m'))}"
        )
    lines.append("(distances in cm; C = failure correlation eq. 10; fb = Cartesian feedback, Sec. IV-C; held-out: mean over the"
                 " targets file's inside / outside sets)")
    return "\n".join(lines)
