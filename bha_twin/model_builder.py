"""MjSpec generator of the BHA trunk model (models/bha.xml) and its variants (twin v3).

Structure (per segment s = 1..3, bottom to top)::

    plate 0 ── seg{s}_disc1 ── ... ── seg{s}_mid ─ seg{s}_kv1 ─ seg{s}_kv2 ─ seg{s}_kv3 ── ... ── seg{s}_disc{n}

Each disc link has bending hinges x and y and a twist hinge z, all pivoting at mid-link, then a stretch
slide z. The three chambers are the structure (twin_params.SegmentParams, the section of
bha.twin.section, laid out along the segment by bha.twin.segment_layout):

* walls ``seg{s}_b{i}_wall{j}``: each chamber's polyamide walls in link j, a linear spring on the link's
  wall line (a fixed tendon: the length at the wall radius r_W, linearised at the pivot), stiffer in
  proportion to the local perimeter; the elastic part of the Prony chain (bha.twin.viscoelastic). The
  slide also carries the frame's axial stiffness, the twist hinge the corrugated tube's torsion.
* stops ``seg{s}_b{i}_wall``: the whole chamber's wall line; it carries the progressive end stops (cubic
  spring outside [stop_min, stop_max]), the fold damping and the hard safety limits.
* folds ``seg{s}_b{i}_fold{k}``: elasto-plastic springs (``springyield``) on the wall line, the folds'
  rate-independent hysteresis (twin_params.HysteresisParams).
* chambers ``seg{s}_b{i}``: the chamber's volume coordinate, sum_j A(z_j) / A_mean x the link's length
  at the centroid radius r_F(z_j): the pneumatic actuator of the same name pushes along it with force
  A_mean x chamber pressure (ctrl [bar], from bha.twin.pneumatics), i.e. p A(z_j) at the centroid of
  every link (a pressurised conical chamber carries p A(z) in its wall at every height), and its length
  times A_mean is the chamber's volume change.
* ``seg{s}_mid`` at mid-segment: the corrugated tube's lumped lateral (shear) compliance (slides x, y);
  ``seg{s}_kv{k}``: the Kelvin-Voigt branches of the walls' viscoelasticity (hinges x, y and a slide,
  stiffness k / J_k, damping tau_k k / J_k).
* shapes ``seg{s}_b{i}_shape`` (visual only): spatial tendons through the plate sites, drawn as the
  chambers.

The wrist (``wrist``): a ball joint (hinges x, y) above segment 3's top plate, held by its three vented
bellows' walls (twin_params.WristParams); the palm site sits at the effector offset above the top plate.

Cable potentiometers ``pot{k}_b{i}`` (spatial tendons, exact geometry) run from the base to the top of
segment k through eyelets on every plate, at the cable radius (``cable_clearance`` outside the folds) and
offset tangentially within their bundle (StructureParams); bha.twin.potentiometers differences them into
per-chamber lengths, as on the robot ([paper] II-A). The CC model's radius b is the cables' at mid-segment.

The ``home`` keyframe is the static equilibrium (gravity included) at which the differenced cable
readings are q_home = 0.225 m: solved numerically (:func:`solve_home`). The XML file: bha.twin.model_xml
(``python -m bha.twin.model_xml`` regenerates models/bha.xml; a test fails when it is stale).
"""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray

from bha.twin.geometry import BELLOWS_PER_SEGMENT, N_BELLOWS, N_SEGMENTS, BHAGeometry
from bha.twin.potentiometers import BELLOW_NAMES, POT_NAMES, Potentiometers, bellow_name, cable_sites, pot_name
from bha.twin.section import segment_masses, wrist_mass
from bha.twin.segment_layout import KV_MASS_SHARE, SegmentLayout, cable_offset, layout, line_jacobians, line_length, link_weights, plate_offsets
from bha.twin.twin_params import PA_PER_BAR, ModelConfig
from bha.twin.viscoelastic import chain
from bha.twin.visuals import add_chamber_shapes, add_gripper

_HINGE = mujoco.mjtJoint.mjJNT_HINGE
_SLIDE = mujoco.mjtJoint.mjJNT_SLIDE


