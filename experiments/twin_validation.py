"""Validation of the MuJoCo twin against the paper's Sec. II measurements.

``VALIDATIONS[name](quick=..., seed=..., out=...)`` returns a JSON-able dict; with ``out`` (a directory)
a png plot is written there (matplotlib, Agg backend). Those that take ``model=`` (a ModelConfig, e.g.
the values of a ``--twin-params`` file) run on that twin instead of the shipped one. The CLI calls these as
``bha validate NAME --plant twin --json [--quick] [--seed S] [--out DIR]``; the physics checks (rest,
hysteresis, pneumatics, dyn-vs-kin) are in bha.experiments.twin_physics.

  table1         Table I protocol on all three segments, segment 3 compared with the paper (II-C)
  table1-after   Table I "after" predicted by the paper's 5-hour babbling run (not fitted to it)
  uncertainty    the answers' bands and sensitivity indices over the assumed parameters' ranges
  settling       step responses: time until the palm is within 1 mm of its final position (II-A/B)
  repeatability  the paper's D protocol: P random postures, R permutations, 20 s each (II-B)
  fig3           effector spread for commanded lengths ~ N(0.225 m, 5 mm) (II-B, Fig. 3)
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np

from bha.twin.calibration import Fig3Protocol, fig3_postures
from bha.twin.kinematics import forward
from bha.twin.twin import TwinPlant
from bha.twin.twin_params import ModelConfig
from bha.twin.twin_ranges import COMBOS, PAPER_TABLE1_SEG3, measure_table1
from bha.experiments import validation_plots as plots
from bha.experiments.twin_physics import PHYSICS, quiet_plant, reachable_postures, repeatability, settle_times

PAPER = {
    "D_m": 0.0047,  # [paper] II-B
    "fig3_std_cm": [round(100 * s, 6) for s in Fig3Protocol().paper_std],  # [paper] II-B, Fig. 3
    "cc_vs_robot_m": 0.01,  # [paper] V-A
    "settle_max_s": 20.0,  # [paper] II-A
}


# ------------------------------------------------------------------------------------------------------
def validate_table1(quick: bool = False, seed: int = 0, out: Path | None = None, model: ModelConfig | None = None) -> dict:
    """Table I: steady-state lengths after 20 s for the 8 min/max combinations of every segment."""
    table = measure_table1(quiet_plant(model or ModelConfig(), seed=seed))
    seg3 = np.array(table["segments"][2]["length_m"])
    rows = [tuple(int(c) for c in r) for r in COMBOS]
    idx = [rows.index(k) for k in PAPER_TABLE1_SEG3]
    paper = np.array(list(PAPER_TABLE1_SEG3.values()))
    err = seg3[idx] - paper
    single = {0: rows.index((1, 0, 0)), 1: rows.index((0, 1, 0)), 2: rows.index((0, 0, 1))}
    zero, allmax = rows.index((0, 0, 0)), rows.index((1, 1, 1))
    inter = {}
    for s, seg in enumerate(table["segments"]):
        L = np.array(seg["length_m"])
        others_shorten = all(L[single[i]][j] < L[zero][j] for i in range(3) for j in range(3) if j != i)
        all_shorter = all(L[allmax][i] < L[single[i]][i] for i in range(3))
        inter[f"segment{s + 1}"] = {"others_shorten": bool(others_shorten), "all_max_shorter_than_alone": bool(all_shorter)}
    result = {
        **table,
        "paper_seg3_rows": ["".join(map(str, k)) for k in PAPER_TABLE1_SEG3],
        "paper_seg3_length_m": paper.tolist(),
        "twin_seg3_length_m": seg3[idx].round(6).tolist(),
        "error_seg3_m": err.round(6).tolist(),
        "max_error_mm": float(np.abs(err).max() * 1e3),
        "within_2p5mm": bool(np.abs(err).max() <= 2.5e-3),
        "interdependence": inter,
        "protocol": "open loop from the relaxed state (0 bar, 30 s), 20 s hold, other segments at 0 bar, "
        "noise-free differenced cable readings",
    }
    if out is not None:
        lengths = np.array([seg["length_m"] for seg in table["segments"]])
        result["plot"] = plots.table1(lengths, ["".join(map(str, r)) for r in rows], paper, idx, Path(out))
    return result


def validate_settling(quick: bool = False, seed: int = 0, out: Path | None = None, model: ModelConfig | None = None) -> dict:
    """Steps between random reachable postures (closed loop, sensor noise on); for each, the time until the
    palm stays within 1 mm of where it ends (its mean over the last 2 s of a 40 s hold)."""
    rng = np.random.default_rng(seed)
    n = 3 if quick else 10
    model = model or ModelConfig()
    targets = reachable_postures(rng, n, model)
    plant = TwinPlant(seed=seed, config=model)
    plant.reset()
    period = plant.sample_period
    times, traces = settle_times(plant, targets)
    result = {
        "settle_time_s": times,
        "median_s": float(np.median(times)),
        "mean_s": float(np.mean(times)),
        "max_s": float(np.max(times)),
        "step_size_m": [float(np.abs(targets[k] - (targets[k - 1] if k else plant.q_home)).max()) for k in range(n)],
        "criterion": "palm (noise-free marker) within 1 mm of its final position (mean of the last 2 s of a 40 s "
        "hold) from then on; closed loop with sensor noise, 5 Hz sampling",
    }
    if out is not None:
        t = period * (1 + np.arange(len(traces[0])))
        dev = [np.linalg.norm(tr - tr[-10:].mean(axis=0), axis=1) * 1e3 for tr in traces[:4]]
        result["plot"] = plots.settling(t, dev, times, Path(out))
    return result


def validate_repeatability(quick: bool = False, seed: int = 0, out: Path | None = None, model: ModelConfig | None = None) -> dict:
    """The paper's D protocol: P random postures, R permutations, 20 s each, D = mean |x - mean_p|."""
    rng = np.random.default_rng(seed)
    P, R = (6, 4) if quick else (20, 20)
    model = model or ModelConfig()
    postures = reachable_postures(rng, P, model)
    plant = TwinPlant(seed=seed, config=model)
    plant.reset()
    D, xs = repeatability(plant, postures, R, rng)
    dist = np.linalg.norm(xs - xs.mean(axis=0), axis=-1)
    result = {
        "D_m": D,
        "paper_D_m": PAPER["D_m"],
        "P": P,
        "R": R,
        "per_posture_D_m": dist.mean(axis=0).round(6).tolist(),
    }
    if out is not None:
        result["plot"] = plots.repeatability(xs, D, PAPER["D_m"], Path(out))
    return result


