"""One look for every figure of the package: a title that names the plant, the learner and the run, plain
tick labels (cm, sample counts), human legend labels, shaded bands that say what they are, the paper's
values as labelled lines, markers where an evaluation was made and no line across a gap, and the
colour-blind-safe Okabe-Ito palette. Every figure is written atomically by :func:`save`.

A figure is made with :func:`figure` and drawn with the helpers below; each protocol's plot module
(babble_plots, reproduce_plots, ...) only says what to draw.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import numpy as np
from numpy.typing import ArrayLike

# Okabe & Ito (2008), "Color universal design": distinguishable with every common colour-vision deficiency
BLUE, VERMILLION, GREEN, PURPLE, ORANGE, SKY, BLACK, YELLOW = (
    "#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000", "#F0E442")
SERIES = (BLUE, VERMILLION, GREEN, PURPLE, ORANGE, SKY, BLACK)  # the order of series in a figure (yellow: too light)
PLANT_COLOURS = {"twin": BLUE, "cc": VERMILLION}
PLANT_NAMES = {"twin": "MuJoCo twin", "cc": "CC plant"}
TARGET_COLOUR, REACHED_COLOUR = VERMILLION, BLUE  # targets x* and reached positions x, in every figure and still
PAPER_COLOUR = BLACK
GREY = "#777777"  # what applies to every series alike (r = g = b: no hue to confuse)
DPI = 110


def pyplot():  # noqa: ANN201 - the matplotlib.pyplot module, on the Agg backend (no display)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def colour(i: int) -> str:
    return SERIES[i % len(SERIES)]


def run_title(what: str, plant: str | None = None, learner: str | None = None, run: str | None = None) -> str:
    """'Fig. 5: learning curves - MuJoCo twin, paper's learner (Table II), run main/20240101-1200'."""
    parts = [PLANT_NAMES.get(plant, plant) if plant else None, learner, f"run {run}" if run else None]
    tail = ", ".join(p for p in parts if p)
    return f"{what} \u2014 {tail}" if tail else what


def run_name(folder: str | Path) -> str:
    """A run's short name for titles: its folder and the folder above it ('main/20240101-1200'). A
    plant's subfolder without a config.json of its own (sec2/RUN/cc) is named by its run."""
    p = Path(folder).resolve()
    if not (p / "config.json").is_file() and (p.parent / "config.json").is_file():
        p = p.parent
    return f"{p.parent.name}/{p.name}" if p.parent.name else p.name


def figure(ncols: int = 1, nrows: int = 1, *, title: str, panel: tuple[float, float] = (5.0, 3.8), sharex: bool | str = False,
           sharey: bool | str = False, subplot_kw: dict[str, Any] | None = None):  # noqa: ANN201 - (Figure, ndarray of Axes)
    """A figure of ``nrows`` x ``ncols`` panels of ``panel`` inches each, with its title; returns (fig, axes (nrows, ncols))."""
    plt = pyplot()
    fig, axes = plt.subplots(nrows, ncols, figsize=(panel[0] * ncols, panel[1] * nrows + 0.5), squeeze=False,
                             sharex=sharex, sharey=sharey, subplot_kw=subplot_kw)
    import textwrap

    fig.suptitle(textwrap.fill(title, width=max(40, int(13 * panel[0] * ncols))), fontsize=10)  # ~13 characters per inch
    return fig, axes


# ---- axes --------------------------------------------------------------------------------------------
def plain(v: float, _pos: Any = None) -> str:
    """A tick label without exponents: 0.3, 2, 30, 20 000."""
    if not np.isfinite(v):
        return ""
    if abs(v) >= 1000 and float(v).is_integer():
        return f"{int(v):,}".replace(",", "\u2009")  # thin space: 20 000
    return f"{v:.4g}" if abs(v) < 1e4 else f"{v:.0f}"


def _log_label(v: float, _pos: Any = None) -> str:
    lead = f"{v:.0e}"[0]
    return plain(v) if lead in "1235" else ""


def plain_ticks(ax: Any, axis: str = "y", log: bool = False) -> None:
    """Plain numbers on ``axis`` ('x', 'y' or 'xy'); ``log``: a log scale labelled at 1, 2, 3 and 5 of each decade."""
    import matplotlib.ticker as mt

    for a in axis:
        target = ax.xaxis if a == "x" else ax.yaxis
        if log:
            (ax.set_xscale if a == "x" else ax.set_yscale)("log")
            target.set_major_locator(mt.LogLocator(base=10, subs=(1.0,)))
            target.set_minor_locator(mt.LogLocator(base=10, subs=(2.0, 3.0, 5.0)))
            target.set_major_formatter(mt.FuncFormatter(plain))
            target.set_minor_formatter(mt.FuncFormatter(_log_label))
        else:
            target.set_major_formatter(mt.FuncFormatter(plain))


def error_axis(ax: Any, label: str = "error $E^X$ [cm]", log: bool = True) -> None:
    """The y axis of an error in cm (log: plain labels at 1, 2, 3, 5 of each decade)."""
    ax.set_ylabel(label)
    plain_ticks(ax, "y", log=log)
    ax.grid(True, which="both", alpha=0.25)


