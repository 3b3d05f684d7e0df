"""A video's still (its last frame) as a figure a person can read: each camera view on axes in cm (the
scene's cameras are orthographic, so the axes are exact), labelled 'side view' / 'top view', a 10 cm
scale bar, a legend of the markers shown, the caption under the views and a title naming the plant,
the learner and the run. Drawn from the raw frame of bha.twin.scene_view.SceneView."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from bha.experiments import plots as P


def plot_still(view: Any, caption: str, title: str, out: Path, name: str) -> str | None:
    """``out``/``name`` from ``view`` (a SceneView after at least one frame): its last frame, annotated."""
    from matplotlib.lines import Line2D
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

    from bha.twin.scene_view import SCALE_M, VIEW_NAMES

    if view.last_raw is None:
        raise ValueError("view: no frame rendered yet")
    raw, views = view.last_raw, view.views
    w = raw.shape[1] // len(views)
    fig, axes = P.figure(len(views), title=title, panel=(5.0, 4.2))
    handles = [Line2D([], [], linestyle="none", marker="o", ms=8, mfc=tuple(rgba), mec="0.1", label=lab) for lab, rgba in view.last_legend]
    for k, (ax, v) in enumerate(zip(axes[0], views)):
        ax.imshow(raw[:, k * w:(k + 1) * w], extent=[100 * e for e in v.extent()], interpolation="antialiased")
        right, up = v.axis_names()
        ax.set_xlabel(f"{right} [cm]")
        ax.set_ylabel(f"{up} [cm]")
        P.plain_ticks(ax, "xy")
        ax.set_title(VIEW_NAMES.get(v.name, v.name) + ("" if v.orthographic else " (scale at the origin's depth)"), fontsize=9)
        ax.add_artist(AnchoredSizeBar(ax.transData, 100 * SCALE_M, f"{100 * SCALE_M:g} cm", "lower right", pad=0.4,
                                      frameon=True, size_vertical=0.8, fontproperties={"size": 8}))
        if handles:
            ax.legend(handles=handles, fontsize=7, loc="upper left", framealpha=0.85)
    fig.text(0.5, 0.01, caption, ha="center", va="bottom", fontsize=8)
    fig.subplots_adjust(bottom=0.12)
    return P.save(fig, out, name)


def caption_of(info: dict[str, Any]) -> str:
    """A still's caption from a render result (kind, frames, numbers)."""
    kind = info.get("kind", "")
    if kind == "grid":
        return f"last frame: all {info['targets']} targets and the reached positions; mean error {info['mean_m'] * 100:.2f} cm"
    if kind == "feedback":
        e = [t["feedback_error_m"] for t in info.get("targets", [])]
        return f"last frame of the feedback protocol on {len(e)} target(s); final error {np.mean(e) * 100:.2f} cm (mean)" if e else "last frame"
    if kind == "posture":
        return f"last frame: posture {info['postures']} of {info['postures']} after its hold"
    if kind == "babble":
        return f"last frame: after {info['samples']} samples of goal babbling, {info['prototypes']} local models"
    return "last frame"
