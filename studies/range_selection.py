"""Choosing the learner and the range-aware settings on seeds that are not reported (issue 23).

    python -m studies.range_selection --seeds 5 6 7 --out results/range_selection [--workers 2] [--json]

Stage 1, the learner: for each learner of ``LEARNERS`` (RLS with forgetting beta, parameter averaging off
or over the last 10 %) and each seed, 90 000 samples of goal babbling on the CC plant; the deployed
range-aware learner (default settings) is saved at 30 000 and 90 000 samples (no evaluation in between,
so the babbling is not the same as in ``bha babble``, whose evaluations re-settle the plant).
A learner whose two files are already in ``--out`` is not babbled again (a resumed selection).
Stage 2, the deployment: the stage-1 winner's files re-deployed with ``DEFAULT`` (stage 1's score) and each
of ``SETTINGS``, one change from it at a time (damping 0.01 or 0.1, trust radius 1.0, one Gauss-Newton
step); the hull shrink is irrelevant on the noise-free CC plant, whose length spread is 0, and is set from
the twin (learning/README.md).

Every candidate is scored on the targets file (models/targets.json): the mean error on X* at 30k and 90k,
the held-out ``outside`` set at 90k, and the Sec. IV-C feedback protocol on X* at 90k (diverged targets).
The score is mean_90k / 0.6 cm + mean_30k / 1.5 cm + outside_90k / 1.0 cm (each contract number of the
issue over its goal; lower is better), among candidates whose feedback diverges on no more targets
(summed over the seeds) than the same learner's plain map g. The reported seeds (10-14) are never used.
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

# kept small: a range-aware score costs ~17 CPU s (the feedback protocol's corrected commands), and the machine is shared
LEARNERS = [dict(regressor="rls", rls_forgetting=b, average=a) for b in (0.97, 0.99) for a in (None, 0.1)]
DEFAULT = dict(damping=0.03, trust=0.5, iterations=2, neighbours=300)  # RangeAwareSettings' (stage 1 scores it)
SETTINGS = [{**DEFAULT, **change} for change in (dict(damping=0.01), dict(damping=0.1), dict(trust=1.0), dict(iterations=1))]
POINTS = (30_000, 90_000)
GOALS = {"mean_30k_m": 0.015, "mean_90k_m": 0.006, "outside_90k_m": 0.010}


def babble(learner: dict[str, Any], seed: int, folder: str) -> dict[str, str]:
    """Stage 1 for one learner and seed: the deployed learner files at ``POINTS`` (module docstring)."""
    from bha.experiments.engine.runner import one_blas_thread
    from bha.experiments.targets import targets_path
    from bha.learning.goal_babbling import BabblingConfig, GoalBabbler
    from bha.learning.targets import load_targets
    from bha.learning.workspace import psi
    from bha.twin.cc_plant import CCPlant

    @one_blas_thread
    def run() -> dict[str, str]:
        X = load_targets(targets_path()).targets
        b = GoalBabbler(CCPlant(seed=seed), psi(X), BabblingConfig(range_aware=True, **learner), seed=seed)
        files = {str(t): str(Path(folder) / f"{label(learner)}_seed{seed}_t{t}.npz") for t in POINTS}
        if all(Path(f).exists() for f in files.values()):
            return files
        for t in POINTS:
            while b.t < t:
                b.step()
            b.estimate.save(files[str(t)], psi_home=b.psi_home, q_home=b.q_home)
        return files

    return run()


def score(files: dict[str, str], settings: dict[str, Any] | None) -> dict[str, Any]:
    """One candidate on one seed: the deployed files re-deployed with ``settings`` (None: the plain map g)."""
    from bha.experiments.targets import targets_path
    from bha.learning.evaluation import evaluate
    from bha.learning.feedback import run_feedback
    from bha.learning.range_aware import RangeAwareMap, RangeAwareSettings, load_deployed
    from bha.learning.targets import load_targets
    from bha.twin.cc_plant import CCPlant

    ts = load_targets(targets_path())
    out: dict[str, Any] = {}
    for t, path in files.items():
        m = load_deployed(path)
        if settings is None:
            deployed = m.base
        else:
            deployed = RangeAwareMap(m.base, m.samples_q, m.samples_x, m.hull_points, m.spread, replace(RangeAwareSettings(), **settings))
        t0 = time.process_time()
        err = lambda r: float(np.linalg.norm(r.x - r.x_star, axis=1).mean())  # noqa: E731
        out[f"mean_{int(t) // 1000}k_m"] = err(evaluate(deployed, CCPlant(), ts.targets))
        if int(t) == POINTS[-1]:
            out["inside_90k_m"] = err(evaluate(deployed, CCPlant(), ts.inside))
            out["outside_90k_m"] = err(evaluate(deployed, CCPlant(), ts.outside))
            fb = run_feedback(deployed, CCPlant(), ts.targets)
            out["feedback_90k_m"] = float(np.linalg.norm(fb.reached.x - fb.reached.x_star, axis=1).mean())
            out["diverged"] = int(fb.diverged.sum())
            out["fallback"] = int(getattr(deployed, "stats", {}).get("fallback", 0))
        out[f"cpu_{int(t) // 1000}k_s"] = time.process_time() - t0
    return out


def label(d: dict[str, Any]) -> str:
    return "_".join(f"{k}{v}" for k, v in d.items())


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Means over the seeds and the score."""
    keys = [k for k in rows[0] if isinstance(rows[0][k], (int, float))]
    mean = {k: float(np.mean([r[k] for r in rows])) for k in keys}
    mean["diverged"] = int(sum(r["diverged"] for r in rows))
    mean["fallback"] = int(sum(r["fallback"] for r in rows))
    mean["score"] = sum(mean[k] / g for k, g in GOALS.items())
    return mean