def build_spec(
    config: ModelConfig = ModelConfig(), geometry: BHAGeometry = BHAGeometry(), home: bool = True, visual: bool = True
) -> mujoco.MjSpec:
    """Build the trunk model as an MjSpec (robot only, no scene).

    Args:
        config: variant (disc count, scale, stiffness multiplier, gravity, timestep, mechanisms, parameters).
        geometry: the CC model's geometry (cable radii and azimuths, effector offset, pressure limits, home).
        home: add the ``home`` keyframe (static equilibrium at q_home, :func:`solve_home`).
        visual: include the chambers' corrugated shapes, the gripper's fins and the chambers' spatial
            tendons (no force). The committed XML and the scene have them; the plant compiles without.
    Returns:
        The spec; ``spec.compile()`` gives the MjModel, ``spec.to_xml()`` the MJCF.
    """
    params = config.params
    g, n = config.scale, config.n_discs
    ks = config.stiffness_scale
    spec = mujoco.MjSpec()
    spec.modelname = "bha"
    spec.compiler.degree = False
    spec.compiler.autolimits = True
    opt = spec.option
    opt.timestep = config.timestep
    # Implicit in velocity: every stiff element carries damping (Rayleigh on the walls and joints, the folds'
    # viscous losses). No friction rows, no contacts: the only constraint rows are the hard tendon limits
    # (a safety net), so a constant pressure gives a trunk at rest (models/README.md: rest vs step size).
    opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    opt.solver = mujoco.mjtSolver.mjSOL_NEWTON
    opt.iterations = 20
    opt.tolerance = 1e-10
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
    bha.site.size = [0.004 * g, 0, 0]
    bha.site.group = 4
    bha.site.rgba = [0.9, 0.6, 0.1, 1.0]
    plate = spec.add_default("plate", bha)
    plate.geom.type = mujoco.mjtGeom.mjGEOM_CYLINDER
    plate.geom.rgba = [0.80, 0.80, 0.77, 1.0]
    plate.geom.mass = 0.0  # masses are given by <inertial>, geoms are visual only
    bellow_cls = spec.add_default("bellow", bha)
    bellow_cls.tendon.rgba = [0.93, 0.93, 0.90, 1.0]
    bellow_cls.tendon.group = 5  # the chambers' centre lines: hidden unless asked for (the meshes are drawn)
    bellow_cls.actuator.dyntype = mujoco.mjtDyn.mjDYN_NONE  # ctrl = chamber pressure (bha.twin.pneumatics)
    bellow_cls.actuator.gaintype = mujoco.mjtGain.mjGAIN_FIXED
    bellow_cls.actuator.biastype = mujoco.mjtBias.mjBIAS_NONE
    bellow_cls.actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    fold_cls = spec.add_default("fold", bha)
    wall_cls = spec.add_default("wall", bha)
    pot_cls = spec.add_default("pot", bha)
    pot_cls.tendon.width = 0.0012 * g
    pot_cls.tendon.rgba = [0.15, 0.15, 0.15, 1.0]
    pot_cls.tendon.group = 3

    layouts = [layout(config, geometry, s) for s in range(N_SEGMENTS)]
    for s in range(N_SEGMENTS):
        seg = params.segments[s]
        b = spec.add_default(f"seg{s + 1}_bellow", bellow_cls)
        b.tendon.width = 0.5 * float(np.sqrt(4.0 * layouts[s].area / np.pi))
        b.actuator.ctrlrange = [geometry.pressure_min, 1.5 * geometry.pressure_max[s]]
        # ctrl is the chamber gauge pressure: 0 (vented) up to the supply, with headroom for a chamber the
        # trunk compresses faster than the valve vents it.
        st = spec.add_default(f"seg{s + 1}_stop", wall_cls)
        # progressive stops, no linear term (smooth onset); the dead band is set per chamber on the tendon
        st.tendon.stiffness = [0.0, 0.0, ks * seg.k_stop_cubic / g]
        st.tendon.damping = [seg.fold_damping_tau * g * float(np.mean(seg.wall_stiffness)), 0.0, 0.0]

    elastic, branches = chain(params.visco) if config.has("creep") else (1.0, ())
    times = tuple(params.visco.times_s)[: len(branches)]

    # ---- bodies ----------------------------------------------------------------------------------
    base = spec.worldbody.add_body(name="base", childclass="bha")
    base.add_geom(plate, name="base_plate", size=[0.14 * g, 0.01 * g], pos=[0, 0, -0.01 * g], rgba=[0.3, 0.3, 0.32, 1])

    def add_plate_sites(body: mujoco.MjsBody, s: int, j: int) -> None:
        lay = layouts[s]
        for i, (x, y) in enumerate(plate_offsets(lay.force_radius[j], geometry)):
            body.add_site(name=f"{bellow_name(s, i)}_{j}", pos=[x, y, 0.0])
        for k in range(s, N_SEGMENTS):  # cables to the tops of segments s..3 pass this plate
            for i in range(BELLOWS_PER_SEGMENT):
                x, y = cable_offset(config, geometry, lay.cable_radius[j], i, k)
                body.add_site(name=f"{pot_name(k, i)}_s{s + 1}_{j}", pos=[x, y, 0.0])

    add_plate_sites(base, 0, 0)
    parent = base
    masses = segment_masses(params, geometry) * g**3
    for s in range(N_SEGMENTS):
        seg = params.segments[s]
        lay = layouts[s]
        h = lay.height / n
        w_ax, w_tw = link_weights(lay)
        walls = ks * g * np.asarray(seg.wall_stiffness)  # (3,) whole-chamber wall stiffness at the Table I hold [N/m]
        frame = ks * g * seg.frame_axial
        r_w = float(lay.mid.wall_radius)
        k_bd = 0.5 * float(walls.sum()) * r_w**2  # three walls at 120 deg: the corrugated tube's bending stiffness
        k_ax = float(walls.sum()) + frame  # the segment: the walls and the frame in parallel
        k_tw = seg.torsion_ratio * k_bd
        c_tw = k_tw * np.sum(1.0 / w_tw)  # series links: sum_j 1 / (c w_j) = 1 / K
        # the frame's rest: the mean chamber rest length, stretch per link relative to the home link height
        frame_rest = np.full(n, g * float(np.mean(seg.rest_length)) / n - h)
        m_mid = n // 2 + 1  # 1-based index of the first disc above the mid-segment elements
        shear = config.has("shear")
        # the trunk as one corrugated tube in guided-guided shear: 12 EI / L^3 with EI = K_walls L r_W^2 / 2
        k_shear = 6.0 * float(walls.sum()) * (r_w / lay.height) ** 2
        mid_bodies = int(shear) + len(branches)
        r_plate = lay.cable_radius[-1] + 0.012 * g
        body = parent
        for j in range(n):
            pos = h
            if j + 1 == m_mid and mid_bodies:
                offset = 0.5 * n * h - (m_mid - 1) * h
                pos = h - offset
                if shear:
                    body = _carrier(body, f"seg{s + 1}_mid", offset, KV_MASS_SHARE * masses[s])
                    offset = 0.0
                    for name, axis in (("shear_x", [1, 0, 0]), ("shear_y", [0, 1, 0])):
                        body.add_joint(name=f"seg{s + 1}_{name}", type=_SLIDE, axis=axis, stiffness=[k_shear, 0, 0], damping=[seg.damping_tau * k_shear, 0, 0])
                for k, (jk, tau) in enumerate(zip(branches, times)):
                    body = _carrier(body, f"seg{s + 1}_kv{k + 1}", offset, KV_MASS_SHARE * masses[s])
                    offset = 0.0
                    for name, axis, typ, kk in (("x", [1, 0, 0], _HINGE, k_bd / jk), ("y", [0, 1, 0], _HINGE, k_bd / jk), ("z", [0, 0, 1], _SLIDE, k_ax / jk)):
                        body.add_joint(name=f"seg{s + 1}_kv{k + 1}_{name}", type=typ, axis=axis, stiffness=[kk, 0, 0], damping=[tau * kk, 0, 0])
            disc = body.add_body(name=f"seg{s + 1}_disc{j + 1}", pos=[0, 0, pos])
            m = (1.0 - KV_MASS_SHARE * mid_bodies) * masses[s] / n
            disc.explicitinertial = True
            disc.mass = m
            disc.ipos = [0, 0, -0.5 * h]  # the walls' mass sits between the plates
            ixx = m * (lay.cable_radius[j + 1] ** 2 / 4 + h**2 / 12)
            disc.inertia = [ixx, ixx, m * lay.cable_radius[j + 1] ** 2 / 2]
            # Bending and stretch are held by the walls (fixed tendons, below); twist by the joint.
            pivot = [0, 0, -0.5 * h]
            disc.add_joint(name=f"seg{s + 1}_d{j + 1}_x", type=_HINGE, axis=[1, 0, 0], pos=pivot)
            disc.add_joint(name=f"seg{s + 1}_d{j + 1}_y", type=_HINGE, axis=[0, 1, 0], pos=pivot)
            if config.has("torsion"):
                kt = c_tw * w_tw[j]
                disc.add_joint(name=f"seg{s + 1}_d{j + 1}_twist", type=_HINGE, axis=[0, 0, 1], pos=pivot, stiffness=[kt, 0, 0], damping=[seg.damping_tau * kt, 0, 0])
            kf = frame * np.sum(1.0 / w_ax) / elastic * w_ax[j]
            disc.add_joint(name=f"seg{s + 1}_d{j + 1}_z", type=_SLIDE, axis=[0, 0, 1], stiffness=[kf, 0, 0], damping=[seg.damping_tau * kf, 0, 0], springref=frame_rest[j])
            top = j == n - 1
            if top:  # the segment's end plate (the intermediate discs are the chambers' folds)
                disc.add_geom(plate, name=f"seg{s + 1}_plate", size=[r_plate, 0.006 * g])
            add_plate_sites(disc, s, j + 1)
            if top and s + 1 < N_SEGMENTS:
                add_plate_sites(disc, s + 1, 0)
            if visual:
                add_chamber_shapes(spec, disc, config, geometry, s, j, lay)
            body = disc
        parent = body
        _add_walls(spec, config, geometry, s, lay, walls * np.sum(1.0 / w_ax) / elastic, w_ax, wall_cls)

    _add_wrist(spec, parent, config, geometry, visual)

    # ---- tendons, actuators, sensors --------------------------------------------------------------
    for s in range(N_SEGMENTS):
        seg, lay = params.segments[s], layouts[s]
        zero = line_length(lay)
        wall_lines, chambers = line_coefficients(config, geometry, lay, s, len(branches))
        for i in range(BELLOWS_PER_SEGMENT):
            name = bellow_name(s, i)
            stop = spec.add_tendon(spec.find_default(f"seg{s + 1}_stop"), name=f"{name}_wall")
            for joint, coef in wall_lines[i]:
                stop.wrap_joint(joint, coef)
            stop.springlength = [g * seg.stop_min - zero, g * seg.stop_max[i] - zero]
            # Hard safety limits well outside the soft stops (never reached in normal use, tested).
            stop.limited = mujoco.mjtLimited.mjLIMITED_TRUE
            stop.range = [g * (seg.stop_min - 0.04) - zero, g * (seg.stop_max[i] + 0.06) - zero]
            t = spec.add_tendon(spec.find_default(f"seg{s + 1}_bellow"), name=name)
            for joint, coef in chambers[i]:
                t.wrap_joint(joint, coef)
            spec.add_actuator(
                spec.find_default(f"seg{s + 1}_bellow"), name=name, trntype=mujoco.mjtTrn.mjTRN_TENDON, target=name,
                gainprm=[lay.area * seg.area_scale[i] * PA_PER_BAR] + [0.0] * 9,
            )
            if config.has("hysteresis"):
                _add_folds(spec, config, name, wall_lines[i], fold_cls)
            if visual:
                shape = spec.add_tendon(spec.find_default(f"seg{s + 1}_bellow"), name=f"{name}_shape")
                shape.stiffness = [0.0, 0.0, 0.0]
                shape.damping = [0.0, 0.0, 0.0]
                for j in range(n + 1):
                    shape.wrap_site(f"{name}_{j}")
    for k in range(N_SEGMENTS):
        for i in range(BELLOWS_PER_SEGMENT):
            t = spec.add_tendon(pot_cls, name=pot_name(k, i))
            for site in cable_sites(k, i, n):
                t.wrap_site(site)
    for name in POT_NAMES:
        spec.add_sensor(name=name, type=mujoco.mjtSensor.mjSENS_TENDONPOS, objtype=mujoco.mjtObj.mjOBJ_TENDON, objname=name)
    for name in BELLOW_NAMES:
        spec.add_sensor(name=f"{name}_length", type=mujoco.mjtSensor.mjSENS_TENDONPOS, objtype=mujoco.mjtObj.mjOBJ_TENDON, objname=name)
    spec.add_sensor(name="palm_pos", type=mujoco.mjtSensor.mjSENS_FRAMEPOS, objtype=mujoco.mjtObj.mjOBJ_SITE, objname="palm")

    if home:
        qpos, pressure = solve_home(spec, config, geometry)
        _set_fold_references(spec, qpos)
        spec.add_key(name="home", qpos=qpos.tolist(), ctrl=pressure.tolist())
        spec.add_key(name="relaxed", qpos=solve_relaxed(spec).tolist(), ctrl=[0.0] * N_BELLOWS)
    return spec


