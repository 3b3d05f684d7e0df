"""Side-by-side table of `bha babble` runs (mean +- std over trials), as in learning/README.md, and where
their final error sits.

    python -m studies.compare DIR [DIR ...] [--out FILE.md] [--plot FILE.png] [--by-pinned]

The table and the curves are the package's (`bha report DIR1 DIR2 ... --md FILE.md --plot FILE.png`
writes them, and an HTML page of the runs side by side): one row per run folder
(bha.experiments.babble_report.comparison_table) and their learning curves
(bha.experiments.compare.plot_curves). ``--by-pinned`` adds this study's part: the last evaluation's
E^X over the targets grouped by how many segments' commands g(psi(x*)) lie outside Q
(models/ranges.json), pooled over the trials (learning/README.md, "Where the error sits").
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from bha.experiments.babble_report import comparison_table


def by_pinned(folder: Path) -> dict[int, tuple[float, float]]:
    """{k: (targets per trial, mean E^X [m])} of the run's last evaluation, k = 0..3 segments whose
    command g(psi(x*)) of the saved learner lies outside Q, pooled over the trials (groups that never
    occur are left out)."""
    from bha.twin.ranges import ActuationRanges
    from studies.feedback_diagnosis import outside_q, pinned_segments
    from bha.learning.llm import LocalLinearMap
    from bha.learning.workspace import GridSpec, psi, target_grid

    folder = Path(folder)
    trials = json.loads((folder / "results.json").read_text())["trials"]
    X = target_grid(GridSpec.from_dict(json.loads((folder / "grid.json").read_text())))
    ranges = ActuationRanges.load()
    k_all, e_all = [], []
    for t in trials:
        stem = Path(t["learner"]).stem  # the files of the run's own folder, wherever it was moved
        q_star = LocalLinearMap.load(folder / f"{stem}.npz").predict(psi(X))
        k_all.append(pinned_segments(outside_q(q_star, ranges)))
        e_all.append(np.load(folder / f"{stem}_curves.npz")["errors"][-1])
    k, e = np.concatenate(k_all), np.concatenate(e_all)
    return {int(j): (float((k == j).sum()) / len(trials), float(e[k == j].mean())) for j in np.unique(k)}


def pinned_table(dirs: list[Path]) -> str:
    """Markdown table of :func:`by_pinned` for the runs in ``dirs``."""
    lines = ["| run | " + " | ".join(f"{j} pinned: targets, mean" for j in range(4)) + " | mean |", "|" + "---|" * 6]
    for d in dirs:
        g = by_pinned(d)
        cells = [f"{g[j][0]:.1f}, {g[j][1] * 100:.2f}" if j in g else "–" for j in range(4)]
        total = sum(n * m for n, m in g.values()) / sum(n for n, _ in g.values())
        lines.append(f"| {Path(d).name} | " + " | ".join(cells) + f" | {total * 100:.2f} |")
    return "\n".join(lines) + "\n\n(the last evaluation; targets per trial and mean E^X [cm] by segments whose command lies outside Q)"


def main(argv: list[str] | None = None) -> int:
    from bha.io import atomic_write_text
    from bha.experiments.cli import checks as c

    def run_dir(text: str) -> Path:
        p = Path(text)
        for name in ("results.json", "config.json"):
            try:
                c.read_json_file(p / name, "bha babble results")
            except ValueError as exc:
                raise argparse.ArgumentTypeError(f"not a bha babble run folder ({exc})") from None
        return p

    p = c.Parser(prog="python -m studies.compare", description=__doc__.splitlines()[0])
    p.add_argument("dirs", type=run_dir, nargs="+", metavar="DIR", help="bha babble run folders")
    p.add_argument("--out", type=c.output_file, default=None, help="also write the table to this markdown file (default: off)")
    p.add_argument("--plot", type=c.output_file, default=None, help="also draw the runs' learning curves into this PNG file (default: off)")
    p.add_argument("--by-pinned", action="store_true",
                   help="also tabulate the final error by segments whose command lies outside Q (default: off)")
    args = p.parse_args(argv)
    if args.by_pinned:  # the files by_pinned reads, checked before any work
        for d in args.dirs:
            stems = [Path(t["learner"]).stem for t in json.loads((d / "results.json").read_text())["trials"]]
            for f in [d / "grid.json", *(d / f"{st}.npz" for st in stems), *(d / f"{st}_curves.npz" for st in stems)]:
                if not f.is_file():
                    p.error(f"--by-pinned: {d} lacks {f.name}")
    text = comparison_table(args.dirs) + ("\n\n" + pinned_table(args.dirs) if args.by_pinned else "")
    if args.out is not None:
        atomic_write_text(args.out, text + "\n")
    if args.plot is not None:
        from bha.experiments.compare import plot_curves

        plot_curves(args.dirs, args.plot)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
