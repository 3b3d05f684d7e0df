"""`bha render` (issue #5 items 1 and 5): quick videos exist, are not blank and show the trunk.

Rendering runs in a subprocess: the OpenGL backend must be chosen before mujoco is imported, and
the test process has usually imported mujoco already.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import imageio.v2 as imageio
import numpy as np
import pytest

from bha.experiments.render import RenderConfig


def _bha(*argv: str, timeout: int = 240) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    code = "import sys; from bha.experiments.cli import main; raise SystemExit(main(sys.argv[1:]))"
    out = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True, env=env, timeout=timeout)
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def _frames(path) -> list[np.ndarray]:
    with imageio.get_reader(path) as r:
        return [np.asarray(f) for f in r]


def test_render_babble_and_grid_quick(tmp_path):
    babble = _bha("render", "babble", "--quick", "--out", str(tmp_path / "b"), "--json")
    assert babble["gl_backend"] in ("egl", "osmesa")
    frames = _frames(babble["video"])
    assert len(frames) == babble["frames"] >= 3
    assert all(f.std() > 5.0 for f in frames)  # not blank
    assert frames[0].shape[1] == 2 * 160  # side and top view side by side
    assert any(np.abs(frames[0].astype(int) - f.astype(int)).max() > 30 for f in frames[1:])  # the trunk moves

    grid = _bha("render", "grid", "--quick", "--out", str(tmp_path / "g"), "--json")
    assert os.path.getsize(grid["video"]) > 1000 and os.path.getsize(grid["png"]) > 1000
    assert grid["targets"] == 3 and np.isfinite(grid["mean_m"])


def test_render_config_rejects_bad_input():
    with pytest.raises(ValueError, match="kind"):
        RenderConfig(kind="movie")
    with pytest.raises(ValueError, match="every"):
        RenderConfig(every=0)
    with pytest.raises(ValueError, match="max_targets"):
        RenderConfig(max_targets=121)
    with pytest.raises(ValueError, match="learner: no such learner file"):
        RenderConfig(kind="grid", learner=Path("does/not/exist.npz"))


def test_scene_view_refuses_another_model_variant():
    from bha.twin.scene_view import SceneView

    class Fake:
        class model:  # noqa: N801 - stands in for an MjModel with another nq
            nq = 5

    with pytest.raises(ValueError, match="plant: only the default twin model"):
        SceneView(Fake(), 64, 48)


def test_cameras_frame_the_whole_trunk_in_every_posture() -> None:
    """The side and top cameras of scene.xml see every body, the palm and the finger tips in the most bent
    postures of the workspace (each segment's bellows at their limits in turn, from random open-loop holds),
    in frames of the videos' width/height (the narrowest the package renders; BHAReach-v0's are wider)."""
    import mujoco

    from bha.twin.rendering import in_view
    from bha.twin.twin import NoiseParams, TwinPlant

    from bha import models

    scene = mujoco.MjModel.from_xml_path(str(models.path("scene.xml")))
    data = mujoco.MjData(scene)
    plant = TwinPlant(seed=0, noise=NoiseParams(0.0, 0.0))
    pmax = plant.geometry.pressure_max_per_bellow
    extremes = [np.tile(np.roll([1.0, 0.0, 0.0], i), 3) * pmax for i in range(3)]  # one bellow line at max
    extremes += [np.tile(np.roll([1.0, 1.0, 0.0], i), 3) * pmax for i in range(3)]
    extremes += list(np.random.default_rng(0).choice([0.0, 1.0], (6, 9)) * pmax)
    _, palms, _ = plant.hold_many(np.array(extremes), 20.0)
    assert np.ptp(palms[:, 0]) > 0.8  # the postures really span the workspace
    for p in extremes:
        plant.reset()
        plant.hold_pressure(p, 20.0)
        data.qpos[:] = plant.data.qpos
        mujoco.mj_forward(scene, data)
        tips = [data.geom_xpos[scene.geom(f"fin{k}").id] for k in (1, 2, 3)]
        points = np.vstack([data.xpos[1 : scene.nbody - 2], data.site("palm").xpos, *tips])  # all but the 2 markers
        for cam in ("side", "top"):
            aspect = RenderConfig().width / RenderConfig().height
            assert in_view(scene, data, cam, points, aspect=aspect, margin=0.05).all(), (cam, p)


_FILMED = """
import sys, json
import numpy as np
from bha.twin.rendering import select_gl_backend
select_gl_backend()
from pathlib import Path
from bha.twin.kinematics import forward
from bha.twin.twin import TwinPlant
from bha.experiments.render import RenderConfig, film_evaluation
from bha.learning.evaluation import evaluate
from bha.learning.llm import LocalLinearMap
from bha.learning.workspace import psi
plant = TwinPlant(seed=4)
plant.step(plant.q_home + 0.005)
learner = LocalLinearMap(psi(forward(plant.q_home)), plant.q_home, 0.1)
X = forward(plant.q_home + np.random.default_rng(0).normal(0.0, 0.004, (3, 9)))
s = plant.get_state()
plain = evaluate(learner, plant, X, seconds=2.0)
plant.set_state(s)
filmed, info = film_evaluation(learner, plant, X, RenderConfig.quick("grid"), Path(sys.argv[1]))
print(json.dumps({"same": bool(np.array_equal(plain.x, filmed.x) and np.array_equal(plain.q, filmed.q)), "frames": info["frames"]}))
"""


def test_filming_an_evaluation_does_not_change_its_numbers(tmp_path):
    """The filmed evaluation (the main job's grid video) is the same batch of settles as the plain one."""
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    out = subprocess.run([sys.executable, "-c", _FILMED, str(tmp_path)], capture_output=True, text=True, env=env, timeout=240)
    assert out.returncode == 0, out.stderr[-3000:]
    res = json.loads(out.stdout.strip().splitlines()[-1])
    assert res["same"] and res["frames"] >= 3


def test_a_views_axes_in_cm_are_where_the_camera_looks() -> None:
    """The extent of each orthographic view (the stills' cm axes, the 10 cm scale bar) agrees with the
    camera's own pose: points just inside its edges are in view, points just outside are not."""
    import mujoco

    from bha import models
    from bha.twin.rendering import camera_view, in_view

    scene = mujoco.MjModel.from_xml_path(str(models.path("scene.xml")))
    data = mujoco.MjData(scene)
    mujoco.mj_forward(scene, data)
    for cam in ("side", "top"):
        v = camera_view(scene, cam, 400, 304)
        assert v.orthographic and v.px_per_m == pytest.approx(304 / scene.camera(cam).fovy[0])
        left, right, bottom, top = v.extent()
        depth_axis = np.cross(v.right, v.up)
        for (a, b), inside in (((left + 0.01, bottom + 0.01), True), ((right - 0.01, top - 0.01), True),
                               ((left - 0.01, 0.5 * (bottom + top)), False), ((0.5 * (left + right), top + 0.01), False)):
            point = a * v.right + b * v.up + (data.cam_xpos[scene.camera(cam).id] @ depth_axis - 1.0) * depth_axis
            assert bool(in_view(scene, data, cam, point, aspect=400 / 304)[0]) is inside, (cam, a, b)
