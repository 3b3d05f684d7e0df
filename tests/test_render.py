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

from experiments.render import RenderConfig


def _bha(*argv: str, timeout: int = 240) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    code = "import sys; from experiments.cli import main; raise SystemExit(main(sys.argv[1:]))"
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
    from experiments.render import SceneView

    class Fake:
        class model:  # noqa: N801 - stands in for an MjModel with another nq
            nq = 5

    with pytest.raises(ValueError, match="plant: only the default twin model"):
        SceneView(Fake(), 64, 48)
