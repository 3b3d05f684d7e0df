"""report.html of a results folder: one self-contained page a person can open in any browser, offline.

It opens with the run's headline numbers beside the paper's and the goals (bha.experiments.report_headline),
then the figures (inlined as base64 PNGs, captioned by the title stored in each PNG), the videos (HTML5
``<video>``, linked relative to the folder, so the page works where the folder is moved), the details
of report.md, the configuration and the provenance (versions, commit, input files). Plain HTML and CSS
from a string template: no script, no network, no template engine.

Every command that writes a results folder writes its report through :func:`write_reports` (report.md,
then report.html); `bha report DIR` rebuilds the page of a finished folder with :func:`write_html`.
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
import json
from pathlib import Path
from typing import Any, Iterable

from bha.experiments.markdown_html import inline, to_html
from bha.experiments.report_headline import Headline, headline
from bha.io import atomic_write_text

CSS = """
body { font: 15px/1.45 system-ui, -apple-system, 'Segoe UI', sans-serif; color: #1a1a1a; max-width: 1200px; margin: 1.5em auto; padding: 0 1em; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; } h2 { border-bottom: 1px solid #ccc; padding-bottom: 0.2em; margin-top: 1.8em; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 0.92em; } th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: left; }
th { background: #f0f2f5; } td.num { text-align: right; font-variant-numeric: tabular-nums; }
.met { color: #006e4f; font-weight: 600; } .missed { color: #b34700; font-weight: 600; }
.summary { color: #444; } .note { color: #555; font-style: italic; }
figure { margin: 1.2em 0; } figure img { max-width: 100%; border: 1px solid #ddd; } figcaption { color: #444; font-size: 0.9em; }
video { max-width: 100%; border: 1px solid #ddd; background: #000; } pre { background: #f6f8fa; padding: 0.6em; overflow-x: auto; font-size: 0.85em; }
nav a { margin-right: 1em; }
"""


def esc(text: Any) -> str:
    return html.escape(str(text), quote=True)


def document(title: str, body: Iterable[str]) -> str:
    return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            f"<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<title>{esc(title)}</title>\n"
            f"<style>{CSS}</style>\n</head>\n<body>\n" + "\n".join(body) + "\n</body>\n</html>\n")


def table(header: list[str], rows: list[list[str]], css_id: str | None = None, status: list[list[str]] | None = None) -> str:
    """An HTML table of text cells (markdown inline markup allowed); ``status``: 'met' / 'missed' per cell, shown beside it."""
    ident = f' id="{css_id}"' if css_id else ""
    out = [f"<table{ident}><thead><tr>" + "".join(f"<th>{inline(h)}</th>" for h in header) + "</tr></thead><tbody>"]
    for r, row in enumerate(rows):
        cells = []
        for c, cell in enumerate(row):
            st = status[r][c] if status else ""
            mark = f' <span class="{st}">{st}</span>' if st else ""
            cells.append(f"<td>{inline(cell)}{mark}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    return "\n".join(out) + "</tbody></table>"


def headline_table(h: Headline, css_id: str = "headline") -> str:
    header = ["quantity", "paper", "goal", *h.columns]
    rows = [[r.quantity, r.paper, r.goal, *(r.values.get(c, "\u2014") for c in h.columns)] for r in h.rows]
    status = [["", "", "", *(r.status.get(c, "") for c in h.columns)] for r in h.rows]
    return table(header, rows, css_id, status)


# ---- figures and videos ------------------------------------------------------------------------------
def png_title(path: Path) -> str:
    """The title a PNG carries (matplotlib's and bha's ``Title`` text chunk), or ''."""
    from PIL import Image

    try:
        with Image.open(path) as im:
            return str(getattr(im, "text", {}).get("Title", ""))
    except OSError:
        return ""


def figure_html(path: Path, rel: str, caption: str = "") -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    alt = caption or png_title(path) or Path(rel).stem
    return (f"<figure><img src=\"data:image/png;base64,{data}\" alt=\"{esc(alt)}\">"
            f"<figcaption><code>{esc(rel)}</code></figcaption></figure>")


def video_html(rel: str, caption: str) -> str:
    return (f"<figure><video controls preload=\"metadata\" src=\"{esc(rel)}\" width=\"800\">"
            f"<a href=\"{esc(rel)}\">{esc(rel)}</a></video><figcaption>{esc(caption)} <a href=\"{esc(rel)}\"><code>{esc(rel)}</code></a>"
            "</figcaption></figure>")


def _is_run(folder: Path) -> bool:
    return (folder / "config.json").is_file() and (folder / "report.md").is_file()


def _own(folder: Path, path: Path) -> bool:
    """Whether ``path`` belongs to ``folder``'s own page, not to a run folder inside it (which has its own)."""
    return not any(_is_run(folder / d) for d in path.relative_to(folder).parents if d != Path("."))


def figures(folder: Path) -> list[Path]:
    """The PNGs of a folder: those its report.md shows, in that order, then the other PNGs of the folder and
    of its subfolders that are not runs of their own (those have their own page)."""
    import re

    md = (folder / "report.md").read_text() if (folder / "report.md").is_file() else ""
    named = [folder / m for m in re.findall(r"!\[[^\]]*\]\(([^)\s]+\.png)\)", md)]
    found = [p for p in sorted(folder.rglob("*.png")) if _own(folder, p)]
    return list(dict.fromkeys(p for p in [*named, *found] if p.is_file() and not p.name.startswith(".")))


def videos(folder: Path) -> list[Path]:
    return [p for p in sorted(folder.rglob("*.mp4")) if not p.name.startswith(".") and _own(folder, p)]


def sub_runs(folder: Path) -> list[Path]:
    return [d for d in sorted(p for p in folder.iterdir() if p.is_dir()) if _is_run(d)]


# ---- config and provenance -----------------------------------------------------------------------------
def flatten(doc: Any, prefix: str = "") -> list[tuple[str, str]]:
    """Nested config as (dotted key, JSON value) pairs."""
    if isinstance(doc, dict) and doc:
        return [kv for k, v in doc.items() for kv in flatten(v, f"{prefix}.{k}" if prefix else str(k))]
    return [(prefix, json.dumps(doc))]


def config_rows(config: dict[str, Any]) -> list[list[str]]:
    from bha.experiments.engine.run_folder import PROVENANCE_KEYS

    return [[f"`{k}`", f"`{v}`"] for k, v in flatten({k: v for k, v in config.items() if k not in PROVENANCE_KEYS})]


def provenance_rows(config: dict[str, Any]) -> list[list[str]]:
    rows = [[f"version of {k}", str(v)] for k, v in (config.get("versions") or {}).items()]
    rows.append(["git commit", str(config.get("commit") or "not run from a git checkout")])
    rows += [[f"input `{k}`", f"`{v.get('path')}`, SHA-256 `{str(v.get('sha256'))[:16]}...`"] for k, v in (config.get("inputs") or {}).items()]
    rows.append(["results format, kind", f"{config.get('format')}, {config.get('kind')}"])
    return rows


# ---- the page --------------------------------------------------------------------------------------------
def page(folder: str | Path) -> str:
    """The HTML text of ``folder``'s report page."""
    from bha.experiments.engine.run_folder import read_marker

    folder = Path(folder)
    h = headline(folder)
    config = read_marker(folder) or {}
    metrics = json.loads((folder / "metrics.json").read_text()) if (folder / "metrics.json").is_file() else {}
    figs, vids, subs = figures(folder), videos(folder), sub_runs(folder)
    body = [f"<h1>{inline(h.title)}</h1>", f"<p class=\"summary\">{esc(h.summary)}</p>",
            "<nav>" + "".join(f"<a href=\"#{a}\">{t}</a>" for a, t in (("numbers", "Headline numbers"), ("figures", "Figures"),
                              ("videos", "Videos"), ("details", "Details"), ("config", "Configuration"), ("provenance", "Provenance"))) + "</nav>",
            "<h2 id=\"numbers\">Headline numbers against the paper and the goals</h2>"]
    body.append(headline_table(h) if h.rows else "<p>No headline numbers for this kind of run.</p>")
    if h.note:
        body.append(f"<p class=\"note\">{esc(h.note)}</p>")
    body.append("<h2 id=\"figures\">Figures</h2>")
    body += [figure_html(p, p.relative_to(folder).as_posix()) for p in figs] or ["<p>No figures in this folder.</p>"]
    body.append("<h2 id=\"videos\">Videos</h2>")
    skipped = (metrics.get("videos") or {}).get("skipped") if isinstance(metrics, dict) else None
    body += [video_html(p.relative_to(folder).as_posix(), f"{p.stem} video") for p in vids] or [
        f"<p>No videos{': ' + esc(skipped) if skipped else ' in this folder'}.</p>"]
    if subs:
        body.append("<h2>Runs inside this folder</h2><ul>" + "".join(
            f"<li><a href=\"{esc(d.name)}/report.html\">{esc(d.name)}/report.html</a>: {esc(headline(d).title)}</li>" for d in subs) + "</ul>")
    md = (folder / "report.md").read_text() if (folder / "report.md").is_file() else ""
    body += ["<h2 id=\"details\">Details (report.md)</h2>", to_html(md, drop_images=True, shift=2)]
    body += ["<h2 id=\"config\">Configuration</h2>", table(["setting", "value"], config_rows(config))]
    body += ["<h2 id=\"provenance\">Provenance</h2>", table(["what", "value"], provenance_rows(config)),
             f"<p class=\"note\">Page written {esc(_dt.datetime.now().isoformat(timespec='seconds'))} by bha from the files of this folder.</p>"]
    return document(h.title, body)


def write_html(folder: str | Path, out: str | Path | None = None) -> Path:
    """Write ``folder``/report.html (or ``out``) from the folder's files, atomically; returns its path."""
    return atomic_write_text(Path(out) if out is not None else Path(folder) / "report.html", page(folder))


def rebuild(folder: str | Path, out: str | Path | None = None) -> Path:
    """:func:`write_html` of a finished folder under its lock (ValueError while a run writes into it)."""
    from bha.experiments.engine.run_folder import run_lock

    import contextlib

    with contextlib.ExitStack() as stack:
        try:
            stack.enter_context(run_lock(folder))
        except ValueError as exc:  # the lock names the folder as a run's output; here it is the DIR given
            raise ValueError("DIR: " + str(exc).removeprefix("out: ")) from None
        return write_html(folder, out)


def write_reports(folder: str | Path, markdown: str) -> Path:
    """Write ``folder``/report.md and then report.html (atomically); returns report.md's path."""
    md = atomic_write_text(Path(folder) / "report.md", markdown)
    write_html(folder)
    return md