def _carrier(parent: mujoco.MjsBody, name: str, z: float, mass: float) -> mujoco.MjsBody:
    """A nearly massless body at height ``z`` carrying mid-segment joints (bodies with joints need inertia)."""
    body = parent.add_body(name=name, pos=[0, 0, z])
    body.explicitinertial = True
    body.mass = mass
    body.ipos = [0.0, 0.0, 0.0]
    body.inertia = [1e-3 * mass] * 3
    return body


def _add_wrist(spec: mujoco.MjSpec, top: mujoco.MjsBody, config: ModelConfig, geometry: BHAGeometry, visual: bool) -> None:
    """The hand axis on segment 3's top plate: a ball joint held by its vented bellows' walls, the gripper
    as a tip load, the palm site at the effector offset (twin_params.WristParams)."""
    g, wp = config.scale, config.params.wrist
    geo = geometry.scaled(g)
    seg3 = config.params.segments[2]
    mass = wrist_mass(config.params, geometry) * g**3 if config.has("tip_load") else 1e-4 * g**3
    wrist = top.add_body(name="wrist", pos=[0, 0, g * wp.ball_height])
    wrist.explicitinertial = True
    wrist.mass = mass
    wrist.ipos = [0, 0, g * wp.com_height]
    wrist.inertia = [mass * 0.004 * g**2] * 2 + [mass * 0.002 * g**2]
    if config.has("wrist"):
        # three vented bellows at radius r: (3/2) k r^2, k = the trunk's wall stiffness per unit wall length x pi d
        lay3 = layout(config, geometry, 2)
        k_per_length = config.stiffness_scale * g * float(np.mean(seg3.wall_stiffness)) / float(lay3.mid.perimeter)
        k_rot = 1.5 * k_per_length * np.pi * g * wp.bellow_diameter * (g * wp.bellow_radius) ** 2
        for name, axis in (("wrist_x", [1, 0, 0]), ("wrist_y", [0, 1, 0])):
            wrist.add_joint(name=name, type=_HINGE, axis=axis, stiffness=[k_rot, 0, 0], damping=[seg3.damping_tau * k_rot, 0, 0])
    wrist.add_site(name="palm", pos=[0, 0, geo.effector_offset - g * wp.ball_height], size=[0.01 * g, 0, 0], rgba=[1, 0, 0, 1], group=1)
    if visual:
        add_gripper(spec, wrist, g, wp, geo.effector_offset - g * wp.ball_height)


