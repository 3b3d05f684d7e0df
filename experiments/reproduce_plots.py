"""The figures of `bha reproduce sec4|main`: Fig. 5 a-c, Fig. 6, Fig. 7, Fig. 9 from the saved arrays
(drawn by bha.experiments.babble_plots, as `bha babble` draws them)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bha.experiments import plots as P
from bha.experiments.babble_plots import Curves, histogram_panels, plot_curves, plot_histograms, plot_samples
from bha.experiments.engine.results import RunFolder


def plot_sec4(config, run: RunFolder) -> list[Path]:  # noqa: ANN001 - config: bha.experiments.reproduce.ReproduceConfig
    """Fig. 5 a-c, Fig. 6, Fig. 7, Fig. 9 from the saved arrays ``<plant>_arrays.npz``."""
    plants = [p for p in config.plants if run.file(f"{p}_arrays.npz").is_file()]
    data = {p: dict(np.load(run.file(f"{p}_arrays.npz"), allow_pickle=False)) for p in plants}
    where = plants[0] if len(plants) == 1 else " and ".join(P.PLANT_NAMES[p] for p in plants)

    def title(what: str) -> str:
        return P.run_title(what, where, "paper's learner (LLM, Table II)", P.run_name(run.path))

    curves = {p: Curves(d["samples"], d["mean"], d["median"], d["angular"], d["radial"], tuple(range(len(d["mean"])))) for p, d in data.items()}
    trials = len(next(iter(data.values()))["mean"])
    out = []
    out.append(plot_curves(curves, title("Fig. 5: error on the targets X* during learning"), run.path, "fig5_curves.png"))
    out.append(plot_samples({p: d["history_x"] for p, d in data.items()}, next(iter(data.values()))["targets"],
                            title("Fig. 6: babbling samples, first trial"), run.path, "fig6_samples.png"))
    ff = {p: histogram_panels(d["samples"], d["errors"]) for p, d in data.items()}
    out.append(plot_histograms(ff, trials, title("Fig. 7: errors on X* during learning"), run.path, "fig7_histograms.png",
                               grids={p: (d["targets"], d["reached_ff"]) for p, d in data.items() if len(d["reached_ff"])}))
    fb = {p: [(f"t = {P.plain(d['samples'][-1])}, with feedback", d["fb_errors"])] for p, d in data.items() if d["fb_errors"].size}
    if fb:
        out.append(plot_histograms(fb, trials, title("Fig. 9: errors on X* with Cartesian feedback"), run.path, "fig9_feedback.png",
                                   grids={p: (d["targets"], d["reached_fb"]) for p, d in data.items() if len(d["reached_fb"])}))
    return [Path(p) for p in out if p]
