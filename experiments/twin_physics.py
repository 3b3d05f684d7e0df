"""The twin's physics measured the way a soft-robotics engineer would.

``PHYSICS[name](quick=..., seed=..., out=...)`` returns a JSON-able dict; with ``out`` (a directory) a
png plot and the raw arrays (npz) are written there. ``bha validate NAME --plant twin --json`` calls these.

  rest        constant pressures, open loop, no noise: palm peak-to-peak 30-120 s after the last change
  hysteresis  triangular pressure sweeps of seg 3 bellow 1 at 6 / 60 / 600 s periods (length loop width,
              rate-independent fraction) and closed-loop approaches from +-20 mm (sign of the hysteresis)
  pneumatics  10-90 % rise of a chamber on 0 <-> 1 bar set-point steps, bellow held short or long
  dyn-vs-kin  |x_twin - f_cc(q)| at open-loop equilibria, gravity on and off, and with each mechanism
              switched off in turn (its share of the deviation from the CC model)
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from bha.twin.geometry import BHAGeometry
from bha.io import atomic_savez
from bha.twin.kinematics import forward, segment_bending
from bha.twin.potentiometers import DIFFERENCE
from bha.twin.pneumatics import ChamberState
from bha.twin.twin import NoiseParams, TwinPlant
from bha.twin.twin_params import MECHANISMS, ModelConfig
from bha.twin.twin_ranges import relaxed_state
from bha.experiments import validation_plots as plots

SEG3_B1 = 6  # index of segment 3 bellow 1 (Table I's first column)


def quiet_plant(config: ModelConfig = ModelConfig(), seed: int = 0) -> TwinPlant:
    """A twin without sensor noise (the physics alone)."""
    return TwinPlant(seed=seed, noise=NoiseParams(0.0, 0.0), config=config)


def random_pressures(rng: np.random.Generator, k: int, geometry: BHAGeometry = BHAGeometry(), lo: float = 0.0, hi: float = 1.0) -> NDArray[np.float64]:
    """(k, 9) pressures uniform in [lo, hi] x p_max of each bellow [bar]."""
    return rng.uniform(lo, hi, (k, 9)) * geometry.pressure_max_per_bellow


def equilibria(pressures: NDArray[np.float64], config: ModelConfig = ModelConfig(), hold_s: float = 20.0,
               from_home: bool = False) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Open-loop equilibria of many pressure vectors (k, 9) [bar], each held ``hold_s`` from the relaxed
    state (0 bar for 30 s; or from home), in parallel; noise-free readings (k, 9) [m] and palms (k, 3) [m]."""
    plant = quiet_plant(config)
    if not from_home:
        relaxed_state(plant)
    lengths, palm, _ = plant.hold_many(np.asarray(pressures, dtype=np.float64), hold_s)
    return lengths, palm


def reachable_postures(rng: np.random.Generator, k: int, config: ModelConfig = ModelConfig()) -> NDArray[np.float64]:
    """(k, 9) postures [m] the twin reaches from home, where the closed-loop protocols start: equilibria of
    random pressures inside the ranges, reached from home (whose keyframe has stood there long: its walls'
    memory would keep a posture found from the relaxed state out of reach for minutes)."""
    lengths, _ = equilibria(random_pressures(rng, k, lo=0.1, hi=0.9), config, from_home=True)
    return lengths


# ------------------------------------------------------------------------------------------------------
def rest_p2p(pressures: NDArray[np.float64], config: ModelConfig = ModelConfig(), window: tuple[float, float] = (30.0, 120.0)) -> tuple[list[float], list[NDArray[np.float64]]]:
    """Peak-to-peak [mm] of the palm (largest axis) in ``window`` [s] after constant pressures (k, 9) [bar]
    are applied open loop from home, no sensor noise; with the palm traces (sampled at 5 Hz)."""
    plant = quiet_plant(config)
    t0, t1 = window
    period = plant.sample_period
    p2p, traces = [], []
    for p in pressures:
        plant.reset()
        plant.hold_pressure(p, t0)
        xs = np.array([plant.hold_pressure(p, period).extra["x_true"] for _ in range(int(round((t1 - t0) / period)))])
        p2p.append(float(np.ptp(xs, axis=0).max() * 1e3))
        traces.append(xs)
    return p2p, traces


