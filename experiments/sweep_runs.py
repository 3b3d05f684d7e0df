"""A sweep's runs: one babble trial per (setting, seed), executed by a backend, one result file each.

A setting is a tuple of (parameter, value) pairs (bha.experiments.sweep_params); each run is the trial
config with them applied, trial index ``seed - first seed`` (so the seed is the trial's). Runs go to a
backend (bha.experiments.engine.backends) and stream back as they finish: each finished run's row is written at
once, atomically, to ``OUT/<setting>/run_seed<S>.json``; ``resume`` loads those rows and runs only the
rest. With ``trial_files`` the workers also write the trial's own files into ``OUT/<setting>/``
(learner npz, curves, checkpoints after every evaluation, so an unfinished run continues where it
stopped); a worker on another machine of a Ray cluster writes none (its disk is not the driver's).
"""

from __future__ import annotations

import contextlib
import json
import sys
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from bha.experiments.sweep_params import Params, apply, label

ROW_KEYS = ("params", "seed", "final_mean_m", "final_median_m")  # the rows `bha sweep --json` prints


@dataclass(frozen=True)
class Run:
    """One run: the setting's trial (seed = the sweep's first seed), the trial index, the twin model."""

    params: Params
    seed: int
    trial: Any  # bha.experiments.babble.TrialConfig
    index: int
    folder: str = ""  # subfolder of the setting (default: sweep_params.label)

    @property
    def name(self) -> str:
        return self.folder or label(self.params)


def make_runs(base: Any, settings: list[Params], seeds: list[int], folders: list[str] | None = None) -> list[Run]:
    """The runs of ``settings`` x ``seeds`` on the trial ``base`` (ValueError naming a refused value, or a
    grid of more than 10^5 runs, bha.experiments.engine.limits.RUNS_MAX, before any is built)."""
    from bha.experiments.engine.limits import RUNS_MAX

    if len(settings) * len(seeds) > RUNS_MAX:
        raise ValueError(f"seeds: {len(settings)} settings x {len(seeds)} seeds = {len(settings) * len(seeds)} runs, more than the "
                         f"{RUNS_MAX} a sweep may have")
    out = []
    for k, params in enumerate(settings):
        trial = apply(replace(base, seed=seeds[0], trials=1), params)
        out += [Run(params, s, trial, s - seeds[0], folders[k] if folders else "") for s in seeds]
    return out


def check_plants(runs: list[Run]) -> None:
    """Build each distinct plant once (its own checks, e.g. the twin's controller period), naming the setting."""
    from bha.experiments.babble import plant_factory_for

    seen = set()
    for r in runs:
        key = (r.trial.plant, r.trial.sample_rate_hz, r.trial.twin)
        if key not in seen:
            seen.add(key)
            try:
                plant_factory_for(r.trial)(r.seed)
            except ValueError as exc:
                raise ValueError(f"{label(r.params)}: the {r.trial.plant} plant refuses this setting ({exc})") from None


def run_one(run: Run, grid: dict[str, Any], folder: str | None, resume: bool = False, threads: int | None = None) -> dict[str, Any]:
    """One run (in a worker): the babble trial and its row (module-level, for the backends). ``threads``:
    a twin plant's evaluation threads (1 in a pool, where each task declares one CPU; the same numbers)."""
    from bha.experiments.babble import babble_trial, plant_factory_for
    from bha.learning.workspace import GridSpec

    factory = plant_factory_for(run.trial, **({"threads": threads} if threads and run.trial.plant == "twin" else {}))
    res = babble_trial(run.trial, factory, run.index, grid=GridSpec.from_dict(grid), out=folder, resume=resume and folder is not None)
    return {
        "params": dict(run.params),
        "seed": run.seed,
        "final_mean_m": res.mean[-1],
        "final_median_m": res.median[-1],
        "final_max_m": res.max[-1],
        "samples": list(res.samples),
        "mean_m": list(res.mean),
        "median_m": list(res.median),
        "prototypes": res.prototypes[-1],
        "saturated_fraction": res.saturated_fraction,
        "heldout_inside_mean_m": res.heldout.get("inside_mean_m"),
        "feedback_mean_m": (res.feedback or {}).get("mean_m"),
        "wall_s": res.wall_s,
        "error": None,
    }


def _row_file(out: Path, run: Run) -> Path:
    return out / run.name / f"run_seed{run.seed}.json"


def execute(runs: list[Run], grid: Any, out: Path | None = None, backend: str = "processes", workers: int | None = None,
            address: str | None = None, resume: bool = False, bar: bool = False, runtime_env: dict[str, Any] | None = None) -> list[dict[str, Any]]:
    """Every run's row, in the order of ``runs``; failed runs (after one retry) have ``error`` set, with the
    worker's ``traceback`` (and Ray's ``worker``: host and pid)."""
    from bha.io import atomic_write_json
    from bha.experiments.engine.backends import stream
    from bha.experiments.engine.checkpoint import read_json
    from bha.experiments.engine.parallel import default_workers

    rows: list[dict[str, Any] | None] = [None] * len(runs)
    if resume and out is not None:
        for i, r in enumerate(runs):
            f = _row_file(out, r)
            if f.exists():
                row = read_json(f, "the row")
                if not isinstance(row, dict) or row.get("params") != json.loads(json.dumps(dict(r.params))) or row.get("seed") != r.seed:
                    raise ValueError(f"resume: {f} belongs to another run")
                rows[i] = row
    todo = [i for i, row in enumerate(rows) if row is None]
    trial_files = out is not None and not (backend == "ray" and _cluster(address))
    pooled = backend == "ray" or min(workers or default_workers(), len(todo)) > 1
    tasks = [(runs[i], grid.to_dict(), str(out / runs[i].name) if trial_files else None, resume, 1 if pooled else None) for i in todo]
    show = _RunsBar(len(runs), len(runs) - len(todo), bar)
    try:  # closing: an interrupted sweep stops the backend's workers at once, not when the generator is collected
        with contextlib.closing(stream(run_one, tasks, backend=backend, workers=workers, address=address, runtime_env=runtime_env)) as outcomes:
            for k, row, error in outcomes:
                i = todo[k]
                if error is not None:
                    row = {"params": dict(runs[i].params), "seed": runs[i].seed, "final_mean_m": None, "final_median_m": None,
                           "error": str(error), "traceback": getattr(error, "traceback", ""), "worker": getattr(error, "where", "")}
                elif out is not None:
                    atomic_write_json(_row_file(out, runs[i]), row)
                rows[i] = row
                show.done(runs[i], row)
    finally:
        show.close()
    return [r for r in rows if r is not None]


def _cluster(address: str | None) -> bool:
    from bha.experiments.engine.backends import _address

    return _address(address) is not None


class _RunsBar:
    """A tqdm bar over runs on a terminal; without one (and ``enabled``) a line per finished run."""

    def __init__(self, total: int, done: int, enabled: bool) -> None:
        from tqdm import tqdm

        self.enabled = enabled
        self.bar = tqdm(total=total, initial=done, desc="sweep", unit="run", disable=None if enabled else True, dynamic_ncols=True)

    def done(self, run: Run, row: dict[str, Any]) -> None:
        what = f"error: {row['error']}" if row.get("error") else f"final mean {row['final_mean_m'] * 100:.2f} cm"
        if not self.bar.disable:
            self.bar.update(1)
            self.bar.set_postfix_str(f"{run.name} seed {run.seed}: {what}", refresh=True)
        elif self.enabled:
            print(f"{run.name} seed {run.seed}: {what}", file=sys.stdout, flush=True)

    def close(self) -> None:
        self.bar.close()
