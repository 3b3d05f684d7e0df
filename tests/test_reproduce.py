"""`bha reproduce` (issue #5 items 1-3, 7): quick runs write a complete results folder."""

import json
import re

import pytest

from bha.experiments.cli import main
from bha.experiments.reproduce import ALIASES, NAMES, preset


def _check_folder(folder, pngs, plants):
    """A complete run folder whose report has a column for each plant run and none for the others."""
    report = (folder / "report.md").read_text()
    labels = {"cc": "CC plant", "twin": "twin"}
    header = "| quantity | paper (robot) | " + " | ".join(labels[p] for p in plants) + " |"
    assert header in report
    assert all(line.count("|") == header.count("|") for line in report.splitlines() if line.startswith("| quantity"))
    metrics = json.loads((folder / "metrics.json").read_text())
    assert json.loads((folder / "config.json").read_text())["experiment"] in ("sec2", "sec4", "main")
    assert metrics["wall_s"] > 0 and metrics["table"] and metrics["header"] == ["quantity", "paper (robot)", *(labels[p] for p in plants)]
    for png in pngs:
        assert (folder / png).stat().st_size > 1000, png
        assert f"({png})" in report  # embedded
    return report, metrics


def test_reproduce_sec4_quick_cc(tmp_path, capsys):
    rc = main(["reproduce", "table3", "--quick", "--plants", "cc", "--out", str(tmp_path), "--run-id", "t", "--json"])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    folder = tmp_path / "sec4" / "t"
    assert summary["report"] == str(folder / "report.md")
    report, metrics = _check_folder(folder, ["fig5_curves.png", "fig6_samples.png", "fig7_histograms.png", "fig9_feedback.png"], ["cc"])
    assert "Table III per trial" in report and "| paper, trial 1 |" in report and "0.832" in report  # paper's trial 1 C
    assert "twin" not in report  # no column, row or section for a plant that was not run
    cc = metrics["plants"]["cc"]
    assert cc["table3"][0]["ff_mean_m"] < cc["trials"][0]["mean_m"][0]  # it learned
    targets = metrics["targets"]
    assert {t["applies"] for t in targets} == {False}  # 600 samples: the paper's T = 90 000 targets do not apply
    assert {s for t in targets for s in t["status"].values()} <= {"met", "missed"} and all(set(t["values"]) == {"cc"} for t in targets)
    assert "not expected to be met" in report
    assert (folder / "cc_arrays.npz").is_file() and (folder / "cc" / "trial_0_seed0.npz").is_file()


def test_report_tables_have_one_unit_each(tmp_path, capsys):
    """Distances in cm only: a threshold in metres or a correlation in a cm table would break the unit."""
    assert main(["reproduce", "sec4", "--quick", "--plants", "cc", "--out", str(tmp_path), "--run-id", "u", "--json"]) == 0
    capsys.readouterr()
    report = (tmp_path / "sec4" / "u" / "report.md").read_text()
    sections = report.split("\n## ")
    errors = next(s for s in sections if s.startswith("Errors [cm]"))
    assert "correlation" not in errors.lower() and " m |" not in errors
    targets = next(s for s in sections if s.startswith("Paper targets"))
    assert "| final mean E^X | <= 2 |" in targets  # 0.020 m shown as 2 cm


def test_reproduce_sec2_quick_cc(tmp_path, capsys):
    assert main(["reproduce", "fig3", "--quick", "--plants", "cc", "--out", str(tmp_path), "--run-id", "s"]) == 0
    out = capsys.readouterr().out
    assert "Fig. 3 std" in out and "report:" in out
    report, metrics = _check_folder(tmp_path / "sec2" / "s", ["cc/fig3_cc.png"], ["cc"])
    assert "4.40 / 4.40 / 0.60" in report and metrics["cc"]["fig3"]["std_cm"][0] > 3.0


def test_reproduce_sec2_quick_twin_reports_table1(tmp_path, capsys):
    """The twin's Sec. II report, Table I included (its largest deviation was read under a key the
    validation never wrote, and the run ended in a KeyError)."""
    assert main(["reproduce", "sec2", "--quick", "--plants", "twin", "--no-video", "--out", str(tmp_path), "--run-id", "t"]) == 0
    capsys.readouterr()
    report, metrics = _check_folder(tmp_path / "sec2" / "t", ["twin/twin_table1.png", "twin/twin_fig3.png"], ["twin"])
    largest = float(next(r for r in metrics["table"] if r[0].startswith("Table I seg. 3, largest"))[2])
    assert largest == pytest.approx(metrics["twin"]["table1"]["max_error_mm"] / 10, abs=1e-3)  # cm
    assert 'id="headline"' in (tmp_path / "sec2" / "t" / "report.html").read_text()


