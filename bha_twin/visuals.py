"""What the twin looks like (visual geoms only: no mass, no collision, no force).

Each chamber of each link is drawn as its corrugated sector (bha.twin.section: between the core and the
folds' crests, the folds at their pitch), so the trunk shows the BHA's three lobes per segment; the
wrist as its ball and three small bellows; the FinGripper as three fin-ray fingers (two bands meeting
at the tip, [festo]) round the palm.
"""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray

from bha.twin.geometry import BHAGeometry
from bha.twin.potentiometers import bellow_name
from bha.twin.section import taper_slope

BELLOW_RGBA = [0.92, 0.92, 0.88, 1.0]  # white polyamide
WEB_RGBA = [0.86, 0.86, 0.82, 1.0]
FIN_RGBA = [0.15, 0.35, 0.75, 1.0]
ARC_POINTS = 10


def _prism_faces(rings: int, ring: int) -> list[int]:
    """Triangles of a closed tube of ``rings`` rings of ``ring`` points each (a closed polygon per ring),
    capped at both ends, outward for counter-clockwise rings stacked upwards."""
    faces: list[int] = []
    for k in range(rings - 1):
        a, b = k * ring, (k + 1) * ring
        for i in range(ring):
            i2 = (i + 1) % ring
            faces += [a + i, a + i2, b + i2, a + i, b + i2, b + i]
    top, bottom = (rings - 1) * ring, 0
    for i in range(1, ring - 1):  # fans (the sector rings are star-shaped from their first point)
        faces += [bottom, bottom + i + 1, bottom + i]
        faces += [top, top + i, top + i + 1]
    return faces


def _add_mesh(spec: mujoco.MjSpec, name: str, vert: NDArray[np.float64], faces: list[int]) -> None:
    mesh = spec.add_mesh(name=name)
    mesh.uservert = vert.ravel().tolist()
    mesh.userface = faces


def sector_rings(core: float, outer: NDArray[np.float64], angle: NDArray[np.float64], az: float, z: NDArray[np.float64]) -> NDArray[np.float64]:
    """(len(z), ring, 3) vertices of a sector's outline at each height: the core arc, then the outer arc
    (counter-clockwise seen from above)."""
    rings = []
    for r, th, zz in zip(outer, angle, z):
        a = az + np.linspace(-0.5 * th, 0.5 * th, ARC_POINTS)
        inner = np.stack([core * np.cos(a[::-1]), core * np.sin(a[::-1])], axis=-1)
        out = np.stack([r * np.cos(a), r * np.sin(a)], axis=-1)
        pts = np.concatenate([inner, out])
        rings.append(np.column_stack([pts, np.full(len(pts), zz)]))
    return np.array(rings)


def add_chamber_shapes(spec: mujoco.MjSpec, disc: mujoco.MjsBody, config, geometry: BHAGeometry, s: int, j: int, lay) -> None:  # noqa: ANN001
    """The three chambers of link j of segment s as corrugated sectors on the link's disc (its frame's
    origin is the link's top plate; the link spans -h..0)."""
    from bha.twin.section import chamber_section

    g, sec = config.scale, config.params.section
    h = lay.height / lay.n
    pitch = g * sec.fold_pitch
    z = np.linspace(-h, 0.0, max(3, int(round(2 * h / pitch)) + 1))
    slope = taper_slope(sec) if config.has("taper") else 0.0
    zs = (j * h + h + z) - 0.5 * lay.height  # height from mid-segment
    cs = chamber_section(sec, (g * geometry.bellow_radius[s] - slope * zs) / g)
    crest = g * cs.outer_radius
    depth = g * sec.fold_depth * (np.arange(len(z)) % 2)  # crest, root, crest, ...
    for i, az in enumerate(geometry.bellow_azimuth):
        name = f"{bellow_name(s, i)}_link{j + 1}"
        rings = sector_rings(g * cs.core_radius, crest - depth, cs.angle, az, z)
        _add_mesh(spec, name, rings.reshape(-1, 3), _prism_faces(len(z), rings.shape[1]))
        disc.add_geom(name=f"{name}_shape", type=mujoco.mjtGeom.mjGEOM_MESH, meshname=name, mass=0, rgba=BELLOW_RGBA, group=1)


def add_gripper(spec: mujoco.MjSpec, wrist: mujoco.MjsBody, g: float, wp, palm_z: float) -> None:  # noqa: ANN001 - WristParams
    """The ball, the hand axis' three bellows from segment 3's top plate to the gripper's base, and the
    FinGripper's three fin-ray fingers converging on the palm (``palm_z`` above the ball)."""
    wrist.add_geom(name="wrist_ball", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.022 * g], mass=0, rgba=[0.6, 0.6, 0.6, 1], group=1)
    z0, z1 = -wp.ball_height + 0.004, 0.045  # [m] the wrist's bellows, from the top plate to the gripper's base
    folds = max(3, int(round((z1 - z0) / 0.012)))
    for k, a in enumerate((0.0, 2 * np.pi / 3, 4 * np.pi / 3)):
        x, y = g * wp.bellow_radius * np.cos(a), g * wp.bellow_radius * np.sin(a)
        for f in range(folds):  # a corrugated little bellow
            wrist.add_geom(name=f"wrist_bellow{k + 1}_{f + 1}", type=mujoco.mjtGeom.mjGEOM_ELLIPSOID,
                           size=[0.5 * g * wp.bellow_diameter, 0.5 * g * wp.bellow_diameter, 0.5 * g * (z1 - z0) / folds],
                           pos=[x, y, g * (z0 + (f + 0.5) * (z1 - z0) / folds)], mass=0, rgba=BELLOW_RGBA, group=1)
    base_z = g * (z1 + 0.010)
    wrist.add_geom(name="gripper_base", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[(wp.bellow_radius + 0.5 * wp.bellow_diameter) * g, 0.010 * g],
                   pos=[0, 0, base_z], mass=0, rgba=[0.7, 0.7, 0.68, 1], group=1)
    length = palm_z + 0.015 * g - base_z  # the fins' tips meet just beyond the palm
    for k, a in enumerate((np.pi / 3, np.pi, 5 * np.pi / 3)):
        c, s_ = np.cos(a), np.sin(a)
        # a fin ray: a triangle, broad on the gripper's base, its two bands meeting at the tip
        outline = np.array([[0.016 * g, 0.0], [0.052 * g, 0.0], [0.020 * g, length], [0.016 * g, length]])  # (radius, height)
        t = 0.004 * g
        verts = np.array([[r * c - side * s_, r * s_ + side * c, base_z + zz] for side in (-t, t) for r, zz in outline])
        _add_mesh(spec, f"fin{k + 1}", verts, _prism_faces(2, len(outline)))
        wrist.add_geom(name=f"fin{k + 1}", type=mujoco.mjtGeom.mjGEOM_MESH, meshname=f"fin{k + 1}", mass=0, rgba=FIN_RGBA, group=1)
        wrist.add_geom(name=f"fin{k + 1}_band", type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[0.003 * g, 0, 0],
                       fromto=[0.052 * g * c, 0.052 * g * s_, base_z, 0.020 * g * c, 0.020 * g * s_, base_z + length],
                       mass=0, rgba=[0.9, 0.9, 0.9, 1], group=1)
