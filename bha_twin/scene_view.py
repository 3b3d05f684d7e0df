"""SceneView: the scene models/scene.xml (floor, lights, cameras, target and palm markers, the trunk)
mirroring a twin's posture, rendered offscreen from several cameras in one pass. Used by the videos
(bha.experiments.render) and BHAReach-v0's frames (bha.gym.render)."""

from __future__ import annotations

from typing import Any, Callable, Iterable, Sequence

import numpy as np
from numpy.typing import NDArray

from bha import models
from bha.twin.rendering import REACHED_RGBA, TARGET_RGBA, CameraView, Marker, OffscreenRenderer, camera_view

CURRENT_TARGET_RGBA = (*TARGET_RGBA[:3], 0.6)  # see-through: the reached point shows inside it when they meet

VIEW_NAMES = {"side": "side view", "top": "top view"}
SCALE_M = 0.10  # [m] the scale bar in every view


# ---- scene ---------------------------------------------------------------------------------------------
class SceneView:
    """The scene (models/scene.xml) mirroring a twin's posture, rendered from several cameras.

    Args:
        plant: a TwinPlant of the default model (its nq must equal the scene's).
        width, height: size of each camera view [px].
        cameras: camera names of scene.xml, drawn left to right.

    Raises:
        ValueError: the plant's model differs from the one scene.xml includes (another variant).
    """

    def __init__(self, plant: Any, width: int, height: int, cameras: Sequence[str] = ("side", "top"),
                 on_frame: Callable[[], None] | None = None) -> None:
        import mujoco

        self._mj = mujoco
        self.model = mujoco.MjModel.from_xml_path(str(models.path("scene.xml")))
        pm = getattr(plant, "model", None)
        if pm is None or pm.nq != self.model.nq:
            raise ValueError(
                f"plant: only the default twin model can be rendered (scene.xml has nq={self.model.nq}, the plant "
                f"{'has no MuJoCo model' if pm is None else f'has nq={pm.nq}'}); render with TwinPlant()'s default ModelConfig"
            )
        self.plant = plant
        self.on_frame = on_frame  # called after every frame (progress)
        self.data = mujoco.MjData(self.model)
        self._target_geom = self.model.geom("target_marker").id
        self._reached_geom = self.model.geom("reached_marker").id
        self._target_body = self.model.body("target").mocapid[0]
        self._reached_body = self.model.body("reached").mocapid[0]
        self._rgba = {self._target_geom: CURRENT_TARGET_RGBA, self._reached_geom: REACHED_RGBA}
        for geom, rgba in self._rgba.items():
            self.model.geom_rgba[geom] = rgba
        self.cameras = tuple(cameras)
        # coarser spheres/cylinders: marker-heavy frames render ~2x faster, the look barely changes
        self.model.vis.quality.numslices, self.model.vis.quality.numstacks = 12, 8
        self.model.vis.global_.offwidth = max(self.model.vis.global_.offwidth, width * len(self.cameras))
        self.renderer = OffscreenRenderer(self.model, width, height, views=len(self.cameras))
        flags = self.renderer.scene.flags
        # shadows and reflections cost ~5x the render time on a software GL and add nothing here
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        self.views = [camera_view(self.model, c, width, height) for c in self.cameras]
        self.frames = 0
        self.last_raw: NDArray[np.uint8] | None = None  # the last frame without annotations (stills redraw it)
        self.last_legend: list[tuple[str, tuple[float, ...]]] = []

    def _marker(self, geom: int, body: int, pos: NDArray[np.float64] | None) -> None:
        if pos is None:
            self.model.geom_rgba[geom, 3] = 0.0
        else:
            self.model.geom_rgba[geom, 3] = self._rgba[geom][3]
            self.data.mocap_pos[body] = np.asarray(pos, dtype=np.float64)

    def frame(
        self,
        target: NDArray[np.float64] | None = None,
        reached: NDArray[np.float64] | None = None,
        markers: Iterable[Marker] = (),
        text: str = "",
        qpos: NDArray[np.float64] | None = None,
        labels: tuple[str, str] = ("target x*", "reached x"),
    ) -> NDArray[np.uint8]:
        """(height, width * cameras, 3) uint8 image of the plant now (or of ``qpos``) with the markers, each
        view labelled and with a 10 cm scale bar; with ``text``, a band below the views (:func:`annotate`)
        holds the caption and a legend of the markers shown (``labels``: the target's and the reached
        marker's names there)."""
        mj = self._mj
        markers = list(markers)
        self.data.qpos[:] = self.plant.data.qpos if qpos is None else qpos
        self._marker(self._target_geom, self._target_body, target)
        self._marker(self._reached_geom, self._reached_body, reached)
        mj.mj_forward(self.model, self.data)
        img = self.renderer.views(self.data, self.cameras, markers=markers)  # one scene, all cameras, one read-back
        self.frames += 1
        legend = [(lab, rgba) for lab, rgba, shown in ((labels[0], CURRENT_TARGET_RGBA, target is not None),
                                                        (labels[1], REACHED_RGBA, reached is not None)) if shown]
        legend += list(dict.fromkeys((m.label, tuple(m.rgba)) for m in markers if m.label))
        self.last_raw, self.last_legend = img, legend
        if self.on_frame is not None:
            self.on_frame()
        return annotate(img, self.views, legend if text else [], text)

    def close(self) -> None:
        self.renderer.close()

    def __enter__(self) -> "SceneView":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _font(size: int):  # noqa: ANN202 - a PIL font: Pillow's scalable default, its bitmap font without FreeType
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except (TypeError, ValueError, OSError):
        return ImageFont.load_default()


