"""`bha render KIND`: one video of the twin (bha.experiments.render) as a run folder of its own.

The folder (bha.experiments.run_summary) holds config.json (the RenderConfig, the learner and parameter
files with their SHA-256), the video KIND.mp4 with its still KIND.png (render grid: also grid_3d.png),
metrics.json with what the renderer reported, and report.md / report.html: the key numbers of the video
(frames, length, and what it shows: the grid's errors, the feedback's errors, the babbler's prototypes),
the stills and the video. The main job renders into its own run folder through :func:`render` directly.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from bha.experiments.render import RenderConfig, learner_text, prepare_gl, render

WHAT = {"babble": "goal babbling (Sec. III)", "grid": "the evaluation on the targets X* (Sec. IV-A)",
        "feedback": "Cartesian feedback control (Sec. IV-C)", "posture": "postures settled by the length controller (Sec. II-A)"}


def _rows(config: RenderConfig, info: dict[str, Any], column: str) -> list[Any]:
    from bha.experiments.run_summary import row

    fps = config.grid_fps if config.kind == "grid" else config.fps
    rows = [row("frames", column, str(info["frames"])), row("video length", column, f"{info['frames'] / fps:.1f} s at {fps:g} frames/s"),
            row("simulated time per frame", column, "one hold" if config.kind == "grid" else f"{config.every * 0.2:g} s")]
    if config.kind == "babble":
        rows += [row("samples babbled", column, str(info["samples"])), row("prototypes of the map", column, str(info["prototypes"]))]
    elif config.kind == "grid":
        rows += [row("targets", column, str(info["targets"])), row("mean E^X", column, f"{100 * info['mean_m']:.2f} cm"),
                 row("median E^X", column, f"{100 * info['median_m']:.2f} cm")]
    elif config.kind == "feedback":
        ff = [t["feedforward_error_m"] for t in info["targets"]]
        fb = [t["feedback_error_m"] for t in info["targets"]]
        rows += [row("targets", column, str(len(fb))), row("mean E^X, feedforward", column, f"{100 * np.mean(ff):.2f} cm"),
                 row("mean E^X, with feedback", column, f"{100 * np.mean(fb):.2f} cm"),
                 row("diverged", column, str(sum(t["diverged"] for t in info["targets"])))]
    else:
        rows.append(row("postures", column, str(info["postures"])))
    return rows + [row("OpenGL backend", column, info["gl_backend"]), row("wall time", column, f"{info['wall_s']:.1f} s")]


def run_render(config: RenderConfig, out: Path) -> dict[str, Any]:
    """Render ``config`` into the run folder ``out`` with its report; returns the renderer's info and the backend."""
    from bha.experiments.engine.results import to_jsonable
    from bha.experiments.run_summary import finish, headline_record, one_run

    backend = prepare_gl()  # before anything imports mujoco (the run folder's provenance does)
    inputs = {"learner": config.learner, "twin_params": config.twin_params or None}
    with one_run(out, {"render": to_jsonable(config)}, "render", inputs):  # nested: its field 'kind' is the marker's key
        info = {**render(config, out), "gl_backend": backend}
        column = "MuJoCo twin"
        summary = f"A video of {WHAT[config.kind]} on the twin; {learner_text(config)}; seed {config.seed}."
        note = "Each frame shows the side and the top camera, each view on axes in cm with a 10 cm scale bar; the still is the last frame."
        finish(out, f"Video: {config.kind}, MuJoCo twin", headline_record(summary, column, _rows(config, info, column), note), info)
    return info
