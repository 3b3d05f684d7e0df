"""Table I "after", predicted (`bha validate table1-after --plant twin`): the twin, fitted to Table I
"before" only, is used the way the robot was, and its Table I is measured again.

The protocol ([paper] II-C, IV-A):

1. The twin vented long (its ``relaxed`` keyframe: every viscoelastic branch unloaded), then 30 s at 0 bar:
   Table I "before" of segment 3 (the five published rows, open loop, 20 s each from this state).
2. From that state, the length controller takes the trunk to home (20 s) and the paper's goal babbling
   runs for ``samples`` (90 000 = 5 h at 5 Hz, Table II learner, sensor noise on).
3. 30 s at 0 bar, and Table I again from there: the prediction of "after". The paper does not say how
   long the robot rested before it; "after" following 10 min and 1 h at 0 bar is reported beside it.

Nothing is fitted to "after": what moves the entries is the walls' long memory (the Prony series of
bha.twin.viscoelastic, whose exponent comes from the paper's settling statement, II-A, not from this
table) and the folds' hysteresis. The same run with creep off (``control``) gives the creep's share, and
with bulk polyamide 12's creep exponent (``bulk_exponent``, ISO 899-1 curves) the strict test of
"parameters from polyamide creep data".
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

from bha.learning.goal_babbling import BabblingConfig, GoalBabbler
from bha.learning.plant import Observation
from bha.learning.workspace import psi, target_grid

VENT_S = 30.0  # [s] at 0 bar before each table, as the relaxed state of the Table I protocol (bha.twin.twin_ranges)
# [s] longer rests before "after" (the paper does not say how long the robot rested): the prediction's
# sensitivity to that unknown
LONGER_VENTS_S = (600.0, 3600.0)
HOME_S = 20.0  # [s] closed loop to home before the babbling


@dataclass(frozen=True)
class Table1AfterConfig:
    """The prediction's run: ``samples`` of goal babbling between the two tables."""

    samples: int = 90_000  # T, [paper] IV-A: 5 h at 5 Hz
    seed: int = 0  # plant noise and learner
    control: bool = True  # also run with creep off (the creep's share)
    bulk_exponent: float = 0.04  # also run with bulk polyamide 12's creep (ISO 899-1; 0 = not)

    def __post_init__(self) -> None:
        if int(self.samples) != self.samples or not 1 <= self.samples <= 10**7:
            raise ValueError(f"samples: need an integer in 1..10^7, got {self.samples!r}")

    @classmethod
    def paper(cls, **overrides: Any) -> "Table1AfterConfig":
        """The paper's 90 000 samples, with the creep-off control."""
        return cls(**overrides)

    @classmethod
    def quick(cls, **overrides: Any) -> "Table1AfterConfig":
        """1500 samples (5 min of use), no control, no bulk variant: for tests."""
        return cls(**{**dict(samples=1500, control=False, bulk_exponent=0.0), **overrides})


class _StartsFrom:
    """A plant whose ``reset`` restores ``state`` and brings the trunk to home in closed loop, so the
    babbling starts from that history rather than from the home keyframe."""

    def __init__(self, plant: Any, state: Any) -> None:
        self._plant, self._state = plant, state

    def reset(self) -> Observation:
        self._plant.set_state(self._state)
        return self._plant.settle(self._plant.q_home, HOME_S)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._plant, name)


def _vented(plant: Any, seconds: float = VENT_S) -> Any:
    plant.hold_pressure(np.zeros(9), seconds)
    return plant.get_state()