def closed_loop_rest(pressures: NDArray[np.float64], seed: int, settle_s: float, window_s: float,
                     config: ModelConfig = ModelConfig()) -> tuple[list[float], list[float], list[NDArray[np.float64]]]:
    """The robot at rest as it is used: from home, each pressure vector (k, 9) [bar] is held open loop for
    20 s, and the length controller then holds the lengths it reached (a posture reachable from this
    history) with the default sensor noise. After ``settle_s``, per posture: the noise-free palm's largest
    per-axis peak-to-peak [mm] and the pressure set-points' largest peak-to-peak [mbar] over ``window_s``;
    and the palm traces."""
    plant = TwinPlant(seed=seed, config=config)
    period = plant.sample_period
    p2p, jitter, traces = [], [], []
    for p in pressures:
        plant.reset()
        q = plant.hold_pressure(p, 20.0).extra["q_true"]
        plant.settle(q, settle_s)
        rec = [(plant.step(q).extra["x_true"], plant.pressure_commands) for _ in range(int(round(window_s / period)))]
        xs = np.array([x for x, _ in rec])
        p2p.append(float(np.ptp(xs, axis=0).max() * 1e3))
        jitter.append(float(np.ptp(np.array([u for _, u in rec]), axis=0).max() * 1e3))
        traces.append(xs)
    return p2p, jitter, traces


def validate_rest(quick: bool = False, seed: int = 0, out: Path | None = None, noise: bool = False, model: ModelConfig | None = None) -> dict:
    """The palm at rest, with the long-memory creep off, so that what moves the palm is what is tested; the
    same protocol with creep on is reported apart as ``creep_drift_mm``. Without ``noise``: the numerical
    rest, constant pressures open loop (the integrator must come to rest). With ``noise``: the closed loop
    holding postures with the default sensor noise for 60 s (the latched valves must not let the noise
    move the palm; with creep on, the controller's corrections of the creep move it too)."""
    rng = np.random.default_rng(seed)
    k = 1 if quick else 5
    config = model or ModelConfig()
    if noise:
        window = (60.0, 120.0)
        pressures = random_pressures(rng, k, lo=0.1, hi=0.9)
        p2p, jitter, traces = closed_loop_rest(pressures, seed, window[0], 60.0, config.without("creep"))
        creep_settle = 120.0 if quick else 600.0
        creep, _, _ = closed_loop_rest(pressures, seed, creep_settle, 60.0, config)
        result = {
            "palm_p2p_mm": max(p2p),
            "per_posture_p2p_mm": [round(v, 6) for v in p2p],
            "setpoint_p2p_mbar": max(jitter),
            "per_posture_setpoint_p2p_mbar": [round(v, 3) for v in jitter],
            "creep_drift_mm": max(creep),
            "per_posture_creep_drift_mm": [round(v, 6) for v in creep],
            "protocol": "from home, pressures uniform in [0.1, 0.9] p_max held 20 s open loop; the closed loop then holds "
            "the lengths reached with the default sensor noise, creep off; 60 s to settle, then the largest per-axis "
            "peak-to-peak of the noise-free palm over 60 s (5 Hz). creep_drift_mm: creep on, 600 s to settle "
            "(quick: 120 s)",
        }
    else:
        window = (30.0, 60.0) if quick else (30.0, 120.0)
        pressures = random_pressures(rng, k, lo=0.1, hi=0.9)
        p2p, traces = rest_p2p(pressures, config.without("creep"), window)
        creep, _ = rest_p2p(pressures, config, window)
        result = {
            "palm_p2p_mm": max(p2p),
            "per_posture_p2p_mm": [round(v, 6) for v in p2p],
            "creep_drift_mm": max(creep),
            "protocol": "open loop, constant pressure set-points uniform in [0.1, 0.9] p_max, no sensor noise, creep off "
            "(creep_drift_mm: the same with creep on); max over postures of the largest per-axis peak-to-peak of "
            "the palm, sampled at 5 Hz",
        }
    result.update({"window_s": list(window), "postures": k, "noise": noise, "timestep_s": config.timestep})
    if out is not None:
        result["plot"] = plots.rest(window[0] + 0.2 * np.arange(len(traces[0])), traces, p2p, Path(out), noise=noise)
    return result


