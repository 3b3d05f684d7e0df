"""Physical parameters of the MuJoCo twin of the BHA trunk (twin v3; frozen dataclasses, SI units,
pressures in bar).

Every field is declared with :func:`bha.twin.param_meta.param`: its unit, its source tag (list in
param_meta) and its reason; every assumption also carries a plausible range, which the global
sensitivity analysis samples (``bha validate uncertainty``). models/README.md's parameter table is
generated from these declarations (``python -m bha.twin.param_table``).

The cross-section (:class:`SectionParams`, bha.twin.section) is the robot's own: three chambers, each a
~120 deg sector of the corrugated trunk section, tapering at 3 deg along each segment. From it follow
each chamber's effective area and volume, its line of force (the sector's centroid), the wall line
carrying its stiffness, the trunk's bending, shear and torsion, and the masses (a budget of the walls
and plates; the wrist and gripper are what the paper's 1.8 kg leaves). Segment 3 is calibrated against
Table I "before"; segments 1 and 2, with no published table, take segment 3's wall technology on their
own larger sections (:func:`derived_segment`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from bha.twin import param_file
from bha.twin.geometry import N_SEGMENTS, BHAGeometry
from bha.twin.param_meta import param

PA_PER_BAR = 1.0e5  # [Pa/bar] unit conversion: actuator gain = area [m^2] * 1e5 so ctrl is in bar


@dataclass(frozen=True)
class SectionParams:
    """The trunk's cross-section: three chambers filling it, each a sector of about 120 deg ([festo])."""

    taper_deg: float = param(3.0, "deg", "festo", "each bellow tapers by 3 deg along its segment: the section's outer envelope "
                             "narrows at tan 3 deg per unit length (applied once; radii, areas and perimeters follow)")
    cable_clearance: float = param(0.006, "m", "assume", "the cable eyelets sit this far outside the folds' crests ([festo]: "
                                   "potentiometers outside the actuators); the CC radius b is the cables' (fitted to their readings); "
                                   "an eyelet block of 3-12 mm", 0.003, 0.012)
    fold_depth: float = param(0.008, "m", "assume", "crest-to-root depth of the corrugation; a bellow's effective pressure radius "
                              "is at mid-depth; 5-12 mm for a printed bellow of this size", 0.005, 0.012)
    fold_pitch: float = param(0.010, "m", "assume", "axial pitch of the folds: the developed wall length (mass) and the drawing; "
                              "8-14 mm", 0.008, 0.014)
    core_radius: float = param(0.015, "m", "assume", "the chambers' inner wall (the central channel of the upper segments' hoses); "
                               "8-25 mm", 0.008, 0.025)
    web_width: float = param(0.004, "m", "assume", "the gap between neighbouring chambers, their two side walls included; 2-8 mm",
                             0.002, 0.008)
    wall_thickness: float = param(0.0008, "m", "assume", "the laser-sintered walls (the mass budget only); 0.5-1.2 mm", 0.0005, 0.0012)
    density: float = param(930.0, "kg/m^3", "pa12", "part density of laser-sintered PA 12")
    plate_mass: float = param(0.08, "kg", "assume", "each segment's top plate with its fittings, eyelets and hose ends; "
                              "0.05-0.12 kg", 0.05, 0.12)


