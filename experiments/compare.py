"""Runs side by side (`bha report DIR1 DIR2 ...`): one self-contained HTML page with every run's headline
numbers in one table beside the paper's and the goals, their learning curves in one figure (mean E^X
over the trials, ± 1 std shaded), the comparison rows of the goal-babbling runs
(bha.experiments.babble_report), what differs in their configurations, and their provenance."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bha.experiments import plots as P
from bha.experiments.report_headline import Headline, Row, headline


@dataclass(frozen=True)
class RunCurve:
    """One run's (and plant's) learning curve: evaluation points common to its trials, mean and std over them [m]."""

    label: str  # the learner, in words
    plant: str
    samples: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    trials: int


def _curve(trials: list[dict[str, Any]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    common = sorted(set.intersection(*(set(t["samples"]) for t in trials)))
    e = np.array([[t["mean_m"][t["samples"].index(c)] for c in common] for t in trials], dtype=float)
    return np.array(common), e.mean(axis=0), e.std(axis=0)


def run_curves(folder: str | Path) -> list[RunCurve]:
    """The learning curves of a goal-babbling run folder: `bha babble` (results.json) or `bha reproduce
    sec4|main` (metrics.json, one per plant); none for other kinds."""
    from bha.experiments.babble_report import learner_name

    folder = Path(folder)
    config = json.loads((folder / "config.json").read_text())
    if config.get("kind") == "babble":
        trials = json.loads((folder / "results.json").read_text())["trials"]
        return [RunCurve(learner_name(config.get("babbling", {})), config["plant"], *_curve(trials), len(trials))]
    if config.get("kind") == "reproduce" and (folder / "metrics.json").is_file():
        plants = json.loads((folder / "metrics.json").read_text()).get("plants", {})
        return [RunCurve("paper's learner (LLM, Table II)", p, *_curve(m["trials"]), len(m["trials"])) for p, m in plants.items() if m.get("trials")]
    return []


def labels(dirs: list[Path]) -> list[str]:
    """A column label per run: its folder's name, with the folder above it where two runs share a name."""
    names = [Path(d).resolve().name for d in dirs]
    return [P.run_name(d) if names.count(n) > 1 else n for d, n in zip(dirs, names)]


BANDS_UP_TO = 4  # more curves than this: their spread as error bars of the final values, beside the curves
STYLES = (("-", "o"), ("--", "s"), ("-.", "^"), (":", "D"))  # line and marker per round of the palette: each curve its own look


def _names(items: list[tuple[str, RunCurve]]) -> list[str]:
    """A legend label per curve: the learner, with the run's folder where two runs share a learner."""
    plants = {c.plant for _, c in items}
    trials = {c.trials for _, c in items}
    names = [c.label for _, c in items]
    out = []
    for lab, c in items:
        who = c.label if names.count(c.label) == 1 else f"{c.label} ({lab})"
        who += f", {P.PLANT_NAMES.get(c.plant, c.plant)}" if len(plants) > 1 else ""
        out.append(who + (f", {c.trials} seeds" if len(trials) > 1 else ""))
    return out