def _add_walls(spec: mujoco.MjSpec, config: ModelConfig, geometry: BHAGeometry, s: int, lay: SegmentLayout,
               scale: NDArray[np.float64], weights: NDArray[np.float64], cls: mujoco.MjsDefault) -> None:
    """Each chamber's walls in each link: a linear spring on the link's wall line (a fixed tendon).

    Link j of chamber i has stiffness scale_i * weights_j (series over the links: the whole wall's elastic
    stiffness) and rest length rest_i / n, i.e. its spring length is that minus the link height.
    """
    seg = config.params.segments[s]
    jac = line_jacobians(lay.link_wall_radius, geometry)  # (n, 3 chambers, 3 joints)
    h = lay.height / lay.n
    for i in range(BELLOWS_PER_SEGMENT):
        for j in range(lay.n):
            k = float(scale[i] * weights[j])
            t = spec.add_tendon(cls, name=f"{bellow_name(s, i)}_wall{j + 1}")  # joint wraps: a fixed tendon
            for joint, coef in zip(("z", "x", "y"), jac[j, i]):
                t.wrap_joint(f"seg{s + 1}_d{j + 1}_{joint}", float(coef))
            rest = config.scale * seg.rest_length[i] / lay.n - h
            t.springlength = [rest, rest]
            t.stiffness = [k, 0.0, 0.0]
            t.damping = [seg.damping_tau * k, 0.0, 0.0]


