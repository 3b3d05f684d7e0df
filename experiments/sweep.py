"""`bha sweep`: a grid of babble trials over config fields x seeds, on local processes or Ray.

    bha sweep babbling.sigma=0.0025,0.005 --seeds 2 --samples 600 --plant cc --json
    bha sweep babbling.sigma=0.001,0.0025,0.005 babbling.radius=0.05,0.1 --seeds 3   # the product, x 3 seeds
    bha sweep trial.sample_rate_hz=2.5,5 twin.params.pneumatics.conductance=4e-9,1e-9 --plant twin --backend ray
    bha sweep delays [--quick]            # preset: sample rate x valve speed on the twin (bha.experiments.delay_sweep,
                                          # which runs through run_sweep below)

Names and values: bha.experiments.sweep_params. Each run is one babble trial (bha.experiments.engine.runner) with the
setting applied, trial seed S for S in --seed .. --seed + --seeds - 1; the sweep's trial has no
feedback protocol and no held-out sets unless swept on (``trial.feedback=true``, ``trial.heldout=1000``).
Outputs in --out: config.json, results.json and results.csv (a row per run), <name>.png per swept
parameter, report.md, and a folder per setting (the run rows, written as each run finishes, and with
local workers the trials' learners and checkpoints). ``--resume`` continues a killed sweep.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from bha.experiments.babble import TrialConfig
from bha.experiments.engine.results import OMIT_DEFAULT


@dataclass(frozen=True)
class SweepConfig:
    """A grid sweep: axes (name, values) x seeds on one plant; ``trial`` is the base trial."""

    axes: tuple[tuple[str, tuple[Any, ...]], ...]
    plant: str = "cc"
    seeds: int = 1  # seeds per setting: seed .. seed + seeds - 1
    seed: int = 0
    trial: TrialConfig = field(default_factory=lambda: TrialConfig(feedback=False, heldout=0, trials=1))
    twin_params: str = field(default="", metadata=OMIT_DEFAULT)  # every run's twin parameter file (TrialConfig.twin_params)

    def seed_list(self) -> list[int]:
        return list(range(self.seed, self.seed + self.seeds))

    def runs(self) -> list:  # noqa: ANN201 - list[bha.experiments.sweep_runs.Run]
        from bha.experiments.sweep_params import grid
        from bha.experiments.sweep_runs import make_runs

        return make_runs(replace(self.trial, plant=self.plant, twin_params=self.twin_params), grid([(n, tuple(v)) for n, v in self.axes]), self.seed_list())


def run_sweep(runs: list, config_doc: dict[str, Any], names: list[str], out: Path | None = None, backend: str = "processes",
              workers: int | None = None, address: str | None = None, resume: bool = False, bar: bool = False,
              plant: str = "cc", runtime_env: dict[str, Any] | None = None) -> list[dict[str, Any]]:
    """Execute ``runs`` (bha.experiments.sweep_runs) and write the outputs to ``out``; returns the rows.

    ``config_doc`` is config.json (a resume must match it); ``names`` are the swept parameters. The
    backend is joined before the folder is written (an unreachable Ray cluster leaves nothing behind);
    ``runtime_env``: Ray's, e.g. bha.experiments.engine.backends.package_runtime_env.
    """
    from bha.experiments.babble import run_inputs, target_set
    from bha.experiments.engine.backends import session
    from bha.experiments.sweep_runs import execute
    from bha.experiments.engine.run_folder import check_resume, run_lock, write_run_config

    doc = json.loads(json.dumps(config_doc))
    backend_opts = {"backend": backend, "workers": workers, "address": address, "runtime_env": runtime_env}
    with session(backend, workers, address, runtime_env):
        if out is None:
            return execute(runs, target_set(runs[0].trial).grid, None, bar=bar, **backend_opts)
        out = Path(out)
        with run_lock(out):  # one writer per run folder, its workers included
            inputs = run_inputs(runs[0].trial)
            if resume and (out / "config.json").is_file():
                check_resume(out, doc, inputs)
            write_run_config(out, doc, "sweep", inputs)
            return _sweep_into(out, runs, doc, names, backend_opts, resume, bar, plant)


def _title(name: str, trial: Any, plant: str, out: Path) -> str:
    """A sweep plot's title: the parameter, the budget, the plant, the learner the sweep starts from, the run."""
    from dataclasses import asdict

    from bha.experiments import plots as P
    from bha.experiments.babble_report import learner_name

    return P.run_title(f"Final error against {name} after {P.plain(trial.samples)} samples", plant,
                       f"base learner {learner_name(asdict(trial.babbling))}", P.run_name(out))


def _sweep_into(out: Path, runs: list, doc: dict[str, Any], names: list[str], backend_opts: dict[str, Any], resume: bool, bar: bool,
                plant: str) -> list[dict[str, Any]]:
    from bha.experiments import sweep_report as rep
    from bha.experiments.babble import target_set
    from bha.experiments.sweep_runs import execute

    t0 = time.perf_counter()
    grid = target_set(runs[0].trial).grid
    rows = execute(runs, grid, out, resume=resume, bar=bar, **backend_opts)
    swept = [n for n in names if len({repr(r["params"][n]) for r in rows}) > 1]
    seeds = sorted({r.seed for r in runs})
    plots = [rep.plot_parameter(out, rows, names, n, _title(n, runs[0].trial, plant, out)) for n in swept]
    rep.write_tables(out, doc, rows, names)
    info = {"plant": plant, "samples": runs[0].trial.samples, "seeds": seeds, "backend": backend_opts["backend"]}
    from bha.experiments.report_html import write_reports

    write_reports(out, rep.report_md(info, rows, names, plots, time.perf_counter() - t0))
    return rows


