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


def _direction(intended: list[float], observed: list[float], ni: float, no: float) -> float:
    """w_dir from the two steps as float lists and their norms (eq. 5)."""
    if ni <= EPS or no <= EPS:
        return 0.5
    c = (intended[0] * observed[0] + intended[1] * observed[1] + intended[2] * observed[2]) / (ni * no)
    return 0.5 * (1.0 + max(-1.0, min(1.0, c)))


def direction_weight(intended: NDArray[np.float64], observed: NDArray[np.float64]) -> float:
    """w_dir of eq. (5) for the intended (psi*_t - psi*_{t-1}) and observed (psi_t - psi_{t-1}) steps (n = 3)."""
    i, o = np.asarray(intended, dtype=np.float64).tolist(), np.asarray(observed, dtype=np.float64).tolist()
    return _direction(i, o, math.hypot(*i), math.hypot(*o))


def efficiency_weight(d_psi: NDArray[np.float64], d_q: NDArray[np.float64]) -> float:
    """w_eff of eq. (6) for the observed steps d_psi = psi_t - psi_{t-1} and d_q = q_t - q_{t-1}."""
    nq = math.hypot(*np.asarray(d_q, dtype=np.float64).tolist())
    if nq <= EPS:
        return 0.0
    return math.hypot(*np.asarray(d_psi, dtype=np.float64).tolist()) / nq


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
        psi_star, psi_star_prev: (3,) targets of this and the previous sample, or None.
        psi, psi_prev: (3,) observed psi_t, psi_{t-1}. q, q_prev: (m,) measured q_t, q_{t-1}.

    In plain floats (math.dist, math.hypot): called once per sample, where numpy's per-call overhead
    on 3- and 9-vectors would cost several times the arithmetic.
    """
    nq = math.dist(q.tolist(), q_prev.tolist())
    if nq <= EPS:
        return 0.0
    p, r = psi.tolist(), psi_prev.tolist()
    no = math.dist(p, r)
    w = no / nq
    if w == 0.0 or psi_star is None or psi_star_prev is None:
        return w
    a, b = psi_star.tolist(), psi_star_prev.tolist()
    intended = [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
    return _direction(intended, [p[0] - r[0], p[1] - r[1], p[2] - r[2]], math.hypot(*intended), no) * w
