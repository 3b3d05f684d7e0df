"""Everything is in pyproject.toml; this only ships ``bha_gym.pth`` at the top of site-packages
(gymnasium >= 1.0 reads no entry points, see _bha_gym_hook.py). The pytest-cov pattern: the file is
copied into the build tree, so every wheel (and every install built from one) contains it."""

from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

PTH = "bha_gym.pth"


class BuildPyWithPth(build_py):
    def run(self) -> None:
        super().run()
        self.copy_file(str(Path(__file__).parent / PTH), str(Path(self.build_lib) / PTH), preserve_mode=False)

    def get_outputs(self, include_bytecode: bool = True) -> list[str]:
        return [*super().get_outputs(include_bytecode), str(Path(self.build_lib) / PTH)]


setup(cmdclass={"build_py": BuildPyWithPth})
