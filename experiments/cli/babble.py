"""`bha babble`: goal-babbling trials on a plant (bha.experiments.babble)."""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path

from bha.experiments.babble import TrialConfig, run_experiment, plant_factory_for
from bha.experiments.babble_results import table
from bha.experiments.cli import checks as c
from bha.learning.feedback import FeedbackConfig
from bha.learning.workspace import GridSpec


def add_targets_option(parser: argparse.ArgumentParser) -> None:
    """``--targets FILE.json``: X* and the held-out sets (`bha targets build`), checked while parsing."""
    parser.add_argument("--targets", type=c.targets_json, default=None, metavar="FILE.json",
                        help="targets file: X* and the held-out sets as `bha targets build` writes it "
                        "(default: the packaged models/targets.json)")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--plant", default="cc", choices=("cc", "twin"), help="plant to babble on")
    parser.add_argument("--samples", type=c.positive_int, default=None, help="samples per trial (default 90000, quick 3000)")
    parser.add_argument("--trials", type=c.run_count, default=None, help="independent trials (default 3, quick 1)")
    parser.add_argument("--seed", type=c.seed, default=0, help="seed of the first trial (trial i uses seed + i)")
    parser.add_argument("--out", type=c.output_dir, default="results/babble", help="results folder")
    parser.add_argument("--json", action="store_true", help="print the results as JSON")
    parser.add_argument("--eval-every", type=c.positive_int, default=None, help="evaluation interval (default 9000, quick 1000)")
    parser.add_argument("--eval-at", type=c.positive_int, nargs="+", default=None, metavar="N",
                        help="further evaluations at these sample counts, e.g. 30000 (default: none)")
    parser.add_argument("--rate-hz", type=c.positive_float, default=TrialConfig().sample_rate_hz,
                        help="learner's sample rate [Hz] (default 5, Sec. IV-A); the plant's sample period is 1/HZ "
                        "(on the twin a multiple of its 20 ms controller period)")
    parser.add_argument("--workers", type=c.positive_int, default=None, help="parallel trial processes (default: number of cores)")
    c.add_run_folder_options(parser, resume="continue an interrupted run in --out (same options): finished trials are loaded, "
                             "unfinished ones continue from their last checkpoint (written at every evaluation)")
    parser.add_argument("--feedback", action=argparse.BooleanOptionalAction, default=True, help="run the Sec. IV-C feedback protocol at the end")
    parser.add_argument(
        "--alpha", type=c.positive_float, nargs="+", default=[FeedbackConfig().alpha],
        help="feedback gain (paper 0.02); further values are measured side by side (feedback_by_alpha)",
    )
    parser.add_argument("--heldout", type=c.count, default=None, help="points of each held-out set (inside, outside) evaluated (default 1000, quick 100)")
    add_targets_option(parser)
    parser.add_argument("--grid", type=c.grid_file, default=None, help="grid.json to use instead of the targets file's grid (default: the targets file's)")
    # the three learner choices beyond the paper that the docs compare; every other field: --set babbling.NAME=V
    parser.add_argument("--regressor", choices=("llm", "rls"), default="llm",
                        help="inverse estimate: llm = the paper's local-linear map with gradient steps; "
                        "rls = the same map, each local model fitted by recursive least squares (bha.learning.rls) "
                        "(= --set babbling.regressor=NAME)")
    parser.add_argument("--average", type=c.fraction, default=None,
                        help="beyond the paper: evaluate, feed back and save the average of the map's parameters over the last "
                        "fraction C of the updates (bha.learning.averaging; default off; = --set babbling.average=C)")
    parser.add_argument("--range-aware", action="store_true",
                        help="beyond the paper: deploy g's commands moved into the observed ranges with a forward model fitted "
                        "to the executed samples (bha.learning.range_aware; default off; = --set babbling.range_aware=true)")
    c.add_set_option(parser)
    c.add_twin_params_option(parser)
    parser.add_argument("--quick", action="store_true", help="short run for tests: 3000 samples, 1 trial, eval every 1000")


TRIAL_FLAGS = {"samples": "--samples", "eval_every": "--eval-every", "eval_at": "--eval-at", "trials": "--trials", "heldout": "--heldout",
               "sample_rate_hz": "--rate-hz", "alpha": "--alpha", "feedback_alphas": "--alpha", "seed": "--seed",
               "twin_params": "--twin-params"}


def flag_of(message: str, flags: dict[str, str]) -> str:
    """A config check's message ``FIELD: ...`` with the field replaced by its option (as the user wrote it)."""
    field, sep, rest = message.partition(": ")
    return f"{flags[field]}: {rest}" if sep and field in flags else message


def config_from_args(args: argparse.Namespace) -> TrialConfig:
    """The trial config of the arguments (``--set twin.*`` in its ``twin`` field)."""
    from bha.experiments.sweep_params import apply

    given = {"samples": args.samples, "eval_every": args.eval_every, "trials": args.trials, "heldout": args.heldout}
    try:
        trial = (TrialConfig.quick if args.quick else TrialConfig.paper)(
            plant=args.plant,
            **{k: v for k, v in given.items() if v is not None},
            eval_at=tuple(args.eval_at or ()),
            seed=args.seed,
            feedback=bool(args.feedback),
            targets=str(args.targets) if args.targets is not None else "",
            sample_rate_hz=args.rate_hz,
            feedback_config=replace(FeedbackConfig(), alpha=args.alpha[0]),
            feedback_alphas=tuple(args.alpha[1:]),
            twin_params=str(args.twin_params or ""),
        )
    except ValueError as exc:  # a config check (e.g. --eval-at against --samples): named by its option
        raise ValueError(flag_of(str(exc), TRIAL_FLAGS)) from None
    shortcuts = [("babbling.regressor", args.regressor), ("babbling.average", args.average), ("babbling.range_aware", bool(args.range_aware))]
    try:
        return apply(trial, (*shortcuts, *args.settings))
    except ValueError as exc:
        raise ValueError(f"--set: {exc}") from None


def check(args: argparse.Namespace) -> None:
    """Everything but the numbers (checked while parsing): the configuration, the ranges, the run folder."""
    config = config_from_args(args)
    c.check_ranges()
    try:
        plant_factory_for(config)(config.seed)  # the plant's own checks, e.g. the twin's controller period
    except ValueError as exc:
        raise ValueError(f"--rate-hz: the {config.plant} plant cannot sample at {config.sample_rate_hz:g} Hz ({exc})") from None
    c.check_run_folder(args.out, "--out", args.resume, args.overwrite)
    if args.resume:  # the inputs' content too (run_experiment checks it again, under the folder's lock)
        from bha.experiments.babble import resume_config_json, run_inputs
        from bha.experiments.engine.run_folder import check_resume

        check_resume(args.out, resume_config_json(config), run_inputs(config))
    if args.resume and (args.out / "grid.json").is_file():
        c.check_grid_file(args.out / "grid.json")  # config.json: read by check_run_folder, compared by run_experiment


def run(args: argparse.Namespace) -> int:
    config = config_from_args(args)
    grid = None if args.grid is None else GridSpec.from_dict(json.loads(Path(args.grid).read_text()))  # checked while parsing
    with c.replacing_if(args.overwrite, args.out):
        results, _ = run_experiment(config, out=args.out, grid=grid, workers=args.workers, resume=bool(args.resume), bar=not args.json)
    if args.json:
        print(json.dumps(json.loads((args.out / "results.json").read_text())))
    else:
        print(table(results))
        print(f"results in {args.out}")
    return 0