@dataclass(frozen=True)
class SegmentParams:
    """Mechanics of one segment: three chambers between two plates (areas and radii from the section).

    Each chamber's wall is a spring along the section's wall line (the perimeter-weighted radius of its
    walls, bha.twin.section), distributed over the links in proportion to the local perimeter; its
    chamber pushes with p A(z) at each link along the sector's centroid. The frame adds axial stiffness;
    progressive end stops, the fold hysteresis and the viscoelastic chain act on the walls as well.
    """

    rest_length: tuple[float, float, float] = param((0.18178, 0.18512, 0.18346), "m", "calib",
                                                    "each chamber at 0 bar and no load: the set of its folds")
    wall_stiffness: tuple[float, float, float] = param((2639.8, 2639.8, 2639.8), "N/m", "calib",
                                                       "each chamber's wall over the whole segment at the 20 s of a Table I hold "
                                                       "(segments 1, 2: segment 3's per unit wall length x their perimeter)")
    stop_max: tuple[float, float, float] = param((0.24813, 0.26123, 0.24607), "m", "calib",
                                                 "length above which the folds are fully open (extension stop), per chamber; "
                                                 "chamber 3's fitted, chambers 1 and 2 stay above every length Table I reaches "
                                                 "(not identifiable there: their values only need to be out of the way)")
    area_scale: tuple[float, float, float] = param((1.0, 1.0, 1.0), "1", "calib",
                                                   "each chamber's effective area over its sector's (the print's tolerance on "
                                                   "webs and folds), within +-15 %")
    frame_axial: float = param(2529.4, "N/m", "calib", "axial stiffness besides the chambers: plates, webs, hoses and cables")
    stop_min: float = param(0.175, "m", "assume", "compression stop (folds touching); Table I never reaches it, so it is not "
                            "identifiable: 0.165-0.180 m, below every Table I length", 0.165, 0.180)
    k_stop_cubic: float = param(1.0e9, "N/m^3", "assume", "progressive end stops f = -k3 x^3 (8 N at 2 mm, 125 N at 5 mm), no kink "
                                "in the pressure-length curve; stiffer needs a shorter step", 3.0e8, 3.0e9, log=True)
    torsion_ratio: float = param(3.0, "1", "assume", "torsional over bending stiffness of the corrugated tube: folds open in "
                                 "bending, not in torsion, and it must stay above the pressurised chambers' squirm", 1.5, 10.0, log=True)
    damping_tau: float = param(0.03, "s", "assume", "walls' and joints' internal damping c = tau k (Rayleigh): a heavily damped "
                               "trunk, no visible oscillation", 0.01, 0.1, log=True)
    fold_damping_tau: float = param(0.5, "s", "assume", "viscous fold losses along each chamber, c = tau x its wall stiffness (not "
                                    "scaled with stiffness_scale: losses, not elasticity); keeps the end stops stable at the 20 ms step "
                                    "(h k_stop / c < 2 at the stop's stiffest)", 0.25, 1.0, log=True)


@dataclass(frozen=True)
class StructureParams:
    """How the potentiometer cables are laid out."""

    cable_spacing: float = param(0.00142, "m", "calib", "tangential spacing of the three cables of one bundle (lines 1-0, 2-0, "
                                 "3-0); cable k sits at (k - 2) x spacing")


@dataclass(frozen=True)
class HysteresisParams:
    """Rate-independent hysteresis of the folds: a Prandtl-Ishlinskii (Maxwell-slip) model.

    Each chamber carries ``len(yield_force)`` elasto-plastic elements on its wall line: a spring of
    stiffness ``stiffness[k]`` whose reference slides once its force exceeds ``yield_force[k]`` (MuJoCo
    ``springyield``). Rate-independent, opposing the last motion: a bellow approached from above ends
    longer ([paper] II-A: "friction, hysteresis").
    """

    yield_force: tuple[float, ...] = param((0.8, 1.6, 2.4), "N", "assume", "a few newton against hundreds of newton of chamber "
                                           "force: a loop of a few mm; 0.5x-2x", (0.4, 0.8, 1.2), (1.6, 3.2, 4.8))
    stiffness: tuple[float, ...] = param((4000.0, 2000.0, 1000.0), "N/m", "assume", "yield displacements 0.2 / 0.8 / 2.4 mm: a "
                                         "smooth loop growing with the amplitude", (2000.0, 1000.0, 500.0), (8000.0, 4000.0, 2000.0))

    def __post_init__(self) -> None:
        if len(self.yield_force) != len(self.stiffness) or not self.yield_force:
            raise ValueError("HysteresisParams: yield_force and stiffness need the same, non-zero length")
        if min(self.yield_force) <= 0 or min(self.stiffness) <= 0:
            raise ValueError("HysteresisParams: yield forces and stiffnesses must be > 0")


