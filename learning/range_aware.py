"""Range-aware commands: g's command moved into the ranges the learner has seen, with a forward model
learned from its own samples (beyond the paper).

Sec. IV-B: where g(psi*) lies outside the actuation ranges Q the posture is projected onto Q and the
effector ends elsewhere (an execution failure); on this X* they carry most of the final error
(learning/README.md, "Where the error sits"). The redundancy to avoid them is there: the trunk has 9
lengths for 3 coordinates. Goal babbling has seen every executed posture and where it put the effector
(bha.learning.observed), which is enough to use it:

* the observed ranges Q_hat: per segment (Q = Q1 x Q2 x Q3, Sec. V-A) the convex hull of every executed
  posture, shrunk inward by ``shrink`` times the executed lengths' spread about a straight path (sensor
  noise and transients, bha.learning.observed), so that a command on its boundary is one the plant can
  hold (bha.learning.hull);
* a forward model where it is needed: at a posture p of the reservoir, the linear fit of x on q over the
  ``neighbours`` reservoir postures nearest to p, each row weighted by the square root of its Gaussian
  weight exp(-(d / d_max)^2) (d_max: the farthest neighbour's distance), so that each sample's squared
  error carries the Gaussian weight, solved by SVD (minimum norm: a direction the neighbours do not span,
  e.g. a segment pinned at one corner of Q on the CC plant, gets no slope); it gives x_hat and the
  Jacobian J = dx/dq near p, trusted within d_max.

A command q* = g(psi(x*)) inside Q_hat is g's own. One outside is corrected by ``iterations`` damped
Gauss-Newton steps (Levenberg-Marquardt) inside Q_hat: starting from q_0, the point of Q_hat nearest to
q*, step k solves (bha.learning.constrained_lsq)

    q_{k+1} = argmin ||x* - (x_hat + J (q - q_k))||^2 + lam ||q - q_k||^2
              subject to q in Q_hat and ||q - q_k|| <= trust * d_max

with the forward fit at a reservoir posture nearest to q_k (within 1 + ``NEAR_EPS`` of the nearest). A step whose solve does not converge or
whose result is not in Q_hat is not taken (the command stays at q_k; for k = 0 that is q_0, the nearest
feasible point to g's command) and counted in ``stats["fallback"]`` with a RuntimeWarning.

Babbling is unchanged: only the deployed map (evaluations, feedback, saved learner) is corrected.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bha.learning.constrained_lsq import damped_step
from bha.learning.hull import SegmentHulls
from bha.learning.workspace import psi_inverse

_PREFIX = "range_aware_"  # the learner file's arrays of the deployment
NEIGHBOURS = 300  # postures per local forward fit: well above the 10 unknowns of a fit
RESERVOIR = 20_000  # executed samples kept for the forward fits (bha.learning.observed)
FIT_RCOND = 1e-6  # singular values of a forward fit below this fraction of the largest are dropped (minimum-norm fit)
FEASIBLE_TOL = 1e-9  # [m] a corrected command counts as inside Q_hat within this
NEAR_EPS = 0.5  # the linearisation posture is within (1 + eps) of the nearest reservoir posture (cKDTree's eps; 3.6x faster)
FD_STEP = 1e-6  # [psi units] central differences of the deployed map's Jacobian


@dataclass(frozen=True)
class RangeAwareSettings:
    """How the deployed map corrects (module docstring; bha.learning.goal_babbling.BabblingConfig's range_* fields)."""

    neighbours: int = NEIGHBOURS  # postures per forward fit
    damping: float = 0.03  # lam [-]: posture change [m^2] against effector error [m^2]
    trust: float = 0.5  # trust radius per step as a fraction of the fit's neighbourhood radius d_max
    iterations: int = 2  # damped Gauss-Newton steps per command
    shrink: float = 3.0  # the hull's inward margin per segment, in units of its largest length spread

    def __post_init__(self) -> None:
        for name in ("neighbours", "iterations"):
            v = getattr(self, name)
            if int(v) != v or v < 1:
                raise ValueError(f"{name}: need an integer >= 1, got {v!r}")
        for name, low in (("damping", 0.0), ("trust", 0.0)):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > low):
                raise ValueError(f"{name}: need a finite value > 0, got {v!r}")
        if not (math.isfinite(self.shrink) and self.shrink >= 0):
            raise ValueError(f"shrink: need a finite value >= 0, got {self.shrink!r}")


