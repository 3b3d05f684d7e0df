"""`bha report`: a finished folder's page is rebuilt from its files, and several runs are compared side by
side in one page (headline columns, learning curves, what differs, links to each run's page)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from bha.experiments.cli import main
from figure_checks import describe, problems


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    base = ["babble", "--plant", "cc", "--quick", "--samples", "600", "--eval-every", "300", "--heldout", "5", "--workers", "1", "--json"]
    assert main([*base, "--out", str(root / "paper")]) == 0
    assert main([*base, "--out", str(root / "rls"), "--regressor", "rls"]) == 0
    return root


def test_every_babble_run_writes_a_page_and_its_report_shows_its_figures(runs):
    for name in ("paper", "rls"):
        folder = runs / name
        md = (folder / "report.md").read_text()
        assert all(f"({png})" in md for png in ("curves.png", "histograms.png", "samples.png"))
        page = (folder / "report.html").read_text()
        assert 'id="headline"' in page and page.count("data:image/png;base64,") == 3


def test_report_rebuilds_a_page_from_the_folder(runs, capsys):
    folder = runs / "paper"
    before = (folder / "report.html").read_text()
    (folder / "report.html").unlink()
    assert main(["report", str(folder)]) == 0
    assert capsys.readouterr().out.strip() == f"page: {folder / 'report.html'}"
    after = (folder / "report.html").read_text()
    strip = lambda t: t.split("Page written")[0]  # noqa: E731 - the page's own time stamp differs
    assert strip(after) == strip(before)


def test_report_compares_runs_side_by_side(runs, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["report", str(runs / "paper"), str(runs / "rls"), "--plot", "curves.png", "--md", "table.md", "--json"]) == 0
    written = json.loads(capsys.readouterr().out)
    assert written == {"page": "comparison.html", "plot": "curves.png", "md": "table.md"}
    page = (tmp_path / "comparison.html").read_text()
    head = page.split('id="headline"')[1].split("</thead>")[0]
    assert "<th>paper</th>" in head and "<th>rls</th>" in head  # a column per run
    assert "Learning curves" in page and page.count("data:image/png;base64,") == 1
    assert "<code>babbling.regressor</code>" in page and "<code>\"llm\"</code>" in page and "<code>\"rls\"</code>" in page
    assert f'href="{os.path.relpath(runs / "paper" / "report.html", tmp_path)}"' in page  # relative to the page
    assert (tmp_path / "curves.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    table = (tmp_path / "table.md").read_text()
    assert table.count("(1 seeds)") == 2 and "| rls, beta 0.97 |" in table


def test_many_runs_get_their_final_spread_beside_the_curves(tmp_path):
    """Six runs: bands would hide each other, so the second panel lists the learners by their final mean,
    each with ± 1 std over its seeds, and every curve has its own colour and marker."""
    from bha.experiments import plots as P
    from bha.experiments.compare import curves_figure

    dirs = []
    for k in range(6):
        d = tmp_path / f"run{k}"
        d.mkdir()
        (d / "config.json").write_text(json.dumps({"format": "bha-run-v1", "kind": "babble", "plant": "cc", "babbling": {"radius": 0.04 + 0.01 * k}}))
        final = [2.0, 1.0, 3.0, 0.5, 1.5, 2.5][k] / 100
        trials = [{"samples": [0, 9000, 18000], "mean_m": [0.33, 0.05, final + dv]} for dv in (-0.001, 0.001)]
        (d / "results.json").write_text(json.dumps({"trials": trials}))
        dirs.append(d)
    fig = curves_figure(dirs)
    curves, last = fig.axes
    fig.canvas.draw()
    ranked = [t.label2.get_text() for t in last.yaxis.get_major_ticks()]
    assert ranked == [f"LLM, d {0.04 + 0.01 * k:g}" for k in (3, 1, 4, 0, 5, 2)]  # best at the bottom, as the values rise
    looks = {(line.get_color(), line.get_marker()) for line in curves.get_lines() if len(line.get_xdata()) and line.get_marker() != "None"}
    assert len(looks) == 6 and min(len(line.get_xdata()) for line in curves.get_lines() if len(line.get_xdata())) >= 1
    assert all(0 not in line.get_xdata() for line in curves.get_lines() if line.get_marker() != "None")  # t = 0 left out
    legend = [t.get_text() for t in last.get_legend().get_texts()]
    assert "\u00b1 1 std over 2 seeds" in legend and not curves.collections  # no bands on the curves
    named = [t.get_text() for t in curves.get_legend().get_texts()]  # colours repeat after 7: the curves have their own legend
    assert set(ranked) <= set(named) and any(n.startswith("paper: 1.93 cm") for n in named)
    assert problems(describe(fig), must_name=("CC plant", "learners")) == []
    P.pyplot().close(fig)


def test_report_refuses_a_folder_a_run_is_writing(runs):
    from bha.experiments.engine.run_folder import run_lock

    folder = runs / "rls"
    before = (folder / "report.html").stat().st_mtime_ns
    with run_lock(folder):
        out = subprocess.run([sys.executable, "-m", "bha.experiments.cli", "report", str(folder)], capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and out.stderr.strip().startswith(f"bha report: error: DIR: {folder} is being written by another bha run (pid")
    assert len(out.stderr.strip().splitlines()) == 1 and (folder / "report.html").stat().st_mtime_ns == before