@dataclass(frozen=True)
class ViscoParams:
    """Long-memory viscoelasticity of the polyamide walls: a Prony series (Kelvin-Voigt chain).

    The walls' creep compliance follows a power law, J(t) = J(t_ref) (t / t_ref)^n; the chain's branches
    (one per ``times_s``) are fitted to it once (bha.twin.viscoelastic), and the calibrated wall stiffness
    is 1 / J(t_ref) at the Table I hold. The exponent comes from the paper's settling statement (II-A),
    not from Table I "after", which the chain then predicts (``bha validate table1-after``).
    """

    exponent: float = param(0.01, "1", "paper", "power-law creep J ~ t^n of the bellows' walls, chosen by the paper's II-A: the "
                            "trunk reaches and holds a posture within 20 s (settling median 3-20 s): n = 0.01 gives a median of "
                            "14 s, while bulk polyamide 12 (ISO 899-1 creep-modulus curves, n = 0.03-0.05) gives 32 s at "
                            "n = 0.04 and 30 s at 0.02; so the settling validation agrees by this choice. 0.005-0.05", 0.005, 0.05, log=True)
    reference_s: float = param(20.0, "s", "model", "the walls' calibrated stiffness is their compliance at the 20 s Table I hold")
    times_s: tuple[float, ...] = param((2.0, 200.0, 20000.0), "s", "model", "one branch per two decades, from the seconds of "
                                       "equilibration ([paper] II-A) to the hours of a 5-hour run")
    fit_range_s: tuple[float, float] = param((0.2, 2.0e5), "s", "model", "the times over which the branches follow the power law")


@dataclass(frozen=True)
class PneumaticParams:
    """Valves, supply and chambers (bha.twin.pneumatics); equations in models/README.md ([iso])."""

    p_atm: float = param(1.0e5, "Pa", "iso", "ISO 8778 reference atmosphere")
    temperature: float = param(293.15, "K", "iso", "ISO 8778; supply and chambers at room temperature")
    rho_ref: float = param(1.185, "kg/m^3", "iso", "air density at the reference atmosphere (ISO 8778)")
    gas_constant: float = param(287.05, "J/(kg K)", "const", "specific gas constant of air")
    polytropic: float = param(1.2, "1", "assume", "chamber air between isothermal (1) and adiabatic (1.4) for slow, "
                              "heat-exchanging bellows (Richer & Hurmuzlu)", 1.0, 1.4)
    conductance: float = param(0.4e-8, "m^3/(s Pa)", "assume", "sonic conductance of an open valve path, 0.4 l/(s bar) (ISO 6358 "
                               "units): a small proportional valve (Festo MPYE-M5 / VPPM class); 0.2-1.0 l/(s bar)", 0.2e-8, 1.0e-8, log=True)
    critical_ratio: float = param(0.4, "1", "assume", "critical pressure ratio b of a valve, 0.3-0.5 ([iso]: 0.528 for an ideal "
                                  "nozzle)", 0.3, 0.5)
    band: float = param(0.1, "bar", "assume", "proportional band of the valves' pressure regulation: full opening at this error",
                        0.05, 0.2)
    dead_volume: float = param(4.0e-5, "m^3", "assume", "hose and fittings per chamber: 1.5 m of 6 mm hose; 20-80 ml", 2.0e-5, 8.0e-5)
    substeps: int = param(1, "1", "model", "linearly implicit steps of the chamber integration per controller tick "
                          "(tests/test_pneumatics.py)")


@dataclass(frozen=True)
class WristParams:
    """The hand axis: three bellows round a ball joint ([festo], up to 30 deg), not actuated in the paper
    (II-A uses the main segments only): its vented bellows' walls hold the ball, so it gives under the
    gripper's weight."""

    ball_height: float = param(0.045, "m", "assume", "the ball's centre above segment 3's top plate, at the wrist bellows' mid-height; "
                               "30-60 mm", 0.03, 0.06)
    bellow_radius: float = param(0.035, "m", "assume", "the wrist bellows' distance from the ball: a 30 deg tilt within the 40 mm "
                                 "range of its SMAT-8M position sensors ([festo]) needs r sin 30 deg < 20 mm; 25-40 mm", 0.025, 0.040)
    bellow_diameter: float = param(0.030, "m", "assume", "the wrist bellows' mean fold diameter; 20-40 mm", 0.020, 0.040)
    com_height: float = param(0.10, "m", "assume", "the wrist and gripper's centre of mass above the ball; 60-140 mm", 0.06, 0.14)


@dataclass(frozen=True)
class TwinParams:
    """All physical parameters of the twin."""

    segments: tuple[SegmentParams, SegmentParams, SegmentParams]
    section: SectionParams = field(default_factory=SectionParams)
    structure: StructureParams = field(default_factory=StructureParams)
    hysteresis: HysteresisParams = field(default_factory=HysteresisParams)
    visco: ViscoParams = field(default_factory=ViscoParams)
    pneumatics: PneumaticParams = field(default_factory=PneumaticParams)
    wrist: WristParams = field(default_factory=WristParams)
    total_mass: float = param(1.8, "kg", "paper", "II: ca. 1.8 kg; the wrist and gripper get what the trunk's mass budget leaves")
    gravity: float = param(9.81, "m/s^2", "const", "standard gravity, -z: the trunk stands on its base, x3 up ([paper] Fig. 3)")


