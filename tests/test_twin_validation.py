"""Quick validation checks of the twin against the paper (issue #3 items 6, 7, 10)."""

from __future__ import annotations

import json

import numpy as np

from bha_twin.twin_ranges import COMBOS, PAPER_TABLE1_SEG3, measure_segment, relaxed_state
from bha_twin.twin import NoiseParams, TwinPlant
from experiments.twin_validation import VALIDATIONS


def test_validation_registry() -> None:
    assert set(VALIDATIONS) == {"table1", "settling", "repeatability", "fig3", "dyn-vs-kin"}


def test_table1_segment3_matches_paper_within_5mm() -> None:
    plant = TwinPlant(seed=0, noise=NoiseParams(0.0, 0.0))
    rows = np.array([list(k) for k in PAPER_TABLE1_SEG3], dtype=float)
    _, lengths = measure_segment(plant, 2, combos=rows, relaxed=relaxed_state(plant))
    paper = np.array(list(PAPER_TABLE1_SEG3.values()))
    assert np.abs(lengths - paper).max() <= 5e-3, np.round((lengths - paper) * 1e3, 2)
    zero, b3, b2, b1, allmax = lengths
    # interdependence: pressurising one bellow shortens the others; all at max is shorter than alone
    assert b1[1] < zero[1] and b1[2] < zero[2] and b2[0] < zero[0] and b2[2] < zero[2] and b3[0] < zero[0] and b3[1] < zero[1]
    assert allmax[0] < b1[0] and allmax[1] < b2[1] and allmax[2] < b3[2]


def test_table1_json_contract() -> None:
    res = VALIDATIONS["table1"](quick=True, seed=0, out=None)
    json.dumps(res)
    assert len(res["segments"]) == 3
    for seg in res["segments"]:
        assert np.array(seg["pressure_bar"]).shape == (8, 3) and np.array(seg["length_m"]).shape == (8, 3)
    np.testing.assert_allclose(np.array(res["segments"][2]["pressure_bar"]), COMBOS * 1.2)
    assert res["within_5mm"]


def test_quick_settling_is_neither_instant_nor_slower_than_20s(tmp_path) -> None:
    res = VALIDATIONS["settling"](quick=True, seed=0, out=tmp_path)
    json.dumps(res)
    assert all(2.0 <= t <= 20.0 for t in res["settle_time_s"]), res["settle_time_s"]
    assert (tmp_path / "twin_settling.png").exists()


def test_quick_dyn_vs_kin_json() -> None:
    res = VALIDATIONS["dyn-vs-kin"](quick=True, seed=0, out=None)
    json.dumps(res)
    assert res["mean_m"] <= 0.01
    assert set(res["gravity_off"]) >= {"mean_m", "median_m", "max_m"}


def test_ranges_file_regeneration_format(tmp_path) -> None:
    from bha_twin.ranges import ActuationRanges
    from bha_twin.twin_ranges import write_ranges

    path = tmp_path / "ranges.json"
    out = write_ranges(path)
    data = json.loads(path.read_text())
    assert data["command"] == "python -m bha_twin.twin_ranges" and "source" in data
    assert len(data["segments"]) == 3
    np.testing.assert_allclose(np.array(data["segments"][0]["pressure_bar"]), COMBOS * 0.9)
    ranges = ActuationRanges.load(path)
    assert ranges.contains(np.full(9, 0.225))  # the home posture is reachable
    assert out["segments"] == data["segments"]


def test_calibration_parameter_vector_round_trip() -> None:
    from bha_twin.calibrate import from_vector, to_vector
    from bha_twin.twin_params import SEG3

    assert from_vector(to_vector(SEG3)) == SEG3
