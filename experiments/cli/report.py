"""`bha report DIR [DIR ...]`: rebuild DIR/report.html from a finished results folder
(bha.experiments.report_html), or put several runs side by side in one page (bha.experiments.compare).

    bha report results/main/RUN_ID                   # rebuilds results/main/RUN_ID/report.html
    bha report results/cmp/llm results/cmp/rls097 --out cmp.html --plot curves.png --md table.md
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from bha.experiments.cli import checks as c


def finished_run(text: str) -> Path:
    """argparse type: a finished bha results folder (config.json with bha's marker, and its report.md)."""
    from bha.experiments.engine.run_folder import read_marker

    path = Path(text)
    if not path.is_dir():
        raise argparse.ArgumentTypeError(f"no such folder: {path}")
    if read_marker(path) is None:
        raise argparse.ArgumentTypeError(f"{path} is not a bha results folder (no config.json with bha's marker)")
    if not (path / "report.md").is_file():
        raise argparse.ArgumentTypeError(f"{path} has no report.md: the run has not finished")
    return path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("dirs", type=finished_run, nargs="+", metavar="DIR",
                        help="results folders: one rebuilds its report.html, several are compared side by side")
    parser.add_argument("--out", type=c.output_file, default=None, metavar="FILE.html",
                        help="where the page goes (default: DIR/report.html for one folder, comparison.html here for several)")
    parser.add_argument("--plot", type=c.output_file, default=None, metavar="FILE.png",
                        help="also write the runs' learning curves to this PNG (goal-babbling runs; default: off)")
    parser.add_argument("--md", type=c.output_file, default=None, metavar="FILE.md",
                        help="also write the comparison table of `bha babble` runs to this markdown file (default: off)")
    parser.add_argument("--json", action="store_true", help="print the files written as JSON")


def check(args: argparse.Namespace) -> None:
    kinds = {d: json.loads((d / "config.json").read_text()).get("kind") for d in args.dirs}
    if args.md is not None and any(k != "babble" for k in kinds.values()):
        bad = next(d for d, k in kinds.items() if k != "babble")
        raise ValueError(f"--md: the comparison table needs `bha babble` runs; {bad} is a {kinds[bad]} run")
    if args.plot is not None and not any(k in ("babble", "reproduce") for k in kinds.values()):
        raise ValueError("--plot: no goal-babbling run among DIR (learning curves come from `bha babble` or `bha reproduce sec4|main`)")
    if len(set(d.resolve() for d in args.dirs)) != len(args.dirs):
        raise ValueError("DIR: the same folder is given twice")


def run(args: argparse.Namespace) -> int:
    from bha.experiments import compare
    from bha.experiments.babble_report import comparison_table
    from bha.experiments.report_html import rebuild
    from bha.io import atomic_write_text

    written = {}
    if len(args.dirs) == 1:
        written["page"] = str(rebuild(args.dirs[0], args.out))
    else:
        written["page"] = str(compare.write_page(args.dirs, args.out or Path("comparison.html")))
    if args.plot is not None:
        written["plot"] = compare.plot_curves(args.dirs, args.plot)
    if args.md is not None:
        text = comparison_table(args.dirs)
        written["md"] = str(atomic_write_text(args.md, text + "\n"))
        if not args.json:
            print(text)
    print(json.dumps(written) if args.json else "\n".join(f"{k}: {v}" for k, v in written.items()))
    return 0
