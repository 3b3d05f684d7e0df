"""CCBatch: N constant-curvature plants behind the batch interface of TwinBatch (bha.twin.twin_batch).

Plant k is ``CCPlant(seed=seeds[k])`` to the bit. The rows run through the single plant's per-posture
path (project_one, forward_one) rather than the vectorised ``forward``: the two differ in the last bit
(1e-16 m), and the per-posture path is also the faster one at these sizes (16 postures: 0.42 ms against
0.77 ms, measured in issue 22's note).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bha.twin.cc_plant import CCPlant
from bha.twin.geometry import BHAGeometry
from bha.twin.ranges import ActuationRanges
from bha.twin.twin_batch import BatchObservation, batch_array, batch_ids, seeds_of
from bha.learning.plant import Observation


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
        return _stack([self.plants[k].reset() for k in idx])

    def step(self, q_star: ArrayLike) -> BatchObservation:
        """Command postures q_star (N, 9) [m] for one sample period."""
        q = self._check(q_star)
        return _stack([p.step(q[k]) for k, p in enumerate(self.plants)])

    def settle(self, q_star: ArrayLike, seconds: float = 20.0) -> BatchObservation:
        """Hold q_star (N, 9) for ``seconds`` (instant: the time advances)."""
        q = self._check(q_star)
        return _stack([p.settle(q[k], seconds) for k, p in enumerate(self.plants)])

    def _ids(self, ids: ArrayLike | None) -> NDArray[np.intp]:
        return batch_ids(ids, self.n)

    def _check(self, q_star: ArrayLike) -> NDArray[np.float64]:
        return batch_array(q_star, "q_star", self.n)


def _stack(obs: list[Observation]) -> BatchObservation:
    return BatchObservation(
        q=np.stack([o.q for o in obs]), x=np.stack([o.x for o in obs]), t=np.array([o.t for o in obs]),
        saturated=np.array([bool(o.saturated) for o in obs]), q_true=np.stack([o.extra["q_true"] for o in obs]),
    )
