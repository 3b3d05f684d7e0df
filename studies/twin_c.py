"""What the failure correlation C measures on the twin after feedback with range-aware commands (issue 23).

``python -m studies.twin_c --learner results/.../trial_0_seed0.npz [--json]`` (a range-aware learner file of a
twin trial; no babbling here). Two measurements, each on fresh twins (seed 0) from the home posture:

* ``holdable``: can the twin hold the boundary of the observed ranges? For every hull shrink z of
  ``SHRINKS`` (the margin per segment is z x its largest length spread, bha.learning.observed),
  ``PER_SEGMENT`` vertices of each segment's shrunk hull, drawn at random, are commanded (the other segments
  at their hull's Chebyshev centre) and held 20 s on a twin without sensor noise: the share of them at which
  a bellow saturates, and how far the segment's rest lengths end from the vertex.
* ``feedback``: the paper's protocol (5 s feedforward, 15 s at 5 Hz, alpha 0.02, Sec. IV-C) on X*, target
  after target, in rows that change one thing: the deployed map as saved, its hull shrink at 0 and at
  2 x the saved one, the plain map g, the length controller without its in-position band, and the twin
  without sensor noise. Per target it logs the final command q*, the measured and the true lengths q and
  q_true, the saturated bellows, the hull slack of q* (its largest plane violation of the unshrunk
  observed hull, < 0 inside) and ||J (q* - q_true)|| (the effector displacement the length error explains,
  J the CC Jacobian at q_true, bha.twin.kinematics). Per row: mean and median E^X; C of eq. (10) as the
  experiments compute it (measured q); C with the true lengths; C over the targets without a saturated
  bellow; corr(E^X, ||J (q* - q_true)||); the mean ||q* - q||, ||q* - q_true||; saturated and diverged
  targets.
"""

from __future__ import annotations

import json
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

import numpy as np

SHRINKS = (0.0, 1.0, 2.0, 3.0, 4.0, 6.0)
PER_SEGMENT = 60  # vertices held per segment and shrink


def holdable(deployed, shrinks=SHRINKS, per_segment: int = PER_SEGMENT, seed: int = 0) -> list[dict[str, Any]]:
    """The ``holdable`` rows of the module docstring (at most ``per_segment`` vertices per segment, drawn with ``seed``)."""
    from bha.learning.hull import Polytope, chebyshev_centre
    from bha.twin.twin import NoiseParams, TwinPlant

    spread = deployed.spread.reshape(-1, 3).max(axis=1)
    rng = np.random.default_rng(seed)
    rows = []
    for z in shrinks:
        parts = [Polytope.from_points(h, z * sp) for h, sp in zip(deployed.hull_points, spread)]
        centre = np.concatenate([chebyshev_centre(p.normals, p.offsets)[0] for p in parts])
        commands, which, corners = [], [], []
        for s, p in enumerate(parts):
            v = p.vertices
            v = v[np.sort(rng.choice(len(v), min(per_segment, len(v)), replace=False))]
            q = np.repeat(centre[None], len(v), axis=0)
            q[:, 3 * s : 3 * s + 3] = v
            commands.append(q)
            which.append(np.full(len(v), s))
            corners.append(v)
        plant = TwinPlant(noise=NoiseParams(length_noise=0.0, marker_noise=0.0))
        plant.reset()
        q_rest, _, saturated = plant.settle_many(np.concatenate(commands), 20.0)  # every vertex from home, in one batch
        which, corners = np.concatenate(which), np.concatenate(corners)
        row: dict[str, Any] = {"shrink": z, "margin_mm": [1e3 * p.margin for p in parts], "segments": []}
        for s in range(len(parts)):
            b = which == s
            off = np.linalg.norm(q_rest[b][:, 3 * s : 3 * s + 3] - corners[b], axis=1) * 1e3
            row["segments"].append({"vertices": int(b.sum()), "saturated_fraction": float(saturated[b].mean()),
                                    "rest_off_median_mm": float(np.median(off)), "rest_off_p90_mm": float(np.percentile(off, 90))})
        rows.append(row)
    return rows


