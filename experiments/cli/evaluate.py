"""`bha evaluate LEARNER.npz --plant cc --targets FILE.npy --json [--feedback]` (bha.experiments.evaluate)."""

from __future__ import annotations

import argparse
import json
import sys

from bha.experiments.cli import checks as c
from bha.experiments.evaluate import EvaluateConfig, run_evaluation
from bha.learning.feedback import FeedbackConfig


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("learner", type=c.learner_file, metavar="LEARNER", help="learner npz written by `bha babble`")
    parser.add_argument("--plant", default="cc", choices=("cc", "twin"), help="plant to evaluate on")
    parser.add_argument("--targets", type=c.targets_file, default=None, metavar="FILE.npy",
                        help=".npy file with (N, 3) targets [m] (default: the learner's grid)")
    parser.add_argument("--feedback", action="store_true", help="use the Sec. IV-C feedback protocol")
    parser.add_argument("--alpha", type=c.positive_float, default=FeedbackConfig().alpha, help="feedback gain (paper 0.02)")
    parser.add_argument("--seed", type=c.seed, default=0, help="plant seed (noise)")
    parser.add_argument("--out", type=c.output_dir, default=None,
                        help="run folder for evaluation.json, errors.png, report.md and report.html (default: print only)")
    c.add_run_folder_options(parser, resume=None)
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    c.add_twin_params_option(parser)


def check(args: argparse.Namespace) -> None:
    c.check_twin_params_plant(args)
    c.check_ranges()  # the CC plant and the reach bound read them
    if args.out is not None:
        c.check_run_folder(args.out, "--out", resume=False, overwrite=args.overwrite, resumable=False)
    elif args.overwrite:
        raise ValueError("--overwrite: only with --out (without it nothing is written)")


def config_from_args(args: argparse.Namespace) -> EvaluateConfig:
    return EvaluateConfig(learner=str(args.learner), plant=args.plant, targets=str(args.targets or ""), feedback=bool(args.feedback),
                          alpha=args.alpha, seed=args.seed, twin_params=str(args.twin_params or ""))


def run(args: argparse.Namespace) -> int:
    from bha.twin.reach import beyond_reach, max_reach

    targets = c.read_targets(args.targets) if args.targets is not None else None
    if targets is not None:
        reach = max_reach()
        far = int(beyond_reach(targets, reach).sum())
        if far:
            print(f"bha evaluate: warning: --targets: {far} of {len(targets)} targets in {args.targets} are farther than "
                  f"{reach:.2f} m from the base, the trunk's greatest reach; no posture reaches them", file=sys.stderr)
    with c.replacing_if(args.overwrite, args.out):
        res = run_evaluation(config_from_args(args), targets, args.out)
    if args.json:
        print(json.dumps(res))
    else:
        for k in ("mean_m", "median_m", "max_m", "failure_corr", "diverged", "n", "unreachable_targets"):
            if k in res:
                print(f"{k:>19}: {res[k]}")
    return 0
