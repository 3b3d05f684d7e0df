"""Delay sweep on the twin (issue #5 item 4): rate x valve speed reach the plant, outputs exist, CLI works."""

from __future__ import annotations

import json

import pytest

from bha.experiments.delay_sweep import DelaySweepConfig, _setting_factory, run_delay_sweep, setting_name


def test_settings_reach_the_twin():
    """The sample rate sets the plant's period, the slowdown the valves' conductance (slower chambers)."""
    cfg = DelaySweepConfig.quick()
    plant = _setting_factory(cfg.trial_config(2.5), 4.0)(0)
    assert plant.sample_period == pytest.approx(0.4)
    default = _setting_factory(cfg.trial_config(5.0), 1.0)(0)
    assert default.sample_period == pytest.approx(0.2)
    assert plant.pneumatics.params.conductance == pytest.approx(default.pneumatics.params.conductance / 4.0)


def test_bad_sweep_options():
    with pytest.raises(ValueError, match="rates_hz"):
        DelaySweepConfig(rates_hz=())
    with pytest.raises(ValueError, match="valve_slowdowns"):
        DelaySweepConfig(valve_slowdowns=(0.1, -1.0))
    with pytest.raises(ValueError, match="samples"):
        DelaySweepConfig(samples=0)


def test_quick_sweep_cli_writes_table_plots_and_resumes(tmp_path, capsys):
    from bha.experiments.cli import main

    out = tmp_path / "sweep"
    args = ["sweep", "delays", "--quick", "--rates", "2.5", "12.5", "--valve-slowdown", "0.15", "--samples", "40", "--eval-every", "20",
            "--out", str(out), "--json", "--workers", "2"]
    assert main(args) == 0
    doc = json.loads(capsys.readouterr().out)
    rows = doc["settings"]
    assert [(r["rate_hz"], r["valve_slowdown"]) for r in rows] == [(2.5, 0.15), (12.5, 0.15)]
    for r in rows:
        assert r["samples"] == [0, 20, 40] and len(r["mean_m"]) == 3
        assert r["robot_time_s"][-1] == pytest.approx(40 / r["rate_hz"])
        assert (out / setting_name(r["rate_hz"], r["valve_slowdown"]) / "trial_0_seed0_result.json").is_file()
    for name in ("table.md", "sweep.json", "final_vs_rate.png", "curves.png", "config.json"):
        assert (out / name).is_file()
    assert (out / "report.html").read_text().count("data:image/png;base64,") >= 3  # the preset's two plots too
    # resume of a finished sweep loads every setting and gives the same numbers
    assert main(args + ["--resume"]) == 0
    again = json.loads(capsys.readouterr().out)["settings"]
    strip = lambda rs: [{k: v for k, v in r.items() if k != "wall_s"} for r in rs]  # noqa: E731
    assert strip(again) == strip(rows)


def test_in_process_sweep_without_folder():
    rows = run_delay_sweep(DelaySweepConfig.quick(rates_hz=(5.0,), valve_slowdowns=(0.6,), samples=20, eval_every=20), workers=1)
    (row,) = rows
    assert row["rate_hz"] == 5.0 and row["valve_slowdown"] == 0.6 and row["samples"] == [0, 20]
