"""`--twin-params PATH` (issue #19): every command that builds a twin reads a bha-twin-params-v1 file
through one check (one line naming the file, exit 2, nothing written), runs on that twin, and records
the file with its SHA-256; a resume refuses a changed file. ``BHAReach-v0(twin_params=PATH)`` too."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from bha.experiments.cli import main
from bha.experiments.engine import run_folder as rf
from bha.twin import param_file

SLOW = 1e-9  # [m^3/(s Pa)] a valve conductance well below the shipped one: the chambers fill visibly slower


def _params(tmp_path: Path, name: str = "slow.json", **values: float) -> Path:
    doc = json.loads(param_file.packaged_path().read_text())
    doc["parameters"].update(values)
    path = tmp_path / name
    path.write_text(json.dumps(doc))
    return path


def _bad_files(tmp_path: Path) -> dict[str, tuple[Path, str]]:
    (tmp_path / "text.json").write_text("not json {")
    (tmp_path / "other.json").write_text(json.dumps({"format": "bha-run-v1", "parameters": {"total_mass": 2.0}}))
    doc = json.loads(param_file.packaged_path().read_text())
    doc["parameters"]["pneumatics.no_such_field"] = 1.0
    (tmp_path / "unknown.json").write_text(json.dumps(doc))
    doc["parameters"] = {"total_mass": "heavy"}
    (tmp_path / "word.json").write_text(json.dumps(doc))
    return {"text": (tmp_path / "text.json", "cannot read it as JSON"), "other": (tmp_path / "other.json", "not a bha-twin-params-v1 file"),
            "unknown": (tmp_path / "unknown.json", "no_such_field"), "word": (tmp_path / "word.json", "total_mass"),
            "missing": (tmp_path / "missing.json", "no such file")}


# the commands that build a twin; --twin-params comes first, so its check is the one that answers
COMMANDS = {
    "babble": ["babble", "--plant", "twin", "--quick"],
    "evaluate": ["evaluate", "--plant", "twin", "LEARNER.npz"],
    "validate": ["validate", "table1"],
    "nonstationary": ["nonstationary", "fig10a", "--plant", "twin", "--quick"],
    "sweep": ["sweep", "babbling.rate=0.1,0.2", "--plant", "twin"],
    "render": ["render", "posture", "--quick"],
}


def _run(argv: list[str], capsys) -> tuple[int, list[str], str]:
    code = main(argv)
    cap = capsys.readouterr()
    return code, cap.err.strip().splitlines(), cap.out


@pytest.mark.parametrize("command", COMMANDS)
@pytest.mark.parametrize("case", ["text", "other", "unknown", "word", "missing"])
def test_a_bad_parameter_file_is_one_line_naming_it_exit_2_and_nothing_is_written(tmp_path, capsys, monkeypatch, command, case):
    monkeypatch.chdir(tmp_path)
    path, why = _bad_files(tmp_path)[case]
    before = sorted(p.name for p in tmp_path.iterdir())
    name, *rest = COMMANDS[command]
    code, err, _ = _run([name, "--twin-params", str(path), *rest, "--out", str(tmp_path / "out")], capsys)
    assert code == 2 and len(err) == 1, err
    assert err[0].startswith(f"bha {name}: error: --twin-params: ") and str(path) in err[0] and why in err[0], err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == before


@pytest.mark.parametrize("argv", [["babble", "--plant", "cc", "--quick"], ["sweep", "babbling.rate=0.1,0.2"],
                                  ["nonstationary", "fig10a", "--plant", "cc", "--quick"], ["validate", "fig3", "--plant", "cc"]])
def test_twin_params_on_the_cc_plant_is_refused(tmp_path, capsys, argv):
    code, err, _ = _run([*argv, "--twin-params", str(_params(tmp_path)), "--out", str(tmp_path / "out")], capsys)
    assert code == 2 and len(err) == 1 and "--twin-params: " in err[0] and "twin" in err[0].split("--twin-params: ")[1], err
    assert not (tmp_path / "out").exists()


def test_a_validation_that_builds_its_own_twins_refuses_a_parameter_file(tmp_path, capsys):
    code, err, _ = _run(["validate", "uncertainty", "--twin-params", str(_params(tmp_path))], capsys)
    assert code == 2 and len(err) == 1 and "--twin-params: validation 'uncertainty'" in err[0] and "pneumatics" in err[0], err


def test_validate_runs_on_the_file_s_twin_and_config_json_names_it_with_its_hash(tmp_path, capsys):
    """A slower valve in the file gives slower chamber rises than the shipped twin; config.json and the
    result record the file and its SHA-256."""
    slow = _params(tmp_path, **{"pneumatics.conductance": SLOW})
    code, _, out = _run(["validate", "pneumatics", "--json"], capsys)
    assert code == 0
    shipped = json.loads(out)
    code, err, out = _run(["validate", "pneumatics", "--json", "--twin-params", str(slow), "--out", str(tmp_path / "v")], capsys)
    assert code == 0, err
    fitted = json.loads(out)
    for k, v in shipped["rise_s"].items():
        assert fitted["rise_s"][k] > 1.5 * v, (k, fitted["rise_s"][k], v)
    record = {"twin_params": {"path": str(slow), "sha256": rf.sha256(slow)}}
    assert fitted["inputs"] == record and "inputs" not in shipped
    config = json.loads((tmp_path / "v" / "config.json").read_text())
    assert config["kind"] == "validate" and config["inputs"] == record and config["twin_params"] == str(slow)
    assert json.loads((tmp_path / "v" / "pneumatics_twin.json").read_text())["inputs"] == record


def test_validate_refuses_an_out_folder_whose_config_json_bha_did_not_write(tmp_path, capsys):
    (tmp_path / "config.json").write_text("{}")
    code, err, _ = _run(["validate", "pneumatics", "--out", str(tmp_path)], capsys)
    assert code == 2 and len(err) == 1 and "--out: " in err[0] and "already holds files" in err[0], err
    code, err, _ = _run(["validate", "pneumatics", "--out", str(tmp_path), "--overwrite"], capsys)
    assert code == 2 and len(err) == 1 and "--overwrite: " in err[0] and "config.json with bha's" in err[0], err
    assert (tmp_path / "config.json").read_text() == "{}"


def test_babble_s_trial_reads_the_file_once_records_it_and_a_resume_refuses_it_changed(tmp_path, capsys):
    from bha.experiments.babble import TrialConfig, resume_config_json, run_inputs
    from bha.experiments.cli.babble import add_arguments, config_from_args
    from bha.experiments.cli.checks import Parser

    slow = _params(tmp_path, **{"pneumatics.conductance": SLOW})
    argv = ["--plant", "twin", "--quick", "--twin-params", str(slow), "--out", str(tmp_path / "run")]
    parser = Parser(prog="bha babble")
    add_arguments(parser)
    config = config_from_args(parser.parse_args(argv))
    assert config.twin_params == str(slow) and config.model_config().params.pneumatics.conductance == SLOW
    assert TrialConfig(plant="twin").model_config() is None  # nothing to apply: the shipped twin
    # left out at its default: a run folder written before the field existed still resumes
    assert "twin_params" not in resume_config_json(TrialConfig()) and resume_config_json(config)["twin_params"] == str(slow)
    assert run_inputs(config)["twin_params"] == slow and run_inputs(TrialConfig())["twin_params"] is None
    rf.write_run_config(tmp_path / "run", resume_config_json(config), "babble", run_inputs(config))
    assert json.loads((tmp_path / "run" / "config.json").read_text())["inputs"]["twin_params"]["sha256"] == rf.sha256(slow)
    slow.write_text(slow.read_text().replace('"format"', '"note": "edited", "format"'))
    code, err, _ = _run(["babble", *argv, "--resume"], capsys)
    assert code == 2 and len(err) == 1 and "input twin_params" in err[0] and str(slow) in err[0] and "changed" in err[0], err


def test_sweep_runs_carry_the_file_and_a_sweep_over_it_is_refused(tmp_path, capsys):
    from bha.experiments.cli.checks import Parser
    from bha.experiments.cli.sweep import _config, add_arguments
    from bha.experiments.engine.results import to_jsonable

    slow = _params(tmp_path, **{"pneumatics.conductance": SLOW})
    parser = Parser(prog="bha sweep")
    add_arguments(parser)
    config = _config(parser.parse_args(["babbling.rate=0.1,0.2", "--plant", "twin", "--twin-params", str(slow)]))
    runs = config.runs()
    assert to_jsonable(config)["twin_params"] == str(slow)
    assert "twin_params" not in to_jsonable(_config(parser.parse_args(["babbling.rate=0.1,0.2", "--plant", "twin"])))
    assert {r.trial.twin_params for r in runs} == {str(slow)}
    assert {r.trial.model_config().params.pneumatics.conductance for r in runs} == {SLOW}
    code, err, _ = _run(["sweep", f"trial.twin_params={slow}", "--plant", "twin", "--out", str(tmp_path / "s")], capsys)
    assert code == 2 and len(err) == 1 and "trial.twin_params: set by --twin-params" in err[0], err


def test_nonstationary_gives_the_file_to_the_twin_alone(tmp_path):
    from bha.experiments.nonstationary import nonstationary_plant, run_inputs
    from bha.experiments.nonstationary_run import run_preset

    slow = _params(tmp_path, **{"pneumatics.conductance": SLOW})
    cc, twin = run_preset("fig10a", tmp_path / "ns", ("cc", "twin"), quick=True, twin_params=str(slow)).configs
    assert (cc.twin_params, twin.twin_params) == ("", str(slow))
    assert run_inputs(twin)["twin_params"] == slow and run_inputs(cc)["twin_params"] is None
    assert nonstationary_plant(twin, 0).plant.config.params.pneumatics.conductance == SLOW


def test_render_and_evaluate_build_the_file_s_twin(tmp_path):
    from bha.experiments.cli.checks import Parser
    from bha.experiments.cli.render import add_arguments, config_from_args
    from bha.experiments.render import _twin

    slow = _params(tmp_path, **{"pneumatics.conductance": SLOW})
    parser = Parser(prog="bha render")
    add_arguments(parser)
    config = config_from_args(parser.parse_args(["posture", "--quick", "--twin-params", str(slow)]))
    assert _twin(config.seed, config.twin_params).config.params.pneumatics.conductance == SLOW
    assert _twin(0).config.params.pneumatics.conductance != SLOW


def test_evaluate_on_the_file_s_twin_names_it(tmp_path):
    """One target, held 20 s on the twin: cheap; the summary records the file."""
    from bha.experiments.evaluate import evaluate_learner
    from bha.learning.llm import LocalLinearMap

    slow = _params(tmp_path, **{"pneumatics.conductance": SLOW})
    learner = tmp_path / "learner.npz"
    LocalLinearMap(np.zeros(3), np.full(9, 0.225)).save(learner, grid_radii=np.array([0.1, 0.2]), grid_polar=np.array([0.3, 0.6]))
    res = evaluate_learner(learner, "twin", np.array([[0.0, 0.0, 0.7]]), twin_params=slow)
    assert res["inputs"] == {"twin_params": {"path": str(slow), "sha256": rf.sha256(slow)}} and res["n"] == 1


def test_bha_reach_env_and_its_vector_env_run_the_file_s_twin(tmp_path):
    gym = pytest.importorskip("gymnasium")
    import bha.gym  # noqa: F401 - registers BHAReach-v0
    from bha.gym.vector_env import BHAReachVectorEnv

    slow = _params(tmp_path, **{"pneumatics.conductance": SLOW})
    env = gym.make("BHAReach-v0", twin_params=slow)
    assert env.unwrapped.plant.config.params.pneumatics.conductance == SLOW
    vec = BHAReachVectorEnv(num_envs=1, twin_params=str(slow))
    assert vec.plant.template.config.params.pneumatics.conductance == SLOW
    bad = _bad_files(tmp_path)["unknown"][0]
    with pytest.raises(ValueError, match="no_such_field"):
        gym.make("BHAReach-v0", twin_params=bad)
    with pytest.raises(ValueError, match="twin_params: a parameter file only with plant='twin'"):
        gym.make("BHAReach-v0", plant="cc", twin_params=slow)