def babbling_trajectory(config: ModelConfig, samples: int = 300, seed: int = 0) -> NDArray[np.float64]:
    """(samples, 12) noise-free readings and palm of a seeded random-walk of commands (as babbling sends)."""
    rng = np.random.default_rng(seed)
    plant = quiet_plant(config)
    q = plant.q_home.copy()
    out = np.empty((samples, 12))
    for k in range(samples):
        q = np.clip(q + rng.normal(0.0, 0.004, 9), 0.17, 0.27)
        o = plant.step(q)
        out[k] = np.concatenate([o.extra["q_true"], o.extra["x_true"]])
    return out


def sweep_loop(period: float, config: ModelConfig = ModelConfig(), bellow: int = SEG3_B1, cycles: int = 2) -> dict:
    """Open-loop triangular sweep 0 -> p_max -> 0 of one bellow's set-point (others at 0 bar), ``cycles``
    periods from the relaxed state; the last cycle is the loop. Returns its branches and widths [mm].

    Width = max over the commanded pressure (5-95 % of p_max) of length(descending) - length(ascending);
    ``width_chamber_mm`` the same against the chamber pressure (without the valves' lag).
    """
    plant = quiet_plant(config)
    relaxed_state(plant)
    pmax = float(plant.geometry.pressure_max_per_bellow[bellow])
    n = int(round(period * plant.controller.params.rate_hz / 2))
    ramp = np.concatenate([np.linspace(0.0, pmax, n + 1), np.linspace(pmax, 0.0, n + 1)[1:-1]])
    rec = np.empty((len(ramp), 3))
    u = np.zeros(9)
    for _ in range(cycles):
        for k, pk in enumerate(ramp):
            u[bellow] = pk
            plant.hold_pressure(u, 1.0 / plant.controller.params.rate_hz)
            rec[k] = pk, plant.pressures[bellow], plant.true_lengths[bellow]
    up, down = rec[: n + 1], np.vstack([rec[n:], rec[:1]])[::-1]
    grid = np.linspace(0.05, 0.95, 91) * pmax
    width = np.interp(grid, down[:, 0], down[:, 2]) - np.interp(grid, up[:, 0], up[:, 2])
    chamber = np.interp(grid, np.maximum.accumulate(down[:, 1]), down[:, 2]) - np.interp(grid, np.maximum.accumulate(up[:, 1]), up[:, 2])
    return {"width_mm": float(width.max() * 1e3), "width_chamber_mm": float(chamber.max() * 1e3),
            "stroke_mm": float(np.ptp(rec[:, 2]) * 1e3), "trace": rec}


def approach(config: ModelConfig = ModelConfig(), k: int = 5, seed: int = 0, offset: float = 0.020, hold_s: float = 20.0) -> NDArray[np.float64]:
    """Closed loop, no noise: seg 3 bellow 1 commanded to its target from ``offset`` above and below
    (the other bellows held at the target posture), ``hold_s`` each; returns l(above) - l(below) (k,) [m]."""
    rng = np.random.default_rng(seed)
    plant = quiet_plant(config)
    # targets: equilibria of mid-range pressures, so that +-20 mm on one bellow stays inside its range
    p = random_pressures(rng, k, plant.geometry, 0.3, 0.6)
    targets, _ = equilibria(p, config, from_home=True)
    diff = np.empty(k)
    for j, q in enumerate(targets):
        ends = []
        for sign in (+1.0, -1.0):
            plant.reset()
            start = q.copy()
            start[SEG3_B1] += sign * offset
            plant.settle(start, hold_s)
            ends.append(plant.settle(q, hold_s).extra["q_true"][SEG3_B1])
        diff[j] = ends[0] - ends[1]
    return diff


