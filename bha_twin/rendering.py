"""Offscreen rendering with no display: frames of a MuJoCo scene with markers, and mp4 videos.

The OpenGL backend must be chosen before ``mujoco`` is first imported (MuJoCo and PyOpenGL read
``MUJOCO_GL`` / ``PYOPENGL_PLATFORM`` at import), so :func:`select_gl_backend` probes candidates in a
subprocess: EGL first, OSMesa as fallback, and a clear error when neither works. A backend chosen after
mujoco was imported (``select_gl_backend(after_import=True)``, e.g. by an environment created after
others) is loaded from its own mujoco module by :func:`gl_context_class`, as long as PyOpenGL has not
been imported for another platform.
"""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

BACKENDS = ("egl", "osmesa")
_PROBE = "import mujoco; c = mujoco.GLContext(16, 16); c.make_current(); c.free(); print('ok')"


def _probe(backend: str) -> str | None:
    """None if ``backend`` can make an offscreen context, else the reason it cannot."""
    env = {**os.environ, "MUJOCO_GL": backend, "PYOPENGL_PLATFORM": backend}
    try:
        out = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, timeout=120)
    except subprocess.TimeoutExpired:
        return "timed out"
    if out.returncode == 0 and out.stdout.strip().endswith("ok"):
        return None
    lines = (out.stderr or out.stdout).strip().splitlines()
    return lines[-1] if lines else f"exit code {out.returncode}"


def select_gl_backend(after_import: bool = False) -> str:
    """Choose and export the offscreen OpenGL backend; returns its name.

    A backend already set in ``MUJOCO_GL`` is respected. Otherwise EGL, then OSMesa, are probed.
    ``after_import``: allowed after mujoco was imported (the renderer then loads the chosen backend
    through :func:`gl_context_class`).

    Raises:
        RuntimeError: no backend works, with each backend's failure.
    """
    if os.environ.get("MUJOCO_GL"):
        return os.environ["MUJOCO_GL"]
    if "mujoco" in sys.modules and not after_import:
        raise RuntimeError("select_gl_backend() must run before mujoco is imported (MUJOCO_GL is read at import)")
    failures = {}
    for backend in BACKENDS:
        reason = _probe(backend)
        if reason is None:
            os.environ["MUJOCO_GL"] = backend
            os.environ["PYOPENGL_PLATFORM"] = backend
            return backend
        failures[backend] = reason
    detail = "; ".join(f"{k}: {v}" for k, v in failures.items())
    raise RuntimeError(
        f"no offscreen OpenGL backend works ({detail}). Install Mesa's EGL (Debian: libegl1 libegl-mesa0) "
        "or OSMesa (libosmesa6), or set MUJOCO_GL yourself."
    )


def gl_context_class() -> type:
    """The GL context class of the backend in ``MUJOCO_GL``: mujoco binds ``mujoco.GLContext`` at
    import, so a backend exported later is taken from its own module (the same class when it was set
    before the import)."""
    import mujoco

    backend = os.environ.get("MUJOCO_GL", "").lower().strip()
    if backend in BACKENDS:
        return importlib.import_module(f"mujoco.{backend}").GLContext
    return mujoco.GLContext


@dataclass(frozen=True)
class Marker:
    """A sphere drawn into a frame (target, reached point, trail point); ``label`` names it in a legend."""

    pos: NDArray[np.float64]  # (3,) [m]
    rgba: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 1.0)
    radius: float = 0.01  # [m]
    label: str = ""


# Okabe-Ito colours (colour-blind safe), as in bha.experiments.plots: targets vermillion, reached points blue
TARGET_RGBA = (0.835, 0.369, 0.0, 1.0)
REACHED_RGBA = (0.0, 0.447, 0.698, 1.0)
TRAIL_RGBA = (0.0, 0.620, 0.451, 0.7)  # bluish green
MARKER_RADIUS = {"target": 0.025, "reached": 0.02, "grid": 0.012, "trail": 0.008}  # [m]: 4-10 px at the scene's scale


