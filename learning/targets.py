"""The target set X* and the standard held-out sets as data (Sec. II-D, Fig. 4).

A targets file (JSON, written by ``bha targets build``; the packaged one is ``models/targets.json``)
holds the K = 120 targets of Fig. 4's geometry with the grid spec they came from, two held-out sets
and how everything was measured:

* ``targets`` (120, 3) [m]: 3 spherical layers x 4 rings x 10 azimuths (bha.learning.workspace.target_grid);
* ``inside`` (N, 3) [m]: points uniform in the volume enclosed by the grid, each reachable;
* ``outside`` (M, 3) [m]: reachable points up to 5 cm outside that volume;
* ``grid``: the GridSpec; ``survey`` and ``reach``: how reachability was established (free-form JSON).

Loading validates shape and finiteness and raises ValueError naming the file, never a silent number.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bha.learning.workspace import N_AZIMUTHS, N_LAYERS, N_RINGS, GridSpec, grid_layer, spherical, target_grid

FORMAT = "bha-targets-v1"
K = N_LAYERS * N_RINGS * N_AZIMUTHS  # 120 targets, Fig. 4


@dataclass(frozen=True)
class TargetSet:
    """X* (K, 3) with its grid spec and the held-out sets inside (N, 3) and outside (M, 3) [m]."""

    grid: GridSpec
    targets: NDArray[np.float64]
    inside: NDArray[np.float64]
    outside: NDArray[np.float64]
    source: str = ""  # the file it was read from
    meta: dict[str, Any] = field(default_factory=dict)  # survey / reach / command, as stored

    @property
    def layer(self) -> NDArray[np.int64]:
        """(K,) layer index of each target (1 = central, Fig. 5b)."""
        return grid_layer(self.grid)

    def to_json(self) -> dict[str, Any]:
        return {
            "format": FORMAT,
            "grid": self.grid.to_dict(),
            "targets": np.round(self.targets, 9).tolist(),
            "inside": np.round(self.inside, 9).tolist(),
            "outside": np.round(self.outside, 9).tolist(),
            **self.meta,
        }


def _is_number(v: Any) -> bool:
    """A JSON number: int or float, not a bool (true is no coordinate) and not a string ("0.1" is none either)."""
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _numbers(rows: Any, width: int | None) -> str | None:
    """None when ``rows`` is a JSON list of numbers (``width`` None) or of ``width``-lists of numbers; else what is wrong."""
    if not isinstance(rows, list):
        return f"need a list, got {type(rows).__name__}"
    for i, row in enumerate(rows):
        if width is None:
            if not _is_number(row):
                return f"entry {i} is {row!r}, not a number"
        elif not isinstance(row, list) or len(row) != width:
            return f"row {i} is not a list of {width} numbers"
        elif not all(_is_number(v) for v in row):
            return f"row {i} holds {next(v for v in row if not _is_number(v))!r}, not a number"
    return None


def _points(doc: dict[str, Any], key: str, path: str, n: int | None = None) -> NDArray[np.float64]:
    if key not in doc:
        raise ValueError(f"targets file {path}: missing {key!r}")
    wrong = _numbers(doc[key], 3)
    if wrong:
        raise ValueError(f"targets file {path}: {key!r} must have shape (N, 3) of JSON numbers [m]: {wrong}")
    try:
        arr = np.asarray(doc[key], dtype=np.float64).reshape(-1, 3)
    except (TypeError, ValueError, OverflowError) as exc:  # an integer beyond float range
        raise ValueError(f"targets file {path}: {key!r} is not a numeric array ({exc})") from None
    if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] < 1 or (n is not None and arr.shape[0] != n):
        want = f"({n}, 3)" if n is not None else "(N >= 1, 3)"
        raise ValueError(f"targets file {path}: {key!r} must have shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"targets file {path}: {key!r} contains NaN or inf")
    with np.errstate(over="ignore"):
        norm = np.linalg.norm(arr, axis=1)
    if not np.all(np.isfinite(norm)):  # e.g. 1e308: finite coordinates whose distance overflows (psi would be NaN)
        raise ValueError(f"targets file {path}: {key!r} row {int(np.flatnonzero(~np.isfinite(norm))[0])} is too far from the "
                         "origin to be a distance")
    if np.any(norm <= 0):
        raise ValueError(f"targets file {path}: {key!r} contains the origin (psi is undefined there)")
    return arr


def grid_from_json(doc: Any, where: str) -> GridSpec:
    """A GridSpec from its JSON form (``radii``, ``polar``: lists of numbers; ``azimuth0``: a number),
    ValueError starting with ``where`` otherwise."""
    if not isinstance(doc, dict):
        raise ValueError(f"{where}: need an object with radii and polar, got {type(doc).__name__}")
    for key in ("radii", "polar"):
        if key not in doc:
            raise ValueError(f"{where}: missing {key!r}")
        wrong = _numbers(doc[key], None)
        if wrong:
            raise ValueError(f"{where}: {key!r}: {wrong}")
    if "azimuth0" in doc and not _is_number(doc["azimuth0"]):
        raise ValueError(f"{where}: 'azimuth0' is {doc['azimuth0']!r}, not a number")
    try:
        return GridSpec.from_dict(doc)
    except (TypeError, ValueError, OverflowError) as exc:
        raise ValueError(f"{where}: {exc}") from None


def load_targets(path: str | Path | None = None) -> TargetSet:
    """Read and validate a targets file (see the module docstring); default: the packaged
    models/targets.json (bha.models)."""
    if path is None:
        from bha import models  # data only: no twin, no mujoco

        path = models.path("targets.json")
    from bha.io import read_input_json

    p = Path(path)
    if not p.exists():
        raise ValueError(f"targets file not found: {p}")
    try:
        doc = read_input_json(p)  # regular, at most 1 GiB, never blocking; nesting, memory and encoding named
    except ValueError as exc:
        raise ValueError(f"targets file {p}: cannot read it as JSON ({str(exc).removeprefix(f'{p}: ')})") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise ValueError(f"targets file {p}: not a {FORMAT} file (format {doc.get('format') if isinstance(doc, dict) else None!r})")
    grid = grid_from_json(doc.get("grid"), f"targets file {p}: 'grid'")
    targets = _points(doc, "targets", str(p), K)
    if not np.allclose(targets, target_grid(grid), atol=1e-6):
        raise ValueError(f"targets file {p}: 'targets' are not the Fig. 4 grid of its 'grid' spec")
    meta = {k: v for k, v in doc.items() if k not in ("format", "grid", "targets", "inside", "outside")}
    return TargetSet(grid, targets, _points(doc, "inside", str(p)), _points(doc, "outside", str(p)), str(p), meta)


def in_volume(x: NDArray[np.float64], grid: GridSpec) -> NDArray[np.bool_]:
    """(N,) whether points x (N, 3) [m] lie in the volume the grid encloses (r_1 <= r <= r_3, polar <= theta_4)."""
    s = spherical(x)
    return (s[:, 0] >= grid.r_min) & (s[:, 0] <= grid.r_max) & (s[:, 1] <= grid.theta_max)


def distance_outside(x: NDArray[np.float64], grid: GridSpec) -> NDArray[np.float64]:
    """(N,) distance [m] from x (N, 3) to the grid's volume (0 inside), measured to the point at the
    same azimuth with radius and polar angle clamped into the volume: an upper bound on the exact
    distance, larger by a factor 1 / cos((theta - theta_4) / 2) at most (< 1 % within 0.28 rad)."""
    from bha.learning.workspace import from_spherical

    s = spherical(x)
    near = from_spherical(np.clip(s[:, 0], grid.r_min, grid.r_max), np.minimum(s[:, 1], grid.theta_max), s[:, 2])
    return np.linalg.norm(x - near, axis=1)
