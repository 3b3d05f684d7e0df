"""The results folder of a one-shot command (`bha evaluate --out`, `bha validate --out`, `bha render`).

These commands take seconds to minutes and keep no checkpoints, so each call writes one run folder of
its own, under the rules of every run folder (bha.experiments.engine.run_folder): bha's marker in
config.json, the folder's lock for the whole call, atomic files, ``--overwrite`` to replace it. What
differs per command is only what it reports: its headline (a few key numbers, beside the paper's and the
goals where they apply) and its details. The headline goes into metrics.json, so `bha report DIR`
rebuilds the page from the folder's files (bha.experiments.report_headline reads it back), and the page
is the one every command writes (bha.experiments.report_html).
"""

from __future__ import annotations

import contextlib
from dataclasses import asdict
from pathlib import Path
from typing import Any, Iterator

from bha.experiments.report_headline import Row


@contextlib.contextmanager
def one_run(out: str | Path, config: dict[str, Any], kind: str, inputs: dict[str, Any] | None = None) -> Iterator[Path]:
    """Hold ``out``'s lock for the block, with its config.json (marker, provenance, input hashes) written first."""
    from bha.experiments.engine.run_folder import run_lock, write_run_config

    out = Path(out)
    with run_lock(out):  # one writer; also removes a killed call's temporaries
        write_run_config(out, config, kind, inputs)
        yield out


def headline_record(summary: str, column: str, rows: list[Row], note: str = "") -> dict[str, Any]:
    """The headline as metrics.json stores it (one value column)."""
    return {"summary": summary, "columns": [column], "rows": [asdict(r) for r in rows], "note": note}


def row(quantity: str, column: str, value: str, paper: str = "\u2014", goal: str = "\u2014", status: str = "") -> Row:
    return Row(quantity, paper, goal, {column: value}, {column: status} if status else {})


def _markdown(title: str, headline: dict[str, Any], folder: Path, details: list[str]) -> str:
    from bha.experiments.engine.results import markdown_table

    column = headline["columns"][0]
    table = markdown_table(["quantity", "paper", "goal", column],
                           [[r["quantity"], r["paper"], r["goal"], r["values"][column] + (f" ({r['status'][column]})" if r["status"] else "")]
                            for r in headline["rows"]])
    lines = [f"# {title}", "", headline["summary"], "", "## Key numbers", "", table, ""]
    if headline["note"]:
        lines += [headline["note"], ""]
    pngs = sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*.png") if not p.name.startswith("."))
    videos = sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*.mp4") if not p.name.startswith("."))
    lines += ["## Figures", "", *([f"![{Path(p).stem}]({p})\n" for p in pngs] or ["None.", ""])]
    if videos:
        lines += ["## Videos", "", *(f"- [{v}]({v})" for v in videos), ""]
    return "\n".join([*lines, *details]).rstrip("\n") + "\n"


def finish(out: str | Path, title: str, headline: dict[str, Any], metrics: dict[str, Any], details: list[str] = ()) -> Path:
    """Write metrics.json (``metrics`` with the headline), then report.md and report.html; returns report.md's path."""
    from bha.experiments.engine.results import to_jsonable
    from bha.experiments.report_html import write_reports
    from bha.io import atomic_write_json

    out = Path(out)
    atomic_write_json(out / "metrics.json", to_jsonable({**metrics, "headline": headline}))
    return write_reports(out, _markdown(title, headline, out, list(details)))