class RangeAwareMap:
    """A deployed inverse estimate: ``base`` (any map with predict / jacobian / save), its commands moved
    into the observed ranges (module docstring).

    Args:
        base: the inverse estimate g.
        samples_q, samples_x: (n, m) executed postures [m] and (n, 3) effector positions [m] (the
            reservoir), n > neighbours.
        hull_points: per segment, (V_s, 3) points whose convex hull is the segment's observed range.
        spread: (m,) [m] the executed lengths' spread about a straight path (bha.learning.observed).
        settings: neighbours, damping, trust, iterations, shrink.
    """

    kind = "range_aware"

    def __init__(self, base, samples_q: ArrayLike, samples_x: ArrayLike, hull_points: list[ArrayLike], spread: ArrayLike,
                 settings: RangeAwareSettings = RangeAwareSettings()) -> None:
        from scipy.spatial import cKDTree

        q, x = np.asarray(samples_q, dtype=np.float64), np.asarray(samples_x, dtype=np.float64)
        k = settings.neighbours
        if q.ndim != 2 or q.shape[1] != base.n_out or x.shape != (len(q), 3) or len(q) <= k:
            raise ValueError(f"samples: need (n > {k}, {base.n_out}) postures and (n, 3) positions, got {q.shape} and {x.shape}")
        sp = np.asarray(spread, dtype=np.float64)
        if base.n_out % 3 or len(hull_points) != base.n_out // 3 or sp.shape != (base.n_out,):
            raise ValueError(f"hull_points, spread: need {base.n_out // 3} segments of 3 lengths and ({base.n_out},) spreads")
        self.base, self.samples_q, self.samples_x, self.settings = base, q, x, settings
        self.hull_points = [np.asarray(h, dtype=np.float64) for h in hull_points]
        self.spread = sp
        self.n_in, self.n_out, self.radius, self.size = base.n_in, base.n_out, base.radius, base.size
        self.margins = settings.shrink * sp.reshape(-1, 3).max(axis=1)  # [m] per segment
        self.hulls = SegmentHulls.from_points(self.hull_points, self.margins)
        self._tree = cKDTree(q)
        self._fit_x = np.empty((len(q), 3))
        self._fit_J = np.empty((len(q), 3, self.n_out))
        self._fit_r = np.full(len(q), np.nan)  # nan: not fitted yet
        self.stats = {"corrected": 0, "fallback": 0, "trust_limited": 0}

    def inside(self, q: ArrayLike, tol: float = 1e-12) -> NDArray[np.bool_]:
        """(N,) whether postures q (N, m) lie in the observed ranges Q_hat."""
        return self.hulls.inside(q, tol)

    def forward_fit(self, index: NDArray[np.int64]) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """The forward fits at reservoir postures ``index`` (n,): x_hat (n, 3), J (n, 3, m), d_max (n,) [m].
        Each is computed once and kept (one fit per reservoir posture)."""
        new = np.unique(index[np.isnan(self._fit_r[index])])
        if new.size:
            p = self.samples_q[new]
            d, nb = self._tree.query(p, k=self.settings.neighbours)
            sw = np.exp(-0.5 * (d / np.maximum(d[:, -1:], 1e-12)) ** 2)[:, :, None]  # sqrt of exp(-(d/d_max)^2)
            A = np.concatenate([self.samples_q[nb] - p[:, None, :], np.ones(d.shape + (1,))], axis=2) * sw
            U, sv, Vt = np.linalg.svd(A, full_matrices=False)  # least squares by SVD: directions the neighbours do not span
            inv = np.where(sv > FIT_RCOND * sv[:, :1], 1.0 / np.maximum(sv, 1e-300), 0.0)  # (e.g. a segment pinned at a corner) get no slope
            sol = Vt.transpose(0, 2, 1) @ (inv[:, :, None] * (U.transpose(0, 2, 1) @ (self.samples_x[nb] * sw)))  # (n, m + 1, 3)
            self._fit_x[new], self._fit_J[new], self._fit_r[new] = sol[:, -1], sol[:, :-1].transpose(0, 2, 1), d[:, -1]
        return self._fit_x[index], self._fit_J[index], self._fit_r[index]

    def correct(self, q_star: NDArray[np.float64], x_star: NDArray[np.float64]) -> NDArray[np.float64]:
        """g's commands q_star (N, m) for targets x_star (N, 3) moved into Q_hat (those inside unchanged)."""
        q = np.array(q_star, dtype=np.float64)
        out = np.flatnonzero(~self.hulls.inside(q))
        if not out.size:
            return q
        s = self.settings
        qk, moved = self.hulls.project(q[out])  # q_0: the nearest point of Q_hat to g's command
        face = self.hulls.projector(qk, moved)  # the face it lies on
        failed = np.zeros(len(out), dtype=bool)
        limited = np.zeros(len(out), dtype=bool)
        mu = None
        for _ in range(s.iterations):
            idx = self._tree.query(qk, eps=NEAR_EPS)[1]
            x_p, J, d_max = self.forward_fit(idx)
            r0 = x_p + (J @ (qk - self.samples_q[idx])[:, :, None])[:, :, 0] - x_star[out]
            if mu is None:  # start the dual where the step stays on q_0's face: (I + J P J^T / lam) mu = r0
                mu = np.linalg.solve(np.eye(3) + J @ face @ J.transpose(0, 2, 1) / s.damping, r0[:, :, None])[:, :, 0]
            res = damped_step(r0, J, qk, s.damping, s.trust * d_max, self.hulls, mu0=mu)
            mu = res.mu
            ok = res.converged & self.hulls.inside(res.q, FEASIBLE_TOL)
            failed |= ~ok
            limited |= res.trust_limited & ok
            qk = np.where(ok[:, None], res.q, qk)
        self.stats["corrected"] += len(out)
        self.stats["fallback"] += int(failed.sum())
        self.stats["trust_limited"] += int(limited.sum())
        if failed.any():
            warnings.warn("range-aware: a correction step did not converge or left Q_hat; the command stays at the last "
                          "feasible point (counted in stats['fallback'])", RuntimeWarning, stacklevel=3)
        q[out] = qk
        return q

    def predict(self, psi: ArrayLike) -> NDArray[np.float64]:
        """Deployed commands for psi (n_in,) or (N, n_in)."""
        p = np.asarray(psi, dtype=np.float64)
        P = np.atleast_2d(p)
        out = self.correct(np.atleast_2d(self.base.predict(P)), psi_inverse(P))
        return out if p.ndim == 2 else out[0]

    def predict_unchecked(self, psi: NDArray[np.float64]) -> NDArray[np.float64]:
        return self.predict(psi)

    def jacobian(self, psi: ArrayLike) -> NDArray[np.float64]:
        """The deployed map's Jacobian (n_out, n_in) at one input: g's own where g's command is in Q_hat,
        else central differences of the corrected commands (step ``FD_STEP``)."""
        p = np.asarray(psi, dtype=np.float64)
        if self.hulls.inside(self.base.predict(p)[None])[0]:
            return self.base.jacobian(p)
        e = FD_STEP * np.eye(self.n_in)
        return ((self.predict(p + e) - self.predict(p - e)) / (2 * FD_STEP)).T

    def save(self, path: str | Path | BinaryIO, **meta: ArrayLike) -> None:
        """g's learner file with the deployment alongside (:func:`load_deployed` reads both back)."""
        s = self.settings
        arrays = {"q": self.samples_q, "x": self.samples_x, "spread": self.spread, "neighbours": np.array(s.neighbours),
                  "damping": np.array(s.damping), "trust": np.array(s.trust), "iterations": np.array(s.iterations),
                  "shrink": np.array(s.shrink), **{f"hull_{i}": h for i, h in enumerate(self.hull_points)}}
        self.base.save(path, **{_PREFIX + k: v for k, v in arrays.items()}, **meta)


