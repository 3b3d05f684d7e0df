"""python -m benchmarks NAME [--samples N] [--json] (see benchmarks/__init__.py)."""

from __future__ import annotations

import sys

from benchmarks import BENCHES, run
from bha.experiments.cli import checks as c
from bha.experiments.cli.output import print_result


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    prog = "python -m benchmarks"
    if argv[:1] == ["--prog"]:  # `bha bench` names itself in messages
        prog, argv = argv[1], argv[2:]
    parser = c.Parser(prog=prog, description=__doc__)
    parser.add_argument("name", choices=sorted(BENCHES), help="what to benchmark")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    parser.add_argument("--samples", type=c.positive_int, default=None,
                        help="sample count for benchmarks that take one (trial: babbling samples, default 90000; twin: timed steps; env: steps per plant, default 2000; batch: sample periods per size, default 20)")
    args = parser.parse_args(argv)
    try:
        result = run(args.name, args.samples)
    except ValueError as exc:
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return 2
    print_result(result, args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
