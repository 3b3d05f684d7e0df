"""Parameters with their unit, source and, where assumed, a plausible range: one machine-readable table.

Every field of the twin's parameter dataclasses is declared with :func:`param`, which stores the unit,
the source tag, the reason and, for an assumption, the range a reviewer would accept, in the field's
metadata. From it come the parameter table of models/README.md (``python -m bha.twin.param_table``) and
the uncertain parameters of the global sensitivity analysis (``bha validate uncertainty``), so the
labels, the ranges and the code cannot drift apart.

Source tags:
  [paper]  Rolf & Steil, "Efficient exploratory learning of inverse kinematics on a bionic elephant trunk",
           section given.
  [cc]     CoR-Lab's constant-curvature BHA model (Rolf & Steil, IROS 2012): its constants (geometry.py).
  [festo]  the manufacturer's description of the BHA (three polyamide bellows per segment tapering by 3 deg,
           each covering about a third of the circumference; Bowden-cable potentiometers outside the
           actuators; a wrist of three bellows round a ball joint tilting up to 30 deg; the FinGripper).
  [mahl]   Mahl, Hildebrandt & Sawodny, IEEE T-RO 30(4), 2014: variable curvature from the conical taper.
  [iso]    ISO 6358 / ISO 8778 and Richer & Hurmuzlu, J. Dyn. Sys. Meas. Control 122, 2000 (pneumatics).
  [pa12]   polyamide 12 for laser sintering (EOS PA 2200 datasheet values as cited by third parties:
           density 0.93 g/cm^3) and the creep of polyamide 12 (ISO 899-1 creep-modulus curves).
  [const]  a physical constant.
  [calib]  fitted by ``python -m bha.twin.calibrate`` against Table I "before" (models/twin_params.json, with its report).
  [derived] computed from other parameters; the formula is given.
  [assume] engineering assumption; the reason and a plausible range are given.
  [model]  a numerical or modelling choice (discretisation, solver), measured in models/README.md.
"""

from __future__ import annotations

import dataclasses
from dataclasses import field
from typing import Any, Iterator

SOURCES = ("paper", "cc", "festo", "mahl", "iso", "pa12", "const", "calib", "derived", "assume", "model")


def param(default: Any, unit: str, source: str, why: str, lo: float | None = None, hi: float | None = None,
          log: bool = False) -> Any:
    """A dataclass field with its unit, source tag, reason and (for ``assume``) its plausible range."""
    if source not in SOURCES:
        raise ValueError(f"source: unknown tag {source!r}; choose from {', '.join(SOURCES)}")
    if source == "assume" and (lo is None or hi is None):
        raise ValueError(f"an assumed parameter needs a plausible range ({why})")
    meta = {"unit": unit, "source": source, "why": why, "lo": lo, "hi": hi, "log": log}
    if isinstance(default, (list, dict, set)):
        raise TypeError("param: immutable defaults only")
    return field(default=default, metadata=meta)


def rows(obj: Any, prefix: str = "") -> Iterator[tuple[str, Any, dict[str, Any]]]:
    """(dotted path, value, metadata) of every declared parameter of ``obj``, nested dataclasses expanded."""
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        path = f"{prefix}{f.name}"
        if f.metadata.get("unit") is not None:
            yield path, value, dict(f.metadata)
        elif dataclasses.is_dataclass(value):
            yield from rows(value, path + ".")
        elif isinstance(value, tuple) and value and all(dataclasses.is_dataclass(v) for v in value):
            for i, v in enumerate(value):
                yield from rows(v, f"{path}[{i}].")
