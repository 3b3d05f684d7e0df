"""Input validation shared by the robot-side code.

Every public function that takes lengths or pressures calls one of these, so that bad input fails
early with a message naming the argument, instead of deep inside numpy or mujoco.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def as_array(value: ArrayLike, name: str, last_dim: int | None = None) -> NDArray[np.float64]:
    """Convert ``value`` to a float64 array, checking the last dimension and finiteness.

    Raises:
        ValueError: naming ``name`` when the shape is wrong or an entry is NaN/inf.
    """
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: cannot be converted to a float array ({exc})") from None
    if last_dim is not None and (arr.ndim == 0 or arr.shape[-1] != last_dim):
        raise ValueError(f"{name}: expected shape (..., {last_dim}), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise ValueError(f"{name}: contains NaN or inf (first at index {tuple(int(i) for i in bad)})")
    return arr


def as_lengths(q: ArrayLike, name: str = "q", n: int = 9) -> NDArray[np.float64]:
    """Validate bellow lengths: shape (..., n), finite and strictly positive [m]."""
    arr = as_array(q, name, n)
    if np.any(arr <= 0.0):
        raise ValueError(f"{name}: lengths must be > 0 m (min is {arr.min():.6g} m)")
    return arr
