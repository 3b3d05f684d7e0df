"""Validation of the MuJoCo twin against the paper's Sec. II measurements (issue #3).

``VALIDATIONS[name](quick=..., seed=..., out=...)`` returns a JSON-able dict; with ``out`` (a directory)
a png plot is written there (matplotlib, Agg backend). The CLI calls these as
``bha validate NAME --plant twin --json [--quick] [--seed S] [--out DIR]``; directly:
``python -m experiments.twin_validation NAME [--quick] [--seed S] [--out DIR]``.

  table1         Table I protocol on all three segments, segment 3 compared with the paper (II-C)
  settling       step responses, time to within 1 mm of the final (20 s) length (II-A/B)
  repeatability  the paper's D protocol: P random postures, R permutations, 20 s each (II-B)
  fig3           effector spread for commanded lengths ~ N(0.225 m, 5 mm) (II-B, Fig. 3)
  dyn-vs-kin     |x_twin - f_cc(q_measured)| at equilibrium, gravity on and off (V-A)
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Callable

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from mujoco import rollout  # noqa: E402

from bha_twin.calibration import Fig3Protocol, fig3_postures  # noqa: E402
from bha_twin.geometry import BHAGeometry  # noqa: E402
from bha_twin.kinematics import forward  # noqa: E402
from bha_twin.model_builder import BELLOW_NAMES  # noqa: E402
from bha_twin.twin import NoiseParams, TwinPlant  # noqa: E402
from bha_twin.twin_params import ModelConfig  # noqa: E402
from bha_twin.twin_ranges import COMBOS, PAPER_TABLE1_SEG3, measure_table1, relaxed_state  # noqa: E402

PAPER = {
    "D_m": 0.0047,  # [paper] II-B
    "fig3_std_cm": [round(100 * s, 6) for s in Fig3Protocol().paper_std],  # [paper] II-B, Fig. 3
    "cc_vs_robot_m": 0.01,  # [paper] V-A
    "settle_max_s": 20.0,  # [paper] II-A
}


def _save(fig: plt.Figure, out: Path | None, name: str) -> str | None:
    if out is None:
        plt.close(fig)
        return None
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / name
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return str(path)


def equilibria(
    pressures: np.ndarray, config: ModelConfig = ModelConfig(), hold_s: float = 20.0, nthread: int = 2, chunk: int = 32
) -> tuple[np.ndarray, np.ndarray]:
    """Open-loop equilibria for many pressure vectors at once (mujoco.rollout, parallel).

    Every rollout starts from the relaxed state (0 bar for 30 s) and holds its pressure for ``hold_s``.

    Args:
        pressures: (k, 9) [bar].
    Returns:
        lengths (k, 9) [m] noise-free bellow lengths, palm (k, 3) [m] noise-free palm positions.
    """
    plant = TwinPlant(seed=0, noise=NoiseParams(0.0, 0.0), config=config)
    relaxed_state(plant)
    model = plant.model
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    x0 = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, plant.data, x0, spec)
    nstep = int(round(hold_s / model.opt.timestep))
    len_adr = np.array([model.sensor(f"{n}_length").adr[0] for n in BELLOW_NAMES])
    palm_adr = model.sensor("palm_pos").adr[0]
    lengths, palms = [], []
    datas = [mujoco.MjData(model) for _ in range(max(1, nthread))]
    with rollout.Rollout(nthread=nthread) as ro:
        for a in range(0, len(pressures), chunk):
            p = np.asarray(pressures[a : a + chunk], dtype=np.float64)
            ctrl = np.repeat(p[:, None, :], nstep, axis=1)
            states, sens = ro.rollout(model, datas, np.tile(x0, (len(p), 1)), ctrl, nstep=nstep)
            last = sens[:, -1, :]
            lengths.append(last[:, len_adr])
            palms.append(last[:, palm_adr : palm_adr + 3])
            if not np.all(np.isfinite(states[:, -1, :])):
                raise RuntimeError("equilibria: NaN/inf in a rollout state (simulation unstable)")
    return np.concatenate(lengths), np.concatenate(palms)


def random_pressures(rng: np.random.Generator, k: int, geometry: BHAGeometry = BHAGeometry(), lo: float = 0.1, hi: float = 0.9) -> np.ndarray:
    """(k, 9) pressures uniform in [lo, hi] x p_max of each bellow [bar]."""
    return rng.uniform(lo, hi, (k, 9)) * geometry.pressure_max_per_bellow


def reachable_postures(rng: np.random.Generator, k: int, config: ModelConfig = ModelConfig()) -> np.ndarray:
    """(k, 9) postures [m] the twin can reach: equilibria of random pressures (interior of the ranges)."""
    lengths, _ = equilibria(random_pressures(rng, k), config)
    return lengths


# ------------------------------------------------------------------------------------------------------
def validate_table1(quick: bool = False, seed: int = 0, out: Path | None = None) -> dict:
    """Table I: steady-state lengths after 20 s for the 8 min/max combinations of every segment."""
    plant = TwinPlant(seed=seed, noise=NoiseParams(0.0, 0.0))
    table = measure_table1(plant)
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
        "max_abs_error_seg3_m": float(np.abs(err).max()),
        "within_5mm": bool(np.abs(err).max() <= 5e-3),
        "interdependence": inter,
        "protocol": "open loop from relaxed state (0 bar, 30 s), 20 s hold, other segments at 0 bar, noise-free lengths",
    }
    if out is not None:
        fig, axes = plt.subplots(1, 3, figsize=(13, 3.6), sharey=True)
        for s, ax in enumerate(axes):
            L = np.array(table["segments"][s]["length_m"])
            for i in range(3):
                ax.plot(range(8), L[:, i] * 100, "o-", label=f"bellow {i + 1} twin")
                if s == 2:
                    ax.plot(idx, paper[:, i] * 100, "kx", ms=8, label="paper" if i == 0 else None)
            ax.set_xticks(range(8), ["".join(map(str, r)) for r in rows], rotation=45)
            ax.set_title(f"segment {s + 1}")
            ax.set_xlabel("pressure combination (1 = p_max)")
        axes[0].set_ylabel("length [cm]")
        axes[2].legend(fontsize=7)
        result["plot"] = _save(fig, out, "twin_table1.png")
    return result


def validate_settling(quick: bool = False, seed: int = 0, out: Path | None = None) -> dict:
    """Step responses to random reachable posture targets; settle time to within 1 mm of the 20 s value."""
    rng = np.random.default_rng(seed)
    n = 3 if quick else 10
    targets = reachable_postures(rng, n)
    plant = TwinPlant(seed=seed)
    plant.reset()
    times, traces = [], []
    horizon = 20.0
    for q_star in targets:
        tr = [plant.true_lengths]
        for _ in range(int(round(horizon / plant.sample_period))):
            tr.append(plant.step(q_star).extra["q_true"])
        tr = np.array(tr)
        dev = np.abs(tr - tr[-1]).max(axis=1)
        outside = np.nonzero(dev > 1e-3)[0]
        t_settle = 0.0 if len(outside) == 0 else (outside[-1] + 1) * plant.sample_period
        times.append(float(t_settle))
        traces.append(tr)
    result = {
        "settle_time_s": times,
        "mean_s": float(np.mean(times)),
        "min_s": float(np.min(times)),
        "max_s": float(np.max(times)),
        "within_2_20_s": bool(min(times) >= 2.0 and max(times) <= 20.0),
        "step_size_m": [float(np.abs(targets[k] - (targets[k - 1] if k else plant.q_home)).max()) for k in range(n)],
        "criterion": "all 9 true lengths within 1 mm of their value at 20 s, 5 Hz sampling",
    }
    if out is not None:
        fig, ax = plt.subplots(figsize=(8, 4))
        tr = traces[0]
        t = np.arange(len(tr)) * plant.sample_period
        for i in range(9):
            ax.plot(t, tr[:, i] * 100, label=BELLOW_NAMES[i])
        ax.axvline(times[0], color="k", ls="--", label=f"settled ({times[0]:.1f} s)")
        ax.set_xlabel("time after the new target [s]")
        ax.set_ylabel("true length [cm]")
        ax.legend(fontsize=6, ncol=2)
        result["plot"] = _save(fig, out, "twin_settling.png")
    return result


def validate_repeatability(quick: bool = False, seed: int = 0, out: Path | None = None) -> dict:
    """The paper's D protocol: P random postures, R permutations, 20 s each, D = mean |x - mean_p|."""
    rng = np.random.default_rng(seed)
    P, R = (6, 4) if quick else (20, 20)
    postures = reachable_postures(rng, P)
    plant = TwinPlant(seed=seed)
    plant.reset()
    xs = np.zeros((R, P, 3))
    for r in range(R):
        for p in rng.permutation(P):
            xs[r, p] = plant.settle(postures[p], 20.0).x
    mean = xs.mean(axis=0)
    dist = np.linalg.norm(xs - mean, axis=-1)
    D = float(dist.mean())
    result = {
        "D_m": D,
        "paper_D_m": PAPER["D_m"],
        "within_3_7_mm": bool(3e-3 <= D <= 7e-3),
        "P": P,
        "R": R,
        "per_posture_D_m": dist.mean(axis=0).round(6).tolist(),
    }
    if out is not None:
        fig, ax = plt.subplots(figsize=(5, 5))
        for p in range(P):
            ax.plot(xs[:, p, 0] * 100, xs[:, p, 1] * 100, ".", ms=4)
        ax.set_aspect("equal")
        ax.set_xlabel("x1 [cm]")
        ax.set_ylabel("x2 [cm]")
        ax.set_title(f"repeatability D = {D * 1e3:.1f} mm (paper 4.7 mm)")
        result["plot"] = _save(fig, out, "twin_repeatability.png")
    return result


