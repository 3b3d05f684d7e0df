"""The figures of goal babbling (Sec. IV-A), for `bha babble` and `bha reproduce sec4|main`: Fig. 5 (a-c)
error curves, Fig. 6 babbling samples, Fig. 7 / 9 error histograms. Each takes plain arrays per plant,
so both commands draw the same figure from what they saved."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bha.experiments import plots as P

PAPER_FINAL_MEAN_CM = 1.93  # Table III, mean of the 3 trials after T = 90 000 (1.86, 1.84, 2.09 cm)
PAPER_FINAL_MEDIAN_CM = 1.55  # Table III (1.55, 1.49, 1.62 cm)
PAPER_ANGULAR_CM = 1.3  # Sec. IV-A: the angular part "further stabilizes around 1.3 cm"
PAPER_FEEDBACK_MEAN_CM = 0.78  # Table III with feedback (0.74, 0.88, 0.71 cm)
PAPER_T = 90_000


@dataclass(frozen=True)
class Curves:
    """One plant's evaluations over its trials: ``samples`` (S,), the rest (trials, S) [m]; ``seeds`` (trials,)."""

    samples: NDArray[np.int64]
    mean: NDArray[np.float64]
    median: NDArray[np.float64]
    angular: NDArray[np.float64]
    radial: NDArray[np.float64]
    seeds: tuple[int, ...]

    @classmethod
    def from_results(cls, results: list[Any]) -> "Curves":  # TrialResult list (bha.experiments.babble_results)
        return cls(np.array(results[0].samples), *(np.array([getattr(r, k) for r in results], dtype=float)
                                                   for k in ("mean", "median", "angular", "radial")), tuple(r.seed for r in results))


def _over_trials(ax: Any, s: NDArray, v: NDArray, *, label: str, color: str, linestyle: str, band: bool, marker: str = "o") -> None:
    """One trial: its curve; several: their mean (labelled 'mean of N seeds') with a ± 1 std band."""
    if len(v) == 1:
        P.curve(ax, s, v[0] * 100, label=label, color=color, linestyle=linestyle, marker=marker)
        return
    P.curve(ax, s, v.mean(axis=0) * 100, label=f"{label} (mean of {len(v)} seeds)", color=color, linestyle=linestyle, marker=marker)
    if band:
        P.band(ax, s, v.mean(axis=0) * 100, v.std(axis=0) * 100, n=len(v), color=color)


def plot_curves(curves: dict[str, Curves], title: str, out: Path, name: str) -> str | None:
    """Fig. 5 (a) mean and median E^X, (b) its angular part on the central layer, (c) its radial part,
    against samples, one colour per plant, shared axes; the paper's values as labelled lines."""
    fig, ax = P.figure(3, title=title, panel=(4.6, 3.8), sharex=True, sharey=True)
    ax = ax[0]
    for k, (plant, c) in enumerate(curves.items()):
        col = P.PLANT_COLOURS.get(plant, P.colour(k))
        who = P.PLANT_NAMES.get(plant, plant) + ": " if len(curves) > 1 else ""
        _over_trials(ax[0], c.samples, c.mean, label=f"{who}mean", color=col, linestyle="-", band=True)
        _over_trials(ax[0], c.samples, c.median, label=f"{who}median", color=col, linestyle="--", band=False, marker="s")
        _over_trials(ax[1], c.samples, c.angular, label=f"{who}angular part", color=col, linestyle="-", band=True)
        _over_trials(ax[2], c.samples, c.radial, label=f"{who}radial part", color=col, linestyle="-", band=True)
    P.reference(ax[0], PAPER_FINAL_MEAN_CM, f"paper: mean {PAPER_FINAL_MEAN_CM} cm at T = 90 000")
    P.reference(ax[0], PAPER_FINAL_MEDIAN_CM, f"paper: median {PAPER_FINAL_MEDIAN_CM} cm at T = 90 000", linestyle="-.")
    P.reference(ax[1], PAPER_ANGULAR_CM, f"paper: ~{PAPER_ANGULAR_CM} cm")
    for a, panel in zip(ax, ("(a) Cartesian error on X*", "(b) angular part, central layer", "(c) radial part")):
        a.set_title(panel, fontsize=9)
        P.samples_axis(a)
        P.error_axis(a, "error [cm]")
        P.legend(a)
    return P.save(fig, out, name)


