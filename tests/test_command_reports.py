"""`bha evaluate --out`, `bha validate --out` and `bha render` write the page every command writes: a
complete report.html (doctype to end tag) whose every link is a file of the folder, its figures inlined,
its videos linked, its key numbers in the headline table, and `bha report DIR` rebuilds it. Quick sizes
(CC plant, the packaged learner; the twin only to render). The folders' data safety: tests/test_data_safety.py."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import pytest

from bha import models

LEARNER = str(models.path("baseline_cc.npz"))
COMMANDS = {
    "evaluate": ["evaluate", LEARNER, "--plant", "cc"],
    "evaluate-feedback": ["evaluate", LEARNER, "--plant", "cc", "--feedback"],
    "validate": ["validate", "fig3", "--plant", "cc", "--quick"],
    "render-grid": ["render", "grid", "--quick"],
    "render-posture": ["render", "posture", "--quick"],
}
# what each folder's page must show: (figures, videos, headline quantities, kind)
EXPECTED = {
    "evaluate": (["errors.png"], [], ["mean E^X at T", "failure correlation C", "targets beyond the reach"], "evaluate"),
    "evaluate-feedback": (["errors.png"], [], ["mean E^X with feedback", "C with feedback", "diverged in feedback"], "evaluate"),
    "validate": (["fig3_cc.png"], [], ["std [cm]", "within 15pct"], "validate"),
    "render-grid": (["grid.png", "grid_3d.png"], ["grid.mp4"], ["frames", "mean E^X", "OpenGL backend"], "render"),
    "render-posture": (["posture.png"], ["posture.mp4"], ["frames", "postures"], "render"),
}


def bha(argv: list[str]) -> subprocess.CompletedProcess:
    """In a subprocess: rendering chooses its OpenGL backend before mujoco is imported."""
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    return subprocess.run([sys.executable, "-m", "bha.experiments.cli", *argv], capture_output=True, text=True, env=env, timeout=240)


@pytest.fixture(scope="module")
def folders(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("reports")
    out = {}
    for name, argv in COMMANDS.items():
        r = bha([*argv, "--out", str(root / name), "--json"])
        assert r.returncode == 0, (name, r.stderr[-3000:])
        out[name] = root / name
    return out


class _Page(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.links: list[str] = []
        self.videos: list[str] = []
        self.cells: list[str] = []
        self._in_headline = self._in_cell = False

    def handle_starttag(self, tag: str, attrs: list) -> None:
        a = dict(attrs)
        self.links += [v for k, v in attrs if k in ("src", "href") and v]
        if tag == "video":
            self.videos.append(a["src"])
        if tag == "table" and a.get("id") == "headline":
            self._in_headline = True
        if tag == "td" and self._in_headline:
            self._in_cell = True
            self.cells.append("")

    def handle_endtag(self, tag: str) -> None:
        if tag == "table":
            self._in_headline = False
        if tag == "td":
            self._in_cell = False

    def handle_data(self, data: str) -> None:
        if self._in_cell:
            self.cells[-1] += data


@pytest.mark.parametrize("name", list(COMMANDS))
def test_each_command_writes_a_complete_page_whose_links_exist(folders, name):
    folder = folders[name]
    figures, videos, quantities, kind = EXPECTED[name]
    assert json.loads((folder / "config.json").read_text())["kind"] == kind
    text = (folder / "report.html").read_text()
    assert text.startswith("<!DOCTYPE html>\n<html") and text.rstrip().endswith("</body>\n</html>")
    page = _Page()
    page.feed(text)
    local = [u.split("#")[0] for u in page.links if not u.startswith(("data:", "#"))]
    assert all((folder / u).is_file() for u in local), [u for u in local if not (folder / u).is_file()]
    assert not [u for u in page.links if u.startswith(("http:", "https:", "//"))] and "<script" not in text
    assert sorted(p.name for p in folder.glob("*.png")) == sorted(figures) and text.count("data:image/png;base64,") == len(figures)
    assert sorted(page.videos) == videos and all((folder / v).stat().st_size > 1000 for v in videos)
    shown = " | ".join(page.cells).replace("EX", "E^X")  # E^X is set as E<sup>X</sup>
    assert all(q in shown for q in quantities), (quantities, shown)
    md = (folder / "report.md").read_text()
    assert all(f"({f})" in md for f in figures) and all(f"({v})" in md for v in videos)
    assert "issue" not in text.lower()


@pytest.mark.parametrize("name", ["evaluate", "render-posture"])
def test_report_rebuilds_the_page_of_their_folders(folders, name):
    folder = folders[name]
    before = (folder / "report.html").read_text()
    (folder / "report.html").unlink()
    r = bha(["report", str(folder)])
    assert r.returncode == 0 and r.stdout.strip() == f"page: {folder / 'report.html'}", r.stderr
    strip = lambda t: t.split("Page written")[0]  # noqa: E731 - the page's own time stamp differs
    assert strip((folder / "report.html").read_text()) == strip(before)


def test_evaluate_and_validate_without_out_write_nothing(tmp_path):
    for argv in (COMMANDS["evaluate"], COMMANDS["validate"]):
        r = subprocess.run([sys.executable, "-m", "bha.experiments.cli", *argv, "--json"], cwd=tmp_path, capture_output=True, text=True, timeout=120)
        assert r.returncode == 0 and json.loads(r.stdout)["n"], r.stderr
    assert list(tmp_path.iterdir()) == []


def test_a_render_page_loads_its_stills_and_its_video_in_a_browser(folders, tmp_path):
    """The browser check of the main job's page (tests/test_report_html.py), on `bha render grid`'s page."""
    from test_report_html import _browser, _loaded

    browser = _browser()
    got = _loaded(browser, folders["render-grid"] / "report.html", tmp_path)
    assert len(got["images"]) == 2 and all(i["ok"] for i in got["images"]), got["images"]
    assert [v["src"] for v in got["videos"]] == ["grid.mp4"] and all(v["error"] is None and v["width"] > 0 for v in got["videos"]), got["videos"]
    assert got["headline"][0][:4] == ["quantity", "paper", "goal", "MuJoCo twin"] and any(r[0] == "frames" for r in got["headline"][1:])
