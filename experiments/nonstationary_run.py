"""Running the nonstationary experiments: all trials of one plant in parallel with their results folder
(:func:`run_experiment`), and one experiment on one or both plants with a report over them
(:class:`NonstationaryRun`, :func:`run_named`: ``bha nonstationary NAME``, ``bha reproduce NAME``)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any, Callable

from bha.experiments.nonstationary import EXPERIMENTS, PLANTS, NonstationaryConfig, default_grid, nonstationary_trial, run_inputs
from bha.experiments.nonstationary_report import claims, report_md, summary, write_results
from bha.experiments.engine.run_folder import run_lock, write_run_config
from bha.io import atomic_write_json
from bha.learning.workspace import GridSpec


def run_experiment(
    config: NonstationaryConfig, out: Path | None = None, grid: GridSpec | None = None, progress: bool | Callable[[str], None] = False
) -> tuple[list[dict], dict[str, Any] | None]:
    """All trials of ``config`` in parallel (explicit per-trial seeds); writes ``out`` if given."""
    from bha.experiments.engine.parallel import run_parallel

    if not config.targets:  # config.json names the targets file used
        from bha.experiments.babble import TrialConfig, targets_file

        config = replace(config, targets=str(targets_file(TrialConfig())))
    grid = grid or default_grid(config)
    seeds = config.trial_seed_list()
    if out is None:
        return run_parallel(_run_and_save, [(config, i, s, grid.to_dict(), progress, None) for i, s in enumerate(seeds)], workers=config.workers), None
    with run_lock(out):  # one writer per run folder, its workers included
        write_run_config(out, config.to_dict(), "nonstationary", run_inputs(config))
        atomic_write_json(Path(out) / "grid.json", grid.to_dict())
        tasks = [(config, i, s, grid.to_dict(), progress, str(Path(out) / "trials")) for i, s in enumerate(seeds)]
        trials = run_parallel(_run_and_save, tasks, workers=config.workers)
        return trials, write_results(config, trials, grid, out)


def _run_and_save(config: NonstationaryConfig, index: int, seed: int, grid: dict[str, Any], progress: bool | Callable[[str], None], folder: str | None) -> dict[str, Any]:
    """:func:`nonstationary_trial`, and the trial written to ``folder``/trial_<index>.json as soon as it ends."""
    res = nonstationary_trial(config, index, seed, grid, progress)
    if folder is not None:
        atomic_write_json(Path(folder) / f"trial_{index}.json", res)
    return res


NAMES = (*EXPERIMENTS, "table1-drift")


SAMPLE_PERIOD_S = 0.2  # [s] both plants' default (5 Hz, Sec. IV-A)


@dataclass(frozen=True)
class NonstationaryRun:
    """One experiment into ``out``: Figs. 10a/10b/11 on each plant of ``configs`` (``out``/<plant>/, a
    report over them in ``out``), or the Table I drift (``table1``, into ``out``)."""

    name: str
    out: Path
    configs: tuple[NonstationaryConfig, ...] = ()
    table1: Any = None  # bha.experiments.table1_drift.Table1DriftConfig

    def __post_init__(self) -> None:
        if self.name not in NAMES:
            raise ValueError(f"name: choose one of {', '.join(NAMES)}, got {self.name!r}")
        if (self.name == "table1-drift") != (self.table1 is not None) or (self.name != "table1-drift") == (not self.configs):
            raise ValueError(f"{self.name}: needs {'a Table I drift config' if self.name == 'table1-drift' else 'one config per plant'}")

    @property
    def plants(self) -> tuple[str, ...]:
        return ("twin",) if self.table1 is not None else tuple(c.plant for c in self.configs)

    def stages(self) -> list[tuple[str, float]]:
        """(stage name, estimated wall time [s]) per plant, for a progress bar."""
        return [(f"{self.name}: {p}", estimate_s(self, p)) for p in self.plants]


def run_preset(name: str, out: Path, plants: tuple[str, ...] = PLANTS, quick: bool = False, samples: int | None = None,
               **overrides: Any) -> NonstationaryRun:
    """The run of ``name`` on ``plants``: the paper's sizes, :func:`quick`, or :func:`scaled` to ``samples``;
    ``overrides`` are config fields (seed, seeds, trials, eval_every, workers, drift_units, targets). The Table I
    drift takes ``samples`` (default 90 000, quick 1500, with accelerated ageing) and ``seed``."""
    if name == "table1-drift":
        from bha.experiments.table1_drift import Table1DriftConfig

        n = samples if samples is not None else (1500 if quick else 90_000)
        return NonstationaryRun(name, Path(out), table1=Table1DriftConfig(samples=n, seed=int(overrides.get("seed", 0))))
    kw = {k: v for k, v in overrides.items() if v is not None}
    twin_params = kw.pop("twin_params", "")

    def own(p: str) -> dict[str, Any]:  # the parameter file is the twin's alone (--plant both: the CC run is as ever)
        return {**kw, "twin_params": twin_params} if p == "twin" and twin_params else kw

    if samples is not None:
        configs = tuple(NonstationaryConfig.scaled(name, p, samples, **own(p)) for p in plants)
    else:
        configs = tuple((NonstationaryConfig.quick if quick else NonstationaryConfig.paper)(name, p, **own(p)) for p in plants)
    return NonstationaryRun(name, Path(out), configs=configs)


def _log_lines(cfg: NonstationaryConfig) -> int:
    """Progress lines a run prints: one per evaluation of each branch (learning off: after T_s)."""
    points = cfg.eval_points()
    return cfg.n_trials * (len(points) + sum(1 for t in points if t > cfg.onset))


def estimate_s(run: NonstationaryRun, plant: str) -> float:
    """[s] estimated wall time of one plant's run (bha.experiments.engine.progress costs): babbling with learning on,
    and off after T_s, an evaluation of the 120 targets per progress line, trials spread over the cores."""
    from bha.experiments.engine.parallel import default_workers
    from bha.experiments.engine.progress import COSTS

    cost = COSTS[plant]
    per_sample = cost.per_step + cost.per_sim_s * SAMPLE_PERIOD_S
    if run.table1 is not None:
        table1 = 3 * 8 * 20.0 * cost.per_sim_s  # 3 segments x 8 pressure combinations, 20 s each
        return run.table1.samples * per_sample + 2 * table1  # before and after
    cfg = next(c for c in run.configs if c.plant == plant)
    evaluations = _log_lines(cfg) / cfg.n_trials
    per_trial = (2 * cfg.samples - cfg.onset) * per_sample + evaluations * 120 * (cost.per_posture + cost.per_sim_s * cfg.settle_s)
    return per_trial * math.ceil(cfg.n_trials / max(1, min(cfg.workers or default_workers(), cfg.n_trials)))


def run_named(run: NonstationaryRun, progress: Any = None) -> dict[str, Any]:
    """Run ``run`` under ``progress`` (a bha.experiments.engine.progress.RunProgress with its stages, or
    None for none); returns the Table I drift result or the metrics per plant (also in ``out``)."""
    with run_lock(run.out):
        write_run_config(run.out, {"name": run.name, "plants": list(run.plants)}, "nonstationary-experiment")
        return _run_named(run, progress)


def _run_named(run: NonstationaryRun, progress: Any) -> dict[str, Any]:
    stage = progress.stage if progress is not None else _no_stage
    if run.table1 is not None:
        from bha.experiments.table1_drift import table1_drift

        with stage(f"{run.name}: twin") as st:
            return table1_drift(run.table1, out=run.out, progress=st.log if progress is not None and progress.enabled else None)
    runs, metrics, grid = {}, {}, None
    for cfg in run.configs:
        grid = grid or default_grid(cfg)
        with stage(f"{run.name}: {cfg.plant}") as st:
            if progress is not None and progress.enabled:  # trials in worker processes: their evaluation lines advance the bar
                with st.remote(per_line=st.estimate / _log_lines(cfg)) as link:
                    trials, m = run_experiment(cfg, out=run.out / cfg.plant, grid=grid, progress=link.log)
            else:
                trials, m = run_experiment(cfg, out=run.out / cfg.plant, grid=grid, progress=False)
        runs[cfg.plant] = (cfg, trials)
        metrics[cfg.plant] = {"summary": summary(cfg, trials), "claims": m["claims"] if m else [asdict(c) for c in claims(cfg, trials)]}
    from bha.experiments.report_html import write_reports

    atomic_write_json(run.out / "metrics.json", metrics)
    write_reports(run.out, report_md(run.name, runs, nested=True))
    return metrics


class _NoStage:
    estimate = 0.0

    def __enter__(self) -> "_NoStage":
        return self

    def __exit__(self, *exc: object) -> None:
        pass

    def log(self, text: str) -> None:
        pass


def _no_stage(name: str) -> _NoStage:
    return _NoStage()
