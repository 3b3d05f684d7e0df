"""Everything is in pyproject.toml; this only ships ``bha_gym.pth`` at the top of site-packages
(gymnasium >= 1.0 reads no entry points, see _bha_gym_hook.py). The pytest-cov pattern: the file is
copied into the build tree, which a wheel holds; an editable wheel (pip install -e) holds what lands
in the install folder instead."""

from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

PTH = "bha_gym.pth"


class BuildPyWithPth(build_py):
    def _target(self) -> Path:
        if getattr(self, "editable_mode", False):
            return Path(self.get_finalized_command("install").install_lib, PTH)
        return Path(self.build_lib, PTH)

    def run(self) -> None:
        super().run()
        self.copy_file(str(Path(__file__).parent / PTH), str(self._target()), preserve_mode=False)

    def get_outputs(self, include_bytecode: bool = True) -> list[str]:
        extra = [] if getattr(self, "editable_mode", False) else [str(self._target())]
        return [*super().get_outputs(include_bytecode), *extra]


setup(cmdclass={"build_py": BuildPyWithPth})
