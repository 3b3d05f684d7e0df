"""The outputs of a nonstationary run (Figs. 10a, 10b, 11): the paper's claims checked on the trial means,
the summary, the figure, the results folder and its report; recovery of an interrupted run from its
finished trials or from its progress log."""

from __future__ import annotations

import json
import re
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from bha.experiments.engine.run_folder import config_part
from bha.experiments.nonstationary import PLANTS, TITLES, NonstationaryConfig
from bha.io import atomic_savez, atomic_write_json
from bha.learning.goal_babbling import BabblingConfig
from bha.learning.workspace import GridSpec


# ---- claims ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Claim:
    text: str
    met: bool | None
    detail: str


def _stat(trials: list[dict], branch: str, key: str, at: int) -> float:
    """Mean over trials of curve ``key`` of ``branch`` at evaluation index ``at``."""
    return float(np.mean([t[branch][key][at] for t in trials]))


def claims(config: NonstationaryConfig, trials: list[dict]) -> list[Claim]:
    """The paper's statements about this experiment, checked on the trial means."""
    samples = trials[0]["samples"]
    i_s, i_T = samples.index(config.onset), len(samples) - 1
    on_mean, off_mean = _stat(trials, "on", "mean", i_T), _stat(trials, "off", "mean", i_T)
    on_max, off_max = _stat(trials, "on", "max", i_T), _stat(trials, "off", "max", i_T)
    on_med, off_med = _stat(trials, "on", "median", i_T), _stat(trials, "off", "median", i_T)
    at_s_mean, at_s_med = _stat(trials, "on", "mean", i_s), _stat(trials, "on", "median", i_s)
    init_mean = _stat(trials, "on", "mean", 0)
    cm = lambda v: f"{v * 100:.2f} cm"  # noqa: E731
    out = [
        Claim("learning on beats learning off at T in the mean error", on_mean < off_mean, f"on {cm(on_mean)} vs off {cm(off_mean)}"),
        Claim("learning on beats learning off at T in the max error", on_max < off_max, f"on {cm(on_max)} vs off {cm(off_max)}"),
    ]
    if config.experiment == "fig10a":
        out.append(Claim("ongoing learning reduces the mean error after the onset (mean at T < mean at T_s)", on_mean < at_s_mean, f"{cm(on_mean)} at T vs {cm(at_s_mean)} at T_s"))
        out.append(Claim("learning off: the error increases after T_s (mean at T > mean at T_s)", off_mean > at_s_mean, f"{cm(off_mean)} at T vs {cm(at_s_mean)} at T_s"))
    elif config.experiment == "fig10b":
        out.append(Claim("learning on approximately stabilises the error (mean at T < 1.5 x mean at T_s)", on_mean < 1.5 * at_s_mean, f"{cm(on_mean)} at T vs {cm(at_s_mean)} at T_s"))
        out.append(Claim("learning off: the error increases significantly (off mean at T > 2 x mean at T_s)", off_mean > 2 * at_s_mean, f"{cm(off_mean)} at T vs {cm(at_s_mean)} at T_s; paper: 8-10 cm"))
        if config.drift_units == "cm":
            lo, hi = fig10b_band(len(trials))
            out.append(Claim(f"learning off at T in the band of a {len(trials)}-trial mean of the cm reading ({lo * 100:.0f}-{hi * 100:.0f} cm)",
                             lo <= off_mean <= hi, f"{cm(off_mean)} over {len(trials)} trial(s); paper: 8-10 cm"))
    else:
        out.append(Claim("growth with learning off degrades toward the initial error (off mean at T >= 50 % of the t = 0 error)", off_mean >= 0.5 * init_mean, f"off {cm(off_mean)} at T vs {cm(init_mean)} at t = 0"))
        out.append(Claim("learning on: the median error decreases during growth (median at T < median at T_s)", on_med < at_s_med, f"{cm(on_med)} at T vs {cm(at_s_med)} at T_s"))
    out.append(Claim("(info) median at T, on vs off", None, f"on {cm(on_med)} vs off {cm(off_med)}"))
    return out


