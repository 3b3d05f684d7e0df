"""Table I protocol on the twin and the CC plant's range data file (models/ranges.json).

Protocol ([paper] II-C, V-A): for every segment, each of the eight min/max pressure combinations is
applied open loop (the other segments at 0 bar) starting from the relaxed state (all pressures 0 for
30 s), held ``hold_s`` = 20 s, and the segment's three bellow lengths are read. Rows are in the order
(000), (001), (010), (100), (011), (101), (110), (111), 1 = the segment's maximum pressure.

``python -m bha.twin.twin_ranges`` regenerates models/ranges.json from the twin's measurement.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from bha.twin.geometry import BELLOWS_PER_SEGMENT, N_SEGMENTS, BHAGeometry
from bha.io import atomic_write_json
from bha.twin.ranges import COMBINATIONS, TABLE1_BEFORE, ranges_path
from bha.twin.twin import NoiseParams, TwinPlant, TwinState, compiled_model

COMMAND = "python -m bha.twin.twin_ranges"
# The paper's Table I "before" rows of segment 3 are used only to *compare* with (and calibrate
# against) the twin's measurement, never replayed.
COMBOS = COMBINATIONS
PAPER_TABLE1_SEG3 = TABLE1_BEFORE


def relaxed_state(plant: TwinPlant, relax_s: float = 30.0) -> TwinState:
    """Bring ``plant`` to the relaxed state (vented long: its ``relaxed`` keyframe, then all pressures 0 for
    ``relax_s`` while the folds settle) and return its snapshot. A plant whose end stops were moved at run
    time (bha.twin.twin_nonstationary) starts from home instead: the keyframe may lie inside its stops."""
    if np.array_equal(plant.model.tendon_lengthspring, compiled_model(plant.config, plant.geometry).tendon_lengthspring):
        plant.relax()
    else:
        plant.reset()
    plant.hold_pressure(np.zeros(9), relax_s)
    return plant.get_state()


def measure_segment(
    plant: TwinPlant,
    segment: int,
    combos: NDArray[np.float64] = COMBOS,
    hold_s: float = 20.0,
    relaxed: TwinState | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Table I of one segment (0-based).

    Returns:
        pressure (k, 3) [bar] and noise-free lengths (k, 3) [m] (the differenced cable readings, as the robot's
        Table I was measured) of the segment's bellows after ``hold_s``.
    """
    geo: BHAGeometry = plant.geometry
    state = relaxed if relaxed is not None else relaxed_state(plant)
    plant.set_state(state)
    pressures = np.asarray(combos, dtype=np.float64) * geo.pressure_max[segment]
    full = np.zeros((len(pressures), 9))
    sl = slice(BELLOWS_PER_SEGMENT * segment, BELLOWS_PER_SEGMENT * (segment + 1))
    full[:, sl] = pressures
    lengths, _, _ = plant.hold_many(full, hold_s)  # every combination from the relaxed state, in parallel
    return pressures, lengths[:, sl]


def measure_table1(plant: TwinPlant | None = None, hold_s: float = 20.0) -> dict:
    """All three segments' Table I in the range-file format (segment 1 first)."""
    plant = plant if plant is not None else TwinPlant(seed=0, noise=NoiseParams(0.0, 0.0))
    relaxed = relaxed_state(plant)
    segments = []
    for s in range(N_SEGMENTS):
        p, l = measure_segment(plant, s, hold_s=hold_s, relaxed=relaxed)
        segments.append({"pressure_bar": p.round(6).tolist(), "length_m": l.round(6).tolist()})
    return {"segments": segments}


def write_ranges(path: Path | None = None) -> dict:
    """Measure Table I on the default twin and write the CC plant's range data file."""
    table = measure_table1()
    out = {
        "source": "MuJoCo twin (bha.twin.twin.TwinPlant, default model models/bha.xml): Table I protocol, "
        "8 min/max pressure combinations per segment, open loop from the relaxed state, 20 s hold, "
        "noise-free cable-potentiometer lengths",
        "command": COMMAND,
        "combination_order": COMBOS.astype(int).tolist(),
        "segments": table["segments"],
    }
    atomic_write_json(ranges_path() if path is None else path, out)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description="Regenerate models/ranges.json from the twin's Table I measurement.")
    parser.add_argument("--out", type=Path, default=None, help="output path (default: the packaged models/ranges.json)")
    args = parser.parse_args()
    write_ranges(args.out)
    print(f"wrote {args.out or ranges_path()}")


if __name__ == "__main__":
    main()