def _nearest(samples: NDArray, t: int) -> int:
    """Index of the evaluation nearest ``t`` strictly between the first and the last (or the last)."""
    inner = np.arange(1, len(samples) - 1)
    return int(inner[np.argmin(np.abs(samples[inner] - t))]) if inner.size else len(samples) - 1


def histogram_panels(samples: NDArray, errors: NDArray, feedback: NDArray | None = None) -> list[tuple[str, NDArray]]:
    """Fig. 7: (t = 0, the evaluation nearest 9000, the last) and Fig. 9 (the last + feedback) panels of
    per-target errors ``errors`` (trials, S, K) [m], pooled over the trials."""
    idx = sorted({0, _nearest(samples, 9000), len(samples) - 1})
    panels = [(f"t = {P.plain(samples[i])}", errors[:, i]) for i in idx]
    if feedback is not None and feedback.size:
        panels.append((f"t = {P.plain(samples[-1])}, with feedback", feedback))
    return panels


def plot_histograms(panels: dict[str, list[tuple[str, NDArray]]], trials: int, title: str, out: Path, name: str,
                    grids: dict[str, tuple[NDArray, NDArray]] | None = None) -> str | None:
    """A row of error histograms per plant on shared bins (pooled over ``trials``), the paper's final mean
    beside the last panel; ``grids``: {plant: (targets, reached)} adds the 3-D grid (Fig. 7 right)."""
    ncols = max(len(p) for p in panels.values()) + (1 if grids else 0)
    fig, axes = P.figure(ncols, len(panels), title=title, panel=(3.7, 3.3), sharex=True)
    pooled = "targets" if trials == 1 else f"targets, {trials} seeds pooled"
    for row, (plant, ps) in enumerate(panels.items()):
        who = P.PLANT_NAMES.get(plant, plant)
        last = len(ps) - 1
        ref = PAPER_FEEDBACK_MEAN_CM if "feedback" in ps[-1][0] else PAPER_FINAL_MEAN_CM
        P.histograms(axes[row][: len(ps)], [(f"{who}, {t}", e) for t, e in ps], color=P.PLANT_COLOURS.get(plant, P.BLUE),
                     count_label=pooled, reference_cm={last: (ref, f"paper: mean {ref} cm at T = 90 000")})
        for a in axes[row][len(ps):]:
            a.remove()
        if grids and plant in grids:
            a3 = fig.add_subplot(len(panels), ncols, row * ncols + ncols, projection="3d")
            draw_grid_3d(a3, *grids[plant], title=f"{who}: targets and reached" + (", first trial" if trials > 1 else ""))
    return P.save(fig, out, name)


def plot_samples(history: dict[str, NDArray], targets: NDArray, title: str, out: Path, name: str, every: int = 10) -> str | None:
    """Fig. 6: every ``every``-th effector position x_t of babbling, with the targets X*, side (x1, x3) and
    top (x1, x2) view, a row per plant [cm]."""
    rows = {p: h for p, h in history.items() if len(h)}
    if not rows:
        return None
    fig, axes = P.figure(2, len(rows), title=title, panel=(5.2, 4.6))
    for row, (plant, h) in enumerate(rows.items()):
        for a, (i, j, view) in zip(axes[row], ((0, 2, "side view"), (0, 1, "top view"))):
            a.plot(h[:, i] * 100, h[:, j] * 100, "o", ms=4 if len(h) < 2000 else 2, mew=0, alpha=0.5,
                   color=P.PLANT_COLOURS.get(plant, P.BLUE), label=f"x_t, every {every}th sample ({len(h)} shown)")
            a.plot(targets[:, i] * 100, targets[:, j] * 100, "o", ms=5, mfc="none", mew=1.3, color=P.TARGET_COLOUR, label=f"targets X* ({len(targets)})")
            a.set_aspect("equal", adjustable="datalim")
            a.set_title(f"{P.PLANT_NAMES.get(plant, plant)}, {view}", fontsize=9)
            P.finish(a, f"x{i + 1} [cm]", f"x{j + 1} [cm]", markerscale=2, loc="lower right")
    return P.save(fig, out, name)