def run_tables(samples: int, seed: int, config: Any = None, progress: Callable[[str], None] | None = None,
               vents: tuple[float, ...] = ()) -> tuple[NDArray[np.float64], NDArray[np.float64], dict[float, NDArray[np.float64]]]:
    """Segment 3's paper rows (5, 3) [m] before and after ``samples`` of babbling on a twin of ``config``;
    and "after" measured following each of the longer rests ``vents`` [s] at 0 bar instead."""
    from bha.experiments.babble import TrialConfig, default_grid
    from bha.twin.ranges import TABLE1_BEFORE
    from bha.twin.twin import TwinPlant
    from bha.twin.twin_params import ModelConfig
    from bha.twin.twin_ranges import measure_segment

    rows = np.array(list(TABLE1_BEFORE), dtype=float)
    plant = TwinPlant(seed=seed, config=config if config is not None else ModelConfig())
    plant.relax()
    start = _vented(plant)
    _, before = measure_segment(plant, 2, combos=rows, relaxed=start)
    babbler = GoalBabbler(_StartsFrom(plant, start), psi(target_grid(default_grid(TrialConfig()))), BabblingConfig(), seed=seed)
    chunk = max(1, samples // 10)
    for k in range(samples):
        babbler.step()
        if progress is not None and (k + 1) % chunk == 0:
            progress(f"table1-after: {k + 1}/{samples} samples")
    _, after = measure_segment(plant, 2, combos=rows, relaxed=(state := _vented(plant)))
    longer, rested = {}, VENT_S
    for v in vents:
        plant.set_state(state)
        state, rested = _vented(plant, v - rested), v
        _, longer[v] = measure_segment(plant, 2, combos=rows, relaxed=state)
    return before, after, longer


def _moved(delta: NDArray[np.float64]) -> tuple[int, int]:
    a = np.abs(delta)
    return int(np.sum(a > 2.5e-3)), int(np.sum(a > 5e-3))


def table1_after(config: Table1AfterConfig = Table1AfterConfig(), progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Predict Table I "after" (segment 3) and compare it with the paper's; see the module docstring."""
    from bha.twin.ranges import TABLE1_AFTER, TABLE1_BEFORE
    from bha.twin.twin_params import ModelConfig, default_params

    t0 = time.perf_counter()
    paper_before = np.array(list(TABLE1_BEFORE.values()))
    paper = np.array([TABLE1_AFTER[r] for r in TABLE1_BEFORE])
    before, predicted, longer = run_tables(config.samples, config.seed, progress=progress, vents=LONGER_VENTS_S)
    err = predicted - paper
    moved = _moved(predicted - before)
    paper_moved = _moved(paper - paper_before)
    result: dict[str, Any] = {
        "predicted": predicted.round(6).tolist(),
        "paper": paper.tolist(),
        "max_error_m": float(np.abs(err).max()),
        "mean_error_m": float(np.abs(err).mean()),
        "moved_gt_2_5mm": moved[0],
        "moved_gt_5mm": moved[1],
        "fitted_to_after": False,
        "rows": ["".join(str(int(c)) for c in r) for r in TABLE1_BEFORE],
        "twin_before": before.round(6).tolist(),
        "paper_before": paper_before.tolist(),
        "predicted_change_m": (predicted - before).round(6).tolist(),
        "paper_change_m": (paper - paper_before).round(6).tolist(),
        "paper_moved_gt_2_5mm": paper_moved[0],
        "paper_moved_gt_5mm": paper_moved[1],
        # the same prediction made by "no change": the twin's before as the after
        "no_change_max_error_m": float(np.abs(before - paper).max()),
        "no_change_mean_error_m": float(np.abs(before - paper).mean()),
        "after_longer_rest": {f"{v:g}_s": {"max_error_m": float(np.abs(a - paper).max()), "mean_error_m": float(np.abs(a - paper).mean()),
                                           "moved_gt_2_5mm": _moved(a - before)[0], "moved_gt_5mm": _moved(a - before)[1],
                                           "predicted": a.round(6).tolist()} for v, a in longer.items()},
        "vent_s": VENT_S,
        "samples": config.samples,
        "seed": config.seed,
    }
    if config.control:
        b0, a0, _ = run_tables(config.samples, config.seed, ModelConfig().without("creep"), progress)
        result["control_creep_off"] = {"predicted_change_m": (a0 - b0).round(6).tolist(), "moved_gt_2_5mm": _moved(a0 - b0)[0],
                                       "moved_gt_5mm": _moved(a0 - b0)[1], "max_abs_change_m": float(np.abs(a0 - b0).max())}
    if config.bulk_exponent:
        p = default_params()
        bulk = dataclasses.replace(ModelConfig(), params=dataclasses.replace(p, visco=dataclasses.replace(p.visco, exponent=config.bulk_exponent)))
        b1, a1, _ = run_tables(config.samples, config.seed, bulk, progress)
        result["bulk_pa12"] = {"exponent": config.bulk_exponent, "predicted": a1.round(6).tolist(), "twin_before": b1.round(6).tolist(),
                               "max_error_m": float(np.abs(a1 - paper).max()), "mean_error_m": float(np.abs(a1 - paper).mean()),
                               "moved_gt_2_5mm": _moved(a1 - b1)[0], "moved_gt_5mm": _moved(a1 - b1)[1]}
    result["wall_s"] = round(time.perf_counter() - t0, 1)
    return result


def plot_table1_after(result: dict[str, Any], out: Path) -> str | None:
    """Segment 3's entries: twin before, twin predicted after, paper before and after [cm]; and the changes
    [mm], twin against paper, with Table I's 2.5 and 5 mm classes as labelled lines."""
    from bha.experiments import plots as P

    title = P.run_title(f"Table I after {P.plain(result['samples'])} samples of babbling: max error "
                        f"{result['max_error_m'] * 1e3:.1f} mm (not fitted to 'after')", "twin",
                        "paper's learner (LLM, Table II)", P.run_name(out))
    fig, axes = P.figure(2, title=title, panel=(5.2, 4.0))
    x = np.arange(15)
    entries = [f"{r}/{i + 1}" for r in result["rows"] for i in range(3)]  # combination / bellow
    lengths, changes = axes[0]
    for k, (key, marker, label) in enumerate((("twin_before", "o", "twin before"), ("predicted", "s", "twin after (predicted)"),
                                              ("paper_before", "+", "paper before"), ("paper", "x", "paper after"))):
        colour = P.colour(k // 2) if k < 2 else P.PAPER_COLOUR
        lengths.plot(x, np.ravel(result[key]) * 100, marker, mfc="none", color=colour, label=label)
    changes.bar(x - 0.2, np.ravel(result["predicted_change_m"]) * 1e3, 0.4, color=P.BLUE, label="twin (predicted)")
    changes.bar(x + 0.2, np.ravel(result["paper_change_m"]) * 1e3, 0.4, color=P.PAPER_COLOUR, label="paper")
    for y in (-5, -2.5, 2.5, 5):
        changes.axhline(y, color=P.GREY, lw=0.6, ls="--", label="\u00b1 2.5 and \u00b1 5 mm" if y == 2.5 else None)
    for ax, ylabel, what in ((lengths, "length [cm]", "segment 3, Table I entries"), (changes, "change after \u2212 before [mm]", "change")):
        ax.set_xticks(x, entries, rotation=90, fontsize=7)
        ax.set_title(what, fontsize=9)
        P.finish(ax, "chamber combination / bellow", ylabel, ticks="y")
    return P.save(fig, out, "twin_table1_after.png")