def validate_fig3(quick: bool = False, seed: int = 0, out: Path | None = None) -> dict:
    """Commanded lengths ~ N(0.225 m, 5 mm) i.i.d., 20 s each; effector standard deviations."""
    rng = np.random.default_rng(seed)
    n = 40 if quick else 200
    plant = TwinPlant(seed=seed)
    plant.reset()
    q_cmd = fig3_postures(Fig3Protocol(n_postures=n), rng)  # the same protocol as the CC calibration
    xs, qs, sat = np.zeros((n, 3)), np.zeros((n, 9)), 0
    for k in range(n):
        obs = plant.settle(q_cmd[k], 20.0)
        xs[k], qs[k] = obs.x, obs.q
        sat += obs.saturated
    std_cm = (xs.std(axis=0) * 100).tolist()
    rel = np.array(std_cm) / np.array(PAPER["fig3_std_cm"]) - 1.0
    result = {
        "std_cm": std_cm,
        "paper_std_cm": PAPER["fig3_std_cm"],
        "relative_error": rel.round(4).tolist(),
        "within_20pct": bool(np.all(np.abs(rel) <= 0.2)),
        "n": n,
        "saturated_fraction": sat / n,
        "cc_std_cm": (forward(qs).std(axis=0) * 100).tolist(),
    }
    if out is not None:
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.plot(xs[:, 0] * 100, xs[:, 2] * 100, "b.", ms=4)
        ax.set_xlabel("x1 [cm]")
        ax.set_ylabel("x3 [cm]")
        ax.set_aspect("equal")
        ax.set_title("effector for q ~ N(0.225 m, 5 mm) (cf. paper Fig. 3)")
        result["plot"] = _save(fig, out, "twin_fig3.png")
    return result