def validate_hysteresis(quick: bool = False, seed: int = 0, out: Path | None = None) -> dict:
    """Loop widths at three sweep periods, their rate-independent fraction, and the approach test."""
    periods = (6, 60, 600)
    loops = {str(T): sweep_loop(float(T) if not quick or T < 600 else 120.0) for T in periods}
    app = approach(k=2 if quick else 5, seed=seed)
    no_hyst = {str(T): sweep_loop(float(T) if not quick or T < 600 else 120.0, ModelConfig().without("hysteresis"))["width_mm"] for T in periods}
    result = {
        "loop_mm": {T: loops[T]["width_mm"] for T in loops},
        "loop_vs_chamber_pressure_mm": {T: loops[T]["width_chamber_mm"] for T in loops},
        "rate_independent_fraction": loops["600"]["width_mm"] / loops["60"]["width_mm"],
        "approach_mm": float(app.mean() * 1e3),
        "approach_per_target_mm": (app * 1e3).round(4).tolist(),
        "stroke_mm": loops["600"]["stroke_mm"],
        "without_hysteresis": {"loop_mm": no_hyst},
        "protocol": "seg 3 bellow 1, set-point 0 -> 1.2 -> 0 bar triangular, other bellows 0 bar, open loop, "
        "no noise, second cycle; width = max over 5-95 % of p_max of descending - ascending length; approach: "
        "closed loop from +-20 mm, 20 s hold, no noise" + (" (quick: 120 s instead of 600 s)" if quick else ""),
    }
    if out is not None:
        result["plot"] = plots.hysteresis(loops, Path(out))
    return result


def rise_time(plant: TwinPlant, bellow: int, length: float, p_from: float, p_to: float, horizon: float = 3.0) -> float:
    """10-90 % time [s] of one chamber on a set-point step p_from -> p_to [bar], its bellow held at
    ``length`` [m] (a blocked actuator), through the plant's own valve and chamber model at its tick."""
    pneu, dt = plant.pneumatics, plant.controller.dt
    lengths = np.full(9, length)
    state = pneu.state(np.full(9, p_from), lengths)
    u = np.full(9, p_from)
    u[bellow] = p_to
    t, p = [0.0], [p_from]
    for k in range(int(round(horizon / dt))):
        state = pneu.step(state, u, lengths, dt)
        t.append((k + 1) * dt)
        p.append(float(pneu.gauge(state)[bellow]))
    p = np.array(p)
    frac = (p - p_from) / (p_to - p_from)
    t10 = np.interp(0.1, np.maximum.accumulate(frac), t)
    t90 = np.interp(0.9, np.maximum.accumulate(frac), t)
    return float(t90 - t10)


