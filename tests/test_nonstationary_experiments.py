"""Figs. 10a/10b/11 and the Table I drift as quick runs (issue #6): reports, learning off, CLI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from bha.twin.cc_plant import CCPlant
from bha.experiments.cli import main as cli_main
from bha.experiments.nonstationary import NonstationaryConfig, default_grid, learning_off_branch, nonstationary_trial
from bha.experiments.nonstationary_run import run_experiment
from bha.experiments.table1_drift import Table1DriftConfig, table1_drift
from bha.learning.goal_babbling import GoalBabbler
from bha.learning.workspace import psi, target_grid
from promises import assert_same_bits  # same machine, same bits (tests/promises.py)


@pytest.fixture(scope="module")
def grid():
    return default_grid(NonstationaryConfig.quick("fig10a"))


@pytest.mark.parametrize("experiment", ["fig10a", "fig10b", "fig11"])
def test_quick_cc_run_writes_the_report(experiment: str, grid, tmp_path: Path) -> None:
    cfg = NonstationaryConfig.quick(experiment, "cc", workers=1)
    trials, metrics = run_experiment(cfg, out=tmp_path, grid=grid)
    for name in ("config.json", "grid.json", "curves.npz", "metrics.json", "report.md", f"{experiment}.png"):
        assert (tmp_path / name).is_file(), name
    curves = np.load(tmp_path / "curves.npz", allow_pickle=False)
    assert curves["on_mean"].shape == (1, len(cfg.eval_points())) == curves["off_max"].shape
    i_s = cfg.eval_points().index(cfg.onset)
    # off is the same run as on up to T_s
    assert_same_bits(curves["on_mean"][:, : i_s + 1], curves["off_mean"][:, : i_s + 1])
    report = (tmp_path / "report.md").read_text()
    assert "learning on beats learning off at T in the mean error" in report and ("met" in report or "MISSED" in report)
    assert {c["text"] for c in metrics["claims"]} >= {"learning on beats learning off at T in the max error"}
    headline = (tmp_path / "report.html").read_text().split('id="headline"')[1].split("</table>")[0]
    assert "learning on beats learning off at T in the mean error" in headline and ("met" in headline or "missed" in headline)
    if experiment == "fig11":
        np.testing.assert_allclose(curves["gamma"][[0, i_s, -1]], [0.5, 0.5, 1.0])


def test_learning_off_really_freezes_g(grid) -> None:
    plant = CCPlant(seed=1)
    b = GoalBabbler(plant, psi(target_grid(grid)), seed=1)
    for _ in range(300):
        b.step()
    off = learning_off_branch(b)
    before = off.llm.state_dict()
    for _ in range(500):
        off.step()
        b.step()
    after = off.llm.state_dict()
    assert after["size"] == before["size"]
    assert_same_bits(after["prototypes"], before["prototypes"])
    assert_same_bits(after["blocks"], before["blocks"])
    assert not np.array_equal(b.llm.state_dict()["blocks"][: before["size"]], before["blocks"])  # on keeps learning
    assert off.t == b.t  # and off keeps exploring


def test_trials_are_seeded(grid) -> None:
    cfg = NonstationaryConfig.quick("fig10b", "cc", samples=400, onset=200, eval_every=100)
    a = nonstationary_trial(cfg, 0, 11, grid.to_dict())
    b = nonstationary_trial(cfg, 0, 11, grid.to_dict())
    assert a["on"]["mean"] == b["on"]["mean"] and a["off"]["max"] == b["off"]["max"]
    assert a["drift"] == b["drift"]


@pytest.mark.parametrize("experiment", ["fig10b", "fig11"])
def test_quick_twin_trial(experiment: str, grid) -> None:
    cfg = NonstationaryConfig(experiment=experiment, plant="twin", samples=200, onset=100, eval_every=50, trials=1, settle_s=1.0, growth_step=0.05)
    r = nonstationary_trial(cfg, 0, 5, grid.to_dict())
    assert len(r["on"]["mean"]) == len(r["off"]["mean"]) == 5
    assert all(np.isfinite(r["on"]["max"])) and all(np.isfinite(r["off"]["max"]))


def test_table1_drift_quick(tmp_path: Path) -> None:
    res = table1_drift(Table1DriftConfig(samples=300), out=tmp_path)
    assert (tmp_path / "report.md").is_file() and (tmp_path / "table1_drift.json").is_file()
    d = np.array(res["delta_m"])
    assert d.shape == (3, 8, 3)
    assert np.abs(d).max() > 2.5e-3 and np.abs(d).max() < 0.012  # moved, by millimetres


def test_config_validation() -> None:
    with pytest.raises(ValueError, match="experiment"):
        NonstationaryConfig(experiment="fig12")
    with pytest.raises(ValueError, match="onset"):
        NonstationaryConfig(samples=1000, onset=1000)
    with pytest.raises(ValueError, match="eval_every"):
        NonstationaryConfig(samples=1000, onset=500, eval_every=300)
    with pytest.raises(ValueError, match="samples"):
        NonstationaryConfig.scaled("fig10a", "cc", 1001)


def test_cli_quick(tmp_path: Path, capsys) -> None:
    assert cli_main(["nonstationary", "fig10a", "--quick", "--plant", "cc", "--samples", "400", "--out", str(tmp_path), "--json", "--workers", "1"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert "cc" in out and out["cc"]["claims"]
    assert (tmp_path / "report.md").is_file() and (tmp_path / "cc" / "curves.npz").is_file()


def test_trials_recovered_from_the_progress_log(grid, tmp_path: Path, capsys) -> None:
    from bha.experiments.nonstationary_report import trials_from_log

    cfg = NonstationaryConfig.quick("fig10a", "cc", samples=400, onset=200, eval_every=100)
    r = nonstationary_trial(cfg, 0, 9, grid.to_dict(), progress=True)
    log = tmp_path / "run.log"
    log.write_text(capsys.readouterr().out)
    (t,) = trials_from_log(log, cfg)
    assert t["samples"] == r["samples"] and t["seed"] == 9
    np.testing.assert_allclose(t["off"]["max"], r["off"]["max"], atol=6e-5)  # printed with 2 decimals in cm
    np.testing.assert_allclose(t["on"]["median"], r["on"]["median"], atol=6e-5)


def test_cli_targets_file_sets_the_grid_and_is_named_in_config(tmp_path: Path, capsys) -> None:
    """`bha nonstationary --targets FILE` evaluates on that file's X* (like `bha babble --targets`)."""
    from bha.experiments.targets import targets_path
    from bha.learning.targets import load_targets
    from bha.learning.workspace import GridSpec

    doc = json.loads(targets_path().read_text())
    spec = GridSpec(tuple(r - 0.01 for r in doc["grid"]["radii"]), tuple(doc["grid"]["polar"]))  # 1 cm further in
    path = tmp_path / "inner.json"
    path.write_text(json.dumps({**doc, "grid": spec.to_dict(), "targets": target_grid(spec).tolist()}))
    out = tmp_path / "run"
    assert cli_main(["nonstationary", "fig10b", "--plant", "cc", "--samples", "200", "--trials", "1", "--out", str(out),
                     "--json", "--workers", "1", "--targets", str(path)]) == 0
    capsys.readouterr()
    used = GridSpec.from_dict(json.loads((out / "cc" / "grid.json").read_text()))
    np.testing.assert_allclose(target_grid(used), load_targets(path).targets, atol=1e-9)
    assert json.loads((out / "cc" / "config.json").read_text())["targets"] == str(path)
    assert cli_main(["nonstationary", "fig10b", "--plant", "cc", "--samples", "200", "--trials", "1", "--out", str(tmp_path / "default"),
                     "--json", "--workers", "1"]) == 0
    assert json.loads((tmp_path / "default" / "cc" / "config.json").read_text())["targets"] == str(targets_path())


