"""`bha sweep NAME`: parameter sweeps on the twin. ``delays``: sample rate x actuator lag (issue #5 item 4).

    bha sweep delays                      # 4 rates x 3 lags, 10 000 samples each, in parallel
    bha sweep delays --quick --json       # tiny version for tests
    bha sweep delays --resume --out DIR   # continue an interrupted sweep
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace

SWEEPS = ("delays",)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from experiments import cli_checks as c
    from experiments.delay_sweep import DelaySweepConfig

    d = DelaySweepConfig()
    parser.add_argument("name", choices=SWEEPS, help="which sweep (delays: sample rate x chamber-pressure lag)")
    parser.add_argument("--quick", action="store_true", help="tiny sweep for tests (2 rates x 2 lags, 60 samples)")
    parser.add_argument("--out", type=c.output_dir, default="results/sweep_delays", help="results folder")
    parser.add_argument("--json", action="store_true", help="print the per-setting summaries as JSON")
    parser.add_argument("--rates", type=c.positive_float, nargs="+", default=None, help=f"sample rates [Hz] (default {' '.join(f'{v:g}' for v in d.rates_hz)})")
    parser.add_argument("--lags", type=c.positive_float, nargs="+", default=None,
                        help=f"chamber-pressure time constants [s] (default {' '.join(f'{v:g}' for v in d.lags_s)}; twin default 0.15)")
    parser.add_argument("--samples", type=c.positive_int, default=None, help=f"babbling samples per setting (default {d.samples})")
    parser.add_argument("--eval-every", type=c.positive_int, default=None, help=f"evaluation interval (default {d.eval_every})")
    parser.add_argument("--trials", type=c.positive_int, default=None, help=f"trials per setting (default {d.trials})")
    parser.add_argument("--seed", type=c.seed, default=None, help="seed of the first trial (default 0)")
    parser.add_argument("--workers", type=c.positive_int, default=None, help="parallel processes (default: number of cores)")
    c.add_run_folder_options(parser, resume="continue an interrupted sweep in --out (same options)")


def _config(args: argparse.Namespace):  # noqa: ANN202 - DelaySweepConfig
    from experiments.delay_sweep import DelaySweepConfig, quick_config

    config = quick_config() if args.quick else DelaySweepConfig()
    overrides = {
        "rates_hz": tuple(args.rates) if args.rates else None,
        "lags_s": tuple(args.lags) if args.lags else None,
        "samples": args.samples,
        "eval_every": args.eval_every,
        "trials": args.trials,
        "seed": args.seed,
    }
    return replace(config, **{k: v for k, v in overrides.items() if v is not None})


def check(args: argparse.Namespace) -> None:
    """The sweep's configuration (every rate must suit the twin), the ranges and the run folder."""
    from experiments import cli_checks as c
    from experiments.babble import plant_factory_for

    config = _config(args)
    for rate in config.rates_hz:
        try:
            plant_factory_for(config.trial_config(rate))(config.seed)
        except ValueError as exc:
            raise ValueError(f"--rates: the twin cannot sample at {rate:g} Hz ({exc})") from None
    c.check_ranges()
    c.check_run_folder(args.out, "--out", args.resume, args.overwrite)
    if args.resume and (args.out / "grid.json").is_file():
        c.check_grid_file(args.out / "grid.json")


def run(args: argparse.Namespace) -> int:
    from experiments.cli_checks import clear_run_folder
    from experiments.delay_sweep import run_delay_sweep, sweep_table

    if args.overwrite:
        clear_run_folder(args.out)
    rows = run_delay_sweep(_config(args), out=args.out, workers=args.workers, resume=bool(args.resume), bar=not args.json)
    if args.json:
        print(json.dumps({"settings": rows, "out": str(args.out)}))
    else:
        print(sweep_table(rows))
        print(f"results in {args.out}")
    return 0
