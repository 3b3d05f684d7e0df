"""bha: a MuJoCo digital twin of the Festo Bionic Handling Assistant with the online goal-babbling
learner and Cartesian feedback controller of Rolf & Steil.

Subpackages: ``bha.learning`` (the learner, pure numpy), ``bha.twin`` (the robot: CC model and MuJoCo
twin), ``bha.gym`` (BHAReach-v0, extra ``[gym]``), ``bha.experiments`` (trial engine, the paper's
protocols, the ``bha`` command line), data in ``bha.models``. The names below are the public API; each
is imported on first use, so ``import bha.learning`` never loads MuJoCo.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.3.0"  # the one place the version is set (pyproject reads it); CHANGELOG.md per release

# public name -> module that defines it
_API = {
    "make_plant": "bha.twin.plants",
    "CCPlant": "bha.twin.cc_plant",
    "TwinPlant": "bha.twin.twin",
    "Plant": "bha.learning.plant",
    "Observation": "bha.learning.plant",
    "GoalBabbler": "bha.learning.goal_babbling",
    "BabblingConfig": "bha.learning.goal_babbling",
    "load_targets": "bha.learning.targets",
    "TrialConfig": "bha.experiments.babble",
    "run_trial": "bha.experiments.babble",
}

__all__ = sorted(_API)


def __getattr__(name: str) -> Any:
    if name in _API:
        value = getattr(importlib.import_module(_API[name]), name)
        globals()[name] = value  # once imported, a plain attribute
        return value
    raise AttributeError(f"module 'bha' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