def fig10b_band(trials: int) -> tuple[float, float]:
    """[m] where the mean of learning off at T over ``trials`` trials of Fig. 10b's cm reading lies when the model
    is right: 5-15 cm for fewer than 15 trials (one seed's 3), 7-13 cm from 15 (5 seeds x 3). Learning off at T
    is 10.5 +- 3.7 cm per trial over 3 x 40 drift draws (python -m studies.drift_readings, learning/README.md),
    so a 3-trial mean has a spread of 2.2 cm (the paper's 8-10 cm holds for about a quarter of the seeds) and a
    15-trial mean of 1.0 cm; each band is wider than 2 of these spreads around 10.5 cm."""
    return (0.07, 0.13) if trials >= 15 else (0.05, 0.15)


def summary(config: NonstationaryConfig, trials: list[dict]) -> dict[str, Any]:
    samples = trials[0]["samples"]
    i_s, i_T = samples.index(config.onset), len(samples) - 1
    res: dict[str, Any] = {}
    for branch in ("on", "off"):
        for key in ("mean", "median", "max"):
            v = [t[branch][key][i_T] for t in trials]
            res[f"{branch}_{key}_at_T_m"] = {"mean": float(np.mean(v)), "min": float(np.min(v)), "max": float(np.max(v)), "per_trial": v}
    for key in ("mean", "median", "max"):
        res[f"{key}_at_Ts_m"] = float(np.mean([t["on"][key][i_s] for t in trials]))
        res[f"{key}_at_0_m"] = float(np.mean([t["on"][key][0] for t in trials]))
    res["wall_s"] = [t["wall_s"] for t in trials]
    res["trials"], res["seeds"] = len(trials), [t["seed"] for t in trials]
    other = [t["off_other_reading"] for t in trials if "off_other_reading" in t]
    if other and len(other) == len(trials):
        v = [o["mean_m"] for o in other]
        res["off_mean_at_T_other_reading_m"] = {"units": other[0]["units"], "mean": float(np.mean(v)), "min": float(np.min(v)),
                                                "max": float(np.max(v)), "per_trial": v}
    return res


# ---- outputs ---------------------------------------------------------------------------------------------
def plot(config: NonstationaryConfig, trials: list[dict], path: Path) -> None:
    """Fig. 10/11 style: mean, median, max of E^X over the targets vs t, learning on vs off (mean over
    the trials with a ± 1 std band), the onset T_s marked; shared axes."""
    from bha.experiments import plots as P
    from bha.experiments.babble_report import learner_name

    s = np.array(trials[0]["samples"])
    title = P.run_title(TITLES[config.experiment], config.plant, learner_name(asdict(config.babbling)), P.run_name(path.parent))
    fig, ax = P.figure(3, title=title, panel=(4.4, 3.8), sharex=True, sharey=True)
    scaled = "(1/γ) " if config.experiment == "fig11" else ""
    for a, key in zip(ax[0], ("mean", "median", "max")):
        for branch, colour in (("on", P.BLUE), ("off", P.VERMILLION)):
            v = np.array([t[branch][key] for t in trials], dtype=float) * 100
            label = f"learning {branch}" + (f" (mean of {len(v)} trials)" if len(v) > 1 else "")
            P.curve(a, s, v.mean(axis=0), label=label, color=colour)
            if len(v) > 1:
                P.band(a, s, v.mean(axis=0), v.std(axis=0), n=len(v), color=colour, what="trials", label=branch == "on")
        P.reference(a, config.onset, f"onset T_s = {P.plain(config.onset)}", vertical=True)
        if config.experiment == "fig10b" and key == "mean":
            a.axhspan(8.0, 10.0, color=P.VERMILLION, alpha=0.08, label="paper: learning off at T, 8-10 cm")
        a.set_title(f"{key} over the K targets", fontsize=9)
        P.samples_axis(a)
        P.error_axis(a, f"{scaled}{key} $E^X$ [cm]")
        P.legend(a)
    P.save(fig, path.parent, path.name)


