"""A non-editable install into a fresh virtual environment finds its models from any folder."""

import os
import subprocess
import sys
import sysconfig
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_non_editable_install_ships_models(tmp_path):
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    py = venv / "bin" / "python"
    site = subprocess.run(
        [str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], check=True, capture_output=True, text=True
    ).stdout.strip()
    # Dependencies (mujoco, numpy, ...) come from this environment through a .pth file, so the
    # test needs no network; the project itself is installed fresh and non-editable.
    Path(site, "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation", "--target", site, str(REPO)],
        check=True,
        env={**os.environ, "PIP_DISABLE_PIP_VERSION_CHECK": "1"},
    )
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    code = (
        "import bha_twin, models, mujoco; from bha_twin.ranges import ActuationRanges, ranges_path; "
        "from importlib import resources; import pathlib; "
        "r = ActuationRanges.load(); xml = pathlib.Path(str(resources.files('models')));"
        "assert str(pathlib.Path(bha_twin.__file__).resolve()).startswith(str(pathlib.Path(%r).resolve())), bha_twin.__file__;"
        "[mujoco.MjModel.from_xml_path(str(p)) for p in sorted(xml.glob('*.xml'))];"
        "print('ok', len(list(xml.glob('*.xml'))), r.lengths.shape)"
    ) % site
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    out = subprocess.run([str(py), "-c", code], cwd=elsewhere, check=True, capture_output=True, text=True, env=env)
    assert out.stdout.startswith("ok")
    # The wheel's bha_gym.pth registers BHAReach-v0 on `import gymnasium` (gymnasium >= 1.0 reads no
    # entry points); gymnasium comes from this environment like the other dependencies.
    assert Path(site, "bha_gym.pth").is_file()
    code = (
        "import sys; assert 'bha_gym' not in sys.modules; import gymnasium; e = gymnasium.make('BHAReach-v0', plant='cc'); "
        "import bha_gym; print('env', type(e.unwrapped).__name__, bha_gym.__file__)"
    )
    out = subprocess.run([str(py), "-c", code], cwd=elsewhere, check=True, capture_output=True, text=True, env=env)
    assert out.stdout.startswith(f"env BHAReachEnv {site}"), out.stdout  # the fresh install's package
