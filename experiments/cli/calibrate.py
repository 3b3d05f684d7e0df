"""`bha calibrate LOG.npz [LOG2.npz ...] --params NAME,... --out PARAMS.json`: fit the twin to robot logs;
`bha calibrate --table1 [--out PATH]`: the shipped fit to the paper's Table I (bha.experiments.twin_calibrate)."""

from __future__ import annotations

import argparse
import json

from bha.experiments.cli import checks as c
from bha.experiments.cli.output import print_result

LOG_ONLY = ("holdout",)  # options of the log fit that the Table I fit has no use for


def _names(text: str) -> tuple[str, ...]:
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    if not names:
        raise argparse.ArgumentTypeError(f"need NAME[,NAME...], got {text!r}")
    return names


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("logs", nargs="*", type=c.input_file, metavar="LOG.npz", help="robot logs (bha-twin-log-v1, models/README.md); none with --table1")
    parser.add_argument("--table1", action="store_true",
                        help="fit segment 3 to the paper's Table I 'before' instead of logs: the fit that produces the shipped "
                        "models/twin_params.json (minutes)")
    parser.add_argument("--params", type=_names, default=None, metavar="NAME,NAME,...",
                        help="twin parameters to fit, e.g. pneumatics.conductance,total_mass (the paths of models/README.md's table; "
                        "required with logs; --table1: default its eleven, bha.twin.calibrate.FITTED)")
    parser.add_argument("--holdout", type=float, default=None, help="logs: tail of each log that is predicted, not fitted: a fraction in [0, 0.9) (default 0.2)")
    parser.add_argument("--twin-params", type=c.twin_params_file, default=None, metavar="PATH",
                        help="parameter file the fit starts from (default: the packaged models/twin_params.json)")
    parser.add_argument("--max-nfev", type=c.positive_int, default=None, help="residual evaluations (logs: each replays every log, default 30; "
                        "--table1: each measures Table I, about 1 s, default 40)")
    parser.add_argument("--out", type=c.output_file, default=None, metavar="PARAMS.json",
                        help="parameter file to write (required with logs; --table1: default the packaged models/twin_params.json)")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")


def _config(args: argparse.Namespace):  # noqa: ANN202
    from bha.experiments.twin_calibrate import CalibrateConfig, Table1Config

    try:
        if args.table1:
            if args.logs:
                raise ValueError("LOG.npz: --table1 fits the paper's table, not logs; give one or the other")
            given = [f"--{n}" for n in LOG_ONLY if getattr(args, n) is not None]
            if given:
                raise ValueError(f"{given[0]}: only for a fit to logs, not --table1")
            from bha.twin import param_file

            return Table1Config(out=str(args.out or param_file.packaged_path()), params=args.params or (), start=str(args.twin_params or ""),
                                max_nfev=args.max_nfev or 40)
        for flag, value in (("LOG.npz", args.logs), ("--params", args.params), ("--out", args.out)):
            if not value:
                raise ValueError(f"{flag}: required (or --table1 for the fit to the paper's Table I)")
        return CalibrateConfig(logs=tuple(str(p) for p in args.logs), params=args.params, out=str(args.out),
                               holdout=0.2 if args.holdout is None else args.holdout, start=str(args.twin_params or ""),
                               max_nfev=args.max_nfev or 30)
    except ValueError as exc:  # the config's own check, named by its option
        field, _, rest = str(exc).partition(": ")
        raise ValueError(str(exc) if field.startswith(("--", "LOG.npz")) else f"--{field.replace('_', '-')}: {rest}") from None


def check(args: argparse.Namespace) -> None:
    from bha.experiments.twin_calibrate import Table1Config, check as check_config

    config = _config(args)
    if not isinstance(config, Table1Config):
        check_config(config)


def run(args: argparse.Namespace) -> int:
    from bha.experiments.twin_calibrate import Table1Config, run as calibrate, run_table1

    config = _config(args)
    result = (run_table1 if isinstance(config, Table1Config) else calibrate)(config, verbose=not args.json)
    if args.json:
        print(json.dumps(result))
    else:
        print_result({k: v for k, v in result.items() if k != "residual_scale"}, False)
    return 0