def main(argv: list[str] | None = None) -> int:
    from bha.experiments.cli import checks as c
    from bha.experiments.engine.parallel import run_parallel

    parser = c.Parser(prog="python -m studies.range_selection", description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=c.seed, nargs="+", default=[5, 6, 7], help="selection seeds (never the reported 10-14)")
    parser.add_argument("--out", type=c.output_dir, default=Path("results/range_selection"), help="folder of the learner files and selection.json")
    parser.add_argument("--workers", type=c.positive_int, default=2, help="parallel processes")
    parser.add_argument("--json", action="store_true", help="print selection.json")
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    if set(args.seeds) & set(range(10, 15)):
        parser.error("--seeds: 10-14 are the reported seeds; select on others")
    args.out.mkdir(parents=True, exist_ok=True)
    jobs = [(learner, s, str(args.out)) for learner in LEARNERS for s in args.seeds]
    files = run_parallel(babble, jobs, workers=args.workers)
    by_learner: dict[str, list[dict[str, str]]] = {}
    for (learner, _, _), f in zip(jobs, files):
        by_learner.setdefault(label(learner), []).append(f)
    stage1 = {}
    for name, fs in by_learner.items():
        plain = run_parallel(score, [(f, None) for f in fs], workers=args.workers)
        ra = run_parallel(score, [(f, {}) for f in fs], workers=args.workers)
        stage1[name] = {"plain": summarise(plain), "range_aware": summarise(ra), "plain_diverged": int(sum(r["diverged"] for r in plain))}
    ok1 = {n: v for n, v in stage1.items() if v["range_aware"]["diverged"] <= v["plain_diverged"]} or stage1
    best_learner = min(ok1, key=lambda n: ok1[n]["range_aware"]["score"])
    fs = by_learner[best_learner]
    stage2 = {label(DEFAULT): {"settings": DEFAULT, **stage1[best_learner]["range_aware"]}}
    for st in SETTINGS:
        stage2[label(st)] = {"settings": st, **summarise(run_parallel(score, [(f, st) for f in fs], workers=args.workers))}
    limit = stage1[best_learner]["plain_diverged"]
    ok2 = {n: v for n, v in stage2.items() if v["diverged"] <= limit} or stage2
    best = min(ok2, key=lambda n: ok2[n]["score"])
    doc = {"seeds": args.seeds, "learners": LEARNERS, "stage1": stage1, "best_learner": best_learner, "stage2": stage2,
           "best_settings": stage2[best]["settings"], "procedure": __doc__}
    (args.out / "selection.json").write_text(json.dumps(doc, indent=1, default=float))
    if args.json:
        print(json.dumps(doc, default=float))
    else:
        print(f"learner {best_learner}; settings {stage2[best]['settings']} (score {stage2[best]['score']:.3f}); {args.out / 'selection.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
