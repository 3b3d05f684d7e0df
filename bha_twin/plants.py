"""Plant construction by name, so every experiment can run on either plant, one at a time or in batches."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, overload

from bha.learning.plant import Plant

if TYPE_CHECKING:
    from bha.twin.cc_batch import CCBatch
    from bha.twin.twin_batch import TwinBatch

PLANTS = ("cc", "twin")


@overload
def make_plant(name: str, seed: int = 0, n: None = None, **kwargs: Any) -> Plant: ...
@overload
def make_plant(name: str, seed: int = 0, *, n: int, **kwargs: Any) -> CCBatch | TwinBatch: ...


def make_plant(name: str, seed: int = 0, n: int | None = None, **kwargs: Any) -> Plant | CCBatch | TwinBatch:
    """A fresh plant: ``"cc"`` (constant-curvature, Sec. V-A) or ``"twin"`` (MuJoCo twin).

    ``n``: None for one plant, or the batch form of n plants (CCBatch / TwinBatch; plant k is the single
    plant seeded ``seed + k``, unless ``seeds=`` lists them). Keyword arguments go to the constructor; the
    twin also takes ``params=PATH``, a parameter file (bha.twin.param_file, e.g. written by ``bha
    calibrate``) whose values replace the shipped ones.
    """
    if name not in PLANTS:
        raise ValueError(f"plant: unknown plant {name!r}; choose one of {', '.join(PLANTS)}")
    if n is not None:
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ValueError(f"n: need an integer >= 1 (or None for one plant), got {n!r}")
        if name == "cc":
            from bha.twin.cc_batch import CCBatch

            return CCBatch(n, seed=seed, **kwargs)
        from bha.twin.twin_batch import TwinBatch

        return TwinBatch(n, seed=seed, **_twin_kwargs(kwargs))
    if name == "cc":
        from bha.twin.cc_plant import CCPlant

        return CCPlant(seed=seed, **kwargs)
    from bha.twin.twin import TwinPlant

    return TwinPlant(seed=seed, **_twin_kwargs(kwargs))


def _twin_kwargs(kwargs: dict[str, Any]) -> dict[str, Any]:
    """The twin's constructor arguments with ``params=PATH`` read into its ``config``."""
    path = kwargs.pop("params", None)
    if path is None:
        return kwargs
    from dataclasses import replace

    from bha.twin.twin_params import ModelConfig, load_params

    return {**kwargs, "config": replace(kwargs.get("config", ModelConfig()), params=load_params(str(path)))}
