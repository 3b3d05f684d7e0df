"""`bha calibrate LOG.npz [LOG2.npz ...] --params NAME,... --out PARAMS.json`: fit the twin to robot logs
(bha.experiments.twin_calibrate)."""

from __future__ import annotations

import argparse
import json

from bha.experiments.cli import checks as c
from bha.experiments.cli.output import print_result


def _names(text: str) -> tuple[str, ...]:
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    if not names:
        raise argparse.ArgumentTypeError(f"need NAME[,NAME...], got {text!r}")
    return names


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("logs", nargs="+", type=c.input_file, metavar="LOG.npz", help="robot logs (bha-twin-log-v1, models/README.md)")
    parser.add_argument("--params", type=_names, required=True, metavar="NAME,NAME,...",
                        help="twin parameters to fit, e.g. pneumatics.conductance,total_mass (the paths of models/README.md's table; required, no default)")
    parser.add_argument("--holdout", type=float, default=0.2, help="tail of each log that is predicted, not fitted: a fraction in [0, 0.9)")
    parser.add_argument("--twin-params", type=c.input_file, default=None, metavar="PATH",
                        help="parameter file the fit starts from (default: the packaged models/twin_params.json)")
    parser.add_argument("--max-nfev", type=c.positive_int, default=30, help="residual evaluations (each replays every log)")
    parser.add_argument("--out", type=c.output_file, required=True, metavar="PARAMS.json", help="parameter file to write (required, no default)")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")


def _config(args: argparse.Namespace):  # noqa: ANN202
    from bha.experiments.twin_calibrate import CalibrateConfig

    try:
        return CalibrateConfig(logs=tuple(str(p) for p in args.logs), params=args.params, out=str(args.out), holdout=args.holdout,
                               start=str(args.twin_params or ""), max_nfev=args.max_nfev)
    except ValueError as exc:  # the config's own check, named by its option
        raise ValueError(f"--{str(exc).replace('_', '-')}") from None


def check(args: argparse.Namespace) -> None:
    from bha.experiments.twin_calibrate import check as check_config

    check_config(_config(args))


def run(args: argparse.Namespace) -> int:
    from bha.experiments.twin_calibrate import run as calibrate

    result = calibrate(_config(args), verbose=not args.json)
    if args.json:
        print(json.dumps(result))
    else:
        print_result({k: v for k, v in result.items() if k != "residual_scale"}, False)
    return 0
