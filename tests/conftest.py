"""The main job in quick mode, run once per test session for the tests that read its results folder
(tests/test_reproduce.py, tests/test_plots.py, tests/test_report_html.py).

It runs in a subprocess (the OpenGL backend is chosen before mujoco's import) that records every figure
the job saves: bha.experiments.engine.results.save_figure is wrapped to describe the figure from its
matplotlib objects (tests/figure_checks.py) before it is written, and matplotlib's Figure.savefig to
note any figure saved some other way.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

RUN_ID = "qa"

_RECORDING = """
import json, sys
from pathlib import Path
sys.path.insert(0, sys.argv[1])
import matplotlib
matplotlib.use("Agg")
from matplotlib.figure import Figure
import bha.experiments.engine.results as results
from figure_checks import describe

figures, stray, inside = [], [], [False]
save_figure, savefig = results.save_figure, Figure.savefig

def recorded_save_figure(fig, out, name):
    if out is not None:
        figures.append({"file": str(Path(out) / name), **describe(fig)})
    inside[0] = True
    try:
        return save_figure(fig, out, name)
    finally:
        inside[0] = False

def recorded_savefig(self, *args, **kwargs):
    if not inside[0]:
        stray.append(repr(args[:1]))
    return savefig(self, *args, **kwargs)

results.save_figure = recorded_save_figure
Figure.savefig = recorded_savefig
from bha.experiments.cli import main
rc = main(sys.argv[3:])
Path(sys.argv[2]).write_text(json.dumps({"rc": rc, "figures": figures, "stray": stray}))
raise SystemExit(rc)
"""


@pytest.fixture(scope="session")
def main_job(tmp_path_factory) -> dict:
    """{"folder": results/main/qa, "stdout": ..., "figures": [described figures], "stray": [...]} of `bha main --quick`."""
    root = tmp_path_factory.mktemp("main_job")
    record = root / "figures.json"
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    out = subprocess.run([sys.executable, "-c", _RECORDING, str(Path(__file__).parent), str(record),
                          "main", "--quick", "--out", str(root), "--run-id", RUN_ID],
                         capture_output=True, text=True, env=env, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    doc = json.loads(record.read_text())
    return {"folder": root / "main" / RUN_ID, "stdout": out.stdout, **doc}