def _grid_lines(ax: Any, X: NDArray[np.float64], color: str, label: str) -> None:
    """The 120-target grid (layer-major: (layer*4 + ring)*10 + azimuth) as rings and radial lines [cm]."""
    ax.scatter(X[:, 0] * 100, X[:, 1] * 100, X[:, 2] * 100, s=10, color=color, label=label, depthshade=False)
    if len(X) != 120:
        return
    G = X.reshape(3, 4, 10, 3) * 100
    for layer in range(3):
        for ring in range(4):
            pts = np.concatenate([G[layer, ring], G[layer, ring, :1]])
            ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], color=color, lw=0.5)
        for az in range(10):
            ax.plot(G[layer, :, az, 0], G[layer, :, az, 1], G[layer, :, az, 2], color=color, lw=0.5)


def draw_grid_3d(ax: Any, targets: NDArray[np.float64], reached: NDArray[np.float64], title: str) -> None:
    """Fig. 7 (right) on a 3-D axes: the target grid and the reached points [cm], labelled."""
    _grid_lines(ax, np.asarray(targets), P.TARGET_COLOUR, f"targets x* ({len(targets)})")
    if len(reached):
        _grid_lines(ax, np.asarray(reached), P.REACHED_COLOUR, f"reached x (mean error {np.linalg.norm(reached - targets[: len(reached)], axis=1).mean() * 100:.2f} cm)")
    import matplotlib.ticker as mt

    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(mt.MaxNLocator(4))
        axis.set_major_formatter(mt.FuncFormatter(P.plain))
    ax.set_xlabel("x1 [cm]")
    ax.set_ylabel("x2 [cm]")
    ax.set_zlabel("x3 [cm]")
    ax.set_title(title, fontsize=9)
    ax.view_init(elev=25, azim=-60)
    ax.legend(fontsize=7, loc="upper left")


def plot_grid_3d(targets: NDArray[np.float64], reached: NDArray[np.float64], title: str, out: Path, name: str) -> str | None:
    """Fig. 7 (right) as a figure of its own."""
    fig, _ = P.figure(1, title=title, panel=(5.5, 5.0))
    fig.axes[0].remove()
    draw_grid_3d(fig.add_subplot(projection="3d"), targets, reached, "targets and reached positions")
    return P.save(fig, out, name)


def plot_run(results: list[Any], config: Any, targets: NDArray[np.float64], out: Path) -> list[str]:
    """The figures of a `bha babble` run folder (``config``: its TrialConfig): curves.png, histograms.png, samples.png."""
    from dataclasses import asdict

    from bha.experiments.babble_report import learner_name

    def title(what: str) -> str:
        return P.run_title(what, config.plant, learner_name(asdict(config.babbling)), P.run_name(out))

    c = Curves.from_results(results)
    errors = np.array([np.array(r.errors) for r in results])
    fb = [np.asarray(r.feedback["errors_m"]) for r in results if r.feedback and "errors_m" in r.feedback]
    panels = histogram_panels(c.samples, errors, np.concatenate(fb) if fb else None)
    paths = [plot_curves({config.plant: c}, title("Fig. 5: error on the targets X* during learning"), out, "curves.png"),
             plot_histograms({config.plant: panels}, len(results), title("Fig. 7 / 9: errors on X*"), out, "histograms.png"),
             plot_samples({config.plant: results[0].history_x if results[0].history_x is not None else np.zeros((0, 3))}, targets,
                          title(f"Fig. 6: babbling samples, seed {results[0].seed}"), out, "samples.png", config.record_every)]
    return [p for p in paths if p]
