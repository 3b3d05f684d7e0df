"""Workspace coordinates psi and the target set X* (Sec. II-D, Fig. 4).

psi transform (Sec. II-D)::

    psi(x) = (sgn(x3) * ||x||, angle(x, u1), angle(x, u2))

with u1, u2 the unit vectors of the first two axes. The first component is radial [m], the other
two are angles [rad]. The inverse (for x3 != 0) is x1 = |r| cos a1, x2 = |r| cos a2,
x3 = sgn(r) sqrt(r^2 - x1^2 - x2^2).

Target set X* (Fig. 4): the side view is a grid of 3 radial layers x 8 vertices (4 polar angles on
each side of the vertical axis, evenly spaced across the axis with no vertex on it, so polar angles
theta_j = (j - 1/2) * theta_max / 3.5, j = 1..4); rotating it to 5 angles 0, 36, ..., 144 deg gives
K = 3 x 4 x 10 = 120 vertices on 3 spherical layers x 4 rings x 10 azimuths (36 deg apart).
The volume enclosed by the grid is {r_1 <= ||x|| <= r_3, polar angle <= theta_4}; its image in psi
is (nearly) a cylinder, so straight psi paths between targets stay inside (Sec. II-D).

How the radii and polar angles are chosen (:func:`derive_grid_spec`): from effector positions a
plant actually reached (e.g. random postures projected onto the actuation ranges), binned by polar
angle and azimuth; for a candidate outer polar angle theta_4, the admissible radial interval is the
intersection over all bins inside theta_4 of [quantile_lo, quantile_hi] of the reached radii. The
theta_4 whose enclosed volume (r_3^3 - r_1^3)(1 - cos theta_4) is largest wins, and a safety margin
shrinks the radial interval and theta_4 so that every vertex lies strictly inside what was reached.
The result is a function of the reached samples, hence of the plant and its ranges, never
hard-coded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

N_LAYERS = 3  # radial layers of the side grid, Fig. 4(a)
N_RINGS = 4  # polar angles per side of the axis, Fig. 4(a): 8 vertices per layer
N_AZIMUTHS = 10  # 5 rotations of the side grid x 2 sides of the axis, Fig. 4(b)


def _as_points(x: ArrayLike, name: str) -> NDArray[np.float64]:
    try:
        arr = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: cannot be converted to a float array ({exc})") from None
    if arr.ndim == 0 or arr.shape[-1] != 3:
        raise ValueError(f"{name}: expected shape (..., 3), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: contains NaN or inf")
    return arr


def psi(x: ArrayLike) -> NDArray[np.float64]:
    """The psi transform of Sec. II-D.

    Args:
        x: (..., 3) Cartesian positions [m], x != 0.
    Returns:
        (..., 3): (sgn(x3) ||x|| [m], angle(x, u1) [rad], angle(x, u2) [rad]).
    """
    x = _as_points(x, "x")
    r = np.sqrt(np.sum(x * x, axis=-1))
    if np.any(r <= 0.0):
        raise ValueError("x: psi is undefined at the origin")
    out = np.empty(x.shape)
    out[..., 0] = np.where(x[..., 2] < 0.0, -r, r)
    out[..., 1] = np.arccos(np.clip(x[..., 0] / r, -1.0, 1.0))
    out[..., 2] = np.arccos(np.clip(x[..., 1] / r, -1.0, 1.0))
    return out


def psi_inverse(p: ArrayLike) -> NDArray[np.float64]:
    """Inverse of :func:`psi` (Sec. II-D).

    Args:
        p: (..., 3) psi coordinates (signed radius [m], angle to u1 [rad], angle to u2 [rad]).
    Returns:
        (..., 3) Cartesian positions [m]. Angle pairs with cos^2 a1 + cos^2 a2 > 1 (outside the image
        of psi) are mapped onto the horizontal plane (x3 = 0).
    """
    p = _as_points(p, "p")
    r = np.abs(p[..., 0])
    x = np.empty(p.shape)
    x[..., 0] = r * np.cos(p[..., 1])
    x[..., 1] = r * np.cos(p[..., 2])
    h2 = np.maximum(r * r - x[..., 0] ** 2 - x[..., 1] ** 2, 0.0)
    x[..., 2] = np.where(p[..., 0] < 0.0, -1.0, 1.0) * np.sqrt(h2)
    return x


def spherical(x: ArrayLike) -> NDArray[np.float64]:
    """(radius [m], polar angle from +x3 [rad], azimuth atan2(x2, x1) [rad]) of x (..., 3)."""
    x = _as_points(x, "x")
    r = np.sqrt(np.sum(x * x, axis=-1))
    theta = np.arccos(np.clip(x[..., 2] / np.where(r > 0, r, 1.0), -1.0, 1.0))
    phi = np.arctan2(x[..., 1], x[..., 0])
    return np.stack([r, theta, phi], axis=-1)


def from_spherical(r: ArrayLike, theta: ArrayLike, phi: ArrayLike) -> NDArray[np.float64]:
    """Cartesian points (..., 3) [m] from radius [m], polar angle [rad] and azimuth [rad] (broadcast)."""
    r, theta, phi = np.broadcast_arrays(*(np.asarray(v, dtype=np.float64) for v in (r, theta, phi)))
    st = np.sin(theta)
    return np.stack([r * st * np.cos(phi), r * st * np.sin(phi), r * np.cos(theta)], axis=-1)


@dataclass(frozen=True)
class GridSpec:
    """Radii and polar angles of the target grid X* (Fig. 4).

    Attributes:
        radii: (3,) layer radii r_1 < r_2 < r_3 [m] (r_2 is the central layer).
        polar: (4,) ring polar angles from the +x3 axis, 0 < theta_1 < ... < theta_4 [rad].
        azimuth0: azimuth of the first of the 10 half-planes [rad]; the others follow at 36 deg.
    """

    radii: tuple[float, float, float]
    polar: tuple[float, float, float, float]
    azimuth0: float = 0.0

    def __post_init__(self) -> None:
        r = np.asarray(self.radii, dtype=np.float64)
        th = np.asarray(self.polar, dtype=np.float64)
        if r.shape != (N_LAYERS,) or not np.all(np.isfinite(r)) or np.any(r <= 0) or np.any(np.diff(r) <= 0):
            raise ValueError(f"radii: need {N_LAYERS} increasing positive radii [m], got {self.radii}")
        if th.shape != (N_RINGS,) or not np.all(np.isfinite(th)) or th[0] <= 0 or th[-1] >= np.pi / 2 or np.any(np.diff(th) <= 0):
            raise ValueError(f"polar: need {N_RINGS} increasing angles in (0, pi/2) [rad], got {self.polar}")
        if not np.isfinite(self.azimuth0):
            raise ValueError(f"azimuth0: must be finite, got {self.azimuth0}")

    @staticmethod
    def from_extent(r_min: float, r_max: float, theta_max: float, azimuth0: float = 0.0) -> "GridSpec":
        """Grid with 3 evenly spaced layers in [r_min, r_max] and 4 rings up to theta_max.

        The 8 side-view vertices of a layer are evenly spaced across the axis (Fig. 4a), so the
        ring angles are (j - 1/2) theta_max / 3.5 for j = 1..4 (theta_4 = theta_max).
        """
        if not (np.isfinite(r_min) and np.isfinite(r_max) and 0 < r_min < r_max):
            raise ValueError(f"r_min, r_max: need 0 < r_min < r_max, got {r_min}, {r_max}")
        if not (np.isfinite(theta_max) and 0 < theta_max < np.pi / 2):
            raise ValueError(f"theta_max: need 0 < theta_max < pi/2, got {theta_max}")
        radii = tuple(float(v) for v in np.linspace(r_min, r_max, N_LAYERS))
        polar = tuple(float(v) for v in (np.arange(1, N_RINGS + 1) - 0.5) * theta_max / (N_RINGS - 0.5))
        return GridSpec(radii=radii, polar=polar, azimuth0=float(azimuth0))  # type: ignore[arg-type]

    @property
    def r_min(self) -> float:
        return float(self.radii[0])

    @property
    def r_max(self) -> float:
        return float(self.radii[-1])

    @property
    def theta_max(self) -> float:
        return float(self.polar[-1])

    def to_dict(self) -> dict[str, object]:
        return {"radii": list(self.radii), "polar": list(self.polar), "azimuth0": self.azimuth0}

    @staticmethod
    def from_dict(d: dict[str, object]) -> "GridSpec":
        return GridSpec(radii=tuple(d["radii"]), polar=tuple(d["polar"]), azimuth0=float(d.get("azimuth0", 0.0)))  # type: ignore[arg-type]


def target_grid(spec: GridSpec) -> NDArray[np.float64]:
    """The K = 120 Cartesian targets X* of Fig. 4.

    Returns:
        (120, 3) [m], ordered layer-major: index = (layer * 4 + ring) * 10 + azimuth.
    """
    r = np.asarray(spec.radii)[:, None, None]
    th = np.asarray(spec.polar)[None, :, None]
    ph = spec.azimuth0 + np.arange(N_AZIMUTHS)[None, None, :] * (2 * np.pi / N_AZIMUTHS)
    return from_spherical(r, th, ph).reshape(-1, 3)


def grid_layer(spec: GridSpec) -> NDArray[np.int64]:
    """Layer index (0 bottom/inner, 1 central, 2 top/outer) of each of the 120 targets, shape (120,)."""
    return np.repeat(np.arange(N_LAYERS), N_RINGS * N_AZIMUTHS)


def sample_targets(spec: GridSpec, n: int, rng: np.random.Generator) -> NDArray[np.float64]:
    """Uniform random targets in the volume enclosed by the grid (for held-out evaluation).

    Uniform in volume: r^3 uniform in [r_1^3, r_3^3], cos(theta) uniform in [cos theta_4, 1],
    azimuth uniform.

    Returns:
        (n, 3) [m].
    """
    if int(n) != n or n < 1:
        raise ValueError(f"n: need a positive integer, got {n}")
    if not isinstance(rng, np.random.Generator):
        raise ValueError("rng: need a numpy.random.Generator")
    n = int(n)
    r = np.cbrt(rng.uniform(spec.r_min**3, spec.r_max**3, n))
    ct = rng.uniform(np.cos(spec.theta_max), 1.0, n)
    ph = rng.uniform(-np.pi, np.pi, n)
    return from_spherical(r, np.arccos(ct), ph)


def derive_grid_spec(
    reached: ArrayLike,
    *,
    n_polar_bins: int = 24,
    n_azimuth_bins: int = 10,
    quantile: float = 0.02,
    min_count: int = 20,
    margin: float = 0.1,
) -> GridSpec:
    """Derive the grid's radii and polar angles from effector positions a plant reached.

    Args:
        reached: (N, 3) effector positions [m] observed on the plant (e.g. random postures projected
            onto its actuation ranges, or babbling data), N large (>= a few thousand).
        n_polar_bins: polar-angle bins between 0 and the largest reached polar angle.
        n_azimuth_bins: azimuth sectors; every sector must be reachable at every accepted polar bin.
        quantile: radii below the ``quantile`` and above the ``1 - quantile`` quantile of a bin are
            treated as not reliably reachable.
        min_count: a bin with fewer samples counts as unreachable.
        margin: fraction by which the admissible radial interval (each side) and theta_max shrink.
    Returns:
        The :class:`GridSpec` maximising the enclosed volume (r_3^3 - r_1^3)(1 - cos theta_4).
    """
    x = _as_points(reached, "reached")
    if x.ndim != 2 or x.shape[0] < min_count:
        raise ValueError(f"reached: need (N, 3) with N >= {min_count}, got {x.shape}")
    if not 0.0 <= quantile < 0.5:
        raise ValueError(f"quantile: need 0 <= quantile < 0.5, got {quantile}")
    if not 0.0 <= margin < 0.5:
        raise ValueError(f"margin: need 0 <= margin < 0.5, got {margin}")
    if n_polar_bins < 2 or n_azimuth_bins < 1 or min_count < 1:
        raise ValueError("n_polar_bins, n_azimuth_bins, min_count: need >= 2, >= 1, >= 1")
    s = spherical(x)
    r, th, ph = s[:, 0], s[:, 1], s[:, 2]
    keep = (r > 0) & (th < np.pi / 2)
    r, th, ph = r[keep], th[keep], ph[keep]
    edges = np.linspace(0.0, float(th.max()), n_polar_bins + 1)
    ti = np.clip(np.searchsorted(edges, th, side="right") - 1, 0, n_polar_bins - 1)
    ai = np.clip(((ph + np.pi) / (2 * np.pi) * n_azimuth_bins).astype(int), 0, n_azimuth_bins - 1)
    lo = np.full((n_polar_bins, n_azimuth_bins), np.inf)
    hi = np.full((n_polar_bins, n_azimuth_bins), -np.inf)
    for i in range(n_polar_bins):
        for j in range(n_azimuth_bins):
            rr = r[(ti == i) & (ai == j)]
            if rr.size >= min_count:
                lo[i, j], hi[i, j] = np.quantile(rr, [quantile, 1.0 - quantile])
    # The innermost bins are nearly degenerate cones; the axis region is reached whenever its
    # neighbours are, so bins whose azimuth sectors are empty near the axis are filled from bin 1.
    best: tuple[float, float, float, float] | None = None
    r_lo, r_hi = -np.inf, np.inf
    for i in range(n_polar_bins):
        row_lo, row_hi = lo[i], hi[i]
        if i == 0 and not np.all(np.isfinite(row_lo)):
            continue
        if not np.all(np.isfinite(row_lo)):
            break
        r_lo, r_hi = max(r_lo, float(row_lo.max())), min(r_hi, float(row_hi.min()))
        if r_hi <= r_lo:
            break
        theta = float(edges[i + 1])
        vol = (r_hi**3 - r_lo**3) * (1.0 - np.cos(theta))
        if best is None or vol > best[0]:
            best = (vol, r_lo, r_hi, theta)
    if best is None:
        raise ValueError("reached: no polar-angle range is reachable at every azimuth; more samples needed")
    _, r_lo, r_hi, theta = best
    span = r_hi - r_lo
    return GridSpec.from_extent(r_lo + margin * span, r_hi - margin * span, (1.0 - margin) * theta)


def psi_point(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """:func:`psi` for a single finite point x (3,), without validation (hot loop of goal babbling)."""
    x0, x1, x2 = x.tolist() if isinstance(x, np.ndarray) else map(float, x)
    r = (x0 * x0 + x1 * x1 + x2 * x2) ** 0.5
    if r <= 0.0:
        raise ValueError("x: psi is undefined at the origin")
    c1 = min(1.0, max(-1.0, x0 / r))
    c2 = min(1.0, max(-1.0, x1 / r))
    return np.array([-r if x2 < 0.0 else r, math.acos(c1), math.acos(c2)])
