"""What goal babbling has seen of the plant's ranges, kept compact (bha.learning.range_aware; beyond the paper).

Three things, each bounded in size whatever the number of samples:

* a reservoir of executed samples (q_t, x_t): a uniform random subset of ``capacity`` of all samples so
  far (Li's algorithm L, 1994: the gap to the next replacement is drawn, so draws from the babbler's own
  seeded stream are needed only at replacements), for the forward fits. At the default 20 000 (bha.learning.range_aware.RESERVOIR) it is 20 000 x 12 floats, 1.9 MB,
  where all 90 000 samples were 8.6 MB;
* the exact convex hull of *all* executed postures per segment, as its vertices: new postures wait in a
  block of ``BLOCK`` and are merged (qhull) into the vertices when the block is full or the hull is read,
  hull(V u B) = hull(all) since only vertices can be extremes. Tens to a few hundred vertices per segment;
* the executed lengths' spread about a straight path, per bellow: during a go-home movement (eq. 8) the
  command moves on a straight line at a constant step, so the second difference q_{t+1} - 2 q_t + q_{t-1}
  of three consecutive go-home samples is the plant's deviation from that line: sensor noise (variance
  6 sigma^2 for white noise) and the sample-to-sample transients of a trunk that is still moving. The
  last ``SPREAD`` of them are kept; :meth:`ObservedRanges.spread` is their robust standard deviation
  (1.4826 x the median absolute deviation) / sqrt(6). Zero on the noise-free CC plant (measured
  lengths equal the command inside Q); on the twin it recovers its length-sensor noise (0.5 mm; 0.71 mm
  for the differenced cables of segments 2 and 3; learning/README.md, "The twin's C after feedback").
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

import numpy as np
from numpy.typing import NDArray

BLOCK = 2048  # postures per hull merge
SPREAD = 4096  # go-home second differences kept (the most recent)


class ObservedRanges:
    """The reservoir, the hull vertices and the path spread of executed samples (module docstring).

    Args:
        m: lengths per posture (9), in segments of 3.
        capacity: samples the reservoir keeps.
        rng: the generator of the reservoir's draws (a stream of its own, so babbling is unchanged).
    """

    def __init__(self, m: int, capacity: int, rng: np.random.Generator) -> None:
        if m % 3 or int(capacity) != capacity or capacity < 1:
            raise ValueError(f"m, capacity: need lengths in segments of 3 and capacity >= 1, got {m}, {capacity}")
        self.m, self.capacity, self.rng = int(m), int(capacity), rng
        self.seen = 0  # samples appended so far
        self._w, self._next = 0.0, 0  # algorithm L's W and the next sample to replace one (once full)
        self._q, self._x = np.empty((0, m)), np.empty((0, 3))
        self._vertices = [np.empty((0, 3)) for _ in range(m // 3)]
        self._block: list[NDArray[np.float64]] = []
        self._last: list[tuple[NDArray[np.float64], bool]] = []  # the previous two (q, home)
        self._d2: deque[NDArray[np.float64]] = deque(maxlen=SPREAD)

    def append(self, q: NDArray[np.float64], x: NDArray[np.float64], home: bool) -> None:
        """One executed sample: measured lengths q (m,), effector x (3,), whether it was a go-home command."""
        q, x = np.array(q, dtype=np.float64), np.array(x, dtype=np.float64)
        if self.seen < self.capacity:
            if len(self._q) == self.seen:  # grow by doubling up to the capacity
                size = min(self.capacity, max(256, 2 * len(self._q)))
                self._q = np.concatenate([self._q, np.empty((size - len(self._q), self.m))])
                self._x = np.concatenate([self._x, np.empty((size - len(self._x), 3))])
            self._q[self.seen], self._x[self.seen] = q, x
            if self.seen == self.capacity - 1:
                self._w = math.exp(math.log(self.rng.random()) / self.capacity)
                self._skip()
        elif self.seen == self._next:  # algorithm L: this sample replaces a uniformly chosen one
            j = int(self.rng.integers(self.capacity))
            self._q[j], self._x[j] = q, x
            self._w *= math.exp(math.log(self.rng.random()) / self.capacity)
            self._skip()
        self.seen += 1
        self._block.append(q)
        if len(self._block) >= BLOCK:
            self._merge()
        if home and len(self._last) == 2 and self._last[0][1] and self._last[1][1]:
            self._d2.append(q - 2 * self._last[1][0] + self._last[0][0])
        self._last = [*self._last[-1:], (q, bool(home))]

    def _skip(self) -> None:
        """The index of the next sample that enters the reservoir (algorithm L)."""
        u = self.rng.random()
        self._next = self.seen + 1 + (int(math.floor(math.log(u) / math.log1p(-self._w))) if 0.0 < self._w < 1.0 else 0)

    @property
    def q(self) -> NDArray[np.float64]:
        """(n, m) the reservoir's postures [m], n = min(seen, capacity) (a view)."""
        return self._q[: min(self.seen, self.capacity)]

    @property
    def x(self) -> NDArray[np.float64]:
        """(n, 3) the reservoir's effector positions [m] (a view)."""
        return self._x[: min(self.seen, self.capacity)]

    def hull_points(self) -> list[NDArray[np.float64]]:
        """Per segment, (V_s, 3) the vertices of the convex hull of every executed posture so far."""
        self._merge()
        return [v.copy() for v in self._vertices]

    def spread(self) -> NDArray[np.float64]:
        """(m,) [m] the robust spread of the executed lengths about the go-home paths (module docstring);
        zeros before three go-home triples."""
        if len(self._d2) < 3:
            return np.zeros(self.m)
        d2 = np.array(self._d2)
        return 1.4826 * np.median(np.abs(d2 - np.median(d2, axis=0)), axis=0) / np.sqrt(6.0)

    def _merge(self) -> None:
        if not self._block:
            return
        block = np.array(self._block)
        self._block = []
        for s, v in enumerate(self._vertices):
            self._vertices[s] = hull_vertices(np.concatenate([v, block[:, 3 * s : 3 * s + 3]]))

    def state_dict(self) -> dict[str, Any]:
        """Arrays + JSON scalars (bha.learning.state), the reservoir's generator state included."""
        from bha.learning.state import rng_state

        self._merge()
        last = np.array([q for q, _ in self._last]).reshape(-1, self.m)
        return {"format": _FORMAT, "capacity": self.capacity, "seen": self.seen, "q": self.q.copy(), "x": self.x.copy(),
                "vertices": [v.copy() for v in self._vertices], "last_q": last, "last_home": [h for _, h in self._last],
                "d2": np.array(self._d2).reshape(-1, self.m), "w": self._w, "next": self._next, "rng": rng_state(self.rng)}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict` in place (same m and capacity)."""
        from bha.learning.state import require, set_rng_state

        st = require(state, ("format", "capacity", "seen", "q", "x", "vertices", "last_q", "last_home", "d2", "w", "next", "rng"), "ObservedRanges")
        if st["format"] != _FORMAT or int(st["capacity"]) != self.capacity:
            raise ValueError(f"state: need a {_FORMAT} state of capacity {self.capacity}, got {st['format']!r} of {st['capacity']}")
        q, x = (np.asarray(st[k], dtype=np.float64) for k in ("q", "x"))
        seen = int(st["seen"])
        if q.shape != (min(seen, self.capacity), self.m) or x.shape != (len(q), 3) or len(st["vertices"]) != self.m // 3:
            raise ValueError(f"state: samples of shapes {q.shape}, {x.shape} do not fit {seen} samples of {self.m} lengths")
        self.seen, self._q, self._x = seen, q.copy(), x.copy()
        self._w, self._next = float(st["w"]), int(st["next"])
        self._vertices = [np.asarray(v, dtype=np.float64).reshape(-1, 3).copy() for v in st["vertices"]]
        self._block = []
        self._last = [(np.asarray(q_, dtype=np.float64).copy(), bool(h)) for q_, h in zip(st["last_q"], st["last_home"])]
        self._d2 = deque((row.copy() for row in np.asarray(st["d2"], dtype=np.float64).reshape(-1, self.m)), maxlen=SPREAD)
        set_rng_state(self.rng, st["rng"])


_FORMAT = "bha-observed-ranges-v1"


def hull_vertices(points: NDArray[np.float64]) -> NDArray[np.float64]:
    """The vertices (V, 3) of the convex hull of ``points`` (n, 3); all of them while they span no volume."""
    from scipy.spatial import ConvexHull, QhullError

    if len(points) < 5:
        return points
    try:
        hull = ConvexHull(points)
    except QhullError:  # flat or too few: nothing can be dropped safely yet
        return points
    return points[np.sort(hull.vertices)]
