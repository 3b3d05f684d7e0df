"""`bha main`: the README's main job on the twin (same as `bha reproduce main`).

One twin trial of 20 000 samples (5 Hz, i.e. 66 min of robot time) with an evaluation on the K = 120
grid targets every 5 000 samples, 500 held-out targets and the Sec. IV-C feedback protocol at the end,
a babbling, a grid and a feedback video, and results/main/<run-id>/report.md. Measured: 5.7 min on
this 2-core machine (trial with evaluations, held-out set and feedback 192 s; re-evaluation for the 3-D
figures 26 s; videos 60 + 42 + 20 s).
"""

from __future__ import annotations

import argparse

from experiments import reproduce


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--quick", action="store_true", help="test sizes (600 samples, few frames)")
    parser.add_argument("--samples", type=int, default=None, help="samples (default 20000)")
    parser.add_argument("--eval-every", type=int, default=None, help="evaluation interval (default 5000)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=reproduce.Path, default=reproduce.Path("results"), help="results root (writes OUT/main/<run-id>/)")
    parser.add_argument("--run-id", default=None, help="run folder name (default: a time stamp)")
    parser.add_argument("--no-video", action="store_true", help="do not render videos")
    parser.add_argument("--alpha", type=float, nargs="+", default=None,
                        help="extra feedback gains measured beside the paper's alpha = 0.02 (e.g. 0.1)")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")


def run(args: argparse.Namespace) -> int:
    args.name, args.plants, args.trials = "main", None, None
    return reproduce.run(args)