def line_coefficients(config: ModelConfig, geometry: BHAGeometry, lay: SegmentLayout, s: int, branches: int
                      ) -> tuple[list[list[tuple[str, float]]], list[list[tuple[str, float]]]]:
    """(joint, coefficient) pairs per chamber of (a) its wall line (links and viscoelastic branches at the
    wall radius) and (b) its volume coordinate (each link weighted by A(z_j) / A_mean at the centroid
    radius). Twist and shear change neither to first order."""
    walls = line_jacobians(lay.link_wall_radius, geometry)
    push = line_jacobians(lay.link_force_radius, geometry) * (lay.link_area / lay.area)[:, None, None]
    kv_wall = line_jacobians(np.array([float(lay.mid.wall_radius)]), geometry)[0]
    kv_push = line_jacobians(np.array([float(lay.mid.force_radius)]), geometry)[0] * float(lay.mid.area) / lay.area
    wall_lines, chambers = [], []
    for i in range(BELLOWS_PER_SEGMENT):
        kv = [f"seg{s + 1}_kv{k + 1}_{a}" for k in range(branches) for a in "zxy"]
        wall_lines.append([*((j, float(c)) for j, c in zip(kv, np.tile(kv_wall[i], branches))),
                           *((f"seg{s + 1}_d{j + 1}_{a}", float(c)) for j in range(lay.n) for a, c in zip("zxy", walls[j, i]))])
        chambers.append([*((j, float(c)) for j, c in zip(kv, np.tile(kv_push[i], branches))),
                         *((f"seg{s + 1}_d{j + 1}_{a}", float(c)) for j in range(lay.n) for a, c in zip("zxy", push[j, i]))])
    return wall_lines, chambers


