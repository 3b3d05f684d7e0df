"""Convex polytopes of postures, per segment: membership, inward shrinking and the exact nearest point
(bha.learning.range_aware's observed ranges; beyond the paper).

A :class:`Polytope` is a convex set {y in R^3 : n_f . y <= o_f} (unit outward normals n_f, one per facet of
qhull's triangulated hull, with the facet's triangle). Shrinking moves every facet inward by a margin
and recomputes the vertices (scipy's HalfspaceIntersection from the Chebyshev centre), so a facet
that vanishes is gone. The nearest point to an outside y lies on a facet whose plane y violates
(n_f . y > o_f: y - p is in the normal cone at p, a non-negative sum of the normals of the facets
through p, and (y - p) . (y - p) > 0 needs one of them to be violated), so it is the nearest of the
closest points on those facets' triangles (Ericson, Real-Time Collision Detection, 2005, Sec. 5.1.5),
computed for many points at once. With it comes the projection's Jacobian at y, the orthogonal
projector onto the face the nearest point lies on (I inside, I - n n^T on a facet, e e^T on an edge, 0 at
a vertex), from the planes through the point.

:class:`SegmentHulls` is the product Q_1 x Q_2 x Q_3 of one polytope per segment of ``group`` lengths.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

ACTIVE_TOL = 1e-10  # [m] a plane passes through a nearest point closer than this (round-off is ~1e-17 m)
MAX_SHRINK = 0.5  # a margin moves the facets inward by at most this fraction of the hull's inradius
COPLANAR = 1e-8  # eigenvalue of sum n n^T below which the active normals span no further direction (~1e-4 rad)


class FlatHullError(ValueError):
    """The points span no volume (e.g. the first samples of a run): there is no polytope to build."""


class Polytope:
    """{y : normals @ y <= offsets} in R^3 with each facet's triangle (module docstring)."""

    def __init__(self, normals: NDArray[np.float64], offsets: NDArray[np.float64], triangles: NDArray[np.float64]) -> None:
        self.normals, self.offsets, self.triangles = normals, offsets, triangles
        self.margin = 0.0  # [m] the inward shrink applied to the hull it was made from
        self._outer = np.einsum("fi,fj->fij", normals, normals).reshape(-1, 9)  # n_f n_f^T, one row per facet

    @classmethod
    def from_points(cls, points: ArrayLike, margin: float = 0.0) -> "Polytope":
        """The convex hull of ``points`` (n >= 4, 3), every facet moved inward by ``margin`` [m] (>= 0), at most
        by ``MAX_SHRINK`` of the hull's inradius (``self.margin``: the margin applied).

        Raises ValueError when the points span no volume."""
        from scipy.spatial import ConvexHull, HalfspaceIntersection
        from scipy.spatial import QhullError

        pts = np.asarray(points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 4:
            raise ValueError(f"points: need (n >= 4, 3) postures of one segment, got shape {pts.shape}")
        if not (np.isfinite(margin) and margin >= 0):
            raise ValueError(f"margin: need a finite value >= 0 m, got {margin!r}")
        try:
            hull = ConvexHull(pts)
        except QhullError as exc:
            raise FlatHullError(f"points: the postures span no volume ({str(exc).splitlines()[0]})") from None
        applied = 0.0
        if margin > 0:
            normals, offsets = hull.equations[:, :-1], -hull.equations[:, -1]
            centre, inradius = chebyshev_centre(normals, offsets)
            applied = min(margin, MAX_SHRINK * inradius)
            hs = HalfspaceIntersection(np.hstack([normals, -(offsets - applied)[:, None]]), centre)
            hull = ConvexHull(hs.intersections)
        eq = hull.equations
        out = cls(eq[:, :-1].copy(), -eq[:, -1].copy(), hull.points[hull.simplices])
        out.margin = applied
        return out

    @property
    def vertices(self) -> NDArray[np.float64]:
        """(V, 3) the distinct corners of the triangles."""
        return np.unique(self.triangles.reshape(-1, 3), axis=0)

    def slack(self, y: NDArray[np.float64]) -> NDArray[np.float64]:
        """(N,) max_f (n_f . y - o_f) [m] of y (N, 3): <= 0 inside, the largest plane violation outside."""
        return (y @ self.normals.T - self.offsets).max(axis=1)

    def project(self, y: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The nearest points p (N, 3) of the polytope to y (N, 3) and the projection's Jacobians (N, 3, 3)."""
        s = y @ self.normals.T - self.offsets
        p, out = y.copy(), np.flatnonzero(s.max(axis=1) > 0)
        if out.size:
            rows, facets = np.nonzero(s[out] > 0)
            yr = y[out[rows]]
            c = closest_on_triangles(yr, self.triangles[facets])
            dist = np.einsum("ij,ij->i", yr - c, yr - c)
            order = np.lexsort((dist, rows))
            first = order[np.r_[True, rows[order][1:] != rows[order][:-1]]]
            p[out[rows[first]]] = c[first]
        jac = np.broadcast_to(np.eye(3), (len(y), 3, 3)).copy()
        if out.size:
            jac[out] = self._face_projector(p[out])
        return p, jac

    def _face_projector(self, p: NDArray[np.float64]) -> NDArray[np.float64]:
        """(N, 3, 3) orthogonal projector onto the directions along the face through each boundary point p (N, 3)."""
        active = (np.abs(p @ self.normals.T - self.offsets) <= ACTIVE_TOL).astype(np.float64)
        gram = (active @ self._outer).reshape(-1, 3, 3)
        vals, vecs = np.linalg.eigh(gram)
        free = (vals < COPLANAR).astype(np.float64)
        return (vecs * free[:, None, :]) @ vecs.transpose(0, 2, 1)


def chebyshev_centre(normals: NDArray[np.float64], offsets: NDArray[np.float64]) -> tuple[NDArray[np.float64], float]:
    """Centre and radius of the largest ball in {y : normals @ y <= offsets} (unit normals; radius < 0: empty)."""
    from scipy.optimize import linprog

    d = normals.shape[1]
    res = linprog(np.r_[np.zeros(d), -1.0], A_ub=np.hstack([normals, np.ones((len(normals), 1))]), b_ub=offsets,
                  bounds=[(None, None)] * d + [(None, None)], method="highs")
    if res.status != 0:
        return np.zeros(d), -1.0
    return res.x[:d], float(res.x[d])


def closest_on_triangles(p: NDArray[np.float64], tri: NDArray[np.float64]) -> NDArray[np.float64]:
    """Closest points (N, 3) of triangles tri (N, 3 corners, 3) to points p (N, 3) (Ericson 2005, Sec. 5.1.5)."""
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    ab, ac = b - a, c - a
    dot = lambda u, v: np.einsum("ij,ij->i", u, v)  # noqa: E731
    ap, bp, cp = p - a, p - b, p - c
    d1, d2, d3, d4, d5, d6 = dot(ab, ap), dot(ac, ap), dot(ab, bp), dot(ac, bp), dot(ab, cp), dot(ac, cp)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        on_ab = a + (d1 / (d1 - d3))[:, None] * ab
        on_ac = a + (d2 / (d2 - d6))[:, None] * ac
        on_bc = b + ((d4 - d3) / ((d4 - d3) + (d5 - d6)))[:, None] * (c - b)
        denom = va + vb + vc
        inner = a + (vb / denom)[:, None] * ab + (vc / denom)[:, None] * ac
    cases = [  # Ericson's order: the first region that holds
        ((d1 <= 0) & (d2 <= 0), a),
        ((d3 >= 0) & (d4 <= d3), b),
        ((vc <= 0) & (d1 >= 0) & (d3 <= 0), on_ab),
        ((d6 >= 0) & (d5 <= d6), c),
        ((vb <= 0) & (d2 >= 0) & (d6 <= 0), on_ac),
        ((va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0), on_bc),
    ]
    out = inner.copy()
    for cond, point in reversed(cases):
        out[cond] = point[cond]
    return out


class SegmentHulls:
    """Q_hat = product of one :class:`Polytope` per segment of 3 consecutive lengths of q (m,); its methods
    take many postures at once and treat all segments in the same numpy calls."""

    def __init__(self, parts: list[Polytope]) -> None:
        self.parts, self.k = parts, len(parts)
        self.m = 3 * self.k
        sizes = [len(p.normals) for p in parts]
        self._slices = [slice(a, a + b) for a, b in zip(np.cumsum([0] + sizes[:-1]), sizes)]  # each segment's planes
        self._normals = np.concatenate([p.normals for p in parts])  # (M, 3) every segment's planes
        self._offsets = np.concatenate([p.offsets for p in parts])
        self._triangles = np.concatenate([p.triangles for p in parts])
        self._segment = np.concatenate([np.full(b, s) for s, b in enumerate(sizes)])  # (M,) segment of each plane
        self._centres = self._triangles.mean(axis=1)  # (M, 3) and (M,): a ball around each triangle
        self._radii = np.linalg.norm(self._triangles - self._centres[:, None, :], axis=2).max(axis=1) * (1 + 1e-9) + 1e-15

    @classmethod
    def from_points(cls, points: list[ArrayLike], margins: ArrayLike) -> "SegmentHulls":
        """One polytope per segment from its points (n_s, 3), each shrunk by its margin [m]."""
        mg = np.broadcast_to(np.asarray(margins, dtype=np.float64), (len(points),))
        return cls([Polytope.from_points(p, float(g)) for p, g in zip(points, mg)])

    def _plane_values(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """(N, M) n_f . q_segment(f) - o_f for postures q (N, m)."""
        return np.concatenate([q[:, 3 * s : 3 * s + 3] @ part.normals.T for s, part in enumerate(self.parts)], axis=1) - self._offsets

    def slack(self, q: ArrayLike) -> NDArray[np.float64]:
        """(N, segments) the largest plane violation [m] of each segment of q (N, m) (<= 0: inside)."""
        v = self._plane_values(np.atleast_2d(np.asarray(q, dtype=np.float64)))
        return np.stack([v[:, sl].max(axis=1) for sl in self._slices], axis=1)

    def inside(self, q: ArrayLike, tol: float = 1e-12) -> NDArray[np.bool_]:
        """(N,) whether each posture of q (N, m) lies in every segment's polytope (within ``tol`` [m])."""
        return np.all(self._plane_values(np.atleast_2d(np.asarray(q, dtype=np.float64))) <= tol, axis=1)

    def project(self, q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """Nearest points p (N, m) of Q_hat to q (N, m), and which segments moved (N, segments)."""
        n, k = len(q), self.k
        y = q.reshape(n, k, 3)
        p = y.copy()
        values = self._plane_values(q)
        worst = np.stack([values[:, sl].argmax(axis=1) + sl.start for sl in self._slices], axis=1)  # (N, k) most violated plane
        moved = values[np.arange(n)[:, None], worst] > 0
        if not moved.any():
            return p.reshape(n, self.m), moved
        # an upper bound on each outside point's distance: the closest point of its most violated facet's triangle
        gr, gs = np.nonzero(moved)
        bound = np.full((n, k), np.inf)
        bound[gr, gs] = np.linalg.norm(y[gr, gs] - closest_on_triangles(y[gr, gs], self._triangles[worst[gr, gs]]), axis=1)
        # candidates: violated facets whose triangle's bounding ball comes within the bound (the nearest is among them)
        rows, planes = np.nonzero(values > 0)
        seg = self._segment[planes]
        pts = y[rows, seg]
        near = np.linalg.norm(pts - self._centres[planes], axis=1) - self._radii[planes] <= bound[rows, seg]
        rows, planes, seg, pts = rows[near], planes[near], seg[near], pts[near]
        c = closest_on_triangles(pts, self._triangles[planes])
        dist = np.einsum("ij,ij->i", pts - c, pts - c)
        group = rows * k + seg
        order = np.lexsort((dist, group))
        best = order[np.r_[True, group[order][1:] != group[order][:-1]]]
        p[rows[best], seg[best]] = c[best]
        return p.reshape(n, self.m), moved

    def projector(self, p: NDArray[np.float64], moved: NDArray[np.bool_]) -> NDArray[np.float64]:
        """(N, m, m) the projection's Jacobians at points p (N, m) that :meth:`project` returned with ``moved``:
        per segment the identity where it did not move, else the projector onto the face through p."""
        n = len(p)
        jac = np.zeros((n, self.m, self.m))
        for s, part in enumerate(self.parts):
            block = jac[:, 3 * s : 3 * s + 3, 3 * s : 3 * s + 3]
            block[...] = np.eye(3)
            r = np.flatnonzero(moved[:, s])
            if r.size:
                active = (np.abs(p[r, 3 * s : 3 * s + 3] @ part.normals.T - part.offsets) <= ACTIVE_TOL).astype(np.float64)
                vals, vecs = np.linalg.eigh((active @ part._outer).reshape(-1, 3, 3))
                free = (vals < COPLANAR).astype(np.float64)
                block[r] = (vecs * free[:, None, :]) @ vecs.transpose(0, 2, 1)
        return jac