# Segment 3 as the code knows it: the starting point of the Table I calibration. The shipped values are
# the fitted ones of models/twin_params.json (:func:`default_params`, bha.twin.param_file).
SEG3 = SegmentParams(
    wall_stiffness=(6211.0, 6211.0, 6211.0),
    area_scale=(1.0, 1.15, 0.85),
    frame_axial=5951.0,
)


def derived_segment(seg3: SegmentParams, perimeter_ratio: float) -> SegmentParams:
    """Segment 1 or 2 from segment 3 (no published length table, [paper] II-C).

    They get segment 3's mean chamber (no individual wear or print tolerance: the same rest and stop
    lengths, area scale 1) and its wall technology: the same stiffness per unit wall length on their own
    larger section, i.e. segment 3's wall stiffness x ``perimeter_ratio`` (their chamber perimeter over
    segment 3's, bha.twin.section). Their areas and radii come from their own section.
    """
    return replace(
        seg3,
        rest_length=(float(np.mean(seg3.rest_length)),) * 3,
        wall_stiffness=(float(np.mean(seg3.wall_stiffness)) * perimeter_ratio,) * 3,
        stop_max=(float(np.mean(seg3.stop_max)),) * 3,
        area_scale=(1.0, 1.0, 1.0),
    )


def derived_params(params: "TwinParams", geometry: BHAGeometry = BHAGeometry()) -> "TwinParams":
    """``params`` with segments 1 and 2 derived from its segment 3 on their own sections."""
    from bha.twin.section import chamber_section

    p3 = chamber_section(params.section, geometry.bellow_radius[2]).perimeter
    seg3 = params.segments[2]
    segs = tuple(derived_segment(seg3, float(chamber_section(params.section, geometry.bellow_radius[s]).perimeter / p3)) for s in range(2))
    return replace(params, segments=(*segs, seg3))


def code_params() -> "TwinParams":
    """The parameters as the code declares them (segment 3 uncalibrated: SEG3)."""
    return derived_params(TwinParams(segments=(SEG3, SEG3, SEG3)))


def apply_values(values: dict[str, Any], base: TwinParams | None = None, geometry: BHAGeometry = BHAGeometry()) -> TwinParams:
    """TwinParams ``base`` (default: the code's defaults) with ``values`` set, segments 1-2 derived from
    segment 3 in between (bha.twin.param_file); ValueError naming an unknown path or a refused value."""
    params = base if base is not None else code_params()
    own = {k: v for k, v in values.items() if k.startswith(("segments[0]", "segments[1]"))}

    def put(p: Any, name: str, v: Any) -> Any:  # noqa: ANN401
        try:
            return replace_path(p, name, tuple(v) if isinstance(v, list) else v)
        except (AttributeError, TypeError, ValueError, IndexError) as exc:
            raise ValueError(f"parameter {name}: {exc}") from None

    for name, v in values.items():
        if name not in own:
            params = put(params, name, v)
    params = derived_params(params, geometry)
    for name, v in own.items():
        params = put(params, name, v)
    return params


@functools.lru_cache(maxsize=16)
def load_params(path: str) -> TwinParams:
    """The TwinParams of a parameter file (cached by path)."""
    return apply_values(param_file.read(path)["parameters"])


def default_params() -> "TwinParams":
    """The shipped parameters: the code's, with the fitted values of models/twin_params.json."""
    path = param_file.packaged_path()
    return load_params(str(path)) if path.is_file() else code_params()