def _add_folds(spec: mujoco.MjSpec, config: ModelConfig, bellow: str, coefs: list[tuple[str, float]], cls: mujoco.MjsDefault) -> None:
    """The fold hysteresis of one chamber: elasto-plastic springs (``springyield``) on its wall line."""
    g = config.scale
    for k, (fy, kk) in enumerate(zip(config.params.hysteresis.yield_force, config.params.hysteresis.stiffness)):
        t = spec.add_tendon(cls, name=f"{bellow}_fold{k + 1}")  # joint wraps: a fixed tendon
        for joint, coef in coefs:
            t.wrap_joint(joint, coef)
        stiff = config.stiffness_scale * kk * g
        t.stiffness = [stiff, 0.0, 0.0]
        t.springyield = (fy * g**2) / stiff  # displacement at which the element yields [m]


def _set_fold_references(spec: mujoco.MjSpec, qpos: NDArray[np.float64]) -> None:
    """Zero fold force at the home posture: each element's spring length = its tendon length at home."""
    folds = [t for t in spec.tendons if "_fold" in t.name]
    if not folds:
        return
    model = spec.compile()
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    mujoco.mj_tendon(model, data)
    for t in folds:
        length = float(data.ten_length[model.tendon(t.name).id])
        t.springlength = [length, length]


