"""Side-by-side table of `bha babble` runs (mean +- std over trials), for learning/README.md.

``python -m experiments.compare DIR [DIR ...]``: rows = the runs' folders, columns = E^X mean at
9000, 27000, 36000 and 90000 samples (the evaluations every 9000 samples), held-out inside / outside
mean and feedback mean, all in cm, mean +- std over the trials of each run.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

COLUMNS = (9000, 27000, 36000, 90000)


def _ms(v: list[float]) -> str:
    a = np.array([x for x in v if x is not None], dtype=float) * 100
    return f"{a.mean():.2f} ± {a.std():.2f}" if a.size else "–"


def table(dirs: list[Path]) -> str:
    head = ["run", *(f"mean @ {c // 1000}k" for c in COLUMNS), "held-out inside", "held-out outside", "feedback (α 0.02)", "C before / after fb"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for d in dirs:
        trials = json.loads((d / "results.json").read_text())["trials"]
        cells = [f"{d.name} ({len(trials)} seeds)"]
        for c in COLUMNS:
            cells.append(_ms([t["mean_m"][t["samples"].index(c)] if c in t["samples"] else None for t in trials]))
        cells += [_ms([t.get("heldout_inside_mean_m") for t in trials]), _ms([t.get("heldout_outside_mean_m") for t in trials]),
                  _ms([t["feedback"]["mean_m"] for t in trials]),
                  f"{np.mean([t['failure_corr'] for t in trials]):.2f} / {np.mean([t['feedback']['failure_corr'] for t in trials]):.2f}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n(cm, mean ± std over seeds)"


if __name__ == "__main__":
    print(table([Path(a) for a in sys.argv[1:]]))