def validate_fig3(quick: bool = False, seed: int = 0, out: Path | None = None, model: ModelConfig | None = None) -> dict:
    """Commanded lengths ~ N(0.225 m, 5 mm) i.i.d., 20 s each from home (in parallel); effector stds."""
    rng = np.random.default_rng(seed)
    # The paper drew 200 postures; a std from n draws has a standard error of ~1/sqrt(2n): 5 % at 200 (the
    # CC model on seed 0's 200 postures is +7 / +11 % off its 20 000-posture value), 2.2 % at 1000.
    n = 40 if quick else 1000
    plant = TwinPlant(seed=seed, config=model or ModelConfig())
    plant.reset()
    q_cmd = fig3_postures(Fig3Protocol(n_postures=n), rng)  # the same protocol as the CC calibration
    qs, xs, sat = plant.settle_many(q_cmd, 20.0)
    std_cm = (xs.std(axis=0) * 100).tolist()
    rel = np.array(std_cm) / np.array(PAPER["fig3_std_cm"]) - 1.0
    result = {
        "std_cm": std_cm,
        "paper_std_cm": PAPER["fig3_std_cm"],
        "relative_error": rel.round(4).tolist(),
        "within_15pct": bool(np.all(np.abs(rel) <= 0.15)),
        "n": n,
        "saturated_fraction": float(sat.mean()),
        "cc_std_cm": (forward(qs).std(axis=0) * 100).tolist(),
    }
    result["twin_over_cc"] = (np.array(std_cm) / np.array(result["cc_std_cm"])).round(4).tolist()  # free of the draw's noise
    if out is not None:
        result["plot"] = plots.fig3(xs, PAPER["fig3_std_cm"], "twin", Path(out), "twin_fig3.png")
    return result


def validate_table1_after(quick: bool = False, seed: int = 0, out: Path | None = None) -> dict:
    """Table I "after" predicted by 90 000 samples of babbling (bha.experiments.table1_after)."""
    from bha.experiments.table1_after import Table1AfterConfig, plot_table1_after, table1_after

    result = table1_after((Table1AfterConfig.quick if quick else Table1AfterConfig.paper)(seed=seed))
    if out is not None:
        result["plot"] = plot_table1_after(result, out)
    return result


def validate_uncertainty(quick: bool = False, seed: int = 0, out: Path | None = None) -> dict:
    """Global sensitivity of the answers to the assumed parameters (bha.experiments.uncertainty)."""
    from bha.experiments.uncertainty import UncertaintyConfig, plot_indices, uncertainty

    result = uncertainty((UncertaintyConfig.quick if quick else UncertaintyConfig.paper)(seed=seed))
    if out is not None:
        result["plot"] = plot_indices(result, out)
    return result


VALIDATIONS: dict[str, Callable[..., dict]] = {
    "uncertainty": validate_uncertainty,
    "table1-after": validate_table1_after,
    "table1": validate_table1,
    "settling": validate_settling,
    "repeatability": validate_repeatability,
    "fig3": validate_fig3,
    **PHYSICS,
}
