"""The main job's report.html in a real headless browser (Debian's chromium): it renders (a screenshot),
every image and video loads, and the headline table is there. Skipped, with the reason, where no browser
is installed (.ci/run installs one). The page's links are checked without a browser too."""

from __future__ import annotations

import json
import shutil
import subprocess
import tempfile
from html.parser import HTMLParser
from pathlib import Path

import pytest

BROWSERS = ("chromium", "chromium-browser", "google-chrome")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync"]

# A page that loads report.html in a frame and writes what loaded into its own DOM (--dump-dom prints it)
HARNESS = """<!DOCTYPE html><html><body><pre id="out">pending</pre>
<iframe id="f" src="{url}" width="1280" height="900"></iframe>
<script>
const f = document.getElementById('f');
f.addEventListener('load', () => setTimeout(() => {{
  const d = f.contentDocument;
  const head = d.getElementById('headline');
  const result = {{
    images: [...d.images].map(i => ({{ok: i.complete && i.naturalWidth > 0, alt: i.alt}})),
    videos: [...d.querySelectorAll('video')].map(v => ({{src: v.getAttribute('src'), ready: v.readyState, error: v.error ? v.error.code : null, width: v.videoWidth}})),
    headline: head ? [...head.rows].map(r => [...r.cells].map(c => c.textContent.trim())) : null,
  }};
  document.getElementById('out').textContent = 'RESULT ' + JSON.stringify(result);
}}, 4000));
</script></body></html>
"""


def _browser() -> str:
    found = next((shutil.which(b) for b in BROWSERS if shutil.which(b)), None)
    if found is None:
        pytest.skip("no headless browser installed (Debian: apt-get install chromium; .ci/run installs it)")
    return found


def _chromium(browser: str, *args: str, timeout: int = 120) -> subprocess.CompletedProcess:
    with tempfile.TemporaryDirectory() as profile:
        return subprocess.run([browser, *FLAGS, f"--user-data-dir={profile}", *args], capture_output=True, text=True, timeout=timeout)


def _loaded(browser: str, page: Path, tmp: Path) -> dict:
    """What of ``page`` loaded in the browser: its images, videos and headline table."""
    harness = tmp / "harness.html"
    harness.write_text(HARNESS.format(url=page.resolve().as_uri()))
    out = _chromium(browser, "--allow-file-access-from-files", "--virtual-time-budget=20000", "--dump-dom", harness.as_uri())
    line = next((ln for ln in out.stdout.splitlines() if "RESULT {" in ln), None)
    assert line is not None, out.stderr[-2000:]
    return json.loads(line[line.index("RESULT ") + 7 :].split("</pre>")[0])


class _Links(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.links: list[str] = []

    def handle_starttag(self, tag: str, attrs: list) -> None:
        self.links += [v for k, v in attrs if k in ("src", "href") and v]


def test_the_main_jobs_page_renders_in_a_browser_with_every_image_video_and_the_headline(main_job, tmp_path):
    browser = _browser()
    folder = main_job["folder"]
    page = folder / "report.html"
    shot = tmp_path / "report.png"
    out = _chromium(browser, "--window-size=1280,2400", f"--screenshot={shot}", page.as_uri())
    assert shot.is_file() and shot.stat().st_size > 50_000, out.stderr[-2000:]  # a page with figures, not a blank one
    got = _loaded(browser, page, tmp_path)
    own_pngs = [p for p in folder.glob("*.png")]
    assert len(got["images"]) >= len(own_pngs) and all(i["ok"] for i in got["images"]), got["images"]
    videos = sorted(p.name for p in folder.glob("*.mp4"))
    assert sorted(v["src"] for v in got["videos"]) == videos == ["babble.mp4", "feedback.mp4", "grid.mp4"]
    assert all(v["error"] is None and v["ready"] >= 1 and v["width"] > 0 for v in got["videos"]), got["videos"]
    head = got["headline"]
    assert head[0][:3] == ["quantity", "paper", "goal"] and head[0][3] == "twin"
    rows = {r[0]: r for r in head[1:]}
    assert rows["mean EX at T"][1] == "1.93 cm" and rows["mean EX at T"][2] == "\u2264 2 cm"
    assert rows["mean EX at T"][3].split()[-1] in ("met", "missed")


def test_a_missing_video_shows_as_broken_in_the_browser(main_job, tmp_path):
    """The check above can fail: the same page with one video file removed reports that video as not loaded."""
    browser = _browser()
    copy = tmp_path / "run"
    shutil.copytree(main_job["folder"], copy)
    (copy / "grid.mp4").unlink()
    got = _loaded(browser, copy / "report.html", tmp_path)
    broken = [v["src"] for v in got["videos"] if v["error"] is not None or v["ready"] == 0]
    assert broken == ["grid.mp4"]


def test_the_page_is_self_contained_and_its_links_resolve(main_job):
    folder = main_job["folder"]
    text = (folder / "report.html").read_text()
    parser = _Links()
    parser.feed(text)
    assert "<script" not in text  # no script, no framework
    external = [u for u in parser.links if u.startswith(("http:", "https:", "//"))]
    assert not external, external
    local = [u.split("#")[0] for u in parser.links if not u.startswith(("data:", "#"))]
    assert local and all((folder / u).is_file() for u in local), [u for u in local if not (folder / u).is_file()]
    for section in ("Headline numbers against the paper and the goals", "Figures", "Videos", "Configuration", "Provenance"):
        assert f">{section}</h2>" in text, section
    config = json.loads((folder / "config.json").read_text())
    assert config["versions"]["mujoco"] in text and (config["commit"] or "not run from a git checkout") in text
    assert "issue" not in text.lower()  # headings say what a section is, not where it was asked for
