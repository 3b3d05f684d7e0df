"""The figures of a babble run: Fig. 5 curves, Fig. 7/9 histograms, Fig. 6 samples."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from bha.experiments.babble_results import TrialResult
from bha.experiments.engine.results import savefig_atomic


def plot_curves(results: list[TrialResult], path: Path) -> None:
    """Fig. 5 (a-c) style curves: mean/median, angular, radial vs samples, one line per trial."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(13, 3.8))
    for r in results:
        s = np.array(r.samples)
        ax[0].plot(s, np.array(r.mean) * 100, "-o", ms=3, label=f"mean, seed {r.seed}")
        ax[0].plot(s, np.array(r.median) * 100, "--", label=f"median, seed {r.seed}")
        ax[1].plot(s, np.array(r.angular) * 100, "-o", ms=3, label=f"seed {r.seed}")
        ax[2].plot(s, np.array(r.radial) * 100, "-o", ms=3, label=f"seed {r.seed}")
    for a, title in zip(ax, ("(a) Cartesian error $E^X$", "(b) angular (central layer)", "(c) radial")):
        a.set_yscale("log")
        a.set_xlabel("samples t")
        a.set_ylabel("error [cm]")
        a.set_title(title)
        a.grid(True, which="both", alpha=0.3)
    ax[0].legend(fontsize=7)
    fig.tight_layout()
    savefig_atomic(fig, path, dpi=110)
    plt.close(fig)


def plot_histograms(results: list[TrialResult], path: Path) -> None:
    """Fig. 7 / Fig. 9 style histograms of the per-target errors of the first trial."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    r = results[0]
    panels = [(f"t = {r.samples[0]}", r.errors[0])]
    if len(r.samples) > 2:
        panels.append((f"t = {r.samples[1]}", r.errors[1]))
    panels.append((f"t = {r.samples[-1]}", r.errors[-1]))
    if r.feedback is not None:
        panels.append((f"t = {r.samples[-1]} + feedback (alpha {r.feedback['alpha']:g})", np.array(r.feedback["errors_m"])))
    fig, ax = plt.subplots(1, len(panels), figsize=(3.6 * len(panels), 3.2))
    for a, (title, e) in zip(np.atleast_1d(ax), panels):
        a.hist(np.asarray(e) * 100, bins=30, color="tab:blue")
        a.set_title(title, fontsize=9)
        a.set_xlabel("error [cm]")
    np.atleast_1d(ax)[0].set_ylabel(f"targets (seed {r.seed})")
    fig.tight_layout()
    savefig_atomic(fig, path, dpi=110)
    plt.close(fig)


def plot_samples(result: TrialResult, targets: NDArray[np.float64], path: Path) -> None:
    """Fig. 6 style: every ``record_every``-th babbling sample x_t with the targets, side and top view."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if result.history_x is None or len(result.history_x) == 0:
        return
    h = result.history_x
    fig, ax = plt.subplots(1, 2, figsize=(10, 4.6))
    for a, (i, j, name) in zip(ax, ((0, 2, "side view (x1, x3)"), (0, 1, "top view (x1, x2)"))):
        a.plot(h[:, i] * 100, h[:, j] * 100, ".", ms=1, alpha=0.3, color="tab:blue", label="samples x_t")
        a.plot(targets[:, i] * 100, targets[:, j] * 100, "o", ms=3, color="tab:red", label="targets X*")
        a.set_aspect("equal")
        a.set_xlabel(f"x{i + 1} [cm]")
        a.set_ylabel(f"x{j + 1} [cm]")
        a.set_title(f"{name}, seed {result.seed}")
    ax[0].legend(fontsize=7, markerscale=4)
    fig.tight_layout()
    savefig_atomic(fig, path, dpi=110)
    plt.close(fig)
