"""RL against goal babbling at matching budgets of robot samples (issue 22): one table from finished runs.

    python -m studies.rl_comparison --babble LABEL=DIR [LABEL=DIR ...] --rl FILE.json [FILE.json ...] [--json]

``--babble``: ``bha babble --plant cc --samples N --trials K ... --out DIR`` folders (the label names the
learner; N is read from the folder's config). ``--rl``: ``python -m benchmarks.rl_reach ... --out FILE.json``
results. Every row is on the same X* (120 targets) and held-out ``inside`` set as the learner's
(models/targets.json). Success is a final distance below 1 cm on X*: for RL after ``episode_steps``
closed-loop steps of the deterministic policy, for goal babbling after the paper's settle (feedforward) or
after the Sec. IV-C feedback protocol (5 s feedforward, 15 s at 5 Hz). Babbling rows give mean ± std
over their trials; RL rows are one seed each. Robot time is the budget at the paper's 5 Hz.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

SAMPLE_PERIOD_S = 0.2  # 5 Hz (paper IV-A)
SUCCESS_M = 0.01


def _stats(values: list[float]) -> dict[str, float]:
    a = np.asarray(values, dtype=float)
    return {"mean": float(a.mean()), "std": float(a.std()), "n": int(a.size)}


def babble_rows(label: str, folder: Path) -> list[dict[str, Any]]:
    """Two rows (feedforward, + feedback) of one babble results folder."""
    from bha.io import load_input_npz, read_input_json  # bounded, never blocking, never a pickle

    config = read_input_json(folder / "config.json")
    trials = read_input_json(folder / "results.json")["trials"]
    samples = int(config["samples"])
    ff_success, fb_success = [], []
    for t in trials:
        errors = load_input_npz(folder / f"{Path(t['learner']).stem}_result.npz")["errors"][-1]
        ff_success.append(float(np.mean(errors < SUCCESS_M)))
        fb_success.append(float(np.mean(np.asarray(t["feedback"]["errors_m"]) < SUCCESS_M)))
    ff = {"mean_m": _stats([t["mean_m"][-1] for t in trials]), "success_rate": _stats(ff_success),
          "heldout_inside_mean_m": _stats([t["heldout_inside_mean_m"] for t in trials])}
    fb = {"mean_m": _stats([t["feedback"]["mean_m"] for t in trials]), "success_rate": _stats(fb_success),
          "heldout_inside_mean_m": _stats([t["feedback"]["heldout_inside_mean_m"] for t in trials])}
    return [{"learner": label, "samples": samples, **ff}, {"learner": f"{label} + feedback", "samples": samples, **fb}]


def rl_row(path: Path) -> dict[str, Any]:
    from bha.io import read_input_json

    r = read_input_json(path)
    one = lambda v: {"mean": float(v), "std": 0.0, "n": 1}  # noqa: E731 - one seed
    return {"learner": {"sac-her": "SAC + HER", "ppo": "PPO"}.get(r["algo"], r["algo"]), "samples": int(r["steps"]),
            "mean_m": one(r["final_mean_m"]), "success_rate": one(r["success_rate"]),
            "heldout_inside_mean_m": one(r["heldout_inside_mean_m"]), "wall_s": r.get("wall_s")}


def _cell(s: dict[str, float], scale: float, unit: str, digits: int = 2) -> str:
    mean, std = s["mean"] * scale, s["std"] * scale
    return f"{mean:.{digits}f} ± {std:.{digits}f}{unit}" if s["n"] > 1 else f"{mean:.{digits}f}{unit}"


def table(rows: list[dict[str, Any]]) -> str:
    lines = ["| samples (robot time at 5 Hz) | learner | runs | X* mean | success < 1 cm | held-out inside mean |",
             "|---|---|---|---|---|---|"]
    for r in sorted(rows, key=lambda r: (r["samples"], r["learner"])):
        hours = r["samples"] * SAMPLE_PERIOD_S / 3600
        lines.append(f"| {r['samples']} ({hours:.1f} h) | {r['learner']} | {r['mean_m']['n']} | {_cell(r['mean_m'], 100, ' cm')} | "
                     f"{_cell(r['success_rate'], 100, ' %', 0)} | {_cell(r['heldout_inside_mean_m'], 100, ' cm')} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from bha.experiments.cli.checks import Parser

    parser = Parser(prog="python -m studies.rl_comparison", description=__doc__.splitlines()[0])
    parser.add_argument("--babble", nargs="*", default=[], metavar="LABEL=DIR", help="bha babble results folders")
    parser.add_argument("--rl", nargs="*", default=[], type=Path, metavar="FILE.json", help="benchmarks.rl_reach results")
    parser.add_argument("--json", action="store_true", help="print the rows as JSON instead of the table")
    args = parser.parse_args(argv)
    rows: list[dict[str, Any]] = []
    for item in args.babble:
        label, sep, folder = item.partition("=")
        if not sep or not Path(folder, "results.json").is_file():
            parser.error(f"--babble: {item!r} is not LABEL=DIR of a finished bha babble run")
        try:
            rows += babble_rows(label, Path(folder))
        except (ValueError, KeyError, TypeError, IndexError) as exc:  # a damaged or foreign folder: named in one line
            parser.error(f"--babble: {folder} is not a finished bha babble run ({type(exc).__name__}: {exc})")
    for path in args.rl:
        if not path.is_file():
            parser.error(f"--rl: {path}: no such file")
        try:
            rows.append(rl_row(path))
        except (ValueError, KeyError, TypeError) as exc:
            parser.error(f"--rl: {path} is not a benchmarks.rl_reach result ({type(exc).__name__}: {exc})")
    print(json.dumps(rows, indent=1) if args.json else table(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