def finish(ax: Any, xlabel: str, ylabel: str, ticks: str = "xy", **legend_kw: Any) -> None:
    """A panel's last touches: its axis labels, plain tick labels on ``ticks``, a light grid and its legend."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    plain_ticks(ax, ticks)
    ax.grid(True, alpha=0.25)
    legend(ax, **legend_kw)


def samples_axis(ax: Any, label: str = "samples t") -> None:
    """An x axis of sample counts: at most 5 intervals of round counts, plain labels (20 000)."""
    import matplotlib.ticker as mt

    ax.set_xlabel(label)
    ax.xaxis.set_major_locator(mt.MaxNLocator(5, integer=True, steps=[1, 2, 2.5, 5, 10]))
    plain_ticks(ax, "x")


def count_axis(ax: Any, label: str) -> None:
    """A y axis of counts: integer ticks only."""
    import matplotlib.ticker as mt

    ax.set_ylabel(label)
    ax.yaxis.set_major_locator(mt.MaxNLocator(integer=True))
    ax.yaxis.set_major_formatter(mt.FuncFormatter(plain))


# ---- series ------------------------------------------------------------------------------------------
def runs(x: ArrayLike, max_step: float | None = None) -> list[slice]:
    """The stretches of evaluation points ``x`` (S,) a line may join: consecutive points at most
    ``max_step`` apart (default 1.5 x the median step). A line needs a point between its ends: with
    two points only (e.g. t = 0 and t = T of a run shorter than its evaluation interval) there is none."""
    x = np.asarray(x, dtype=float)
    if len(x) < 3:
        return [slice(i, i + 1) for i in range(len(x))]
    step = np.diff(x)
    limit = 1.5 * float(np.median(step)) if max_step is None else max_step
    cuts = [0, *(np.flatnonzero(step > limit) + 1).tolist(), len(x)]
    return [slice(a, b) for a, b in zip(cuts[:-1], cuts[1:])]


def curve(ax: Any, x: ArrayLike, y: ArrayLike, *, label: str | None, color: str, linestyle: str = "-", marker: str = "o",
          max_step: float | None = None, lw: float = 1.4) -> None:
    """Markers at every evaluation (x, y), joined by a line only within :func:`runs`; NaN leaves a gap. The
    legend entry shows the marker and the line style."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    drawn = [s for s in runs(x, max_step) if s.stop - s.start > 1]
    ax.plot([], [], linestyle=linestyle if drawn else "none", marker=marker, ms=4, color=color, lw=lw, label=label)
    ax.plot(x, y, linestyle="none", marker=marker, ms=4, color=color)
    for s in drawn:
        ax.plot(x[s], y[s], linestyle=linestyle, color=color, lw=lw)


def band(ax: Any, x: ArrayLike, mean: ArrayLike, std: ArrayLike, *, n: int, color: str, what: str = "seeds",
         max_step: float | None = None, label: bool = True) -> None:
    """mean ± 1 std shaded over the same stretches as :func:`curve`, labelled '± 1 std over N seeds'."""
    x, m, s = (np.asarray(v, dtype=float) for v in (x, mean, std))
    first = True
    for r in runs(x, max_step):
        if r.stop - r.start > 1:
            ax.fill_between(x[r], (m - s)[r], (m + s)[r], color=color, alpha=0.18, lw=0,
                            label=f"\u00b1 1 std over {n} {what}" if label and first else None)
            first = False
        else:
            ax.errorbar(x[r], m[r], yerr=s[r], color=color, capsize=3, lw=1, fmt="none",
                        label=f"\u00b1 1 std over {n} {what}" if label and first else None)
            first = False


def reference(ax: Any, value: float, label: str, *, color: str = PAPER_COLOUR, linestyle: str = ":", vertical: bool = False) -> None:
    """A reference value (the paper's, a goal) as a labelled line across the panel."""
    (ax.axvline if vertical else ax.axhline)(value, color=color, linestyle=linestyle, lw=1.1, label=label)


def legend(ax: Any, **kw: Any) -> None:
    """The panel's legend (its labelled artists), small and out of the data where matplotlib finds room."""
    if ax.get_legend_handles_labels()[1]:
        ax.legend(fontsize=kw.pop("fontsize", 7), framealpha=0.85, **kw)


def histograms(axes: Sequence[Any], panels: Sequence[tuple[str, ArrayLike]], *, color: str, count_label: str,
               bins: int = 30, reference_cm: dict[int, tuple[float, str]] | None = None) -> None:
    """Error histograms [cm] on shared bins: one (title, errors [m]) per panel, integer counts, the
    panel's mean and median as labelled lines; ``reference_cm``: {panel: (value, label)} lines."""
    data = [np.asarray(e, dtype=float).ravel() * 100 for _, e in panels]
    finite = np.concatenate([d[np.isfinite(d)] for d in data]) if data else np.zeros(0)
    hi = float(finite.max()) if finite.size else 1.0
    edges = np.linspace(0.0, hi * 1.02 + 1e-9, bins + 1)
    for k, (ax, (title, _), d) in enumerate(zip(axes, panels, data)):
        ax.hist(d, bins=edges, color=color, alpha=0.8, label=f"{d.size} targets")
        if d.size:
            reference(ax, float(np.mean(d)), f"mean {np.mean(d):.2f} cm", color=BLACK, linestyle="-", vertical=True)
            reference(ax, float(np.median(d)), f"median {np.median(d):.2f} cm", color=BLACK, linestyle="--", vertical=True)
        if reference_cm and k in reference_cm:
            v, lab = reference_cm[k]
            reference(ax, v, lab, color=ORANGE, linestyle=":", vertical=True)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("error $E^X$ [cm]")
        plain_ticks(ax, "x")
        count_axis(ax, count_label)
        legend(ax)


# ---- writing -----------------------------------------------------------------------------------------
def save(fig: Any, out: str | Path | None, name: str) -> str | None:
    """Write ``fig`` as ``out``/``name`` atomically (bha.experiments.engine.results.save_figure), its title
    in the PNG's metadata; returns the path (None when ``out`` is None: the figure is only closed)."""
    from bha.experiments.engine.results import save_figure

    return save_figure(fig, out, name)