def _rgb(rgba: Sequence[float], background: float = 250.0) -> tuple[int, int, int]:
    """An RGBA colour [0, 1] as 8-bit RGB over the band's background (see-through markers look see-through)."""
    a = float(rgba[3]) if len(rgba) > 3 else 1.0
    return tuple(int(round(255 * c * a + background * (1 - a))) for c in rgba[:3])  # type: ignore[return-value]


def annotate(img: NDArray[np.uint8], views: Sequence[CameraView], legend: Sequence[tuple[str, Sequence[float]]] = (),
             text: str = "") -> NDArray[np.uint8]:
    """Label each view ('side view: x1 right, x3 up') and draw a 10 cm scale bar in it; with ``text`` or a
    ``legend``, add a band of two lines below the views: the caption, then the legend. The band's height
    depends only on the frame's, so every frame of a video has the same size (a multiple of 8 px, the
    video codec's blocks, when the views' is)."""
    from PIL import Image, ImageDraw

    h, total_w = img.shape[:2]
    w = total_w // max(1, len(views))
    size = max(9, round(h / 24))
    font = _font(size)
    line = size + 8
    band = 8 * -(-(2 * line + 6) // 8) if (text or legend) else 0
    im = Image.new("RGB", (total_w, h + band), (250, 250, 250))
    im.paste(Image.fromarray(img), (0, 0))
    draw = ImageDraw.Draw(im)
    for k, v in enumerate(views):
        x0 = k * w
        right, up = v.axis_names()
        label = f"{VIEW_NAMES.get(v.name, v.name)}: {right} right, {up} up"
        draw.rectangle((x0, 0, x0 + font.getlength(label) + 10, line), fill=(255, 255, 255))
        draw.text((x0 + 5, 3), label, fill=(20, 20, 20), font=font)
        bar = SCALE_M * v.px_per_m
        bx, by = x0 + 10, h - 10
        draw.rectangle((bx - 4, by - size - 10, bx + max(bar, font.getlength("10 cm")) + 4, by + 5), fill=(255, 255, 255))
        draw.rectangle((bx, by - 2, bx + bar, by + 2), fill=(20, 20, 20))
        draw.text((bx, by - size - 7), "10 cm" if v.orthographic else "10 cm at the origin", fill=(20, 20, 20), font=font)
        if k:
            draw.line((x0, 0, x0, h), fill=(255, 255, 255), width=2)
    if band:
        y = h + (band - 2 * line) // 2 + 2
        draw.text((8, y), text, fill=(20, 20, 20), font=font)
        x, y = 8, y + line
        for lab, rgba in legend:
            draw.ellipse((x, y + 1, x + size, y + 1 + size), fill=_rgb(rgba), outline=(20, 20, 20))
            draw.text((x + size + 4, y), lab, fill=(20, 20, 20), font=font)
            x += font.getlength(lab) + size + 16
    return np.asarray(im)
