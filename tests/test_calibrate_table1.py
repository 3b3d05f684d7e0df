"""`bha calibrate --table1` (issue #19): the shipped Table I fit through the same command as the log fit.
Its arguments are checked before any work (one line naming the option, exit 2, nothing written); the
full fit takes minutes, so only a one-parameter, one-evaluation run (about 10 s) is run here: it writes
a bha-twin-params-v1 file that loads, carries the start file's other values and names the start file."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest

from bha.experiments.cli import main
from bha.twin import calibrate, param_file
from bha.twin.twin_params import load_params

ONE = "segments[2].frame_axial"


def _run(argv: list[str], capsys) -> tuple[int, list[str], str]:
    code = main(argv)
    cap = capsys.readouterr()
    return code, cap.err.strip().splitlines(), cap.out


@pytest.mark.parametrize("argv, answer", [
    (["--table1", "LOG"], "LOG.npz: --table1 fits the paper's table, not logs"),
    (["--table1", "--holdout", "0.1"], "--holdout: only for a fit to logs"),
    (["--table1", "--params", "pneumatics.conductance"], "--params: 'pneumatics.conductance' is not a Table I fit parameter"),
    (["--table1", "--params", f"{ONE},{ONE}"], "--params: a name given twice"),
    (["--table1", "--max-nfev", "0"], "--max-nfev: need an integer in 1.."),
    (["--table1", "--out", "/proc/p.json"], "--out: /proc/p.json is under /proc"),
    (["--table1", "--twin-params", "START"], "--twin-params: parameter file START: not a bha-twin-params-v1 file"),
    (["--params", ONE, "--out", "OUT"], "LOG.npz: required (or --table1"),
    (["LOG", "--out", "OUT"], "--params: required (or --table1"),
])
def test_bad_table1_arguments_are_one_line_naming_the_option_exit_2_before_any_work(tmp_path, capsys, monkeypatch, argv, answer):
    monkeypatch.chdir(tmp_path)
    Path("LOG").write_bytes(b"")  # a file (the log's own check is the log fit's, tests/test_twin_log.py)
    Path("START").write_text(json.dumps({"format": "bha-run-v1"}))
    code, err, _ = _run(["calibrate", *argv], capsys)
    assert code == 2 and len(err) == 1 and err[0].startswith(f"bha calibrate: error: {answer}"), err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["LOG", "START"]


def test_table1_defaults_are_the_shipped_fit_s():
    from bha.experiments.cli.calibrate import _config, add_arguments
    from bha.experiments.cli.checks import Parser
    from bha.experiments.twin_calibrate import Table1Config

    parser = Parser(prog="bha calibrate")
    add_arguments(parser)
    config = _config(parser.parse_args(["--table1"]))
    assert config == Table1Config(out=str(param_file.packaged_path()), params=(), start="", max_nfev=40)
    assert config.fit() == calibrate.FITTED and config.start_path() == str(param_file.packaged_path())


def test_a_one_evaluation_table1_fit_writes_a_parameter_file_that_loads(tmp_path, capsys):
    start = tmp_path / "start.json"
    start.write_bytes(param_file.packaged_path().read_bytes())
    out = tmp_path / "fitted.json"
    code, err, printed = _run(["calibrate", "--table1", "--params", ONE, "--max-nfev", "1", "--twin-params", str(start),
                               "--out", str(out), "--json"], capsys)
    assert code == 0, err
    result = json.loads(printed)
    doc = param_file.read(out)
    shipped = json.loads(start.read_text())
    assert result["out"] == str(out) and result["command"] == doc["fitted_to"]["command"] == "bha calibrate --table1"
    assert doc["fitted_to"]["parameters"] == [ONE]
    assert doc["fitted_to"]["start"] == {"path": str(start), "sha256": hashlib.sha256(start.read_bytes()).hexdigest()}
    assert set(doc["parameters"]) == set(shipped["parameters"])  # the others carried along
    assert {k: v for k, v in doc["parameters"].items() if k != ONE} == {k: v for k, v in shipped["parameters"].items() if k != ONE}
    lo, hi = calibrate.PARAMETERS[ONE][1:]
    assert lo <= doc["parameters"][ONE] <= hi and result["fitted"][ONE]["value"] == doc["parameters"][ONE]
    assert load_params(str(out)).segments[2].frame_axial == doc["parameters"][ONE]
    assert len(result["residual_mm"]) == 5 and result["evaluations"] >= 1
