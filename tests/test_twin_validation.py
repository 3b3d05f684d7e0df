"""Quick validation checks of the twin against the paper and against its own physics contract."""

from __future__ import annotations

import json

import numpy as np
import pytest

from bha.twin.twin import NoiseParams, TwinPlant
from bha.twin.twin_ranges import COMBOS, PAPER_TABLE1_SEG3, measure_segment, relaxed_state
from bha.experiments.twin_validation import VALIDATIONS


def test_validation_registry() -> None:
    assert set(VALIDATIONS) == {"table1", "table1-after", "settling", "repeatability", "fig3", "dyn-vs-kin", "rest", "hysteresis",
                                "pneumatics", "uncertainty"}


def test_table1_segment3_matches_paper_within_2p5mm() -> None:
    plant = TwinPlant(seed=0, noise=NoiseParams(0.0, 0.0))
    rows = np.array([list(k) for k in PAPER_TABLE1_SEG3], dtype=float)
    _, lengths = measure_segment(plant, 2, combos=rows, relaxed=relaxed_state(plant))
    paper = np.array(list(PAPER_TABLE1_SEG3.values()))
    assert np.abs(lengths - paper).max() <= 2.5e-3, np.round((lengths - paper) * 1e3, 2)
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
    assert res["max_error_mm"] <= 2.5 and res["within_2p5mm"]
    assert all(v["others_shorten"] and v["all_max_shorter_than_alone"] for v in res["interdependence"].values())


def test_quick_rest_is_at_rest() -> None:
    res = VALIDATIONS["rest"](quick=True, seed=0, out=None)
    json.dumps(res)
    assert res["palm_p2p_mm"] <= 0.1
    assert res["creep_drift_mm"] > res["palm_p2p_mm"]  # the long memory is on in the twin, and reported


def test_quick_rest_under_sensor_noise() -> None:
    """The closed loop at rest with the default noise: latched valves, the palm still within 0.5 mm."""
    res = VALIDATIONS["rest"](quick=True, seed=0, out=None, noise=True)
    json.dumps(res)
    assert res["noise"] and res["palm_p2p_mm"] <= 0.5, res
    assert res["setpoint_p2p_mbar"] < 5.0  # noise does not keep re-opening the valves


def test_quick_table1_after_contract() -> None:
    from bha.experiments.table1_after import Table1AfterConfig, table1_after

    res = table1_after(Table1AfterConfig.quick(samples=200))
    json.dumps(res)
    assert res["fitted_to_after"] is False
    assert np.array(res["predicted"]).shape == (5, 3) and np.array(res["paper"]).shape == (5, 3)
    change = np.abs(np.array(res["predicted"]) - np.array(res["twin_before"]))
    assert res["moved_gt_2_5mm"] == int(np.sum(change > 2.5e-3)) and res["moved_gt_5mm"] == int(np.sum(change > 5e-3))
    assert (res["paper_moved_gt_2_5mm"], res["paper_moved_gt_5mm"]) == (6, 4)
    err = np.abs(np.array(res["predicted"]) - np.array(res["paper"]))
    assert res["max_error_m"] == pytest.approx(err.max(), abs=1e-6) and res["mean_error_m"] == pytest.approx(err.mean(), abs=1e-6)


def test_quick_settling_palm_criterion(tmp_path) -> None:
    res = VALIDATIONS["settling"](quick=True, seed=0, out=tmp_path)
    json.dumps(res)
    assert all(0.0 < t <= 30.0 for t in res["settle_time_s"]), res["settle_time_s"]
    assert (tmp_path / "twin_settling.png").exists()


def test_quick_dyn_vs_kin_json() -> None:
    res = VALIDATIONS["dyn-vs-kin"](quick=True, seed=0, out=None)
    json.dumps(res)
    assert 0.004 <= res["mean_m"] <= 0.02  # like the robot vs the CC model: ca. 1 cm, from the twin's mechanics
    assert set(res["gravity_off"]) >= {"mean_m", "median_m", "max_m"}
    assert res["gravity_off"]["mean_m"] < res["mean_m"]  # gravity (tip load, shear) adds to the deviation
    assert set(res["contributions"]) >= {"taper", "torsion", "shear", "tip_load", "cable_path", "hysteresis"}
    assert len(res["per_posture"]["error_m"]) == res["n"]
    lo, hi = res["band_m"]  # the band of the shipped sensitivity run (models/uncertainty.json)
    assert lo < res["band_nominal_m"] < hi and res["band_source"] == "models/uncertainty.json"


def test_pneumatics_rise_times_contract() -> None:
    res = VALIDATIONS["pneumatics"](quick=True, seed=0, out=None)
    json.dumps(res)
    rise = res["rise_s"]
    assert set(rise) == {"fill_short", "fill_long", "vent_short", "vent_long"}
    assert all(0.05 <= v <= 2.0 for v in rise.values()), rise  # sector chambers: several times the round tubes' volume
    assert rise["fill_long"] > rise["fill_short"]


def test_ranges_file_regeneration_format(tmp_path) -> None:
    from bha.twin.ranges import ActuationRanges
    from bha.twin.twin_ranges import write_ranges

    path = tmp_path / "ranges.json"
    out = write_ranges(path)
    data = json.loads(path.read_text())
    assert data["command"] == "python -m bha.twin.twin_ranges" and "source" in data
    assert len(data["segments"]) == 3
    np.testing.assert_allclose(np.array(data["segments"][0]["pressure_bar"]), COMBOS * 0.9)
    ranges = ActuationRanges.load(path)
    assert ranges.contains(np.full(9, 0.225))  # the home posture is reachable
    assert out["segments"] == data["segments"]


def test_calibration_parameter_vector_round_trip() -> None:
    from bha.twin.calibrate import FITTED, from_vector, to_vector
    from bha.twin.twin_params import default_params

    params = default_params()
    assert from_vector(to_vector(params), params) == params
    assert len(FITTED) < 15  # fewer parameters than Table I's 15 numbers


def test_calibration_recovers_a_known_parameter() -> None:
    """Table I of a twin whose frame is 30 % stiffer: the fit of the frame alone finds it."""
    from dataclasses import replace

    from bha.twin.calibrate import calibrate, table1_seg3
    from bha.twin.twin_params import default_params, derived_params

    truth = default_params()
    seg3 = truth.segments[2]
    stiff = replace(seg3, frame_axial=1.3 * seg3.frame_axial)
    target = table1_seg3(derived_params(replace(truth, segments=(*truth.segments[:2], stiff))))
    fitted, report = calibrate(max_nfev=20, start=truth, fit=("segments[2].frame_axial",), target=target)
    assert fitted.segments[2].frame_axial == pytest.approx(stiff.frame_axial, rel=0.01)
    assert report["max_abs_residual_mm"] < 0.05
