"""Calibrate segment 3's physical parameters against the published Table I "before" rows.

    python -m bha_twin.calibrate [--seed 0] [--max-nfev 60]

Least squares (scipy.optimize.least_squares, trust-region reflective, bounded) over the segment-3
parameters of :class:`bha_twin.twin_params.SegmentParams` (rest lengths, effective areas, axial and
bending stiffness, end-stop lengths and stiffness). Each residual evaluation builds the twin with the
trial parameters (segments 1, 2 derived from them, see twin_params), runs the Table I protocol of
bha_twin.twin_ranges in MuJoCo (open loop, 20 s per combination, gravity, friction and creep on) and
compares the five published rows. The result is printed as a ``SegmentParams`` literal to paste into
twin_params.SEG3. The fit starts from the current SEG3, so re-running it is a fixed-point check
(it returns the committed values within ~0.1 mm of residual). The paper's numbers are the *target* of
the fit; the twin's Table I is always measured from its physics.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np
from scipy.optimize import least_squares

from bha_twin.twin import NoiseParams, TwinPlant
from bha_twin.geometry import BHAGeometry
from bha_twin.twin_params import SEG3, ModelConfig, SegmentParams, TwinParams, default_params, derived_segment
from bha_twin.twin_ranges import PAPER_TABLE1_SEG3, measure_segment, relaxed_state

_ROWS = np.array([list(k) for k in PAPER_TABLE1_SEG3], dtype=float)
_TARGET = np.array(list(PAPER_TABLE1_SEG3.values()))
# Parameter vector: rest(3) [m], area(3) [1e-3 m^2], k_bend [N m/rad], stop_min, stop_max [m], k_stop [kN/m];
# scaled so that all entries are O(0.1..10). k_axial is *not* fitted: quasi-statically only the ratios
# area/stiffness are identifiable, so the axial stiffness is held at its value (see twin_params.SEG3)
# and the areas (bounded to 1-4e-3 m^2, i.e. 36-71 mm effective bellow diameter) carry the scale.
_LB = np.array([0.17, 0.17, 0.17, 1.0, 1.0, 1.0, 2.0, 0.15, 0.22, 0.5])
_UB = np.array([0.20, 0.20, 0.20, 4.0, 4.0, 4.0, 200.0, 0.19, 0.30, 100.0])


def to_vector(seg: SegmentParams) -> np.ndarray:
    """Fitted parameters of ``seg`` as the scaled vector of the least-squares problem (10,)."""
    return np.array([*seg.rest_length, *(a * 1e3 for a in seg.area), seg.k_bend, seg.stop_min, seg.stop_max, seg.k_stop * 1e-3])


def from_vector(v: np.ndarray, base: SegmentParams = SEG3) -> SegmentParams:
    """Inverse of :func:`to_vector`; the unfitted fields come from ``base``."""
    return replace(
        base,
        rest_length=tuple(float(x) for x in v[0:3]),
        area=tuple(float(x) * 1e-3 for x in v[3:6]),
        k_bend=float(v[6]),
        stop_min=float(v[7]),
        stop_max=float(v[8]),
        k_stop=float(v[9]) * 1e3,
    )


def params_with_seg3(seg3: SegmentParams) -> TwinParams:
    """Full parameter set whose segments 1, 2 are derived from ``seg3`` (as in default_params)."""
    geo = BHAGeometry()
    base = default_params(geo)
    return replace(
        base,
        segments=(
            derived_segment(seg3, 0, geo, base.segments[0].mass),
            derived_segment(seg3, 1, geo, base.segments[1].mass),
            seg3,
        ),
    )


def table1_seg3(seg3: SegmentParams, seed: int = 0, config: ModelConfig = ModelConfig()) -> np.ndarray:
    """The twin's segment-3 lengths (5, 3) [m] for the five published rows, with ``seg3`` parameters."""
    plant = TwinPlant(seed=seed, noise=NoiseParams(0.0, 0.0), config=replace(config, params=params_with_seg3(seg3)))
    _, lengths = measure_segment(plant, 2, combos=_ROWS, relaxed=relaxed_state(plant))
    return lengths


def calibrate(seed: int = 0, max_nfev: int = 60, start: SegmentParams = SEG3) -> tuple[SegmentParams, np.ndarray]:
    """Fit segment 3; returns the parameters and the final residual (5, 3) [m]."""
    x0 = np.clip(to_vector(start), _LB + 1e-9, _UB - 1e-9)
    t0 = time.perf_counter()

    def residual(v: np.ndarray) -> np.ndarray:
        return (table1_seg3(from_vector(v, start), seed) - _TARGET).ravel() * 1e3  # [mm]

    res = least_squares(residual, x0, bounds=(_LB, _UB), diff_step=2e-3, max_nfev=max_nfev, x_scale="jac")
    seg = from_vector(res.x, start)
    print(f"calibration: {res.nfev} evaluations, {time.perf_counter() - t0:.1f} s, status {res.status}")
    return seg, res.fun.reshape(5, 3) * 1e-3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--max-nfev", type=int, default=60)
    args = parser.parse_args()
    seg, resid = calibrate(args.seed, args.max_nfev)
    print("residual [mm] (rows 000, 001, 010, 100, 111):")
    print(np.round(resid * 1e3, 2))
    print(f"max |residual| = {np.abs(resid).max() * 1e3:.2f} mm")
    print("SEG3 = SegmentParams(")
    print(f"    rest_length=({seg.rest_length[0]:.8f}, {seg.rest_length[1]:.8f}, {seg.rest_length[2]:.8f}),")
    print(f"    area=({seg.area[0]:.8e}, {seg.area[1]:.8e}, {seg.area[2]:.8e}),")
    print(f"    k_axial={seg.k_axial:.2f},\n    k_bend={seg.k_bend:.4f},")
    print(f"    stop_min={seg.stop_min:.8f},\n    stop_max={seg.stop_max:.8f},\n    k_stop={seg.k_stop:.2f},")
    print(f"    mass={seg.mass},\n)")


if __name__ == "__main__":
    main()
