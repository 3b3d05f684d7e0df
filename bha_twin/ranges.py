"""Actuation-range model of Sec. V-A: Q = Q1 x Q2 x Q3, each Qi the convex hull of the 8 lengths a
segment takes at the min/max pressure combinations.

The range data lives in one file, ``models/ranges.json`` (pressures and measured lengths per
segment). ``python -m bha.twin.ranges --provisional`` writes the provisional estimate from the
paper; the twin's own measurement replaces it (see models/README.md for the current source).
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import ConvexHull, QhullError

from bha.twin._checks import as_array
from bha.twin.geometry import BELLOWS_PER_SEGMENT, N_BELLOWS, N_SEGMENTS, BHAGeometry
from bha import models

# Row order of the 8 min/max pressure combinations; 1 = the segment's maximum pressure.
COMBINATIONS = np.array(
    [[0, 0, 0], [0, 0, 1], [0, 1, 0], [1, 0, 0], [0, 1, 1], [1, 0, 1], [1, 1, 0], [1, 1, 1]], dtype=float
)

# Table I "before" of the paper (segment 3 at 0 / 1.2 bar) [m]: rows (000),(001),(010),(100),(111).
TABLE1_BEFORE = {
    (0, 0, 0): (0.1825, 0.1873, 0.1834),
    (0, 0, 1): (0.1727, 0.1782, 0.2513),
    (0, 1, 0): (0.1748, 0.2681, 0.1749),
    (1, 0, 0): (0.2545, 0.1757, 0.1760),
    (1, 1, 1): (0.2476, 0.2647, 0.2338),
}
# Table I "after" (after the 5-hour learning experiments) [m], same rows.
TABLE1_AFTER = {
    (0, 0, 0): (0.1839, 0.1870, 0.1859),
    (0, 0, 1): (0.1750, 0.1783, 0.2581),
    (0, 1, 0): (0.1754, 0.2709, 0.1744),
    (1, 0, 0): (0.2615, 0.1761, 0.1771),
    (1, 1, 1): (0.2538, 0.2654, 0.2388),
}

_sum = np.add.reduce  # ndarray.sum without its Python wrapper (one posture per sample)
_TOL = 1e-12  # [m] slack of the half-space test; far below any physical length resolution


def ranges_path() -> Path:
    """Path of the packaged range data file ``models/ranges.json``."""
    return models.path("ranges.json")


@dataclass(frozen=True)
class SegmentHull:
    """Convex hull of one segment's reachable lengths, as half-spaces, edges and vertices.

    Attributes:
        vertices: (V, 3) hull vertices [m].
        normals: (F, 3) unit outward facet normals; offsets: (F,) so that inside <=> n.l <= offset.
        edge_a, edge_b: (E, 3) endpoints of the hull's (triangulated) edges [m].
    """

    vertices: NDArray[np.float64]
    normals: NDArray[np.float64]
    offsets: NDArray[np.float64]
    edge_a: NDArray[np.float64]
    edge_b: NDArray[np.float64]

    @classmethod
    def from_points(cls, points: ArrayLike, name: str = "points") -> "SegmentHull":
        """Hull of (N >= 4, 3) length combinations [m]; raises ValueError if they span no volume."""
        pts = as_array(points, name, 3)
        if pts.ndim != 2 or pts.shape[0] < 4:
            raise ValueError(f"{name}: need at least 4 points of shape (N, 3), got {pts.shape}")
        try:
            hull = ConvexHull(pts)
        except QhullError as exc:
            raise ValueError(f"{name}: the length combinations span no 3-D volume ({exc.args[0].splitlines()[0]})") from None
        normals, offsets = hull.equations[:, :3], -hull.equations[:, 3]
        edges = set()
        for simplex in hull.simplices:
            for a, b in ((0, 1), (1, 2), (0, 2)):
                edges.add(tuple(sorted((simplex[a], simplex[b]))))
        e = np.array(sorted(edges))
        return cls(pts[hull.vertices], normals, offsets, pts[e[:, 0]], pts[e[:, 1]])

    def __post_init__(self) -> None:
        # Derived once for the single-point projection (a learner projects one command per sample).
        ab = self.edge_b - self.edge_a
        object.__setattr__(self, "_edge_ab", ab)
        object.__setattr__(self, "_edge_inv_ab2", 1.0 / np.sum(ab**2, -1))
        object.__setattr__(self, "_edge_a_ab", np.sum(self.edge_a * ab, -1))
        object.__setattr__(self, "_normals_t", np.ascontiguousarray(self.normals.T))
        object.__setattr__(self, "_offsets_tol", self.offsets + 1e-10)
        # The same as Python floats, for the facet test of one point (numpy's per-call cost exceeds the arithmetic).
        object.__setattr__(self, "_normals_list", self.normals.tolist())
        object.__setattr__(self, "_facet_rows", [(*n, o) for n, o in zip(self.normals.tolist(), self._offsets_tol.tolist())])
        n_edges = len(ab)  # work buffers of _nearest_edge_point (its result is copied out: a call never sees another's)
        object.__setattr__(self, "_work_s", np.empty(n_edges))
        object.__setattr__(self, "_work_e", np.empty((n_edges, 3)))
        object.__setattr__(self, "_work_d", np.empty((n_edges, 3)))

    def contains(self, l: NDArray[np.float64], tol: float = 1e-9) -> NDArray[np.bool_]:
        """(..., 3) lengths -> (...,) True where inside (with ``tol`` [m] slack)."""
        return np.all(l @ self.normals.T <= self.offsets + tol, axis=-1)

    def project_one(self, l: NDArray[np.float64]) -> NDArray[np.float64]:
        """:meth:`project` for one point (3,)."""
        d = (self.normals @ l - self.offsets).tolist()
        worst = max(d)
        return self._project_outside(l, d, worst) if worst > _TOL else l.copy()

    def _project_outside(self, l: NDArray[np.float64], d: list[float], worst: float) -> NDArray[np.float64]:
        """:meth:`project_one` of a point (3,) outside the hull, given its facet distances as floats
        (``worst`` = max(d) > tolerance): the most violated facet's projection in plain floats, else
        the nearest edge point."""
        return np.array(self._project_outside_floats(l, l.tolist(), d, worst))

    def _project_outside_floats(self, l: NDArray[np.float64], lf: list[float], d: list[float], worst: float) -> list[float]:
        """:meth:`_project_outside` as 3 floats, given l also as floats ``lf`` (the plant's per-sample path
        keeps the posture as floats from the projection to the kinematics: no array in between)."""
        n0, n1, n2 = self._normals_list[d.index(worst)]  # type: ignore[attr-defined]
        l0, l1, l2 = lf
        c0, c1, c2 = l0 - worst * n0, l1 - worst * n1, l2 - worst * n2
        for a, b, e, o in self._facet_rows:  # type: ignore[attr-defined]
            if a * c0 + b * c1 + e * c2 > o:
                return self._nearest_edge_point(l).tolist()
        return [c0, c1, c2]

    def _nearest_edge_point(self, l: NDArray[np.float64]) -> NDArray[np.float64]:
        """The nearest of the clamped projections of l (3,) onto every edge (covers the vertices).

        The products stay numpy's (BLAS sums them in another order than Python would: other bits); the
        rest runs in preallocated buffers, the same operations without the temporaries."""
        s = np.matmul(self._edge_ab, l, out=self._work_s)  # type: ignore[attr-defined]
        np.subtract(s, self._edge_a_ab, out=s)  # type: ignore[attr-defined]
        np.multiply(s, self._edge_inv_ab2, out=s)  # type: ignore[attr-defined]
        np.minimum(np.maximum(s, 0.0, out=s), 1.0, out=s)
        e = np.add(self.edge_a, np.multiply(s[:, None], self._edge_ab, out=self._work_e), out=self._work_e)  # type: ignore[attr-defined]
        sq = np.subtract(e, l, out=self._work_d)  # type: ignore[attr-defined]
        return e[int(_sum(np.multiply(sq, sq, out=sq), axis=1).argmin())].copy()

    def project(self, l: NDArray[np.float64]) -> NDArray[np.float64]:
        """Exact Euclidean nearest point of the hull; (N, 3) -> (N, 3), inside points unchanged.

        The nearest point c of a convex polytope lies in the relative interior of a facet, an edge or
        a vertex, and ||l - c|| >= d_f for every facet f (the hull lies in each facet's half-space).
        So the only facet whose plane projection can be c is the most violated one, and it is c when
        it lies in the hull; otherwise c is the nearest of the clamped projections onto every edge
        (which cover the vertices). Chunked, so that the (chunk, E, 3) temporaries stay small.
        """
        out = l.copy()
        dist = l @ self._normals_t - self.offsets  # (N, F)  # type: ignore[attr-defined]
        f = dist.argmax(axis=1)
        d_max = dist[np.arange(len(l)), f]
        outside = np.flatnonzero(d_max > _TOL)
        c = l[outside] - d_max[outside, None] * self.normals[f[outside]]
        out[outside] = c
        rest = outside[~np.all(c @ self._normals_t <= self._offsets_tol, axis=1)]  # type: ignore[attr-defined]
        ab = self._edge_ab  # type: ignore[attr-defined]
        for i in range(0, rest.size, 4096):
            idx = rest[i : i + 4096]
            p = l[idx]
            s = np.clip((p @ ab.T - self._edge_a_ab) * self._edge_inv_ab2, 0.0, 1.0)  # (P, E)  # type: ignore[attr-defined]
            cand = self.edge_a[None] + s[..., None] * ab[None]  # (P, E, 3)
            best = np.argmin(np.sum((cand - p[:, None, :]) ** 2, -1), axis=1)
            out[idx] = cand[np.arange(len(p)), best]
        return out


@dataclass(frozen=True)
class ActuationRanges:
    """Q = Q1 x Q2 x Q3 (Sec. V-A).

    Attributes:
        pressures: (3, 8, 3) pressure combinations per segment [bar].
        lengths: (3, 8, 3) steady-state lengths at those pressures [m].
        source: where the lengths come from (provenance, written into the data file).
    """

    pressures: NDArray[np.float64]
    lengths: NDArray[np.float64]
    source: str = ""

    def __post_init__(self) -> None:
        lengths = as_array(self.lengths, "lengths", 3)
        if lengths.shape[0] != N_SEGMENTS or lengths.ndim != 3:
            raise ValueError(f"lengths: expected shape ({N_SEGMENTS}, 8, 3), got {lengths.shape}")
        if np.any(lengths <= 0):
            raise ValueError("lengths: must be > 0 m")
        object.__setattr__(self, "lengths", lengths)
        object.__setattr__(self, "pressures", as_array(self.pressures, "pressures", 3))
        hulls = tuple(SegmentHull.from_points(lengths[i], f"lengths[segment {i + 1}]") for i in range(N_SEGMENTS))
        object.__setattr__(self, "_hulls", hulls)
        # All facets of the three hulls as one block-diagonal (3 F, 9) system, padded to F facets per
        # segment with never-violated rows (0 . l <= 1), for the one-posture test of project_one():
        # one matrix-vector product and one reduction instead of three of each.
        n_f = max(len(h.offsets) for h in hulls)
        block = np.zeros((N_SEGMENTS, n_f, N_BELLOWS))
        offsets = np.ones((N_SEGMENTS, n_f))
        for i, h in enumerate(hulls):
            block[i, : len(h.offsets), 3 * i : 3 * i + 3] = h.normals
            offsets[i, : len(h.offsets)] = h.offsets
        object.__setattr__(self, "_facets", block.reshape(N_SEGMENTS * n_f, N_BELLOWS))
        object.__setattr__(self, "_offsets", offsets.reshape(-1))
        object.__setattr__(self, "_n_facets", n_f)
        # per segment: its rows of the system (the padding excluded), its hull, its first length
        object.__setattr__(self, "_segment_rows", tuple((i * n_f, i * n_f + len(h.offsets), h, 3 * i) for i, h in enumerate(hulls)))

    @property
    def hulls(self) -> tuple[SegmentHull, SegmentHull, SegmentHull]:
        return self._hulls  # type: ignore[attr-defined]

    @classmethod
    def load(cls, path: str | Path | None = None) -> "ActuationRanges":
        """Read a range data file (default: the packaged ``models/ranges.json``)."""
        path = ranges_path() if path is None else Path(path)
        try:
            data = json.loads(path.read_text())
            segs = data["segments"]
            pressures = [s["pressure_bar"] for s in segs]
            lengths = [s["length_m"] for s in segs]
        except FileNotFoundError:
            raise ValueError(f"range data file not found: {path}") from None
        except (json.JSONDecodeError, UnicodeDecodeError, KeyError, TypeError) as exc:
            raise ValueError(f"range data file {path} is malformed: {exc!r}") from None
        try:
            return cls(np.array(pressures, dtype=float), np.array(lengths, dtype=float), str(data.get("source", "")))
        except (TypeError, ValueError) as exc:  # the values themselves: strings, NaN, wrong shapes, a flat hull
            raise ValueError(f"range data file {path} has bad values: {exc}") from None

    def to_json(self, command: str) -> str:
        """Serialise in the range data file format; ``command`` records how it was produced."""
        return json.dumps(
            {
                "source": self.source,
                "command": command,
                "combination_order": COMBINATIONS.astype(int).tolist(),
                "segments": [
                    {"pressure_bar": self.pressures[i].tolist(), "length_m": np.round(self.lengths[i], 7).tolist()}
                    for i in range(N_SEGMENTS)
                ],
            },
            indent=1,
        )

    def contains(self, q: ArrayLike) -> NDArray[np.bool_]:
        """(..., 9) lengths [m] -> (...,) True where q is in Q."""
        q = as_array(q, "q", N_BELLOWS)
        segs = q.reshape(q.shape[:-1] + (N_SEGMENTS, BELLOWS_PER_SEGMENT))
        return np.all(np.stack([h.contains(segs[..., i, :]) for i, h in enumerate(self.hulls)], -1), -1)

    def project(self, q_star: ArrayLike) -> NDArray[np.float64]:
        """c(q*) of Sec. V-A: the Euclidean nearest point of Q, (..., 9) -> (..., 9) [m].

        Q is a product of per-segment sets, so the nearest point is the per-segment nearest point.
        """
        q = as_array(q_star, "q_star", N_BELLOWS)
        if q.ndim == 1:  # one command per sample in a learning loop: skip the batch machinery
            out = self.project_one(q)
            return out.copy() if out is q else out
        flat = q.reshape(-1, N_SEGMENTS, BELLOWS_PER_SEGMENT)
        out = np.stack([h.project(flat[:, i, :]) for i, h in enumerate(self.hulls)], axis=1)
        return out.reshape(q.shape)

    def project_one(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """:meth:`project` for one finite posture (9,), unchecked: one product tests all facets and
        only segments outside their hull are projected. Returns ``q`` itself (no copy) when q is in Q."""
        out = self.project_one_floats(q)
        return q if out is None else np.array(out)

    def project_one_floats(self, q: NDArray[np.float64]) -> list[float] | None:
        """:meth:`project_one` as 9 floats, or None when q is in Q (a plant's per-sample path goes on to the
        kinematics in floats)."""
        d = (self._facets @ q - self._offsets).tolist()  # type: ignore[attr-defined]
        out = None
        for a, b, h, j in self._segment_rows:  # type: ignore[attr-defined]
            row = d[a:b]
            worst = max(row)
            if worst > _TOL:
                if out is None:
                    out = q.tolist()
                out[j : j + 3] = h._project_outside_floats(q[j : j + 3], out[j : j + 3], row, worst)
        return out

    def bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Per-bellow min and max length over the hull vertices, each (9,) [m]."""
        return self.lengths.min(axis=1).reshape(-1), self.lengths.max(axis=1).reshape(-1)

    def sample(self, n: int, rng: np.random.Generator) -> NDArray[np.float64]:
        """n postures drawn uniformly from Q (rejection sampling in the bounding box), (n, 9) [m]."""
        lo, hi = self.bounds()
        out = np.empty((0, N_BELLOWS))
        while len(out) < n:
            cand = rng.uniform(lo, hi, size=(max(4 * n, 64), N_BELLOWS))
            out = np.concatenate([out, cand[self.contains(cand)]])
        return out[:n]


def provisional_ranges(geometry: BHAGeometry = BHAGeometry()) -> ActuationRanges:
    """The paper-based provisional estimate (before the twin measures its own ranges).

    Segment 3: the 5 published rows of Table I "before". The 3 unpublished two-bellow rows are
    filled by multilinear interpolation in the pressures with equal pairwise interaction and no
    three-way interaction: l(S) = l0 + sum_{j in S} D_j + r/3, where D_j are the single-bellow
    changes and r = l(111) - (l0 + D1 + D2 + D3) the measured non-additivity.
    Segments 1, 2: no table is published; we take segment 3's table (same bellow type) with the
    three bellows' values averaged per role (pressurised / not), removing segment 3's individual
    wear, which the paper attributes to use (Sec. II-C).
    """
    l0 = np.array(TABLE1_BEFORE[(0, 0, 0)])
    D = [np.array(TABLE1_BEFORE[tuple(int(j == k) for j in range(3))]) - l0 for k in range(3)]
    r = np.array(TABLE1_BEFORE[(1, 1, 1)]) - (l0 + D[0] + D[1] + D[2])
    seg3 = []
    for combo in COMBINATIONS.astype(int):
        key = tuple(int(c) for c in combo)
        if key in TABLE1_BEFORE:
            seg3.append(TABLE1_BEFORE[key])
        else:
            seg3.append(l0 + sum(D[j] for j in range(3) if combo[j]) + r / 3.0)
    seg3 = np.array(seg3)
    # Role-averaged table: entry (combo, bellow) depends only on whether that bellow is pressurised
    # and how many are; average over all entries of the same role.
    sym = np.empty_like(seg3)
    for i, combo in enumerate(COMBINATIONS):
        n = int(combo.sum())
        for b in range(3):
            same = [(k, c) for k, cmb in enumerate(COMBINATIONS) for c in range(3) if cmb.sum() == n and cmb[c] == combo[b]]
            sym[i, b] = np.mean([seg3[k, c] for k, c in same])
    pmax = np.array(geometry.pressure_max)
    pressures = np.stack([COMBINATIONS * pmax[i] for i in range(N_SEGMENTS)])
    return ActuationRanges(
        pressures,
        np.stack([sym, sym, seg3]),
        source="provisional: segment 3 = Table I 'before' (3 two-bellow rows interpolated); "
        "segments 1-2 = segment 3 role-averaged (bha.twin.ranges.provisional_ranges)",
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Write the range data file models/ranges.json.")
    parser.add_argument("--provisional", action="store_true", help="write the paper-based provisional estimate")
    parser.add_argument("--out", type=Path, default=None, help="output path (default: the packaged file)")
    args = parser.parse_args(argv)
    if not args.provisional:
        parser.error("nothing to do: pass --provisional (the twin's measurement: `bha validate table1 --plant twin --write-ranges`)")
    out = args.out or ranges_path()
    text = provisional_ranges().to_json("python -m bha.twin.ranges --provisional")
    from bha.io import atomic_write_text

    atomic_write_text(out, text + "\n")
    print(out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