@dataclass(frozen=True)
class CameraView:
    """What a fixed camera of a model shows: the world axes along the image's right and up directions, the
    world coordinates of the image centre along them [m], the view's size [m] and its scale [px/m].
    Exact for an orthographic camera; for a perspective one, at the plane through the world origin."""

    name: str
    right: NDArray[np.float64]  # (3,) unit vector
    up: NDArray[np.float64]  # (3,)
    centre: tuple[float, float]  # [m] along right, up
    size: tuple[float, float]  # [m] width, height
    px_per_m: float
    orthographic: bool

    def axis_names(self) -> tuple[str, str]:
        """('x1', 'x3') for the side view: the world axes the image's right and up directions follow."""
        return tuple(f"x{int(np.argmax(np.abs(v))) + 1}" for v in (self.right, self.up))  # type: ignore[return-value]

    def extent(self) -> tuple[float, float, float, float]:
        """(left, right, bottom, top) [m] along the image's axes (matplotlib's imshow extent)."""
        (cx, cy), (w, h) = self.centre, self.size
        return (cx - w / 2, cx + w / 2, cy - h / 2, cy + h / 2)


def camera_view(model, camera: str, width: int, height: int) -> CameraView:  # noqa: ANN001 - mujoco.MjModel
    """The :class:`CameraView` of a fixed camera of ``model`` (its parent must be the world) at ``width`` x ``height`` px."""
    import mujoco

    cam = model.camera(camera)
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, cam.quat)
    R = mat.reshape(3, 3)  # columns: camera x (right), y (up), z (backwards)
    right, up, pos = R[:, 0], R[:, 1], np.asarray(cam.pos, dtype=np.float64)
    ortho = bool(model.cam_projection[cam.id])
    fovy = float(model.cam_fovy[cam.id])
    h = fovy if ortho else 2.0 * abs(float(pos @ R[:, 2])) * np.tan(np.radians(fovy) / 2.0)
    w = h * width / height
    return CameraView(camera, right, up, (float(pos @ right), float(pos @ up)), (w, h), height / h, ortho)


