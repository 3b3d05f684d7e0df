"""What a figure shows, read from matplotlib's objects (not from pixels), and the rules a figure of the
package must keep (bha.experiments.plots): a title, labelled axes with plain tick labels, a legend on
every panel with more than one series, colour-blind-safe colours.

:func:`describe` runs where the figure is drawn (tests/conftest.py records every figure the main job
saves); :func:`problems` checks a description.
"""

from __future__ import annotations

import re
from typing import Any

# Okabe-Ito, as bha.experiments.plots; greys (r = g = b) are allowed too
PALETTE = {"#0072b2", "#d55e00", "#009e73", "#cc79a7", "#e69f00", "#56b4e9", "#000000", "#f0e442"}
# plain numbers: 0.3, -20, 2, 30, 20 000 (thin or normal space), matplotlib's minus sign
PLAIN = re.compile(r"^[\u2212-]?(\d{1,3}([\u2009 ]\d{3})+|\d+)(\.\d+)?$")


def describe(fig: Any) -> dict[str, Any]:
    """The title, and per visible panel its labels, tick labels, offset texts, data colours, images and legend."""
    from matplotlib.colors import to_hex

    fig.canvas.draw()
    axes = []
    for ax in fig.axes:
        three_d = ax.name == "3d"
        if not ax.get_visible() or not (ax.axison or three_d):  # a 3-D panel draws its own axes
            continue
        # an axis of names (set_yticks(pos, labels)) is categorical, its labels words by design
        named = {a for a, axis in (("x", ax.xaxis), ("y", ax.yaxis)) if _named(axis)}
        ticks = [t.get_text() for a, get in (("x", ax.get_xticklabels), ("y", ax.get_yticklabels)) if a not in named for t in get(which="both")]
        if three_d:
            ticks += [t.get_text() for t in ax.get_zticklabels()]
        colours = set()
        for line in ax.get_lines():
            if line.get_visible() and len(line.get_xdata()):
                colours.add(to_hex(line.get_color()))
        for coll in ax.collections:
            if not coll.get_visible() or not len(coll.get_paths()) and not len(coll.get_offsets()):
                continue
            fc, ec = coll.get_facecolor(), coll.get_edgecolor()
            colours |= {to_hex(c) for c in (fc if len(fc) else ec)[:1]}
        colours |= {to_hex(p.get_facecolor()) for p in ax.patches if p.get_visible()}
        legend = ax.get_legend()
        axes.append({
            "title": ax.get_title(), "xlabel": ax.get_xlabel(), "ylabel": ax.get_ylabel(),
            "zlabel": ax.get_zlabel() if three_d else None,
            "ticks": [t for t in ticks if t], "offsets": [ax.xaxis.get_offset_text().get_text(), ax.yaxis.get_offset_text().get_text()],
            "colours": sorted(colours), "images": len(ax.images), "named_axes": sorted(named),
            "legend": [t.get_text() for t in legend.get_texts()] if legend is not None else None,
        })
    return {"title": fig._suptitle.get_text() if fig._suptitle is not None else "", "axes": axes}


def _named(axis: Any) -> bool:
    """Whether an axis's tick labels were given as text: a FixedFormatter (matplotlib < 3.10) or the
    dictionary lookup Axis.set_ticklabels installs since."""
    from matplotlib.ticker import FixedFormatter, FuncFormatter

    fmt = axis.get_major_formatter()
    return isinstance(fmt, FixedFormatter) or isinstance(fmt, FuncFormatter) and "_format_with_dict" in repr(fmt.func)


def _grey(hex_colour: str) -> bool:
    return hex_colour[1:3] == hex_colour[3:5] == hex_colour[5:7]


def problems(desc: dict[str, Any], must_name: tuple[str, ...] = ()) -> list[str]:
    """What is wrong with a described figure ([] when nothing); ``must_name``: words its title must contain."""
    out = []
    title = " ".join((desc["title"] or (desc["axes"][0]["title"] if len(desc["axes"]) == 1 else "")).split())  # wrapped lines
    if not title:
        out.append("no title")
    out += [f"the title does not name {w!r}" for w in must_name if w.lower() not in title.lower()]
    for k, ax in enumerate(desc["axes"]):
        if not ax["colours"] and not ax["images"]:
            continue  # an empty panel (e.g. a removed one)
        where = f"panel {k} ({ax['title'] or 'untitled'})"
        for axis in ("xlabel", "ylabel", "zlabel"):
            if ax[axis] is not None and not ax[axis].strip():
                out.append(f"{where}: no {axis}")
        out += [f"{where}: tick label {t!r} is not a plain number" for t in ax["ticks"] if not PLAIN.match(t)]
        out += [f"{where}: offset text {t!r}" for t in ax["offsets"] if t]
        if len(ax["colours"]) > 1 and not ax["legend"]:
            out.append(f"{where}: {len(ax['colours'])} series and no legend")
        out += [f"{where}: colour {c} is not colour-blind safe" for c in ax["colours"] if c not in PALETTE and not _grey(c)]
    return out