def validate_pneumatics(quick: bool = False, seed: int = 0, out: Path | None = None, model: ModelConfig | None = None) -> dict:
    """Chamber rise times on 0 <-> 1 bar steps, the bellow held at its compression stop or fully unfolded."""
    plant = quiet_plant(model or ModelConfig())
    seg = plant.config.params.segments[2]
    short, long_ = seg.stop_min, seg.stop_max[0]
    rise = {
        "fill_short": rise_time(plant, SEG3_B1, short, 0.0, 1.0),
        "fill_long": rise_time(plant, SEG3_B1, long_, 0.0, 1.0),
        "vent_short": rise_time(plant, SEG3_B1, short, 1.0, 0.0),
        "vent_long": rise_time(plant, SEG3_B1, long_, 1.0, 0.0),
    }
    # the free bellow (trunk moving): chamber pressure after a 0 -> 1 bar step of seg 3 bellow 1
    relaxed_state(plant)
    u = np.zeros(9)
    u[SEG3_B1] = 1.0
    free = [0.0]
    for _ in range(int(round(2.0 * plant.controller.params.rate_hz))):
        plant.hold_pressure(u, plant.controller.dt)
        free.append(float(plant.pressures[SEG3_B1]))
    free_arr = np.array(free)
    t = np.arange(len(free_arr)) * plant.controller.dt
    st = ChamberState(np.full(9, plant.pneumatics.params.p_atm + 0.5e5), plant.pneumatics.volume(np.full(9, 0.22)))
    result = {
        "rise_s": rise,
        "held_lengths_m": {"short": short, "long": long_},
        "free_fill_rise_s": float(np.interp(0.9, free_arr, t) - np.interp(0.1, free_arr, t)),
        "air_stiffness_N_per_m_at_0.5bar": float(plant.pneumatics.air_stiffness(st)[SEG3_B1]),
        "tick_s": plant.controller.dt,
        "protocol": "seg 3 bellow 1, set-point step 0 -> 1 bar (fill) and 1 -> 0 bar (vent), bellow held at its "
        "compression stop (short) or extension stop (long); 10-90 % of the chamber pressure",
    }
    return result


# ------------------------------------------------------------------------------------------------------
def cc_deviation(pressures: NDArray[np.float64], config: ModelConfig) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """|x_twin - f_cc(q_twin)| (k,) [m] at open-loop equilibria, with the readings q (k, 9) and palms (k, 3)."""
    q, x = equilibria(pressures, config)
    return np.linalg.norm(x - forward(q), axis=-1), q, x


def cc_deviation_at(targets: NDArray[np.float64], config: ModelConfig, hold_s: float = 20.0) -> NDArray[np.float64]:
    """|x - f_cc(q)| (k,) [m] of a variant driven by its length controller to the postures ``targets`` (k, 9)
    (noise-free, from home, in parallel): the same lengths for every variant, so only the lengths -> palm
    map differs."""
    plant = quiet_plant(config)
    q, x, _ = plant.settle_many(targets, hold_s)
    return np.linalg.norm(x - forward(q), axis=-1)


def uncertainty_band(output: str) -> dict:
    """``band_m``: [p05, p95] of ``output`` over the assumed parameters' ranges, from the shipped
    models/uncertainty.json (``bha validate uncertainty --plant twin --out DIR``: DIR/uncertainty_twin.json; its reduced protocol,
    whose nominal is ``band_nominal_m``); empty when the file is absent."""
    import json

    from bha import models

    path = models.path("uncertainty.json")
    if not path.is_file():
        return {}
    o = json.loads(path.read_text())["outputs"][output]
    return {"band_m": [o["p05"], o["p95"]], "band_nominal_m": o["nominal"], "band_source": "models/uncertainty.json"}