class OffscreenRenderer:
    """Renders RGB frames of a model's cameras, with extra marker spheres; several cameras side by side.

    Args:
        model: a compiled ``mujoco.MjModel`` (its offscreen buffer must be >= views * width x height).
        width, height: image size of one camera view [px].
        views: the most cameras :meth:`views` draws side by side.

    Several views share one scene: the geoms and markers are built once per frame, each camera only
    moves the viewpoint, and all views are drawn into one buffer and read back at once.
    """

    def __init__(self, model, width: int = 640, height: int = 480, views: int = 1) -> None:
        import mujoco

        if width * views > model.vis.global_.offwidth or height > model.vis.global_.offheight:
            raise ValueError(
                f"width/height: {views} x {width}x{height} exceeds the model's offscreen buffer "
                f"{model.vis.global_.offwidth}x{model.vis.global_.offheight} (visual/global offwidth, offheight)"
            )
        self._mj = mujoco
        self.model = model
        self.width, self.height, self.max_views = int(width), int(height), int(views)
        self._gl = gl_context_class()(self.width * self.max_views, self.height)
        self._gl.make_current()
        self._context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._context)
        self.scene = mujoco.MjvScene(model, maxgeom=10_000)
        self._perturb = mujoco.MjvPerturb()
        self._cameras: dict[str | int, object] = {}

    def _camera(self, camera: str | int):  # noqa: ANN202 - mujoco.MjvCamera
        if camera not in self._cameras:
            mj = self._mj
            cam = mj.MjvCamera()
            if camera == -1:
                mj.mjv_defaultFreeCamera(self.model, cam)
            else:
                cid = mj.mj_name2id(self.model, mj.mjtObj.mjOBJ_CAMERA, camera) if isinstance(camera, str) else int(camera)
                if not 0 <= cid < self.model.ncam:
                    raise ValueError(f"camera: the model has no camera named {camera!r}")
                cam.type, cam.fixedcamid = mj.mjtCamera.mjCAMERA_FIXED, cid
            self._cameras[camera] = cam
        return self._cameras[camera]

    def frame(
        self, data, camera: str | int = -1, markers: Iterable[Marker] = (), hidden_groups: Sequence[int] = ()
    ) -> NDArray[np.uint8]:
        """(height, width, 3) uint8 image of ``data`` seen from ``camera`` (name, id, -1 = free).

        ``hidden_groups``: geom groups not to draw (e.g. to see what the trunk's geoms contribute).
        """
        return self.views(data, (camera,), markers, hidden_groups)

    def views(
        self, data, cameras: Sequence[str | int], markers: Iterable[Marker] = (), hidden_groups: Sequence[int] = ()
    ) -> NDArray[np.uint8]:
        """(height, width * len(cameras), 3) uint8 image: the cameras side by side, left to right."""
        mj = self._mj
        if not 1 <= len(cameras) <= self.max_views:
            raise ValueError(f"cameras: need 1..{self.max_views} cameras, got {len(cameras)}")
        cams = [self._camera(c) for c in cameras]
        option = mj.MjvOption()
        for g in hidden_groups:
            option.geomgroup[g] = 0
        self._gl.make_current()
        scene, w, h = self.scene, self.width, self.height
        mj.mjv_updateScene(self.model, data, option, self._perturb, cams[0], mj.mjtCatBit.mjCAT_ALL, scene)
        for m in markers:
            if scene.ngeom >= scene.maxgeom:
                break  # the scene buffer is full: draw what fits
            mj.mjv_initGeom(
                scene.geoms[scene.ngeom],
                mj.mjtGeom.mjGEOM_SPHERE,
                np.array([m.radius, 0.0, 0.0]),
                np.asarray(m.pos, dtype=np.float64),
                np.eye(3).ravel(),
                np.asarray(m.rgba, dtype=np.float32),
            )
            scene.ngeom += 1
        for k, cam in enumerate(cams):
            if k:  # same geoms, another viewpoint (the headlight follows the camera)
                mj.mjv_updateCamera(self.model, data, cam, scene)
                mj.mjv_makeLights(self.model, data, scene)
            mj.mjr_render(mj.MjrRect(k * w, 0, w, h), scene, self._context)
        rgb = np.empty((h, w * len(cams), 3), dtype=np.uint8)
        mj.mjr_readPixels(rgb, None, mj.MjrRect(0, 0, w * len(cams), h), self._context)
        return np.flipud(rgb).copy()

    def close(self) -> None:
        if self._gl is not None:
            self._gl.make_current()
            self._context.free()
            self._gl.free()
            self._gl = None

    def __enter__(self) -> "OffscreenRenderer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def in_view(model: "mujoco.MjModel", data: "mujoco.MjData", camera: str, points: ArrayLike, aspect: float = 1.0, margin: float = 0.0) -> NDArray[np.bool_]:
    """Whether world points (k, 3) [m] lie inside a camera's view (pinhole with vertical ``fovy``, or an
    orthographic view ``fovy`` metres high; width/height ``aspect``), ``margin`` [0, 1) of the half-extent
    kept free at the borders. Needs ``mj_kinematics``/``mj_camlight``."""
    cam = model.camera(camera).id
    pts = np.atleast_2d(np.asarray(points, dtype=np.float64))
    v = (pts - data.cam_xpos[cam]) @ data.cam_xmat[cam].reshape(3, 3)  # camera frame: x right, y up, -z forward
    depth = -v[:, 2]
    if model.cam_projection[cam]:  # orthographic: fovy is the view's height in metres
        half = model.cam_fovy[cam] / 2.0 * (1.0 - margin)
        return (depth > 0) & (np.abs(v[:, 0]) < half * aspect) & (np.abs(v[:, 1]) < half)
    half = np.tan(np.radians(model.cam_fovy[cam]) / 2.0) * (1.0 - margin)
    with np.errstate(divide="ignore", invalid="ignore"):
        ok = (depth > 0) & (np.abs(v[:, 0] / depth) < half * aspect) & (np.abs(v[:, 1] / depth) < half)
    return ok


def write_video(path: str | Path, frames: Sequence[ArrayLike] | Iterable[ArrayLike], fps: float = 20.0) -> Path:
    """Write RGB frames (H, W, 3) uint8 to an mp4 with imageio-ffmpeg's bundled ffmpeg (no system ffmpeg).

    Written to a temporary name first and renamed, so an interrupted run leaves no broken video.
    """
    import imageio.v2 as imageio

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    n = 0
    with imageio.get_writer(tmp, fps=fps, codec="libx264", quality=7, macro_block_size=8) as writer:
        for frame in frames:
            writer.append_data(np.asarray(frame, dtype=np.uint8))
            n += 1
    if n == 0:
        tmp.unlink(missing_ok=True)
        raise ValueError("frames: no frames to write")
    os.replace(tmp, path)
    return path
