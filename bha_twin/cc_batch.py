"""CCBatch: N constant-curvature plants behind the batch interface of TwinBatch (bha.twin.twin_batch).

Plant k is ``CCPlant(seed=seeds[k])`` to the bit. The rows run through the single plant's per-posture
path (project_one, forward_one) rather than the vectorised ``forward``: the two differ in the last bit
(1e-16 m), and the per-posture path is also the faster one at these sizes (16 postures: 0.42 ms against
0.77 ms, measured in issue 22's note).
"""

from __future__ import annotations

from typing import Iterable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bha.twin.cc_plant import CCPlant, check_seconds
from bha.twin.geometry import N_BELLOWS, BHAGeometry
from bha.twin.ranges import ActuationRanges
from bha.twin.twin_batch import BatchObservation, batch_array, batch_ids, seeds_of


class CCBatch:
    """N CC plants; arguments as :class:`CCPlant`'s, seeds as :class:`bha.twin.twin_batch.TwinBatch`'s."""

    def __init__(self, n: int, seed: int = 0, seeds: ArrayLike | None = None, geometry: BHAGeometry | None = None,
                 ranges: ActuationRanges | None = None, q_noise_std: float = 0.0, x_noise_std: float = 0.0,
                 sample_period: float = 0.2) -> None:
        self.seeds = seeds_of(n, seed, seeds)
        self.n = len(self.seeds)
        ranges = ranges or ActuationRanges.load()  # loaded once, shared (read-only) by the N plants
        self.plants = [CCPlant(geometry, ranges, q_noise_std, x_noise_std, s, sample_period) for s in self.seeds]
        first = self.plants[0]
        self.geometry, self.ranges, self.sample_period, self.q_home = first.geometry, first.ranges, first.sample_period, first.q_home

    def reseed(self, k: int, seed: int) -> None:
        """Restart plant k's noise generator from ``seed``."""
        self.seeds[k] = int(seed)
        self.plants[k].reseed(seed)

    def reset(self, ids: ArrayLike | None = None) -> BatchObservation:
        """Plants ``ids`` (default all) back home at t = 0; their observations (rows in sorted ``ids`` order)."""
        idx = self._ids(ids)
        for k in idx:  # CCPlant.reset: time 0, then the home command for no time
            self.plants[k].t = 0.0
        return self._rows(idx, [self.plants[k].q_home for k in idx], 0.0)

    def step(self, q_star: ArrayLike) -> BatchObservation:
        """Command postures q_star (N, 9) [m] for one sample period."""
        return self._rows(range(self.n), self._check(q_star), self.sample_period)

    def settle(self, q_star: ArrayLike, seconds: float = 20.0) -> BatchObservation:
        """Hold q_star (N, 9) for ``seconds`` (instant: the time advances)."""
        q = self._check(q_star)
        return self._rows(range(self.n), q, check_seconds(seconds))

    def _ids(self, ids: ArrayLike | None) -> NDArray[np.intp]:
        return batch_ids(ids, self.n)

    def _check(self, q_star: ArrayLike) -> NDArray[np.float64]:
        return batch_array(q_star, "q_star", self.n)

    def _rows(self, ids: Iterable[int], commands: Sequence[NDArray[np.float64]], dt: float) -> BatchObservation:
        """Plants ``ids`` run ``commands`` (checked (9,) rows) for ``dt``, each through CCPlant's own step
        (so its numbers to the bit), written straight into the batch's arrays: no Observation per plant,
        which cost more than the kinematics (issue 22)."""
        ids = list(ids)
        m = len(ids)
        q, x, q_true, t, sat = np.empty((m, N_BELLOWS)), np.empty((m, 3)), np.empty((m, N_BELLOWS)), np.empty(m), np.empty(m, dtype=bool)
        for i, k in enumerate(ids):
            p = self.plants[k]
            q[i], x[i], q_true[i], sat[i] = p._execute(commands[i], dt)
            t[i] = p.t
        return BatchObservation(q=q, x=x, t=t, saturated=sat, q_true=q_true)
