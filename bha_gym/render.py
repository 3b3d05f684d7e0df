"""Frames of BHAReach-v0 (``render_mode="rgb_array"``): (height, 2 * width, 3) uint8, the side view
(x1 right, x3 up) and the top view (x1 right, x2 up) side by side, the target vermillion, the palm blue
(bha.twin.rendering's colours).

Twin: the MuJoCo scene (models/scene.xml, drawn by bha.twin.scene_view.SceneView) mirroring the
twin's posture, through the project's offscreen renderer. The OpenGL backend (EGL, OSMesa fallback)
is chosen at the first frame, also after mujoco was imported (bha.twin.rendering.select_gl_backend);
with neither, a RuntimeError says what to install. The CC plant has no MuJoCo state: its centre line
(the CC arcs, bha.twin.kinematics.backbone) is drawn with matplotlib's Agg canvas (no OpenGL needed)
in the same two views.

The vector env (bha.gym.vector_env) draws env 0, or the first k envs tiled row-major in a grid of
ceil(sqrt(k)) columns, unused tiles white (:class:`BatchView`): one twin scene posed per env, one CC view
per env.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bha.twin.rendering import REACHED_RGBA, TARGET_RGBA


class TwinView:
    """The twin's scene from the ``side`` and ``top`` cameras; ``width`` x ``height`` [px] per view."""

    def __init__(self, plant: Any, width: int, height: int) -> None:
        from bha.twin.rendering import select_gl_backend

        select_gl_backend(after_import=True)
        from bha.twin.scene_view import SceneView

        self._view = SceneView(plant, width, height, cameras=("side", "top"))

    def frame(self, target: NDArray[np.float64], palm: NDArray[np.float64], qpos: NDArray[np.float64] | None = None) -> NDArray[np.uint8]:
        """The plant's posture now, or ``qpos`` (another twin's of the same model layout)."""
        return self._view.frame(target, palm, qpos=qpos)

    def close(self) -> None:
        self._view.close()


class CCView:
    """The CC plant's centre line, palm and target in two matplotlib views of ``width`` x ``height`` [px]."""

    def __init__(self, plant: Any, width: int, height: int, reach: float) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        dpi = 100.0
        self.plant = plant
        self._fig = Figure(figsize=(2 * width / dpi, height / dpi), dpi=dpi)
        self._canvas = FigureCanvasAgg(self._fig)
        self._size = (int(height), 2 * int(width))
        r = 1.05 * reach  # [m] the trunk never leaves this box
        self._views = []
        for k, (title, axes, ylim) in enumerate((("side", (0, 2), (-0.3 * r, r)), ("top", (0, 1), (-r, r)))):
            ax = self._fig.add_axes((k / 2 + 0.01, 0.01, 0.48, 0.98))
            ax.set_xlim(-r, r)
            ax.set_ylim(*ylim)
            ax.set_aspect("equal", adjustable="box")
            ax.set_xticks([])
            ax.set_yticks([])
            ax.text(0.02, 0.97, title, transform=ax.transAxes, fontsize=8, va="top")
            ax.plot([0.0], [0.0], "s", color="0.2", ms=8)  # the base
            trunk, = ax.plot([], [], "-", color="0.35", lw=6, solid_capstyle="round")
            target, = ax.plot([], [], "o", color=TARGET_RGBA[:3], ms=7)
            palm, = ax.plot([], [], "o", color=REACHED_RGBA[:3], ms=6)
            self._views.append((axes, trunk, target, palm))

    def frame(self, target: NDArray[np.float64], palm: NDArray[np.float64]) -> NDArray[np.uint8]:
        from bha.twin.kinematics import backbone

        line = backbone(self.plant.q_true, self.plant.geometry)
        for (i, j), trunk, tgt, reached in self._views:
            trunk.set_data(line[:, i], line[:, j])
            tgt.set_data([target[i]], [target[j]])
            reached.set_data([palm[i]], [palm[j]])
        self._canvas.draw()
        rgb = np.asarray(self._canvas.buffer_rgba())[..., :3]
        h, w = self._size
        return np.ascontiguousarray(rgb[:h, :w])

    def close(self) -> None:
        self._fig.clear()


class BatchView:
    """Frames of the first ``k`` plants of a batch (TwinBatch or CCBatch), tiled (module docstring)."""

    def __init__(self, plant_name: str, batch: Any, k: int, width: int, height: int, ranges: Any) -> None:
        self.batch, self.k, self.twin = batch, int(k), plant_name == "twin"
        if self.twin:  # one scene, posed per env: the scene shows any variant's posture (same joints)
            self._views: list[Any] = [TwinView(batch.template, width, height)]
        else:
            from bha.twin.reach import max_reach

            reach = max_reach(ranges, batch.geometry)
            self._views = [CCView(batch.plants[i], width, height, reach) for i in range(self.k)]
        self.cols = math.ceil(math.sqrt(self.k))
        self.rows = math.ceil(self.k / self.cols)

    def frame(self, targets: NDArray[np.float64], palms: NDArray[np.float64]) -> NDArray[np.uint8]:
        """(rows * height, cols * 2 * width, 3) uint8: env i's frame in tile (i // cols, i % cols)."""
        if self.twin:
            qpos = self.batch.qpos
            tiles = [self._views[0].frame(targets[i], palms[i], qpos[i]) for i in range(self.k)]
        else:
            tiles = [v.frame(targets[i], palms[i]) for i, v in enumerate(self._views)]
        if self.k == 1:
            return tiles[0]
        h, w = tiles[0].shape[:2]
        out = np.full((self.rows * h, self.cols * w, 3), 255, dtype=np.uint8)
        for i, tile in enumerate(tiles):
            r, c = divmod(i, self.cols)
            out[r * h : (r + 1) * h, c * w : (c + 1) * w] = tile
        return out

    def close(self) -> None:
        for v in self._views:
            v.close()
