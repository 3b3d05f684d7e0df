"""The ``bha`` command line. It only parses arguments and calls experiment functions.

Each subcommand lives in its own module with ``add_arguments(parser)`` and ``run(args) -> int``.
"""

from __future__ import annotations

import argparse
import importlib
import sys

# name -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "babble": ("experiments.babble", "run online goal babbling trials on a plant (Sec. III, IV-A)"),
    "targets": ("experiments.targets", "build the target set X* and the held-out sets from a survey of the plant's reach (models/targets.json)"),
    "evaluate": ("experiments.evaluate", "evaluate a saved learner on Cartesian targets"),
    "validate": ("experiments.validate", "check a plant against the paper (fig3, table1, settling, ...)"),
    "bench": ("experiments.bench", "speed benchmarks (cc, twin, learner, trial)"),
    "sweep": ("experiments.sweep", "parameter sweeps on the twin (delays: sample rate x actuator lag)"),
    "nonstationary": ("experiments.nonstationary_cli", "Figs. 10a/10b/11 and Table I drift: nonstationary plants, learning on vs off (Sec. V-B, V-C, II-C)"),
    "render": ("experiments.render", "offscreen videos of the twin: babbling, evaluation grid, feedback, posture"),
    "reproduce": ("experiments.reproduce", "reproduce the paper's experiments (sec2, sec4, main, all) into a results folder with report.md"),
    "main": ("experiments.main_job", "the main job: one 20 000-sample twin trial with evaluation, feedback, videos and a report (~6 min on 2 cores)"),
}


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser; only ``command``'s module is imported (a slow or broken one cannot hurt the rest)."""
    parser = argparse.ArgumentParser(
        prog="bha",
        description="BHA digital twin: a MuJoCo model of the Festo Bionic Handling Assistant, the "
        "constant-curvature model, and the online goal-babbling learner of Rolf & Steil.",
        epilog="Run `bha COMMAND --help` for the options of a command.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, (module, help_) in COMMANDS.items():
        p = sub.add_parser(name, help=help_, description=help_)
        if name == command:
            mod = importlib.import_module(module)
            mod.add_arguments(p)
            p.set_defaults(_module=mod)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    command = next((a for a in argv if not a.startswith("-")), None)
    args = build_parser(command if command in COMMANDS else None).parse_args(argv)
    try:
        return int(args._module.run(args) or 0)
    except (ValueError, RuntimeError) as exc:
        # Input and simulation errors carry a message meant for the user; no traceback.
        print(f"bha {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
