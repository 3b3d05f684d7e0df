"""Speed benchmarks of the twin, the learner and the environment: throughputs, real-time factors and
ratios measured in one run, never timed tests. Outside the installed package: they may import anything
of it, nothing in it imports them. Run from a checkout:

    python -m benchmarks NAME [--samples N] [--json]      # or: bha bench NAME [--samples N] [--json]

NAME: cc, twin, learner, trial, env (env needs the gym extra), batch, warp (the warp extra). Each module's
docstring says what it measures and how; the README and docs/RESULTS.md hold the measured numbers with
their dates.
"""

from __future__ import annotations

import importlib
import inspect
from typing import Any

# name -> "module:function"; resolved lazily so a benchmark's imports cost nothing to the others
BENCHES: dict[str, str] = {
    "cc": "benchmarks.cc:bench_cc",
    "twin": "benchmarks.twin:bench_twin",
    "learner": "benchmarks.learner:bench_learner",
    "trial": "benchmarks.trial:bench_trial",
    "env": "benchmarks.env:bench_env",
    "batch": "benchmarks.batch:bench_batch",
    "warp": "benchmarks.warp:bench_warp",
}


def run(name: str, samples: int | None = None) -> dict[str, Any]:
    """The result of benchmark ``name`` (ValueError naming a bad name or a sample count it takes none of)."""
    if name not in BENCHES:
        raise ValueError(f"NAME: choose one of {', '.join(sorted(BENCHES))}, got {name!r}")
    module, func = BENCHES[name].split(":")
    fn = getattr(importlib.import_module(module), func)
    kwargs: dict[str, Any] = {}
    if samples is not None:
        if "samples" not in inspect.signature(fn).parameters:
            raise ValueError(f"--samples: benchmark {name!r} takes no sample count")
        kwargs["samples"] = samples
    return fn(**kwargs)