def claims_table(rows: dict[str, list[Claim]]) -> str:
    """Markdown table: claim x plant."""
    plants = list(rows)
    lines = ["| claim | " + " | ".join(plants) + " |", "|---|" + "---|" * len(plants)]
    for k, c in enumerate(rows[plants[0]]):
        cells = []
        for p in plants:
            ck = rows[p][k]
            mark = "info" if ck.met is None else ("met" if ck.met else "MISSED")
            cells.append(f"{mark}: {ck.detail}")
        lines.append(f"| {c.text} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write_results(config: NonstationaryConfig, trials: list[dict], grid: GridSpec, out: Path) -> dict[str, Any]:
    from bha.experiments.engine.run_folder import write_run_config
    from bha.experiments.nonstationary import run_inputs

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_run_config(out, config.to_dict(), "nonstationary", run_inputs(config))
    atomic_write_json(out / "grid.json", grid.to_dict())
    arrays: dict[str, np.ndarray] = {"samples": np.array(trials[0]["samples"]), "gamma": np.array(trials[0]["gamma"]), "seeds": np.array([t["seed"] for t in trials])}
    for branch in ("on", "off"):
        for key in ("mean", "median", "max", "errors", "failure_corr"):
            if all(key in t[branch] for t in trials):  # trials recovered from a log have no per-target errors
                arrays[f"{branch}_{key}"] = np.array([t[branch][key] for t in trials], dtype=np.float64)
    atomic_savez(out / "curves.npz", **arrays)
    cl = claims(config, trials)
    metrics = {
        "experiment": config.experiment,
        "plant": config.plant,
        "summary": summary(config, trials),
        "claims": [asdict(c) for c in cl],
        "trials": [{k: v for k, v in t.items() if k not in ("on", "off")} | {b: {k: v for k, v in t[b].items() if k != "errors"} for b in ("on", "off")} for t in trials],
    }
    atomic_write_json(out / "metrics.json", metrics)
    from bha.experiments.report_html import write_reports

    plot(config, trials, out / f"{config.experiment}.png")
    write_reports(out, report_md(config.experiment, {config.plant: (config, trials)}))
    return metrics


def report_md(experiment: str, runs: dict[str, tuple[NonstationaryConfig, list[dict]]], nested: bool = False) -> str:
    """The report of one experiment over the plants it ran on (``nested``: plots in <plant>/ folders)."""
    lines = [f"# {TITLES[experiment]}", ""]
    for plant, (cfg, trials) in runs.items():
        sm = summary(cfg, trials)
        lines += [
            f"## {plant} plant",
            "",
            f"T = {cfg.samples}, T_s = {cfg.onset}, evaluations every {cfg.eval_every}, {len(trials)} trial(s), seeds "
            f"{[t['seed'] for t in trials]}, condition applied every {cfg.condition_every} sample(s).",
            "",
            "| at T (mean over trials) | mean E^X | median E^X | max E^X |",
            "|---|---|---|---|",
        ]
        for branch in ("on", "off"):
            lines.append(f"| learning {branch} | " + " | ".join(f"{sm[f'{branch}_{k}_at_T_m']['mean'] * 100:.2f} cm" for k in ("mean", "median", "max")) + " |")
        lines.append("| (t = T_s) | " + " | ".join(f"{sm[f'{k}_at_Ts_m'] * 100:.2f} cm" for k in ("mean", "median", "max")) + " |")
        lines.append("| (t = 0) | " + " | ".join(f"{sm[f'{k}_at_0_m'] * 100:.2f} cm" for k in ("mean", "median", "max")) + " |")
        if "off_mean_at_T_other_reading_m" in sm:
            o = sm["off_mean_at_T_other_reading_m"]
            lines.append(f"| learning off, drift read in {o['units']} (the same draws) | {o['mean'] * 100:.2f} cm | | |")
        lines += ["", f"![{experiment} {plant}]({plant}/{experiment}.png)" if nested else f"![{experiment}]({experiment}.png)", ""]
    lines += ["## The paper's claims", "", claims_table({p: claims(c, t) for p, (c, t) in runs.items()}), ""]
    if experiment == "fig11":
        lines += ["Errors are normalised, (1/gamma) E^X, and the targets are gamma X* (Sec. V-C).", ""]
    return "\n".join(lines)


def finish_from_trials(out: Path) -> dict[str, Any]:
    """Write the results of ``out`` from its finished trials (``out``/trials/trial_<i>.json), e.g. after
    an interrupted run; the report then covers only the trials that finished (config.trials is updated)."""
    out = Path(out)
    try:
        d = config_part(json.loads((out / "config.json").read_text()))
        grid = GridSpec.from_dict(json.loads((out / "grid.json").read_text()))
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"out: {out} has no config.json/grid.json of a nonstationary run ({exc})") from None
    files = sorted((out / "trials").glob("trial_*.json"))
    if not files:
        raise ValueError(f"out: no finished trials under {out / 'trials'}")
    trials = [json.loads(f.read_text()) for f in files]
    d["babbling"] = BabblingConfig(**d["babbling"])
    config = replace(NonstationaryConfig(**d), trials=len(trials), seeds=1)
    return write_results(config, trials, grid, out)


