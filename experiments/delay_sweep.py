"""Learner testing under realistic delays: sample rate x valve speed on the twin.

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
            "trials": len(ok),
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
        from bha.experiments.report_html import write_html

        write_html(out)  # the generic sweep's page, now with this preset's figures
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


def plot_sweep(rows: list[dict[str, Any]], out: Path, learner: str = "paper's learner (LLM, Table II)") -> None:
    """final_vs_rate.png (final mean E^X vs rate, one line per valve speed, ± 1 std over the trials) and
    curves.png (mean E^X per setting against samples and against robot time)."""
    from bha.experiments import plots as P
    from bha.experiments.babble_plots import PAPER_FINAL_MEAN_CM

    run = P.run_name(out)
    slowdowns = sorted({r["valve_slowdown"] for r in rows})
    fig, ax = P.figure(1, title=P.run_title(f"Learning under delays: final error after {P.plain(rows[0]['samples'][-1])} samples",
                                            "twin", learner, run), panel=(6.2, 4.2))
    ax = ax[0, 0]
    for k, k_v in enumerate(slowdowns):
        rr = sorted((r for r in rows if r["valve_slowdown"] == k_v), key=lambda r: r["rate_hz"])
        std = [100 * r.get("final_mean_std_m", 0.0) for r in rr]
        ax.errorbar([r["rate_hz"] for r in rr], [r["final_mean_m"] * 100 for r in rr], yerr=std, marker="o", capsize=3,
                    color=P.colour(k), label=f"valves {k_v:g}x slower (\u00b1 1 std over {rr[0]['trials']} trials)")
    P.reference(ax, PAPER_FINAL_MEAN_CM, f"paper: {PAPER_FINAL_MEAN_CM} cm at 5 Hz, T = 90 000")
    ax.set_xlabel("sample rate [Hz]")
    P.plain_ticks(ax, "x", log=True)
    P.error_axis(ax, "final mean $E^X$ [cm]")
    P.legend(ax)
    P.save(fig, out, "final_vs_rate.png")

    fig, axes = P.figure(2, title=P.run_title("Learning under delays: mean error on X*", "twin", learner, run), panel=(6.0, 4.2), sharey=True)
    rates = sorted({r["rate_hz"] for r in rows})
    styles = ["-", "--", ":", "-."]
    for r in rows:
        c = P.colour(rates.index(r["rate_hz"]))
        ls = styles[slowdowns.index(r["valve_slowdown"]) % len(styles)]
        lab = f"{r['rate_hz']:g} Hz, valves {r['valve_slowdown']:g}x slower"
        P.curve(axes[0, 0], r["samples"], np.array(r["mean_m"]) * 100, label=lab, color=c, linestyle=ls)
        P.curve(axes[0, 1], np.array(r["robot_time_s"]) / 60, np.array(r["mean_m"]) * 100, label=lab, color=c, linestyle=ls)
    P.samples_axis(axes[0, 0])
    axes[0, 1].set_xlabel("robot time [min]")
    P.plain_ticks(axes[0, 1], "x")
    for a, t in zip(axes[0], ("per sample", "per robot time")):
        P.error_axis(a, "mean $E^X$ [cm]")
        a.set_title(t, fontsize=9)
        P.legend(a, ncol=2 if len(rows) > 4 else 1)
    P.save(fig, out, "curves.png")
