"""The twin's answers measured on one parameter variant, cheaply: the outputs of the sensitivity analysis
(bha.experiments.uncertainty). Each is the protocol of its validation (bha.experiments.twin_validation,
twin_physics) at a reduced size (:class:`OutputSizes`), with common random numbers: every variant sees
the same pressures, postures, noise and permutations, so differences between variants are the
parameters' doing, not the draws'.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bha.twin.calibration import Fig3Protocol, fig3_postures
from bha.twin.kinematics import forward
from bha.twin.length_controller import ControllerParams
from bha.twin.ranges import TABLE1_BEFORE
from bha.twin.twin import NoiseParams, TwinPlant
from bha.twin.twin_params import ModelConfig
from bha.twin.twin_ranges import measure_segment, relaxed_state
from bha.experiments.twin_physics import SEG3_B1, random_pressures, repeatability, rise_time, settle_times

OUTPUTS = (
    "dyn_vs_kin_mean_m", "table1_max_error_m", "repeatability_D_m", "settling_median_s",
    "fill_short_s", "fill_long_s", "vent_short_s", "vent_long_s",
    "fig3_std_x1_cm", "fig3_std_x2_cm", "fig3_std_x3_cm",
)


@dataclass(frozen=True)
class OutputSizes:
    """How much of each protocol one variant runs (the validations' full sizes in brackets)."""

    dyn_postures: int = 16  # open-loop equilibria compared with the CC model [200]
    fig3_postures: int = 40  # commanded lengths ~ N(0.225 m, 5 mm) [200]
    d_postures: int = 5  # P of the D protocol [20]
    d_rounds: int = 4  # R of the D protocol [20]
    steps: int = 4  # settling steps [10]

    @classmethod
    def quick(cls) -> "OutputSizes":
        return cls(dyn_postures=3, fig3_postures=6, d_postures=2, d_rounds=2, steps=1)


@dataclass(frozen=True)
class Variant:
    """One point of the parameter space: the model, the length controller and the sensors."""

    config: ModelConfig = ModelConfig()
    controller: ControllerParams = ControllerParams()
    noise: NoiseParams = NoiseParams()

    def plant(self, seed: int, noisy: bool = True) -> TwinPlant:
        return TwinPlant(seed=seed, config=self.config, controller=self.controller, noise=self.noise if noisy else NoiseParams(0.0, 0.0))


def outputs(variant: Variant, sizes: OutputSizes = OutputSizes(), seed: int = 0) -> dict[str, float]:
    """The answers (:data:`OUTPUTS`) of ``variant``; every draw comes from ``seed``."""
    rng = np.random.default_rng(seed)
    out: dict[str, float] = {}
    quiet = variant.plant(seed, noisy=False)
    relaxed = relaxed_state(quiet)
    # twin vs CC at open-loop equilibria (the dyn-vs-kin protocol)
    q, x, _ = quiet.hold_many(random_pressures(rng, sizes.dyn_postures), 20.0)
    out["dyn_vs_kin_mean_m"] = float(np.linalg.norm(x - forward(q), axis=-1).mean())
    # Table I "before", segment 3: the calibration's target, at parameters it was not fitted with
    rows = np.array(list(TABLE1_BEFORE), dtype=float)
    _, lengths = measure_segment(quiet, 2, combos=rows, relaxed=relaxed)
    out["table1_max_error_m"] = float(np.abs(lengths - np.array(list(TABLE1_BEFORE.values()))).max())
    # D and settling on postures this variant reaches from home (equilibria of interior pressures)
    quiet.reset()
    postures, _, _ = quiet.hold_many(random_pressures(rng, sizes.d_postures, lo=0.1, hi=0.9), 20.0)
    noisy = variant.plant(seed)
    noisy.reset()
    out["repeatability_D_m"], _ = repeatability(noisy, postures, sizes.d_rounds, rng)
    noisy.reset()
    times, _ = settle_times(noisy, postures[: sizes.steps])
    out["settling_median_s"] = float(np.median(times))
    # chamber rise times, the bellow held at its stops (the pneumatics protocol)
    seg = variant.config.params.segments[2]
    for name, length in (("short", seg.stop_min), ("long", seg.stop_max[0])):
        out[f"fill_{name}_s"] = rise_time(quiet, SEG3_B1, length, 0.0, 1.0)
        out[f"vent_{name}_s"] = rise_time(quiet, SEG3_B1, length, 1.0, 0.0)
    # Fig. 3: effector spread for commanded lengths ~ N(0.225 m, 5 mm), closed loop from home
    noisy.reset()
    _, xs, _ = noisy.settle_many(fig3_postures(Fig3Protocol(n_postures=sizes.fig3_postures), rng), 20.0)
    for i, s in enumerate(xs.std(axis=0) * 100):
        out[f"fig3_std_x{i + 1}_cm"] = float(s)
    return out
