"""Checkpoint files of resumable runs: one npz (arrays) + one json (everything else) per trial.

Layout in a run folder, for a trial stem such as ``trial_0_seed0``:

* ``<stem>_ckpt_t<T>.npz``  -- the arrays of the state at sample T (``bha.io.atomic_savez``);
* ``<stem>_checkpoint.json`` -- the JSON part, naming the npz it belongs to; written *after* the npz,
  so it is the commit point: a kill between the two writes leaves the previous, complete checkpoint.

Older npz files of the stem are deleted once the json names the new one. Nothing is pickled; npz
files are read with ``allow_pickle=False``.

Plant states (``CCState``, ``TwinState``: frozen dataclasses of arrays, floats and an rng-state dict)
are converted field by field with :func:`plant_state_tree` / :func:`plant_state_from_tree`.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from bha.io import atomic_savez, atomic_write_json
from bha.learning.state import flatten_state, unflatten_state

FORMAT = "bha-checkpoint-v1"


def checkpoint_json(folder: Path, stem: str) -> Path:
    return Path(folder) / f"{stem}_checkpoint.json"


def _npz_name(stem: str, t: int) -> str:
    return f"{stem}_ckpt_t{int(t):09d}.npz"


def save_checkpoint(folder: Path, stem: str, t: int, tree: dict[str, Any]) -> Path:
    """Write the state dict ``tree`` (arrays + JSON scalars) as the checkpoint of ``stem`` at sample t."""
    folder = Path(folder)
    meta, arrays = flatten_state(tree)
    name = _npz_name(stem, t)
    atomic_savez(folder / name, **arrays)
    path = atomic_write_json(checkpoint_json(folder, stem), {"format": FORMAT, "t": int(t), "npz": name, "state": meta})
    for old in folder.glob(f"{stem}_ckpt_t*.npz"):
        if old.name != name:
            old.unlink(missing_ok=True)
    return path


def load_checkpoint(folder: Path, stem: str) -> dict[str, Any] | None:
    """The state dict of the last checkpoint of ``stem``, or None when there is none.

    Raises ValueError when the files exist but are not a readable checkpoint.
    """
    path = checkpoint_json(folder, stem)
    if not path.exists():
        return None
    doc = read_json(path, "checkpoint")
    if not isinstance(doc, dict) or doc.get("format") != FORMAT or "npz" not in doc or "state" not in doc:
        raise ValueError(f"resume: {path} is not a {FORMAT} checkpoint")
    return unflatten_state(doc["state"], read_arrays(folder, doc["npz"], path))


RUN_FILE_MAX_BYTES = 1 << 36  # 64 GiB: a run folder's own files (a 10^9-sample trial's records are GiBs), still bounded


def read_json(path: Path, what: str) -> Any:
    """A JSON file of a run folder (a checkpoint, a result, a sweep's row): regular, bounded, never
    blocking (bha.io); ValueError "resume: ..." naming it."""
    from bha.io import read_input_json

    try:
        return read_input_json(path, RUN_FILE_MAX_BYTES)
    except ValueError as exc:
        raise ValueError(f"resume: cannot read {what} {exc}") from None


def read_arrays(folder: Path, name: Any, named_by: Path) -> dict[str, np.ndarray]:
    """The arrays of the npz ``name`` that ``named_by`` names: a plain file name in ``folder`` (never a path
    elsewhere), a regular file (a FIFO never blocks), its headers checked, never a pickle (bha.io)."""
    from bha.io import load_input_npz

    if not isinstance(name, str) or Path(name).name != name or name in (".", "..") or not name.endswith(".npz"):
        raise ValueError(f"resume: {named_by} names {name!r}, not an npz file beside it")
    try:
        return load_input_npz(Path(folder) / name, RUN_FILE_MAX_BYTES)
    except ValueError as exc:
        raise ValueError(f"resume: cannot read the arrays of {named_by}: {exc}") from None


def remove_checkpoint(folder: Path, stem: str) -> None:
    """Delete the checkpoint files of ``stem`` (json first, so no json ever names a missing npz)."""
    checkpoint_json(folder, stem).unlink(missing_ok=True)
    for old in Path(folder).glob(f"{stem}_ckpt_t*.npz"):
        old.unlink(missing_ok=True)


def supports_state(plant: Any) -> bool:
    """Whether a plant offers ``get_state()`` / ``set_state()`` (needed for checkpoints)."""
    return callable(getattr(plant, "get_state", None)) and callable(getattr(plant, "set_state", None))


def plant_state_tree(state: Any) -> dict[str, Any]:
    """A plant state dataclass (CCState, TwinState) as a state dict {"type", "fields"}."""
    if not (dataclasses.is_dataclass(state) and not isinstance(state, type)):
        raise ValueError(f"state: a plant state must be a dataclass, got {type(state).__name__}")
    fields: dict[str, Any] = {}
    for f in dataclasses.fields(state):
        v = getattr(state, f.name)
        fields[f.name] = np.array(v, copy=True) if isinstance(v, np.ndarray) else v
    return {"type": type(state).__name__, "fields": fields}


def plant_state_from_tree(plant: Any, tree: dict[str, Any]) -> Any:
    """Rebuild the plant's state dataclass from :func:`plant_state_tree` output (type checked)."""
    cls = type(plant.get_state())
    if not isinstance(tree, dict) or tree.get("type") != cls.__name__:
        got = tree.get("type") if isinstance(tree, dict) else type(tree).__name__
        raise ValueError(f"resume: checkpoint holds a {got!r} plant state, this plant uses {cls.__name__!r}")
    names = {f.name for f in dataclasses.fields(cls)}
    fields = tree.get("fields", {})
    if set(fields) != names:
        raise ValueError(f"resume: plant state fields {sorted(fields)} differ from {cls.__name__}'s {sorted(names)}")
    return cls(**fields)