def test_main_job_quick_with_videos(main_job):
    """The main job in quick mode (tests/conftest.py runs it once, in a subprocess: the GL backend is chosen
    before mujoco's import)."""
    folder = main_job["folder"]
    assert f"report: {folder / 'report.md'}" in main_job["stdout"]
    report, metrics = _check_folder(folder, ["fig5_curves.png", "fig7_histograms.png"], ["twin"])
    assert "## Paper targets" in report and ("**met**" in report or "**missed**" in report)
    assert "CC plant" not in report
    assert metrics["plants"]["twin"]["table3"][0]["fb_mean_m"] is not None
    for video in ("babble.mp4", "grid.mp4", "feedback.mp4"):
        assert (folder / video).stat().st_size > 1000, video
        assert f"({video})" in report
    assert (folder / "report.html").is_file()


def test_presets_and_bad_names():
    assert preset("main").samples == 20_000 and preset("main").plants == ("twin",)
    assert preset("sec4").trials == 3 and preset("sec4").samples == 90_000
    assert all(preset(a).experiment == e for a, e in ALIASES.items())
    with pytest.raises(ValueError, match="name"):
        preset("fig42")
    with pytest.raises(ValueError, match="plants"):
        preset("sec4", plants=("cc", "robot"))


def test_videos_are_skipped_with_the_reason_when_no_gl_backend(monkeypatch):
    import bha.experiments.reproduce as rp
    from bha.experiments.reproduce_report import video_lines

    monkeypatch.setattr(rp, "_GL_STATUS", [(False, "no offscreen OpenGL backend works (test)")])
    assert rp.video_status(preset("main", quick=True)) == (False, "no offscreen OpenGL backend works (test)")
    assert rp.video_status(preset("main", quick=True, videos=False)) == (False, "videos off (--no-video)")
    assert "Skipped: no offscreen" in "\n".join(video_lines({"skipped": "no offscreen OpenGL backend works (test)"}))


def test_bad_name_lists_exactly_the_accepted_names(tmp_path, capsys):
    assert main(["reproduce", "fig42", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("bha reproduce: error: NAME: invalid choice: 'fig42'")
    listed = set(re.findall(r"'([^']+)'", err.split("choose from", 1)[1]))
    help_names = {"sec2", "fig3", "table1", "sec4", "fig5", "fig6", "fig7", "table3", "fig9", "main", "fig10a", "fig10b", "fig11", "table1-drift", "all"}
    assert listed == help_names == set(NAMES)


def test_reproduce_forwards_sec5_names_to_nonstationary(tmp_path, capsys):
    assert main(["reproduce", "fig10a", "--quick", "--plants", "cc", "--out", str(tmp_path), "--run-id", "r", "--json"]) == 0
    out = capsys.readouterr().out
    assert json.loads(out.strip().splitlines()[-1])
    assert (tmp_path / "fig10a" / "r" / "report.md").exists()


def test_run_folders_are_refused_overwritten_or_resumed(tmp_path, capsys):
    args = ["reproduce", "sec4", "--quick", "--plants", "cc", "--out", str(tmp_path), "--run-id", "x", "--no-video", "--json"]
    assert main(args) == 0
    folder = tmp_path / "sec4" / "x"
    stale = folder / "stale.mp4"
    stale.write_bytes(b"old")
    capsys.readouterr()
    assert main(args) == 2
    assert "--run-id: " in capsys.readouterr().err and stale.exists()
    assert main([*args, "--overwrite"]) == 0
    assert not stale.exists() and (folder / "report.md").is_file()  # cleared first: no leftovers beside the new report
    first = json.loads((folder / "metrics.json").read_text())["plants"]["cc"]["table3"]
    assert main([*args, "--resume"]) == 0  # finished trials are loaded: the same numbers
    assert json.loads((folder / "metrics.json").read_text())["plants"]["cc"]["table3"] == first
    capsys.readouterr()
    assert main(["reproduce", "sec4", "--quick", "--plants", "cc", "--out", str(tmp_path), "--run-id", "never", "--resume"]) == 2
    assert "nothing to resume" in capsys.readouterr().err
