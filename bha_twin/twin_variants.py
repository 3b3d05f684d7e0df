"""Twins of one batch on their own parameter variants: each twin's tick constants in its own row.

TwinBatch (bha.twin.twin_batch) runs its twins on one plant's constants: the length controller's gains,
the valves' and chambers' constants, the potentiometers' hops and the lines' zero lengths, (9,) arrays
broadcast over the batch. A twin on another variant (a TwinPlant built with other parameters, e.g. a
domain-randomised episode of BHAReach-v0, bha.twin.uncertain) has its own. Stacked row by row into
(N, 9) arrays, they give every element the operations its own plant does (elementwise, in the same
order), so each twin stays bit-identical to its single plant; its physics runs on its own MjModel
(``mujoco.batch.Batch.set_models``).
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np

from bha.twin.geometry import N_BELLOWS
from bha.twin.twin import TwinPlant

# the constants the tick code (bha.twin.twin._Ticks) reads that a parameter variant can change
CONTROLLER = ("kp", "ki_dt", "_release", "_deadband", "_alpha", "_alpha_hold")
PNEUMATICS = ("area", "_p_supply", "_inv_band", "_k_flow", "_b", "_inv_1mb", "_n", "_v0")
# what every twin of one batch must share: the batch steps them with one tick count and one loop
SHARED = ("sample_period", "_ticks", "_nstep", "_len_slice", "_palm_adr", "_key")


def _stack(objs: list[Any], names: tuple[str, ...]) -> Any:  # noqa: ANN401 - a controller, chambers or sensors
    out = copy.copy(objs[0])
    for name in names:
        setattr(out, name, np.stack([np.broadcast_to(np.asarray(getattr(o, name), dtype=np.float64), (N_BELLOWS,)) for o in objs]))
    return out


def check_member(template: TwinPlant, plant: TwinPlant) -> None:
    """ValueError unless ``plant`` can run in ``template``'s batch (same sizes, ticks and sensors)."""
    if not isinstance(plant, TwinPlant):
        raise ValueError(f"plant: need a TwinPlant, got {type(plant).__name__}")
    differ = [n for n in SHARED if getattr(plant, n) != getattr(template, n)]
    if plant.model.nq != template.model.nq or plant.model.nsensordata != template.model.nsensordata:
        differ.append("model sizes")
    if plant.controller.dt != template.controller.dt or plant.pneumatics.enabled != template.pneumatics.enabled:
        differ.append("controller rate or pneumatics switch")
    if differ:
        raise ValueError(f"plant: differs from the batch's twins in {', '.join(differ)}")


class StackedPlant:
    """What the tick loop reads of a plant, with twin k's constants in row k of (N, 9) arrays."""

    def __init__(self, plants: list[TwinPlant]) -> None:
        first = plants[0]
        self.controller = _stack([p.controller for p in plants], CONTROLLER)
        self.pneumatics = _stack([p.pneumatics for p in plants], PNEUMATICS)
        self.pots = _stack([p.pots for p in plants], ("hops",))
        self._len_slice = first._len_slice
        self._line_zero = np.stack([p._line_zero for p in plants])
