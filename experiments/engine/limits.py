"""The limits every run checks before any work (docs/USAGE.md, "Hostile input").

Each bound is far beyond any experiment of the paper, and small enough that the run's own bookkeeping
(a set of evaluation points, a list of tasks, a feedback loop) can never exhaust memory or run for
ever before the first sample. Input files: bha.io.INPUT_MAX_BYTES (1 GiB).
"""

from __future__ import annotations

import math
from numbers import Integral, Real
from typing import Any

COUNT_MAX = 10**9  # samples, intervals, held-out points, survey postures (the paper: T = 90 000)
RUNS_MAX = 10**5  # trials of one run; points of a sweep grid x seeds (the paper: 3 trials)
EVALUATIONS_MAX = 10**5  # evaluations of one trial (the paper: 11)
HOLD_MAX_S = 3600.0  # [s] a hold, a feedback loop, a feedforward phase (the paper: 20 s, 15 s, 5 s)
RATE_HZ = (1e-3, 1e3)  # [Hz] the learner's sample rate (the paper: 5 Hz)


def power_text(n: int) -> str:
    """``10^9`` for a power of ten from 10^4 on, else the number."""
    k = round(math.log10(n)) if n > 0 else 0
    return f"10^{k}" if k >= 4 and 10**k == n else str(n)


def check_int(name: str, value: Any, lo: int, hi: int) -> int:
    """``value`` as an int in lo..hi (an integral float counts); ValueError naming ``name`` otherwise."""
    ok = not isinstance(value, bool) and (isinstance(value, Integral) or (isinstance(value, Real) and math.isfinite(value)
                                                                         and float(value).is_integer()))
    if not ok or not lo <= int(value) <= hi:
        raise ValueError(f"{name}: need an integer in {lo}..{power_text(hi)}, got {value!r}")
    return int(value)


def check_real(name: str, value: Any, lo: float, hi: float, lo_open: bool = False, unit: str = "") -> float:
    """``value`` as a finite float in [lo, hi] (``lo_open``: (lo, hi]); ValueError naming ``name`` otherwise."""
    ok = not isinstance(value, bool) and isinstance(value, Real) and math.isfinite(value)
    if not ok or not (value > lo if lo_open else value >= lo) or value > hi:
        interval = f"{'(' if lo_open else '['}{lo:g}, {hi:g}]{' ' + unit if unit else ''}"
        raise ValueError(f"{name}: need a finite number in {interval}, got {value!r}")
    return float(value)
