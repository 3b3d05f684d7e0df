"""`bha validate NAME --plant cc|twin`: a plant against the paper's measurements (bha.experiments.validate)."""

from __future__ import annotations

import argparse
import importlib.util

from bha.experiments.cli import checks as cli_checks
from bha.experiments.cli.output import print_result
from bha.experiments.validate import run_validation, takes_model, validations


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("name", help="fig3 (cc, twin); table1, table1-after, rest, settling, repeatability, dyn-vs-kin, uncertainty, ... (twin)")
    parser.add_argument("--plant", choices=("cc", "twin"), default="twin", help="plant to validate (most validations exist on the twin only)")
    parser.add_argument("--quick", action="store_true", help="small, fast version (for tests)")
    parser.add_argument("--seed", type=cli_checks.seed, default=0, help="seed of the postures and of the plant's noise")
    parser.add_argument("--out", type=cli_checks.output_dir, default=None,
                        help="run folder for the plot, NAME_PLANT.json, report.md and report.html (default: print only)")
    cli_checks.add_run_folder_options(parser, resume=None)
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    parser.add_argument("--noise", action="store_true", help="rest only: the closed loop holding postures with the default sensor noise")
    cli_checks.add_twin_params_option(parser)


def check(args: argparse.Namespace) -> None:
    table = validations(args.plant)
    if args.name not in table:
        raise ValueError(f"name: validation {args.name!r} does not exist for plant {args.plant!r}; choose one of {', '.join(table)}")
    if args.name == "uncertainty" and importlib.util.find_spec("SALib") is None:
        raise ValueError("uncertainty: needs SALib (pip install 'bha-twin[uncertainty]')")
    if args.noise and args.name != "rest":
        raise ValueError(f"--noise: only the rest validation takes it, not {args.name!r}")
    cli_checks.check_twin_params_plant(args)
    if args.twin_params is not None and not takes_model(table[args.name]):
        runs_on = ", ".join(n for n, f in table.items() if takes_model(f))
        raise ValueError(f"--twin-params: validation {args.name!r} builds its own twins (it takes no parameter file; these do: {runs_on})")
    if args.out is not None:
        cli_checks.check_run_folder(args.out, "--out", resume=False, overwrite=args.overwrite, resumable=False)
    elif args.overwrite:
        raise ValueError("--overwrite: only with --out (without it nothing is written)")


def run(args: argparse.Namespace) -> int:
    config = {"validation": args.name, "plant": args.plant, "quick": bool(args.quick), "seed": args.seed, "noise": bool(args.noise),
              "twin_params": str(args.twin_params or "")}
    with cli_checks.replacing_if(args.overwrite, args.out):
        print_result(run_validation(config, args.out), args.json)
    return 0
