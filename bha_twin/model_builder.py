"""MjSpec generator of the BHA trunk model (models/bha.xml) and its variants.

Structure (per segment s = 1..3, bottom to top):

    parent plate ── seg{s}_disc1 ── ... ── seg{s}_creep ── ... ── seg{s}_disc{n}

each disc link with hinge x, hinge y (pivot at mid-link) and slide z (the elastic structure), and the
slow viscoelastic element ``seg{s}_creep`` (hinge x, hinge y, slide z, heavily damped) at mid-segment.

The top disc of segment s is the base plate of segment s + 1; the rigid ``wrist`` (ball-joint wrist and
three-finger gripper, not actuated in the paper) is fixed on top of segment 3 and carries the ``palm``
site ``effector_offset`` beyond the top along the segment axis (the motion-tracked point, Sec. II-A).

Each bellow ``seg{s}_b{i}`` is a spatial tendon through one site per plate at the geometry's azimuth
and radius; an actuator of the same name pushes along it with force = area * chamber pressure
(activation [bar], first-order lag of the commanded pressure ctrl [bar]). The tendon also carries the
soft end stops (spring with a dead-band [stop_min, stop_max]) and the dry friction of the bellow.
Cable potentiometers ``pot{k}_b{i}`` are tendons along bellow line i from the base to the top of segment
k (Sec. II-A); :mod:`bha_twin.twin` differences them into per-bellow lengths.

Run ``python -m bha_twin.model_builder`` to regenerate models/bha.xml (tests fail if it is stale).
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from numpy.typing import NDArray

from bha_twin.geometry import BELLOWS_PER_SEGMENT, N_SEGMENTS, BHAGeometry
from bha_twin.twin_params import PA_PER_BAR, ModelConfig, SegmentParams

MODELS_DIR = Path(__file__).resolve().parent.parent / "models"
BHA_XML = MODELS_DIR / "bha.xml"

_FRICTION_IMPEDANCE = 0.999  # solimp of the bellows' dry-friction rows [1] (0.9 default: friction creeps away)
_CREEP_MASS_SHARE = 0.02  # share of a segment's mass carried by its creep body (mid-segment plate) [1]
_HINGE = mujoco.mjtJoint.mjJNT_HINGE
_SLIDE = mujoco.mjtJoint.mjJNT_SLIDE


def bellow_name(segment: int, bellow: int) -> str:
    """Name of bellow ``bellow`` (0-based) of segment ``segment`` (0-based): 'seg3_b1' style."""
    return f"seg{segment + 1}_b{bellow + 1}"


def pot_name(segment: int, bellow: int) -> str:
    """Cable potentiometer from the base to the top of segment ``segment`` along bellow line ``bellow``."""
    return f"pot{segment + 1}_b{bellow + 1}"


BELLOW_NAMES = tuple(bellow_name(s, i) for s in range(N_SEGMENTS) for i in range(BELLOWS_PER_SEGMENT))
POT_NAMES = tuple(pot_name(s, i) for s in range(N_SEGMENTS) for i in range(BELLOWS_PER_SEGMENT))


@dataclass(frozen=True)
class _SegmentMechanics:
    """Per-joint numbers of one segment after scaling and distribution over the links."""

    k_link_stretch: float  # [N/m] per link slide
    k_link_bend: float  # [N m/rad] per link hinge
    k_creep_stretch: float  # [N/m]
    k_creep_bend: float  # [N m/rad]
    rest: NDArray[np.float64]  # (3,) total rest (L0 - q_home [m], alpha0 [rad], beta0 [rad])
    link_share: float  # compliance share of one link [1]
    creep_share: float  # compliance share of the creep element [1]


def length_jacobian(radius: float, geometry: BHAGeometry) -> NDArray[np.float64]:
    """d(l1, l2, l3)/d(L, alpha, beta) of a straight segment, (3, 3).

    alpha, beta: rotations about the plate's x and y axes [rad]; a point (x, y) of the top plate rises
    by y alpha - x beta.
    """
    az = np.asarray(geometry.bellow_azimuth)
    return np.stack([np.ones(3), radius * np.sin(az), -radius * np.cos(az)], axis=1)


def _mechanics(seg: SegmentParams, config: ModelConfig, geometry: BHAGeometry, radius: float, home: float) -> _SegmentMechanics:
    g, ks = config.scale, config.stiffness_scale
    n, f = config.n_discs, seg.creep_fraction
    k_ax = ks * seg.k_axial * g
    k_b = ks * seg.k_bend * g**3
    rest_l = g * np.asarray(seg.rest_length)
    L_alpha_beta = np.linalg.solve(length_jacobian(radius, geometry), rest_l)
    rest = np.array([L_alpha_beta[0] - home, L_alpha_beta[1], L_alpha_beta[2]])
    return _SegmentMechanics(
        k_link_stretch=n * k_ax / (1.0 - f),
        k_link_bend=n * k_b / (1.0 - f),
        k_creep_stretch=k_ax / f,
        k_creep_bend=k_b / f,
        rest=rest,
        link_share=(1.0 - f) / n,
        creep_share=f,
    )


def home_state(config: ModelConfig, geometry: BHAGeometry) -> tuple[NDArray, NDArray]:
    """Static equilibrium at the straight home posture q_home (analytic, see module docstring).

    In the straight posture every tendon force is parallel to the axis, so each joint of a segment
    carries the same bending moment and the axial force minus the weight above it.

    Returns:
        qpos (nq,) joint positions of the ``home`` keyframe; pressure (9,) chamber pressures [bar].
    """
    geo = geometry.scaled(config.scale)
    params = config.params
    n = config.n_discs
    grav = params.gravity if config.gravity else 0.0
    masses = [s.mass * config.scale**3 for s in params.segments]
    wrist = params.wrist_mass * config.scale**3
    qpos: list[float] = []
    pressure = np.zeros(N_SEGMENTS * BELLOWS_PER_SEGMENT)
    for s in range(N_SEGMENTS):
        seg = params.segments[s]
        mech = _mechanics(seg, config, geometry, geo.bellow_radius[s], geo.home_lengths[3 * s])
        above = sum(masses[s + 1 :]) + wrist
        # Weight above each joint: link j carries discs j..n, the mid-segment creep element discs m..n.
        md, mc = (1.0 - _CREEP_MASS_SHARE) * masses[s] / n, _CREEP_MASS_SHARE * masses[s]
        w_creep = grav * (above + md * (n - n // 2) + mc)
        w_links = [grav * (above + md * (n - j) + (mc if j < n // 2 else 0.0)) for j in range(n)]
        # Axial: sum_j (share_j rest + (N - w_j)/k_j) = 0 (total slide deflection zero at home).
        comp = [1.0 / mech.k_creep_stretch] + [1.0 / mech.k_link_stretch] * n
        loads = [w_creep] + w_links
        rest_total = mech.rest[0]
        N = (-rest_total + sum(w * c for w, c in zip(loads, comp))) / sum(comp)
        # Bending: moment M with share_j rest_j + M / k_j = 0 on every joint -> M = -K_total rest.
        k_b_total = 1.0 / (1.0 / mech.k_creep_bend + n / mech.k_link_bend)
        M = -k_b_total * mech.rest[1:]
        forces = np.linalg.solve(length_jacobian(geo.bellow_radius[s], geometry).T, np.array([N, M[0], M[1]]))
        area = np.asarray(seg.area) * config.scale**2
        pressure[3 * s : 3 * s + 3] = forces / (area * PA_PER_BAR)

        def joint_q(share: float, k_st: float, k_bd: float, w: float) -> list[float]:
            return [
                share * mech.rest[1] + M[0] / k_bd,
                share * mech.rest[2] + M[1] / k_bd,
                share * mech.rest[0] + (N - w) / k_st,
            ]

        m_creep = n // 2 + 1
        for j in range(n):
            if j + 1 == m_creep:
                qpos += joint_q(mech.creep_share, mech.k_creep_stretch, mech.k_creep_bend, w_creep)
            qpos += joint_q(mech.link_share, mech.k_link_stretch, mech.k_link_bend, w_links[j])
    return np.array(qpos), pressure


def build_spec(
    config: ModelConfig = ModelConfig(), geometry: BHAGeometry = BHAGeometry(), potentiometers: bool = True
) -> mujoco.MjSpec:
    """Build the trunk model as an MjSpec (robot only, no scene).

    Args:
        config: variant (disc count, scale gamma, stiffness multiplier, gravity, timestep, parameters).
        geometry: kinematic geometry (bellow radii/azimuths, effector offset, pressure limits, home).
        potentiometers: include the nine cable-potentiometer tendons + sensors (the committed XML does).
            Each cable runs through the same sites as the bellows below it, so its length is exactly
            the sum of those bellow tendons plus the rigid radial hops between plates; TwinPlant uses
            that identity (tested) and leaves the cables out, which saves ~25 % of the physics time.
    Returns:
        The spec; ``spec.compile()`` gives the MjModel, ``spec.to_xml()`` the MJCF.
    """
    geo = geometry.scaled(config.scale)
    params = config.params
    g, n = config.scale, config.n_discs
    spec = mujoco.MjSpec()
    spec.modelname = "bha"
    spec.compiler.degree = False
    spec.compiler.autolimits = True
    opt = spec.option
    opt.timestep = config.timestep
    # Implicit in velocity: every stiff element carries damping (Rayleigh on the joints, viscous bellows),
    # which keeps a 20 ms step stable; PGS handles the 9 dry-friction rows fastest (README speed table).
    opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    opt.solver = mujoco.mjtSolver.mjSOL_PGS
    opt.iterations = 20
    opt.ls_iterations = 10
    opt.tolerance = 1e-8
    opt.gravity = [0.0, 0.0, -params.gravity if config.gravity else 0.0]
    # The trunk never touches itself or the floor in its workspace: no collision detection at all.
    opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    spec.stat.extent = 1.2 * g
    spec.stat.center = [0.0, 0.0, 0.5 * g]

    # ---- default classes -------------------------------------------------------------------------
    main = spec.default
    main.geom.contype = 0
    main.geom.conaffinity = 0
    main.geom.group = 2
    bha = spec.add_default("bha", main)
    bha.site.size = [0.006 * g, 0, 0]
    bha.site.group = 3
    bha.site.rgba = [0.9, 0.6, 0.1, 1.0]
    plate = spec.add_default("plate", bha)
    plate.geom.type = mujoco.mjtGeom.mjGEOM_CYLINDER
    plate.geom.rgba = [0.85, 0.85, 0.82, 1.0]
    plate.geom.mass = 0.0  # masses are given by <inertial>, geoms are visual only
    bellow_cls = spec.add_default("bellow", bha)
    bellow_cls.tendon.width = 0.018 * g
    bellow_cls.tendon.rgba = [0.95, 0.95, 0.95, 1.0]
    bellow_cls.actuator.dyntype = mujoco.mjtDyn.mjDYN_FILTEREXACT
    bellow_cls.actuator.dynprm[0] = params.pressure_tau  # chamber pressure lag [s]
    bellow_cls.actuator.gaintype = mujoco.mjtGain.mjGAIN_FIXED
    bellow_cls.actuator.biastype = mujoco.mjtBias.mjBIAS_NONE
    bellow_cls.actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    bellow_cls.actuator.actlimited = mujoco.mjtLimited.mjLIMITED_TRUE
    pot_cls = spec.add_default("pot", bha)
    pot_cls.tendon.width = 0.001 * g
    pot_cls.tendon.rgba = [0.1, 0.1, 0.1, 1.0]
    pot_cls.tendon.group = 4
    seg_classes = []
    for s in range(N_SEGMENTS):
        seg = params.segments[s]
        mech = _mechanics(seg, config, geometry, geo.bellow_radius[s], geo.home_lengths[3 * s])
        cls = {}
        for kind, k, tau in (
            ("bend", mech.k_link_bend, seg.damping_tau),
            ("stretch", mech.k_link_stretch, seg.damping_tau),
            ("creep_bend", mech.k_creep_bend, seg.creep_tau),
            ("creep_stretch", mech.k_creep_stretch, seg.creep_tau),
        ):
            d = spec.add_default(f"seg{s + 1}_{kind}", bha)
            d.joint.type = _SLIDE if kind.endswith("stretch") else _HINGE
            d.joint.stiffness = [k, 0.0, 0.0]
            d.joint.damping = [tau * k, 0.0, 0.0]
            d.joint.armature = 0.0
            cls[kind] = d
        b = spec.add_default(f"seg{s + 1}_bellow", bellow_cls)
        b.tendon.springlength = [g * seg.stop_min, g * seg.stop_max]
        b.tendon.stiffness = [config.stiffness_scale * seg.k_stop * g, 0.0, config.stiffness_scale * seg.k_stop_cubic / g]
        b.tendon.frictionloss = seg.friction * g**2
        # Near-rigid dry friction: with the default soft friction rows (impedance 0.9) a sub-threshold
        # force lets the bellow slip slowly and the hysteresis vanishes within 20 s (README).
        b.tendon.solimp_friction = [_FRICTION_IMPEDANCE, _FRICTION_IMPEDANCE, 0.001, 0.5, 2.0]
        b.tendon.solref_friction = [2.0 * config.timestep, 1.0]
        b.tendon.damping = [config.stiffness_scale * seg.bellow_damping * g, 0.0, 0.0]
        # Hard safety limits well outside the soft stops (never reached in normal use).
        b.tendon.limited = mujoco.mjtLimited.mjLIMITED_TRUE
        b.tendon.range = [g * (seg.stop_min - 0.04), g * (seg.stop_max + 0.06)]
        b.actuator.ctrlrange = [geometry.pressure_min, geometry.pressure_max[s]]
        b.actuator.actrange = [geometry.pressure_min, geometry.pressure_max[s]]
        cls["bellow"] = b
        seg_classes.append((cls, mech))

    # ---- bodies ----------------------------------------------------------------------------------
    base = spec.worldbody.add_body(name="base", childclass="bha")
    base.add_geom(plate, name="base_plate", size=[0.14 * g, 0.01 * g], pos=[0, 0, -0.01 * g], rgba=[0.3, 0.3, 0.32, 1])

    def add_bellow_sites(body: mujoco.MjsBody, s: int, tag: str) -> None:
        for i, (x, y) in enumerate(geo.bellow_offsets(s)):
            body.add_site(name=f"{bellow_name(s, i)}_{tag}", pos=[x, y, 0.0])

    add_bellow_sites(base, 0, "0")
    parent = base
    masses = [sp.mass * g**3 for sp in params.segments]
    for s in range(N_SEGMENTS):
        cls, mech = seg_classes[s]
        h = geo.home_lengths[3 * s] / n  # link height at the home posture (all joints at 0) [m]
        r_plate = geo.bellow_radius[s] + 0.02 * g
        # The creep element sits at mid-segment (z = n h / 2): its kink then has the same first moment
        # as a constant-curvature arc (placing it at the base costs ~1 cm of tip accuracy, README).
        m_creep = n // 2 + 1  # 1-based index of the first disc above the creep element
        body = parent
        for j in range(n):
            if j + 1 == m_creep:
                offset = 0.5 * n * h - (m_creep - 1) * h
                creep = body.add_body(name=f"seg{s + 1}_creep", pos=[0, 0, offset])
                # Nearly massless carrier of the creep joints (bodies with joints need inertia).
                creep.explicitinertial = True
                creep.mass = _CREEP_MASS_SHARE * masses[s]
                creep.ipos = [0.0, 0.0, 0.0]
                creep.inertia = [1e-5 * masses[s]] * 3
                creep.add_joint(cls["creep_bend"], name=f"seg{s + 1}_creep_x", axis=[1, 0, 0])
                creep.add_joint(cls["creep_bend"], name=f"seg{s + 1}_creep_y", axis=[0, 1, 0])
                creep.add_joint(cls["creep_stretch"], name=f"seg{s + 1}_creep_z", axis=[0, 0, 1])
                body = creep
                pos = h - offset
            else:
                pos = h
            disc = body.add_body(name=f"seg{s + 1}_disc{j + 1}", pos=[0, 0, pos])
            m = (1.0 - _CREEP_MASS_SHARE) * masses[s] / n
            disc.explicitinertial = True
            disc.mass = m
            disc.ipos = [0, 0, -0.5 * h]  # bellow mass sits between the plates
            ixx = m * (r_plate**2 / 4 + h**2 / 12)
            disc.inertia = [ixx, ixx, m * r_plate**2 / 2]
            # Hinges pivot at mid-height of the link (symmetric chord of the arc), then the slide.
            disc.add_joint(cls["bend"], name=f"seg{s + 1}_d{j + 1}_x", axis=[1, 0, 0], pos=[0, 0, -0.5 * h])
            disc.add_joint(cls["bend"], name=f"seg{s + 1}_d{j + 1}_y", axis=[0, 1, 0], pos=[0, 0, -0.5 * h])
            disc.add_joint(cls["stretch"], name=f"seg{s + 1}_d{j + 1}_z", axis=[0, 0, 1])
            top = j == n - 1
            thick = (0.012 if top else 0.004) * g
            disc.add_geom(plate, name=f"seg{s + 1}_disc{j + 1}_geom", size=[r_plate if top else 0.6 * r_plate, thick / 2])
            add_bellow_sites(disc, s, str(j + 1))
            if top and s + 1 < N_SEGMENTS:
                add_bellow_sites(disc, s + 1, "0")
            body = disc
        parent = body
        # springrefs: each joint holds its compliance share of the rest shape (see home_state).
        for j, joint in enumerate((f"seg{s + 1}_creep_", *[f"seg{s + 1}_d{k + 1}_" for k in range(n)])):
            share = mech.creep_share if j == 0 else mech.link_share
            for axis, val in zip("xyz", (mech.rest[1], mech.rest[2], mech.rest[0])):
                spec.joint(joint + axis).springref = share * val

    wrist = parent.add_body(name="wrist")
    wrist.explicitinertial = True
    wrist.mass = params.wrist_mass * g**3
    wrist.ipos = [0, 0, 0.5 * geo.effector_offset]
    wrist.inertia = [wrist.mass * 0.004 * g**2] * 2 + [wrist.mass * 0.002 * g**2]
    wrist.add_geom(name="wrist_ball", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.04 * g], pos=[0, 0, 0.03 * g], mass=0, rgba=[0.6, 0.6, 0.6, 1])
    for k, a in enumerate((0.0, 2 * np.pi / 3, 4 * np.pi / 3)):
        tip = [0.05 * g * np.cos(a), 0.05 * g * np.sin(a), geo.effector_offset + 0.04 * g]
        wrist.add_geom(
            name=f"finger{k + 1}", type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[0.012 * g, 0, 0],
            fromto=[0.03 * g * np.cos(a), 0.03 * g * np.sin(a), 0.06 * g, *tip], mass=0, rgba=[0.2, 0.45, 0.8, 1],
        )
    wrist.add_site(name="palm", pos=[0, 0, geo.effector_offset], size=[0.01 * g, 0, 0], rgba=[1, 0, 0, 1], group=1)

    # ---- tendons, actuators, sensors --------------------------------------------------------------
    for s in range(N_SEGMENTS):
        cls, _ = seg_classes[s]
        for i in range(BELLOWS_PER_SEGMENT):
            name = bellow_name(s, i)
            t = spec.add_tendon(cls["bellow"], name=name)
            for j in range(n + 1):
                t.wrap_site(f"{name}_{j}")
            area = params.segments[s].area[i] * g**2
            spec.add_actuator(
                cls["bellow"], name=name, trntype=mujoco.mjtTrn.mjTRN_TENDON, target=name,
                gainprm=[area * PA_PER_BAR] + [0.0] * 9,
            )
    if potentiometers:
        for s in range(N_SEGMENTS):
            for i in range(BELLOWS_PER_SEGMENT):
                t = spec.add_tendon(pot_cls, name=pot_name(s, i))
                for ss in range(s + 1):
                    for j in range(n + 1):
                        t.wrap_site(f"{bellow_name(ss, i)}_{j}")
        for name in POT_NAMES:
            spec.add_sensor(name=name, type=mujoco.mjtSensor.mjSENS_TENDONPOS, objtype=mujoco.mjtObj.mjOBJ_TENDON, objname=name)
    for name in BELLOW_NAMES:
        spec.add_sensor(name=f"{name}_length", type=mujoco.mjtSensor.mjSENS_TENDONPOS, objtype=mujoco.mjtObj.mjOBJ_TENDON, objname=name)
    spec.add_sensor(name="palm_pos", type=mujoco.mjtSensor.mjSENS_FRAMEPOS, objtype=mujoco.mjtObj.mjOBJ_SITE, objname="palm")

    qpos, pressure = home_state(config, geometry)
    spec.add_key(name="home", qpos=qpos.tolist(), act=pressure.tolist(), ctrl=pressure.tolist())
    return spec


# Source comments inserted before the first line that starts with the key (menagerie style). MjSpec has
# no comment nodes, so they are added to the text spec.to_xml() produced; the model itself is untouched.
_XML_COMMENTS = {
    "<option": "20 ms step, implicitfast + PGS: speed/stability measured in models/README.md",
    '<default class="bellow">': "bellow actuators: ctrl = commanded, act = chamber pressure [bar], lag tau = 0.15 s [assume]",
    '<default class="seg1_bellow">': "soft end stops (dead-band spring), dry friction, damping; seg 1-2 derived from seg 3 [calib]",
    '<default class="seg3_bellow">': "seg 3 stops/stiffness: Table I fit, python -m bha_twin.calibrate; p_max 1.2 bar [paper II-C]",
    '<default class="pot">': "cable potentiometers base -> top of segment k [paper II-A]",
    '<default class="seg1_bend">': "elastic structure per link (k_axial, k_bend of twin_params.SegmentParams), Rayleigh damping",
    '<default class="seg1_creep_bend">': "creep element: 15 % of the compliance, tau 3 s (series spring-damper) [assume]",
    '<body name="base"': "bellow radii 0.100/0.093/0.079 m, azimuths 180/300/60 deg [cc]; masses sum to 1.8 kg [paper II]",
    '<body name="wrist"': "rigid wrist + gripper; palm site at effector_offset along the axis [paper II-A, Fig. 3]",
    "<tendon>": "bellows seg{s}_b{i} (sites on every plate) and potentiometer lines pot{k}_b{i}",
    "<keyframe>": "home: analytic static equilibrium at q_home = 0.225 m (model_builder.home_state)",
}


def _to_xml(spec: mujoco.MjSpec) -> str:
    header = (
        "<!-- Festo Bionic Handling Assistant (BHA) main trunk, MuJoCo twin. GENERATED by\n"
        "     `python -m bha_twin.model_builder` from bha_twin/model_builder.py + bha_twin/twin_params.py;\n"
        "     do not edit by hand. Every number's source: models/README.md and twin_params.py.\n"
        "     Units: SI; actuator ctrl/act = pressure [bar] (gain = effective area [m^2] * 1e5 Pa/bar).\n"
        "     Pressure limits 0.9/1.0/1.2 bar [paper Sec. II-C]; bellow radii 0.100/0.093/0.079 m [CC model];\n"
        "     mass ca. 1.8 kg [paper Sec. II]; segment 3 stiffness/areas/stops calibrated to Table I\n"
        "     (python -m bha_twin.calibrate). -->\n"
    )
    lines = spec.to_xml().splitlines()
    out = [lines[0], header.rstrip("\n")]
    pending = dict(_XML_COMMENTS)
    for line in lines[1:]:
        stripped = line.strip()
        if not stripped:
            continue  # to_xml leaves empty lines inside some defaults
        for key in list(pending):
            if stripped.startswith(key):
                indent = line[: len(line) - len(line.lstrip())]
                out.append(f"{indent}<!-- {pending.pop(key)} -->")
        out.append(line)
    return "\n".join(out) + "\n"


def generate(path: Path = BHA_XML, config: ModelConfig = ModelConfig()) -> str:
    """Write the default model to ``path`` and return the XML text."""
    xml = _to_xml(build_spec(config))
    path.write_text(xml)
    return xml


def default_xml() -> str:
    """The XML the generator would write for the default model (for the stale-file test)."""
    return _to_xml(build_spec(ModelConfig()))


def main() -> None:
    parser = argparse.ArgumentParser(description="Regenerate models/bha.xml from the MjSpec generator.")
    parser.add_argument("--out", type=Path, default=BHA_XML)
    args = parser.parse_args()
    generate(args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
