"""Global sensitivity of the twin's answers to its assumed parameters (`bha validate uncertainty`).

The factors are the twin's uncertain parameters (bha.twin.uncertain: every parameter tagged [assume],
over its declared range; the same table the environment's domain randomisation draws from). Calibrated
values stay at the calibration: the band says how much the assumptions move the answers of the twin as
shipped, not of a re-fitted one.

Method: Morris elementary effects (SALib: ``SALib.sample.morris``, ``SALib.analyze.morris``), r
trajectories of D + 1 points on a 4-level grid; every point runs the outputs of
bha.experiments.uncertainty_outputs with common random numbers, in parallel processes. Per output:

  nominal   the shipped twin's value (the same reduced protocol)
  p05, p95  the 5th and 95th percentiles over the Morris sample (whose grid weighs the range ends: a
            slightly conservative band)
  indices   per factor: ``mu_star`` and ``sigma`` (SALib); ``first`` = mu^2 / (12 V) and
            ``total`` = (mu^2 + sigma^2) / (12 V), V the output's variance over the sample corrected from
            the p-level grid to the uniform range (x (p - 1) / (p + 1)). For a model linear in the
            factors (uniform on their ranges) these are the first-order and total Sobol indices; in
            general ``total`` is the derivative-based estimate of the total effect (Sobol & Kucherenko
            2009: the mean squared elementary effect) and exceeds ``first`` by the factor's
            interactions and curvature.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

from bha.twin.uncertain import Factor, factors, perturbed
from bha.experiments.engine.parallel import run_parallel
from bha.experiments.uncertainty_outputs import OUTPUTS, OutputSizes, Variant, outputs

def variant(point: NDArray[np.float64], names: list[Factor]) -> Variant:
    """The twin at ``point`` (one u in [0, 1] per factor)."""
    return Variant(*perturbed(point, names))


@dataclass(frozen=True)
class UncertaintyConfig:
    """The sensitivity run: Morris trajectories over :func:`factors` (or the first ``max_factors``)."""

    trajectories: int = 4  # Morris r
    levels: int = 4  # Morris grid levels p
    seed: int = 0  # the Morris sample's and the outputs' common random numbers
    workers: int = 2
    sizes: OutputSizes = OutputSizes()
    max_factors: int = 0  # 0 = all

    def __post_init__(self) -> None:
        if not 1 <= self.trajectories <= 1000 or self.levels < 2 or self.levels % 2:
            raise ValueError(f"trajectories: need 1..1000 and an even number of levels >= 2, got {self.trajectories}, {self.levels}")
        if not 1 <= self.workers <= 256:
            raise ValueError(f"workers: need 1..256, got {self.workers}")

    @classmethod
    def paper(cls, **overrides: Any) -> "UncertaintyConfig":
        """Every factor, 4 trajectories (128 variants), the reduced protocols of OutputSizes. Measured: r = 2
        (64 variants) took 24 min on the loaded 2-core machine (models/README.md), so r = 4 takes about 45."""
        return cls(**overrides)

    @classmethod
    def quick(cls, **overrides: Any) -> "UncertaintyConfig":
        """Two factors, two trajectories, tiny protocols: the contract's shape, for tests."""
        return cls(**{**dict(trajectories=2, sizes=OutputSizes.quick(), max_factors=2), **overrides})


def _evaluate(point: NDArray[np.float64], names: list[Factor], sizes: OutputSizes, seed: int) -> dict[str, float]:
    return outputs(variant(point, names), sizes, seed)


def analyse(problem: dict[str, Any], X: NDArray[np.float64], Y: NDArray[np.float64], levels: int) -> dict[str, dict[str, float]]:
    """Per factor: SALib's mu_star and sigma and the first/total estimates of the module docstring."""
    from SALib.analyze import morris

    res = morris.analyze(problem, X, Y, num_levels=levels, print_to_console=False)
    var = float(np.var(Y)) * (levels - 1) / (levels + 1)  # grid -> uniform (module docstring)
    scale = 12.0 * var if var > 0 else np.inf
    return {name: {"first": float(res["mu"][i] ** 2 / scale), "total": float((res["mu"][i] ** 2 + res["sigma"][i] ** 2) / scale),
                   "mu_star": float(res["mu_star"][i]), "sigma": float(res["sigma"][i])}
            for i, name in enumerate(problem["names"])}


