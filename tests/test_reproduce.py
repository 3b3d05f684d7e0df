"""`bha reproduce` (issue #5 items 1-3, 7): quick runs write a complete results folder."""

import json
import os
import subprocess
import sys

import pytest

from experiments.cli import main
from experiments.reproduce import ALIASES, preset


def _check_folder(folder, pngs):
    report = (folder / "report.md").read_text()
    assert "| quantity | paper" in report and "CC plant" in report and "twin" in report
    metrics = json.loads((folder / "metrics.json").read_text())
    assert json.loads((folder / "config.json").read_text())["experiment"] in ("sec2", "sec4", "main")
    assert metrics["wall_s"] > 0 and metrics["table"]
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
    report, metrics = _check_folder(folder, ["fig5_curves.png", "fig6_samples.png", "fig7_histograms.png", "fig9_feedback.png"])
    assert "Table III per trial" in report and "0.832" in report  # paper's trial 1 failure correlation
    cc = metrics["plants"]["cc"]
    assert cc["table3"][0]["ff_mean_m"] < cc["trials"][0]["mean_m"][0]  # it learned
    assert {t["status"] for t in metrics["targets"]} == {"not measured"}  # no twin in this run
    assert (folder / "cc_arrays.npz").is_file() and (folder / "cc" / "trial_0_seed0.npz").is_file()


def test_reproduce_sec2_quick_cc(tmp_path, capsys):
    assert main(["reproduce", "fig3", "--quick", "--plants", "cc", "--out", str(tmp_path), "--run-id", "s"]) == 0
    out = capsys.readouterr().out
    assert "Fig. 3 std" in out and "report:" in out
    report, metrics = _check_folder(tmp_path / "sec2" / "s", ["cc/fig3_cc.png"])
    assert "4.40 / 4.40 / 0.60" in report and metrics["cc"]["fig3"]["std_cm"][0] > 3.0


def test_main_job_quick_with_videos(tmp_path):
    """The main job in quick mode, in a subprocess (the GL backend is chosen before mujoco's import)."""
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    code = "import sys; from experiments.cli import main; raise SystemExit(main(sys.argv[1:]))"
    out = subprocess.run([sys.executable, "-c", code, "main", "--quick", "--out", str(tmp_path), "--run-id", "m"],
                         capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    folder = tmp_path / "main" / "m"
    assert f"report: {folder / 'report.md'}" in out.stdout
    report, metrics = _check_folder(folder, ["fig5_curves.png", "fig7_histograms.png"])
    assert "## Targets on the twin" in report and ("**met**" in report or "**missed**" in report)
    assert metrics["plants"]["twin"]["table3"][0]["fb_mean_m"] is not None
    for video in ("babble.mp4", "grid.mp4", "feedback.mp4"):
        assert (folder / video).stat().st_size > 1000, video
        assert f"({video})" in report


def test_presets_and_bad_names():
    assert preset("main").samples == 20_000 and preset("main").plants == ("twin",)
    assert preset("sec4").trials == 3 and preset("sec4").samples == 90_000
    assert all(preset(a).experiment == e for a, e in ALIASES.items())
    with pytest.raises(ValueError, match="name"):
        preset("fig42")
    with pytest.raises(ValueError, match="plants"):
        preset("sec4", plants=("cc", "robot"))


def test_videos_are_skipped_with_the_reason_when_no_gl_backend(tmp_path, monkeypatch):
    import experiments.reproduce as rp

    monkeypatch.setattr(rp, "_GL_STATUS", [(False, "no offscreen OpenGL backend works (test)")])
    said = []
    out = rp._videos(preset("main", quick=True), tmp_path, {"babble": {}}, said.append)
    assert out == {"skipped": "no offscreen OpenGL backend works (test)"}
    assert said == ["videos skipped: no offscreen OpenGL backend works (test)"]
    assert "Skipped: no offscreen" in "\n".join(rp._video_lines(out))
    assert not list(tmp_path.iterdir())


def test_bad_name_is_a_user_error(tmp_path, capsys):
    assert main(["reproduce", "fig42", "--out", str(tmp_path)]) == 2
    assert "name: unknown experiment 'fig42'" in capsys.readouterr().err


def test_reproduce_forwards_sec5_names_to_nonstationary(tmp_path, capsys):
    assert main(["reproduce", "fig10a", "--quick", "--plants", "cc", "--out", str(tmp_path), "--json"]) == 0
    out = capsys.readouterr().out
    assert json.loads(out.strip().splitlines()[-1])
    assert (tmp_path / "nonstationary" / "fig10a" / "report.md").exists()
