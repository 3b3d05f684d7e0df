"""The report of `bha validate NAME --out DIR`: the validation's key numbers beside the paper's.

A validation returns a JSON dict of its own shape (fig3, table1, settling, ... each measure something
else), so the key numbers are read from it by one rule rather than a table per validation: every
top-level number, yes/no and short list of numbers, and those of a dict one level down, in the order
the validation gives them; where the result also holds ``paper_KEY``, that is the paper's value of KEY.
Its text fields (protocol, criterion) are the page's note. Long lists (per-posture traces, Table I's
rows) stay in NAME_PLANT.json, which the report names.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from bha.experiments import plots as P

MAX_LIST = 6  # longer lists of numbers are raw data, not key numbers
MAX_ROWS = 30
_SKIP = {"plot", "inputs", "seed"}  # said elsewhere on the page (the figure, the provenance, the summary)
_UNITS = ("mm", "cm", "m", "s", "deg", "bar")  # a key's unit suffix (D_m, std_cm, max_s), shown as [unit]


def label(key: str) -> str:
    """A result key as a quantity: 'std_cm' -> 'std [cm]', 'per_posture_D_m' -> 'per posture D [m]'."""
    stem, _, unit = key.rpartition("_")
    return f"{stem.replace('_', ' ')} [{unit}]" if stem and unit in _UNITS else key.replace("_", " ")


def _number(v: Any) -> str | None:
    """``v`` as a key number's text, or None when it is not one (a long list, text, a nested dict)."""
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, list) and 0 < len(v) <= MAX_LIST and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
        return " / ".join(_number(x) or "" for x in v)
    return None


def key_numbers(result: dict[str, Any]) -> list[tuple[str, str, str]]:
    """(quantity, paper's value or '\u2014', value) of ``result`` by the module's rule."""
    rows = []
    for key, value in result.items():
        if key in _SKIP or key.startswith("paper_"):
            continue
        paper = _number(result.get(f"paper_{key}")) or "\u2014"
        if isinstance(value, dict):
            rows += [(f"{label(key)}: {k.replace('_', ' ')}", "\u2014", text) for k, v in value.items() if (text := _number(v)) is not None]
        elif (text := _number(value)) is not None:
            rows.append((label(key), paper, text))
    return rows[:MAX_ROWS]


def write_outputs(out: Path, config: dict[str, Any], result: dict[str, Any]) -> Path:
    """metrics.json (the result and its headline), report.md and report.html."""
    from bha.experiments.run_summary import finish, headline_record, row

    name, plant = config["validation"], config["plant"]
    column = P.PLANT_NAMES.get(plant, plant)
    rows = [row(q, column, v, paper=p) for q, p, v in key_numbers(result)]
    texts = [f"{k}: {v}" for k, v in result.items() if isinstance(v, str) and k not in _SKIP]
    quick = " Quick mode: sizes for tests, not the paper's protocol." if config.get("quick") else ""
    params = f", twin parameters from {config['twin_params']}" if config.get("twin_params") else ""
    summary = f"Validation {name} of the {column} (`bha validate {name} --plant {plant}`); seed {config['seed']}{params}.{quick}"
    head = headline_record(summary, column, rows, " ".join(texts))
    details = ["## Files", "", f"- `{name}_{plant}.json`: the whole result", ""]
    return finish(out, f"Validation {name}: {column}", head, result, details)
