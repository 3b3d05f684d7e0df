"""Physical parameters of the MuJoCo twin of the BHA trunk (frozen dataclasses, SI units).

Every field carries its unit and its source. Sources:
  [paper]  Rolf & Steil, "Efficient exploratory learning of inverse kinematics on a bionic elephant trunk"
           (shared/paper), section given.
  [geom]   bha_twin.geometry.BHAGeometry (lead-owned; bellow radii, azimuths, pressure limits).
  [calib]  fitted by ``python -m bha_twin.calibrate`` (scipy least squares on the twin's own Table I
           measurement, seed 0) so that segment 3 reproduces the five published Table I "before" rows.
  [assume] engineering assumption (order of magnitude for a polyamide bellow trunk); stated why.

Segments 1 and 2 have no published length table. Their parameters are derived from segment 3's
calibrated *mean* bellow: the same rest and stop lengths, the effective area scaled by
1.2 bar / pressure_max so that every segment reaches the same extension at its own maximum pressure,
and the bending stiffness scaled by (b_k / b_3)^2 so that bellow-length changes are alike. Their
ranges then come out of the physics (incl. the larger gravity load they carry), as DESIGN.md asks.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from bha_twin.geometry import BHAGeometry, N_SEGMENTS

PA_PER_BAR = 1.0e5  # [Pa/bar] unit conversion: actuator gain = area [m^2] * 1e5 so ctrl/act are in bar


@dataclass(frozen=True)
class SegmentParams:
    """Mechanics of one trunk segment (three bellows + the polyamide structure between two plates).

    The segment's quasi-static behaviour is: pressure forces A_i p_i along each bellow, resisted by
    the elastic structure (axial stiffness ``k_axial``, bending stiffness ``k_bend``, rest shape given by
    ``rest_length``), with soft end stops outside [``stop_min``, ``stop_max``] on every bellow, dry friction
    ``friction`` along every bellow, and a slow viscoelastic (creep) element in series that carries a
    fraction ``creep_fraction`` of the elastic compliance and relaxes with time constant ``creep_tau``.
    """

    # Bellow lengths at 0 bar, bellows 1..3 [m]. seg 3: [calib] (start: Table I row 000 [paper] II-C).
    rest_length: tuple[float, float, float]
    # Effective piston area of each bellow [m^2]: force = area * pressure. [calib] for seg 3.
    area: tuple[float, float, float]
    # Axial stiffness of the whole segment, elastic part incl. creep in series at equilibrium [N/m]. [calib]
    k_axial: float
    # Bending stiffness of the whole segment about any axis in the disc plane [N m/rad]. [calib]
    k_bend: float
    # Bellow length below which the compression end stop (folds touching) engages [m]. [calib]
    stop_min: float
    # Bellow length above which the extension end stop (fully unfolded bellow) engages [m]. [calib]
    stop_max: float
    # Linear stiffness of the soft end stops (tendon spring outside the dead-band) [N/m]. [calib]
    k_stop: float
    # Cubic stiffening of the end stops, f = -(k x + k3 x^3) [N/m^3]. [assume] progressive stop.
    k_stop_cubic: float = 2.0e7
    # Mass of the segment's discs + bellows [kg]. [assume] split of the ca. 1.8 kg total [paper] II.
    mass: float = 0.4
    # Coulomb friction force along each bellow (folds rubbing, seals) [N]. [assume], tuned so that the
    # closed-loop repeatability D comes out near 4.7 mm [paper] II-B (README: 2.0/2.5/3.0 N sweep).
    friction: float = 1.0
    # Share of the total compliance that is viscoelastic (slow) [1]. [assume] polyamide creep ~10-20 %.
    creep_fraction: float = 0.15
    # Creep relaxation time constant [s]. [assume] so equilibrium takes seconds, up to ~20 s [paper] II-A/B.
    creep_tau: float = 3.0
    # Time constant of the elastic structure's internal damping (Rayleigh, c = tau k) [s]. [assume]
    # heavily damped trunk (no visible oscillation on the BHA); also makes large timesteps stable.
    damping_tau: float = 0.04
    # Viscous damping along each bellow (fold losses, air flow through the chamber) [N s/m]. [assume]
    # ~0.2 s relaxation against the bellow stiffness; also keeps the progressive end stops stable under
    # the implicit-in-velocity integrator at the 20 ms step (h k_stop,max / c < 2, README).
    bellow_damping: float = 600.0


# Segment 3 calibrated by `python -m bha_twin.calibrate --seed 0 --max-nfev 15` (max residual 1.82 mm
# against the five Table I "before" rows; see models/README.md). k_axial is held fixed (only
# area/stiffness ratios are identifiable quasi-statically) at the value of the linear pre-fit.
SEG3 = SegmentParams(
    rest_length=(0.18274818, 0.18768872, 0.18548904),
    area=(1.59563368e-03, 3.21490684e-03, 1.28484413e-03),
    k_axial=8843.31,
    k_bend=18.8623,
    stop_min=0.17524961,
    stop_max=0.25132732,
    k_stop=7080.07,
    mass=0.35,
)


def derived_segment(seg3: SegmentParams, segment: int, geometry: BHAGeometry, mass: float) -> SegmentParams:
    """Parameters of segment ``segment`` (0-based, 0 or 1) derived from segment 3's mean bellow.

    Args:
        seg3: calibrated segment-3 parameters.
        segment: 0-based segment index.
        geometry: bellow radii and pressure limits.
        mass: segment mass [kg].
    """
    mean_rest = float(np.mean(seg3.rest_length))
    mean_area = float(np.mean(seg3.area)) * geometry.pressure_max[2] / geometry.pressure_max[segment]
    ratio = (geometry.bellow_radius[segment] / geometry.bellow_radius[2]) ** 2
    return replace(
        seg3,
        rest_length=(mean_rest,) * 3,
        area=(mean_area,) * 3,
        k_bend=seg3.k_bend * ratio,
        mass=mass,
    )


@dataclass(frozen=True)
class TwinParams:
    """All physical parameters of the twin."""

    segments: tuple[SegmentParams, SegmentParams, SegmentParams]
    # Rigid wrist (ball joint, not actuated in the paper) + three-finger gripper [kg]. [assume] so the
    # moving total is ca. 1.8 kg [paper] II: 0.45 + 0.40 + 0.35 (segments) + 0.60 = 1.80 kg.
    wrist_mass: float = 0.60
    # Chamber pressure lag (valve + hose filling), first-order time constant [s]. [assume] typical
    # proportional valve + 1-2 m hose; pressure alone does not fix the posture [paper] II-A.
    pressure_tau: float = 0.15
    # Gravity [m/s^2], -z (trunk standing upright on its base, x3 up as in [paper] Fig. 3).
    gravity: float = 9.81

    @property
    def total_mass(self) -> float:
        """Moving mass [kg]."""
        return sum(s.mass for s in self.segments) + self.wrist_mass


def default_params(geometry: BHAGeometry = BHAGeometry()) -> TwinParams:
    """The calibrated default parameter set."""
    seg1 = derived_segment(SEG3, 0, geometry, mass=0.45)
    seg2 = derived_segment(SEG3, 1, geometry, mass=0.40)
    return TwinParams(segments=(seg1, seg2, SEG3))


@dataclass(frozen=True)
class ModelConfig:
    """Model variant: what the generator builds (bha_twin.model_builder.build_spec)."""

    # Disc links per segment (each link: 2 hinges + 1 slide) [1]; default chosen by the
    # accuracy/speed table in models/README.md.
    n_discs: int = 3
    # Uniform geometric scale gamma (morphological growth, [paper] V-C) [1].
    scale: float = 1.0
    # Multiplier on all elastic stiffnesses (structure and end stops) [1].
    stiffness_scale: float = 1.0
    # Gravity on/off.
    gravity: bool = True
    # Physics timestep [s]; see models/README.md for the speed/accuracy measurement.
    timestep: float = 0.02
    params: TwinParams = field(default_factory=default_params)

    def __post_init__(self) -> None:
        if self.n_discs < 1:
            raise ValueError(f"n_discs: must be >= 1, got {self.n_discs}")
        if not np.isfinite(self.scale) or self.scale <= 0:
            raise ValueError(f"scale: must be finite and > 0, got {self.scale}")
        if not np.isfinite(self.stiffness_scale) or self.stiffness_scale <= 0:
            raise ValueError(f"stiffness_scale: must be finite and > 0, got {self.stiffness_scale}")
        if not np.isfinite(self.timestep) or self.timestep <= 0:
            raise ValueError(f"timestep: must be finite and > 0, got {self.timestep}")
        if len(self.params.segments) != N_SEGMENTS:
            raise ValueError(f"params.segments: need {N_SEGMENTS} segments")
