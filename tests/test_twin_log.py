"""Robot logs (bha.twin.twin_log, issue #19): a good log reads back as written; every bad one is refused
with one line naming the file and the field, through the reader and through `bha calibrate` (exit 2,
before any simulation, nothing written)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bha.twin.twin_log import FORMAT, read_log, write_log
from bha.twin.twin_log import TwinLog

_SCRIPT = Path(sys.executable).with_name("bha")
BHA = [str(_SCRIPT)] if _SCRIPT.is_file() else [sys.executable, "-m", "bha.experiments.cli"]
N = 60


def _good() -> dict[str, np.ndarray]:
    rng = np.random.default_rng(0)
    palm = np.tile([0.0, 0.0, 0.9], (N, 1)) + rng.normal(0, 1e-3, (N, 3))
    palm[[5, 6, 30]] = np.nan  # dropouts: whole rows
    return {"format": np.array(FORMAT), "sample_period": np.array(0.04), "t": np.arange(N) * 0.04,
            "pressure_setpoint": rng.uniform(0, 0.9, (N, 9)), "lengths": 0.2 + rng.normal(0, 1e-3, (N, 9)), "palm": palm,
            "chamber_pressure": rng.uniform(0, 0.9, (N, 9)), "length_setpoint": np.full((N, 9), 0.22)}


def _write(path: Path, **changes: object) -> Path:
    arrays = {**_good(), **changes}
    np.savez(path, **{k: v for k, v in arrays.items() if v is not None})  # np.savez itself: the hostile writer
    return path


def test_a_log_reads_back_as_written(tmp_path):
    a = _good()
    log = TwinLog(t=a["t"], sample_period=0.04, pressure_setpoint=a["pressure_setpoint"], lengths=a["lengths"], palm=a["palm"],
                  chamber_pressure=a["chamber_pressure"], length_setpoint=a["length_setpoint"])
    write_log(tmp_path / "log.npz", log)
    back = read_log(tmp_path / "log.npz")
    for name in ("t", "pressure_setpoint", "lengths", "palm", "chamber_pressure", "length_setpoint"):
        np.testing.assert_array_equal(getattr(back, name), getattr(log, name))
    assert back.sample_period == 0.04 and len(back.sha256) == 64 and back.source == str(tmp_path / "log.npz")
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # atomic: no temporary left behind


def _bad_cases() -> dict[str, tuple[dict, str]]:
    g = _good()
    t_back = g["t"].copy()
    t_back[10] = t_back[8]
    t_jitter = g["t"].copy()
    t_jitter[20] += 0.01
    palm_partial = g["palm"].copy()
    palm_partial[3, 1] = np.nan
    lengths_nan = g["lengths"].copy()
    lengths_nan[7, 2] = np.nan
    palm_inf = g["palm"].copy()
    palm_inf[2, 0] = np.inf
    return {  # name -> (changed fields, words the message must hold besides the file)
        "missing lengths": ({"lengths": None}, "missing field(s) lengths"),
        "unknown field": ({"chamber_pressures": g["chamber_pressure"]}, "unknown field(s) chamber_pressures"),
        "wrong format": ({"format": np.array("bha-twin-log-v0")}, "format:"),
        "lengths in mm": ({"lengths": g["lengths"] * 1e3}, "lengths: value"),
        "pressure in Pa": ({"pressure_setpoint": g["pressure_setpoint"] * 1e5}, "pressure_setpoint: value"),
        "chamber pressure in kPa": ({"chamber_pressure": g["chamber_pressure"] * 100}, "chamber_pressure: value"),
        "palm in mm": ({"palm": g["palm"] * 1e3}, "palm: row"),
        "t backwards": ({"t": t_back}, "t: not strictly increasing at row 10"),
        "t irregular": ({"t": t_jitter}, "t: step"),
        "t 2-D": ({"t": g["t"][:, None]}, "t: need shape (N,)"),
        "palm all NaN": ({"palm": np.full((N, 3), np.nan)}, "palm: every row is NaN"),
        "palm row partly NaN": ({"palm": palm_partial}, "palm: row 3 is partly NaN"),
        "palm inf": ({"palm": palm_inf}, "palm: holds inf at row 2"),
        "lengths NaN": ({"lengths": lengths_nan}, "lengths: holds NaN or inf at row 7"),
        "8 bellows": ({"lengths": g["lengths"][:, :8]}, "lengths: need shape (60, 9)"),
        "rows differ": ({"palm": g["palm"][:-1]}, "palm: need shape (60, 3)"),
        "period 0": ({"sample_period": np.array(0.0)}, "sample_period: need one number"),
        "complex": ({"lengths": g["lengths"].astype(complex)}, "lengths: need real numbers"),
        "text setpoint": ({"pressure_setpoint": np.full((N, 9), "a")}, "pressure_setpoint: need real numbers"),
        "a pickle": ({"palm": np.array([{"x": 1}], dtype=object)}, "pickle"),
    }


@pytest.mark.parametrize("case", list(_bad_cases()))
def test_a_bad_log_is_refused_naming_the_file_and_the_field(tmp_path, case):
    changes, words = _bad_cases()[case]
    path = _write(tmp_path / "bad.npz", **changes)
    with pytest.raises(ValueError) as info:
        read_log(path)
    msg = str(info.value)
    assert str(path) in msg and words in msg, msg
    assert "\n" not in msg


def test_a_file_that_is_no_npz_is_refused(tmp_path):
    (tmp_path / "log.npz").write_text("t,lengths\n0,0.2\n")
    with pytest.raises(ValueError, match="not a readable npz archive"):
        read_log(tmp_path / "log.npz")


def _bha(argv: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "BHA_DEBUG"}
    return subprocess.run([*BHA, *argv], cwd=cwd, capture_output=True, text=True, env=env, timeout=120)


@pytest.mark.parametrize("case", ["lengths in mm", "t backwards", "palm all NaN", "a pickle", "too short", "unknown parameter",
                                  "a constant", "bad period"])
def test_bha_calibrate_refuses_bad_input_in_one_line_exit_2(tmp_path, case):
    params = "pneumatics.conductance"
    if case in _bad_cases():
        path = _write(tmp_path / "bad.npz", **_bad_cases()[case][0])
        words = [str(path), _bad_cases()[case][1]]
    elif case == "too short":  # 59 rows x 0.8: 46 fitted rows for two parameters
        path, params, words = _write(tmp_path / "bad.npz"), "pneumatics.conductance,total_mass", ["too short to identify 2 parameter"]
    elif case == "bad period":  # the twin's valves tick at 25 Hz
        path = _write(tmp_path / "bad.npz", sample_period=np.array(0.05), t=np.arange(N) * 0.05)
        words = ["sample_period: 0.05 s is not a multiple"]
    else:
        path = _write(tmp_path / "bad.npz")
        params, words = ("pneumatics.nosuch", ["--params: pneumatics.nosuch: no such twin parameter"]) if case == "unknown parameter" \
            else ("gravity", ["--params: gravity: a const value"])
    p = _bha(["calibrate", str(path), "--params", params, "--holdout", "0.2", "--out", str(tmp_path / "p.json"), "--json"], tmp_path)
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("bha calibrate: error: "), p.stderr
    assert all(w in lines[0] for w in words), lines[0]
    assert not (tmp_path / "p.json").exists() and p.stdout == ""
