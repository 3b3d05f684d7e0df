"""`bha reproduce NAME|all`: the paper's experiments (bha.experiments.reproduce, and Sec. V through
bha.experiments.nonstationary) into ``OUT/NAME/RUN_ID/``."""

from __future__ import annotations

import argparse
import json
import os
from typing import Any

from bha.experiments import nonstationary_run as ns
from bha.experiments.cli import checks as c
from bha.experiments.engine.results import to_jsonable
from bha.experiments.engine.run_folder import config_part
from bha.experiments.reproduce import (
    NAMES, NONSTATIONARY, PLANT_NAMES, ReproduceConfig, gl_status, names_for, plan, preset, reproduce, run_folder, stamp,
)


def plant_list(text: str) -> tuple[str, ...]:
    """argparse type of --plants: comma-separated distinct plant names."""
    plants = tuple(p.strip() for p in text.split(",") if p.strip())
    if not plants or any(p not in PLANT_NAMES for p in plants) or len(set(plants)) != len(plants):
        raise argparse.ArgumentTypeError(f"need distinct names from {', '.join(PLANT_NAMES)} separated by commas, got {text!r}")
    return plants


def add_run_arguments(parser: argparse.ArgumentParser, main: bool = False) -> None:
    """The options `bha reproduce` and `bha main` share (``main``: the main job's defaults in the help)."""
    parser.add_argument("--quick", action="store_true", help="test sizes (1 trial, 600 samples, few frames); numbers not comparable")
    parser.add_argument("--samples", type=c.positive_int, default=None,
                        help="samples per trial (default 20000)" if main else "samples per trial (default 90000; main 20000)")
    parser.add_argument("--eval-every", type=c.positive_int, default=None,
                        help="evaluation interval (default 5000)" if main else "evaluation interval (default 9000; main 5000)")
    parser.add_argument("--seed", type=c.seed, default=0, help="seed of the first trial (trial i uses seed + i)")
    parser.add_argument("--out", type=c.output_dir, default="results",
                        help="results root: writes OUT/main/RUN_ID/" if main else "results root: writes OUT/NAME/RUN_ID/")
    parser.add_argument("--run-id", type=c.run_id, default=None, help="run folder name, a plain name (default: a time stamp)")
    c.add_run_folder_options(parser, resume="continue an interrupted run (needs --run-id): its trials continue from their "
                             "checkpoints, the rest is redone")
    parser.add_argument("--no-video", action="store_true", help="do not render videos")
    parser.add_argument("--alpha", type=c.positive_float, nargs="+", default=None,
                        help="extra feedback gains measured beside the paper's alpha = 0.02, e.g. 0.1 (default: none)")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON (and no progress)")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "name", choices=NAMES, metavar="NAME",
        help="sec2 (aliases fig3, table1), sec4 (aliases fig5, fig6, fig7, table3, fig9), main, "
        "fig10a, fig10b, fig11, table1-drift (Sec. V, as `bha nonstationary`), or all",
    )
    parser.add_argument("--plants", type=plant_list, default=None, help="comma-separated plants, e.g. cc,twin (default: both; main: twin)")
    parser.add_argument("--trials", type=c.run_count, default=None, help="trials per plant (default 3; main 1)")
    add_run_arguments(parser)


def _config(args: argparse.Namespace, name: str) -> ReproduceConfig:
    return preset(
        name, quick=args.quick, plants=args.plants, trials=args.trials, samples=args.samples, eval_every=args.eval_every,
        seed=args.seed, root=args.out, run_id=args.run_id, videos=not args.no_video,
        feedback_alphas=tuple(getattr(args, "alpha", None) or ()) or None,
    )


def _nonstationary(args: argparse.Namespace, name: str) -> ns.NonstationaryRun:
    """`bha reproduce fig10a|fig10b|fig11|table1-drift` = `bha nonstationary NAME` with the same options,
    into OUT/NAME/RUN_ID."""
    return ns.run_preset(name, args.out / name / args.run_id, tuple(args.plants or ns.PLANTS), quick=args.quick, samples=args.samples,
                         seed=args.seed, trials=args.trials, eval_every=args.eval_every)


def _resume_key(doc: Any) -> Any:
    """What of a config.json must agree for --resume (the results root and the name typed may differ)."""
    return {k: v for k, v in doc.items() if k not in ("root", "requested")} if isinstance(doc, dict) else doc


def check(args: argparse.Namespace) -> None:
    """All configurations and run folders, before anything runs (`all` checks every part)."""
    names = names_for(args.name)
    if args.resume:
        if args.run_id is None:
            raise ValueError("--resume: needs --run-id (the run to continue)")
        sec5 = [n for n in names if n in NONSTATIONARY]
        if sec5:
            raise ValueError(f"--resume: {', '.join(sec5)} cannot be resumed (use `bha nonstationary NAME --finish`)")
    if args.run_id is None:
        args.run_id = stamp() + ("-quick" if args.quick else "")  # one id for every part of the run
    c.check_ranges()
    args._configs = [_config(args, n) for n in names if n not in NONSTATIONARY]
    for config in args._configs:
        folder = run_folder(config)
        c.check_run_folder(folder, "--run-id", args.resume, args.overwrite)
        if args.resume:
            saved = config_part(c.read_json_file(folder / "config.json", "run configuration"))
            if _resume_key(saved) != _resume_key(json.loads(json.dumps(to_jsonable(config)))):
                raise ValueError(f"--resume: {folder / 'config.json'} differs from this run's configuration (same options as the run to resume?)")
    args._nonstationary = [_nonstationary(args, n) for n in names if n in NONSTATIONARY]
    for run in args._nonstationary:
        c.check_run_folder(run.out, "--run-id", resume=False, overwrite=args.overwrite)


def run(args: argparse.Namespace) -> int:
    from bha.experiments.engine.progress import RunProgress
    from bha.experiments.reproduce_report import print_summary

    configs, ns_runs = args._configs, args._nonstationary
    if any(cfg.videos and "twin" in cfg.plants for cfg in configs) and not os.environ.get("MUJOCO_GL"):
        gl_status()  # choose the GL backend before the twin imports mujoco (reason printed when rendering)
    stages = [s for cfg in configs for s in plan(cfg)] + [s for r in ns_runs for s in r.stages()]
    summaries, sec5 = [], []
    with RunProgress(stages, enabled=not args.json) as progress:
        for cfg in configs:
            with c.replacing_if(args.overwrite, run_folder(cfg)):
                summaries.append(reproduce(cfg, progress, resume=args.resume))
        for r in ns_runs:
            with c.replacing_if(args.overwrite, r.out):
                sec5.append((r, ns.run_named(r, progress)))
    if args.json:
        docs = [*summaries, *({"experiment": r.name, "folder": str(r.out), "metrics": m} for r, m in sec5)]
        print(json.dumps(to_jsonable(docs if len(docs) > 1 else docs[0])))
    else:
        for s in summaries:
            print_summary(s)
        for r, _ in sec5:
            print((r.out / "report.md").read_text())
            print(f"results in {r.out}")
    return 0
