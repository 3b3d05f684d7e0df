"""The trunk's cross-section and what follows from it: chamber areas, lines of force, wall lines,
perimeters, and the mass budget.

A segment's section at height z is three chambers, each a sector of the corrugated section
([festo]: each bellow covers about a third of the circumference), between the central core and the
outer folds::

    outer radius      R_o(z) = b(z) - cable_clearance      b(z): the cable radius, the CC model's b at
                                                         mid-segment, narrowing at tan(taper) [festo]
    effective radius  R = R_o - fold_depth / 2         a bellow's pressure acts to mid-fold depth
    sector angle      theta = 2 pi / 3 - web_width / R
    area              A = theta / 2 (R^2 - r_c^2)            r_c: core radius
    line of force     r_F = 4 sin(theta / 2) / (3 theta) (R^3 - r_c^3) / (R^2 - r_c^2)   (the sector's centroid)
    wall perimeter    P = theta (R + r_c) + 2 (R - r_c)      (outer and inner arc, two side walls)
    wall line         r_W^2 = (theta R^3 + 2 (R^3 - r_c^3) / 3 + theta r_c^3) / P

The pressure pushes at the centroid r_F; the walls, whose stiffness is spread evenly over their
perimeter, resist at r_W: three springs of stiffness k at r_W give the corrugated tube's bending
stiffness 3 k r_W^2 / 2 exactly (the walls' second moment about the trunk's axis). Arrays broadcast.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bha.twin.geometry import N_SEGMENTS, BHAGeometry


@dataclass(frozen=True)
class ChamberSection:
    """One chamber's section (all arrays broadcast over the heights asked for) [m, m^2]."""

    outer_radius: NDArray[np.float64]
    radius: NDArray[np.float64]  # effective (mid-fold) outer radius R
    core_radius: float
    angle: NDArray[np.float64]  # sector angle theta [rad]
    area: NDArray[np.float64]  # effective pressure area A
    force_radius: NDArray[np.float64]  # the centroid r_F: where the chamber's push acts
    perimeter: NDArray[np.float64]  # wall length P around the chamber
    wall_radius: NDArray[np.float64]  # r_W: where the walls' stiffness acts


def chamber_section(section, cable_radius: ArrayLike) -> ChamberSection:  # noqa: ANN001 - twin_params.SectionParams
    """The chamber's section where the cables run at ``cable_radius`` b [m] (ValueError if it does not fit)."""
    b = np.asarray(cable_radius, dtype=np.float64)
    ro = b - section.cable_clearance
    r = ro - 0.5 * section.fold_depth
    rc = section.core_radius
    if np.any(r <= rc + section.web_width):
        raise ValueError(f"section: the chambers do not fit (effective radius {np.min(r):.4f} m against a {rc:.4f} m core)")
    theta = 2.0 * np.pi / 3.0 - section.web_width / r
    area = 0.5 * theta * (r**2 - rc**2)
    force = 4.0 * np.sin(0.5 * theta) / (3.0 * theta) * (r**3 - rc**3) / (r**2 - rc**2)
    perimeter = theta * (r + rc) + 2.0 * (r - rc)
    wall = np.sqrt((theta * r**3 + 2.0 * (r**3 - rc**3) / 3.0 + theta * rc**3) / perimeter)
    return ChamberSection(ro, r, rc, theta, area, force, perimeter, wall)


def taper_slope(section) -> float:  # noqa: ANN001 - twin_params.SectionParams
    """d(radius)/dz of the section's envelope along a segment [1]."""
    return float(np.tan(np.radians(section.taper_deg)))


def fold_factor(section) -> float:  # noqa: ANN001 - twin_params.SectionParams
    """Developed wall length per unit axial length of the corrugation (V-shaped folds)."""
    return 2.0 * float(np.hypot(0.5 * section.fold_pitch, section.fold_depth)) / section.fold_pitch


def segment_masses(params, geometry: BHAGeometry = BHAGeometry()) -> NDArray[np.float64]:  # noqa: ANN001 - TwinParams
    """(3,) moving mass of each segment [kg]: its three chambers' walls (developed fold area x wall
    thickness x density, at the mid-segment section) and its top plate."""
    sec = params.section
    out = []
    for s in range(N_SEGMENTS):
        cs = chamber_section(sec, geometry.bellow_radius[s])
        wall_area = 3.0 * float(cs.perimeter) * fold_factor(sec) * geometry.home_lengths[3 * s]
        out.append(wall_area * sec.wall_thickness * sec.density + sec.plate_mass)
    return np.array(out)


def wrist_mass(params, geometry: BHAGeometry = BHAGeometry()) -> float:  # noqa: ANN001 - TwinParams
    """The wrist and gripper [kg]: the paper's total (ca. 1.8 kg, II) less the trunk's budget."""
    m = params.total_mass - float(segment_masses(params, geometry).sum())
    if m <= 0:
        raise ValueError(f"wrist mass: the trunk's budget ({params.total_mass - m:.3f} kg) exceeds the total {params.total_mass} kg")
    return m
