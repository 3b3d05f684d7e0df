"""`bha twin record --seconds S --seed N [--set twin.params.NAME=V ...] --out LOG.npz`: a twin's log
(bha.experiments.twin_record, format bha-twin-log-v1)."""

from __future__ import annotations

import argparse

from bha.experiments.cli import checks as c
from bha.experiments.cli.output import print_result


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from bha.experiments.twin_record import EXCITATIONS

    parser.add_argument("action", choices=("record",), help="record: drive a twin and write its log")
    parser.add_argument("--seconds", type=c.positive_float, default=60.0, help="length of the log [s]")
    parser.add_argument("--seed", type=c.seed, default=0, help="seed of the excitation, the sensor noise and the dropouts")
    parser.add_argument("--excitation", choices=EXCITATIONS, default="steps",
                        help="steps: random valve set-points; sweeps: slow triangles both ways; babble: the learner's goal babbling")
    parser.add_argument("--set", dest="settings", type=c.setting, action="append", default=[], metavar="twin.NAME=VALUE",
                        help="alter a twin field, repeatable (e.g. twin.params.pneumatics.conductance=5.2e-9; default: none)")
    parser.add_argument("--chamber-pressure", action="store_true", help="log the chambers' pressures too")
    parser.add_argument("--no-noise", action="store_true", help="noise-free readings (the twin's replay of the log is then exact)")
    parser.add_argument("--out", type=c.output_file, required=True, metavar="LOG.npz", help="log file to write (required, no default)")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")


def _config(args: argparse.Namespace):  # noqa: ANN202
    from bha.experiments.twin_record import RecordConfig

    for name, _ in args.settings:
        if not name.startswith("twin."):
            raise ValueError(f"--set: {name}: only twin.* fields alter the recorded twin")
    config = RecordConfig(seconds=args.seconds, seed=args.seed, excitation=args.excitation,
                          settings=tuple((n[len("twin."):], v) for n, v in args.settings),
                          chamber_pressure=bool(args.chamber_pressure), noise=not args.no_noise)
    try:
        config.model()
    except ValueError as exc:
        raise ValueError(f"--set: {exc}") from None
    return config


def check(args: argparse.Namespace) -> None:
    _config(args)


def run(args: argparse.Namespace) -> int:
    from bha.experiments.twin_record import record
    from bha.twin.twin_log import write_log

    log = record(_config(args))
    write_log(args.out, log)
    dropped = int((~(log.palm == log.palm).all(axis=1)).sum())
    print_result({"out": str(args.out), "rows": log.samples, "seconds": float(log.t[-1]), "sample_period_s": log.sample_period,
                  "excitation": args.excitation, "palm_dropouts": dropped, "settings": {n: v for n, v in args.settings}}, args.json)
    return 0