def validate_dyn_vs_kin(quick: bool = False, seed: int = 0, out: Path | None = None) -> dict:
    """Twin vs CC model at equilibrium: overall, gravity off, and each mechanism's share (switched off)."""
    rng = np.random.default_rng(seed)
    n = 10 if quick else 200
    pressures = random_pressures(rng, n)
    base = ModelConfig()
    err, q, x = cc_deviation(pressures, base)
    stats = lambda e: {"mean_m": float(e.mean()), "median_m": float(np.median(e)), "max_m": float(e.max())}  # noqa: E731
    # every variant at the default model's equilibrium lengths
    err_g = cc_deviation_at(q, replace(base, gravity=False))
    at_q = cc_deviation_at(q, base)
    contributions = {m: stats(cc_deviation_at(q, base.without(m))) for m in MECHANISMS}
    # the same with the sensors' noise (each potentiometer, then differenced; the marker)
    noise = NoiseParams()
    q_noisy = q + rng.normal(0.0, noise.length_noise, q.shape) @ DIFFERENCE.T
    x_noisy = x + rng.normal(0.0, noise.marker_noise, x.shape)
    theta = segment_bending(q)  # (n, 3) bending angle of each segment [rad]
    result = {
        "n": n,
        **stats(err),
        "gravity_off": stats(err_g),
        "contributions": {m: {"mean_m": v["mean_m"]} for m, v in contributions.items()},
        "contributions_detail": contributions,
        "default_at_same_lengths_m": stats(at_q),
        "share_m": {m: float(at_q.mean()) - v["mean_m"] for m, v in contributions.items()},
        "with_measurement_noise_mean_m": float(np.linalg.norm(x_noisy - forward(q_noisy), axis=-1).mean()),
        "paper_cc_vs_robot_m": 0.01,
        **uncertainty_band("dyn_vs_kin_mean_m"),
        "per_posture": {
            "error_m": err.round(6).tolist(),
            "bending_rad": theta.sum(axis=1).round(5).tolist(),
            "reach_m": np.linalg.norm(x, axis=1).round(5).tolist(),
            "gravity_off_error_m": err_g.round(6).tolist(),
        },
        "protocol": "random pressure set-points uniform in [0, 1] p_max, open loop, 20 s from the relaxed state; "
        "noise-free cable readings q and palm x; error |x - f_cc(q)|. gravity_off and contributions: the "
        "variant (gravity off, or that mechanism switched off) driven by its length controller to the same "
        "lengths q (20 s, noise-free); share_m = default at those lengths minus the variant",
    }
    if out is not None:
        result["plot"] = plots.dyn_vs_kin(np.degrees(theta.sum(axis=1)), np.linalg.norm(x, axis=1) * 100,
                                          {"gravity on": err * 1e3, "gravity off": err_g * 1e3}, 10.0, Path(out))
        atomic_savez(Path(out) / "twin_dyn_vs_kin.npz", pressures=pressures, q=q, x=x, error=err, error_gravity_off=err_g)
    return result


PHYSICS: dict[str, Callable[..., dict]] = {
    "rest": validate_rest,
    "hysteresis": validate_hysteresis,
    "pneumatics": validate_pneumatics,
    "dyn-vs-kin": validate_dyn_vs_kin,
}


def settle_times(plant: TwinPlant, targets: np.ndarray, horizon: float = 40.0) -> tuple[list[float], list[np.ndarray]]:
    """Steps of ``plant`` (closed loop, from where it is) to each of ``targets`` (n, 9) in turn: per step, the
    time [s] until the noise-free palm stays within 1 mm of where it ends (its mean over the last 2 s of
    the ``horizon``), and the palm traces."""
    period = plant.sample_period
    times, traces = [], []
    for q_star in targets:
        tr = np.array([plant.step(q_star).extra["x_true"] for _ in range(int(round(horizon / period)))])
        final = tr[-int(round(2.0 / period)) :].mean(axis=0)
        outside = np.nonzero(np.linalg.norm(tr - final, axis=1) > 1e-3)[0]
        times.append(0.0 if len(outside) == 0 else float((outside[-1] + 1) * period))
        traces.append(tr)
    return times, traces


def repeatability(plant: TwinPlant, postures: np.ndarray, rounds: int, rng: np.random.Generator) -> tuple[float, np.ndarray]:
    """The paper's D protocol on ``plant``: ``rounds`` random permutations of the P ``postures`` (P, 9), 20 s
    each; D = mean |x - mean_p| [m] and the palms (R, P, 3) (the measured effector, with its noise)."""
    P = len(postures)
    xs = np.zeros((rounds, P, 3))
    for r in range(rounds):
        for p in rng.permutation(P):
            xs[r, p] = plant.settle(postures[p], 20.0).x
    return float(np.linalg.norm(xs - xs.mean(axis=0), axis=-1).mean()), xs
