"""Learner testing under realistic delays (issue #5 item 4): sample rate x valve speed on the twin.

A preset of the generic sweep (bha.experiments.sweep.run_sweep; ``bha sweep delays``): each setting is one
goal-babbling run (``bha.experiments.babble.babble_trial``, Table II learner, same seed and grid for all) on
a TwinPlant with

* sample rate r: the learner's sample period 1/r (the paper's robot: 5 Hz, Sec. IV-A). A lower rate gives
  the length controller more time per sample, so the observed q_t, x_t are closer to equilibrium;
* valve slowdown k: the sonic conductance of every valve divided by k (``PneumaticParams.conductance``,
  bha.twin.pneumatics), so the chambers fill and vent k times slower (k = 1: the twin; its 10-90 %
  rise is 0.3-0.7 s, `bha validate pneumatics`), set through a ``ModelConfig`` variant.

Learning speed is measured per *sample* (the budget the learner spends) and, in the plot, also per
*simulated second* of robot time. Settings run on the sweep's backends (``--backend processes|ray``),
each with its own results subfolder, checkpoints and ``--resume``.

Output folder: the generic sweep's files (config.json, results.json/csv, report.md, a plot per
parameter), sweep.json (all curves and finals), table.md, final_vs_rate.png, curves.png, and
``rate<r>hz_valve<k>x/`` per setting (the run rows and the babble trial files).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from bha.experiments.babble import TrialConfig, plant_factory_for
from bha.experiments.engine.results import savefig_atomic


@dataclass(frozen=True)
class DelaySweepConfig:
    """The sweep grid and the trial protocol of every setting."""

    # [Hz] learner sample rates, each period a multiple of the twin's 40 ms controller tick; 5 Hz = paper, Sec. IV-A
    rates_hz: tuple[float, ...] = (1.25, 2.5, 5.0, 12.5)
    valve_slowdowns: tuple[float, ...] = (1.0, 4.0, 10.0)  # valve slowdown factors k (conductance / k); 1 = the twin
    samples: int = 10_000  # babbling samples per setting (the paper's full budget is 90 000)
    eval_every: int = 2_000  # evaluation interval [samples]
    settle_s: float = 20.0  # [s] hold time of each evaluation target, Sec. IV-A
    seed: int = 0  # trial seed (the same for every setting: differences come from rate and valves only)
    trials: int = 1  # trials per setting (seeds seed .. seed + trials - 1)
    heldout: int = 0  # held-out targets per trial (0 = none)
    babbling_rate: float = 0.05  # learning rate eta, Table II
    trial: TrialConfig = field(default_factory=lambda: TrialConfig(plant="twin", feedback=False))

    def __post_init__(self) -> None:
        for name in ("rates_hz", "valve_slowdowns"):
            vals = getattr(self, name)
            if not vals or not all(isinstance(v, (int, float)) and math.isfinite(v) and v > 0 for v in vals):
                raise ValueError(f"{name}: need a non-empty tuple of finite values > 0, got {vals!r}")
        from bha.experiments.engine.limits import COUNT_MAX, RUNS_MAX, check_int

        for name in ("samples", "eval_every", "trials"):
            check_int(name, getattr(self, name), 1, RUNS_MAX if name == "trials" else COUNT_MAX)
        if not (math.isfinite(self.settle_s) and self.settle_s > 0):
            raise ValueError(f"settle_s: need a finite hold time > 0 s, got {self.settle_s!r}")
        if int(self.heldout) != self.heldout or self.heldout < 0:
            raise ValueError(f"heldout: need an integer >= 0, got {self.heldout!r}")

    def trial_config(self, rate_hz: float) -> TrialConfig:
        """The babble trial of one setting (the valve speed lives in the plant factory)."""
        return replace(
            self.trial, plant="twin", samples=self.samples, eval_every=self.eval_every, settle_s=self.settle_s,
            seed=self.seed, trials=1, heldout=self.heldout, sample_rate_hz=float(rate_hz),
            babbling=replace(self.trial.babbling, rate=self.babbling_rate),
        )

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def paper(cls, **overrides: Any) -> "DelaySweepConfig":
        """4 rates x 3 valve speeds, one 10 000-sample trial each (the README's table)."""
        return cls(**overrides)

    @classmethod
    def quick(cls, **overrides: Any) -> "DelaySweepConfig":
        """Tiny sweep for tests: 2 rates x 2 valve speeds, 60 samples, 0.4 s evaluation holds."""
        return cls(**{**dict(rates_hz=(2.5, 12.5), valve_slowdowns=(1.0, 10.0), samples=60, eval_every=30, settle_s=0.4), **overrides})


def setting_name(rate_hz: float, valve_slowdown: float) -> str:
    return f"rate{rate_hz:g}hz_valve{valve_slowdown:g}x"


def _setting_factory(trial: TrialConfig, valve_slowdown: float):
    """The plant factory of a setting (as the sweep builds it from its parameters)."""
    from bha.experiments.sweep_params import apply

    return plant_factory_for(apply(trial, _params(trial.sample_rate_hz, valve_slowdown)))


def _params(rate_hz: float, valve_slowdown: float) -> tuple[tuple[str, float], ...]:
    """A setting as sweep parameters: the trial's rate and the valves' conductance / k."""
    from bha.twin.twin_params import default_params

    return (("trial.sample_rate_hz", float(rate_hz)), ("twin.params.pneumatics.conductance", default_params().pneumatics.conductance / float(valve_slowdown)))


def preset_runs(config: DelaySweepConfig) -> list:  # noqa: ANN201 - list[bha.experiments.sweep_runs.Run]
    """The generic sweep's runs of this preset: (rate, valve speed) x trials, in subfolders rate<r>hz_valve<k>x."""
    from bha.experiments.sweep_runs import make_runs

    settings = [(r, k) for r in config.rates_hz for k in config.valve_slowdowns]
    seeds = list(range(config.seed, config.seed + config.trials))
    return make_runs(config.trial_config(config.rates_hz[0]), [_params(r, k) for r, k in settings], seeds,
                     folders=[setting_name(r, k) for r, k in settings])


def summary(rate_hz: float, valve_slowdown: float, runs: list[dict[str, Any]]) -> dict[str, Any]:
    """One setting's row over its trials (failed runs, if any, left out and listed under ``errors``)."""
    ok = [r for r in runs if not r.get("error")]
    row: dict[str, Any] = {"rate_hz": rate_hz, "valve_slowdown": valve_slowdown}
    if ok:
        mean, median = np.array([r["mean_m"] for r in ok]), np.array([r["median_m"] for r in ok])  # (trials, evaluations)
        samples = list(ok[0]["samples"])
        row.update({
            "samples": samples,
            "robot_time_s": [s / rate_hz for s in samples],
            "mean_m": mean.mean(axis=0).tolist(),
            "median_m": median.mean(axis=0).tolist(),
            "final_mean_m": float(mean[:, -1].mean()),
            "final_mean_std_m": float(mean[:, -1].std()),
            "final_median_m": float(median[:, -1].mean()),
            "samples_to_5cm": _samples_to_reach(samples, mean.mean(axis=0), 0.05),
            "saturated_fraction": float(np.mean([r["saturated_fraction"] for r in ok])),
            "prototypes": int(np.mean([r["prototypes"] for r in ok])),
            "wall_s": float(sum(r["wall_s"] for r in ok)),
        })
    if len(ok) < len(runs):
        row["errors"] = [f"seed {r['seed']}: {r['error']}" for r in runs if r.get("error")]
    return row


def _samples_to_reach(samples: list[int], curve: np.ndarray, level: float) -> int | None:
    """First evaluated sample count at which the mean error is <= level (learning speed), or None."""
    for s, v in zip(samples, curve):
        if np.isfinite(v) and v <= level:
            return int(s)
    return None


def run_delay_sweep(
    config: DelaySweepConfig = DelaySweepConfig(),
    out: Path | None = None,
    workers: int | None = None,
    resume: bool = False,
    bar: bool = False,
    backend: str = "processes",
    address: str | None = None,
    runtime_env: dict[str, Any] | None = None,
) -> list[dict[str, Any]]:
    """Every (rate, valve speed, trial) through the generic sweep (bha.experiments.sweep.run_sweep: its
    results.json/csv, plots and report.md in ``out``); then this preset's sweep.json, table.md and plots.
    Returns one summary per setting. ``resume`` continues an interrupted sweep in ``out``.
    """
    from bha.io import atomic_write_json, atomic_write_text
    from bha.experiments.engine.results import to_jsonable
    from bha.experiments.sweep import run_sweep

    if resume and out is None:
        raise ValueError("resume: needs the results folder (out) of the sweep to resume")
    runs = preset_runs(config)
    names = [n for n, _ in runs[0].params]
    flat = run_sweep(runs, to_jsonable(config), names, out=out, backend=backend, workers=workers, address=address, resume=resume,
                     bar=bar, plant="twin", runtime_env=runtime_env)
    n = config.trials
    settings = [(r, k) for r in config.rates_hz for k in config.valve_slowdowns]
    rows = [summary(r, k, flat[i * n : (i + 1) * n]) for i, (r, k) in enumerate(settings)]
    if out is not None:
        out = Path(out)
        atomic_write_json(out / "sweep.json", {"config": to_jsonable(config), "settings": rows})
        done = [r for r in rows if "samples" in r]
        atomic_write_text(out / "table.md", sweep_table(done) + "\n")
        if done:
            plot_sweep(done, out)
    return rows


def sweep_table(rows: list[dict[str, Any]]) -> str:
    """Markdown table: one row per setting."""
    from bha.experiments.engine.results import markdown_table

    header = ["rate [Hz]", "valve slowdown", "samples", "robot time [min]", "final mean E^X [cm]", "final median [cm]",
              "samples to mean <= 5 cm", "saturated [%]", "prototypes"]
    body = [
        [f"{r['rate_hz']:g}", f"{r['valve_slowdown']:g}", r["samples"][-1], f"{r['robot_time_s'][-1] / 60:.1f}",
         f"{r['final_mean_m'] * 100:.2f}", f"{r['final_median_m'] * 100:.2f}",
         "-" if r["samples_to_5cm"] is None else r["samples_to_5cm"], f"{r['saturated_fraction'] * 100:.1f}", r["prototypes"]]
        for r in rows
    ]
    return markdown_table(header, body)


def plot_sweep(rows: list[dict[str, Any]], out: Path) -> None:
    """final_vs_rate.png (final mean E^X vs rate, one line per valve speed) and curves.png (per setting)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    slowdowns = sorted({r["valve_slowdown"] for r in rows})
    fig, ax = plt.subplots(figsize=(5.5, 4))
    for k_v in slowdowns:
        rr = sorted((r for r in rows if r["valve_slowdown"] == k_v), key=lambda r: r["rate_hz"])
        ax.plot([r["rate_hz"] for r in rr], [r["final_mean_m"] * 100 for r in rr], "-o", label=f"valves {k_v:g}x slower")
    ax.set_xscale("log")
    ax.set_xlabel("sample rate [Hz]")
    ax.set_ylabel(f"final mean $E^X$ [cm] after {rows[0]['samples'][-1]} samples")
    ax.set_title("Twin: learning under delays")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    savefig_atomic(fig, out / "final_vs_rate.png", dpi=110)
    plt.close(fig)

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2))
    cmap = plt.get_cmap("viridis")
    rates = sorted({r["rate_hz"] for r in rows})
    styles = ["-", "--", ":", "-."]
    for r in rows:
        c = cmap(rates.index(r["rate_hz"]) / max(1, len(rates) - 1))
        ls = styles[slowdowns.index(r["valve_slowdown"]) % len(styles)]
        lab = f"{r['rate_hz']:g} Hz, valves {r['valve_slowdown']:g}x"
        axes[0].plot(r["samples"], np.array(r["mean_m"]) * 100, ls, color=c, marker="o", ms=3, label=lab)
        axes[1].plot(np.array(r["robot_time_s"]) / 60, np.array(r["mean_m"]) * 100, ls, color=c, marker="o", ms=3, label=lab)
    axes[0].set_xlabel("samples t")
    axes[1].set_xlabel("robot time [min]")
    for a in axes:
        a.set_yscale("log")
        a.set_ylabel("mean $E^X$ [cm]")
        a.grid(True, which="both", alpha=0.3)
    axes[0].set_title("learning curve per sample")
    axes[1].set_title("learning curve per robot time")
    axes[1].legend(fontsize=7, ncol=2)
    fig.tight_layout()
    savefig_atomic(fig, out / "curves.png", dpi=110)
    plt.close(fig)
