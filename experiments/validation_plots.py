"""The figures of the plant validations (`bha validate`, `bha reproduce sec2`): Table I, settling,
repeatability D, Fig. 3, rest, hysteresis and twin vs CC model, each with the paper's value as a
labelled reference. No learner is involved; the title names the plant and the output folder."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bha.experiments import plots as P

NO_LEARNER = "no learner"


def _title(what: str, plant: str, out: Path) -> str:
    return P.run_title(what, plant, NO_LEARNER, P.run_name(out))


def table1(lengths: NDArray[np.float64], rows: list[str], paper: NDArray[np.float64], paper_rows: list[int], out: Path) -> str | None:
    """Table I: the steady lengths (3 segments, 8 combinations, 3 bellows) [m], segment 3 beside the paper's."""
    fig, axes = P.figure(3, title=_title("Table I: steady bellow lengths after 20 s", "twin", out), panel=(4.4, 3.8), sharey=True)
    for s, ax in enumerate(axes[0]):
        for i in range(3):
            P.curve(ax, range(8), lengths[s][:, i] * 100, label=f"bellow {i + 1}", color=P.colour(i), max_step=1)
            if s == 2:
                ax.plot(paper_rows, paper[:, i] * 100, "x", ms=8, mew=1.6, color=P.colour(i),
                        label=f"paper (Table I), bellow {i + 1}")
        ax.set_xticks(range(8), rows, rotation=45)
        ax.set_title(f"segment {s + 1}", fontsize=9)
        P.finish(ax, "chambers at p_max (1) or 0 bar (0)", "length [cm]", ticks="y")
    return P.save(fig, out, "twin_table1.png")


def settling(t: NDArray[np.float64], deviations_mm: list[NDArray[np.float64]], times: list[float], out: Path) -> str | None:
    """Distance of the palm from where it ends [mm] after each step, log scale, with the 1 mm criterion and the paper's 20 s."""
    fig, ax = P.figure(1, title=_title("Settling after a new length target", "twin", out), panel=(7.5, 4.2))
    ax = ax[0, 0]
    for k, d in enumerate(deviations_mm):
        ax.plot(t, d, color=P.colour(k), lw=1.2, label=f"step {k + 1}: within 1 mm after {times[k]:.1f} s")
    P.reference(ax, 1.0, "criterion: 1 mm", linestyle="--")
    P.reference(ax, 20.0, "paper: up to ~20 s (Sec. II-A)", vertical=True)
    ax.set_xlabel("time after the new target [s]")
    P.plain_ticks(ax, "x")
    P.error_axis(ax, "|palm \u2212 final position| [mm]")
    P.legend(ax)
    return P.save(fig, out, "twin_settling.png")


def repeatability(xs: NDArray[np.float64], D: float, paper_D: float, out: Path) -> str | None:
    """The palm's deviation from each posture's mean over the R repetitions (x1, x2) [mm], with circles of radius D."""
    dev = (xs - xs.mean(axis=0)) * 1e3  # (R, P, 3)
    fig, ax = P.figure(1, title=_title("Repeatability D", "twin", out), panel=(5.4, 5.0))
    ax = ax[0, 0]
    ax.plot(dev[..., 0].ravel(), dev[..., 1].ravel(), ".", ms=5, alpha=0.6, color=P.BLUE,
            label=f"x \u2212 mean of its posture ({xs.shape[1]} postures x {xs.shape[0]} repetitions)")
    phi = np.linspace(0, 2 * np.pi, 200)
    ax.plot(D * 1e3 * np.cos(phi), D * 1e3 * np.sin(phi), "-", color=P.BLUE, label=f"twin: D = {D * 1e3:.2f} mm")
    ax.plot(paper_D * 1e3 * np.cos(phi), paper_D * 1e3 * np.sin(phi), ":", color=P.BLACK, label=f"paper: D = {paper_D * 1e3:.1f} mm (Sec. II-B)")
    ax.set_aspect("equal", adjustable="datalim")
    P.finish(ax, "x1 deviation [mm]", "x2 deviation [mm]", loc="upper right")
    return P.save(fig, out, "twin_repeatability.png")