# Physical mechanisms of the twin that can be switched off one at a time: every mechanism has a source,
# a switch and a measured contribution (`bha validate dyn-vs-kin` measures each one's share of the
# twin-vs-CC deviation).
MECHANISMS = (
    "taper",  # the section narrows along each segment (else: the mid-segment section throughout)
    "stiffness_profile",  # link stiffness and chamber load follow the local section (else: uniform along the segment)
    "torsion",  # twist joints with finite stiffness (else: rigid in torsion)
    "shear",  # lateral compliance of the trunk as one corrugated tube, lumped at mid-segment (else: rigid in shear)
    "tip_load",  # wrist and gripper mass on the tip (else: massless)
    "wrist",  # the ball joint's compliance under the gripper's weight (else: a rigid wrist)
    "cable_path",  # cables on their own radius and bundle offsets (else: on the chambers' lines of force)
    "hysteresis",  # fold hysteresis elements (else: none)
    "creep",  # the viscoelastic Kelvin-Voigt chain (else: purely elastic walls)
    "pneumatics",  # valve flow into chambers of varying volume (else: chamber pressure = set-point)
)


@dataclass(frozen=True)
class ModelConfig:
    """Model variant: what the generator builds (bha.twin.model_builder.build_spec) and the plant runs."""

    n_discs: int = param(4, "1", "model", "disc links per segment (2 bending hinges, 1 twist hinge, 1 slide each): the accuracy / "
                         "speed table in models/README.md")
    scale: float = param(1.0, "1", "model", "uniform geometric scale gamma (morphological growth, [paper] V-C)")
    stiffness_scale: float = param(1.0, "1", "model", "multiplier on all elastic stiffnesses (structure and end stops)")
    gravity: bool = param(True, "-", "model", "gravity on / off")
    timestep: float = param(0.02, "s", "model", "the cheapest physics step at which a constant pressure gives a trunk at rest "
                            "(models/README.md, `bha validate rest`)")
    disabled: frozenset[str] = field(default=frozenset())  # mechanisms switched off (names from MECHANISMS)
    params: TwinParams = field(default_factory=default_params)

    def __post_init__(self) -> None:
        if int(self.n_discs) != self.n_discs or self.n_discs < 1:
            raise ValueError(f"n_discs: must be an integer >= 1, got {self.n_discs}")
        if not np.isfinite(self.scale) or self.scale <= 0:
            raise ValueError(f"scale: must be finite and > 0, got {self.scale}")
        if not np.isfinite(self.stiffness_scale) or self.stiffness_scale <= 0:
            raise ValueError(f"stiffness_scale: must be finite and > 0, got {self.stiffness_scale}")
        if not np.isfinite(self.timestep) or self.timestep <= 0:
            raise ValueError(f"timestep: must be finite and > 0, got {self.timestep}")
        if len(self.params.segments) != N_SEGMENTS:
            raise ValueError(f"params.segments: need {N_SEGMENTS} segments")
        object.__setattr__(self, "disabled", frozenset(self.disabled))
        unknown = self.disabled - set(MECHANISMS)
        if unknown:
            raise ValueError(f"disabled: unknown mechanism(s) {sorted(unknown)}; choose from {', '.join(MECHANISMS)}")

    def has(self, mechanism: str) -> bool:
        """Whether ``mechanism`` (one of MECHANISMS) is on."""
        if mechanism not in MECHANISMS:
            raise ValueError(f"mechanism: unknown {mechanism!r}; choose from {', '.join(MECHANISMS)}")
        return mechanism not in self.disabled

    def without(self, *mechanisms: str) -> "ModelConfig":
        """The same variant with ``mechanisms`` switched off."""
        return replace(self, disabled=self.disabled | frozenset(mechanisms))

    def with_settings(self, settings: "tuple[tuple[str, object], ...]") -> "ModelConfig":
        """The variant with (dotted field path, value) pairs set, e.g. ``(("params.pneumatics.conductance",
        2e-9),)``: what ``--set twin.NAME=V`` and sweeps over ``twin.*`` give (ValueError naming a field)."""
        model = self
        for path, value in settings:
            model = replace_path(model, path, value)
        return model


def replace_path(obj, path: str, value):  # noqa: ANN001, ANN201 - any frozen dataclass
    """A copy of the nested frozen dataclass ``obj`` with the field at the dotted ``path`` set to ``value``
    (``segments[2].wall_stiffness``: an entry of a tuple of dataclasses)."""
    head, _, rest = path.partition(".")
    name, _, index = head.partition("[")
    if index:
        items = list(getattr(obj, name))
        i = int(index.rstrip("]"))
        items[i] = replace_path(items[i], rest, value) if rest else value
        return replace(obj, **{name: tuple(items)})
    return replace(obj, **{head: replace_path(getattr(obj, head), rest, value) if rest else value})
