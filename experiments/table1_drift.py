"""Table I before and after a 5-hour goal-babbling run on the twin (Sec. II-C): the viscoelastic drift of
the actuation ranges (``bha nonstationary table1-drift``, ``bha reproduce table1-drift``)."""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any, Callable

import numpy as np

from bha.io import atomic_write_json, atomic_write_text
from bha.learning.goal_babbling import BabblingConfig, GoalBabbler
from bha.learning.workspace import psi, target_grid


# ---- Table I drift (II-C) ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Table1DriftConfig:
    """Table I before/after a goal-babbling run on the twin with viscoelastic creep (Sec. II-C)."""

    samples: int = 90_000  # length of the use [samples] (5 h at 5 Hz, [paper] IV-A)
    seed: int = 0  # plant, learner and creep-amplitude seed
    reference_samples: int = 90_000  # the run the creep parameters refer to; exposure x reference/samples
    creep: Any = None  # bha.twin.twin_nonstationary.CreepParams (enabled); None = defaults, seeded

    def __post_init__(self) -> None:
        for name in ("samples", "reference_samples"):
            v = getattr(self, name)
            if int(v) != v or v < 1:
                raise ValueError(f"{name}: need a positive integer, got {v!r}")


def table1_drift(config: Table1DriftConfig = Table1DriftConfig(), out: Path | None = None, progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Measure Table I (all segments, noise-free) before and after ``samples`` of goal babbling.

    With ``samples`` < ``reference_samples`` the ageing is accelerated (CreepParams.time_scale), so a
    short run stands for the 5-hour one. Entries moved by > 2.5 mm are marked *, > 5 mm ** (Table I).
    """
    from bha.twin.ranges import TABLE1_AFTER, TABLE1_BEFORE
    from bha.twin.twin import TwinPlant
    from bha.twin.twin_nonstationary import CreepParams, NonstationaryTwin
    from bha.twin.twin_ranges import COMBOS, measure_table1

    t0 = time.perf_counter()
    creep = config.creep or CreepParams(enabled=True, seed=config.seed)
    creep = replace(creep, enabled=True, time_scale=creep.time_scale * config.reference_samples / config.samples)
    twin = NonstationaryTwin(TwinPlant(seed=config.seed), creep=creep)
    before = np.array([s["length_m"] for s in measure_table1(twin.plant)["segments"]])  # (3, 8, 3)
    from bha.experiments.babble import TrialConfig, default_grid

    X = target_grid(default_grid(TrialConfig()))
    babbler = GoalBabbler(twin, psi(X), BabblingConfig(), seed=config.seed)
    chunk = max(1, config.samples // 10)
    for k in range(config.samples):
        babbler.step()
        if progress is not None and (k + 1) % chunk == 0:
            progress(f"table1-drift: {k + 1}/{config.samples} samples, set {np.round(twin.permanent_set * 1000, 2).tolist()} mm")
    after = np.array([s["length_m"] for s in measure_table1(twin.plant)["segments"]])
    delta = after - before
    rows = [tuple(int(c) for c in r) for r in COMBOS]
    paper_rows = list(TABLE1_BEFORE)
    paper_delta = np.array([np.subtract(TABLE1_AFTER[r], TABLE1_BEFORE[r]) for r in paper_rows])
    seg3_delta = delta[2][[rows.index(r) for r in paper_rows]]
    n25 = int(np.sum(np.abs(seg3_delta) > 2.5e-3))
    n5 = int(np.sum(np.abs(seg3_delta) > 5e-3))
    all25 = int(np.sum(np.abs(delta) > 2.5e-3))
    res = {
        "config": {**asdict(replace(config, creep=None)), "creep": asdict(creep)},
        "rows": ["".join(map(str, r)) for r in rows],
        "before_m": before.round(6).tolist(),
        "after_m": after.round(6).tolist(),
        "delta_m": delta.round(6).tolist(),
        "permanent_set_m": twin.permanent_set.round(6).tolist(),
        "exposure_s": twin.exposure.round(1).tolist(),
        "seg3_paper_rows": ["".join(map(str, r)) for r in paper_rows],
        "seg3_delta_m": seg3_delta.round(6).tolist(),
        "paper_seg3_delta_m": paper_delta.round(6).tolist(),
        "seg3_entries_over_2p5mm": n25,
        "seg3_entries_over_5mm": n5,
        "paper_entries_over_2p5mm": int(np.sum(np.abs(paper_delta) > 2.5e-3)),
        "paper_entries_over_5mm": int(np.sum(np.abs(paper_delta) > 5e-3)),
        "all_entries_over_2p5mm": all25,
        "max_abs_delta_m": float(np.abs(delta).max()),
        "claim_met": bool(n25 >= 3 and np.abs(seg3_delta).max() <= 8e-3),
        "claim": "several segment-3 Table I entries move by 2.5-7 mm (>= 3 entries > 2.5 mm, none > 8 mm), like Table I 'after'",
        "wall_s": time.perf_counter() - t0,
    }
    if out is not None:
        out = Path(out)
        from bha.experiments.report_html import write_reports

        atomic_write_json(out / "table1_drift.json", res)
        if (out / "config.json").is_file():  # a run folder (bha reproduce / nonstationary table1-drift): its page too
            write_reports(out, table1_drift_md(res))
        else:
            atomic_write_text(out / "report.md", table1_drift_md(res))
    return res


def table1_drift_md(res: dict[str, Any]) -> str:
    def mark(d: float) -> str:
        return "**" if abs(d) > 5e-3 else ("*" if abs(d) > 2.5e-3 else "")

    lines = [
        "# Table I before/after: viscoelastic drift of the twin (Sec. II-C)",
        "",
        f"{res['config']['samples']} samples of goal babbling on the twin with creep (ageing x{res['config']['creep']['time_scale']:.3g}), "
        f"Table I protocol (open loop, 20 s hold, noise-free) before and after. * > 2.5 mm, ** > 5 mm.",
        "",
        "| segment | pressure | before [m] | after [m] | change [mm] |",
        "|---|---|---|---|---|",
    ]
    for s in range(3):
        for k, r in enumerate(res["rows"]):
            b, a, d = res["before_m"][s][k], res["after_m"][s][k], res["delta_m"][s][k]
            lines.append(f"| {s + 1} | {r} | " + " ".join(f"{v:.4f}" for v in b) + " | " + " ".join(f"{v:.4f}{mark(dd)}" for v, dd in zip(a, d)) + " | " + " ".join(f"{dd * 1000:+.1f}" for dd in d) + " |")
    lines += [
        "",
        f"Segment 3, paper rows: {res['seg3_entries_over_2p5mm']} entries > 2.5 mm, {res['seg3_entries_over_5mm']} > 5 mm "
        f"(paper: {res['paper_entries_over_2p5mm']} and {res['paper_entries_over_5mm']}); largest change {res['max_abs_delta_m'] * 1000:.1f} mm.",
        "",
        f"Claim: {res['claim']} -- **{'met' if res['claim_met'] else 'MISSED'}**.",
        "",
    ]
    return "\n".join(lines)
