"""Parameter files: the twin's fitted parameters as data, with what they were fitted to.

A parameter file (JSON, format ``bha-twin-params-v1``) holds values for dotted parameter paths of
:class:`bha.twin.twin_params.TwinParams` (``segments[2].wall_stiffness``, ``pneumatics.conductance``,
``wrist.bellow_radius``, ...) and a record of its fit: the target (Table I "before", or logs with their
SHA-256), the package version, the residuals. The shipped parameters are such a file,
``models/twin_params.json``, written by ``bha calibrate --table1``; ``make_plant("twin", params=PATH)``,
``--twin-params PATH`` and ``BHAReach-v0(twin_params=PATH)`` load others.

This module only reads and checks the document; ``bha.twin.twin_params.apply_values`` and
``load_params`` turn its values into TwinParams: segment 3's values and the global ones first, then
segments 1 and 2 derived from segment 3 (twin_params.derived_segment), then any value the file gives for
segments 1 or 2 themselves.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

FORMAT = "bha-twin-params-v1"
MAX_BYTES = 16 << 20


def _number(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ValueError(f"{where}: need a finite number, got {v!r}")
    return float(v)


def read(path: str | Path) -> dict[str, Any]:
    """The document of a parameter file (ValueError naming the file and what is wrong)."""
    from bha.io import read_input_json

    p = Path(path)
    try:  # never blocking (a FIFO), bounded, nesting and encoding named
        doc = read_input_json(p, MAX_BYTES)
    except ValueError as exc:
        if not p.exists():
            raise ValueError(f"parameter file not found: {p}") from None
        raise ValueError(f"parameter file {p}: cannot read it as JSON ({str(exc).removeprefix(f'{p}: ')})") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise ValueError(f"parameter file {p}: not a {FORMAT} file")
    values = doc.get("parameters")
    if not isinstance(values, dict) or not values:
        raise ValueError(f"parameter file {p}: 'parameters' must be a non-empty object of path: value")
    for name, v in values.items():
        if isinstance(v, list):
            if not v:
                raise ValueError(f"parameter file {p}: {name}: empty list")
            for x in v:
                _number(x, f"parameter file {p}: {name}")
        else:
            _number(v, f"parameter file {p}: {name}")
    return doc


def packaged_path() -> Path:
    from bha import models

    return models.path("twin_params.json")
