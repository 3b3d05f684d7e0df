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

A twin at a drawn point (:func:`draw`) needs a new model for 19 of the 31 factors (they shape the MJCF
and its home equilibrium); the other 12 (:func:`runtime`) live in Python and change on the same model.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bha.twin.geometry import BHAGeometry
from bha.twin.length_controller import ControllerParams
from bha.twin.param_meta import rows
from bha.twin.twin import NoiseParams, TwinPlant, compiled_model
from bha.twin.twin_params import ModelConfig, default_params, derived_params, replace_path

SEGMENT = "params.segments[2]."
SCOPES = ("all", "runtime")  # what a draw changes: every factor, or those that need no new model (runtime())
REDRAWS = 10  # draws of one reset at most (a draw without a static equilibrium is drawn again)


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


def runtime(f: Factor) -> bool:
    """Whether changing ``f`` needs no new model: the model builder (bha.twin.model_builder) reads none of
    the valves' and chambers' parameters (bha.twin.pneumatics, in Python), the length controller's or the
    sensors'; every other factor shapes the MJCF (section, walls, end stops, folds, creep, wrist) and so
    its home equilibrium."""
    return f.name.startswith(("params.pneumatics.", "controller.", "noise."))


def draw(rng: np.random.Generator, base: TwinPlant, scope: str = "all") -> tuple[TwinPlant, dict[str, Any]]:
    """A twin with factors drawn from their ranges (one ``rng.uniform`` call, one value per factor drawn),
    built like ``base`` (sample period, geometry, threads; its config, controller and sensors the starting
    point); returns the twin and every factor's value in it.

    scope: "all" (every factor; compiles a new model, docs/USAGE.md gives the cost) or "runtime" (the 12
    factors of :func:`runtime`: the twin runs on a copy of ``base``'s model, no compile).

    A draw whose model has no static home or relaxed equilibrium (the builder's Newton solves miss their
    tolerance: of BHAReach-v0's seeds 1000-1039, seed 1004's first draw, tests/test_gym_randomize.py) is
    drawn again from ``rng``, up to REDRAWS times: the draws stay a function of the generator's state, so
    seeded as ever.
    """
    if scope not in SCOPES:
        raise ValueError(f"scope: choose one of {', '.join(SCOPES)}, got {scope!r}")
    names = factors() if scope == "all" else [f for f in factors() if runtime(f)]
    for _ in range(REDRAWS):
        point = rng.uniform(0.0, 1.0, len(names))
        config, controller, noise = perturbed(point, names, base.config, base._controller_params, base.noise)
        try:
            model = variant_model(config, base.geometry) if scope == "all" else base.model
        except RuntimeError as exc:  # solve_home / solve_relaxed: no twin at this point of the ranges
            last = exc
            continue
        plant = TwinPlant(seed=0, sample_period=base.sample_period, noise=noise, config=config, geometry=base.geometry,
                          controller=controller, model=model, threads=base.threads)
        return plant, {**nominal(base, factors()), **values(point, names)}
    raise RuntimeError(f"randomize: {REDRAWS} draws in a row gave no twin with a static equilibrium (the last: {last})")


def variant_model(config: ModelConfig, geometry: BHAGeometry) -> Any:  # noqa: ANN401 - a mujoco.MjModel
    """The compiled model of a drawn variant: past compiled_model's cache (a draw is never built twice,
    and 64 cached variants would hold their memory), with BLAS on one thread. The home and relaxed
    equilibria's pseudo-inverses then sum in one order in any process (the same bits), and on a shared
    2-core machine two OpenBLAS threads made the compile 3.6x slower (1.28 s against 0.35 s a model)."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        return compiled_model.__wrapped__(config, geometry)