def _chord_newton(residual, y: NDArray[np.float64], iterations: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:  # noqa: ANN001
    """Chord Newton on ``residual``: one central-difference Jacobian at the start (the statics are nearly
    linear about the guess), then up to ``iterations`` steps. Returns (y, residual(y))."""
    jac = np.empty((len(y), len(y)))
    for c in range(len(y)):
        dy = np.zeros_like(y)
        dy[c] = 1e-6
        jac[:, c] = (residual(y + dy) - residual(y - dy)) / 2e-6
    inv = np.linalg.pinv(jac)
    r = residual(y)
    for _ in range(iterations):
        if np.abs(r).max() < 1e-10:
            break
        y = y - inv @ r
        r = residual(y)
    return y, r


def solve_home(spec: mujoco.MjSpec, config: ModelConfig, geometry: BHAGeometry) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Static equilibrium whose differenced cable readings are q_home (9 x 0.225 m), gravity included.

    Unknowns: the joint positions (nv) and the nine chamber pressures in [0, supply]; equations: zero net
    generalized force (passive + actuator + gravity) and the nine readings. Chord Newton (the balance is
    nearly linear: springs and pressures; gravity turns with the posture) on an active set: a pressure
    that would leave [0, supply] is held at its bound and its reading dropped, so a parameter set that
    cannot hold q_home (e.g. a calibration's trial point) gets the exact equilibrium nearest to it;
    :func:`home_error` tells how far the readings are.

    Returns:
        qpos (nq,), pressure (9,) [bar].
    """
    model = spec.compile()
    # The fold elements exert nothing at home by construction (_set_fold_references); here their
    # references are not set yet, so they are left out of the balance.
    for t in range(model.ntendon):
        if "_fold" in model.tendon(t).name:
            model.tendon_stiffness[t] = 0.0
    data = mujoco.MjData(model)
    target = geometry.scaled(config.scale).q_home
    cables = Potentiometers(model)
    nv = model.nv
    force_scale = 1.0 / max(1e-9, float(np.abs(model.jnt_stiffness).max()))  # forces in units of the stiffest joint
    supply = np.asarray(geometry.pressure_max_per_bellow)
    x = np.concatenate([model.qpos_spring.copy(), 0.3 * supply])
    free = np.ones(N_BELLOWS, dtype=bool)  # pressures solved for (the others held at a bound)

    def residual(y: NDArray[np.float64]) -> NDArray[np.float64]:
        x[:nv], x[nv:][free] = y[:nv], y[nv:]
        data.qpos[:] = x[:nv]
        data.qvel[:] = 0.0
        data.ctrl[:] = x[nv:]
        mujoco.mj_forward(model, data)
        force = data.qfrc_passive + data.qfrc_actuator - data.qfrc_bias
        reading = cables.measured(data.sensordata) - target
        return np.concatenate([1e3 * force_scale * force, 1e3 * reading[free]])

    for _ in range(N_BELLOWS + 1):  # at most one more bound per round
        y, r = _chord_newton(residual, np.concatenate([x[:nv], x[nv:][free]]), 30)
        p = x[nv:]
        out = free & ((p < 0.0) | (p > supply))
        if not out.any():
            break
        x[nv:] = np.clip(p, 0.0, supply)
        free &= ~out
    if np.abs(r).max() > 1e-6:
        raise RuntimeError(f"solve_home: no static equilibrium near q_home (residual {np.abs(r).max():.2e})")
    return x[:nv].copy(), x[nv:].copy()


def solve_relaxed(spec: mujoco.MjSpec) -> NDArray[np.float64]:
    """The static equilibrium at zero pressure, every viscoelastic branch relaxed: the trunk vented long
    (overnight) before a Table I measurement. The folds are left out (as if their references had relaxed
    there too). Returns qpos (nq,)."""
    model = spec.compile()
    for t in range(model.ntendon):
        if "_fold" in model.tendon(t).name:
            model.tendon_stiffness[t] = 0.0
    data = mujoco.MjData(model)
    force_scale = 1.0 / max(1e-9, float(np.abs(model.jnt_stiffness).max()))

    def residual(q: NDArray[np.float64]) -> NDArray[np.float64]:
        data.qpos[:] = q
        data.qvel[:] = 0.0
        data.ctrl[:] = 0.0
        mujoco.mj_forward(model, data)
        return 1e3 * force_scale * (data.qfrc_passive - data.qfrc_bias)

    q, r = _chord_newton(residual, model.qpos_spring.copy(), 50)
    if np.abs(r).max() > 1e-6:
        raise RuntimeError(f"solve_relaxed: no static equilibrium at zero pressure (residual {np.abs(r).max():.2e})")
    return q


def home_error(model: mujoco.MjModel, geometry: BHAGeometry = BHAGeometry(), scale: float = 1.0) -> float:
    """Largest |reading - q_home| [m] at the model's ``home`` keyframe (0 when q_home is holdable)."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    return float(np.abs(Potentiometers(model).measured(data.sensordata) - geometry.scaled(scale).q_home).max())