def curves_figure(dirs: list[Path], title: str | None = None) -> Any:
    """The runs' learning curves in one figure, from their first evaluation on (t = 0, the home posture's
    ~30 cm, would squeeze the range that tells the learners apart: its values are named in the axis label),
    each with its ± 1 std band over the seeds; with more than :data:`BANDS_UP_TO` curves the bands would
    hide each other, so a second panel shows each run's final mean ± 1 std instead. None when no run has
    a curve."""
    from bha.experiments.babble_plots import PAPER_FINAL_MEAN_CM

    items = [(lab, c) for d, lab in zip(dirs, labels(dirs)) for c in run_curves(d)]
    if not items:
        return None
    plants = sorted({c.plant for _, c in items})
    many = len(items) > BANDS_UP_TO
    fig, axes = P.figure(2 if many else 1, title=title or P.run_title(
        f"Learning curves of {len(dirs)} runs", plants[0] if len(plants) == 1 else None,
        "learners as in the legend",
        ", ".join(labels(dirs)) if len(dirs) <= 4 else None), panel=(7.5, 5.5) if many else (8.0, 5.0))
    ax = axes[0, 0]
    names = _names(items)
    paper = f"paper: {PAPER_FINAL_MEAN_CM} cm at T = 90 000 (Table III)"
    start = [float(c.mean[0]) * 100 for _, c in items if len(c.samples) and c.samples[0] == 0]
    for k, ((lab, c), who) in enumerate(zip(items, names)):
        keep = c.samples > 0
        line, marker = STYLES[k // len(P.SERIES) % len(STYLES)]
        P.curve(ax, c.samples[keep], c.mean[keep] * 100, label=who, color=P.colour(k), linestyle=line, marker=marker)
        if c.trials > 1 and not many:
            P.band(ax, c.samples[keep], c.mean[keep] * 100, c.std[keep] * 100, n=c.trials, color=P.colour(k), label=k == 0)
    P.reference(ax, PAPER_FINAL_MEAN_CM, paper)
    P.samples_axis(ax)
    span = "" if not start else f"{min(start):.0f}" if round(min(start)) == round(max(start)) else f"{min(start):.0f}-{max(start):.0f}"
    P.error_axis(ax, "mean $E^X$ over X* [cm]" + (f" (t = 0, not shown: {span} cm)" if start else ""))
    ax.set_title("mean over the seeds at each evaluation" if any(c.trials > 1 for _, c in items) else "at each evaluation", fontsize=9)
    if not many:
        P.legend(ax, loc="upper right")
        return fig
    # below the curves, every learner with its line and marker: colour alone repeats after 7 curves
    P.legend(ax, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2, fontsize=7.5)
    last = axes[0, 1]
    order = sorted(range(len(items)), key=lambda k: items[k][1].mean[-1])
    for row, k in enumerate(order):
        c = items[k][1]
        last.errorbar([c.mean[-1] * 100], [row], xerr=[c.std[-1] * 100] if c.trials > 1 else None, fmt=STYLES[k // len(P.SERIES) % len(STYLES)][1],
                      color=P.colour(k), capsize=3,
                      label=None)
    last.set_yticks(range(len(order)), [names[k] for k in order], fontsize=8)
    last.yaxis.tick_right()
    last.yaxis.set_label_position("right")
    last.set_ylabel("learner (best at the bottom)")
    for tick, k in zip(last.yaxis.get_major_ticks(), order):
        tick.label2.set_color(P.colour(k))
    seeds = sorted({c.trials for _, c in items if c.trials > 1})
    if seeds:  # a neutral handle: the bar means the same for every learner
        last.errorbar([], [], xerr=[], fmt="o", color=P.GREY, capsize=3,
                      label=f"\u00b1 1 std over {'/'.join(map(str, seeds))} seeds")
    P.reference(last, PAPER_FINAL_MEAN_CM, paper, vertical=True)
    t_last = sorted({int(c.samples[-1]) for _, c in items})
    last.set_title(f"at the last evaluation (t = {', '.join(P.plain(t) for t in t_last)})", fontsize=9)
    last.set_xlabel("mean $E^X$ over X* [cm]")
    P.plain_ticks(last, "x", log=True)
    last.grid(True, which="both", axis="x", alpha=0.25)
    P.legend(last, loc="lower right")
    return fig


def plot_curves(dirs: list[Path], path: str | Path) -> str | None:
    """:func:`curves_figure` written atomically to ``path`` (PNG); None when no run has a curve."""
    fig = curves_figure(dirs)
    return None if fig is None else P.save(fig, Path(path).parent, Path(path).name)


# ---- the page -------------------------------------------------------------------------------------------
def merged(dirs: list[Path]) -> Headline:
    """Every run's headline in one: a column per run (and plant, for runs of several plants)."""
    heads = [headline(d) for d in dirs]
    cols, rows = [], {}
    for lab, h in zip(labels(dirs), heads):
        for c in h.columns:
            col = lab if len(h.columns) == 1 else f"{lab}: {c}"
            cols.append(col)
            for r in h.rows:
                base = rows.setdefault(r.quantity, Row(r.quantity, r.paper, r.goal, {}, {}))
                base.values[col], base.status[col] = r.values.get(c, "\u2014"), r.status.get(c, "")
    notes = list(dict.fromkeys(h.note for h in heads if h.note))
    return Headline(f"Comparison of {len(dirs)} runs", "; ".join(f"{lab}: {h.title}" for lab, h in zip(labels(dirs), heads)), cols,
                    list(rows.values()), " ".join(notes))


def config_differences(dirs: list[Path]) -> tuple[list[str], list[list[str]]]:
    """(header, rows): the configuration settings whose values differ between the runs."""
    from bha.experiments.engine.run_folder import PROVENANCE_KEYS
    from bha.experiments.report_html import flatten

    flat = [dict(flatten({k: v for k, v in json.loads((Path(d) / "config.json").read_text()).items() if k not in PROVENANCE_KEYS})) for d in dirs]
    keys = list(dict.fromkeys(k for f in flat for k in f))
    rows = [[f"`{k}`", *(f"`{f.get(k, '-')}`" for f in flat)] for k in keys if len({f.get(k) for f in flat}) > 1]
    return ["setting", *labels(dirs)], rows


def page(dirs: list[Path], out: Path) -> str:
    """The HTML text of the comparison page, to be written at ``out`` (links to the runs are relative to it)."""
    from bha.experiments.babble_report import comparison_table
    from bha.experiments.engine.results import figure_png
    from bha.experiments.markdown_html import to_html
    from bha.experiments.report_html import document, esc, headline_table, table

    dirs = [Path(d) for d in dirs]
    h = merged(dirs)
    body = [f"<h1>{esc(h.title)}</h1>", "<h2 id=\"numbers\">Headline numbers against the paper and the goals</h2>", headline_table(h)]
    if h.note:
        body.append(f"<p class=\"note\">{esc(h.note)}</p>")
    fig = curves_figure(dirs)
    if fig is not None:
        import base64

        body += ["<h2 id=\"figures\">Learning curves</h2>",
                 f"<figure><img src=\"data:image/png;base64,{base64.b64encode(figure_png(fig)).decode('ascii')}\" alt=\"learning curves\"></figure>"]
    babble = [d for d in dirs if json.loads((d / "config.json").read_text()).get("kind") == "babble"]
    if babble:
        body += ["<h2>Goal-babbling runs: the comparison rows</h2>", to_html(comparison_table(babble))]
    base = out.resolve().parent
    body += ["<h2>The runs</h2><ul>" + "".join(
        f"<li><a href=\"{esc(os.path.relpath(d.resolve() / 'report.html', base))}\">{esc(lab)}</a>: {esc(headline(d).title)}</li>"
        for d, lab in zip(dirs, labels(dirs))) + "</ul>"]
    head, rows = config_differences(dirs)
    body += ["<h2 id=\"config\">Configuration: what differs</h2>", table(head, rows) if rows else "<p>The runs' configurations are the same.</p>"]
    prov = [json.loads((d / "config.json").read_text()) for d in dirs]
    body += ["<h2 id=\"provenance\">Provenance</h2>", table(["run", "bha", "MuJoCo", "numpy", "Python", "commit"], [
        [lab, *(str((c.get("versions") or {}).get(k)) for k in ("bha", "mujoco", "numpy", "python")), str(c.get("commit"))]
        for lab, c in zip(labels(dirs), prov)])]
    return document(h.title, body)


def write_page(dirs: list[Path], out: str | Path) -> Path:
    from bha.io import atomic_write_text

    return atomic_write_text(out, page(dirs, Path(out)))
