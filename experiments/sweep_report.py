"""A sweep's outputs: results.json and results.csv (one row per run), a plot per swept parameter
(final mean error, mean +- std over seeds, against the value; a line per setting of the other
parameters) and report.md."""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Any

import numpy as np

CSV_KEYS = ("final_mean_m", "final_median_m", "final_max_m", "prototypes", "saturated_fraction", "heldout_inside_mean_m",
            "feedback_mean_m", "wall_s", "error")


def _setting(row: dict[str, Any], names: list[str]) -> tuple:
    return tuple(row["params"].get(n) for n in names)


def by_setting(rows: list[dict[str, Any]], names: list[str]) -> list[dict[str, Any]]:
    """Mean and std over seeds of each setting's final errors (failed runs left out, counted)."""
    groups: dict[tuple, list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault(_setting(r, names), []).append(r)
    out = []
    for key, rs in groups.items():
        ok = [r for r in rs if not r.get("error")]
        stat = {}
        for k in ("final_mean_m", "final_median_m"):
            v = np.array([r[k] for r in ok], dtype=float)
            stat[k] = float(v.mean()) if v.size else None
            stat[k[:-2] + "_std_m"] = float(v.std()) if v.size else None
        out.append({"params": dict(zip(names, key)), "seeds": [r["seed"] for r in ok], "failed": len(rs) - len(ok), **stat})
    return out


def write_tables(out: Path, config: Any, rows: list[dict[str, Any]], names: list[str]) -> None:
    from bha.io import atomic_write_json, atomic_write_text

    atomic_write_json(out / "results.json", {"config": config, "runs": rows, "settings": by_setting(rows, names)})
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow([*names, "seed", *CSV_KEYS])
    for r in rows:
        w.writerow([*(r["params"].get(n) for n in names), r["seed"], *(r.get(k) for k in CSV_KEYS)])
    atomic_write_text(out / "results.csv", buf.getvalue())


def plot_parameter(out: Path, rows: list[dict[str, Any]], names: list[str], name: str, title: str = "") -> str:
    """``out``/<name>.png: the final mean E^X against ``name``'s values (mean ± 1 std over the seeds), a line per
    setting of the other swept parameters, the paper's final mean as a labelled line; returns the file name."""
    from bha.experiments import plots as P
    from bha.experiments.babble_plots import PAPER_FINAL_MEAN_CM

    others = [n for n in names if n != name]
    stats = by_setting(rows, names)
    values = list(dict.fromkeys(s["params"][name] for s in stats))
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
    fig, ax = P.figure(1, title=title or f"Sweep of {name}", panel=(6.0, 4.2))
    ax = ax[0, 0]
    for k, key in enumerate(dict.fromkeys(tuple(s["params"][n] for n in others) for s in stats)):
        line = [s for s in stats if tuple(s["params"][n] for n in others) == key and s["final_mean_m"] is not None]
        x = [s["params"][name] if numeric else values.index(s["params"][name]) for s in line]
        y = np.array([s["final_mean_m"] for s in line]) * 100
        e = np.array([s["final_mean_std_m"] for s in line]) * 100
        seeds = max((len(s["seeds"]) for s in line), default=0)
        lab = ", ".join(f"{n} = {v}" for n, v in zip(others, key)) or "final mean"
        ax.errorbar(x, y, yerr=e, marker="o", capsize=3, color=P.colour(k), label=f"{lab} (\u00b1 1 std over {seeds} seeds)")
    P.reference(ax, PAPER_FINAL_MEAN_CM, f"paper: {PAPER_FINAL_MEAN_CM} cm at T = 90 000 (Table III)")
    if numeric:
        P.plain_ticks(ax, "x")
    else:
        ax.set_xticks(range(len(values)), [str(v) for v in values])
    ax.set_xlabel(name)
    P.error_axis(ax, "final mean $E^X$ [cm]", log=False)
    P.legend(ax)
    file = f"{name}.png"
    P.save(fig, out, file)
    return file


def report_md(config: dict[str, Any], rows: list[dict[str, Any]], names: list[str], plots: list[str], wall_s: float) -> str:
    from bha.experiments.engine.results import markdown_table

    stats = by_setting(rows, names)
    cm = lambda v: "-" if v is None else f"{v * 100:.2f}"  # noqa: E731
    body = [[*(s["params"][n] for n in names), len(s["seeds"]), f"{cm(s['final_mean_m'])} ± {cm(s['final_mean_std_m'])}",
             f"{cm(s['final_median_m'])} ± {cm(s['final_median_std_m'])}", s["failed"]] for s in stats]
    lines = [
        "# Sweep", "",
        f"Plant {config['plant']}, {config['samples']} samples per run, seeds {config['seeds']}, backend {config['backend']}; "
        f"{len(rows)} runs in {wall_s:.1f} s (this invocation).", "",
        "Final errors on the K targets after the last sample (cm, mean ± std over the seeds):", "",
        markdown_table([*names, "seeds", "final mean E^X [cm]", "final median [cm]", "failed"], body), "",
    ]
    lines += [f"![{p}]({p})" for p in plots]
    failed = [r for r in rows if r.get("error")]
    if failed:
        lines += ["", "## Failed runs (after one retry)", ""]
        for r in failed:  # the worker's own words: its error, where it ran, the end of its traceback
            lines += [f"- {r['params']} seed {r['seed']}: {r['error']}" + (f" ({r['worker']})" if r.get("worker") else "")]
            if r.get("traceback"):
                lines += ["", "  ```", *("  " + ln for ln in r["traceback"].splitlines()[-12:]), "  ```", ""]
    lines += ["", "Rows per run: results.json, results.csv.", ""]
    return "\n".join(lines)
