"""`bha render babble|grid|feedback|posture`: offscreen videos of the twin (bha.experiments.render)."""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path

from bha.experiments.cli import checks as c
from bha.experiments.render import KINDS, OPTIONS, RenderConfig
from bha.experiments.render_run import run_render


_FLAGS = {"learner": "--learner", "samples": "--samples", "every": "--every", "n_targets": "--n-targets"}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("kind", choices=KINDS, help="babble: goal babbling; grid: evaluation on the 120 targets; "
                        "feedback: Cartesian feedback on a few targets; posture: a posture being settled")
    parser.add_argument("--learner", type=c.learner_file, default=None,
                        help="learner npz from `bha babble` (grid, feedback; babble continues it; default: none, grid/feedback pretrain)")
    parser.add_argument("--samples", type=c.positive_int, default=None, help="babble: samples rendered (default 1500); grid/feedback: pretraining samples without --learner (default 3000)")
    parser.add_argument("--every", type=c.positive_int, default=None, help="babble, feedback, posture: a frame every n-th sample (0.2 s each; default 2)")
    parser.add_argument("--seed", type=c.seed, default=0, help="seed of the twin's noise, the babbler and the target choice")
    parser.add_argument("--n-targets", type=c.positive_int, default=None,
                        help="grid: the first N of the 120 targets (default all); feedback: N random grid targets (default 4)")
    parser.add_argument("--out", type=c.output_dir, default=None,
                        help="run folder for the mp4, its still (png), report.md and report.html (default: results/render/KIND)")
    c.add_run_folder_options(parser, resume=None)
    parser.add_argument("--quick", action="store_true", help="a few small frames (tests)")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    c.add_twin_params_option(parser)


def check(args: argparse.Namespace) -> None:
    given = [name for name in _FLAGS if getattr(args, name) is not None]
    unused = [_FLAGS[name] for name in given if name not in OPTIONS[args.kind]]
    if unused:
        raise ValueError(f"{', '.join(unused)}: not used by `render {args.kind}` (it uses {', '.join(_FLAGS[n] for n in OPTIONS[args.kind])})")
    if args.kind in ("grid", "feedback") and args.learner is not None and args.samples is not None:
        raise ValueError(f"--samples: `render {args.kind}` pretrains only without --learner")
    if args.n_targets is not None and args.n_targets > 120:
        raise ValueError(f"--n-targets: the grid has 120 targets, got {args.n_targets}")
    if args.kind != "posture":
        c.check_ranges()  # the target grid is derived on the CC plant
    config_from_args(args)
    c.check_run_folder(c.check_output_dir(out_of(args)), "--out", resume=False, overwrite=args.overwrite, resumable=False)


def out_of(args: argparse.Namespace) -> Path:
    return args.out if args.out is not None else Path("results/render") / args.kind


def config_from_args(args: argparse.Namespace) -> RenderConfig:
    c = RenderConfig.quick(args.kind) if args.quick else RenderConfig(kind=args.kind)
    if args.learner is not None:
        c = replace(c, learner=args.learner)
    if args.samples is not None:
        c = replace(c, **({"samples": args.samples} if args.kind == "babble" else {"pretrain": args.samples}))
    if args.every is not None:
        c = replace(c, every=args.every)
    if args.n_targets is not None:
        c = replace(c, **({"max_targets": args.n_targets} if args.kind == "grid" else {"targets": args.n_targets}))
    return replace(c, seed=args.seed, twin_params=str(args.twin_params or ""))


def run(args: argparse.Namespace) -> int:
    with c.replacing_if(args.overwrite, out_of(args)):
        info = run_render(config_from_args(args), out_of(args))
    if args.json:
        print(json.dumps(info))
    else:
        backend = info["gl_backend"]
        print(f"{info['frames']} frames ({backend}) in {info['wall_s']:.1f} s -> {info['video']}" + (f", {info['png']}" if "png" in info else "")
              + f"\nreport: {out_of(args) / 'report.md'}")
    return 0