def feedback_row(learner, plant, X: np.ndarray, reference_hulls) -> dict[str, Any]:
    """The paper's protocol on X (K, 3), target after target, with the per-target log (module docstring)."""
    from bha.learning.feedback import FeedbackConfig, FeedbackLoop, feedback_steps
    from bha.learning.metrics import failure_correlation
    from bha.twin.kinematics import jacobian

    cfg = FeedbackConfig()
    steps = feedback_steps(cfg, plant.sample_period)
    log = {k: [] for k in ("x", "q", "q_true", "q_star", "saturated")}
    diverged = 0
    for x_star in X:
        loop = FeedbackLoop(learner, x_star, cfg)
        obs = plant.settle(loop.command, seconds=cfg.feedforward_s)
        loop.start(obs.x)
        for t in range(steps):
            cmd = loop.update(obs.x)
            if loop.diverged:
                obs = plant.settle(cmd, seconds=(steps - t) * plant.sample_period)
                break
            obs = plant.step(cmd)
        diverged += loop.diverged
        for k, v in (("x", obs.x), ("q", obs.q), ("q_true", obs.extra["q_true"]), ("q_star", loop.command),
                     ("saturated", obs.extra["saturated_bellows"])):
            log[k].append(np.array(v))
    x, q, q_true, q_star, sat = (np.array(log[k]) for k in ("x", "q", "q_true", "q_star", "saturated"))
    e = np.linalg.norm(x - X, axis=1)
    explained = np.linalg.norm(np.einsum("nij,nj->ni", np.stack([jacobian(v) for v in q_true]), q_star - q_true), axis=1)
    free = ~sat.any(axis=1)
    corr = lambda a, b: float(np.corrcoef(a, b)[0, 1]) if len(a) > 2 and np.ptp(a) > 0 and np.ptp(b) > 0 else float("nan")  # noqa: E731
    slack = reference_hulls.slack(q_star).max(axis=1) * 1e3
    return {
        "mean_cm": float(e.mean() * 100), "median_cm": float(np.median(e) * 100),
        "C": failure_correlation(X, x, q_star, q), "C_true_lengths": failure_correlation(X, x, q_star, q_true),
        "C_unsaturated": failure_correlation(X[free], x[free], q_star[free], q[free]) if free.sum() > 2 else float("nan"),
        "corr_explained": corr(e, explained),
        "q_error_mm": float(np.linalg.norm(q_star - q, axis=1).mean() * 1e3),
        "q_error_true_mm": float(np.linalg.norm(q_star - q_true, axis=1).mean() * 1e3),
        "explained_mm": float(explained.mean() * 1e3),
        "saturated_targets": int((~free).sum()), "saturated_bellows": int(sat.sum()), "diverged": int(diverged),
        "hull_slack_median_mm": float(np.median(slack)), "hull_slack_max_mm": float(slack.max()),
        "unsaturated_mean_cm": float(e[free].mean() * 100) if free.any() else float("nan"),
        "per_target": {"error_cm": (e * 100).tolist(), "q_error_true_mm": (np.linalg.norm(q_star - q_true, axis=1) * 1e3).tolist(),
                       "explained_mm": (explained * 1e3).tolist(), "hull_slack_mm": slack.tolist(), "saturated_bellows": sat.sum(axis=1).tolist()},
    }


def feedback_rows(deployed, X: np.ndarray) -> dict[str, dict[str, Any]]:
    """The ``feedback`` rows of the module docstring."""
    from bha.learning.hull import SegmentHulls
    from bha.learning.range_aware import RangeAwareMap
    from bha.twin.length_controller import ControllerParams
    from bha.twin.twin import NoiseParams, TwinPlant

    reference = SegmentHulls.from_points(deployed.hull_points, 0.0)
    shrunk = lambda z: RangeAwareMap(deployed.base, deployed.samples_q, deployed.samples_x, deployed.hull_points,  # noqa: E731
                                     deployed.spread, replace(deployed.settings, shrink=z))
    z = deployed.settings.shrink
    rows = {
        "deployed": (deployed, TwinPlant()),
        "shrink_0": (shrunk(0.0), TwinPlant()),
        f"shrink_{2 * z:g}": (shrunk(2 * z), TwinPlant()),
        "plain_g": (deployed.base, TwinPlant()),
        "no_band": (deployed, TwinPlant(controller=ControllerParams(deadband=0.0, release=0.0))),
        "noise_off": (deployed, TwinPlant(noise=NoiseParams(length_noise=0.0, marker_noise=0.0))),
    }
    return {name: feedback_row(m, plant, X, reference) for name, (m, plant) in rows.items()}


def main(argv: list[str] | None = None) -> int:
    from bha.experiments.cli import checks as c

    parser = c.Parser(prog="python -m studies.twin_c", description=__doc__.splitlines()[0])
    parser.add_argument("--learner", type=c.learner_file, required=True, help="range-aware learner npz of a twin trial")
    parser.add_argument("--targets", type=c.targets_json, default=None, help="targets file (default: the packaged one)")
    parser.add_argument("--json", action="store_true", help="print JSON (default: text)")
    args = parser.parse_args(argv)
    from bha.experiments.targets import targets_path
    from bha.learning.range_aware import RangeAwareMap, load_deployed
    from bha.learning.targets import load_targets

    deployed = load_deployed(args.learner)
    if not isinstance(deployed, RangeAwareMap):
        parser.error(f"--learner: {args.learner} carries no range-aware deployment (a learner of --range-aware)")
    X = load_targets(args.targets or targets_path()).targets
    res = {"spread_mm": (deployed.spread * 1e3).tolist(), "settings": asdict(deployed.settings),
           "holdable": holdable(deployed), "feedback": feedback_rows(deployed, X)}
    if args.json:
        print(json.dumps(res))
        return 0
    print("spread per bellow [mm]:", " ".join(f"{v:.2f}" for v in res["spread_mm"]))
    print("shrink  margins [mm]        saturated vertices per segment   rest off median / p90 [mm]")
    for r in res["holdable"]:
        print(f"{r['shrink']:5.1f}  {' '.join(f'{m:4.2f}' for m in r['margin_mm'])}   "
              f"{' '.join(format(s['saturated_fraction'], '4.2f') for s in r['segments'])}   "
              f"{' '.join(format(s['rest_off_median_mm'], '.2f') + '/' + format(s['rest_off_p90_mm'], '.2f') for s in r['segments'])}")
    print("row            mean  median   C   C_true C_unsat corr_J  |q*-q| |q*-q_true| |J dq| [mm] sat.targets diverged")
    for k, r in res["feedback"].items():
        print(f"{k:13s} {r['mean_cm']:5.2f} {r['median_cm']:5.2f}  {r['C']:5.2f} {r['C_true_lengths']:5.2f} {r['C_unsaturated']:5.2f}  "
              f"{r['corr_explained']:5.2f}  {r['q_error_mm']:5.2f}  {r['q_error_true_mm']:5.2f}  {r['explained_mm']:5.2f}  "
              f"{r['saturated_targets']:4d} {r['diverged']:4d}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
