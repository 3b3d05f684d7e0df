"""`bha sweep` on local processes: the grid, its checks, the outputs, resume, retries (issue 12)."""

from __future__ import annotations

import json
import sys

import pytest
from sweep_helpers import always_fail, fail_first_attempt

from bha.experiments.engine.backends import stream
from bha.experiments.cli import main

CONTRACT = ["sweep", "babbling.sigma=0.0025,0.005", "--seeds", "2", "--samples", "600", "--plant", "cc", "--json"]


def run_cli(capsys, args: list[str]) -> tuple[int, str, str]:
    code = main(args)
    cap = capsys.readouterr()
    return code, cap.out, cap.err


@pytest.mark.parametrize("spec, named", [
    ("babbling.sigmax=0.1", "babbling.sigmax: unknown parameter"),
    ("nothing.sigma=0.1", "nothing.sigma: unknown parameter"),
    ("babbling.sigma=abc", "babbling.sigma=abc: need a finite number"),
    ("babbling.sigma=-0.1", "babbling.sigma=-0.1: sigma: need a finite value >= 0"),
    ("trial.samples=1.5", "trial.samples=1.5: need an integer"),
    ("trial.seed=1,2", "trial.seed: set by --seed"),
    ("babbling.sigma", "babbling.sigma: need NAME=V1,V2,..."),
    ("twin.stiffness_scale=1,2", "twin.stiffness_scale=1.0: only with --plant twin"),
    ("feedback.alpha=0.1", "feedback.alpha: the feedback protocol is off"),
])
def test_bad_names_and_values_are_one_line_exit_2(capsys, tmp_path, spec, named):
    code, out, err = run_cli(capsys, ["sweep", spec, "--out", str(tmp_path / "s")])
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("bha sweep: error: ") and named in err, err
    assert not (tmp_path / "s").exists()


def test_bad_settings_and_backends_are_refused_before_any_run(capsys, tmp_path, monkeypatch):
    code, _, err = run_cli(capsys, ["sweep", "trial.sample_rate_hz=3", "--plant", "twin", "--out", str(tmp_path / "a")])
    assert code == 2 and "trial.sample_rate_hz=3: the twin plant refuses this setting" in err and err.count("\n") == 1
    code, _, err = run_cli(capsys, ["sweep", "delays", "babbling.sigma=0.1", "--out", str(tmp_path / "b")])
    assert code == 2 and "delays: a preset takes no NAME=VALUES" in err
    code, _, err = run_cli(capsys, ["sweep", "babbling.sigma=0.1", "--rates", "5", "--out", str(tmp_path / "c")])
    assert code == 2 and "--rates: only for the delays preset" in err
    monkeypatch.setitem(sys.modules, "ray", None)  # as if the [ray] extra were not installed
    code, _, err = run_cli(capsys, ["sweep", "babbling.sigma=0.1", "--backend", "ray", "--out", str(tmp_path / "d")])
    assert code == 2 and err.count("\n") == 1 and "--backend: ray is not installed (pip install 'bha-twin[ray]'" in err


def test_contract_sweep_writes_outputs_and_resumes_after_a_kill(capsys, tmp_path):
    out = tmp_path / "sweep"
    code, text, _ = run_cli(capsys, CONTRACT + ["--out", str(out), "--workers", "2"])
    assert code == 0
    runs = json.loads(text)["runs"]
    assert [(r["params"], r["seed"]) for r in runs] == [({"babbling.sigma": s}, seed) for s in (0.0025, 0.005) for seed in (0, 1)]
    assert all(set(r) == {"params", "seed", "final_mean_m", "final_median_m"} and 0 < r["final_median_m"] < 0.5 for r in runs)
    assert len({r["final_mean_m"] for r in runs}) == 4  # seeds and sigma both matter
    for name in ("config.json", "results.json", "results.csv", "report.md", "babbling.sigma.png"):
        assert (out / name).is_file(), name
    doc = json.loads((out / "results.json").read_text())
    assert [s["seeds"] for s in doc["settings"]] == [[0, 1], [0, 1]] and doc["runs"][0]["samples"] == [0, 600]
    csv = (out / "results.csv").read_text().splitlines()
    assert csv[0].startswith("babbling.sigma,seed,final_mean_m,final_median_m") and len(csv) == 5
    assert "| 0.0025 | 2 |" in (out / "report.md").read_text()
    page = (out / "report.html").read_text()  # a row per setting in the headline, the plot inlined
    assert "babbling.sigma = 0.0025 (2 seeds)" in page.split('id="headline"')[1] and "data:image/png;base64," in page
    # A kill during the last run: its row and trial files never written; the other rows stay.
    setting = out / "babbling.sigma=0.005"
    for f in [setting / "run_seed1.json", *setting.glob("trial_1_seed1*")]:
        f.unlink()
    code, again, _ = run_cli(capsys, CONTRACT + ["--out", str(out), "--resume"])
    assert code == 0 and json.loads(again)["runs"] == runs and (setting / "run_seed1.json").is_file()
    code, _, err = run_cli(capsys, ["sweep", "babbling.sigma=0.0025", "--seeds", "2", "--samples", "600", "--out", str(out), "--resume"])
    assert code == 2 and "differs from this run's configuration" in err


def test_a_failed_run_is_retried_once_then_reported(tmp_path):
    for workers in (1, 2):
        folder = tmp_path / f"w{workers}"
        folder.mkdir()
        got = sorted(stream(fail_first_attempt, [(str(folder), x) for x in range(3)], workers=workers))
        assert got == [(0, 0, None), (1, 1, None), (2, 4, None)]
        failed = sorted(stream(always_fail, [(7,), (8,)], workers=workers))
        assert failed == [(0, None, "ValueError: run 7 cannot run second line"), (1, None, "ValueError: run 8 cannot run second line")]


def test_a_failing_setting_is_a_row_with_its_error_and_the_sweep_goes_on(tmp_path):
    from bha.experiments.babble import TrialConfig
    from bha.experiments.sweep import run_sweep
    from bha.experiments.sweep_runs import make_runs

    base = TrialConfig(plant="twin", samples=4, eval_every=4, settle_s=0.2, feedback=False, heldout=0)
    runs = make_runs(base, [(("trial.sample_rate_hz", 3.0),), (("trial.sample_rate_hz", 5.0),)], [0])
    rows = run_sweep(runs, {"test": 1}, ["trial.sample_rate_hz"], out=tmp_path, workers=1, plant="twin")
    assert rows[0]["error"].startswith("ValueError: sample_period") and rows[0]["final_mean_m"] is None
    assert rows[1]["error"] is None and rows[1]["final_mean_m"] > 0
    assert "## Failed runs (after one retry)" in (tmp_path / "report.md").read_text()
    assert not (tmp_path / "trial.sample_rate_hz=3" / "run_seed0.json").exists()  # a resume runs it again