def fig3(x: NDArray[np.float64], paper_std_cm: list[float], plant: str, out: Path, name: str, shown: int = 200) -> str | None:
    """Fig. 3: the effector for lengths ~ N(0.225 m, 5 mm), side view (x1, x3) [cm], its ±1 std beside the paper's."""
    fig, ax = P.figure(1, title=_title("Fig. 3: effector spread for lengths ~ N(0.225 m, 5 mm)", plant, out), panel=(6.0, 4.8))
    ax = ax[0, 0]
    c, sd = x.mean(axis=0) * 100, x.std(axis=0) * 100
    ax.plot(x[:shown, 0] * 100, x[:shown, 2] * 100, ".", ms=5, alpha=0.6, color=P.PLANT_COLOURS.get(plant, P.BLUE),
            label=f"effector x ({min(shown, len(x))} of {len(x)} postures)")
    ax.errorbar([c[0]], [c[2]], xerr=[sd[0]], yerr=[sd[2]], color=P.PLANT_COLOURS.get(plant, P.BLUE), capsize=4, lw=2,
                label=f"{P.PLANT_NAMES.get(plant, plant)}: \u00b1 1 std ({sd[0]:.1f}, {sd[2]:.1f} cm)")
    ax.errorbar([c[0]], [c[2]], xerr=[paper_std_cm[0]], yerr=[paper_std_cm[2]], color=P.BLACK, capsize=6, lw=1, ls=":",
                label=f"paper: \u00b1 1 std ({paper_std_cm[0]:g}, {paper_std_cm[2]:g} cm)")
    ax.set_aspect("equal", adjustable="datalim")
    P.finish(ax, "x1 [cm]", "x3 [cm]", loc="lower left")
    return P.save(fig, out, name)


def rest(t: NDArray[np.float64], traces: list[NDArray[np.float64]], p2p: list[float], out: Path, noise: bool = False) -> str | None:
    """The palm's distance from its last position [mm], one line per posture: at constant pressures, or
    (``noise``) held by the closed loop with sensor noise."""
    what = "Held by the length controller, with sensor noise" if noise else "At rest under constant pressures"
    fig, ax = P.figure(1, title=_title(what, "twin", out), panel=(7.0, 3.8))
    ax = ax[0, 0]
    for k, xs in enumerate(traces):
        ax.plot(t, np.linalg.norm(xs - xs[-1], axis=1) * 1e3, color=P.colour(k), label=f"posture {k + 1}: peak-to-peak {p2p[k]:.2g} mm")
    P.finish(ax, "time since the closed loop took over [s]" if noise else "time after the pressure change [s]", "|palm \u2212 last position| [mm]")
    return P.save(fig, out, f"twin_rest{'_noise' if noise else ''}.png")


def hysteresis(loops: dict[str, dict[str, Any]], out: Path) -> str | None:
    """Length against commanded pressure of segment 3's bellow 1, one loop per sweep period."""
    fig, ax = P.figure(1, title=_title("Hysteresis of a bellow, open loop", "twin", out), panel=(6.0, 4.5))
    ax = ax[0, 0]
    for k, (T, loop) in enumerate(loops.items()):
        tr = loop["trace"]
        ax.plot(tr[:, 0], tr[:, 2] * 100, color=P.colour(k), label=f"{T} s period: loop width {loop['width_mm']:.1f} mm")
    P.finish(ax, "commanded pressure, segment 3 bellow 1 [bar]", "measured length [cm]")
    return P.save(fig, out, "twin_hysteresis.png")


def dyn_vs_kin(bending_deg: NDArray[np.float64], reach_cm: NDArray[np.float64], errors_mm: dict[str, NDArray[np.float64]],
               paper_mm: float, out: Path) -> str | None:
    """|x_twin - f_cc(q)| [mm] against total bending and reach, per variant, with the paper's robot-vs-CC ~10 mm."""
    mean = float(np.mean(next(iter(errors_mm.values()))))
    fig, axes = P.figure(2, title=_title(f"Twin vs CC model at the same lengths: mean {mean:.1f} mm", "twin", out), panel=(5.4, 4.0), sharey=True)
    for ax, xv, xl in zip(axes[0], (bending_deg, reach_cm), ("total bending (sum of the segments' CC angles) [deg]", "reach |x| [cm]")):
        for k, (lab, e) in enumerate(errors_mm.items()):
            ax.plot(xv, e, "o", ms=3.5, alpha=0.7, color=P.colour(k), label=lab)
        P.reference(ax, paper_mm, f"paper: robot vs CC model ca. {paper_mm:g} mm (Sec. V-A)")
        P.finish(ax, xl, "|x_twin \u2212 f_cc(q)| [mm]")
    return P.save(fig, out, "twin_dyn_vs_kin.png")
