"""`bha validate NAME --plant cc|twin`: a plant against the paper's measurements (bha.experiments.validate)."""

from __future__ import annotations

import argparse
import importlib.util

from bha.experiments.cli import checks as cli_checks
from bha.experiments.cli.output import print_result
from bha.experiments.validate import validations
from bha.io import atomic_write_json


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("name", help="fig3 (cc, twin); table1, table1-after, rest, settling, repeatability, dyn-vs-kin, uncertainty, ... (twin)")
    parser.add_argument("--plant", choices=("cc", "twin"), default="twin", help="plant to validate (most validations exist on the twin only)")
    parser.add_argument("--quick", action="store_true", help="small, fast version (for tests)")
    parser.add_argument("--seed", type=cli_checks.seed, default=0, help="seed of the postures and of the plant's noise")
    parser.add_argument("--out", type=cli_checks.output_dir, default=None, help="folder for the plot and NAME_PLANT.json (default: print only)")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    parser.add_argument("--noise", action="store_true", help="rest only: the closed loop holding postures with the default sensor noise")


def check(args: argparse.Namespace) -> None:
    table = validations(args.plant)
    if args.name not in table:
        raise ValueError(f"name: validation {args.name!r} does not exist for plant {args.plant!r}; choose one of {', '.join(table)}")
    if args.name == "uncertainty" and importlib.util.find_spec("SALib") is None:
        raise ValueError("uncertainty: needs SALib (pip install 'bha-twin[uncertainty]')")
    if args.noise and args.name != "rest":
        raise ValueError(f"--noise: only the rest validation takes it, not {args.name!r}")


def run(args: argparse.Namespace) -> int:
    options = {"noise": True} if args.noise else {}
    result = validations(args.plant)[args.name](quick=args.quick, seed=args.seed, out=args.out, **options)
    if args.out is not None:
        atomic_write_json(args.out / f"{args.name}_{args.plant}.json", result)
    print_result(result, args.json)
    return 0