def validate_dyn_vs_kin(quick: bool = False, seed: int = 0, out: Path | None = None) -> dict:
    """|x_twin - forward(q_measured)| for random reachable equilibria, gravity on and off."""
    rng = np.random.default_rng(seed)
    n = 24 if quick else 200
    pressures = random_pressures(rng, n, lo=0.0, hi=1.0)
    noise = NoiseParams()
    result: dict = {"n": n}
    errs = {}
    for label, cfg in (("gravity_on", ModelConfig()), ("gravity_off", ModelConfig(gravity=False))):
        q_true, x_true = equilibria(pressures, cfg)
        # measured = potentiometers (noise on each cable, differenced) and marker noise
        pots = np.cumsum(q_true.reshape(n, 3, 3), axis=1).reshape(n, 9)
        pots_noisy = pots + rng.normal(0.0, noise.length_noise, pots.shape)
        q_meas = pots_noisy.copy()
        q_meas[:, 3:] -= pots_noisy[:, :-3]
        x_meas = x_true + rng.normal(0.0, noise.marker_noise, x_true.shape)
        e = np.linalg.norm(x_meas - forward(q_meas), axis=-1)
        e_true = np.linalg.norm(x_true - forward(q_true), axis=-1)
        errs[label] = (e, x_true, forward(q_true))
        result[label] = {
            "mean_m": float(e.mean()), "median_m": float(np.median(e)), "max_m": float(e.max()),
            "noise_free_mean_m": float(e_true.mean()),
        }
    on = result.pop("gravity_on")
    result.update(on)
    result["gravity_off"] = result["gravity_off"]
    result["within_1cm"] = bool(result["mean_m"] <= PAPER["cc_vs_robot_m"])
    result["gravity_share_m"] = result["mean_m"] - result["gravity_off"]["mean_m"]
    if out is not None:
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.hist(errs["gravity_on"][0] * 100, bins=20, alpha=0.6, label="gravity on")
        ax.hist(errs["gravity_off"][0] * 100, bins=20, alpha=0.6, label="gravity off")
        ax.set_xlabel("|x_twin - f_cc(q)| [cm]")
        ax.legend()
        result["plot"] = _save(fig, out, "twin_dyn_vs_kin.png")
    return result


VALIDATIONS: dict[str, Callable[..., dict]] = {
    "table1": validate_table1,
    "settling": validate_settling,
    "repeatability": validate_repeatability,
    "fig3": validate_fig3,
    "dyn-vs-kin": validate_dyn_vs_kin,
}


def main() -> None:
    parser = argparse.ArgumentParser(description="Validate the MuJoCo twin (issue #3).")
    parser.add_argument("name", choices=sorted(VALIDATIONS))
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    t0 = time.perf_counter()
    res = VALIDATIONS[args.name](quick=args.quick, seed=args.seed, out=args.out)
    res["wall_time_s"] = time.perf_counter() - t0
    print(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()
