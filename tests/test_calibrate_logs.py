"""Calibration from logs (issue #19): a twin's log replays exactly on the same twin, and a parameter
altered in the recorded twin is recovered, within its interval, by a fit that starts from the default,
through the command line; the written parameter file loads into make_plant."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bha.experiments.twin_record import RecordConfig, record
from bha.twin import log_fit
from bha.twin.plants import make_plant
from bha.twin.twin_log import read_log
from bha.twin.twin_params import default_params

_SCRIPT = Path(sys.executable).with_name("bha")
BHA = [str(_SCRIPT)] if _SCRIPT.is_file() else [sys.executable, "-m", "bha.experiments.cli"]


def _bha(argv: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "BHA_DEBUG"}
    return subprocess.run([*BHA, *argv], cwd=cwd, capture_output=True, text=True, env=env, timeout=600)


@pytest.mark.parametrize("excitation", ["steps", "sweeps", "babble"])
def test_a_noise_free_log_replays_exactly_and_an_altered_twin_does_not(excitation):
    """The log's convention (command at t[i] held until t[i+1], readings at t[i]) is the replay's."""
    log = record(RecordConfig(seconds=3.0, seed=2, excitation=excitation, noise=False, dropout=0.0, chamber_pressure=True))
    assert log.samples == 76 and (log.length_setpoint is not None) == (excitation == "babble")
    same = log_fit.replay(log, default_params())
    for name in ("lengths", "palm", "chamber_pressure"):
        np.testing.assert_array_equal(same[name], getattr(log, name))
    d = default_params()
    slower = log_fit.replay(log, log_fit.apply_values({"pneumatics.conductance": 0.5 * d.pneumatics.conductance}, d))
    assert np.abs(slower["lengths"] - log.lengths).max() > 1e-3  # the replay does depend on the valves


def test_an_altered_conductance_is_recovered_within_its_interval(tmp_path):
    c0 = default_params().pneumatics.conductance
    true = 1.3 * c0
    log = tmp_path / "log.npz"
    p = _bha(["twin", "record", "--seconds", "20", "--seed", "3", "--set", f"twin.params.pneumatics.conductance={true!r}",
              "--out", str(log), "--json"], tmp_path)
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["rows"] == 501 and read_log(log).samples == 501
    out = tmp_path / "fitted.json"
    p = _bha(["calibrate", str(log), "--params", "pneumatics.conductance", "--holdout", "0.2", "--out", str(out), "--json"], tmp_path)
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout)
    fit = r["parameters"]["pneumatics.conductance"]
    assert fit["initial"] == c0
    assert fit["ci_low"] <= true <= fit["ci_high"], fit
    assert abs(fit["value"] / true - 1) < 0.02 and fit["ci_high"] - fit["ci_low"] < 0.05 * true
    assert r["holdout"]["palm_mean_m"] <= 2e-3 and r["holdout"]["rows"] == 100 and r["fit"]["lengths_rms_m"] < 1e-3
    assert r["out"] == str(out) and r["warnings"] == []
    doc = json.loads(out.read_text())
    assert doc["format"] == "bha-twin-params-v1" and doc["parameters"]["pneumatics.conductance"] == fit["value"]
    assert doc["fitted_to"]["logs"][0]["sha256"] == hashlib.sha256(log.read_bytes()).hexdigest()
    assert doc["fitted_to"]["parameters"] == ["pneumatics.conductance"]
    # the shipped Table I values come along, so the file is a whole twin
    shipped = json.loads((Path(log_fit.param_file.packaged_path())).read_text())["parameters"]
    assert all(doc["parameters"][k] == v for k, v in shipped.items())
    plant = make_plant("twin", params=out)
    assert plant.config.params.pneumatics.conductance == fit["value"]
    assert plant.config.params.segments == default_params().segments


def test_intervals_of_an_undetermined_and_of_a_correlated_parameter():
    """A Jacobian column of zeros (a parameter the logs cannot see) gives an infinite interval, not a zero
    one; two proportional columns give a correlation of +-1; an independent one its exact variance."""
    rng = np.random.default_rng(0)
    a = rng.normal(size=200)
    b = rng.normal(size=200)
    _, half, _ = log_fit._intervals(np.column_stack([a, np.zeros(200)]), 1.0, 198)
    assert np.isfinite(half[0]) and half[1] == np.inf
    _, _, corr = log_fit._intervals(np.column_stack([a, b, a + 1e-4 * b]), 1.0, 197)
    assert abs(corr[0, 2]) > 0.99 and abs(corr[0, 1]) < 0.3
    cov, half, _ = log_fit._intervals(np.column_stack([a]), 4.0, 199)
    assert cov[0, 0] == pytest.approx(4.0 / (a @ a)) and half[0] == pytest.approx(1.972 * np.sqrt(4.0 / (a @ a)), rel=1e-3)
