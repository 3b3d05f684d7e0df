"""Sample weights of goal babbling, eqs. (5)-(7) of Sec. III-B.

    w_dir = 1/2 (1 + cos angle(psi*_t - psi*_{t-1}, psi_t - psi_{t-1}))      (5)
    w_eff = ||psi_t - psi_{t-1}|| / ||q_t - q_{t-1}||                         (6)
    w     = w_dir * w_eff                                                     (7)

Go-home samples (eq. 8) have no target, so they are weighted by w_eff alone (Sec. III-B).

Degenerate cases (no NaN, ever):
* no posture movement (||q_t - q_{t-1}|| <= eps): nothing was learned about the effect of a
  movement, w_eff = 0;
* no intended or no observed effector movement: the angle is undefined; cos is taken as 0, so
  w_dir = 1/2 (then w_eff is 0 anyway when the effector did not move).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

EPS = 1e-12  # [m] / [psi units]: movements at or below this count as no movement


def direction_weight(intended: NDArray[np.float64], observed: NDArray[np.float64]) -> float:
    """w_dir of eq. (5) for the intended (psi*_t - psi*_{t-1}) and observed (psi_t - psi_{t-1}) steps."""
    ni = math.sqrt(float(intended @ intended))
    no = math.sqrt(float(observed @ observed))
    if ni <= EPS or no <= EPS:
        return 0.5
    c = float(intended @ observed) / (ni * no)
    return 0.5 * (1.0 + max(-1.0, min(1.0, c)))


def efficiency_weight(d_psi: NDArray[np.float64], d_q: NDArray[np.float64]) -> float:
    """w_eff of eq. (6) for the observed steps d_psi = psi_t - psi_{t-1} and d_q = q_t - q_{t-1}."""
    nq = math.sqrt(float(d_q @ d_q))
    if nq <= EPS:
        return 0.0
    return math.sqrt(float(d_psi @ d_psi)) / nq


def sample_weight(
    psi_star: NDArray[np.float64] | None,
    psi_star_prev: NDArray[np.float64] | None,
    psi: NDArray[np.float64],
    psi_prev: NDArray[np.float64],
    q: NDArray[np.float64],
    q_prev: NDArray[np.float64],
) -> float:
    """w_t of eq. (7); w_eff alone (eq. 6) when either target is None (go-home, restart).

    Args:
        psi_star, psi_star_prev: (n,) targets of this and the previous sample, or None.
        psi, psi_prev: (n,) observed psi_t, psi_{t-1}. q, q_prev: (m,) measured q_t, q_{t-1}.
    """
    d_psi = psi - psi_prev
    w = efficiency_weight(d_psi, q - q_prev)
    if w == 0.0 or psi_star is None or psi_star_prev is None:
        return w
    return direction_weight(psi_star - psi_star_prev, d_psi) * w
