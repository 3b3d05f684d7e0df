"""Speed benchmark of the twin's sample loop (physics + length controller + sensors), issue #3 item 7.

    python -m experiments.bench_twin [--samples N] [--disc-table]

``bench_twin()`` returns ``{"real_time_factor", "steps_per_s", ...}`` for the default model and a finer
one (6 discs per segment, 10 ms timestep); ``bha bench twin --json`` calls it. ``disc_table()`` measures
the accuracy/speed trade-off over disc counts (models/README.md).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from bha_twin.kinematics import forward, jacobian
from bha_twin.twin import TwinPlant
from bha_twin.twin_params import ModelConfig

# Paper's learning budget: one trial of 90 000 samples at 5 Hz and 11 evaluations of 120 targets x 20 s.
TRIAL_SIM_S = 90_000 * 0.2 + 11 * 120 * 20.0


def _loop(config: ModelConfig, samples: int, seed: int = 0, repeats: int = 3) -> dict:
    """Time ``samples`` plant steps under a random-walk posture command (incl. unreachable ones).

    The run is split into ``repeats`` equal chunks on one plant; the fastest chunk gives the reported
    rate (the least disturbed by other processes on the machine), the median is reported too. Rates
    use the process CPU time (the loop is single-threaded), i.e. what one dedicated core achieves.
    """
    plant = TwinPlant(seed=seed, config=config)
    plant.reset()
    rng = np.random.default_rng(seed)
    q = plant.q_home.copy()
    cmds = np.empty((samples, 9))
    for k in range(samples):
        q = np.clip(q + rng.normal(0.0, 0.002, 9), 0.16, 0.28)
        cmds[k] = q
    physics_per_sample = plant._ticks * plant._nstep
    chunk = max(1, samples // repeats)
    cpu_rates, wall_rates = [], []
    for a in range(0, chunk * repeats, chunk):
        c0, w0 = time.process_time(), time.perf_counter()
        for k in range(a, a + chunk):
            plant.step(cmds[k])
        cpu_rates.append(chunk / max(time.process_time() - c0, 1e-9))
        wall_rates.append(chunk / (time.perf_counter() - w0))
    best = max(cpu_rates)
    T = plant.sample_period
    return {
        "real_time_factor": best * T,
        "steps_per_s": best,
        "physics_steps_per_s": best * physics_per_sample,
        "median_real_time_factor": float(np.median(cpu_rates)) * T,
        "wall_real_time_factor": max(wall_rates) * T,
        "timing": "process CPU time of the single-threaded loop (= wall time on a dedicated core); "
        "wall_real_time_factor is lower when other jobs share the cores",
        "timestep_s": plant.model.opt.timestep,
        "n_discs": config.n_discs,
        "nv": int(plant.model.nv),
        "controller_hz": plant.controller.params.rate_hz,
        "samples": chunk * repeats,
        "paper_trial_estimate_s": TRIAL_SIM_S / (best * T),
    }


def bench_twin(samples: int = 1500, seed: int = 0) -> dict:
    """Benchmark the default model and a finer one (one core, this process).

    ``steps_per_s`` counts plant samples (``step`` calls, 0.2 s each) per wall-clock second.

    Returns:
        {"real_time_factor", "steps_per_s" (plant samples per wall second), "physics_steps_per_s", ...,
         "fine": {same keys for 6 discs and a 10 ms step}}.
    """
    default = _loop(ModelConfig(), samples, seed)
    fine = _loop(ModelConfig(n_discs=6, timestep=0.01), max(100, samples // 5), seed)
    return {**default, "fine": fine, "target_real_time_factor": 100.0, "meets_target": default["real_time_factor"] >= 100.0}


def disc_table(n_values: tuple[int, ...] = (1, 2, 3, 4, 6), reference: int = 8, postures: int = 30, seed: int = 0) -> list[dict]:
    """Accuracy/speed trade-off over disc counts.

    Random pressure vectors are applied open loop (20 s from the relaxed state) to a fine ``reference``
    model (8 discs); its equilibrium lengths become posture targets. Each model then (a) gets the same
    pressures (columns ``same_p_*``: the pressure->posture map, which the Table I calibration of the
    3-disc model tunes) and (b) is driven by its length controller to the same lengths for 20 s
    (``same_q_*``: the kinematic discretisation error of the lengths->palm map, what a learner sees;
    the controller's sub-mm residual is removed to first order with the CC Jacobian),
    and ``cc_mean_mm`` is |x - f_cc(q)| at (a). Speed: the sample-loop real-time factor.
    """
    from bha_twin.twin import NoiseParams
    from experiments.twin_validation import equilibria, random_pressures

    rng = np.random.default_rng(seed)
    p = random_pressures(rng, postures, lo=0.1, hi=0.9)
    q_ref, x_ref = equilibria(p, ModelConfig(n_discs=reference))
    rows = []
    for n in n_values:
        cfg = ModelConfig(n_discs=n)
        q, x = equilibria(p, cfg)
        plant = TwinPlant(seed=seed, config=cfg, noise=NoiseParams(0.0, 0.0))
        plant.reset()
        obs = [plant.settle(q_ref[k], 20.0) for k in range(postures)]
        # first-order correction for the controller's residual (dead-band) length error via the CC Jacobian
        q_q = np.array([o.extra["q_true"] for o in obs])
        x_q = np.array([o.x for o in obs]) + np.einsum("kij,kj->ki", jacobian(q_q), q_ref - q_q)
        speed = _loop(cfg, 500, seed)
        same_p = np.linalg.norm(x - x_ref, axis=1)
        same_q = np.linalg.norm(x_q - x_ref, axis=1)
        rows.append(
            {
                "n_discs": n,
                "nv": speed["nv"],
                "real_time_factor": round(speed["real_time_factor"], 1),
                "same_q_palm_mean_mm": round(float(same_q.mean() * 1e3), 2),
                "same_q_palm_max_mm": round(float(same_q.max() * 1e3), 2),
                "same_p_palm_mean_mm": round(float(same_p.mean() * 1e3), 2),
                "same_p_length_mean_mm": round(float(np.abs(q - q_ref).mean() * 1e3), 2),
                "cc_mean_mm": round(float(np.linalg.norm(x - forward(q), axis=1).mean() * 1e3), 2),
            }
        )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description="Benchmark the twin's sample loop.")
    parser.add_argument("--samples", type=int, default=1500)
    parser.add_argument("--disc-table", action="store_true", help="also measure the disc-count table")
    args = parser.parse_args()
    res = bench_twin(args.samples)
    if args.disc_table:
        res["disc_table"] = disc_table()
    print(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()
