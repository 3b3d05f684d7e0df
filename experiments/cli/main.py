"""The ``bha`` command line. It only parses arguments and calls experiment functions.

Each subcommand lives in its own module of this package with ``add_arguments(parser)``, an optional
``check(args)`` (checks that need several arguments; run before anything else) and ``run(args) -> int``;
those only parse, build a protocol's config, call it and print.

Exit codes: 0 done; 2 bad input (one line on stderr naming the argument or file, bha.experiments.cli.checks:
whatever exception reading or checking the input raised); 1 a failure while working (one line; the
traceback with ``--debug`` or BHA_DEBUG=1); 130 interrupted (Ctrl-C), 143 terminated (SIGTERM), each
with one line, the workers stopped and the run folder resumable.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from bha.experiments.cli.checks import Parser, printable

# name -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "babble": ("bha.experiments.cli.babble", "run online goal babbling trials on a plant (Sec. III, IV-A)"),
    "targets": ("bha.experiments.cli.targets", "build the target set X* and the held-out sets from a survey of the plant's reach (models/targets.json)"),
    "evaluate": ("bha.experiments.cli.evaluate", "evaluate a saved learner on Cartesian targets"),
    "validate": ("bha.experiments.cli.validate", "check a plant against the paper (fig3, table1, settling, ...)"),
    "bench": ("bha.experiments.cli.bench", "speed benchmarks (cc, twin, learner, trial, env; from a source checkout, benchmarks/)"),
    "sweep": ("bha.experiments.cli.sweep", "parameter sweeps: babble trials over config fields x seeds, on local processes or Ray (preset delays: sample rate x valve speed)"),
    "nonstationary": ("bha.experiments.cli.nonstationary", "Figs. 10a/10b/11 and Table I drift: nonstationary plants, learning on vs off (Sec. V-B, V-C, II-C)"),
    "render": ("bha.experiments.cli.render", "offscreen videos of the twin: babbling, evaluation grid, feedback, posture"),
    "reproduce": ("bha.experiments.cli.reproduce", "reproduce the paper's experiments (sec2, sec4, main, all) into a results folder with report.md"),
    "twin": ("bha.experiments.cli.twin", "record a twin's log (bha-twin-log-v1): random pressure steps, sweeps or goal babbling, optionally with altered parameters"),
    "calibrate": ("bha.experiments.cli.calibrate", "fit named twin parameters to robot logs and write a parameter file (bha-twin-params-v1)"),
    "report": ("bha.experiments.cli.report", "the HTML page of a finished results folder (report.html), or several runs side by side"),
    "main": ("bha.experiments.cli.main_job", "the main job: one 20 000-sample twin trial with evaluation, feedback, videos and a report (about 5 min on 2 cores, docs/RESULTS.md)"),
}


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser; only ``command``'s module is imported (a slow or broken one cannot hurt the rest)."""
    parser = Parser(
        prog="bha",
        description="BHA digital twin: a MuJoCo model of the Festo Bionic Handling Assistant, the "
        "constant-curvature model, and the online goal-babbling learner of Rolf & Steil.",
        epilog="Run `bha COMMAND --help` for the options of a command.",
    )
    parser.add_argument("--debug", action="store_true", help="show the Python traceback of a failure (also: BHA_DEBUG=1)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, (module, help_) in COMMANDS.items():
        p = sub.add_parser(name, help=help_, description=help_)
        # SUPPRESS: `bha --debug CMD` is not reset by the subcommand's own default
        p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help="show the Python traceback of a failure")
        if name == command:
            mod = importlib.import_module(module)
            mod.add_arguments(p)
            p.set_defaults(_module=mod, _parser=p)
    return parser


def debug_wanted(args: argparse.Namespace | None = None) -> bool:
    """``--debug`` or BHA_DEBUG set to anything but empty / 0."""
    return bool(getattr(args, "debug", False)) or os.environ.get("BHA_DEBUG", "") not in ("", "0")


def main(argv: list[str] | None = None) -> int:
    from bha.experiments.engine.parallel import sigterm_raises

    argv = sys.argv[1:] if argv is None else argv
    command = next((a for a in argv if not a.startswith("-")), None)
    prog = f"bha {command}" if command in COMMANDS else "bha"
    with sigterm_raises():  # SIGTERM stops a run as Ctrl-C does: workers stopped, files complete, one line
        try:
            return _main(argv, command, prog)
        except KeyboardInterrupt as exc:
            from bha.experiments.engine.parallel import Terminated

            if isinstance(exc, Terminated):
                print(f"{prog}: terminated", file=sys.stderr)
                return 143
            print(f"{prog}: interrupted", file=sys.stderr)
            return 130


def _main(argv: list[str], command: str | None, prog: str) -> int:
    args = None
    try:
        args, unknown = build_parser(command if command in COMMANDS else None).parse_known_args(argv)
        if unknown:  # reported by the subcommand's parser, so the message says which command
            args._parser.error(f"unrecognized arguments: {' '.join(unknown)}")
        check = getattr(args._module, "check", None)
        if check is not None:
            check(args)  # everything that needs several arguments, before any work
    except SystemExit as exc:  # --help (0) or a bad argument (2, one line already printed)
        return exc.code if isinstance(exc.code, int) else 2
    except Exception as exc:  # noqa: BLE001 - whatever reading the input raised: bad input, exit 2
        # (RecursionError of a deeply nested file, MemoryError, OSError, ...: the message names the
        # argument or file; a traceback would only hide it)
        if debug_wanted(args):
            raise
        print(f"{prog}: error: {_one_line(exc)}{_filename(exc)}", file=sys.stderr)
        return 2
    try:
        return int(args._module.run(args) or 0)
    except ValueError as exc:  # bad input found while working (the message names the argument or file)
        if debug_wanted(args):
            raise
        print(f"{prog}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # stdout closed by the reader (e.g. `| head`): nothing left to say
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except Exception as exc:  # a failure while working (simulation, rendering, disk): one line unless debugging
        if debug_wanted(args):
            raise
        print(f"{prog}: failed: {type(exc).__name__}: {_one_line(exc)}{_filename(exc)} (run with --debug or BHA_DEBUG=1 for the "
              "traceback)", file=sys.stderr)
        return 1


def _filename(exc: BaseException) -> str:
    """`` (FILE)`` of an OSError whose message does not name its file."""
    name = getattr(exc, "filename", None) if isinstance(exc, OSError) else None
    return f" ({printable(str(name))})" if name and str(name) not in str(exc) else ""


def _one_line(exc: BaseException) -> str:
    return printable(" ".join(str(exc).split())) or type(exc).__name__


if __name__ == "__main__":
    raise SystemExit(main())