def test_drift_readings_reproduce_the_learning_off_error_of_the_experiment() -> None:
    """studies.drift_readings evaluates the map frozen at T_s under each reading's drift: for the
    trial's own draw that is the experiment's learning-off error at T, reading by reading."""
    from dataclasses import replace

    from bha.twin.nonstationary import DRIFT_UNITS
    from studies.drift_readings import drift_readings
    from bha.experiments.engine.parallel import trial_seeds

    cfg = NonstationaryConfig.scaled("fig10b", "cc", 400, trials=1)
    res = drift_readings(draws=1, config=cfg)
    grid = default_grid(cfg).to_dict()
    seed = trial_seeds(cfg.seed, 1)[0]
    for units in DRIFT_UNITS:
        off = nonstationary_trial(replace(cfg, drift_units=units), 0, seed, grid)["off"]["mean"][-1]
        assert res["readings"][units]["trial_draws_off_at_T_m"] == [pytest.approx(off, abs=1e-12)], units
        assert res["readings"][units]["over_draws_mean_m"] > 0


def test_fig10b_over_several_seeds_pools_every_trial(tmp_path: Path, capsys) -> None:
    """`--seeds N` runs N master seeds x --trials trials; cc.summary.off_mean_at_T_m.mean is the mean over all of
    them (the key path `bha nonstationary fig10b --plant cc --seeds 5 --json` prints), the first seed's trials are
    the single-seed run's, and the learning-off error under the range reading is reported beside the cm one."""
    from bha.experiments.engine.parallel import trial_seeds

    out = tmp_path / "run"
    assert cli_main(["nonstationary", "fig10b", "--plant", "cc", "--samples", "200", "--trials", "1", "--seeds", "2", "--out", str(out),
                     "--json", "--workers", "1"]) == 0
    doc = json.loads(capsys.readouterr().out)
    sm = doc["cc"]["summary"]
    assert sm["trials"] == 2 and sm["seeds"] == trial_seeds(0, 1) + trial_seeds(1, 1)
    per = sm["off_mean_at_T_m"]["per_trial"]
    assert len(per) == 2 and sm["off_mean_at_T_m"]["mean"] == pytest.approx(np.mean(per), rel=1e-12)
    other = sm["off_mean_at_T_other_reading_m"]
    assert other["units"] == "range" and len(other["per_trial"]) == 2 and all(v > 0 for v in other["per_trial"])
    assert other["per_trial"] != per  # another reading of the same draws, not a copy
    one = nonstationary_trial(NonstationaryConfig.scaled("fig10b", "cc", 200, trials=1), 0, trial_seeds(0, 1)[0], default_grid(NonstationaryConfig()).to_dict())
    assert per[0] == pytest.approx(one["off"]["mean"][-1], abs=1e-12)
    assert "learning off, drift read in range" in (out / "cc" / "report.md").read_text()


def test_fig10b_claims_a_sanity_band_that_narrows_with_the_trials() -> None:
    from bha.experiments.nonstationary_report import claims, fig10b_band

    assert fig10b_band(3) == (0.05, 0.15) and fig10b_band(15) == (0.07, 0.13)
    cfg = NonstationaryConfig.scaled("fig10b", "cc", 200, trials=1)
    trial = lambda off: {"samples": [0, 100, 200], "on": {k: [0.3, 0.03, 0.032] for k in ("mean", "median", "max")},  # noqa: E731
                         "off": {k: [0.3, 0.03, off] for k in ("mean", "median", "max")}}
    band = [c for c in claims(cfg, [trial(0.10)] * 3) if "band" in c.text]
    assert len(band) == 1 and band[0].met is True and "5-15 cm" in band[0].text
    assert [c for c in claims(cfg, [trial(0.14)] * 15) if "band" in c.text][0].met is False  # 14 cm: outside 7-13 cm
    stable = [c for c in claims(cfg, [trial(0.10)]) if "stabilises" in c.text][0]
    assert stable.met is True and "1.5 x" in stable.text