def load_deployed(path: str | Path):
    """The map a learner file deploys: a :class:`RangeAwareMap` if it carries samples, else g itself.

    Files of the first range-aware version carry all samples in time order and nothing else: their hulls
    are those of all samples, the spread that of all consecutive samples (go-home movements were not
    marked), the settings the defaults."""
    from bha.learning.llm import LocalLinearMap
    from bha.learning.observed import hull_vertices

    g = LocalLinearMap.load(path)
    meta = LocalLinearMap.load_meta(path)
    if _PREFIX + "q" not in meta:
        return g
    q, x = meta[_PREFIX + "q"], meta[_PREFIX + "x"]
    if _PREFIX + "hull_0" not in meta:
        d2 = q[2:] - 2 * q[1:-1] + q[:-2]
        spread = 1.4826 * np.median(np.abs(d2 - np.median(d2, axis=0)), axis=0) / np.sqrt(6.0)
        return RangeAwareMap(g, q, x, [hull_vertices(q[:, s : s + 3]) for s in range(0, q.shape[1], 3)], spread)
    settings = RangeAwareSettings(**{k: _scalar(meta[_PREFIX + k]) for k in ("neighbours", "damping", "trust", "iterations", "shrink")})
    hulls = [meta[f"{_PREFIX}hull_{i}"] for i in range(q.shape[1] // 3)]
    return RangeAwareMap(g, q, x, hulls, meta[_PREFIX + "spread"], settings)


def _scalar(a: Any) -> int | float:
    v = np.asarray(a).item()
    return int(v) if isinstance(v, (int, np.integer)) else float(v)
