"""Robot logs: the recordings a BHA owner calibrates the twin from (format ``bha-twin-log-v1``).

A log is an npz archive of plain numeric arrays (never a pickle), one row per sample, ``N`` rows:

=====================  ========  ==========  ======================================================
field                  shape     unit        meaning
=====================  ========  ==========  ======================================================
``format``             ()        text        ``bha-twin-log-v1``
``sample_period``      ()        s           time between rows (0 < dt <= 1 s); ``t`` steps by it
``t``                  (N,)      s           time of each row, strictly increasing, steps of dt +- 1 %
``pressure_setpoint``  (N, 9)    bar gauge   valve command sent at ``t[i]`` and held until ``t[i+1]``
``lengths``            (N, 9)    m           differenced potentiometer lengths read at ``t[i]``
``palm``               (N, 3)    m           tracked palm at ``t[i]``; a row of NaN where tracking dropped
``chamber_pressure``   (N, 9)    bar gauge   optional: measured chamber pressures at ``t[i]``
``length_setpoint``    (N, 9)    m           optional: the robot's own length controller's command
=====================  ========  ==========  ======================================================

Bellows are ordered segment-major (segment 1's three, then 2's, then 3's), as everywhere in bha. Row 0
is the trunk vented and at rest for long (the twin starts a replay from its ``relaxed`` state), so a log
starts with the valves closed after the robot stood unpressurised. The last row's set-point is never
used (nothing follows it).

:func:`read_log` checks every field before anything is simulated and names the file and the field of
the first problem: a missing or unknown field, a wrong shape or type, a non-finite value (only the palm
may be NaN, whole rows of it, not every row), a non-monotonic or irregular ``t``, and units out of range
(lengths in mm, pressures in Pa or kPa are caught by their magnitude).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from bha.io import atomic_savez, load_input_npz, read_input_bytes

FORMAT = "bha-twin-log-v1"
MAX_BYTES = 1 << 30
REQUIRED = ("format", "sample_period", "t", "pressure_setpoint", "lengths", "palm")
OPTIONAL = ("chamber_pressure", "length_setpoint")
# Plausible ranges per unit: a BHA chamber holds <= 1.2 bar ([paper] II-C), so 2 bar leaves room for
# another trunk while Pa (1e4..1e5) and kPa (10..120) stay outside; lengths 5-50 cm exclude mm (150-300).
PRESSURE_RANGE = (-0.1, 2.0)  # [bar gauge]
LENGTH_RANGE = (0.05, 0.5)  # [m]
PALM_MAX = 3.0  # [m] from the base: the trunk reaches ~1.1 m ([festo]); mm would be hundreds
_WIDTH = {"pressure_setpoint": 9, "lengths": 9, "palm": 3, "chamber_pressure": 9, "length_setpoint": 9}
_UNITS = {"pressure_setpoint": ("bar", PRESSURE_RANGE), "chamber_pressure": ("bar", PRESSURE_RANGE),
          "lengths": ("m", LENGTH_RANGE), "length_setpoint": ("m", LENGTH_RANGE)}


@dataclass(frozen=True)
class TwinLog:
    """A checked log (arrays as in the module docstring) with where it came from."""

    t: NDArray[np.float64]
    sample_period: float
    pressure_setpoint: NDArray[np.float64]
    lengths: NDArray[np.float64]
    palm: NDArray[np.float64]
    chamber_pressure: NDArray[np.float64] | None = None
    length_setpoint: NDArray[np.float64] | None = None
    source: str = ""
    sha256: str = ""

    @property
    def samples(self) -> int:
        return int(self.t.size)

    def arrays(self) -> dict[str, np.ndarray]:
        """The npz members of this log."""
        out: dict[str, np.ndarray] = {"format": np.array(FORMAT), "sample_period": np.array(float(self.sample_period))}
        for name in ("t", "pressure_setpoint", "lengths", "palm", *OPTIONAL):
            value = getattr(self, name)
            if value is not None:
                out[name] = np.asarray(value, dtype=np.float64)
        return out


def _numeric(a: np.ndarray, where: str) -> NDArray[np.float64]:
    if a.dtype.kind not in "fiu":  # bool, complex, text, structured: not a measurement
        raise ValueError(f"{where}: need real numbers, got dtype {a.dtype}")
    return np.asarray(a, dtype=np.float64)


def _check_range(x: NDArray[np.float64], where: str, unit: str, lo: float, hi: float) -> None:
    bad = np.isfinite(x) & ((x < lo) | (x > hi))
    if bad.any():
        i = tuple(int(k) for k in np.argwhere(bad)[0])
        raise ValueError(f"{where}: value {x[i]:g} at {list(i)} is outside {lo:g}..{hi:g} {unit} (wrong unit?)")


def check_arrays(arrays: dict[str, np.ndarray], where: str) -> TwinLog:
    """A TwinLog of the npz members ``arrays``; ValueError ``WHERE: FIELD: what is wrong`` otherwise."""
    missing = [k for k in REQUIRED if k not in arrays]
    if missing:
        raise ValueError(f"{where}: missing field(s) {', '.join(missing)} (a {FORMAT} log needs {', '.join(REQUIRED)})")
    unknown = sorted(set(arrays) - set(REQUIRED) - set(OPTIONAL))
    if unknown:
        raise ValueError(f"{where}: unknown field(s) {', '.join(unknown)} (optional fields: {', '.join(OPTIONAL)})")
    fmt = arrays["format"]
    if fmt.shape != () or fmt.dtype.kind != "U" or str(fmt) != FORMAT:
        raise ValueError(f"{where}: format: need the text {FORMAT!r}, got {fmt.tolist()!r:.60}")
    dt_arr = _numeric(arrays["sample_period"], f"{where}: sample_period")
    if dt_arr.shape != () or not (np.isfinite(dt_arr) and 0.0 < float(dt_arr) <= 1.0):
        raise ValueError(f"{where}: sample_period: need one number in (0, 1] s, got {dt_arr.tolist()!r:.60}")
    dt = float(dt_arr)
    t = _numeric(arrays["t"], f"{where}: t")
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"{where}: t: need shape (N,) with N >= 2, got {t.shape}")
    if not np.all(np.isfinite(t)):
        raise ValueError(f"{where}: t: holds NaN or inf at row {int(np.argmin(np.isfinite(t)))}")
    steps = np.diff(t)
    if np.any(steps <= 0):
        raise ValueError(f"{where}: t: not strictly increasing at row {int(np.argmax(steps <= 0)) + 1}")
    off = np.abs(steps - dt) > 0.01 * dt  # the replay holds each command for exactly one sample period
    if off.any():
        i = int(np.argmax(off))
        raise ValueError(f"{where}: t: step {steps[i]:g} s at row {i + 1} differs from sample_period {dt:g} s by more than 1 % "
                         "(resample the log to a fixed period)")
    n = t.size
    out: dict[str, NDArray[np.float64]] = {}
    for name in (*REQUIRED[3:], *OPTIONAL):
        if name not in arrays:
            continue
        w = f"{where}: {name}"
        x = _numeric(arrays[name], w)
        if x.shape != (n, _WIDTH[name]):
            raise ValueError(f"{w}: need shape ({n}, {_WIDTH[name]}) (N = len(t)), got {x.shape}")
        finite = np.isfinite(x)
        if name == "palm":
            if np.isinf(x).any():
                raise ValueError(f"{w}: holds inf at row {int(np.argwhere(np.isinf(x))[0, 0])} (dropouts are NaN)")
            rows = finite.all(axis=1)
            partial = ~rows & finite.any(axis=1)
            if partial.any():
                raise ValueError(f"{w}: row {int(np.argmax(partial))} is partly NaN (a dropout is a whole row of NaN)")
            if not rows.any():
                raise ValueError(f"{w}: every row is NaN (the tracking never saw the palm)")
            norm = np.linalg.norm(np.where(finite, x, 0.0), axis=1)
            if norm.max() > PALM_MAX:
                raise ValueError(f"{w}: row {int(np.argmax(norm))} lies {norm.max():g} m from the base, more than {PALM_MAX:g} m "
                                 "(need metres, not mm)")
        else:
            if not finite.all():
                raise ValueError(f"{w}: holds NaN or inf at row {int(np.argwhere(~finite)[0, 0])} (only the palm may drop out)")
            unit, (lo, hi) = _UNITS[name]
            _check_range(x, w, unit, lo, hi)
        out[name] = x
    return TwinLog(t=t, sample_period=dt, **out)


def read_log(path: str | Path) -> TwinLog:
    """The checked log of the npz file ``path`` (bha.io: regular, bounded, no pickle); ValueError naming
    the file (and the field) otherwise."""
    p = Path(path)
    arrays = load_input_npz(p, MAX_BYTES)
    log = check_arrays(arrays, str(p))
    digest = hashlib.sha256(read_input_bytes(p, MAX_BYTES)).hexdigest()
    return TwinLog(**{**log.__dict__, "source": str(p), "sha256": digest})


def write_log(path: str | Path, log: TwinLog) -> Path:
    """Write ``log`` atomically (bha.io.atomic_savez), after the same checks :func:`read_log` makes."""
    arrays = log.arrays()
    check_arrays(arrays, str(path))
    return atomic_savez(path, **arrays)
