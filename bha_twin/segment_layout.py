"""The layout of a segment in the model (bha.twin.model_builder): its links, and at each plate and
link the section's radii, areas and perimeters (bha.twin.section), tapering along the segment.

Per link j (pivot at mid-link height z_j): the chamber pushes with p A(z_j) at the centroid radius
r_F(z_j) (a pressurised conical chamber carries p A(z) in its wall at every height), and the walls,
stiffer in proportion to their perimeter P(z_j), resist at the wall radius r_W(z_j). The cables run at
the cable radius b(z), the CC model's b at mid-segment. Without ``taper`` every height has the
mid-segment section; without ``stiffness_profile`` the loads and stiffnesses are the mid-segment ones
on every link (the radii still taper).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from bha.twin.geometry import BELLOWS_PER_SEGMENT, BHAGeometry
from bha.twin.section import ChamberSection, chamber_section, taper_slope
from bha.twin.twin_params import ModelConfig

KV_MASS_SHARE = 0.01  # share of a segment's mass on each mid-segment body (shear, viscoelastic branches) [1]


@dataclass(frozen=True)
class SegmentLayout:
    """Where a segment's elements sit, at the scale of the variant (lengths [m], areas [m^2])."""

    height: float  # segment height at home (all joints at 0)
    n: int  # links
    cable_radius: NDArray[np.float64]  # (n + 1,) the cables' radius on each plate
    force_radius: NDArray[np.float64]  # (n + 1,) the chambers' centroid on each plate (drawn shapes, chords)
    link_force_radius: NDArray[np.float64]  # (n,) centroid radius at each link's pivot
    link_wall_radius: NDArray[np.float64]  # (n,) wall radius at each link's pivot
    link_area: NDArray[np.float64]  # (n,) chamber area at each link's pivot (the load p A)
    link_perimeter: NDArray[np.float64]  # (n,) chamber perimeter at each link's pivot (the wall stiffness)
    mid: ChamberSection  # the mid-segment section (creep, shear, the chamber's volume per length)

    @property
    def area(self) -> float:
        """Mean chamber area over the links [m^2]: the chamber's volume per unit length."""
        return float(self.link_area.mean())


def layout(config: ModelConfig, geometry: BHAGeometry, segment: int) -> SegmentLayout:
    """The layout of ``segment`` (0-based) for ``config`` (taper and stiffness-profile switches)."""
    g = config.scale
    sec = config.params.section
    height = g * geometry.home_lengths[3 * segment]
    n = config.n_discs
    z = np.linspace(0.0, height, n + 1)
    zm = (np.arange(n) + 0.5) * height / n
    slope = taper_slope(sec) if config.has("taper") else 0.0
    b = g * geometry.bellow_radius[segment]  # the CC model's radius: the cables' at mid-segment

    def at(zz: NDArray[np.float64]) -> ChamberSection:
        # the section of the full-size trunk at the unscaled cable radius, then scaled
        cs = chamber_section(sec, (b - slope * (zz - 0.5 * height)) / g)
        return replace(cs, **{k: g * getattr(cs, k) for k in ("outer_radius", "radius", "force_radius", "wall_radius", "perimeter")},
                       core_radius=g * cs.core_radius, area=g**2 * cs.area)

    plates, links, mid = at(z), at(zm), at(np.array(0.5 * height))
    profile = config.has("stiffness_profile")
    ones = np.ones(n)
    return SegmentLayout(
        height=height,
        n=n,
        cable_radius=b - slope * (z - 0.5 * height),
        force_radius=plates.force_radius,
        link_force_radius=links.force_radius,
        link_wall_radius=links.wall_radius,
        link_area=links.area if profile else float(mid.area) * ones,
        link_perimeter=links.perimeter if profile else float(mid.perimeter) * ones,
        mid=mid,
    )


def link_weights(lay: SegmentLayout) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Relative stiffness of each link (n,): of a chamber's walls (their perimeter) and of the segment in
    torsion (perimeter x r_W^2), normalised to mean compliance 1 so that a chamber's series stiffness is
    the calibrated whole-segment value."""
    ax = lay.link_perimeter / lay.link_perimeter.mean()
    tw = ax * (lay.link_wall_radius / lay.link_wall_radius.mean()) ** 2

    def normalise(w: NDArray[np.float64]) -> NDArray[np.float64]:
        return w * np.mean(1.0 / w)

    return normalise(ax), normalise(tw)


def plate_offsets(radius: float | NDArray[np.float64], geometry: BHAGeometry) -> NDArray[np.float64]:
    """(..., 3, 2) plate-plane positions of the three chambers' lines at ``radius`` [m]."""
    az = np.asarray(geometry.bellow_azimuth)
    r = np.asarray(radius, dtype=np.float64)[..., None]
    return np.stack([r * np.cos(az), r * np.sin(az)], axis=-1)


def cable_offset(config: ModelConfig, geometry: BHAGeometry, radius: float, bellow: int, cable: int) -> NDArray[np.float64]:
    """(2,) position of cable ``cable`` (0-based: top of segment cable + 1) of bundle ``bellow`` on a plate."""
    az = geometry.bellow_azimuth[bellow]
    spacing = config.scale * config.params.structure.cable_spacing if config.has("cable_path") else 0.0
    t = (cable - 1) * spacing
    return np.array([radius * np.cos(az) - t * np.sin(az), radius * np.sin(az) + t * np.cos(az)])


def line_jacobians(radius: NDArray[np.float64], geometry: BHAGeometry) -> NDArray[np.float64]:
    """(n, 3, 3) d(length of each chamber's line at ``radius`` (n,))/d(slide, hinge x, hinge y) of each
    link, linearised at its pivot: a point (x, y) of the plate above a pivot rises by y alpha - x beta."""
    az = np.asarray(geometry.bellow_azimuth)
    r = np.asarray(radius, dtype=np.float64)[:, None]
    return np.stack([np.ones((len(r), BELLOWS_PER_SEGMENT)), r * np.sin(az), -r * np.cos(az)], axis=-1)


def line_length(lay: SegmentLayout) -> float:
    """Length of every fixed-tendon line of the segment (walls, stops, chambers) with all joints at 0: the
    segment's height (the lines' tendon values are their lengths minus it; the chords' tilt at the taper,
    under 0.2 % of a link, is part of the calibrated rest lengths) [m]."""
    return lay.height