def load_run(folder: Path) -> tuple[NonstationaryConfig, list[dict]]:
    """Read back a results folder written by :func:`write_results` (config.json, curves.npz, metrics.json)."""
    folder = Path(folder)
    try:
        d = config_part(json.loads((folder / "config.json").read_text()))
        metrics = json.loads((folder / "metrics.json").read_text())
        curves = np.load(folder / "curves.npz", allow_pickle=False)
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"folder: {folder} is not a complete nonstationary results folder ({exc})") from None
    d["babbling"] = BabblingConfig(**d["babbling"])
    cfg = NonstationaryConfig(**d)
    trials = []
    for i, seed in enumerate(curves["seeds"].tolist()):
        t: dict[str, Any] = {"index": i, "seed": seed, "samples": curves["samples"].tolist(), "gamma": curves["gamma"].tolist(),
                             "wall_s": metrics["trials"][i].get("wall_s", float("nan"))}
        for b in ("on", "off"):
            t[b] = {k: curves[f"{b}_{k}"][i].tolist() for k in ("mean", "median", "max", "failure_corr") if f"{b}_{k}" in curves}
        if "off_other_reading" in metrics["trials"][i]:
            t["off_other_reading"] = metrics["trials"][i]["off_other_reading"]
        trials.append(t)
    return cfg, trials


def combine_reports(out: Path) -> str:
    """Write ``out``/report.md over the plant folders ``out``/cc and ``out``/twin that exist."""
    out = Path(out)
    runs = {p: load_run(out / p) for p in PLANTS if (out / p / "curves.npz").is_file()}
    if not runs:
        raise ValueError(f"out: no plant results under {out}")
    experiments = {c.experiment for c, _ in runs.values()}
    if len(experiments) != 1:
        raise ValueError(f"out: mixed experiments {sorted(experiments)} under {out}")
    from bha.experiments.report_html import write_reports

    text = report_md(experiments.pop(), runs, nested=True)
    atomic_write_json(out / "metrics.json", {p: {"summary": summary(c, t), "claims": [asdict(k) for k in claims(c, t)]} for p, (c, t) in runs.items()})
    write_reports(out, text)
    return text


_LOG_LINE = re.compile(
    r"^(?P<exp>\S+) (?P<plant>\S+) trial (?P<i>\d+) seed (?P<seed>\d+) (?P<branch>on|off) t=(?P<t>\d+): "
    r"mean (?P<mean>[\d.]+) cm, median (?P<median>[\d.]+) cm, max (?P<max>[\d.]+) cm \(gamma (?P<gamma>[\d.]+)\)$"
)


def trials_from_log(path: Path, config: NonstationaryConfig, complete_only: bool = True) -> list[dict]:
    """Recover the curves (mean/median/max, no per-target errors) of the trials a run's progress log
    printed (``nonstationary_trial(progress=True)`` lines, 2-decimal cm), e.g. of a run stopped before its last
    trial ended. ``complete_only``: keep only trials whose both branches reached T."""
    per: dict[int, dict[str, Any]] = {}
    for line in Path(path).read_text().splitlines():
        m = _LOG_LINE.match(line.strip())
        if not m or m["exp"] != config.experiment or m["plant"] != config.plant:
            continue
        t = per.setdefault(int(m["i"]), {"index": int(m["i"]), "seed": int(m["seed"]), "gamma": {}, "wall_s": float("nan"),
                                          "on": {}, "off": {}})
        t["gamma"][int(m["t"])] = float(m["gamma"])
        for k in ("mean", "median", "max"):
            t[m["branch"]].setdefault(k, {})[int(m["t"])] = float(m[k]) / 100.0
    points = config.eval_points()
    out = []
    for i in sorted(per):
        t = per[i]
        on, off = t["on"].get("mean", {}), t["off"].get("mean", {})
        if complete_only and not (set(points) <= set(on) and set(points[points.index(config.onset) + 1 :]) <= set(off)):
            continue
        t["samples"] = [p for p in points if p in on]
        t["gamma"] = [t["gamma"][p] for p in t["samples"]]
        for k in ("mean", "median", "max"):
            t["off"][k] = {**{p: v for p, v in t["on"][k].items() if p <= config.onset}, **t["off"].get(k, {})}
            for b in ("on", "off"):
                t[b][k] = [t[b][k][p] for p in t["samples"]]
        out.append(t)
    if not out:
        raise ValueError(f"path: no complete {config.experiment} {config.plant} trials in {path}")
    return out
