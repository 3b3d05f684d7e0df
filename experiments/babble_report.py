"""The comparison row of a `bha babble` run (E^X at 9k / 30k / 90k, held-out sets, feedback, C) and the
run's report.md; studies/compare.py puts several runs' rows side by side."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np


COLUMNS = (9000, 30000, 90000)  # sample counts of the E^X columns


TABLE_II = {"radius": 0.1, "rate": 0.05}  # the paper's values, not repeated in the learner label


def _ms(v: list[float | None]) -> str:
    a = np.array([x for x in v if x is not None], dtype=float) * 100
    return f"{a.mean():.2f} ± {a.std():.2f}" if a.size else "–"


def learner_label(babbling: dict[str, Any]) -> str:
    """The regressor and every option that differs from Table II, e.g. 'llm, d 0.07, eta half-life 30000'."""
    parts = [babbling.get("regressor", "llm")]
    if parts[0] == "rls":
        parts.append(f"beta {babbling['rls_forgetting']:g}")
        if babbling.get("rls_prior", 1.0) != 1.0:
            parts.append(f"prior {babbling['rls_prior']:g}")
    for key, name in (("radius", "d"), ("rate", "eta")):
        if babbling.get(key, TABLE_II[key]) != TABLE_II[key]:
            parts.append(f"{name} {babbling[key]:g}")
    if babbling.get("rate_half_life") is not None:
        parts.append(f"eta half-life {babbling['rate_half_life']:g}")
    if babbling.get("max_weight") is not None:
        parts.append(f"w <= {babbling['max_weight']:g}")
    if babbling.get("average") is not None:
        parts.append(f"average {babbling['average']:g}")
    if babbling.get("range_aware"):
        parts.append("range-aware")
    return ", ".join(parts)


def learner_name(babbling: dict[str, Any]) -> str:
    """The learner for a title or a legend: "paper's learner (LLM, Table II)", "RLS β 0.97, average 10 %, range-aware"."""
    label = learner_label(babbling)
    if label == "llm":
        return "paper's learner (LLM, Table II)"
    words = {"llm": "LLM", "rls": "RLS", "beta": "\u03b2", "eta": "\u03b7", "w <=": "w \u2264"}
    parts = []
    for part in label.split(", "):
        head, _, value = part.rpartition(" ")
        if head == "average":
            part = f"average over the last {float(value) * 100:g} %"
        for k, v in words.items():
            part = part.replace(k, v) if part.startswith(k) or f" {k}" in part else part
        parts.append(part)
    return ", ".join(parts)


HEADER = ["run", "learner", *(f"mean @ {c // 1000}k" for c in COLUMNS), "held-out inside", "inside + fb", "held-out outside",
          "outside + fb", "X* + fb (α 0.02)", "C before / after fb"]


def row(folder: Path) -> list[str]:
    """The table row of one run folder."""
    folder = Path(folder)
    trials = json.loads((folder / "results.json").read_text())["trials"]
    config = json.loads((folder / "config.json").read_text())
    fb = [t["feedback"] or {} for t in trials]
    cells = [f"{folder.name} ({len(trials)} seeds)", learner_label(config.get("babbling", {}))]
    cells += [_ms([t["mean_m"][t["samples"].index(c)] if c in t["samples"] else None for t in trials]) for c in COLUMNS]
    cells += [_ms([t.get("heldout_inside_mean_m") for t in trials]), _ms([f.get("heldout_inside_mean_m") for f in fb]),
              _ms([t.get("heldout_outside_mean_m") for t in trials]), _ms([f.get("heldout_outside_mean_m") for f in fb]),
              _ms([f.get("mean_m") for f in fb])]
    def c_mean(values: list[float | None]) -> str:  # None or NaN: C undefined (e.g. no command outside Q)
        ok = [v for v in values if v is not None and np.isfinite(v)]
        return f"{np.mean(ok):.2f}" if ok else "–"

    cells.append(f"{c_mean([t['failure_corr'] for t in trials])} / {c_mean([f.get('failure_corr') for f in fb])}")
    return cells


def comparison_table(dirs: list[Path]) -> str:
    """Markdown table of the runs in ``dirs``."""
    lines = ["| " + " | ".join(HEADER) + " |", "|" + "---|" * len(HEADER)]
    lines += ["| " + " | ".join(row(d)) + " |" for d in dirs]
    return "\n".join(lines) + "\n\n(cm, mean ± std over seeds; fb = the Sec. IV-C feedback protocol, alpha 0.02)"


def report_md(folder: Path, per_trial: str, figures: list[str] = ()) -> str:
    """report.md of one `bha babble` run: its comparison row, the per-trial table and its ``figures`` (file names)."""
    config = json.loads((Path(folder) / "config.json").read_text())
    return "\n".join([
        f"# bha babble: {config['plant']} plant, {config['trials']} trial(s) of {config['samples']} samples, seeds "
        f"{config['seed']}..{config['seed'] + config['trials'] - 1}",
        "",
        f"Targets: {config.get('targets', '')}. Evaluations every {config['eval_every']} samples"
        + (f" and at {', '.join(str(t) for t in config.get('eval_at', []))}" if config.get("eval_at") else "") + ".",
        "",
        "## Comparison row (`bha report DIR1 DIR2 ...` puts runs side by side)",
        "",
        comparison_table([Path(folder)]),
        "",
        "## Per trial",
        "",
        "```",
        per_trial,
        "```",
        "",
        *(["## Figures", "", *(f"![{Path(f).stem}]({f})\n" for f in figures)] if figures else []),
    ])
