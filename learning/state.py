"""Explicit state capture for resumable runs: nested state dicts <-> (JSON tree, named arrays).

A *state dict* is a nested ``dict``/``list`` whose leaves are numpy arrays or JSON scalars (``int`` --
arbitrary size, as in numpy's ``bit_generator.state`` -- ``float``, ``str``, ``bool``, ``None``).
:func:`flatten_state` splits one into a JSON-able tree, where every array is replaced by a reference
``{"__ndarray__": key}``, and a flat ``{key: array}`` mapping for an ``.npz`` file; :func:`unflatten_state`
joins them again. No pickle is involved anywhere: arrays go to npz (load with ``allow_pickle=False``),
everything else to JSON (Python's JSON writes floats with ``repr``, so they round-trip exactly).
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
from numpy.typing import NDArray

_REF = "__ndarray__"


def rng_state(rng: np.random.Generator) -> dict[str, Any]:
    """A deep copy of the generator's ``bit_generator.state`` (plain dicts and ints, JSON-able)."""
    return copy.deepcopy(rng.bit_generator.state)


def set_rng_state(rng: np.random.Generator, state: dict[str, Any]) -> None:
    """Restore a state captured with :func:`rng_state` (same bit generator type)."""
    name = type(rng.bit_generator).__name__
    if not isinstance(state, dict) or state.get("bit_generator") != name:
        got = state.get("bit_generator") if isinstance(state, dict) else type(state).__name__
        raise ValueError(f"state: need a {name} bit-generator state, got {got!r}")
    rng.bit_generator.state = copy.deepcopy(state)


def optional_array(v: NDArray[np.float64] | None) -> NDArray[np.float64] | None:
    """A float copy of ``v`` or None (for optional vectors in state dicts)."""
    return None if v is None else np.array(v, dtype=np.float64, copy=True)


def flatten_state(tree: Any, prefix: str = "") -> tuple[Any, dict[str, NDArray[Any]]]:
    """Split a state dict into (JSON-able tree with array references, {key: array}).

    Keys are the '/'-joined paths of the arrays in the tree. Raises ValueError on a leaf that is
    neither an array nor a JSON scalar.
    """
    arrays: dict[str, NDArray[Any]] = {}

    def walk(node: Any, path: str) -> Any:
        if isinstance(node, np.ndarray):
            key = path or "root"
            arrays[key] = node
            return {_REF: key}
        if isinstance(node, dict):
            out = {}
            for k, v in node.items():
                if not isinstance(k, str) or "/" in k:
                    raise ValueError(f"state: key {k!r} at {path or '/'} must be a str without '/'")
                if k == _REF:
                    raise ValueError(f"state: key {_REF!r} is reserved")
                out[k] = walk(v, f"{path}/{k}" if path else k)
            return out
        if isinstance(node, (list, tuple)):
            return [walk(v, f"{path}/{i}" if path else str(i)) for i, v in enumerate(node)]
        if isinstance(node, np.generic):
            return node.item()
        if node is None or isinstance(node, (bool, int, str)):
            return node
        if isinstance(node, float):
            return node
        raise ValueError(f"state: leaf at {path or '/'} of type {type(node).__name__} is not an array or a JSON scalar")

    meta = walk(tree, prefix)
    return meta, arrays


def unflatten_state(meta: Any, arrays: dict[str, NDArray[Any]]) -> Any:
    """Inverse of :func:`flatten_state`; raises ValueError when a referenced array is missing."""

    def walk(node: Any) -> Any:
        if isinstance(node, dict):
            if set(node) == {_REF}:
                key = node[_REF]
                if key not in arrays:
                    raise ValueError(f"state: array {key!r} is missing from the checkpoint")
                return np.array(arrays[key], copy=True)
            return {k: walk(v) for k, v in node.items()}
        if isinstance(node, list):
            return [walk(v) for v in node]
        return node

    return walk(meta)


def require(state: Any, keys: tuple[str, ...], what: str) -> dict[str, Any]:
    """Check that ``state`` is a dict with ``keys``; returns it (ValueError naming the missing key)."""
    if not isinstance(state, dict):
        raise ValueError(f"state: {what} state must be a dict, got {type(state).__name__}")
    for k in keys:
        if k not in state:
            raise ValueError(f"state: {what} state lacks {k!r}")
    return state


def as_float_array(v: Any, name: str, shape: tuple[int, ...] | None = None) -> NDArray[np.float64]:
    """``v`` as a float64 array copy, optionally checking its shape (ValueError naming ``name``)."""
    arr = np.array(v, dtype=np.float64, copy=True)
    if shape is not None and arr.shape != shape:
        raise ValueError(f"state: {name} expected shape {shape}, got {arr.shape}")
    return arr

