"""Plant construction by name, so every experiment can run on either plant."""

from __future__ import annotations

from typing import Any

from bha.learning.plant import Plant

PLANTS = ("cc", "twin")


def make_plant(name: str, seed: int = 0, **kwargs: Any) -> Plant:
    """A fresh plant: ``"cc"`` (constant-curvature, Sec. V-A) or ``"twin"`` (MuJoCo twin).

    Keyword arguments go to the plant's constructor; the twin also takes ``params=PATH``, a parameter
    file (bha.twin.param_file, e.g. written by ``bha calibrate``) whose values replace the shipped ones.
    """
    if name == "cc":
        from bha.twin.cc_plant import CCPlant

        return CCPlant(seed=seed, **kwargs)
    if name == "twin":
        from bha.twin.twin import TwinPlant

        path = kwargs.pop("params", None)
        if path is not None:
            from dataclasses import replace

            from bha.twin.twin_params import ModelConfig, load_params

            kwargs["config"] = replace(kwargs.get("config", ModelConfig()), params=load_params(str(path)))
        return TwinPlant(seed=seed, **kwargs)
    raise ValueError(f"plant: unknown plant {name!r}; choose one of {', '.join(PLANTS)}")
