"""The twin's uncertain parameters: their ranges, a point in them, and a twin built at that point.

The uncertain parameters ("factors") are every parameter tagged [assume] in the twin's dataclasses
(bha.twin.param_meta), over the plausible range declared beside it: the model's (bha.twin.twin_params),
the length controller's and the sensors'. They are the one table both the global sensitivity analysis
(``bha validate uncertainty``, bha.experiments.uncertainty) and the environment's domain randomisation
(``BHAReach-v0``'s ``randomize``, bha.gym.env) draw from; models/README.md's parameter table prints it.

A field that every segment has (e.g. ``stop_min``) is one factor, set on segment 3, from which segments 1
and 2 are derived as in the shipped twin; a per-segment tuple (the folds' yield forces) moves all its
entries together from their lows to their highs. A factor tagged ``log`` is log-uniform over its range.
Calibrated values stay at the calibration.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bha.twin.length_controller import ControllerParams
from bha.twin.param_meta import rows
from bha.twin.twin import NoiseParams, TwinPlant, compiled_model
from bha.twin.twin_params import ModelConfig, default_params, derived_params, replace_path

SEGMENT = "params.segments[2]."


@dataclass(frozen=True)
class Factor:
    """One uncertain parameter: its dotted path (``params.``, ``controller.`` or ``noise.``) and range."""

    name: str
    low: Any
    high: Any
    source: str
    why: str
    log: bool = False

    def value(self, u: float) -> Any:
        """The parameter's value at ``u`` in [0, 1] along its range."""
        lo, hi = np.asarray(self.low, dtype=float), np.asarray(self.high, dtype=float)
        v = lo * (hi / lo) ** u if self.log else lo + u * (hi - lo)
        return tuple(float(x) for x in v) if v.ndim else float(v)


@functools.lru_cache(maxsize=1)
def _factors() -> tuple[Factor, ...]:
    out: dict[str, Factor] = {}
    sources = (("params.", default_params()), ("controller.", ControllerParams()), ("noise.", NoiseParams()))
    for prefix, obj in sources:
        for path, _, meta in rows(obj, prefix):
            if meta["lo"] is None or (path.startswith("params.segments[") and not path.startswith(SEGMENT)):
                continue  # segments 1 and 2 follow segment 3
            name = path.replace(SEGMENT, "params.segments[*].")
            out[name] = Factor(name, meta["lo"], meta["hi"], meta["source"], meta["why"], bool(meta["log"]))
    return tuple(out.values())


def factors() -> list[Factor]:
    """Every assumed parameter of the shipped twin with its range (module docstring)."""
    return list(_factors())


def perturbed(point: NDArray[np.float64], names: list[Factor], config: ModelConfig | None = None,
              controller: ControllerParams | None = None, noise: NoiseParams | None = None
              ) -> tuple[ModelConfig, ControllerParams, NoiseParams]:
    """The model variant, controller and sensors at ``point`` (one u in [0, 1] per factor of ``names``),
    starting from ``config`` / ``controller`` / ``noise`` (default: the shipped twin's)."""
    config = config if config is not None else ModelConfig()
    objs: dict[str, Any] = {"params": config.params, "controller": controller or ControllerParams(), "noise": noise or NoiseParams()}
    for f, u in zip(names, point):
        head, _, path = f.name.replace("params.segments[*].", SEGMENT).partition(".")
        objs[head] = replace_path(objs[head], path, f.value(float(u)))
    return replace(config, params=derived_params(objs["params"])), objs["controller"], objs["noise"]


def values(point: NDArray[np.float64], names: list[Factor]) -> dict[str, Any]:
    """{factor name: its value at ``point``}: what a randomised episode reports."""
    return {f.name: f.value(float(u)) for f, u in zip(names, point)}


def nominal(plant: TwinPlant, names: list[Factor]) -> dict[str, Any]:
    """{factor name: its value in ``plant``}: the unrandomised episode's report."""
    objs = {"params": plant.config.params, "controller": plant._controller_params, "noise": plant.noise}
    out = {}
    for f in names:
        head, _, path = f.name.replace("params.segments[*].", SEGMENT).partition(".")
        v: Any = objs[head]
        for part in path.split("."):
            name, _, index = part.partition("[")
            v = getattr(v, name)
            if index:
                v = v[int(index.rstrip("]"))]
        out[f.name] = tuple(float(x) for x in v) if isinstance(v, tuple) else float(v)
    return out


def draw(rng: np.random.Generator, base: TwinPlant) -> tuple[TwinPlant, dict[str, Any]]:
    """A twin with every factor drawn from its range (one ``rng.uniform`` call of len(factors()) values),
    built like ``base`` (sample period, geometry, threads; its config, controller and sensors the starting
    point); returns the twin and the drawn values. Compiles a new model: about a second (docs/USAGE.md)."""
    names = factors()
    point = rng.uniform(0.0, 1.0, len(names))
    config, controller, noise = perturbed(point, names, base.config, base._controller_params, base.noise)
    model = compiled_model.__wrapped__(config, base.geometry)  # past the cache: a draw is never built twice
    plant = TwinPlant(seed=0, sample_period=base.sample_period, noise=noise, config=config, geometry=base.geometry,
                      controller=controller, model=model, threads=base.threads)
    return plant, values(point, names)