def uncertainty(config: UncertaintyConfig = UncertaintyConfig(), progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Run the Morris design and return ``{"parameters": [...], "outputs": {NAME: {...}}}`` (module docstring)."""
    from SALib.sample import morris as morris_sample

    t0 = time.perf_counter()
    names = factors()
    if config.max_factors:
        names = names[: config.max_factors]
    problem = {"num_vars": len(names), "names": [f.name for f in names], "bounds": [[0.0, 1.0]] * len(names)}
    X = morris_sample.sample(problem, config.trajectories, num_levels=config.levels, seed=config.seed)
    if progress is not None:
        progress(f"uncertainty: {len(names)} factors, {len(X)} variants + nominal on {config.workers} workers")
    tasks = [(x, names, config.sizes, config.seed) for x in X]
    results = run_parallel(_evaluate, tasks + [(np.zeros(0), [], config.sizes, config.seed)], config.workers)
    nominal = results.pop()
    out: dict[str, Any] = {}
    for name in OUTPUTS:
        Y = np.array([r[name] for r in results])
        out[name] = {"nominal": nominal[name], "p05": float(np.percentile(Y, 5)), "p95": float(np.percentile(Y, 95)),
                     "indices": analyse(problem, X, Y, config.levels)}
    return {
        "parameters": [{"name": f.name, "low": f.low, "high": f.high, "source": f.source, "why": f.why, "log": f.log} for f in names],
        "outputs": out,
        "method": {"sampler": "SALib.sample.morris", "analysis": "SALib.analyze.morris", "trajectories": config.trajectories,
                   "levels": config.levels, "variants": int(len(X)), "seed": config.seed, "sizes": dataclasses.asdict(config.sizes)},
        "wall_s": round(time.perf_counter() - t0, 1),
    }


def plot_indices(result: dict[str, Any], out: Any, top: int = 8) -> str | None:
    """Morris indices of the ``top`` factors of each output (one panel per output, the nominal value and
    its 5-95 % band in the panel's title)."""
    from bha.experiments import plots as P

    names = list(result["outputs"])
    cols = 4
    rows = (len(names) + cols - 1) // cols
    fig, axes = P.figure(cols, rows, title=P.run_title(f"Sensitivity of the validation numbers: Morris screening over {len(result['parameters'])} "
                                                       "parameters", "twin", "no learner", P.run_name(out)), panel=(4.0, 3.2))
    for ax, name in zip(np.ravel(axes), names):
        o = result["outputs"][name]
        best = sorted(o["indices"].items(), key=lambda kv: -kv[1]["total"])[:top]
        labels = [k.split(".", 1)[1].replace("segments[*].", "") for k, _ in best][::-1]
        ax.barh(range(len(best)), [v["total"] for _, v in best][::-1], color=P.ORANGE, label="total: (\u03bc\u00b2 + \u03c3\u00b2) / 12V")
        ax.barh(range(len(best)), [v["first"] for _, v in best][::-1], color=P.BLUE, label="first: \u03bc\u00b2 / 12V")
        ax.set_yticks(range(len(best)), labels, fontsize=6)
        ax.set_title(f"{name}: {o['nominal']:.3g} [{o['p05']:.3g}, {o['p95']:.3g}]", fontsize=8)
        if not any(v["total"] > 0 for _, v in best):  # a constant output: an empty panel would look like a failed plot
            ax.text(0.5, 0.5, "no variation over the sample", transform=ax.transAxes, ha="center", fontsize=8, color=P.GREY)
            ax.set_xlim(0, 1)
        ax.set_xlim(left=0)
        # estimates from Morris' mu and sigma (module docstring): few trajectories can put them above 1
        P.finish(ax, "index from Morris \u03bc, \u03c3", "parameter", ticks="x", loc="lower right")
    for ax in np.ravel(axes)[len(names):]:
        ax.remove()
    return P.save(fig, out, "twin_uncertainty.png")
