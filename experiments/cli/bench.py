"""`bha bench NAME [--samples N] [--json]`: the speed benchmarks of benchmarks/ in the source checkout.

The benchmarks live outside the installed package (nothing in it imports them): this command finds the
checkout (the current folder or one above it holding benchmarks/ beside pyproject.toml) and runs
``python -m benchmarks NAME ...`` there, with this interpreter, so they measure the installed bha.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

from bha.experiments.cli import checks as c

NAMES = ("batch", "cc", "env", "learner", "trial", "twin", "warp")


def checkout(start: Path | None = None) -> Path | None:
    """The nearest folder from ``start`` (default: the current one) upwards with benchmarks/ and pyproject.toml."""
    here = (start or Path.cwd()).resolve()
    for folder in (here, *here.parents):
        if (folder / "benchmarks" / "__init__.py").is_file() and (folder / "pyproject.toml").is_file():
            return folder
    return None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("name", choices=NAMES, help="what to benchmark (benchmarks/<NAME>.py)")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    parser.add_argument("--samples", type=c.positive_int, default=None,
                        help="sample count for benchmarks that take one (trial: babbling samples, default 90000; twin: timed steps; env: steps per plant, default 2000; batch: sample periods per size, default 20)")


def check(args: argparse.Namespace) -> None:
    if checkout() is None:
        raise ValueError("NAME: the benchmarks live in a source checkout's benchmarks/ folder; run `bha bench` inside a clone "
                         "of the repository (or `python -m benchmarks NAME` there)")


def run(args: argparse.Namespace) -> int:
    argv = [sys.executable, "-m", "benchmarks", "--prog", "bha bench", args.name, *(["--json"] * bool(args.json)),
            *(["--samples", str(args.samples)] if args.samples is not None else [])]
    return subprocess.run(argv, cwd=checkout()).returncode
